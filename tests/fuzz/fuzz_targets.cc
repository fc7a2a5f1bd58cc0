#include "fuzz_targets.h"

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "codec/codec.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "rdesignPubSubTypes.h"

namespace rdesign::fuzz {
namespace {

[[noreturn]] void Broken(const std::string& what) {
  std::fprintf(stderr, "fuzz invariant broken: %s\n", what.c_str());
  std::abort();
}

// Every rejection must be one clear error (never a crash, never a silent default).
void CheckRejection(const Status& status, const std::string& where) {
  if (status.ok()) return;
  const StatusCode code = status.code();
  if (code != StatusCode::kInvalidArgument && code != StatusCode::kInfeasible) {
    Broken(where + ": unexpected code " + status.ToString());
  }
  if (status.message().empty()) Broken(where + ": empty message");
  if (code == StatusCode::kInvalidArgument &&
      (status.field_path().empty() || status.field_path()[0] != '$')) {
    Broken(where + ": INVALID_ARGUMENT without a JSON path: " + status.ToString());
  }
}

template <typename Body>
void CheckRoundTrip(const nlohmann::json& document, const char* body_name) {
  Body body;
  idl::Envelope envelope;
  idl_codec::Encode(document, body, envelope);
  StatusOr<nlohmann::json> decoded = idl_codec::Decode(body, envelope);
  if (!decoded.ok())
    Broken(std::string("codec ") + body_name +
           " refused its own encoding: " + decoded.status().ToString());
  if (*decoded != document) {
    Broken(std::string("codec ") + body_name + " round trip changed the document: " +
           document.dump().substr(0, 400) + " -> " + decoded->dump().substr(0, 400));
  }
}

void ValidateAllKinds(const nlohmann::json& document, const std::string& where) {
  for (const auto& kind : io::DesignKinds()) {
    CheckRejection(io::ValidateDesign(kind.name, document), where + " as " + kind.name);
  }
}

template <typename Type, typename Sample>
void DecodeAndValidate(const uint8_t* data, size_t size, const char* kind,
                       StatusOr<nlohmann::json> (*decode)(const Sample&)) {
  Type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  Sample sample;
  // fastddsgen 2.3.0's deserialize() catches only NotEnoughMemoryException: a payload with a
  // bad encapsulation header (found by this fuzzer: tests/fuzz/corpus/idl/
  // bad_encapsulation_weighting.cdr) throws fastcdr's BadParamException out of it, i.e. out of
  // DataReader::take_next_sample() in the service. The service must catch it and drop the
  // sample (notes/requests-from-issue6.md #9); the harness does the same and goes on.
  bool deserialized = false;
  try {
    deserialized = type.deserialize(&payload, &sample);
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return;
  }
  if (!deserialized) return;  // not a sample: Fast DDS drops it
  StatusOr<nlohmann::json> document = decode(sample);
  if (!document.ok()) {
    CheckRejection(document.status(), std::string("idl decode ") + kind);
    return;
  }
  const std::string name = sample.header().kind().empty() ? kind : sample.header().kind();
  CheckRejection(io::ValidateDesign(name, *document), std::string("idl ") + kind);
}

StatusOr<nlohmann::json> DecodeWeighting(const idl::WeightingRequest& r) {
  return idl_codec::Decode(r.body(), r.envelope());
}
StatusOr<nlohmann::json> DecodePlacement(const idl::PlacementRequest& r) {
  return idl_codec::Decode(r.body(), r.envelope());
}
StatusOr<nlohmann::json> DecodeDiagnose(const idl::DiagnoseRequest& r) {
  return idl_codec::Decode(r.body(), r.envelope());
}
StatusOr<nlohmann::json> DecodeGeneric(const idl::GenericRequest& r) {
  return idl_codec::Decode(idl_codec::NoBody{}, r.envelope());
}

}  // namespace

void FuzzJsonRequest(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  StatusOr<nlohmann::json> document = io::ParseJsonText(text, "fuzz input");
  if (!document.ok()) {
    CheckRejection(document.status(), "ParseJsonText");
    return;
  }
  ValidateAllKinds(*document, "json");
  const Status unknown = io::ValidateDesign("no-such-kind", *document);
  if (unknown.code() != StatusCode::kInvalidArgument) Broken("unknown kind not refused");
  CheckRoundTrip<idl::WeightingRequestBody>(*document, "WeightingRequestBody");
  CheckRoundTrip<idl::PlacementRequestBody>(*document, "PlacementRequestBody");
  CheckRoundTrip<idl::DiagnoseRequestBody>(*document, "DiagnoseRequestBody");
  CheckRoundTrip<idl_codec::NoBody>(*document, "NoBody");
}

void FuzzIdlRequest(const uint8_t* data, size_t size) {
  if (size < 1) return;
  const uint8_t selector = data[0] % 4;
  ++data;
  --size;
  switch (selector) {
    case 0:
      DecodeAndValidate<idl::WeightingRequestPubSubType>(data, size, "weighting", DecodeWeighting);
      break;
    case 1:
      DecodeAndValidate<idl::PlacementRequestPubSubType>(data, size, "placement", DecodePlacement);
      break;
    case 2:
      DecodeAndValidate<idl::DiagnoseRequestPubSubType>(data, size, "diagnose", DecodeDiagnose);
      break;
    default:
      DecodeAndValidate<idl::GenericRequestPubSubType>(data, size, "generic", DecodeGeneric);
      break;
  }
}

}  // namespace rdesign::fuzz
