// Idempotency across a crash (issue 4): the real rdesignd-test with --state-dir, SIGKILLed and
// started again on the same directory, answers a retried request id from its journal (the
// same result, from_cache = true, nothing computed), while the replies that must be computed
// again (RESOURCE_EXHAUSTED, SHUTTING_DOWN) are. Over loopback UDP (the journal does not
// depend on the transport); one DDS domain per test process.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <future>
#include <regex>
#include <set>
#include <thread>

#include "common/service_client.h"
#include "service/process.h"

namespace rdesign::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

const std::string kTestDaemon = std::string(RDESIGN_BINARY_DIR) + "/tests/rdesignd-test";

int TestDomain() { return 10 + static_cast<int>((getpid() + 97) % 200); }

json Sleep(double value, double sleep_ms) {
  return {{"value", value}, {"sleep_ms", sleep_ms}, {"payload", {0.1, 1.0 / 3.0, -2.5e-7}}};
}

class RestartJournalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    work_ = fs::temp_directory_path() /
            ("rdesign-restart-journal-" + std::to_string(getpid()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(work_);
    fs::create_directories(work_);
    state_dir_ = (work_ / "state").string();
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);
  }
  std::map<std::string, std::string> Env() const {
    return {{"RDESIGN_DOMAIN", std::to_string(TestDomain())},
            {"RDESIGN_DDS_PROFILE", "rdesign_udp"},
            {"RDESIGN_DDS_PROFILES_FILE",
             std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml"}};
  }
  Process StartDaemon(const std::string& instance_id, std::vector<std::string> args = {}) {
    std::vector<std::string> argv = {kTestDaemon, "--instance-id",      instance_id, "--state-dir",
                                     state_dir_,  "--status-period-ms", "200"};
    argv.insert(argv.end(), args.begin(), args.end());
    return Process(argv, Env(),
                   (work_ / (instance_id + "-" + std::to_string(++daemons_) + ".log")).string());
  }
  // A client of one instance, with a fixed client id: a retry after the restart is the same
  // (client id, request id) as the first send.
  std::unique_ptr<client::ServiceClient> Client(const std::string& target) {
    client::ClientOptions options;
    options.dds.domain = TestDomain();
    options.dds.profile = "rdesign_udp";
    options.dds.profiles_file =
        std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
    options.client_id = "journal-client-" + std::to_string(getpid());
    options.target_instance = target;
    options.failover_timeout_s = 20;
    options.kinds = {"test_sleep"};
    auto created = client::ServiceClient::Create(options);
    EXPECT_TRUE(created.ok()) << created.status().ToString();
    if (!created.ok()) return nullptr;
    EXPECT_TRUE((*created)->WaitForInstance("test_sleep", 20s)) << target;
    return std::move(*created);
  }
  std::optional<idl::ServiceStatus> StatusOf(client::ServiceClient& c, const std::string& id,
                                             std::function<bool(const idl::ServiceStatus&)> until) {
    const auto end = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < end) {
      for (const auto& instance : c.Instances()) {
        if (instance.status.instance_id() == id && until(instance.status)) return instance.status;
      }
      std::this_thread::sleep_for(20ms);
    }
    return std::nullopt;
  }
  static void Kill(Process& daemon) {
    daemon.Signal(SIGKILL);
    ASSERT_TRUE(daemon.Wait(5s));
  }

  fs::path work_;
  std::string state_dir_;
  int daemons_ = 0;
};

TEST_F(RestartJournalTest, RetryAfterSigkillAndRestartIsAnsweredFromTheJournalComputingNothing) {
  client::CallOptions call;
  call.request_id = 777001;
  client::CallResult first;
  {
    Process daemon = StartDaemon("first");
    auto client = Client("first");
    ASSERT_TRUE(client);
    first = client->Call("test_sleep", Sleep(3, 5), call);
    ASSERT_TRUE(first.status.ok()) << first.status.ToString();
    EXPECT_FALSE(first.header.from_cache());
    client.reset();
    Kill(daemon);  // no clean stop: whatever was not on disk is gone
  }
  Process restarted = StartDaemon("second");
  auto client = Client("second");
  ASSERT_TRUE(client);
  const client::CallResult retry = client->Call("test_sleep", Sleep(3, 5), call);
  ASSERT_TRUE(retry.status.ok()) << retry.status.ToString();
  EXPECT_TRUE(retry.header.from_cache());
  EXPECT_EQ(retry.header.instance_id(), "second");
  // The very same result, timing_ms included: a recomputation would have its own timing.
  EXPECT_EQ(retry.result.dump(), first.result.dump());
  EXPECT_EQ(retry.header.timings().run_ms(), first.header.timings().run_ms());
  auto status = StatusOf(*client, "second", [](const auto& s) { return s.cache_hits() == 1; });
  ASSERT_TRUE(status) << restarted.Log();
  EXPECT_EQ(status->served_ok(), 0u);  // computed nothing
  EXPECT_EQ(status->served_error(), 0u);
  EXPECT_EQ(status->received(), 1u);
  EXPECT_NE(restarted.Log().find("event=journal_replayed"), std::string::npos);
  EXPECT_NE(restarted.Log().find("records=1 kept=1"), std::string::npos) << restarted.Log();
  // The same request id with another request is not a retry: refused, not the old reply.
  const client::CallResult reused = client->Call("test_sleep", Sleep(99, 5), call);
  EXPECT_EQ(reused.status.code(), StatusCode::kInvalidArgument) << reused.status.ToString();
  EXPECT_EQ(reused.status.field_path(), "$.header.request_id");
  EXPECT_FALSE(reused.header.from_cache());
  // A new request id is computed as usual.
  const client::CallResult fresh = client->Call("test_sleep", Sleep(4, 1));
  ASSERT_TRUE(fresh.status.ok()) << fresh.status.ToString();
  EXPECT_FALSE(fresh.header.from_cache());
  EXPECT_EQ(fresh.result["doubled"], 8.0);
}

// (client, request) of every reply the instance computed (not from its cache), from its log.
std::set<std::string> ComputedReplies(const std::string& log) {
  static const std::regex line(
      R"(event=reply kind=\S+ client=(\S+) request=(\d+) .* cached=false)");
  std::set<std::string> out;
  for (auto it = std::sregex_iterator(log.begin(), log.end(), line); it != std::sregex_iterator();
       ++it) {
    out.insert((*it)[1].str() + "#" + (*it)[2].str());
  }
  return out;
}

TEST_F(RestartJournalTest, SigkillMidRunNeverComputesAgainARequestWhoseReplyWasWritten) {
  Process daemon = StartDaemon("svc", {"--workers", "2"});
  const std::string request = (work_ / "sleep.request.json").string();
  std::ofstream(request) << Sleep(0.5, 30).dump();
  const std::string report_path = (work_ / "report.json").string();
  Process load({std::string(RDESIGN_BINARY_DIR) + "/bin/rdesign-load", "--clients", "4",
                "--requests", "30", "--request", "test_sleep=" + request, "--verify", "--timeout",
                "90", "--failover-timeout", "60", "--output", report_path},
               Env(), (work_ / "load.log").string());
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (ComputedReplies(daemon.Log()).size() < 20 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(load.running()) << "the load finished before the kill; the test would prove nothing";
  Kill(daemon);
  // A reply's log line follows its write, which follows its journal record (write-ahead).
  const std::set<std::string> before = ComputedReplies(daemon.Log());
  ASSERT_GE(before.size(), 20u);
  Process restarted = StartDaemon("svc", {"--workers", "2"});
  const std::optional<int> exit_code = load.Wait(150s);
  ASSERT_TRUE(exit_code) << "rdesign-load did not finish";
  std::ifstream in(report_path);
  ASSERT_TRUE(in) << load.Log();
  const json report = json::parse(in);
  EXPECT_EQ(*exit_code, 0) << report.dump(2);
  EXPECT_EQ(report["ok"], 120) << report.dump(2);
  EXPECT_EQ(report["lost"], 0);
  EXPECT_EQ(report["duplicated"], 0);
  EXPECT_EQ(report["mismatched_results"], 0);
  const std::set<std::string> after = ComputedReplies(restarted.Log());
  for (const std::string& key : before) {
    EXPECT_EQ(after.count(key), 0u) << key << " was computed by both instances";
  }
  // Every request computed once: the first instance's log may lack the line of a reply that was
  // written when the kill came (the line follows the write), at most one per worker; the client
  // got those (ok == 120 above) and the restarted instance answered their retries from the
  // journal, not by computing them again.
  constexpr size_t kWorkers = 2;
  EXPECT_GE(before.size() + after.size() + kWorkers, 120u);
  // Replayed: at least every reply the first instance wrote (a record whose reply was not yet
  // written at the kill may be there too).
  std::smatch replayed;
  const std::string log = restarted.Log();
  ASSERT_TRUE(
      std::regex_search(log, replayed, std::regex(R"(event=journal_replayed \S+ records=(\d+))")))
      << log;
  EXPECT_GE(std::stoul(replayed[1].str()), before.size());
}

TEST_F(RestartJournalTest, ResourceExhaustedIsNotJournaledAndIsComputedAfterTheRestart) {
  client::CallOptions call;
  call.request_id = 777002;
  {
    // --queue 0: every request is refused with RESOURCE_EXHAUSTED.
    Process daemon = StartDaemon("full", {"--queue", "0"});
    auto client = Client("full");
    ASSERT_TRUE(client);
    const client::CallResult refused = client->Call("test_sleep", Sleep(5, 1), call);
    ASSERT_EQ(refused.status.code(), StatusCode::kResourceExhausted) << refused.status.ToString();
    client.reset();
    Kill(daemon);
  }
  EXPECT_EQ(fs::file_size(fs::path(state_dir_) / "results.journal"), 0u);
  Process restarted = StartDaemon("roomy");
  auto client = Client("roomy");
  ASSERT_TRUE(client);
  const client::CallResult retry = client->Call("test_sleep", Sleep(5, 1), call);
  ASSERT_TRUE(retry.status.ok()) << retry.status.ToString();
  EXPECT_FALSE(retry.header.from_cache());
  EXPECT_EQ(retry.result["doubled"], 10.0);
  auto status = StatusOf(*client, "roomy", [](const auto& s) { return s.served_ok() == 1; });
  ASSERT_TRUE(status);
  EXPECT_EQ(status->cache_hits(), 0u);
}

TEST_F(RestartJournalTest, ShuttingDownIsNotJournaledAndIsComputedAfterTheRestart) {
  client::CallOptions call;
  call.request_id = 777003;
  call.retry_shutting_down = false;
  {
    Process daemon = StartDaemon("stopping", {"--workers", "1", "--drain-timeout", "0.2"});
    auto client = Client("stopping");
    ASSERT_TRUE(client);
    // Longer than anything the stop could take: the drain timeout ends it, never its sleep.
    auto running = std::async(std::launch::async,
                              [&] { return client->Call("test_sleep", Sleep(6, 60000), call); });
    ASSERT_TRUE(StatusOf(*client, "stopping", [](const auto& s) { return s.in_flight() == 1; }));
    daemon.Signal(SIGTERM);
    const client::CallResult stopped = running.get();
    ASSERT_EQ(stopped.status.code(), StatusCode::kShuttingDown) << stopped.status.ToString();
    ASSERT_TRUE(daemon.Wait(10s));
  }
  EXPECT_EQ(fs::file_size(fs::path(state_dir_) / "results.journal"), 0u);
  Process restarted = StartDaemon("next");
  auto client = Client("next");
  ASSERT_TRUE(client);
  const client::CallResult retry = client->Call("test_sleep", Sleep(6, 1), call);
  ASSERT_TRUE(retry.status.ok()) << retry.status.ToString();
  EXPECT_FALSE(retry.header.from_cache());
  EXPECT_EQ(retry.result["doubled"], 12.0);
}

TEST_F(RestartJournalTest, RdesigndRefusesAStateDirItCannotUseNamingTheFlag) {
  // Held by a running instance.
  Process holder = StartDaemon("holder");
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (holder.Log().find("event=started") == std::string::npos &&
         std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_NE(holder.Log().find("event=started"), std::string::npos) << holder.Log();
  const RunResult second = testing::Run(
      {kTestDaemon, "--instance-id", "intruder", "--state-dir", state_dir_}, Env(), 20s);
  EXPECT_NE(second.exit_code, 0);
  EXPECT_NE(second.err.find("--state-dir"), std::string::npos) << second.err;
  EXPECT_NE(second.err.find("in use by another rdesignd (pid " + std::to_string(holder.pid())),
            std::string::npos)
      << second.err;
  EXPECT_TRUE(holder.running());
  // Not a directory (a file stands where it should be), given by the environment variable.
  std::ofstream(work_ / "a-file") << "x";
  std::map<std::string, std::string> env = Env();
  env["RDESIGN_STATE_DIR"] = (work_ / "a-file" / "state").string();
  const RunResult bad = testing::Run({kTestDaemon, "--instance-id", "bad"}, env, 20s);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--state-dir: " + env["RDESIGN_STATE_DIR"]), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace rdesign::testing
