// libFuzzer entry: request samples as CDR bytes (tests/fuzz/fuzz_targets.h).
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rdesign::fuzz::FuzzIdlRequest(data, size);
  return 0;
}
