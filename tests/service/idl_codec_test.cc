// The JSON <-> IDL mapping: documented keys land in typed fields, and decoding rebuilds the
// exact document (number types included), through CDR serialisation too.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>
#include <malloc.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <new>

#include "codec/codec.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "rdesignPubSubTypes.h"

// Heap accounting for "no huge allocation": every operator new of this binary is counted;
// while a cap is armed, an allocation that would take the live bytes past it throws
// bad_alloc instead of taking the machine's memory.
namespace {
std::atomic<std::size_t> g_live_bytes{0};
std::atomic<std::size_t> g_peak_bytes{0};
std::atomic<std::size_t> g_cap_bytes{SIZE_MAX};
}  // namespace

void* operator new(std::size_t size) {
  if (size > g_cap_bytes.load() || g_live_bytes.load() > g_cap_bytes.load() - size) {
    throw std::bad_alloc();
  }
  void* p = std::malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  const std::size_t live = g_live_bytes += malloc_usable_size(p);
  std::size_t peak = g_peak_bytes.load();
  while (live > peak && !g_peak_bytes.compare_exchange_weak(peak, live)) {
  }
  return p;
}
void operator delete(void* p) noexcept {
  if (p == nullptr) return;
  g_live_bytes -= malloc_usable_size(p);
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept { operator delete(p); }

namespace rdesign::idl_codec {
namespace {

// Runs `decode` with at most `cap` new heap bytes; returns the peak of new bytes it held.
template <typename F>
std::size_t PeakHeapBytes(std::size_t cap, F&& decode) {
  const std::size_t before = g_live_bytes.load();
  g_peak_bytes = before;
  g_cap_bytes = before + cap;
  decode();
  g_cap_bytes = SIZE_MAX;
  return g_peak_bytes.load() - before;
}

using nlohmann::json;

json WeightingRequest() {
  json leg = {{"KT", 0.5},  {"L", 0.002}, {"R", 1.2},   {"Ke", 0.05}, {"Kc", 0.01},
              {"Ks", 20.0}, {"Kf", 0.3},  {"KV", 40.0}, {"B", 0.002}, {"J", 0.011}};
  json leg2 = leg;
  leg2["J"] = 0.012;
  return {
      {"plant", {{"type", "stewart_dido"}, {"legs", {leg, leg2}}, {"J12", -0.008}}},
      {"perturbation",
       {{"relative",
         {{"Ke", 0.05},
          {"KV", 0.05},
          {"Ks", 0.05},
          {"Kc", 0.05},
          {"Kf", 0.05},
          {"J", 0.05},
          {"J12", 0.05}}},
        {"distribution", "uniform"},
        {"count", 100},
        {"seed", 1}}},
      {"frequencies_rad_s", {{"min", 0.1}, {"max", 1000.0}, {"count", 60}, {"spacing", "log"}}}};
}

template <typename Body>
json RoundTrip(const json& document, Body* body_out = nullptr,
               idl::Envelope* envelope_out = nullptr) {
  Body body;
  idl::Envelope envelope;
  Encode(document, body, envelope);
  auto decoded = Decode(body, envelope);
  EXPECT_TRUE(decoded.ok()) << decoded.status().ToString();
  if (body_out) *body_out = body;
  if (envelope_out) *envelope_out = envelope;
  return decoded.ok() ? *decoded : json();
}

TEST(IdlCodec, WeightingRequestTravelsInTypedFieldsAndComesBackExactly) {
  const json request = WeightingRequest();
  idl::WeightingRequestBody body;
  idl::Envelope envelope;
  const json back = RoundTrip(request, &body, &envelope);
  EXPECT_EQ(back.dump(), request.dump());
  // Typed, not carried as a blob: the values sit in their fields.
  ASSERT_EQ(body.plant().legs().size(), 2u);
  EXPECT_EQ(body.plant().legs()[0].R(), 1.2);
  EXPECT_EQ(body.plant().legs()[1].J(), 0.012);
  EXPECT_EQ(body.plant().J12(), -0.008);
  EXPECT_EQ(body.perturbation().count(), 100);
  EXPECT_TRUE(body.frequencies_rad_s().is_grid());
  EXPECT_EQ(body.frequencies_rad_s().grid().count(), 60);
  EXPECT_TRUE(envelope.extensions().empty());
  // Only the optional blocks this request leaves out are listed absent.
  EXPECT_EQ(envelope.absent(),
            (std::vector<std::string>{"/version", "/perturbation/relative/KT",
                                      "/perturbation/relative/L", "/perturbation/relative/R",
                                      "/perturbation/relative/B", "/experiments", "/options"}));
}

TEST(IdlCodec, MissingKeyStaysMissingSoTheRegistryReportsIt) {
  json request = WeightingRequest();
  request["plant"].erase("J12");
  request["plant"]["legs"][1].erase("R");
  const json back = RoundTrip<idl::WeightingRequestBody>(request);
  EXPECT_EQ(back, request);
  EXPECT_FALSE(back["plant"].contains("J12"));
  EXPECT_FALSE(back["plant"]["legs"][1].contains("R"));
}

TEST(IdlCodec, ValuesOfTheWrongTypeAndUnknownKeysTravelUnchanged) {
  json request = WeightingRequest();
  request["plant"]["legs"][0]["R"] = "one ohm";         // wrong type
  request["plant"]["legs"][1]["KT"] = 1;                // integer where a float belongs
  request["plant"]["legs"].push_back(42);               // not an object
  request["perturbation"]["count"] = 1.5;               // float where an integer belongs
  request["frequencies_rad_s"] = {1.0, 2, 3.0};         // mixed array
  request["surprise"] = {{"nested", {nullptr, true}}};  // a key the IDL does not know
  idl::WeightingRequestBody body;
  idl::Envelope envelope;
  const json back = RoundTrip(request, &body, &envelope);
  EXPECT_EQ(back.dump(), request.dump());  // dump: integer 1 stays "1", 1.5 stays 1.5
  EXPECT_GE(envelope.extensions().size(), 6u);
}

TEST(IdlCodec, ExplicitFrequencyArrayIsTyped) {
  json request = WeightingRequest();
  request["frequencies_rad_s"] = {0.5, 1.0, 2.0};
  idl::WeightingRequestBody body;
  const json back = RoundTrip(request, &body);
  EXPECT_EQ(back, request);
  EXPECT_FALSE(body.frequencies_rad_s().is_grid());
  EXPECT_EQ(body.frequencies_rad_s().values(), (std::vector<double>{0.5, 1.0, 2.0}));
}

TEST(IdlCodec, FrdExperimentsAreRectangularTypedArrays) {
  json request = WeightingRequest();
  request["experiments"] = {
      {"format", "frd/1"},
      {"inputs", {"u1", "u2"}},
      {"outputs", {"theta1", "theta2"}},
      {"frequencies_rad_s", {1.0, 10.0}},
      {"experiments",
       {{{"id", "run1"},
         {"re", {{{1.0, 2.0}, {3.0, 4.0}}, {{5.0, 6.0}, {7.0, 8.0}}}},
         {"im", {{{-1.0, -2.0}, {-3.0, -4.0}}, {{-5.0, -6.0}, {-7.0, -8.0}}}}}}}};
  idl::WeightingRequestBody body;
  idl::Envelope envelope;
  const json back = RoundTrip(request, &body, &envelope);
  EXPECT_EQ(back, request);
  ASSERT_EQ(body.experiments().experiments().size(), 1u);
  const idl::Array3& re = body.experiments().experiments()[0].re();
  EXPECT_EQ(re.n0(), 2u);
  EXPECT_EQ(re.values()[5], 6.0);  // [1][0][1]
  EXPECT_TRUE(envelope.extensions().empty());
}

TEST(IdlCodec, PlacementResultPolesArePairs) {
  const json result = {
      {"poles", {{-1.0, 2.0}, {-1.0, -2.0}, {-3.0, 0.0}}},
      {"coefficients", {{"k", 1.0}, {"p0", 2.0}, {"pb0", 3.0}, {"p", {0.1}}, {"pb", {0.2}}}},
      {"theorem2", {{"holds", true}}}};
  idl::PlacementResultBody body;
  idl::Envelope envelope;
  const json back = RoundTrip(result, &body, &envelope);
  EXPECT_EQ(back, result);
  ASSERT_EQ(body.poles().size(), 3u);
  EXPECT_EQ(body.poles()[1].im(), -2.0);
}

TEST(IdlCodec, SurvivesCdrSerialisation) {
  idl::WeightingRequest sample;
  sample.header().client_id("c");
  sample.header().request_id(7);
  json request = WeightingRequest();
  request["extra"] = {{"deep", {1, "two", 3.0}}};
  Encode(request, sample.body(), sample.envelope());
  idl::WeightingRequestPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  ASSERT_TRUE(type.serialize(&sample, &payload));
  idl::WeightingRequest received;
  ASSERT_TRUE(type.deserialize(&payload, &received));
  EXPECT_EQ(received.header().request_id(), 7u);
  auto back = Decode(received.body(), received.envelope());
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->dump(), request.dump());
}

TEST(IdlCodec, NonObjectDocumentTravelsWhole) {
  const json document = {1, 2, 3};
  EXPECT_EQ(RoundTrip<idl::WeightingRequestBody>(document), document);
  EXPECT_EQ(RoundTrip<NoBody>(json("text")), json("text"));
}

TEST(IdlCodec, MalformedSamplesAreInvalidArgumentNotCrashes) {
  idl::WeightingRequestBody body;
  idl::Envelope envelope;
  Encode(WeightingRequest(), body, envelope);
  // An Array3 whose sizes lie.
  idl::WeightingRequestBody bad_array = body;
  idl::FrdExperiment experiment;
  experiment.re().n0(2);
  experiment.re().n1(2);
  experiment.re().n2(2);
  experiment.re().values({1.0});
  bad_array.experiments().experiments().push_back(experiment);
  auto decoded = Decode(bad_array, idl::Envelope());
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().field_path(), "$.experiments.experiments[0].re");
  // A value tree whose counts run past its end.
  idl::Envelope bad_tree;
  idl::Extension extension;
  extension.pointer("/x");
  idl::ValueNode node;
  node.kind(idl::VALUE_ARRAY);
  node.child_count(5);
  extension.value({node});
  bad_tree.extensions().push_back(extension);
  decoded = Decode(body, bad_tree);
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  // A pointer that does not parse.
  idl::Envelope bad_pointer;
  extension.pointer("no-slash");
  extension.value(ToTree(json(1)));
  bad_pointer.extensions().push_back(extension);
  EXPECT_FALSE(Decode(body, bad_pointer).ok());
}

TEST(IdlCodec, PointersBecomeJsonPaths) {
  EXPECT_EQ(PointerToPath("/plant/legs/0/R"), "$.plant.legs[0].R");
  EXPECT_EQ(PointerToPath(""), "$");
  EXPECT_EQ(PointerToPath("/a~1b/c~0d"), "$.a/b.c~d");
}

// Every example request of the typed kinds, and its result computed in this process: exact
// round trip, every result key in a typed field, and in the request only numbers written as
// integers where the format has floats (kept exactly as written) travel as extensions.
template <typename RequestBody, typename ResultBody>
void CheckExample(const io::DesignKind& kind, const std::filesystem::path& path) {
  SCOPED_TRACE(path.string());
  auto request = io::ReadJsonFile(path.string());
  ASSERT_TRUE(request.ok());
  RequestBody request_body;
  idl::Envelope request_envelope;
  Encode(*request, request_body, request_envelope);
  auto request_back = Decode(request_body, request_envelope);
  ASSERT_TRUE(request_back.ok());
  EXPECT_EQ(request_back->dump(), request->dump());
  for (const auto& extension : request_envelope.extensions()) {
    ASSERT_EQ(extension.value().size(), 1u) << extension.pointer();
    EXPECT_TRUE(extension.value()[0].kind() == idl::VALUE_UNSIGNED ||
                extension.value()[0].kind() == idl::VALUE_INTEGER)
        << extension.pointer();
  }
  auto result = kind.run(*request, RunControl());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ResultBody result_body;
  idl::Envelope result_envelope;
  Encode(*result, result_body, result_envelope);
  auto result_back = Decode(result_body, result_envelope);
  ASSERT_TRUE(result_back.ok());
  EXPECT_EQ(result_back->dump(), result->dump());
  for (const auto& extension : result_envelope.extensions()) {
    ADD_FAILURE() << "untyped result key " << extension.pointer();
  }
}

TEST(IdlCodec, EveryWeightingAndPlacementExampleAndResultTravelsTypedAndExact) {
  int checked = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(RDESIGN_SOURCE_DIR) + "/examples")) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("weighting_", 0) == 0) {
      CheckExample<idl::WeightingRequestBody, idl::WeightingResultBody>(
          *io::FindDesignKind("weighting"), entry.path());
      ++checked;
    } else if (name.rfind("placement_", 0) == 0) {
      CheckExample<idl::PlacementRequestBody, idl::PlacementResultBody>(
          *io::FindDesignKind("placement"), entry.path());
      ++checked;
    }
  }
  EXPECT_GE(checked, 2);
}

// notes/requests-from-issue6.md #10: sizes in a received sample are checked against the
// values present before anything is built.
TEST(IdlCodec, Array3WhoseSizesDoNotDescribeItsValuesIsRefusedWithoutAllocating) {
  struct Case {
    std::uint32_t n0, n1, n2;
    std::size_t values;
  };
  const Case cases[] = {
      {4000000000u, 4000000000u, 0u, 0},  // product 0 == no values, but 1.6e19 planes/rows
      {65536u, 65536u, 0u, 0},            // a zero size, huge others
      {2147483648u, 2147483648u, 4u, 0},  // product 2^64 wraps to 0
      {1000000u, 0u, 1u, 3},              // a zero size with values
      {3000000u, 1u, 1u, 3},              // a size above the value count
      {2u, 2u, 2u, 3},                    // product != count
      {0u, 0u, 0u, 1},                    // a value without sizes
  };
  for (const Case& c : cases) {
    idl::DiagnoseRequestBody body;
    idl::FrdExperiment experiment;
    experiment.re().n0(c.n0);
    experiment.re().n1(c.n1);
    experiment.re().n2(c.n2);
    experiment.re().values(std::vector<double>(c.values, 1.0));
    body.measured().experiments().push_back(experiment);
    StatusOr<json> decoded = Status::Ok();
    const std::size_t peak = PeakHeapBytes(64u << 20, [&] { decoded = Decode(body, {}); });
    SCOPED_TRACE(std::to_string(c.n0) + "x" + std::to_string(c.n1) + "x" + std::to_string(c.n2));
    ASSERT_FALSE(decoded.ok());
    EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(decoded.status().field_path(), "$.measured.experiments[0].re");
    EXPECT_NE(decoded.status().message().find("Array3 sizes"), std::string::npos)
        << decoded.status().ToString();
    EXPECT_LT(peak, 1u << 20);
  }
  // The consistent shape next to them still decodes.
  idl::DiagnoseRequestBody good;
  idl::FrdExperiment experiment;
  experiment.re().n0(1);
  experiment.re().n1(2);
  experiment.re().n2(3);
  experiment.re().values({1.0, 2.0, 3.0, 4.0, 5.0, 6.0});
  good.measured().experiments().push_back(experiment);
  auto decoded = Decode(good, {});
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ((*decoded)["measured"]["experiments"][0]["re"],
            json::parse("[[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]]"));
}

// The fuzzer's 7 KB sample (tests/fuzz/corpus/idl/oom_array3_diagnose.cdr, selector byte 2 =
// DiagnoseRequest) once made the decoder allocate > 2 GiB.
TEST(IdlCodec, FuzzerArray3SampleIsRefusedWithItsFieldPath) {
  std::ifstream in(
      std::string(RDESIGN_SOURCE_DIR) + "/tests/fuzz/corpus/idl/oom_array3_diagnose.cdr",
      std::ios::binary);
  ASSERT_TRUE(in) << "corpus file missing";
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1u);
  ASSERT_EQ(bytes[0] % 4, 2);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size() - 1));
  std::memcpy(payload.data, bytes.data() + 1, bytes.size() - 1);
  payload.length = static_cast<uint32_t>(bytes.size() - 1);
  idl::DiagnoseRequestPubSubType type;
  idl::DiagnoseRequest sample;
  ASSERT_TRUE(type.deserialize(&payload, &sample));
  StatusOr<json> decoded = Status::Ok();
  const std::size_t peak =
      PeakHeapBytes(64u << 20, [&] { decoded = Decode(sample.body(), sample.envelope()); });
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().field_path().rfind("$.measured.experiments[", 0), 0u)
      << decoded.status().ToString();
  EXPECT_LT(peak, 1u << 20);
}

TEST(IdlCodec, ExtensionPointerPastATypedArrayIsRefusedWithoutGrowingIt) {
  idl::WeightingRequestBody body;
  idl::Envelope envelope;
  Encode(WeightingRequest(), body, envelope);
  idl::Extension extension;
  extension.pointer("/plant/legs/4000000000/R");  // json_pointer's [] would resize legs
  extension.value(ToTree(json(1)));
  envelope.extensions().push_back(extension);
  StatusOr<json> decoded = Status::Ok();
  const std::size_t peak = PeakHeapBytes(64u << 20, [&] { decoded = Decode(body, envelope); });
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().field_path(), "$.plant.legs[4000000000].R");
  EXPECT_LT(peak, 1u << 20);
  // Same for an absent-field pointer.
  idl::Envelope absent;
  absent.absent().push_back("/plant/legs/4000000000/R");
  decoded = Decode(body, absent);
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().field_path(), "$.plant.legs[4000000000].R");
}

TEST(IdlCodec, DocumentLargerThanTheNodeBudgetIsRefused) {
  idl::WeightingRequestBody body;
  idl::Envelope envelope;
  Encode(WeightingRequest(), body, envelope);
  ASSERT_TRUE(Decode(body, envelope).ok());
  DecodeLimits limits;
  limits.max_nodes = 20;  // the request has about 60 values
  auto decoded = Decode(body, envelope, limits);
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(decoded.status().message().find("max_nodes"), std::string::npos);
  EXPECT_EQ(decoded.status().field_path().rfind("$", 0), 0u);
  // Value trees count too: a 100-element extension with a budget of 50.
  idl::Envelope tree;
  idl::Extension extension;
  extension.pointer("");
  extension.value(ToTree(json(std::vector<int>(100, 1))));
  tree.extensions().push_back(extension);
  limits.max_nodes = 50;
  decoded = Decode(NoBody{}, tree, limits);
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  limits.max_nodes = 200;
  EXPECT_TRUE(Decode(NoBody{}, tree, limits).ok());
}

TEST(IdlCodec, StatusCodesKeepTheirNumbers) {
  EXPECT_EQ(static_cast<int>(ToIdl(StatusCode::kResourceExhausted)), 5);
  EXPECT_EQ(static_cast<int>(idl::STATUS_SHUTTING_DOWN),
            static_cast<int>(StatusCode::kShuttingDown));
  EXPECT_EQ(FromIdl(idl::STATUS_INVALID_ARGUMENT), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rdesign::idl_codec
