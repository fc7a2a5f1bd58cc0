#include "common/batch.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::batch {
namespace {

Status LineError(const std::filesystem::path& path, int line, const std::string& member,
                 const std::string& message) {
  return InvalidArgument(path.string() + ":" + std::to_string(line) + ": " + member, message);
}

// Ids name result files and travel in logs: a conservative character set.
bool ValidId(const std::string& id) {
  static const std::regex allowed("[A-Za-z0-9._:@+-]{1,128}");
  return std::regex_match(id, allowed) && id != "." && id != "..";
}

StatusOr<Job> ParseJob(const std::filesystem::path& path, int line, const std::string& text) {
  nlohmann::json value = nlohmann::json::parse(text, nullptr, false);
  if (value.is_discarded()) return LineError(path, line, "$", "not valid JSON");
  if (!value.is_object()) return LineError(path, line, "$", "must be an object");
  for (const auto& [key, member] : value.items()) {
    if (key != "id" && key != "kind" && key != "request" && key != "request_file") {
      return LineError(path, line, "$." + key,
                       "unknown member (expected id, kind, request or request_file)");
    }
  }
  Job job;
  job.line = line;
  if (!value.contains("id") || !value["id"].is_string()) {
    return LineError(path, line, "$.id", "required, a string");
  }
  job.id = value["id"].get<std::string>();
  if (!ValidId(job.id)) {
    return LineError(path, line, "$.id",
                     "must be 1-128 of the characters A-Z a-z 0-9 . _ : @ + - (got \"" + job.id +
                         "\")");
  }
  if (!value.contains("kind") || !value["kind"].is_string()) {
    return LineError(path, line, "$.kind", "required, a string");
  }
  job.kind = value["kind"].get<std::string>();
  if (io::FindDesignKind(job.kind) == nullptr) {
    std::string known;
    for (const auto& k : io::DesignKinds()) known += (known.empty() ? "" : ", ") + k.name;
    return LineError(path, line, "$.kind",
                     "unknown kind \"" + job.kind + "\" (known: " + known + ")");
  }
  const bool inline_request = value.contains("request");
  const bool file_request = value.contains("request_file");
  if (inline_request == file_request) {
    return LineError(path, line, "$", "needs exactly one of request and request_file");
  }
  if (inline_request) {
    if (!value["request"].is_object()) {
      return LineError(path, line, "$.request", "must be an object");
    }
    job.request = std::move(value["request"]);
    return job;
  }
  if (!value["request_file"].is_string()) {
    return LineError(path, line, "$.request_file", "must be a string");
  }
  std::filesystem::path file = value["request_file"].get<std::string>();
  if (file.is_relative()) file = path.parent_path() / file;
  StatusOr<nlohmann::json> request = io::ReadJsonFile(file.string());
  if (!request.ok()) {
    return LineError(path, line, "$.request_file", request.status().message());
  }
  job.request = std::move(*request);
  return job;
}

// The value at a JSON pointer, or null when the pointer is malformed or absent.
nlohmann::json At(const nlohmann::json& value, const std::string& pointer) {
  try {
    const nlohmann::json::json_pointer p(pointer);
    return value.contains(p) ? value.at(p) : nlohmann::json();
  } catch (const nlohmann::json::exception&) {
    return nlohmann::json();
  }
}

std::string Duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = std::lround(seconds);
  char text[32];
  std::snprintf(text, sizeof text, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return text;
}

std::vector<std::string> FiguresFor(const Job& job, const BatchOptions& options) {
  if (!options.figures.empty()) return options.figures;
  return io::FindDesignKind(job.kind)->key_figures;
}

Status PrepareOutput(const BatchOptions& options, std::set<std::string>* skip) {
  if (!options.resume && std::filesystem::exists(options.output)) {
    return InvalidArgument("--output", options.output.string() +
                                           " exists: --resume continues it, or remove it");
  }
  if (!options.resume) return Status();
  RDESIGN_ASSIGN_OR_RETURN(auto answered, ReadAnswered(options.output));
  for (const auto& [id, status] : answered) {
    if (options.retry_failed && status != "OK") continue;
    skip->insert(id);
  }
  return Status();
}

bool ReadWhole(const std::filesystem::path& path, std::string* content) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::stringstream buffer;
  buffer << in.rdbuf();
  *content = buffer.str();
  return true;
}

// Calls `f` with each complete line of `content` that is an outcome (an object with string id
// and status); returns the length up to the end of the last complete line.
std::size_t ForEachOutcome(const std::string& content,
                           const std::function<void(const nlohmann::json&)>& f) {
  std::size_t start = 0;
  for (std::size_t end; (end = content.find('\n', start)) != std::string::npos; start = end + 1) {
    const nlohmann::json line =
        nlohmann::json::parse(content.substr(start, end - start), nullptr, false);
    if (line.is_object() && line.contains("id") && line["id"].is_string() &&
        line.contains("status") && line["status"].is_string()) {
      f(line);
    }
  }
  return start;
}

}  // namespace

nlohmann::json ResultSummary(const nlohmann::json& result) {
  if (result.contains("summary")) return result["summary"];
  for (const auto& [key, member] : result.items()) {
    if (member.is_object() && member.contains("summary")) return member["summary"];
  }
  return nullptr;
}

StatusOr<std::vector<Job>> ReadJobs(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return Status(StatusCode::kUnavailable, "cannot read " + path.string(), "JOBS");
  std::vector<Job> jobs;
  std::map<std::string, int> seen;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    RDESIGN_ASSIGN_OR_RETURN(Job job, ParseJob(path, line, text));
    if (auto [at, inserted] = seen.emplace(job.id, line); !inserted) {
      return LineError(path, line, "$.id",
                       "duplicate id \"" + job.id + "\" (first on line " +
                           std::to_string(at->second) + ")");
    }
    jobs.push_back(std::move(job));
  }
  if (jobs.empty()) return InvalidArgument("JOBS", path.string() + " holds no job");
  return jobs;
}

StatusOr<std::map<std::string, std::string>> ReadAnswered(const std::filesystem::path& path) {
  std::map<std::string, std::string> answered;
  std::string content;
  if (!ReadWhole(path, &content)) return answered;
  const std::size_t complete = ForEachOutcome(content, [&](const nlohmann::json& line) {
    answered[line["id"].get<std::string>()] = line["status"].get<std::string>();
  });
  if (complete < content.size()) {
    std::error_code error;
    std::filesystem::resize_file(path, complete, error);
    if (error) {
      return Status(StatusCode::kUnavailable, "cannot cut the partial last line: " +
                                                  error.message(), "--output");
    }
  }
  return answered;
}

StatusOr<std::map<std::string, nlohmann::json>> ReadOutcomes(const std::filesystem::path& path) {
  std::string content;
  if (!ReadWhole(path, &content)) {
    return Status(StatusCode::kUnavailable, "cannot read " + path.string(), "--output");
  }
  std::map<std::string, nlohmann::json> outcomes;
  ForEachOutcome(content, [&](const nlohmann::json& line) {
    outcomes[line["id"].get<std::string>()] = line;
  });
  return outcomes;
}

nlohmann::json OutcomeLine(const Job& job, const Outcome& outcome,
                           const std::vector<std::string>& figures,
                           const std::string& result_file) {
  nlohmann::json line = {{"id", job.id},
                         {"kind", job.kind},
                         {"line", job.line},
                         {"status", std::string(StatusCodeName(outcome.status.code()))}};
  if (!outcome.status.ok()) {
    line["message"] = outcome.status.message();
    if (!outcome.status.field_path().empty()) line["field_path"] = outcome.status.field_path();
  } else {
    line["summary"] = ResultSummary(outcome.result);
    nlohmann::json chosen = nlohmann::json::object();
    for (const auto& pointer : figures) {
      nlohmann::json value = At(outcome.result, pointer);
      if (!value.is_null()) chosen[pointer] = std::move(value);
    }
    line["figures"] = std::move(chosen);
    if (!result_file.empty()) line["result_file"] = result_file;
  }
  line["instance"] = outcome.instance;
  line["run_ms"] = outcome.run_ms;
  line["attempts"] = outcome.attempts;
  return line;
}

ProgressMeter::ProgressMeter(std::size_t total, bool terminal, std::FILE* out)
    : total_(total), terminal_(terminal), out_(out) {}

void ProgressMeter::Done(bool ok) {
  ++done_;
  if (!ok) ++failed_;
  Draw();
}

void ProgressMeter::Draw() {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? done_ / elapsed : 0.0;
  const double left = rate > 0 ? (total_ - done_) / rate : NAN;
  const double fraction = total_ ? static_cast<double>(done_) / total_ : 1.0;
  if (terminal_) {
    const int width = 30;
    const int filled = static_cast<int>(fraction * width + 0.5);
    std::fprintf(out_, "\r[%s%s] %zu/%zu  %zu failed  %.1f jobs/s  ETA %s ",
                 std::string(filled, '#').c_str(), std::string(width - filled, ' ').c_str(),
                 done_, total_, failed_, rate, Duration(left).c_str());
    std::fflush(out_);
    return;
  }
  const int step = static_cast<int>(std::floor(fraction * 20.0 + 1e-9));  // 5 % steps
  if (step == last_step_) return;
  last_step_ = step;
  std::fprintf(out_, "batch: %3d %% (%zu/%zu, %zu failed, %.1f jobs/s, %s left)\n",
               static_cast<int>(std::floor(fraction * 100.0 + 1e-9)), done_, total_, failed_,
               rate, Duration(left).c_str());
  std::fflush(out_);
}

void ProgressMeter::Finish() {
  if (terminal_) std::fprintf(out_, "\n");
}

StatusOr<BatchSummary> RunBatch(const std::vector<Job>& jobs, const JobRunner& run,
                                const BatchOptions& options) {
  std::set<std::string> skip;
  RDESIGN_RETURN_IF_ERROR(PrepareOutput(options, &skip));
  if (!options.results_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(options.results_dir, error);
    if (error) return Status(StatusCode::kUnavailable, error.message(), "--results-dir");
  }
  std::ofstream out(options.output, std::ios::app);
  if (!out) {
    return Status(StatusCode::kUnavailable, "cannot write " + options.output.string(),
                  "--output");
  }
  BatchSummary summary;
  summary.total = jobs.size();
  std::vector<const Job*> todo;
  for (const Job& job : jobs) {
    if (skip.count(job.id)) {
      ++summary.skipped;
    } else {
      todo.push_back(&job);
    }
  }
  const bool terminal = !options.no_progress && (options.progress || isatty(2));
  ProgressMeter meter(todo.size(), terminal);
  std::mutex mutex;  // out, summary, meter
  std::atomic<std::size_t> next{0};
  Status write_error;
  auto worker = [&] {
    for (;;) {
      if (options.cancel != nullptr && options.cancel->load()) return;
      const std::size_t k = next.fetch_add(1);
      if (k >= todo.size()) return;
      const Job& job = *todo[k];
      const Outcome outcome = run(job);
      if (outcome.status.code() == StatusCode::kCancelled && options.cancel != nullptr &&
          options.cancel->load()) {
        return;  // not an answer: --resume runs it again
      }
      std::string result_file;
      Status kept;
      if (outcome.status.ok() && !options.results_dir.empty()) {
        const std::filesystem::path file = options.results_dir / (job.id + ".result.json");
        std::ofstream f(file);
        f << outcome.result.dump(2) << "\n";
        if (f) {
          result_file = file.string();
        } else {
          kept = Status(StatusCode::kUnavailable, "cannot write " + file.string(),
                        "--results-dir");
        }
      }
      const nlohmann::json line = OutcomeLine(job, outcome, FiguresFor(job, options), result_file);
      std::lock_guard<std::mutex> lock(mutex);
      out << line.dump() << "\n" << std::flush;
      if (!out && write_error.ok()) {
        write_error = Status(StatusCode::kUnavailable, "cannot write " + options.output.string(),
                             "--output");
      }
      if (!kept.ok() && write_error.ok()) write_error = kept;
      ++(outcome.status.ok() ? summary.ok : summary.failed);
      meter.Done(outcome.status.ok());
    }
  };
  std::vector<std::thread> threads;
  const int n = std::max(1, std::min<int>(options.concurrency, static_cast<int>(todo.size())));
  for (int t = 0; t < n; ++t) threads.emplace_back(worker);
  for (auto& thread : threads) thread.join();
  meter.Finish();
  summary.not_run = todo.size() - summary.ok - summary.failed;
  if (!write_error.ok()) return write_error;
  return summary;
}

}  // namespace rdesign::batch
