// A request must not make rdesignd read the service host's files (docs/security.md): the real
// rdesignd refuses `{"file": PATH}` data references unless started with --data-dir, then reads
// only what resolves inside it; the rdesign client embeds the files it names, so a remote
// request gives the --local result. Real processes over loopback UDP, one domain per process.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "common/service_client.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "service/process.h"

namespace rdesign::testing {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

const std::string kBin = std::string(RDESIGN_BINARY_DIR) + "/bin/";
const std::string kProfiles = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";

int TestDomain() { return 10 + static_cast<int>(getpid() % 200); }

// Gain and phase of 20 / (s (0.05 s + 1)) at six frequencies (rows: omega, gain, phase).
constexpr const char* kSweepCsv =
    "1,2,4,8,16,32\n20,5,1.2,0.3,0.07,0.015\n-1.6,-1.7,-1.8,-1.9,-2.2,-2.5\n";

// A diagnose request whose measured data are the CSV file `file`.
json RequestWithFile(const std::string& file) {
  json request;
  request["nominal"] = {{"type", "transfer_function"}, {"num", {20.0}}, {"den", {0.05, 1.0, 0.0}}};
  request["measured"] = {{"format", "csv"}, {"file", file}};
  return request;
}

class DataFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = "/tmp/rdesign-data-files-test-" + std::to_string(getpid());
    std::filesystem::remove_all(root_);
    std::filesystem::create_directories(root_ / "data");
    std::filesystem::create_directories(root_ / "outside");
    std::ofstream(root_ / "data" / "sweep.csv") << kSweepCsv;
    std::ofstream(root_ / "outside" / "secret.csv") << kSweepCsv;
    std::filesystem::create_symlink(root_ / "outside" / "secret.csv", root_ / "data" / "link.csv");
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  std::map<std::string, std::string> Env() const {
    return {{"RDESIGN_DOMAIN", std::to_string(TestDomain())},
            {"RDESIGN_DDS_PROFILE", "rdesign_udp"},
            {"RDESIGN_DDS_PROFILES_FILE", kProfiles}};
  }
  Process StartDaemon(const std::string& instance_id, std::vector<std::string> args = {}) {
    std::vector<std::string> argv = {kBin + "rdesignd", "--instance-id", instance_id,
                                     "--status-period-ms", "200"};
    argv.insert(argv.end(), args.begin(), args.end());
    return Process(argv, Env(), (root_ / (instance_id + ".log")).string());
  }
  std::unique_ptr<client::ServiceClient> Client(const std::string& target) {
    client::ClientOptions options;
    options.dds.domain = TestDomain();
    options.dds.profile = "rdesign_udp";
    options.dds.profiles_file = kProfiles;
    options.target_instance = target;
    options.failover_timeout_s = 20;
    options.kinds = {"diagnose"};
    auto created = client::ServiceClient::Create(options);
    EXPECT_TRUE(created.ok()) << created.status().ToString();
    return created.ok() ? std::move(*created) : nullptr;
  }
  client::CallResult Call(client::ServiceClient& client, const json& request) {
    client::CallOptions call;
    call.timeout_s = 60;
    return client.Call("diagnose", request, call);
  }
  std::string Path(const std::string& relative) const { return (root_ / relative).string(); }

  std::filesystem::path root_;
};

TEST_F(DataFilesTest, WithoutADataDirectoryTheServiceRefusesEveryFileReference) {
  Process daemon = StartDaemon("nodir");
  auto client = Client("nodir");
  ASSERT_NE(client, nullptr);
  ASSERT_TRUE(client->WaitForInstance("diagnose", 15s)) << daemon.Log();
  // A readable, valid data file: the request is refused, not computed from the host's file.
  for (const std::string& file : {std::string("/etc/passwd"), Path("data/sweep.csv")}) {
    SCOPED_TRACE(file);
    const client::CallResult reply = Call(*client, RequestWithFile(file));
    EXPECT_EQ(reply.status.code(), StatusCode::kInvalidArgument) << reply.status.ToString();
    EXPECT_EQ(reply.status.field_path(), "$.measured.file");
    EXPECT_NE(reply.status.message().find("reads no data files"), std::string::npos)
        << reply.status.message();
    EXPECT_EQ(reply.status.message().find("root:"), std::string::npos);
  }
  json in_array = RequestWithFile("");
  in_array["measured"] = json::array(
      {{{"format", "csv"}, {"text", kSweepCsv}}, {{"format", "csv"}, {"file", "/etc/passwd"}}});
  const client::CallResult reply = Call(*client, in_array);
  EXPECT_EQ(reply.status.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(reply.status.field_path(), "$.measured[1].file");
  EXPECT_TRUE(daemon.running()) << daemon.Log();
}

TEST_F(DataFilesTest, WithADataDirectoryOnlyFilesThatResolveInsideItAreRead) {
  Process daemon = StartDaemon("withdir", {"--data-dir", Path("data")});
  auto client = Client("withdir");
  ASSERT_NE(client, nullptr);
  ASSERT_TRUE(client->WaitForInstance("diagnose", 15s)) << daemon.Log();
  auto expected = io::RunDesign("diagnose", RequestWithFile("sweep.csv"), [this] {
    RunControl control;
    control.data_files = DataFileAccess::InsideDirectory(Path("data"));
    return control;
  }());
  ASSERT_TRUE(expected.ok()) << expected.status().ToString();
  const client::CallResult inside = Call(*client, RequestWithFile("sweep.csv"));
  ASSERT_TRUE(inside.status.ok()) << inside.status.ToString() << "\n" << daemon.Log();
  EXPECT_EQ(inside.result.dump(), expected->dump());
  EXPECT_EQ(inside.result["measured_source"], "sweep.csv");
  for (const std::string& escape : {std::string("../outside/secret.csv"), std::string("link.csv"),
                                    Path("outside/secret.csv"), std::string("/etc/passwd")}) {
    SCOPED_TRACE(escape);
    const client::CallResult reply = Call(*client, RequestWithFile(escape));
    EXPECT_EQ(reply.status.code(), StatusCode::kInvalidArgument) << reply.status.ToString();
    EXPECT_EQ(reply.status.field_path(), "$.measured.file");
    EXPECT_NE(reply.status.message().find("inside the service's data directory"), std::string::npos)
        << reply.status.message();
  }
  EXPECT_TRUE(daemon.running()) << daemon.Log();
}

TEST_F(DataFilesTest, RdesignSendsTheFileItNamesAndGetsTheLocalResult) {
  Process daemon = StartDaemon("cli");  // no --data-dir: it reads no file itself
  const std::string request_path = Path("diagnose.request.json");
  std::ofstream(request_path) << RequestWithFile(Path("outside/secret.csv")).dump(2);
  const std::string local_out = Path("local.json");
  const std::string remote_out = Path("remote.json");
  const RunResult local =
      rdesign::testing::Run({kBin + "rdesign", "diagnose", request_path, "--local", "--output",
                             local_out, "--no-artifacts"},
                            Env(), 120s);
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const RunResult remote = rdesign::testing::Run(
      {kBin + "rdesign", "diagnose", request_path, "--instance", "cli", "--output", remote_out,
       "--no-artifacts", "--no-progress", "--timeout", "60"},
      Env(), 120s);
  ASSERT_EQ(remote.exit_code, 0) << remote.err << "\n" << daemon.Log();
  EXPECT_NE(remote.err.find("answered by cli"), std::string::npos) << remote.err;
  auto a = io::ReadJsonFile(local_out);
  auto b = io::ReadJsonFile(remote_out);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(b->dump(), a->dump());
  EXPECT_EQ((*b)["measured_source"], Path("outside/secret.csv"));

  // A file the client cannot read fails as --local fails, at the same path.
  std::ofstream(request_path) << RequestWithFile(Path("outside/missing.csv")).dump(2);
  const RunResult local_missing = rdesign::testing::Run(
      {kBin + "rdesign", "diagnose", request_path, "--local", "--output", local_out}, Env(), 60s);
  const RunResult remote_missing =
      rdesign::testing::Run({kBin + "rdesign", "diagnose", request_path, "--instance", "cli",
                             "--output", remote_out, "--timeout", "60"},
                            Env(), 60s);
  EXPECT_NE(local_missing.exit_code, 0);
  EXPECT_EQ(remote_missing.exit_code, local_missing.exit_code) << remote_missing.err;
  EXPECT_EQ(remote_missing.err, local_missing.err);
  EXPECT_NE(local_missing.err.find("$.measured.file"), std::string::npos) << local_missing.err;
}

}  // namespace
}  // namespace rdesign::testing
