// Integration tests: the real rdesignd / rdesignd-test processes and the real clients (the
// rdesign and rdesign-load binaries, and the ServiceClient library in this process) over
// loopback UDP and over shared memory, each selected by its XML participant profile. Every
// test process uses its own DDS domain (from its pid) and kills every process it starts.
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <set>
#include <thread>

#include "common/service_client.h"
#include "dds/client_routes.h"
#include "dds/take_next_valid.h"
#include "design_service.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "rdesignPubSubTypes.h"
#include "service/process.h"
#include "service/test_kinds.h"

namespace rdesign::testing {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

const std::string kBin = std::string(RDESIGN_BINARY_DIR) + "/bin/";
const std::string kTestDaemon = std::string(RDESIGN_BINARY_DIR) + "/tests/rdesignd-test";

int TestDomain() { return 10 + static_cast<int>(getpid() % 200); }

// Fast DDS 2.9 can crash deleting an endpoint while several participants of one process are torn
// down under load: the discovery writer sends an intra-process GAP to a reader of a participant
// already removed (StatefulWriter::intraprocess_gap; fixed upstream in Fast-DDS PR 5034, after
// Debian 12's 2.9). The participants of this process only watch and prod services in other
// processes, so nothing under test goes through intra-process delivery: it is switched off
// before the first participant exists.
const bool kIntraprocessOff = [] {
  eprosima::fastrtps::LibrarySettingsAttributes settings;
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
  return true;
}();

// The DDS options of the in-process route tests (no daemon): loopback UDP on the test's domain.
dds::DdsOptions InProcessUdpDds() {
  dds::DdsOptions options;
  options.domain = TestDomain();
  options.profile = "rdesign_udp";
  options.profiles_file = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
  return options;
}

using rdesign::testing::WaitUntil;

json WithoutTimings(json value) {
  if (value.is_object()) {
    value.erase("timing_ms");
    for (auto& [key, member] : value.items()) member = WithoutTimings(member);
  } else if (value.is_array()) {
    for (auto& element : value) element = WithoutTimings(element);
  }
  return value;
}

class ServiceTest : public ::testing::TestWithParam<std::string> {
 protected:
  std::string profile() const { return GetParam(); }
  std::map<std::string, std::string> Env() const {
    return {{"RDESIGN_DOMAIN", std::to_string(TestDomain())},
            {"RDESIGN_DDS_PROFILE", profile()},
            {"RDESIGN_DDS_PROFILES_FILE",
             std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml"}};
  }
  std::string TempPath(const std::string& name) const {
    const std::string dir = "/tmp/rdesign-service-test-" + std::to_string(getpid());
    std::filesystem::create_directories(dir);
    return dir + "/" + name;
  }
  dds::DdsOptions TestDds() const {
    dds::DdsOptions options;
    options.domain = TestDomain();
    options.profile = profile();
    options.profiles_file = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
    return options;
  }
  // A status period of 200 ms unless `args` sets one.
  Process StartDaemon(const std::string& binary, const std::string& instance_id,
                      std::vector<std::string> args = {}) {
    std::vector<std::string> argv = {binary, "--instance-id", instance_id};
    if (std::find(args.begin(), args.end(), "--status-period-ms") == args.end()) {
      argv.insert(argv.end(), {"--status-period-ms", "200"});
    }
    argv.insert(argv.end(), args.begin(), args.end());
    return Process(argv, Env(), TempPath(instance_id + "-" + std::to_string(++daemons_) + ".log"));
  }
  std::unique_ptr<client::ServiceClient> Client(const std::string& target = "",
                                                double failover_timeout_s = 20) {
    client::ClientOptions options;
    options.dds.domain = TestDomain();
    options.dds.profile = profile();
    options.dds.profiles_file =
        std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
    options.target_instance = target;
    options.failover_timeout_s = failover_timeout_s;
    options.kinds = {"test_sleep"};
    auto created = client::ServiceClient::Create(options);
    EXPECT_TRUE(created.ok()) << created.status().ToString();
    return created.ok() ? std::move(*created) : nullptr;
  }
  // The instance's last status (waits until it has been seen).
  std::optional<idl::ServiceStatus> StatusOf(
      client::ServiceClient& c, const std::string& id,
      std::function<bool(const idl::ServiceStatus&)> until = nullptr) {
    const auto end = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < end) {
      for (const auto& instance : c.Instances()) {
        if (instance.status.instance_id() == id && (!until || until(instance.status))) {
          return instance.status;
        }
      }
      std::this_thread::sleep_for(20ms);
    }
    return std::nullopt;
  }
  // Returns once `ticks` status samples of the instance newer than the last one seen have
  // arrived: its status loop, which runs the held-reply backstop after each sample, went round.
  bool WaitForStatusTicks(client::ServiceClient& c, const std::string& id, int ticks) {
    const auto first = StatusOf(c, id);
    if (!first) return false;
    double last = first->uptime_s();
    int seen = 0;
    return WaitUntil(
        [&] {
          for (const auto& instance : c.Instances()) {
            if (instance.status.instance_id() == id && instance.status.uptime_s() > last) {
              last = instance.status.uptime_s();
              ++seen;
            }
          }
          return seen >= ticks;
        },
        30s);
  }
  // The participant GUID prefix the instance announces (waits until it has been seen).
  std::optional<eprosima::fastrtps::rtps::GuidPrefix_t> ServicePrefix(client::ServiceClient& c,
                                                                      const std::string& id) {
    auto status = StatusOf(c, id);
    eprosima::fastrtps::rtps::GuidPrefix_t prefix;
    if (!status || !dds::PrefixFromString(status->participant_guid_prefix(), &prefix)) {
      return std::nullopt;
    }
    return prefix;
  }
  json LoadReport(const RunResult& run) {
    EXPECT_FALSE(run.out.empty()) << run.err;
    try {
      return json::parse(run.out);
    } catch (const std::exception& error) {
      ADD_FAILURE() << "rdesign-load printed no JSON: " << run.out << "\n" << run.err;
      return json::object();
    }
  }
  static inline int daemons_ = 0;
};

json Sleep(double value, double sleep_ms, std::vector<double> payload = {1.0, 2.5, -4.0}) {
  return {{"value", value}, {"sleep_ms", sleep_ms}, {"payload", payload}};
}

// A test_sleep request that runs until the file `release_file` exists (60 s at most: the bound
// that catches a hang), so that a test decides when it ends instead of racing its sleep.
json HeldUntilReleased(double value, const std::string& release_file) {
  json request = Sleep(value, 60000);
  request["release_file"] = release_file;
  return request;
}

// The file HeldUntilReleased requests wait for. Created by Now(), and at the latest when this
// goes out of scope, so that a failed assertion does not leave a call waiting out the bound.
class Release {
 public:
  explicit Release(std::string path) : path_(std::move(path)) { std::filesystem::remove(path_); }
  ~Release() { Now(); }
  Release(const Release&) = delete;
  Release& operator=(const Release&) = delete;
  void Now() const { std::ofstream(path_) << "released\n"; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Raised by a call's first progress report: its request is running on a worker. The callback
// shares the state, since the client may still run it just after the call has returned.
class RunningSignal {
 public:
  std::function<void(double, const std::string&)> OnProgress() {
    return [state = state_](double, const std::string&) {
      std::lock_guard<std::mutex> lock(state->mutex);
      state->running = true;
      state->raised.notify_all();
    };
  }
  bool Wait(std::chrono::seconds timeout) {
    std::unique_lock<std::mutex> lock(state_->mutex);
    return state_->raised.wait_for(lock, timeout, [this] { return state_->running; });
  }

 private:
  struct State {
    std::mutex mutex;
    std::condition_variable raised;
    bool running = false;
  };
  std::shared_ptr<State> state_ = std::make_shared<State>();
};

TEST_P(ServiceTest, ResultsOverTheServiceEqualTheInProcessResults) {
  Process daemon = StartDaemon(kTestDaemon, "svc");
  auto client = Client();
  ASSERT_TRUE(client->WaitForInstance("test_sleep", 15s));
  std::vector<double> payload;
  for (int i = 0; i < 2000; ++i) payload.push_back(std::sin(0.37 * i) * 1e-3 * i);
  const json request = Sleep(0.1 + 0.2, 1, payload);
  const client::CallResult reply = client->Call("test_sleep", request);
  ASSERT_TRUE(reply.status.ok()) << reply.status.ToString();
  auto local = TestSleepKind().run(request, RunControl());
  ASSERT_TRUE(local.ok());
  EXPECT_EQ(WithoutTimings(reply.result).dump(), WithoutTimings(*local).dump());
  EXPECT_EQ(reply.header.instance_id(), "svc");
  EXPECT_EQ(reply.attempts, 1);
}

// The product kinds, through the rdesign CLI and the real rdesignd, against kind.run in this
// process, for every example request that exists.
TEST_P(ServiceTest, ProductExamplesOverRdesignEqualTheLocalPath) {
  std::vector<std::pair<const io::DesignKind*, std::filesystem::path>> cases;
  const std::filesystem::path examples = std::string(RDESIGN_SOURCE_DIR) + "/examples";
  for (const auto& kind : io::DesignKinds()) {
    if (!std::filesystem::exists(examples)) break;
    for (const auto& entry : std::filesystem::directory_iterator(examples)) {
      const std::string name = entry.path().filename().string();
      if (name.rfind(kind.name + "_", 0) == 0 && name.size() > 13 &&
          name.substr(name.size() - 13) == ".request.json") {
        cases.emplace_back(&kind, entry.path());
      }
    }
  }
  if (cases.empty()) GTEST_SKIP() << "no registered kind has an example request yet";
  // The examples name their data files relative to the repository root, where the README runs
  // them: the CLI (a child, inheriting it) and kind.run here both read them from there.
  const rdesign::testing::CurrentDirectory at_repository_root(RDESIGN_SOURCE_DIR);
  Process daemon = StartDaemon(kBin + "rdesignd", "product");
  std::set<std::string> bad_checked;
  for (const auto& [kind, path] : cases) {
    SCOPED_TRACE(path.string());
    const std::string out = TempPath(path.stem().string() + ".remote.json");
    const RunResult run =
        rdesign::testing::Run({kBin + "rdesign", kind->name, path.string(), "--output", out,
                               "--no-artifacts", "--no-progress"},
                              Env(), 240s);
    auto request = io::ReadJsonFile(path.string());
    ASSERT_TRUE(request.ok());
    auto local = kind->run(*request, RunControl());
    // Every example runs (the README's main command runs them all).
    ASSERT_TRUE(local.ok()) << local.status().ToString();
    ASSERT_EQ(run.exit_code, 0) << run.err;
    auto remote = io::ReadJsonFile(out);
    ASSERT_TRUE(remote.ok());
    EXPECT_EQ(WithoutTimings(*remote).dump(), WithoutTimings(*local).dump());
    // A bad request (once per kind): the same code and message as the local path, and the
    // service stays up.
    if (!bad_checked.insert(kind->name).second) continue;
    json bad = *request;
    bad["no_such_key_anywhere"] = 1;
    const std::string bad_path = TempPath("bad.request.json");
    std::ofstream(bad_path) << bad.dump();
    const Status local_error = kind->validate(bad);
    ASSERT_FALSE(local_error.ok());
    const RunResult bad_run =
        rdesign::testing::Run({kBin + "rdesign", kind->name, bad_path, "--output",
                               TempPath("bad.result.json"), "--no-progress"},
                              Env(), 60s);
    EXPECT_EQ(bad_run.exit_code, 1 + static_cast<int>(local_error.code()));
    EXPECT_NE(bad_run.err.find(local_error.ToString()), std::string::npos) << bad_run.err;
    EXPECT_TRUE(daemon.running());
  }
}

// Status samples arriving while a client is being created (a CLI starting while instances
// announce themselves) must not stop it: the client's lock and the status reader's lock (which
// Fast DDS holds while it runs the listener) taken in opposite orders hang the CLI before it
// sends its request. Other "instances" (no kinds, never picked) announce themselves continuously
// while short-lived rdesign processes start, four at a time; every one must be answered, with
// the local path's result. (Each run's bound catches a hang; it is no timing claim.)
// Over UDP only: the lock order is the client's, whatever the transport, and under this load
// shared memory shows a loss of its own (a reply the service wrote, and its replays, never
// reaching one of the CLIs; docs/service.md, Limits) that would make this test flaky.
class ClientStartTest : public ServiceTest {};

TEST_P(ClientStartTest, ClientsStartingWhileStatusSamplesStreamInAreAllAnswered) {
  Process daemon = StartDaemon(kBin + "rdesignd", "product");
  auto flooder = dds::Participant::Create(TestDds(), "status flood");
  ASSERT_TRUE(flooder.ok()) << flooder.status().ToString();
  auto* topic = (*flooder)->GetTopic(
      dds::kStatusTopic, eprosima::fastdds::dds::TypeSupport(new idl::ServiceStatusPubSubType()));
  auto* writer = (*flooder)->CreateWriter(topic, "rdesign_status_writer", nullptr);
  ASSERT_NE(writer, nullptr);
  // A few instances only: a status reader keeps at most 10 (Fast DDS's default max_instances).
  struct Flood {
    std::atomic<bool> on{true};
    std::thread thread;
    ~Flood() {
      on = false;
      if (thread.joinable()) thread.join();
    }
  } flood;
  flood.thread = std::thread([&] {
    idl::ServiceStatus status;
    status.host("nowhere");
    status.participant_guid_prefix((*flooder)->GuidPrefixString());
    status.accepting(true);  // no kinds: never picked
    for (std::uint64_t round = 0; flood.on; ++round) {
      for (int i = 0; i < 6; ++i) {
        status.instance_id("flood-" + std::to_string(i));
        status.uptime_s(static_cast<double>(round));
        writer->write(&status);
      }
      std::this_thread::sleep_for(200us);
    }
  });
  const std::string request_path =
      std::string(RDESIGN_SOURCE_DIR) + "/examples/weighting_paper.request.json";
  auto request = io::ReadJsonFile(request_path);
  ASSERT_TRUE(request.ok());
  auto local = io::FindDesignKind("weighting")->run(*request, RunControl());
  ASSERT_TRUE(local.ok()) << local.status().ToString();
  // Four at a time, as under a parallel test run: starts that contend for the CPU widen the
  // window in which a sample arrives mid-Create.
  for (int wave = 0; wave < 8; ++wave) {
    std::vector<std::future<RunResult>> runs;
    for (int i = 0; i < 4; ++i) {
      const std::string out = TempPath("flood-" + std::to_string(4 * wave + i) + ".json");
      runs.push_back(std::async(std::launch::async, [&, out] {
        return rdesign::testing::Run({kBin + "rdesign", "weighting", request_path, "--output", out,
                                      "--no-artifacts", "--no-progress"},
                                     Env(), 60s);
      }));
    }
    for (int i = 0; i < 4; ++i) {
      SCOPED_TRACE("rdesign run " + std::to_string(4 * wave + i));
      const RunResult run = runs[i].get();
      ASSERT_EQ(run.exit_code, 0) << run.err;
      auto remote = io::ReadJsonFile(TempPath("flood-" + std::to_string(4 * wave + i) + ".json"));
      ASSERT_TRUE(remote.ok());
      EXPECT_EQ(WithoutTimings(*remote).dump(), WithoutTimings(*local).dump());
    }
  }
  flood.on = false;
  flood.thread.join();
  (*flooder)->DeleteWriter(writer);
}

TEST_P(ServiceTest, EveryBadRequestClassGetsItsCodeAndTheServiceKeepsServing) {
  Process daemon = StartDaemon(kTestDaemon, "svc", {"--workers", "1"});
  auto client = Client();
  ASSERT_TRUE(client->WaitForInstance("test_sleep", 15s));
  auto expect_served = [&] {
    const client::CallResult ok = client->Call("test_sleep", Sleep(2, 0));
    ASSERT_TRUE(ok.status.ok()) << ok.status.ToString();
    EXPECT_EQ(ok.result["doubled"], 4.0);
    EXPECT_TRUE(daemon.running());
  };
  {  // INVALID_ARGUMENT with the field path, the registry's own message.
    const json bad = {{"value", "three"}};
    const client::CallResult reply = client->Call("test_sleep", bad);
    const Status expected = TestSleepKind().validate(bad);
    EXPECT_EQ(reply.status.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(reply.status.field_path(), "$.value");
    EXPECT_EQ(reply.status.ToString(), expected.ToString());
    expect_served();
  }
  {  // Unknown key.
    const client::CallResult reply = client->Call("test_sleep", {{"value", 1.0}, {"bogus", 1}});
    EXPECT_EQ(reply.status.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(reply.status.field_path(), "$.bogus");
    expect_served();
  }
  {  // Not even an object.
    const client::CallResult reply = client->Call("test_sleep", json::array({1, 2}));
    EXPECT_EQ(reply.status.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(reply.status.field_path(), "$");
    expect_served();
  }
  {  // INFEASIBLE.
    json request = Sleep(1, 0);
    request["fail"] = "INFEASIBLE";
    EXPECT_EQ(client->Call("test_sleep", request).status.code(), StatusCode::kInfeasible);
    expect_served();
  }
  {  // DEADLINE_EXCEEDED: the service enforces the request's deadline. Its reply (not the
     // client giving up) says where it stopped the request: in the run, or in the queue under
     // load; a deadline checked only after the 60 s run would say neither.
    client::CallOptions call;
    call.deadline_ms = 200;
    const client::CallResult reply = client->Call("test_sleep", Sleep(1, 60000), call);
    EXPECT_EQ(reply.status.code(), StatusCode::kDeadlineExceeded) << reply.status.ToString();
    EXPECT_EQ(reply.header.instance_id(), "svc");
    EXPECT_TRUE(reply.status.message() == "deadline passed during test_sleep" ||
                reply.status.message() == "deadline passed while queued")
        << reply.status.ToString();
    expect_served();
  }
  {  // CANCELLED: the client's cancel, sent once the request reports progress (it runs),
     // reaches the running request; the service confirms it (a reply naming the run), where a
     // cancel that never arrived would end in the client's own "did not confirm" after 30 s.
    // Shared with the callback, which the client may run just after the call returned.
    auto cancel = std::make_shared<std::atomic<bool>>(false);
    client::CallOptions call;
    call.cancel = cancel.get();
    call.on_progress = [cancel](double, const std::string&) { *cancel = true; };
    const client::CallResult reply = client->Call("test_sleep", Sleep(1, 60000), call);
    EXPECT_EQ(reply.status.code(), StatusCode::kCancelled) << reply.status.ToString();
    EXPECT_EQ(reply.header.instance_id(), "svc");
    EXPECT_EQ(reply.status.message(), "cancelled during test_sleep");
    expect_served();
  }
  {  // INTERNAL: an engine that throws does not take the service down.
    json request = Sleep(1, 0);
    request["fail"] = "THROW";
    const client::CallResult reply = client->Call("test_sleep", request);
    EXPECT_EQ(reply.status.code(), StatusCode::kInternal);
    EXPECT_NE(reply.status.message().find("told to throw"), std::string::npos);
    expect_served();
  }
}

// The admission rule alone (service::ClientAdmission), deterministic: queue of 4, 1 per client.
TEST(ClientAdmission, FloodingClientIsRefusedWhileAnotherClientIsAdmitted) {
  using Decision = service::ClientAdmission::Decision;
  service::ClientAdmission admission(4, 1);
  std::size_t queued = 0;
  ASSERT_EQ(admission.TryAdmit("flooder", queued), Decision::kAdmitted);
  ++queued;
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(admission.TryAdmit("flooder", queued), Decision::kClientLimit) << i;
  }
  // The refusals took no slot: the polite client still gets in, every time one is answered.
  EXPECT_EQ(admission.InFlight("flooder"), 1);
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(admission.TryAdmit("polite", queued), Decision::kAdmitted) << i;
    EXPECT_EQ(admission.TryAdmit("flooder", queued + 1), Decision::kClientLimit);
    admission.Release("polite");
  }
  EXPECT_EQ(admission.InFlight("polite"), 0);
  EXPECT_EQ(admission.clients(), 1u);  // idle clients leave no entry behind
  // The flooder gets in again once its request has been answered.
  admission.Release("flooder");
  --queued;
  EXPECT_EQ(admission.TryAdmit("flooder", queued), Decision::kAdmitted);
}

TEST(ClientAdmission, GlobalCapacityStillHoldsAcrossClients) {
  using Decision = service::ClientAdmission::Decision;
  service::ClientAdmission admission(2, 8);
  EXPECT_EQ(admission.TryAdmit("a", 0), Decision::kAdmitted);
  EXPECT_EQ(admission.TryAdmit("b", 1), Decision::kAdmitted);
  EXPECT_EQ(admission.TryAdmit("c", 2), Decision::kQueueFull);
  EXPECT_EQ(admission.InFlight("c"), 0);  // a refusal is not counted
  // A client at its limit is told so even when the queue is also full (its own fault).
  service::ClientAdmission tight(1, 1);
  EXPECT_EQ(tight.TryAdmit("a", 0), Decision::kAdmitted);
  EXPECT_EQ(tight.TryAdmit("a", 1), Decision::kClientLimit);
  EXPECT_EQ(tight.TryAdmit("b", 1), Decision::kQueueFull);
}

TEST(ServiceOptions, MaxQueuedPerClientDefaultsToAQuarterOfTheQueueAndAtLeastOne) {
  service::ServiceOptions options;
  EXPECT_EQ(options.EffectiveMaxQueuedPerClient(), 16);  // queue 64
  options.queue_capacity = 3;
  EXPECT_EQ(options.EffectiveMaxQueuedPerClient(), 1);
  options.max_queued_per_client = 5;
  EXPECT_EQ(options.EffectiveMaxQueuedPerClient(), 5);
}

TEST_P(ServiceTest, FloodingClientGetsResourceExhaustedWhileAnotherClientIsServed) {
  Process daemon = StartDaemon(kTestDaemon, "svc",
                               {"--workers", "1", "--queue", "4", "--max-queued-per-client", "1"});
  auto flooder = Client();
  auto polite = Client();
  ASSERT_TRUE(flooder->WaitForInstance("test_sleep", 15s));
  ASSERT_TRUE(polite->WaitForInstance("test_sleep", 15s));
  // The flooder keeps 8 requests outstanding (each 100 ms of work) while the polite client
  // sends 5 requests one after another.
  std::atomic<bool> flooding{true};
  std::atomic<int> flood_ok{0}, flood_exhausted{0}, flood_other{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&] {
      while (flooding) {
        const client::CallResult r = flooder->Call("test_sleep", Sleep(1, 100));
        if (r.status.ok()) {
          ++flood_ok;
        } else if (r.status.code() == StatusCode::kResourceExhausted) {
          ++flood_exhausted;
          EXPECT_NE(r.status.message().find("client " + flooder->client_id() +
                                            " has 1 requests in flight"),
                    std::string::npos)
              << r.status.ToString();
        } else {
          ++flood_other;
        }
      }
    });
  }
  // The flood is on: the flooder holds the worker.
  ASSERT_TRUE(StatusOf(*polite, "svc", [](const auto& s) { return s.rejected_full() > 10; }));
  int polite_ok = 0;
  for (int i = 0; i < 5; ++i) {
    const client::CallResult r = polite->Call("test_sleep", Sleep(2, 10));
    EXPECT_TRUE(r.status.ok()) << i << ": " << r.status.ToString();
    polite_ok += r.status.ok();
  }
  flooding = false;
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(polite_ok, 5);
  EXPECT_GT(flood_exhausted.load(), 0);
  EXPECT_GT(flood_ok.load(), 0);
  EXPECT_EQ(flood_other.load(), 0);
}

// A live instance (on the status topic) whose request reader never matches: the call's
// timeout bounds the wait, and a real instance next to it gets the request.
TEST_P(ServiceTest, InstanceThatNeverMatchesDoesNotHangTheCall) {
  dds::DdsOptions dds;
  dds.domain = TestDomain();
  dds.profile = profile();
  dds.profiles_file = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
  auto phantom = dds::Participant::Create(dds, "phantom");
  ASSERT_TRUE(phantom.ok()) << phantom.status().ToString();
  auto* topic = (*phantom)->GetTopic(
      dds::kStatusTopic, eprosima::fastdds::dds::TypeSupport(new idl::ServiceStatusPubSubType()));
  auto* writer = (*phantom)->CreateWriter(topic, "rdesign_status_writer", nullptr);
  ASSERT_NE(writer, nullptr);
  std::atomic<bool> announcing{true};
  std::thread announcer([&] {
    idl::ServiceStatus status;
    status.instance_id("phantom");
    status.host("nowhere");
    status.participant_guid_prefix((*phantom)->GuidPrefixString());  // no request reader there
    status.kinds({"test_sleep"});
    status.accepting(true);
    status.workers(1);
    status.queue_capacity(4);
    while (announcing) {
      writer->write(&status);
      std::this_thread::sleep_for(100ms);
    }
  });
  auto client = Client("", /*failover_timeout_s=*/60);
  ASSERT_TRUE(StatusOf(*client, "phantom"));
  client::CallOptions call;
  call.timeout_s = 2;
  const client::CallResult unmatched = client->Call("test_sleep", Sleep(1, 0), call);
  EXPECT_EQ(unmatched.status.code(), StatusCode::kUnavailable) << unmatched.status.ToString();
  EXPECT_NE(unmatched.status.message().find("phantom is alive but"), std::string::npos)
      << unmatched.status.ToString();
  EXPECT_EQ(unmatched.attempts, 0);
  // With a real instance too, the request goes there (whichever is picked first).
  Process daemon = StartDaemon(kTestDaemon, "svc");
  ASSERT_TRUE(StatusOf(*client, "svc"));
  call.timeout_s = 30;
  const client::CallResult served = client->Call("test_sleep", Sleep(1, 0), call);
  EXPECT_TRUE(served.status.ok()) << served.status.ToString();
  EXPECT_EQ(served.header.instance_id(), "svc");
  announcing = false;
  announcer.join();
  (*phantom)->DeleteWriter(writer);
}

TEST_P(ServiceTest, FullQueueAnswersResourceExhausted) {
  Process daemon = StartDaemon(kTestDaemon, "svc",
                               {"--workers", "1", "--queue", "1", "--max-queued-per-client", "8"});
  auto client = Client();
  ASSERT_TRUE(client->WaitForInstance("test_sleep", 15s));
  // The first request holds the worker until the third has been refused.
  std::future<client::CallResult> running, queued;
  Release release(TempPath(profile() + "-full-queue.release"));
  const json held = HeldUntilReleased(1, release.path());
  running = std::async(std::launch::async, [&, held] { return client->Call("test_sleep", held); });
  ASSERT_TRUE(StatusOf(*client, "svc", [](const auto& s) { return s.in_flight() == 1; }));
  queued = std::async(std::launch::async, [&] { return client->Call("test_sleep", Sleep(2, 0)); });
  ASSERT_TRUE(StatusOf(*client, "svc", [](const auto& s) { return s.queue_depth() == 1; }));
  const client::CallResult rejected = client->Call("test_sleep", Sleep(3, 0));
  EXPECT_EQ(rejected.status.code(), StatusCode::kResourceExhausted) << rejected.status.ToString();
  release.Now();
  EXPECT_TRUE(running.get().status.ok());
  EXPECT_TRUE(queued.get().status.ok());
  // Room again: served.
  EXPECT_TRUE(client->Call("test_sleep", Sleep(4, 0)).status.ok());
  auto status = StatusOf(*client, "svc", [](const auto& s) { return s.served_ok() == 3; });
  ASSERT_TRUE(status);
  EXPECT_EQ(status->rejected_full(), 1u);
}

TEST_P(ServiceTest, EightClientsTimesHundredRequestsLoseAndDuplicateNothing) {
  Process daemon = StartDaemon(kTestDaemon, "svc", {"--workers", "2"});
  const std::string request = TempPath("sleep.request.json");
  std::ofstream(request) << Sleep(1.25, 0).dump();
  const RunResult run =
      rdesign::testing::Run({kBin + "rdesign-load", "--clients", "8", "--requests", "100",
                             "--request", "test_sleep=" + request, "--verify", "--timeout", "60"},
                            Env(), 180s);
  const json report = LoadReport(run);
  EXPECT_EQ(run.exit_code, 0) << run.out << run.err;
  EXPECT_EQ(report.value("requests", -1), 800);
  EXPECT_EQ(report.value("ok", -1), 800);
  EXPECT_EQ(report.value("lost", -1), 0);
  EXPECT_EQ(report.value("duplicated", -1), 0);
  EXPECT_EQ(report.value("uncorrelated", -1), 0);
  EXPECT_EQ(report.value("mismatched_results", -1), 0);
  EXPECT_TRUE(report["errors"].empty()) << report["errors"];
  // The service computed each request once.
  auto client = Client();
  auto status = StatusOf(*client, "svc", [](const auto& s) { return s.served_ok() >= 800; });
  ASSERT_TRUE(status);
  EXPECT_EQ(status->served_ok(), 800u);
  EXPECT_EQ(status->received(), 800u);
}

TEST_P(ServiceTest, SigkillAndRestartMidRunStillAnswersEveryRequestExactlyOnce) {
  Process daemon = StartDaemon(kTestDaemon, "svc", {"--workers", "2"});
  const std::string request = TempPath("sleep.request.json");
  std::ofstream(request) << Sleep(0.5, 30).dump();
  const std::string report_path = TempPath("kill-report.json");
  Process load({kBin + "rdesign-load", "--clients", "4", "--requests", "30", "--request",
                "test_sleep=" + request, "--verify", "--timeout", "90", "--failover-timeout", "60",
                "--output", report_path},
               Env(), TempPath("load.log"));
  // Kill once requests are flowing: the first replies are in the service log.
  const auto end = std::chrono::steady_clock::now() + 30s;
  const auto replies = [&] {
    const std::string log = daemon.Log();
    std::size_t count = 0;
    for (std::size_t at = log.find("event=reply"); at != std::string::npos;
         at = log.find("event=reply", at + 1)) {
      ++count;
    }
    return count;
  };
  while (replies() < 20 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(load.running()) << "the load finished before the kill; the test would prove nothing";
  daemon.Signal(SIGKILL);
  ASSERT_TRUE(daemon.Wait(5s));
  std::this_thread::sleep_for(1s);
  Process restarted = StartDaemon(kTestDaemon, "svc", {"--workers", "2"});
  const std::optional<int> exit_code = load.Wait(150s);
  ASSERT_TRUE(exit_code) << "rdesign-load did not finish:\n" << load.Log();
  std::ifstream in(report_path);
  ASSERT_TRUE(in) << load.Log();
  const json report = json::parse(in);
  EXPECT_EQ(*exit_code, 0) << report.dump(2);
  EXPECT_EQ(report["requests"], 120);
  EXPECT_EQ(report["ok"], 120) << report.dump(2);
  EXPECT_EQ(report["lost"], 0);
  EXPECT_EQ(report["duplicated"], 0);
  EXPECT_EQ(report["mismatched_results"], 0);
  EXPECT_GE(report["resends"].get<int>(), 1) << "no request was in flight at the kill";
  EXPECT_TRUE(restarted.running());
}

TEST_P(ServiceTest, ClientKilledMidRequestLeavesTheServiceHealthy) {
  Process daemon = StartDaemon(kTestDaemon, "svc", {"--workers", "2"});
  // The victim's request runs until its client has been killed and another has been served.
  Release release(TempPath(profile() + "-victim.release"));
  const std::string request = TempPath("slow.request.json");
  std::ofstream(request) << HeldUntilReleased(1, release.path()).dump();
  Process load({kBin + "rdesign-load", "--clients", "1", "--requests", "1", "--request",
                "test_sleep=" + request},
               Env(), TempPath("victim.log"));
  auto client = Client();
  ASSERT_TRUE(StatusOf(*client, "svc", [](const auto& s) { return s.in_flight() == 1; }));
  load.Signal(SIGKILL);
  ASSERT_TRUE(load.Wait(5s));
  // Served by the other worker while the orphan runs, and again after the orphan finished.
  const client::CallResult first = client->Call("test_sleep", Sleep(7, 0));
  EXPECT_TRUE(first.status.ok()) << first.status.ToString();
  release.Now();
  ASSERT_TRUE(StatusOf(*client, "svc", [](const auto& s) {
    return s.in_flight() == 0 && s.served_ok() >= 2;
  })) << daemon.Log();
  const client::CallResult second = client->Call("test_sleep", Sleep(8, 0));
  EXPECT_TRUE(second.status.ok()) << second.status.ToString();
  EXPECT_TRUE(daemon.running());
  auto status = StatusOf(*client, "svc",
                         [](const auto& s) { return s.in_flight() == 0 && s.served_ok() >= 3; });
  ASSERT_TRUE(status);
  EXPECT_EQ(status->served_ok(), 3u);  // the orphan's computation finished too
}

TEST_P(ServiceTest, StopRejectsQueuedAndRunningRequestsWithShuttingDown) {
  Process daemon = StartDaemon(
      kTestDaemon, "svc",
      {"--workers", "1", "--queue", "4", "--drain-timeout", "0.3", "--max-queued-per-client", "2"});
  auto client = Client("", 2);
  ASSERT_TRUE(client->WaitForInstance("test_sleep", 15s));
  client::CallOptions no_retry;
  no_retry.retry_shutting_down = false;
  auto running = std::async(std::launch::async,
                            [&] { return client->Call("test_sleep", Sleep(1, 60000), no_retry); });
  ASSERT_TRUE(StatusOf(*client, "svc", [](const auto& s) { return s.in_flight() == 1; }));
  auto queued = std::async(std::launch::async,
                           [&] { return client->Call("test_sleep", Sleep(2, 0), no_retry); });
  ASSERT_TRUE(StatusOf(*client, "svc", [](const auto& s) { return s.queue_depth() == 1; }));
  daemon.Signal(SIGTERM);
  const client::CallResult queued_reply = queued.get();
  const client::CallResult running_reply = running.get();
  EXPECT_EQ(queued_reply.status.code(), StatusCode::kShuttingDown)
      << queued_reply.status.ToString();
  EXPECT_EQ(running_reply.status.code(), StatusCode::kShuttingDown)
      << running_reply.status.ToString();
  const std::optional<int> exit_code = daemon.Wait(10s);
  ASSERT_TRUE(exit_code);
  EXPECT_EQ(*exit_code, 0);
}

TEST_P(ServiceTest, RetriedRequestIdIsAnsweredFromTheCacheWithTheSameResult) {
  Process daemon = StartDaemon(kTestDaemon, "svc");
  auto client = Client();
  ASSERT_TRUE(client->WaitForInstance("test_sleep", 15s));
  client::CallOptions call;
  call.request_id = 424242;
  const client::CallResult first = client->Call("test_sleep", Sleep(3, 5), call);
  const client::CallResult retry = client->Call("test_sleep", Sleep(3, 5), call);
  ASSERT_TRUE(first.status.ok());
  ASSERT_TRUE(retry.status.ok());
  EXPECT_FALSE(first.header.from_cache());
  EXPECT_TRUE(retry.header.from_cache());
  EXPECT_EQ(retry.result.dump(), first.result.dump());  // timing_ms included: not recomputed
  auto status = StatusOf(*client, "svc", [](const auto& s) { return s.cache_hits() == 1; });
  ASSERT_TRUE(status);
  EXPECT_EQ(status->served_ok(), 1u);
}

// The owner's request runs until the service has logged what it did with the foreign cancel
// (refused it, or honoured it: then the request ends CANCELLED and the test fails); only then
// is it released, so the cancel always arrives while the request is in flight.
TEST_P(ServiceTest, ACancelFromAnotherParticipantUnderTheSameIdsDoesNotCancelTheRequest) {
  Process daemon = StartDaemon(kTestDaemon, "svc", {"--log-level", "info"});
  auto owner = Client();
  ASSERT_TRUE(owner->WaitForInstance("test_sleep", 15s));
  RunningSignal running;
  std::atomic<bool> cancel{true};
  std::unique_ptr<client::ServiceClient> other;
  std::future<client::CallResult> owned, intruded;
  Release release(TempPath(profile() + "-foreign-cancel.release"));
  const json request = HeldUntilReleased(4, release.path());
  client::CallOptions call;
  call.request_id = 737373;
  call.on_progress = running.OnProgress();
  owned = std::async(std::launch::async,
                     [&, request, call] { return owner->Call("test_sleep", request, call); });
  ASSERT_TRUE(running.Wait(60s)) << "the owner's request never reported progress\n"
                                 << daemon.Log();
  // Another participant that knows the owner's client id and request id sends the same
  // request (a retry of a running request: answered with nothing) and cancels it at once.
  client::ClientOptions other_options;
  other_options.dds = TestDds();
  other_options.client_id = owner->client_id();
  other_options.kinds = {"test_sleep"};
  auto created = client::ServiceClient::Create(other_options);
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  other = std::move(*created);
  ASSERT_TRUE(other->WaitForInstance("test_sleep", 15s));
  client::CallOptions intruder = call;
  intruder.on_progress = nullptr;
  intruder.cancel = &cancel;
  intruder.timeout_s = 60;
  intruded = std::async(std::launch::async, [&, request, intruder] {
    return other->Call("test_sleep", request, intruder);
  });
  const std::string ids = " client=" + owner->client_id() + " request=737373";
  ASSERT_TRUE(WaitUntil(
      [&] {
        const std::string log = daemon.Log();
        return log.find("event=cancel_refused" + ids) != std::string::npos ||
               log.find("event=cancel_requested" + ids) != std::string::npos;
      },
      60s))
      << "the foreign cancel never reached the service\n"
      << daemon.Log();
  release.Now();
  const client::CallResult owned_reply = owned.get();
  intruded.wait();  // ends with the owner's reply (same partition) or its own cancel
  const std::string log = daemon.Log();
  EXPECT_NE(log.find("event=cancel_refused" + ids), std::string::npos) << log;
  EXPECT_EQ(log.find("event=cancel_requested"), std::string::npos) << log;
  ASSERT_TRUE(owned_reply.status.ok()) << owned_reply.status.ToString();
  EXPECT_EQ(owned_reply.result.value("value", 0.0), 4.0);
}

TEST_P(ServiceTest, RequestsAddressedToOneInstanceAreComputedOnlyThere) {
  Process a = StartDaemon(kTestDaemon, "alpha");
  Process b = StartDaemon(kTestDaemon, "beta");
  auto to_beta = Client("beta");
  ASSERT_TRUE(to_beta->WaitForInstance("test_sleep", 15s));
  for (int i = 0; i < 10; ++i) {
    const client::CallResult reply = to_beta->Call("test_sleep", Sleep(i, 0));
    ASSERT_TRUE(reply.status.ok());
    EXPECT_EQ(reply.header.instance_id(), "beta");
  }
  const std::string request = TempPath("sleep.request.json");
  std::ofstream(request) << Sleep(1, 2).dump();
  const RunResult run =
      rdesign::testing::Run({kBin + "rdesign-load", "--clients", "6", "--requests", "10",
                             "--request", "test_sleep=" + request},
                            Env(), 120s);
  const json report = LoadReport(run);
  EXPECT_EQ(report["ok"], 60);
  EXPECT_EQ(report["duplicated"], 0);
  auto alpha = StatusOf(*to_beta, "alpha");
  auto beta = StatusOf(*to_beta, "beta", [](const auto& s) { return s.served_ok() >= 10; });
  ASSERT_TRUE(alpha && beta);
  // Each request computed by exactly one instance.
  const auto total_served = [&] {
    auto al = StatusOf(*to_beta, "alpha");
    auto be = StatusOf(*to_beta, "beta");
    return al->served_ok() + be->served_ok();
  };
  // The instances' counters reach the client with their next status (a wait, not a bound).
  WaitUntil([&] { return total_served() >= 70u; }, 30s);
  EXPECT_EQ(total_served(), 70u);
  EXPECT_EQ(report["by_instance"].value("alpha", 0) + report["by_instance"].value("beta", 0), 60);
}

TEST_P(ServiceTest, ProgressOfALongRequestReachesTheClient) {
  Process daemon = StartDaemon(kTestDaemon, "svc");
  auto client = Client();
  ASSERT_TRUE(client->WaitForInstance("test_sleep", 15s));
  std::mutex mutex;
  std::vector<double> fractions;
  client::CallOptions call;
  call.on_progress = [&](double fraction, const std::string& stage) {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(stage, "sleeping");
    fractions.push_back(fraction);
  };
  ASSERT_TRUE(client->Call("test_sleep", Sleep(1, 800), call).status.ok());
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_GE(fractions.size(), 3u);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_GT(fractions.back(), 0.5);
}

// A reader of one kind's reply topic in one partition, with no content filter: it counts every
// sample that reaches it (what went on the wire to this partition), by request id.
class ReplySpy {
 public:
  ReplySpy(dds::Participant& participant, const std::string& kind, const std::string& partition)
      : participant_(participant) {
    auto* topic = participant.GetTopic(
        dds::ReplyTopicName(kind),
        eprosima::fastdds::dds::TypeSupport(new idl::GenericReplyPubSubType()));
    subscriber_ = partition.empty() ? nullptr : participant.CreateSubscriber(partition);
    listener_.on_data = [this](eprosima::fastdds::dds::DataReader* reader) { Take(reader); };
    reader_ = participant.CreateReader(topic, "rdesign_reply_reader", &listener_, subscriber_);
    EXPECT_NE(reader_, nullptr) << partition;
  }
  ~ReplySpy() {
    participant_.DeleteReader(reader_);
    participant_.DeleteSubscriber(subscriber_);
  }
  std::multiset<std::uint64_t> request_ids() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return ids_;
  }
  std::size_t samples() const { return request_ids().size(); }
  const dds::MatchTracker& matches() const { return listener_.tracker; }

 private:
  // On the listener thread, with the reader's lock held: mutex_ only after taking.
  void Take(eprosima::fastdds::dds::DataReader* reader) {
    idl::GenericReply reply;
    eprosima::fastdds::dds::SampleInfo info;
    std::vector<std::uint64_t> taken;
    while (dds::TakeNextValid(reader, &reply, &info)) taken.push_back(reply.header().request_id());
    std::lock_guard<std::mutex> lock(mutex_);
    ids_.insert(taken.begin(), taken.end());
  }
  dds::Participant& participant_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  dds::ReaderMatchListener listener_;
  mutable std::mutex mutex_;
  std::multiset<std::uint64_t> ids_;
};

// Issue 4: "Avoid sending every reply to every client". Each client's replies are written by the
// service's writer for that client, in that client's partition: client B's partition (and the
// default partition, where the replies of all clients used to go) receive none of A's replies,
// while an unfiltered reader in A's partition (the positive control) receives every one.
TEST_P(ServiceTest, RepliesGoOnTheWireOnlyToTheRequestersPartition) {
  Process daemon = StartDaemon(kTestDaemon, "svc");
  auto a = Client();
  auto b = Client();
  ASSERT_TRUE(a && b);
  ASSERT_NE(a->client_id(), b->client_id());
  ASSERT_TRUE(a->WaitForInstance("test_sleep", 15s));
  ASSERT_TRUE(b->WaitForInstance("test_sleep", 15s));
  auto service_status = StatusOf(*a, "svc");
  ASSERT_TRUE(service_status);
  eprosima::fastrtps::rtps::GuidPrefix_t service_prefix;
  ASSERT_TRUE(dds::PrefixFromString(service_status->participant_guid_prefix(), &service_prefix));

  dds::DdsOptions options;
  options.domain = TestDomain();
  options.profile = profile();
  options.profiles_file = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
  auto spy_participant = dds::Participant::Create(options, "spy");
  ASSERT_TRUE(spy_participant.ok()) << spy_participant.status().ToString();
  ReplySpy spy_a(**spy_participant, "test_sleep", dds::ClientPartition(a->client_id()));
  ReplySpy spy_b(**spy_participant, "test_sleep", dds::ClientPartition(b->client_id()));
  ReplySpy spy_default(**spy_participant, "test_sleep", "");

  // The service made each client's route when it discovered the client's reply reader, before
  // any request: the writers are matched in advance (the first reply does not wait for that).
  EXPECT_TRUE(WaitUntil([&] { return a->MatchedReplyWriters("test_sleep").size() == 1; }, 10s));
  EXPECT_TRUE(WaitUntil([&] { return b->MatchedReplyWriters("test_sleep").size() == 1; }, 10s));
  // The spies match the same writers (their partitions are A's and B's).
  ASSERT_TRUE(a->Call("test_sleep", Sleep(0, 0)).status.ok());
  const client::CallResult b_first = b->Call("test_sleep", Sleep(0, 0));
  ASSERT_TRUE(b_first.status.ok()) << b_first.status.ToString();
  std::set<std::uint64_t> b_ids = {b_first.request_id};
  ASSERT_TRUE(WaitUntil([&] { return spy_a.matches().HasPrefix(service_prefix); }, 10s));
  ASSERT_TRUE(WaitUntil([&] { return spy_b.matches().HasPrefix(service_prefix); }, 10s));
  // Every sample B's partition ever saw is one of B's replies.
  const auto only_b_replies = [&] {
    for (std::uint64_t id : spy_b.request_ids()) {
      if (b_ids.count(id) == 0) return false;
    }
    return true;
  };

  std::set<std::uint64_t> a_ids;
  for (int i = 0; i < 5; ++i) {
    const client::CallResult reply = a->Call("test_sleep", Sleep(i, 0));
    ASSERT_TRUE(reply.status.ok()) << reply.status.ToString();
    a_ids.insert(reply.request_id);
  }
  // The positive control saw every one of A's replies: a reader in a partition gets its traffic.
  ASSERT_TRUE(WaitUntil(
      [&] {
        const auto seen = spy_a.request_ids();
        return std::all_of(a_ids.begin(), a_ids.end(),
                           [&](std::uint64_t id) { return seen.count(id) == 1; });
      },
      5s));
  std::this_thread::sleep_for(300ms);  // time for anything stray to arrive
  EXPECT_TRUE(only_b_replies()) << "A's replies reached B's partition";
  for (std::uint64_t id : a_ids) EXPECT_EQ(spy_b.request_ids().count(id), 0u);
  EXPECT_EQ(spy_default.samples(), 0u) << "replies reached the default partition";
  EXPECT_EQ(spy_default.matches().count(), 0u);
  EXPECT_EQ(b->duplicate_replies(), 0u);

  // B's request: its reply reaches B's partition and not A's.
  const client::CallResult b_reply = b->Call("test_sleep", Sleep(7, 0));
  ASSERT_TRUE(b_reply.status.ok()) << b_reply.status.ToString();
  b_ids.insert(b_reply.request_id);
  ASSERT_TRUE(WaitUntil([&] { return spy_b.request_ids().count(b_reply.request_id) == 1; }, 5s));
  EXPECT_EQ(spy_a.request_ids().count(b_reply.request_id), 0u);
  EXPECT_TRUE(only_b_replies());
  EXPECT_EQ(spy_default.samples(), 0u);

  // Each client's reply reader matched exactly one writer, the service's writer for it: two
  // different writers of the same service participant.
  const auto a_writers = a->MatchedReplyWriters("test_sleep");
  const auto b_writers = b->MatchedReplyWriters("test_sleep");
  ASSERT_EQ(a_writers.size(), 1u);
  ASSERT_EQ(b_writers.size(), 1u);
  EXPECT_EQ(a_writers[0].guidPrefix, service_prefix);
  EXPECT_EQ(b_writers[0].guidPrefix, service_prefix);
  EXPECT_NE(a_writers[0], b_writers[0]);
}

// A requester whose reply reader is not there (yet): it sends from a participant whose only
// reply reader lives in another client's partition ("elsewhere"), so the service's reply writer
// for the client ids it sends as matches nothing of it until Listen() creates a reply reader in
// that client's partition. Models the lost-reply race (the reader matches after the reply is
// ready) and a client that sent its requests and vanished or never listened.
class LateRequester {
 public:
  using Clock = std::chrono::steady_clock;
  LateRequester(const dds::DdsOptions& options, std::string target_instance)
      : target_instance_(std::move(target_instance)) {
    auto participant = dds::Participant::Create(options, "late");
    EXPECT_TRUE(participant.ok()) << participant.status().ToString();
    if (!participant.ok()) return;
    participant_ = std::move(*participant);
    elsewhere_ = participant_->CreateSubscriber(dds::ClientPartition("elsewhere"));
    auto sender =
        dds::MakeClientEndpoint(*participant_, "test_sleep", "elsewhere", elsewhere_, [] {});
    EXPECT_TRUE(sender.ok()) << sender.status().ToString();
    if (sender.ok()) sender_ = std::move(*sender);
  }
  ~LateRequester() {
    receiver_.reset();
    sender_.reset();
    if (participant_ == nullptr) return;
    if (mine_ != nullptr) participant_->DeleteSubscriber(mine_);
    participant_->DeleteSubscriber(elsewhere_);
  }
  // True once its request writer has matched the service participant `service_prefix`.
  bool WaitForService(const eprosima::fastrtps::rtps::GuidPrefix_t& service_prefix) {
    return sender_ != nullptr &&
           WaitUntil([&] { return sender_->request_matches().HasPrefix(service_prefix); }, 10s);
  }
  bool Send(const std::string& client_id, std::uint64_t request_id, const json& request) {
    idl::RequestHeader header;
    header.client_id(client_id);
    header.request_id(request_id);
    header.target_instance(target_instance_);
    header.kind("test_sleep");
    header.attempt(1);
    return sender_ != nullptr && sender_->SendRequest(header, request).ok();
  }
  // Creates the reply reader in `client_id`'s partition (once); returns when it began.
  Clock::time_point Listen(const std::string& client_id) {
    const Clock::time_point began = Clock::now();
    mine_ = participant_->CreateSubscriber(dds::ClientPartition(client_id));
    auto receiver = dds::MakeClientEndpoint(*participant_, "test_sleep", client_id, mine_, [this] {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!first_reply_at_) first_reply_at_ = Clock::now();
    });
    EXPECT_TRUE(receiver.ok()) << receiver.status().ToString();
    if (receiver.ok()) receiver_ = std::move(*receiver);
    return began;
  }
  bool TakeReply(dds::ReceivedReply* reply, std::chrono::milliseconds timeout) {
    return receiver_ != nullptr && WaitUntil([&] { return receiver_->TakeReply(reply); }, timeout);
  }
  // When the first reply reached the reader (its listener), if one did.
  std::optional<Clock::time_point> first_reply_at() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return first_reply_at_;
  }

 private:
  std::string target_instance_;
  std::unique_ptr<dds::Participant> participant_;
  eprosima::fastdds::dds::Subscriber* elsewhere_ = nullptr;
  eprosima::fastdds::dds::Subscriber* mine_ = nullptr;
  std::unique_ptr<dds::ClientEndpoint> sender_;
  std::unique_ptr<dds::ClientEndpoint> receiver_;
  mutable std::mutex mutex_;
  std::optional<Clock::time_point> first_reply_at_;
};

std::size_t Occurrences(const std::string& text, const std::string& needle) {
  std::size_t count = 0;
  for (auto at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) {
    ++count;
  }
  return count;
}

// The lost-reply race with a per-client writer: the requester's reply reader matches only after
// the reply is ready (here: the reader is created after the status loop, whose backstop writes
// held replies whose requester matched, went round three times). The reply is held, not written
// into the void, and delivered once, when the reader matches.
TEST_P(ServiceTest, ReplyReadyBeforeTheRequesterMatchedIsHeldAndDeliveredOnMatch) {
  Process daemon = StartDaemon(kTestDaemon, "svc");
  auto watcher = Client();
  const auto service_prefix = ServicePrefix(*watcher, "svc");
  ASSERT_TRUE(service_prefix);
  LateRequester late(TestDds(), "svc");
  ASSERT_TRUE(late.WaitForService(*service_prefix));
  const std::string client_id = "late-" + std::to_string(getpid());
  ASSERT_TRUE(late.Send(client_id, 42, Sleep(3, 0)));
  ASSERT_TRUE(
      WaitUntil([&] { return daemon.Log().find("event=reply_held") != std::string::npos; }, 30s))
      << daemon.Log();
  ASSERT_TRUE(WaitForStatusTicks(*watcher, "svc", 3));

  // Now the requester's reply reader (same participant, client_id's partition) appears.
  late.Listen(client_id);
  dds::ReceivedReply reply;
  ASSERT_TRUE(late.TakeReply(&reply, 10s)) << daemon.Log();
  EXPECT_EQ(reply.header.request_id(), 42u);
  EXPECT_EQ(reply.header.client_id(), client_id);
  ASSERT_EQ(reply.header.status(), idl::STATUS_OK) << reply.header.message();
  ASSERT_TRUE(reply.result.ok()) << reply.result.status().ToString();
  EXPECT_EQ(WithoutTimings(*reply.result).dump(),
            WithoutTimings(*TestSleepKind().run(Sleep(3, 0), RunControl())).dump());
  EXPECT_NE(daemon.Log().find("event=held_reply_written client=" + client_id), std::string::npos);
  // One reply per request: the held one is not written again (by the backstop, say).
  ASSERT_TRUE(WaitForStatusTicks(*watcher, "svc", 3));
  EXPECT_FALSE(late.TakeReply(&reply, 0ms));
  EXPECT_EQ(Occurrences(daemon.Log(), "event=held_reply_written client=" + client_id), 1u);
}

// A held reply is written by its writer's match event (the routes' flusher thread), not by the
// status loop's backstop: the log names what wrote each one (trigger=match, where the backstop
// writes trigger=backstop), with the longest status period (1.5 s) so that the backstop rarely
// runs between the match and the flusher. Three requesters. How long the reply took to reach
// the new reader is a figure, reported (delay_ms_*), not a verdict.
TEST_P(ServiceTest, HeldReplyIsWrittenTheMomentTheRequesterMatchesNotAtTheNextStatusTick) {
  Process daemon = StartDaemon(kTestDaemon, "svc", {"--status-period-ms", "1500"});
  auto watcher = Client();
  const auto service_prefix = ServicePrefix(*watcher, "svc");
  ASSERT_TRUE(service_prefix);
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    LateRequester late(TestDds(), "svc");
    ASSERT_TRUE(late.WaitForService(*service_prefix));
    const std::string client_id = "prompt-" + std::to_string(getpid()) + "-" + std::to_string(i);
    ASSERT_TRUE(late.Send(client_id, 50 + i, Sleep(i, 0)));
    ASSERT_TRUE(WaitUntil(
        [&] {
          return daemon.Log().find("event=reply_held kind=test_sleep client=" + client_id) !=
                 std::string::npos;
        },
        30s))
        << daemon.Log();
    // Listen just after a status tick: the next backstop pass is a whole period away.
    ASSERT_TRUE(WaitForStatusTicks(*watcher, "svc", 1));
    const auto listening = late.Listen(client_id);
    dds::ReceivedReply reply;
    ASSERT_TRUE(late.TakeReply(&reply, 30s)) << daemon.Log();
    EXPECT_EQ(reply.header.request_id(), static_cast<std::uint64_t>(50 + i));
    ASSERT_TRUE(late.first_reply_at());
    const auto delay = *late.first_reply_at() - listening;
    RecordProperty("delay_ms_" + std::to_string(i),
                   std::to_string(std::chrono::duration<double, std::milli>(delay).count()));
    EXPECT_NE(daemon.Log().find("event=held_reply_written client=" + client_id +
                                " request=" + std::to_string(50 + i) + " trigger=match"),
              std::string::npos)
        << daemon.Log();
  }
}

// A client that sends requests and never listens (its reply reader never matches the writer)
// costs no worker more than computing them: with one worker, a healthy client's request queued
// behind three such requests is served while their requesters are still unmatched (a worker
// that waited for the match would never serve it: the call's 60 s timeout catches that). How
// long the healthy request took is a figure, reported (elapsed_ms), not a verdict. Nor do they
// pin more replies than --max-held-replies (2 here): the third is dropped, not held.
TEST_P(ServiceTest, RequestsWhoseRequesterNeverMatchesDoNotDelayAnotherClientsReply) {
  Process daemon = StartDaemon(kTestDaemon, "svc", {"--workers", "1", "--max-held-replies", "2"});
  auto healthy = Client();
  ASSERT_TRUE(healthy->WaitForInstance("test_sleep", 15s));
  ASSERT_TRUE(healthy->Call("test_sleep", Sleep(1, 0)).status.ok());  // its route is matched
  const auto service_prefix = ServicePrefix(*healthy, "svc");
  ASSERT_TRUE(service_prefix);
  LateRequester orphans(TestDds(), "svc");
  ASSERT_TRUE(orphans.WaitForService(*service_prefix));
  constexpr int kOrphans = 3;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < kOrphans; ++i) {
    ASSERT_TRUE(orphans.Send("orphan-" + std::to_string(getpid()) + "-" + std::to_string(i),
                             100 + i, Sleep(i, 0)));
  }
  // All orphaned requests are in before the healthy one, so it queues behind them.
  ASSERT_TRUE(
      StatusOf(*healthy, "svc", [](const auto& s) { return s.received() >= 1 + kOrphans; }));
  client::CallOptions call;
  call.timeout_s = 60;
  const client::CallResult reply = healthy->Call("test_sleep", Sleep(7, 0), call);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  RecordProperty("elapsed_ms",
                 std::to_string(std::chrono::duration<double, std::milli>(elapsed).count()));
  ASSERT_TRUE(reply.status.ok()) << reply.status.ToString();
  EXPECT_EQ(reply.result["doubled"], 14.0);
  // The orphans were computed before it (one worker, in order) and two of their replies held,
  // the third dropped at the bound; none was written into the void. (The service logs a reply
  // after writing it: wait for the line.)
  const std::string healthy_line = "event=reply kind=test_sleep client=" + healthy->client_id() +
                                   " request=" + std::to_string(reply.request_id) + " ";
  ASSERT_TRUE(WaitUntil(
      [&] { return daemon.Log().find(healthy_line) != std::string::npos; }, 30s))
      << daemon.Log();
  const std::string log = daemon.Log();
  EXPECT_EQ(Occurrences(log, "event=reply_held kind=test_sleep client=orphan-"), 2u) << log;
  EXPECT_EQ(Occurrences(log, "event=held_reply_dropped client=orphan-"), 1u) << log;
  EXPECT_LT(log.rfind("event=reply_held kind=test_sleep client=orphan-"), log.find(healthy_line))
      << log;
  EXPECT_EQ(log.find("event=held_reply_written client=orphan-"), std::string::npos);
}

// --reply-match-timeout-s (a worker's wait for the match) is gone: giving it is an error that
// names it, not a value silently ignored.
TEST(RdesigndFlags, TheRemovedReplyMatchTimeoutIsRefusedNamingTheFlag) {
  const RunResult run =
      rdesign::testing::Run({kTestDaemon, "--reply-match-timeout-s", "5"},
                            {{"RDESIGN_DOMAIN", std::to_string(TestDomain())}}, 10s);
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.err.find("--reply-match-timeout-s"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("removed"), std::string::npos) << run.err;
}

TEST(ClientId, OnlyPartitionSafeCharactersAreAccepted) {
  for (const std::string& good :
       std::vector<std::string>{"host-12-345", "a.b:c@d+e_f", "X", std::string(128, 'x')}) {
    EXPECT_TRUE(dds::ValidateClientId(good).ok()) << good;
  }
  for (const std::string& bad :
       std::vector<std::string>{"", "*", "client?", "c[1]", "back\\slash", "it's", "say\"hi\"",
                                "two words", std::string(129, 'x')}) {
    const Status status = dds::ValidateClientId(bad);
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_EQ(status.field_path(), "client_id") << bad;
  }
  EXPECT_EQ(dds::ClientPartition("host-1"), "rdesign.client.host-1");
}

TEST(ClientId, ServiceClientRefusesAWildcardClientId) {
  client::ClientOptions options;
  options.client_id = "everyone*";
  auto created = client::ServiceClient::Create(options);
  ASSERT_FALSE(created.ok());
  EXPECT_EQ(created.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(created.status().field_path(), "client_id");
  EXPECT_NE(created.status().message().find("wildcards"), std::string::npos)
      << created.status().ToString();
}

// The route table's bounds (no daemon: the routes of this process's participant). A route is
// evicted beyond the cap, least recently used first, only when nobody holds it and nothing is
// held or unacknowledged in it; idle routes go after the idle timeout under the same rule.
TEST(ClientRoutes, EvictOnlyUnheldAcknowledgedRoutesLeastRecentlyUsedFirst) {
  const dds::DdsOptions options = InProcessUdpDds();
  auto participant = dds::Participant::Create(options, "routes");
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  auto endpoint = dds::MakeServerEndpoint(**participant, "test_sleep", "routes-test", [] {});
  ASSERT_TRUE(endpoint.ok()) << endpoint.status().ToString();
  {
    dds::ClientRoutes routes(**participant, 2, std::chrono::hours(1), std::chrono::hours(1), 64,
                             nullptr);
    auto c1 = routes.Get("c1");
    ASSERT_TRUE(c1.ok());
    ASSERT_NE((*c1)->Reply(0, **endpoint), nullptr);  // a reply writer in partition c1
    c1->reset();
    auto c2 = routes.Get("c2");
    auto c3 = routes.Get("c3");  // over the cap: c1 (unheld, nothing written) goes
    EXPECT_EQ(routes.size(), 2u);
    EXPECT_EQ(routes.evicted(), 1u);
    auto c4 = routes.Get("c4");  // c2 and c3 are held: over the cap until released
    EXPECT_EQ(routes.size(), 3u);
    c2->reset();
    routes.Sweep();
    EXPECT_EQ(routes.size(), 2u);  // c2, the least recently used, went
    // A reply held for a requester that never matched keeps its route.
    ASSERT_NE((*c3)->Reply(0, **endpoint), nullptr);
    idl::ReplyHeader header;
    header.client_id("c3");
    header.request_id(9);
    (*c3)->Hold(0, eprosima::fastrtps::rtps::GuidPrefix_t(), header, nullptr, {});
    EXPECT_EQ((*c3)->held(), 1u);
    EXPECT_FALSE((*c3)->AllAcknowledged());
    c3->reset();
    c4->reset();
    auto c5 = routes.Get("c5");  // over the cap: c3 is the LRU but holds a reply, so c4 goes
    EXPECT_EQ(routes.size(), 2u);
    EXPECT_EQ(routes.evicted(), 3u);
    auto again = routes.Get("c3");
    ASSERT_TRUE(again.ok());
    EXPECT_EQ((*again)->held(), 1u);  // the same route, the reply still held
    EXPECT_EQ(routes.created(), 5u);
    const Status bad = routes.Get("c*").status();
    EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(bad.field_path(), "client_id");
  }
  {
    dds::ClientRoutes routes(**participant, 8, std::chrono::milliseconds(0),
                             std::chrono::milliseconds(0), 64, nullptr);
    for (const char* id : {"i1", "i2", "i3"}) ASSERT_TRUE(routes.Get(id).ok());
    auto i3 = routes.Get("i3");
    ASSERT_NE((*i3)->Reply(0, **endpoint), nullptr);
    (*i3)->Hold(0, eprosima::fastrtps::rtps::GuidPrefix_t(), idl::ReplyHeader(), nullptr, {});
    i3->reset();
    std::this_thread::sleep_for(5ms);
    routes.Sweep();  // idle: i1 and i2 go, i3 holds a reply
    EXPECT_EQ(routes.size(), 1u);
    EXPECT_EQ(routes.FlushHeld(), 0);  // never matched: dropped after the (zero) hold TTL
    routes.Sweep();
    EXPECT_EQ(routes.size(), 0u);
  }
  endpoint->reset();
}

// Nothing waits for a held reply, so held replies are bounded over every route together: a
// client that never listens, even under fresh client ids, cannot pin more than `max_held`.
// Beyond it an unmatched reply is dropped (its retry is answered from the cache); a slot comes
// back when a held reply goes (written, or past the hold TTL).
TEST(ClientRoutes, HeldRepliesAreBoundedOverAllRoutesAndBeyondTheBoundAreDroppedNotHeld) {
  const dds::DdsOptions options = InProcessUdpDds();
  auto participant = dds::Participant::Create(options, "routes-budget");
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  auto endpoint = dds::MakeServerEndpoint(**participant, "test_sleep", "routes-budget", [] {});
  ASSERT_TRUE(endpoint.ok()) << endpoint.status().ToString();
  {
    using Delivery = dds::ClientRoute::Delivery;
    const eprosima::fastrtps::rtps::GuidPrefix_t nobody;  // matches no reader
    auto header = [](std::uint64_t request_id) {
      idl::ReplyHeader h;
      h.request_id(request_id);
      return h;
    };
    dds::ClientRoutes routes(**participant, 8, std::chrono::hours(1), std::chrono::milliseconds(0),
                             /*max_held=*/2, nullptr);
    auto a = routes.Get("budget-a");
    auto b = routes.Get("budget-b");
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ((*a)->WriteOrHold(0, **endpoint, nobody, header(1), nullptr, {}), Delivery::kHeld);
    EXPECT_EQ((*b)->WriteOrHold(0, **endpoint, nobody, header(2), nullptr, {}), Delivery::kHeld);
    // The bound is over both routes, not per route.
    EXPECT_EQ((*a)->WriteOrHold(0, **endpoint, nobody, header(3), nullptr, {}), Delivery::kDropped);
    EXPECT_EQ((*b)->WriteOrHold(0, **endpoint, nobody, header(4), nullptr, {}), Delivery::kDropped);
    EXPECT_EQ(routes.held(), 2u);
    EXPECT_EQ((*a)->held(), 1u);
    EXPECT_EQ((*b)->held(), 1u);
    std::this_thread::sleep_for(5ms);
    EXPECT_EQ(routes.FlushHeld(), 0);  // past the (zero) TTL: both dropped, none written
    EXPECT_EQ(routes.held(), 0u);
    EXPECT_EQ((*a)->WriteOrHold(0, **endpoint, nobody, header(5), nullptr, {}), Delivery::kHeld);
    EXPECT_EQ(routes.held(), 1u);
  }
  endpoint->reset();
}

// The routes' flusher in one process, no daemon: a reply held for a requester is written as
// soon as the writer matches that requester's reader (the match event; no status loop runs
// here), and exactly once. And a writer made while the requester's reader is already known
// matches from inside create_datawriter, under the route's lock: the listener only signals,
// so this neither deadlocks nor loses the reply.
TEST(ClientRoutes, HeldReplyIsWrittenByTheFlusherTheMomentTheWriterMatchesTheRequester) {
  const dds::DdsOptions options = InProcessUdpDds();
  auto service = dds::Participant::Create(options, "routes-service");
  auto requester = dds::Participant::Create(options, "routes-requester");
  ASSERT_TRUE(service.ok() && requester.ok());
  std::mutex discovered_mutex;
  std::set<std::string> discovered;  // reply partitions of readers the service discovered
  (*service)->SetReaderDiscovered(
      [&](const std::string&, const std::vector<std::string>& partitions) {
        std::lock_guard<std::mutex> lock(discovered_mutex);
        discovered.insert(partitions.begin(), partitions.end());
      });
  auto endpoint = dds::MakeServerEndpoint(**service, "test_sleep", "routes-flusher", [] {});
  ASSERT_TRUE(endpoint.ok()) << endpoint.status().ToString();
  const auto requester_prefix = (*requester)->get()->guid().guidPrefix;
  std::vector<eprosima::fastdds::dds::Subscriber*> subscribers;
  auto reader_for = [&](const std::string& client_id) {
    subscribers.push_back((*requester)->CreateSubscriber(dds::ClientPartition(client_id)));
    auto reader =
        dds::MakeClientEndpoint(**requester, "test_sleep", client_id, subscribers.back(), [] {});
    EXPECT_TRUE(reader.ok()) << reader.status().ToString();
    return reader.ok() ? std::move(*reader) : nullptr;
  };
  auto header_for = [](const std::string& client_id, std::uint64_t request_id) {
    idl::ReplyHeader header;
    header.client_id(client_id);
    header.request_id(request_id);
    header.status(idl::STATUS_OK);
    return header;
  };
  const json result = *TestSleepKind().run(Sleep(5, 0), RunControl());
  {
    dds::ClientRoutes routes(**service, 8, std::chrono::hours(1), std::chrono::hours(1), 64,
                             nullptr);
    // 1. The writer exists, the requester's reader does not: held, then written on the match.
    auto late = routes.Get("late");
    ASSERT_TRUE(late.ok());
    EXPECT_EQ(
        (*late)->WriteOrHold(0, **endpoint, requester_prefix, header_for("late", 1), &result, {}),
        dds::ClientRoute::Delivery::kHeld);
    EXPECT_EQ((*late)->held(), 1u);
    std::this_thread::sleep_for(300ms);
    EXPECT_EQ((*late)->held(), 1u);  // nothing matched, nothing written into the void
    auto late_reader = reader_for("late");
    ASSERT_NE(late_reader, nullptr);
    dds::ReceivedReply reply;
    ASSERT_TRUE(WaitUntil([&] { return late_reader->TakeReply(&reply); }, 10s))
        << "writer matched " << (*late)->Reply(0, **endpoint)->matches().count()
        << " readers, reader matched " << late_reader->reply_matches().count() << " writers, held "
        << (*late)->held();
    EXPECT_EQ(reply.header.request_id(), 1u);
    ASSERT_TRUE(reply.result.ok()) << reply.result.status().ToString();
    EXPECT_EQ(reply.result->dump(), result.dump());
    EXPECT_EQ((*late)->held(), 0u);
    // 2. The reader is known before the writer is made: the writer matches it while it is
    // being created; the reply goes out (written at once, or held and flushed), once.
    auto early_reader = reader_for("early");
    ASSERT_NE(early_reader, nullptr);
    ASSERT_TRUE(WaitUntil(
        [&] {
          std::lock_guard<std::mutex> lock(discovered_mutex);
          return discovered.count(dds::ClientPartition("early")) > 0;
        },
        10s));
    auto early = routes.Get("early");
    ASSERT_TRUE(early.ok());
    const auto delivery =
        (*early)->WriteOrHold(0, **endpoint, requester_prefix, header_for("early", 2), &result, {});
    EXPECT_TRUE(delivery == dds::ClientRoute::Delivery::kWritten ||
                delivery == dds::ClientRoute::Delivery::kHeld);
    ASSERT_TRUE(WaitUntil([&] { return early_reader->TakeReply(&reply); }, 10s));
    EXPECT_EQ(reply.header.request_id(), 2u);
    // Exactly one reply each: nothing more arrives.
    std::this_thread::sleep_for(300ms);
    EXPECT_FALSE(late_reader->TakeReply(&reply));
    EXPECT_FALSE(early_reader->TakeReply(&reply));
    late_reader.reset();
    early_reader.reset();
  }
  for (auto* subscriber : subscribers) (*requester)->DeleteSubscriber(subscriber);
  (*service)->SetReaderDiscovered(nullptr);
  endpoint->reset();
}

// A keyed type that writes fixed bytes as the whole serialized sample, registered under a real
// type's name: how a malformed sample of that type looks on the wire.
class RawBytesType : public eprosima::fastdds::dds::TopicDataType {
 public:
  RawBytesType(const std::string& name, std::vector<unsigned char> bytes)
      : bytes_(std::move(bytes)) {
    setName(name.c_str());
    m_typeSize = static_cast<uint32_t>(bytes_.size() + 8);
    m_isGetKeyDefined = true;
  }
  bool serialize(void*, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    if (bytes_.size() > payload->max_size) return false;
    std::memcpy(payload->data, bytes_.data(), bytes_.size());
    payload->length = static_cast<uint32_t>(bytes_.size());
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void*) override {
    const auto size = static_cast<uint32_t>(bytes_.size());
    return [size] { return size; };
  }
  void* createData() override { return new char; }
  void deleteData(void* data) override { delete static_cast<char*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool) override {
    for (int i = 0; i < 16; ++i) handle->value[i] = 0x5a;
    return true;
  }

 private:
  std::vector<unsigned char> bytes_;
};

// fastddsgen 2.3's deserialize() throws on a bad encapsulation header (the fuzzer's find): a
// malformed sample on rdesign/status (no content filter on that reader) must be dropped by the
// client's status reader (dds/take_next_valid.h), not terminate the client from a listener.
TEST_P(ServiceTest, MalformedStatusSampleIsDroppedAndTheClientKeepsWorking) {
  std::ifstream corpus(
      std::string(RDESIGN_SOURCE_DIR) + "/tests/fuzz/corpus/idl/bad_encapsulation_weighting.cdr",
      std::ios::binary);
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(corpus)),
                                   std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1u);
  bytes.erase(bytes.begin());  // the fuzzer's selector byte; the rest is the payload
  Process daemon = StartDaemon(kTestDaemon, "svc");
  auto client = Client();
  ASSERT_TRUE(client->WaitForInstance("test_sleep", 15s));

  dds::DdsOptions options;
  options.domain = TestDomain();
  options.profile = profile();
  options.profiles_file = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
  auto rogue = dds::Participant::Create(options, "malformed-status");
  ASSERT_TRUE(rogue.ok()) << rogue.status().ToString();
  auto* topic =
      (*rogue)->GetTopic(dds::kStatusTopic, eprosima::fastdds::dds::TypeSupport(new RawBytesType(
                                                idl::ServiceStatusPubSubType().getName(), bytes)));
  dds::WriterMatchListener matched;
  auto* writer = (*rogue)->CreateWriter(topic, "rdesign_status_writer", &matched);
  ASSERT_NE(writer, nullptr);
  // Matched the client's status reader (and the watcher's below): the samples do reach it.
  ASSERT_TRUE(WaitUntil([&] { return matched.tracker.count() >= 1; }, 10s));
  char unused = 0;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(writer->write(&unused));
  ASSERT_EQ(writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0)),
            ReturnCode_t::RETCODE_OK);
  // Still alive, still seeing the instance, still served.
  ASSERT_TRUE(StatusOf(*client, "svc"));
  const client::CallResult reply = client->Call("test_sleep", Sleep(2, 0));
  EXPECT_TRUE(reply.status.ok()) << reply.status.ToString();
  (*rogue)->DeleteWriter(writer);
}

INSTANTIATE_TEST_SUITE_P(Transports, ClientStartTest, ::testing::Values("rdesign_udp"),
                         [](const auto&) { return std::string("Udp"); });
INSTANTIATE_TEST_SUITE_P(Transports, ServiceTest, ::testing::Values("rdesign_udp", "rdesign_shm"),
                         [](const auto& info) {
                           return info.param == "rdesign_udp" ? std::string("Udp")
                                                              : std::string("Shm");
                         });

}  // namespace
}  // namespace rdesign::testing
