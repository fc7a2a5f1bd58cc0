// The JSON <-> IDL mapping: documented keys land in typed fields, and decoding rebuilds the
// exact document (number types included), through CDR serialisation too.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <malloc.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <new>
#include <set>

#include "codec/codec.h"
#include "service/process.h"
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
  EXPECT_EQ(
      envelope.absent(),
      (std::vector<std::string>{"/version", "/perturbation/relative/KT", "/perturbation/relative/L",
                                "/perturbation/relative/R", "/perturbation/relative/B",
                                "/perturbation/legs", "/experiments", "/options"}));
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
  EXPECT_EQ(io::JsonPointerToPath("/plant/legs/0/R"), "$.plant.legs[0].R");
  EXPECT_EQ(io::JsonPointerToPath(""), "$");
  EXPECT_EQ(io::JsonPointerToPath("/a~1b/c~0d"), "$.a/b.c~d");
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

// JSON -> IDL -> CDR bytes -> IDL sample, as between the rdesign client and rdesignd.
template <typename Type, typename Sample, typename Select>
Sample ThroughCdr(const json& document, Select part) {
  Sample sample;
  sample.header().request_id(3);
  Encode(document, part(sample), sample.envelope());
  Type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(type.serialize(&sample, &payload));
  Sample received;
  EXPECT_TRUE(type.deserialize(&payload, &received));
  return received;
}
idl::DiagnoseRequest DiagnoseRequestThroughCdr(const json& request) {
  return ThroughCdr<idl::DiagnoseRequestPubSubType, idl::DiagnoseRequest>(
      request, [](idl::DiagnoseRequest& s) -> idl::DiagnoseRequestBody& { return s.body(); });
}
idl::DiagnoseReply DiagnoseReplyThroughCdr(const json& result) {
  return ThroughCdr<idl::DiagnoseReplyPubSubType, idl::DiagnoseReply>(
      result, [](idl::DiagnoseReply& s) -> idl::DiagnoseResultBody& { return s.result(); });
}
std::string Pointers(const idl::Envelope& envelope) {
  std::string out;
  for (const auto& extension : envelope.extensions()) out += extension.pointer() + " ";
  return out;
}
// The members the IDL documents as travelling in the envelope (idl/rdesign.idl, above
// DiagnoseRequestBody): `loop`, a logged run's source members that a frequency-response source
// lacks, and the result's `measured_estimate`. Everything else must be typed.
bool OnlyDocumentedExtensions(const idl::Envelope& envelope) {
  const std::set<std::string> logged_run = {"sample_time_s", "inputs", "outputs", "columns",
                                            "id", "start_s", "period_samples", "units"};
  for (const auto& extension : envelope.extensions()) {
    const std::string& pointer = extension.pointer();
    if (pointer == "/loop" || pointer == "/measured_estimate") continue;
    const std::string member = pointer.substr(pointer.rfind('/') + 1);
    if (pointer.rfind("/measured/", 0) == 0 && logged_run.count(member) > 0) continue;
    return false;
  }
  return true;
}

// Every diagnose example and the result computed from it in this process: through CDR and back
// each is the original document, and nothing of it rides in the envelope's value trees but the
// members the IDL documents as extensions.
TEST(IdlCodec, EveryDiagnoseExampleAndResultTravelsTypedAndExactThroughCdr) {
  const io::DesignKind* kind = io::FindDesignKind("diagnose");
  ASSERT_NE(kind, nullptr);
  // The examples name their data files relative to the repository root.
  const rdesign::testing::CurrentDirectory at_repository_root(RDESIGN_SOURCE_DIR);
  int checked = 0;
  int null_amplitudes = 0;
  for (const auto& entry : std::filesystem::directory_iterator("examples")) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("diagnose_", 0) != 0 || name.find(".request.json") == std::string::npos) {
      continue;
    }
    SCOPED_TRACE(name);
    auto request = io::ReadJsonFile(entry.path().string());
    ASSERT_TRUE(request.ok()) << request.status().ToString();
    const idl::DiagnoseRequest sent = DiagnoseRequestThroughCdr(*request);
    EXPECT_TRUE(OnlyDocumentedExtensions(sent.envelope())) << Pointers(sent.envelope());
    auto request_back = Decode(sent.body(), sent.envelope());
    ASSERT_TRUE(request_back.ok()) << request_back.status().ToString();
    EXPECT_EQ(request_back->dump(), request->dump());
    EXPECT_EQ(sent.body().nominal().type(), (*request)["nominal"]["type"].get<std::string>());
    EXPECT_EQ(sent.body().uncertainty().nominal_type().empty(), !request->contains("uncertainty"));

    auto result = kind->run(*request, RunControl());
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    const idl::DiagnoseReply reply = DiagnoseReplyThroughCdr(*result);
    EXPECT_TRUE(OnlyDocumentedExtensions(reply.envelope())) << Pointers(reply.envelope());
    auto result_back = Decode(reply.result(), reply.envelope());
    ASSERT_TRUE(result_back.ok()) << result_back.status().ToString();
    EXPECT_EQ(result_back->dump(), result->dump());
    // The typed fields hold the values themselves.
    const idl::DiagnoseResultBody& body = reply.result();
    EXPECT_EQ(body.verdict().effect(), (*result)["verdict"]["effect"].get<std::string>());
    ASSERT_EQ(body.ranking().size(), (*result)["ranking"].size());
    EXPECT_EQ(body.plot_data().heldout().size(), (*result)["plot_data"]["heldout"].size());
    ASSERT_FALSE(body.gap().channels().empty());
    for (const auto& channel : body.plot_data().channels()) {
      for (const auto& group : channel.groups()) null_amplitudes += group.amplitude().is_null();
    }
    // Typed fields are compact next to the same result as a value tree (GenericReply).
    idl::DiagnoseReply typed;
    Encode(*result, typed.result(), typed.envelope());
    idl::GenericReply tree;
    NoBody none;
    Encode(*result, none, tree.envelope());
    const uint32_t typed_bytes = idl::DiagnoseReplyPubSubType().getSerializedSizeProvider(&typed)();
    const uint32_t tree_bytes = idl::GenericReplyPubSubType().getSerializedSizeProvider(&tree)();
    std::printf("%s: result %zu B of JSON, %u B typed CDR, %u B as a value tree\n", name.c_str(),
                result->dump().size(), typed_bytes, tree_bytes);
    EXPECT_LT(2 * typed_bytes, tree_bytes);
    ++checked;
  }
  EXPECT_GE(checked, 4);
  // The Quanser data state no amplitude: its plot groups carry a typed null.
  EXPECT_GE(null_amplitudes, 1);
}

json DiagnoseExample(const std::string& name) {
  auto request = io::ReadJsonFile(std::string(RDESIGN_SOURCE_DIR) + "/examples/" + name);
  EXPECT_TRUE(request.ok()) << request.status().ToString();
  return request.ok() ? *request : json();
}

// A value of the wrong JSON type rides in the envelope unchanged, and the one validation (the
// registry's) then rejects the decoded document naming the value's JSON path.
TEST(IdlCodec, WrongTypedDiagnoseValueRoundTripsAndTheRegistryNamesItsPath) {
  struct Case {
    const char* example;
    const char* pointer;
    json value;
    const char* extension;  // where the value travels
    const char* path;       // what the registry reports
  };
  const Case cases[] = {
      {"diagnose_motor_rig_case018.request.json", "/uncertainty/relative", "3 %",
       "/uncertainty/relative", "$.uncertainty.relative"},
      {"diagnose_motor_rig_case018.request.json", "/options/gap_threshold_sigma", "four",
       "/options/gap_threshold_sigma", "$.options.gap_threshold_sigma"},
      {"diagnose_motor_rig_case018.request.json", "/measured/experiments/0/amplitude", "big",
       "/measured/experiments/0/amplitude", "$.measured.experiments[0].amplitude"},
      {"diagnose_stewart_rig_case016.request.json", "/nominal/legs/1/R", "13 ohm",
       "/nominal/legs/1/R", "$.nominal.legs[1].R"},
      {"diagnose_arm_rig_case017.request.json", "/nominal/modes", "two", "/nominal/modes",
       "$.nominal.modes"},
      {"diagnose_arm_rig_case017.request.json", "/nominal/type", "rigid_arm", "/nominal",
       "$.nominal.type"},
      {"diagnose_quanser_flexlink.request.json", "/measured/layout", 3, "/measured/layout",
       "$.measured.layout"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.example) + " " + c.pointer);
    json request = DiagnoseExample(c.example);
    request[json::json_pointer(c.pointer)] = c.value;
    const idl::DiagnoseRequest sent = DiagnoseRequestThroughCdr(request);
    bool found = false;
    for (const auto& extension : sent.envelope().extensions()) {
      found = found || extension.pointer() == c.extension;
    }
    EXPECT_TRUE(found) << Pointers(sent.envelope());
    auto back = Decode(sent.body(), sent.envelope());
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(back->dump(), request.dump());
    const Status validation = io::ValidateDesign("diagnose", *back);
    EXPECT_EQ(validation.code(), StatusCode::kInvalidArgument) << validation.ToString();
    EXPECT_EQ(validation.field_path(), c.path) << validation.ToString();
  }
}

// A logged run (timeseries/1) has no typed fields yet: its samples travel as extensions, and
// request and result come back exactly, so the service diagnoses what the client sent.
TEST(IdlCodec, DiagnoseRequestWithALoggedRunAndItsResultComeBackExactly) {
  json u = json::array(), y = json::array();
  for (int n = 0; n < 1200; ++n) {
    double input = 0.0;
    for (int k = 1; k < 60; k += 2) input += std::cos(2.0 * M_PI * k * n / 200.0 + 0.7 * k * k);
    u.push_back({input});
    y.push_back({0.0});
  }
  // y: the first-order lag y[n] = 0.8 y[n - 1] + 0.2 u[n - 1], in periodic steady state after
  // the first two periods (dropped by start_s).
  for (int n = 1; n < 1200; ++n) y[n][0] = 0.8 * y[n - 1][0].get<double>() + 0.2 * u[n - 1][0].get<double>();
  const json request = {
      {"nominal", {{"type", "transfer_function"}, {"num", {44.6}}, {"den", {1.0, 44.6}}}},
      {"measured",
       {{"format", "timeseries/1"},
        {"sample_time_s", 0.005},
        {"inputs", {"u"}},
        {"outputs", {"y"}},
        {"start_s", 2.0},
        {"experiments", {{{"id", "a"}, {"amplitude", 1.0}, {"u", u}, {"y", y}}}}}},
      {"options", {{"estimation", {{"method", "periodic"}}}}}};
  const idl::DiagnoseRequest sent = DiagnoseRequestThroughCdr(request);
  auto request_back = Decode(sent.body(), sent.envelope());
  ASSERT_TRUE(request_back.ok()) << request_back.status().ToString();
  EXPECT_EQ(request_back->dump(), request.dump());
  const io::DesignKind* kind = io::FindDesignKind("diagnose");
  ASSERT_NE(kind, nullptr);
  auto result = kind->run(*request_back, RunControl());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ASSERT_TRUE(result->contains("measured_estimate"));
  const idl::DiagnoseReply reply = DiagnoseReplyThroughCdr(*result);
  auto result_back = Decode(reply.result(), reply.envelope());
  ASSERT_TRUE(result_back.ok()) << result_back.status().ToString();
  EXPECT_EQ(result_back->dump(), result->dump());
}

TEST(IdlCodec, DiagnoseOneOfsTravelInTheirVariant) {
  // A matrix nominal; an array of sources: CSV text and a file with client-embedded content.
  const json tf_request = {
      {"version", 1},
      {"nominal",
       {{"type", "transfer_function"},
        {"matrix", {{{{"num", {1.0}}, {"den", {1.0, 2.0}}}}}},
        {"inputs", {"u"}},
        {"outputs", {"y"}}}},
      {"uncertainty", {{"relative", 0.05}}},
      {"measured",
       {{{"format", "csv"}, {"text", "1 2 3\n1.0 0.5 0.25\n0 -0.1 -0.2\n"}, {"amplitude", 0.5}},
        {{"file", "sweep.csv"}, {"content", "1,1,0\n2,0.5,-0.1\n"}}}},
      {"options",
       {{"effects", {"delay", "gain_error"}},
        {"split", {{"method", "random"}, {"seed", 3}}},
        {"min_snr", 2.5}}}};
  idl::DiagnoseRequestBody tf;
  idl::Envelope envelope;
  EXPECT_EQ(RoundTrip(tf_request, &tf, &envelope).dump(), tf_request.dump());
  EXPECT_TRUE(envelope.extensions().empty()) << Pointers(envelope);
  EXPECT_EQ(tf.nominal().type(), "transfer_function");
  ASSERT_EQ(tf.nominal().transfer_function().matrix().size(), 1u);
  EXPECT_EQ(tf.nominal().transfer_function().matrix()[0][0].den(), (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(tf.uncertainty().nominal_type(), "transfer_function");
  EXPECT_EQ(tf.uncertainty().transfer_function().relative(), 0.05);
  EXPECT_TRUE(tf.measured().is_array());
  ASSERT_EQ(tf.measured().sources().size(), 2u);
  EXPECT_FALSE(tf.measured().sources()[0].is_frd());
  EXPECT_EQ(tf.measured().sources()[0].data().amplitude(), 0.5);
  EXPECT_EQ(tf.measured().sources()[1].data().content(), "1,1,0\n2,0.5,-0.1\n");
  EXPECT_EQ(tf.options().split().seed(), 3);
  EXPECT_EQ(tf.options().effects(), (std::vector<std::string>{"delay", "gain_error"}));

  // A flexible arm with interval uncertainty and one frd/1 file source.
  const json arm_request = {
      {"nominal",
       {{"type", "flexible_arm"},
        {"arm",
         {{"EI", 2.0}, {"rho_a", 0.6}, {"length", 0.8}, {"tip_mass", 0.2}, {"hub_inertia", 0.02}}},
        {"modes", 2}}},
      {"uncertainty", {{"tip_mass", {0.18, 0.22}}, {"EI", {1.9, 2.1}}, {"grid_points", 5}}},
      {"measured", {{"file", "sweep.frd.json"}}}};
  idl::DiagnoseRequestBody arm;
  envelope = idl::Envelope();
  EXPECT_EQ(RoundTrip(arm_request, &arm, &envelope).dump(), arm_request.dump());
  EXPECT_TRUE(envelope.extensions().empty()) << Pointers(envelope);
  EXPECT_EQ(arm.nominal().flexible_arm().arm().hub_inertia(), 0.02);
  EXPECT_EQ(arm.uncertainty().flexible_arm().grid_points(), 5);
  EXPECT_FALSE(arm.measured().is_array());
  EXPECT_EQ(arm.measured().sources()[0].data().file(), "sweep.frd.json");

  // Without a typed nominal nothing says which form the uncertainty has: it travels whole.
  json no_nominal = arm_request;
  no_nominal.erase("nominal");
  idl::DiagnoseRequestBody untyped;
  envelope = idl::Envelope();
  EXPECT_EQ(RoundTrip(no_nominal, &untyped, &envelope).dump(), no_nominal.dump());
  ASSERT_EQ(envelope.extensions().size(), 1u);
  EXPECT_EQ(envelope.extensions()[0].pointer(), "/uncertainty");
}

TEST(IdlCodec, DiagnoseDiscriminatorsThatNameNoVariantAreInvalidArgument) {
  idl::DiagnoseRequestBody nominal;
  nominal.nominal().type("rigid_arm");
  auto decoded = Decode(nominal, idl::Envelope());
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().field_path(), "$.nominal.type");

  idl::DiagnoseRequestBody uncertainty;
  uncertainty.uncertainty().nominal_type("rigid_arm");
  decoded = Decode(uncertainty, idl::Envelope());
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().field_path(), "$.uncertainty");

  idl::DiagnoseRequestBody measured;
  measured.measured().is_array(false);
  measured.measured().sources().resize(2);
  decoded = Decode(measured, idl::Envelope());
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().field_path(), "$.measured");
}

// c1 = 0 leaves the weighting result without a unified weight: its blocks are null, typed.
TEST(IdlCodec, NullWeightBlocksAreTypedNulls) {
  const json result = {{"c1", 0.0},
                       {"Wc", nullptr},
                       {"Wc_overbound_db", nullptr},
                       {"Wtm", nullptr},
                       {"Wc_summary", "c1 = 0: the bound is the constant b'"},
                       {"baseline", {{"Wc", nullptr}, {"Wc_summary", "c1 = 0"}}}};
  idl::WeightingResultBody body;
  idl::Envelope envelope;
  EXPECT_EQ(RoundTrip(result, &body, &envelope).dump(), result.dump());
  EXPECT_TRUE(envelope.extensions().empty()) << Pointers(envelope);
  EXPECT_TRUE(body.Wc().is_null());
  EXPECT_TRUE(body.Wtm().is_null());
  EXPECT_TRUE(body.baseline().Wc().is_null());
  EXPECT_EQ(body.Wc_summary(), "c1 = 0: the bound is the constant b'");
  // A value that is neither null nor the block's object still travels unchanged.
  json odd = result;
  odd["Wc"] = "none";
  envelope = idl::Envelope();
  EXPECT_EQ(RoundTrip(odd, &body, &envelope).dump(), odd.dump());
  ASSERT_EQ(envelope.extensions().size(), 1u);
  EXPECT_EQ(envelope.extensions()[0].pointer(), "/Wc");
}

TEST(IdlCodec, PlacementGravitySlopeScanAndSimulationErrorAreTyped) {
  auto request = io::ReadJsonFile(std::string(RDESIGN_SOURCE_DIR) +
                                  "/examples/placement_lab_arm.request.json");
  ASSERT_TRUE(request.ok());
  (*request)["verification"]["gravity_slope_scan"] = true;
  const auto sent = ThroughCdr<idl::PlacementRequestPubSubType, idl::PlacementRequest>(
      *request, [](idl::PlacementRequest& s) -> idl::PlacementRequestBody& { return s.body(); });
  EXPECT_TRUE(sent.body().verification().gravity_slope_scan());
  for (const auto& extension : sent.envelope().extensions()) {
    EXPECT_NE(extension.pointer().rfind("/verification", 0), 0u) << extension.pointer();
  }
  auto request_back = Decode(sent.body(), sent.envelope());
  ASSERT_TRUE(request_back.ok());
  EXPECT_EQ(request_back->dump(), request->dump());

  auto result = io::FindDesignKind("placement")->run(*request_back, RunControl());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ASSERT_TRUE((*result)["verification"].contains("gravity_slope_scan"));
  const auto reply = ThroughCdr<idl::PlacementReplyPubSubType, idl::PlacementReply>(
      *result, [](idl::PlacementReply& s) -> idl::PlacementResultBody& { return s.result(); });
  EXPECT_TRUE(reply.envelope().extensions().empty()) << Pointers(reply.envelope());
  const idl::GravitySlopeScan& scan = reply.result().verification().gravity_slope_scan();
  EXPECT_GT(scan.h_local().size(), 1u);
  EXPECT_EQ(scan.abscissa().size(), scan.h_local().size());
  // The 1 m lab arm is stable for every local slope (README).
  EXPECT_TRUE(scan.stable_for_every_local_slope());
  EXPECT_LT(scan.worst_abscissa(), 0.0);
  auto result_back = Decode(reply.result(), reply.envelope());
  ASSERT_TRUE(result_back.ok());
  EXPECT_EQ(result_back->dump(), result->dump());

  // A simulation that fails reports its error in a typed field too: the same strip 3 m long
  // leans on the secant and diverges near the horizontal (tests/placement/placement_json_test).
  json strip = *request;
  strip["arm"]["length"] = 3.0;
  strip["arm"]["hub_inertia"] = 0.05;
  strip["tip_mass_range"] = {0.0999, 0.1001};
  strip["design"] = {{"max_pole_modulus", 60.0}};
  strip["verification"] = {{"samples", 50}};
  strip["simulation"] = {{"duration", 2.0}, {"theta_initial", -0.05}, {"extra_modes", 0}};
  auto failed = io::FindDesignKind("placement")->run(strip, RunControl());
  ASSERT_TRUE(failed.ok()) << failed.status().ToString();
  ASSERT_TRUE((*failed)["simulation"].contains("error")) << (*failed)["simulation"].dump();
  // The scan is on by default.
  ASSERT_TRUE((*failed)["verification"].contains("gravity_slope_scan"));
  const auto failed_reply = ThroughCdr<idl::PlacementReplyPubSubType, idl::PlacementReply>(
      *failed, [](idl::PlacementReply& s) -> idl::PlacementResultBody& { return s.result(); });
  EXPECT_TRUE(failed_reply.envelope().extensions().empty()) << Pointers(failed_reply.envelope());
  EXPECT_NE(failed_reply.result().simulation().error().find("diverged"), std::string::npos);
  EXPECT_FALSE(
      failed_reply.result().verification().gravity_slope_scan().stable_for_every_local_slope());
  // Theorem 2 holds on no payload interval of this strip: a typed null.
  EXPECT_TRUE((*failed)["verification"]["theorem2_payload_range"].is_null());
  EXPECT_TRUE(failed_reply.result().verification().theorem2_payload_range().is_null());
  auto failed_back = Decode(failed_reply.result(), failed_reply.envelope());
  ASSERT_TRUE(failed_back.ok());
  EXPECT_EQ(failed_back->dump(), failed->dump());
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
    body.measured().sources().resize(1);
    body.measured().sources()[0].is_frd(true);
    body.measured().sources()[0].frd().experiments().push_back(experiment);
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
  good.measured().sources().resize(1);
  good.measured().sources()[0].is_frd(true);
  good.measured().sources()[0].frd().experiments().push_back(experiment);
  auto decoded = Decode(good, {});
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ((*decoded)["measured"]["experiments"][0]["re"],
            json::parse("[[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]]"));
}

// The shape of the fuzzer's sample that once made the decoder allocate > 2 GiB, through the
// CDR path: a serialized DiagnoseRequest whose Array3 sizes (2^20 cubed) do not describe its
// six values. Built here, so the test follows the IDL; tests/fuzz/corpus/idl/
// oom_array3_diagnose.cdr holds the same sample (selector byte 2) as a seed for the fuzzer.
TEST(IdlCodec, ASerializedArray3WhoseSizesDoNotDescribeItsValuesIsRefusedWithItsFieldPath) {
  idl::DiagnoseRequest sent;
  idl::FrdExperiment experiment;
  experiment.re().n0(1u << 20);
  experiment.re().n1(1u << 20);
  experiment.re().n2(1u << 20);
  experiment.re().values({1.0, 2.0, 3.0, 4.0, 5.0, 6.0});
  sent.body().measured().sources().resize(1);
  sent.body().measured().sources()[0].is_frd(true);
  sent.body().measured().sources()[0].frd().experiments().push_back(experiment);
  idl::DiagnoseRequestPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sent)());
  ASSERT_TRUE(type.serialize(&sent, &payload));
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
