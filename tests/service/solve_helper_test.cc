// The helper processes that run placement solves for rdesignd (service/solve_helpers.h): the
// real rdesignd binary as helper, no DDS. Each test waits for the event it needs (a progress
// message from the helper) and asserts content, never elapsed time.
#include <gtest/gtest.h>
#include <signal.h>

#include <condition_variable>
#include <fstream>
#include <future>
#include <mutex>

#include "rdesign/io/design_registry.h"
#include "solve_helpers.h"

namespace rdesign::service {
namespace {

using nlohmann::json;

// A placement result has its timings at the top level only.
json WithoutTimings(json value) {
  value.erase("timing_ms");
  return value;
}

json LabArmRequest() {
  std::ifstream file(std::string(RDESIGN_SOURCE_DIR) + "/examples/placement_lab_arm.request.json");
  return json::parse(file);
}

std::unique_ptr<SolveHelperPool> StartPool(int helpers) {
  SolveHelperOptions options;
  options.executable = std::string(RDESIGN_BINARY_DIR) + "/bin/rdesignd";
  options.kind = "placement";
  options.helpers = helpers;
  auto pool = SolveHelperPool::Start(options);
  EXPECT_TRUE(pool.ok()) << pool.status().ToString();
  return pool.ok() ? std::move(*pool) : nullptr;
}

// Signals the first progress message of a run.
struct FirstProgress {
  std::mutex mutex;
  std::condition_variable changed;
  bool seen = false;
  RunControl Control() {
    RunControl control;
    control.progress = [this](double, std::string_view) {
      std::lock_guard<std::mutex> lock(mutex);
      seen = true;
      changed.notify_all();
    };
    return control;
  }
  bool Wait() {
    std::unique_lock<std::mutex> lock(mutex);
    return changed.wait_for(lock, std::chrono::seconds(120), [this] { return seen; });
  }
};

TEST(SolveHelpers, ResultsFromHelpersEqualTheInProcessResults) {
  auto pool = StartPool(2);
  ASSERT_NE(pool, nullptr);
  const json request = LabArmRequest();
  auto local = io::RunDesign("placement", request, RunControl{});
  ASSERT_TRUE(local.ok()) << local.status().ToString();
  // Two at once, one per helper.
  auto first = std::async(std::launch::async, [&] { return pool->Run(request, RunControl{}); });
  auto second = std::async(std::launch::async, [&] { return pool->Run(request, RunControl{}); });
  for (auto* f : {&first, &second}) {
    auto remote = f->get();
    ASSERT_TRUE(remote.ok()) << remote.status().ToString();
    EXPECT_EQ(WithoutTimings(*remote), WithoutTimings(*local));
  }
  // An error travels with its code and field path.
  json bad = request;
  bad["modes"] = 0;
  auto error = pool->Run(bad, RunControl{});
  auto local_error = io::RunDesign("placement", bad, RunControl{});
  ASSERT_FALSE(error.ok());
  EXPECT_EQ(error.status().code(), local_error.status().code());
  EXPECT_EQ(error.status().field_path(), local_error.status().field_path());
  EXPECT_EQ(error.status().message(), local_error.status().message());
}

TEST(SolveHelpers, AKilledHelperCostsOneRetriedSolveNeverALostOrWrongReply) {
  auto pool = StartPool(1);
  ASSERT_NE(pool, nullptr);
  const json request = LabArmRequest();
  const pid_t victim = pool->pids().at(0);
  FirstProgress progress;
  auto run = std::async(std::launch::async, [&] { return pool->Run(request, progress.Control()); });
  ASSERT_TRUE(progress.Wait()) << "no progress from the helper";
  ASSERT_EQ(kill(victim, SIGKILL), 0);
  auto result = run.get();
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  auto local = io::RunDesign("placement", request, RunControl{});
  ASSERT_TRUE(local.ok());
  EXPECT_EQ(WithoutTimings(*result), WithoutTimings(*local));
  EXPECT_EQ(pool->restarts(), 1);
  EXPECT_NE(pool->pids().at(0), victim);
  EXPECT_EQ(kill(pool->pids().at(0), 0), 0);  // the replacement is alive
}

TEST(SolveHelpers, CancelReachesTheHelperAndItServesTheNextRequest) {
  auto pool = StartPool(1);
  ASSERT_NE(pool, nullptr);
  const json request = LabArmRequest();
  std::atomic<bool> cancel{false};
  FirstProgress progress;
  RunControl control = progress.Control();
  control.cancel_flag = &cancel;
  auto run = std::async(std::launch::async, [&] { return pool->Run(request, control); });
  ASSERT_TRUE(progress.Wait());
  cancel = true;
  auto cancelled = run.get();
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.status().code(), StatusCode::kCancelled) << cancelled.status().ToString();
  EXPECT_EQ(pool->restarts(), 0);
  auto next = pool->Run(request, RunControl{});
  EXPECT_TRUE(next.ok()) << next.status().ToString();
}

}  // namespace
}  // namespace rdesign::service
