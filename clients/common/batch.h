// `rdesign batch`: many design requests from one JSON-lines file, run over one service client
// (or in this process), their outcomes streamed to a JSON-lines file as they complete. The
// pieces are separate so each can be tested: reading the jobs, reading what an earlier run
// answered, one outcome line, the progress meter, and the loop that runs them.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "rdesign/core/status.h"

namespace rdesign::batch {

struct Job {
  std::string id;
  std::string kind;
  nlohmann::json request;
  int line = 0;  // 1-based line of the jobs file
};

// Reads a jobs file: one JSON object a line, {"id", "kind", "request"} or {"id", "kind",
// "request_file"} (relative paths against the jobs file's directory); blank lines are skipped.
// Every problem (invalid JSON, a missing or malformed id, a duplicate id, an unknown kind,
// neither or both of request and request_file, an unreadable request file) is refused as
// INVALID_ARGUMENT with the path "FILE:LINE: $.member", before anything runs.
StatusOr<std::vector<Job>> ReadJobs(const std::filesystem::path& path);

// What an earlier run wrote to `path`: id -> status name of each complete outcome line. A last
// line cut short (the batch was killed while writing it) is cut off the file, so appending
// continues on a line boundary. A missing file is an empty map.
StatusOr<std::map<std::string, std::string>> ReadAnswered(const std::filesystem::path& path);

// A result's summary: its own, else the first one a member carries (placement's design); null
// when it has none.
nlohmann::json ResultSummary(const nlohmann::json& result);

// The complete outcome lines of `path`, by id (the last one of an id when there are several).
StatusOr<std::map<std::string, nlohmann::json>> ReadOutcomes(const std::filesystem::path& path);

// The outcome line of a finished job: id, kind, line, status (and message, field_path when it
// failed), the result's summary, the chosen figures (JSON pointer -> value, those present), the
// path of the full result when kept, and where and how long it ran. The summary is the result's
// own, else the first one of its members (placement's design).
struct Outcome {
  Status status;
  nlohmann::json result;       // when status is OK
  std::string instance;        // the service instance that answered ("local" in-process)
  double run_ms = 0;           // the engine's time
  int attempts = 1;            // sends of the request id
};
nlohmann::json OutcomeLine(const Job& job, const Outcome& outcome,
                           const std::vector<std::string>& figures,
                           const std::string& result_file);

// Progress on stderr: on a terminal a bar with the rate and the time left, redrawn in place;
// otherwise one plain line per 5 % of the jobs.
class ProgressMeter {
 public:
  ProgressMeter(std::size_t total, bool terminal, std::FILE* out = stderr);
  void Done(bool ok);
  void Finish();

 private:
  void Draw();
  std::size_t total_;
  bool terminal_;
  std::FILE* out_;
  std::size_t done_ = 0;
  std::size_t failed_ = 0;
  int last_step_ = -1;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

struct BatchOptions {
  std::filesystem::path output;       // outcome lines, appended
  std::filesystem::path results_dir;  // full results as ID.result.json; empty: not kept
  bool resume = false;                // skip ids the output already answered
  bool retry_failed = false;          // with resume: run again those that failed
  int concurrency = 4;                // jobs in flight
  std::vector<std::string> figures;   // JSON pointers; empty: each kind's key figures
  bool progress = false;              // the bar even if stderr is not a terminal
  bool no_progress = false;
  const std::atomic<bool>* cancel = nullptr;  // stop taking jobs; in-flight ones are not written
};

// Runs one job; called from `concurrency` threads at once.
using JobRunner = std::function<Outcome(const Job& job)>;

struct BatchSummary {
  std::size_t total = 0;     // jobs in the file
  std::size_t skipped = 0;   // answered by an earlier run
  std::size_t ok = 0;
  std::size_t failed = 0;
  std::size_t not_run = 0;   // cancelled before they ran
};

// Runs the jobs not answered yet, writing each outcome line (flushed) as it completes. Errors:
// the output exists without `resume`, or cannot be written; a job's failure is its line.
StatusOr<BatchSummary> RunBatch(const std::vector<Job>& jobs, const JobRunner& run,
                                const BatchOptions& options);

}  // namespace rdesign::batch
