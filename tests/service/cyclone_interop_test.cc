// A client of another DDS vendor: rdesign-cyclone (Cyclone DDS, its own idlc types) talks to a
// real rdesignd (Fast DDS) over loopback UDP and gets, for a placement and a weighting request,
// the result that the Fast DDS client (rdesign) gets from the same instance and that --local
// computes, timings aside. A request the service refuses is refused the same way for both.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "rdesign/io/json_cursor.h"
#include "service/process.h"

namespace rdesign::testing {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

const std::string kBin = std::string(RDESIGN_BINARY_DIR) + "/bin/";
const std::string kSource = std::string(RDESIGN_SOURCE_DIR) + "/";
const std::string kProfiles = kSource + "deploy/rdesign-dds-profiles.xml";

int TestDomain() { return 10 + static_cast<int>(getpid() % 200); }

// Cyclone's side of the rdesign_udp profile: UDP on loopback only, no multicast, discovery by
// unicast to 127.0.0.1 (Fast DDS's participants there are found by probing their ports).
constexpr const char* kCycloneUdpLoopback =
    "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>";

// The result without the fields that measure time.
json WithoutTimings(json result) {
  result.erase("timing_ms");
  return result;
}

class CycloneInteropTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = "/tmp/rdesign-cyclone-interop-test-" + std::to_string(getpid());
    std::filesystem::remove_all(root_);
    std::filesystem::create_directories(root_);
    daemon_ = Process({kBin + "rdesignd", "--instance-id", "fastdds", "--status-period-ms", "200"},
                      Env(), Path("rdesignd.log"));
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  std::map<std::string, std::string> Env() const {
    return {{"RDESIGN_DOMAIN", std::to_string(TestDomain())},
            {"RDESIGN_DDS_PROFILE", "rdesign_udp"},
            {"RDESIGN_DDS_PROFILES_FILE", kProfiles},
            {"CYCLONEDDS_URI", kCycloneUdpLoopback}};
  }
  std::string Path(const std::string& name) const { return (root_ / name).string(); }

  // rdesign-cyclone, rdesign (Fast DDS, same instance) and rdesign --local on one request.
  struct Runs {
    RunResult cyclone, fastdds, local;
  };
  Runs RunAll(const std::string& kind, const std::string& request, const std::string& name) {
    Runs runs;
    runs.cyclone = rdesign::testing::Run(
        {kBin + "rdesign-cyclone", kind, request, "--output", Path(name + ".cyclone"), "--instance",
         "fastdds", "--timeout", "240"},
        Env(), 300s);
    runs.fastdds = rdesign::testing::Run(
        {kBin + "rdesign", kind, request, "--output", Path(name + ".fastdds"), "--instance",
         "fastdds", "--timeout", "240", "--no-artifacts", "--no-progress"},
        Env(), 300s);
    runs.local = rdesign::testing::Run({kBin + "rdesign", kind, request, "--local", "--output",
                                        Path(name + ".local"), "--no-artifacts"},
                                       Env(), 300s);
    return runs;
  }
  void ExpectSameResults(const std::string& kind, const std::string& example) {
    SCOPED_TRACE(example);
    const Runs runs = RunAll(kind, kSource + "examples/" + example, kind);
    ASSERT_EQ(runs.cyclone.exit_code, 0) << runs.cyclone.err << "\n" << daemon_.Log();
    ASSERT_EQ(runs.fastdds.exit_code, 0) << runs.fastdds.err;
    ASSERT_EQ(runs.local.exit_code, 0) << runs.local.err;
    EXPECT_NE(runs.cyclone.err.find("answered by fastdds"), std::string::npos) << runs.cyclone.err;
    auto cyclone = io::ReadJsonFile(Path(kind + ".cyclone"));
    auto fastdds = io::ReadJsonFile(Path(kind + ".fastdds"));
    auto local = io::ReadJsonFile(Path(kind + ".local"));
    ASSERT_TRUE(cyclone.ok() && fastdds.ok() && local.ok());
    ASSERT_TRUE(cyclone->contains("timing_ms"));  // the result itself, not an error document
    // dump(): the same keys, values and JSON number types.
    EXPECT_EQ(WithoutTimings(*cyclone).dump(), WithoutTimings(*fastdds).dump());
    EXPECT_EQ(WithoutTimings(*cyclone).dump(), WithoutTimings(*local).dump());
  }

  std::filesystem::path root_;
  Process daemon_;
};

TEST_F(CycloneInteropTest, PlacementReplyEqualsTheFastDdsClientsAndLocal) {
  ExpectSameResults("placement", "placement_modal_min_gain.request.json");
  EXPECT_TRUE(daemon_.running()) << daemon_.Log();
}

TEST_F(CycloneInteropTest, WeightingReplyEqualsTheFastDdsClientsAndLocal) {
  ExpectSameResults("weighting", "weighting_paper.request.json");
  EXPECT_TRUE(daemon_.running()) << daemon_.Log();
}

TEST_F(CycloneInteropTest, ARefusedRequestIsRefusedAlikeNamingTheField) {
  auto request = io::ReadJsonFile(kSource + "examples/placement_modal_min_gain.request.json");
  ASSERT_TRUE(request.ok());
  (*request)["verification"]["samples"] = "many";
  const std::string path = Path("bad.request.json");
  std::ofstream(path) << request->dump(2);
  const Runs runs = RunAll("placement", path, "bad");
  EXPECT_NE(runs.local.exit_code, 0);
  EXPECT_EQ(runs.cyclone.exit_code, runs.local.exit_code) << runs.cyclone.err;
  EXPECT_EQ(runs.fastdds.exit_code, runs.local.exit_code) << runs.fastdds.err;
  EXPECT_NE(runs.cyclone.err.find("$.verification.samples"), std::string::npos) << runs.cyclone.err;
  EXPECT_FALSE(std::filesystem::exists(Path("bad.cyclone")));
  EXPECT_TRUE(daemon_.running()) << daemon_.Log();
}

}  // namespace
}  // namespace rdesign::testing
