// libFuzzer entry: request JSON text (tests/fuzz/fuzz_targets.h).
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rdesign::fuzz::FuzzJsonRequest(data, size);
  return 0;
}
