// rdesign-cyclone's JSON <-> Cyclone sample mapping (clients/cyclone/typed_json.h), without
// network traffic: the request envelope gives back exactly the document (number types too),
// typed members decode by the codec's shape rules, and malformed samples or envelopes are
// INVALID_ARGUMENT at their JSON path, never a crash.
#include <gtest/gtest.h>
#include <stdlib.h>

#include "cyclone_client.h"
#include "rdesign/io/json_cursor.h"
#include "typed_json.h"

namespace rdesign::cyclone {
namespace {

using nlohmann::json;

class CycloneTypedJsonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Loopback only, no peers: this test talks to nobody.
    setenv("CYCLONEDDS_URI",
           "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
           "<AllowMulticast>false</AllowMulticast></General>",
           1);
    participant_ = Entity(dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr));
    ASSERT_GT(participant_.get(), 0) << dds_strretcode(participant_.get());
  }
  const TypeLayout::Member& Member(const dds_topic_descriptor_t& descriptor, const char* topic,
                                   const char* name) {
    topics_.emplace_back(
        dds_create_topic(participant_.get(), &descriptor, topic, nullptr, nullptr));
    auto library = TypeLibrary::ForTopic(topics_.back().get(), descriptor);
    EXPECT_TRUE(library.ok()) << library.status().ToString();
    libraries_.push_back(std::move(*library));
    return *libraries_.back()->RootMember(name);
  }

  Entity participant_;
  std::vector<Entity> topics_;
  std::vector<std::unique_ptr<TypeLibrary>> libraries_;
};

TEST_F(CycloneTypedJsonTest, TheRequestEnvelopeCarriesTheDocumentExactly) {
  auto request =
      io::ReadJsonFile(std::string(RDESIGN_SOURCE_DIR) + "/examples/weighting_paper.request.json");
  ASSERT_TRUE(request.ok()) << request.status().ToString();
  json document = *request;
  document["extras"] = {{"negative", -3},
                        {"unsigned", 18446744073709551615ull},
                        {"float", 1.0},
                        {"null", nullptr},
                        {"a/b~c", true},
                        {"empty", json::object()},
                        {"nested", {{1, 2.5}, json::array()}}};
  EnvelopeForDocument envelope(document);
  auto decoded = ApplyEnvelope(json::object(), envelope.envelope());
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ(decoded->dump(), document.dump());
}

TEST_F(CycloneTypedJsonTest, TypedMembersFollowTheCodecsShapes) {
  const TypeLayout::Member& result =
      Member(rdesign_idl_PlacementReply_desc, "placement_reply", "result");
  rdesign_idl_PlacementReply reply{};
  rdesign_idl_Complex poles[2] = {{-1.5, 2.0}, {-3.0, 0.0}};
  reply.result.poles._buffer = poles;
  reply.result.poles._length = reply.result.poles._maximum = 2;
  reply.result.version = 1;
  reply.result.design.iterations = -2;
  reply.result.verification.theorem2_payload_range.is_null = true;
  reply.result.verification.stable_payload_range.hi = 0.25;
  char key[] = "poles", value[] = "the closed-loop poles";
  rdesign_idl_StringEntry entry{key, value};
  reply.result.interpretation.entries._buffer = &entry;
  reply.result.interpretation.entries._length = reply.result.interpretation.entries._maximum = 1;
  auto decoded = DecodeSample(*result.type, reinterpret_cast<const char*>(&reply) + result.offset);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ((*decoded)["poles"].dump(), "[[-1.5,2.0],[-3.0,0.0]]");
  EXPECT_TRUE((*decoded)["version"].is_number_unsigned());
  EXPECT_EQ((*decoded)["design"]["iterations"], -2);
  EXPECT_TRUE((*decoded)["verification"]["theorem2_payload_range"].is_null());
  EXPECT_EQ((*decoded)["verification"]["stable_payload_range"]["hi"], 0.25);
  EXPECT_EQ((*decoded)["interpretation"].dump(), R"({"poles":"the closed-loop poles"})");
  EXPECT_EQ((*decoded)["schema"], "");  // a NULL string is the empty string
}

TEST_F(CycloneTypedJsonTest, AnArray3WhoseSizesDoNotFitItsValuesIsRefusedAtItsPath) {
  const TypeLayout::Member& body =
      Member(rdesign_idl_WeightingRequest_desc, "weighting_request", "body");
  rdesign_idl_WeightingRequest request{};
  rdesign_idl_FrdExperiment experiment{};
  double values[1] = {1.0};
  experiment.re.n0 = 2;
  experiment.re.n1 = experiment.re.n2 = 1;
  experiment.re.values._buffer = values;
  experiment.re.values._length = experiment.re.values._maximum = 1;
  request.body.experiments.experiments._buffer = &experiment;
  request.body.experiments.experiments._length = request.body.experiments.experiments._maximum = 1;
  auto decoded = DecodeSample(*body.type, reinterpret_cast<const char*>(&request) + body.offset);
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().field_path(), "$.experiments.experiments[0].re");
  // Sizes whose product wraps around 2^64 are refused too, not built.
  experiment.re.n0 = experiment.re.n1 = experiment.re.n2 = 0xffffffffu;
  decoded = DecodeSample(*body.type, reinterpret_cast<const char*>(&request) + body.offset);
  ASSERT_FALSE(decoded.ok());
  EXPECT_NE(decoded.status().message().find("exceeds the value count"), std::string::npos)
      << decoded.status().message();
}

TEST_F(CycloneTypedJsonTest, MalformedEnvelopesAreRefusedAtTheirPath) {
  const json document = {{"a", {{"b", 1}}}, {"list", {1, 2}}};
  {
    char pointer[] = "/missing/b";
    char* absent[] = {pointer};
    rdesign_idl_Envelope envelope{};
    envelope.absent._buffer = absent;
    envelope.absent._length = envelope.absent._maximum = 1;
    auto applied = ApplyEnvelope(document, envelope);
    ASSERT_FALSE(applied.ok());
    EXPECT_EQ(applied.status().field_path(), "$.missing.b");
  }
  const auto with_extension = [&](const char* at, std::uint32_t child_count) {
    char empty[] = "";
    rdesign_idl_ValueNode node{};
    node.key = node.string_value = empty;
    node.kind = child_count > 0 ? rdesign_idl_VALUE_ARRAY : rdesign_idl_VALUE_BOOL;
    node.child_count = child_count;
    rdesign_idl_Extension extension{};
    extension.pointer = const_cast<char*>(at);
    extension.value._buffer = &node;
    extension.value._length = extension.value._maximum = 1;
    rdesign_idl_Envelope envelope{};
    envelope.extensions._buffer = &extension;
    envelope.extensions._length = envelope.extensions._maximum = 1;
    return ApplyEnvelope(document, envelope);
  };
  EXPECT_EQ(with_extension("/a/b", 3).status().field_path(), "$.a.b");      // 3 children, 0 nodes
  EXPECT_EQ(with_extension("/a/b/c", 0).status().field_path(), "$.a.b.c");  // under a scalar
  EXPECT_EQ(with_extension("/list/7", 0).status().field_path(), "$.list[7]");
  EXPECT_EQ(with_extension("no-slash", 0).status().code(), StatusCode::kInvalidArgument);
  auto placed = with_extension("/list/1", 0);
  ASSERT_TRUE(placed.ok()) << placed.status().ToString();
  EXPECT_EQ(placed->dump(), R"({"a":{"b":1},"list":[1,false]})");
}

}  // namespace
}  // namespace rdesign::cyclone
