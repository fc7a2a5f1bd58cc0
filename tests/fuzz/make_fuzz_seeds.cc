// make_fuzz_seeds OUT_DIR REQUEST.json...: the seed corpora for the fuzzers, from the examples:
//   OUT_DIR/json/<file>     the request text as it is
//   OUT_DIR/idl/<file>.cdr  selector byte + the CDR sample the rdesign client would send
// The kind comes from the file name (examples/<kind>_*.request.json).
#include <fastdds/rtps/common/SerializedPayload.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "codec/codec.h"
#include "rdesign/io/json_cursor.h"
#include "rdesignPubSubTypes.h"

namespace {

namespace fs = std::filesystem;
using namespace rdesign;

template <typename Type, typename Sample>
bool WriteSample(Sample& sample, uint8_t selector, const fs::path& out) {
  Type type;
  const uint32_t size = type.getSerializedSizeProvider(&sample)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  if (!type.serialize(&sample, &payload)) return false;
  std::ofstream file(out, std::ios::binary);
  file.put(static_cast<char>(selector));
  file.write(reinterpret_cast<const char*>(payload.data), payload.length);
  return static_cast<bool>(file);
}

template <typename Sample>
void FillHeader(Sample& sample, const std::string& kind) {
  sample.header().client_id("fuzz-seed");
  sample.header().request_id(1);
  sample.header().kind(kind);
  sample.header().deadline_ms(10000);
  sample.header().attempt(1);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: make_fuzz_seeds OUT_DIR REQUEST.json...\n";
    return 2;
  }
  const fs::path out = argv[1];
  fs::create_directories(out / "json");
  fs::create_directories(out / "idl");
  int written = 0;
  for (int i = 2; i < argc; ++i) {
    const fs::path input = argv[i];
    std::ifstream in(input, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    std::ofstream(out / "json" / input.filename(), std::ios::binary) << text.str();
    auto document = io::ParseJsonText(text.str(), input.string());
    if (!document.ok()) {
      std::cerr << "make_fuzz_seeds: " << document.status().ToString() << "\n";
      return 1;
    }
    const std::string name = input.filename().string();
    const std::string kind = name.substr(0, name.find('_'));
    const fs::path cdr = out / "idl" / (name + ".cdr");
    bool ok = false;
    if (kind == "weighting") {
      idl::WeightingRequest s;
      FillHeader(s, kind);
      idl_codec::Encode(*document, s.body(), s.envelope());
      ok = WriteSample<idl::WeightingRequestPubSubType>(s, 0, cdr);
    } else if (kind == "placement") {
      idl::PlacementRequest s;
      FillHeader(s, kind);
      idl_codec::Encode(*document, s.body(), s.envelope());
      ok = WriteSample<idl::PlacementRequestPubSubType>(s, 1, cdr);
    } else if (kind == "diagnose") {
      idl::DiagnoseRequest s;
      FillHeader(s, kind);
      idl_codec::Encode(*document, s.body(), s.envelope());
      ok = WriteSample<idl::DiagnoseRequestPubSubType>(s, 2, cdr);
    } else {
      idl::GenericRequest s;
      FillHeader(s, kind);
      idl_codec::NoBody none;
      idl_codec::Encode(*document, none, s.envelope());
      ok = WriteSample<idl::GenericRequestPubSubType>(s, 3, cdr);
    }
    if (!ok) {
      std::cerr << "make_fuzz_seeds: cannot serialize " << name << "\n";
      return 1;
    }
    written += 2;
  }
  std::cout << "make_fuzz_seeds: wrote " << written << " seeds to " << out.string() << "\n";
  return 0;
}
