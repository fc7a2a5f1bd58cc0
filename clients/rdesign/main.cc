// rdesign: the command-line client. `rdesign KIND REQUEST.json --local --output RESULT.json`
// runs a design in-process; the same request goes to the service without --local.
// `rdesign batch JOBS.jsonl --output OUTCOMES.jsonl` runs many (common/batch.h), `rdesign sweep`
// varies a base request (common/sweep.h), `rdesign report` makes a result's page (common/report.h).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <chrono>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "common/batch.h"
#include "common/cli_common.h"
#include "common/report.h"
#include "common/sweep.h"
#include "rdesign/identification/timeseries_json.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "rdesign/io/plot.h"
#ifdef RDESIGN_HAVE_SERVICE
#include <spdlog/spdlog.h>

#include "common/service_client.h"
#endif

namespace {
std::atomic<bool> g_cancel{false};
void OnSignal(int) { g_cancel.store(true); }

struct Options {
  std::string request_path;
  bool local = false;
  std::string output_path;
  std::string artifacts_dir;
  bool no_artifacts = false;
#ifdef RDESIGN_HAVE_SERVICE
  // Service path (without --local).
  rdesign::client::ClientOptions client;
  double timeout_s = 0;
  double deadline_ms = 0;
  bool progress = false;
  bool no_progress = false;
#endif
};

#ifdef RDESIGN_HAVE_SERVICE
// The request to the service; the same result JSON as the local path, or the service's error.
rdesign::StatusOr<nlohmann::json> RunRemote(const rdesign::io::DesignKind& kind,
                                            const nlohmann::json& request, const Options& options) {
  rdesign::client::ClientOptions client = options.client;
  client.kinds = {kind.name};
  auto service = rdesign::client::ServiceClient::Create(client);
  if (!service.ok()) {
    // The id is checked (dds::ValidateClientId, and by DDS Security against the certificate's
    // grant) inside Create: name the option that set it.
    if (service.status().field_path() == "client_id") {
      return rdesign::InvalidArgument("--client-id (env RDESIGN_CLIENT_ID)",
                                      service.status().message());
    }
    return service.status();
  }
  const bool show_progress = !options.no_progress && (options.progress || isatty(2));
  std::mutex print_mutex;
  bool printed = false;
  rdesign::client::CallOptions call;
  call.timeout_s = options.timeout_s;
  call.deadline_ms = options.deadline_ms;
  call.cancel = &g_cancel;
  if (show_progress) {
    call.on_progress = [&](double fraction, const std::string& stage) {
      std::lock_guard<std::mutex> lock(print_mutex);
      const int width = 30;
      const int filled = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * width + 0.5);
      std::fprintf(stderr, "\r[%s%s] %3d%% %-30.30s", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), static_cast<int>(fraction * 100),
                   stage.c_str());
      std::fflush(stderr);
      printed = true;
    };
  }
  rdesign::client::CallResult reply = (*service)->Call(kind.name, request, call);
  {
    std::lock_guard<std::mutex> lock(print_mutex);
    if (printed) std::fprintf(stderr, "\n");
    call.on_progress = nullptr;
  }
  if (!reply.status.ok()) return reply.status;
  std::cerr << "rdesign: " << kind.name << " answered by " << reply.header.instance_id() << " in "
            << reply.header.timings().total_ms() << " ms (run " << reply.header.timings().run_ms()
            << " ms" << (reply.attempts > 1 ? ", " + std::to_string(reply.attempts) + " sends" : "")
            << ")\n";
  return std::move(reply.result);
}
#endif

#ifdef RDESIGN_HAVE_SERVICE
// The options of every command that talks to the service.
void AddServiceOptions(CLI::App* sub, rdesign::client::ClientOptions* client) {
  sub->add_option("--domain", client->dds.domain, "DDS domain id (env RDESIGN_DOMAIN)")
      ->each([client](const std::string&) { client->dds.invalid_domain_text.clear(); });
  sub->add_option("--profile", client->dds.profile,
                  "DDS participant profile (env RDESIGN_DDS_PROFILE)");
  sub->add_option("--profiles-file", client->dds.profiles_file,
                  "DDS XML profiles (env RDESIGN_DDS_PROFILES_FILE)");
  sub->add_option("--instance", client->target_instance,
                  "send to this rdesignd instance only (default: the least loaded)");
  sub->add_option("--client-id", client->client_id,
                  "this client's id, naming its reply partition (default: "
                  "<host>-<pid>-<random>); with DDS Security NAME or NAME-..., NAME the "
                  "certificate's CN")
      ->envname("RDESIGN_CLIENT_ID");
  sub->add_option("--failover-timeout", client->failover_timeout_s,
                  "seconds to wait for a live service (at start and after a loss)")
      ->capture_default_str();
}
#endif

int RunKind(const rdesign::io::DesignKind& kind, const Options& options) {
  using rdesign::Status;
  using rdesign::StatusOr;
  auto request = rdesign::io::ReadJsonFile(options.request_path);
  if (!request.ok()) {
    rdesign::cli::PrintError("rdesign", request.status());
    return rdesign::cli::ExitCodeFor(request.status());
  }
  rdesign::StatusOr<nlohmann::json> result = rdesign::InternalError("not run");
  if (options.local) {
    rdesign::RunControl control;
    control.cancel_flag = &g_cancel;
    control.data_files = rdesign::DataFileAccess::AnyPath();  // what this user can read
    result = kind.run(*request, control);
  } else {
#ifdef RDESIGN_HAVE_SERVICE
    // The service reads no file a request names (docs/security.md): the data files are read
    // here, by the reader --local uses, and travel inside the request.
    StatusOr<nlohmann::json> to_send =
        rdesign::io::EmbedDataFiles(kind, *request, rdesign::DataFileAccess::AnyPath());
    result = to_send.ok() ? RunRemote(kind, *to_send, options) : to_send.status();
#else
    result = rdesign::Status(rdesign::StatusCode::kUnavailable,
                             "this build has no service transport; run with --local");
#endif
  }
  if (!result.ok()) {
    rdesign::cli::PrintError("rdesign", result.status());
    return rdesign::cli::ExitCodeFor(result.status());
  }
  const std::filesystem::path output = options.output_path.empty()
                                           ? std::filesystem::path(kind.name + "-result.json")
                                           : std::filesystem::path(options.output_path);
  if (Status s = rdesign::cli::WriteJsonFile(output, *result); !s.ok()) {
    rdesign::cli::PrintError("rdesign", s);
    return rdesign::cli::ExitCodeFor(s);
  }
  std::cout << "wrote " << output.string() << "\n";
  if (!options.no_artifacts && kind.write_artifacts) {
    const std::filesystem::path dir =
        options.artifacts_dir.empty()
            ? (output.has_parent_path() ? output.parent_path() : std::filesystem::path("."))
            : std::filesystem::path(options.artifacts_dir);
    auto files = kind.write_artifacts(*request, *result, dir, output.stem().string());
    if (!files.ok()) {
      // The result is already safe on disk; a missing plotting tool must not hide it.
      rdesign::cli::PrintError("rdesign", files.status().WithContext("artefacts not written"));
      return rdesign::cli::ExitCodeFor(files.status());
    }
    for (const auto& f : *files) std::cout << "wrote " << f.string() << "\n";
  }
  return 0;
}

// `rdesign batch`: the jobs of a JSON-lines file, in this process or over one service client.
struct BatchCommand {
  std::string jobs_path;   // batch
  std::string sweep_path;  // sweep
  std::string table;       // sweep: comma-separated JSON pointers of the table's figures
  std::string table_file;  // sweep: the CSV (default: beside the output, .csv)
  bool no_plots = false;   // sweep
  bool report = false;     // batch, sweep: HTML reports (common/report.h)
  rdesign::batch::BatchOptions batch;
  std::string figures;  // comma-separated JSON pointers
  bool local = false;
  int jobs = 2;  // --local: jobs at once
#ifdef RDESIGN_HAVE_SERVICE
  rdesign::client::ClientOptions client;
  double timeout_s = 0;
  int retries = 2;
#endif
};

rdesign::batch::Outcome RunJobLocally(const rdesign::batch::Job& job) {
  rdesign::RunControl control;
  control.cancel_flag = &g_cancel;
  control.data_files = rdesign::DataFileAccess::AnyPath();
  const auto start = std::chrono::steady_clock::now();
  rdesign::StatusOr<nlohmann::json> result = rdesign::io::RunDesign(job.kind, job.request, control);
  rdesign::batch::Outcome outcome;
  outcome.run_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  outcome.instance = "local";
  outcome.status = result.ok() ? rdesign::Status() : result.status();
  if (result.ok()) outcome.result = std::move(*result);
  return outcome;
}

#ifdef RDESIGN_HAVE_SERVICE
// Errors after which the same request id is sent again: the service may answer it then, and
// answers an already computed one from its cache.
bool Retryable(rdesign::StatusCode code) {
  return code == rdesign::StatusCode::kUnavailable ||
         code == rdesign::StatusCode::kResourceExhausted ||
         code == rdesign::StatusCode::kShuttingDown;
}

rdesign::batch::Outcome RunJobRemotely(rdesign::client::ServiceClient& service,
                                       const rdesign::batch::Job& job, const BatchCommand& c) {
  rdesign::batch::Outcome outcome;
  outcome.attempts = 0;
  const rdesign::io::DesignKind& kind = *rdesign::io::FindDesignKind(job.kind);
  rdesign::StatusOr<nlohmann::json> to_send =
      rdesign::io::EmbedDataFiles(kind, job.request, rdesign::DataFileAccess::AnyPath());
  if (!to_send.ok()) {
    outcome.status = to_send.status();
    return outcome;
  }
  rdesign::client::CallOptions call;
  call.timeout_s = c.timeout_s;
  call.cancel = &g_cancel;
  call.request_id = service.NewRequestId();
  for (int attempt = 0;; ++attempt) {
    rdesign::client::CallResult reply = service.Call(job.kind, *to_send, call);
    outcome.attempts += reply.attempts;
    outcome.status = reply.status;
    if (reply.status.ok()) {
      outcome.result = std::move(reply.result);
      outcome.instance = reply.header.instance_id();
      outcome.run_ms = reply.header.timings().run_ms();
      return outcome;
    }
    if (!Retryable(reply.status.code()) || attempt >= c.retries || g_cancel.load()) return outcome;
    std::this_thread::sleep_for(std::chrono::milliseconds(500 << attempt));
  }
}
#endif

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

rdesign::StatusOr<std::vector<std::string>> Pointers(const std::string& list,
                                                    const std::string& option) {
  std::vector<std::string> pointers = SplitList(list);
  for (const auto& pointer : pointers) {
    if (pointer.front() != '/') {
      return rdesign::InvalidArgument(option, "\"" + pointer +
                                                  "\" is not a JSON pointer (starts with /)");
    }
  }
  return pointers;
}

rdesign::StatusOr<rdesign::batch::BatchSummary> RunJobs(
    const std::vector<rdesign::batch::Job>& jobs, BatchCommand& c) {
  c.batch.cancel = &g_cancel;
  if (c.local) {
    if (c.jobs < 1) return rdesign::InvalidArgument("--jobs", "must be >= 1");
    c.batch.concurrency = c.jobs;
    return rdesign::batch::RunBatch(jobs, RunJobLocally, c.batch);
  }
#ifdef RDESIGN_HAVE_SERVICE
  if (c.batch.concurrency < 1) return rdesign::InvalidArgument("--concurrency", "must be >= 1");
  if (c.retries < 0) return rdesign::InvalidArgument("--retries", "must be >= 0");
  std::set<std::string> kinds;
  for (const auto& job : jobs) kinds.insert(job.kind);
  c.client.kinds.assign(kinds.begin(), kinds.end());
  RDESIGN_ASSIGN_OR_RETURN(auto service, rdesign::client::ServiceClient::Create(c.client));
  return rdesign::batch::RunBatch(
      jobs, [&](const rdesign::batch::Job& job) { return RunJobRemotely(*service, job, c); },
      c.batch);
#else
  return rdesign::Status(rdesign::StatusCode::kUnavailable,
                         "this build has no service transport; run with --local");
#endif
}

rdesign::Status WriteJobReports(const std::vector<rdesign::batch::Job>& jobs,
                                const BatchCommand& c);

rdesign::StatusOr<rdesign::batch::BatchSummary> RunBatchCommand(BatchCommand& c) {
  RDESIGN_ASSIGN_OR_RETURN(const std::vector<rdesign::batch::Job> jobs,
                           rdesign::batch::ReadJobs(c.jobs_path));
  RDESIGN_ASSIGN_OR_RETURN(c.batch.figures, Pointers(c.figures, "--figures"));
  if (c.report && c.batch.results_dir.empty()) {
    return rdesign::InvalidArgument("--report", "needs --results-dir (the reports go there)");
  }
  RDESIGN_ASSIGN_OR_RETURN(const rdesign::batch::BatchSummary summary, RunJobs(jobs, c));
  if (c.report) RDESIGN_RETURN_IF_ERROR(WriteJobReports(jobs, c));
  return summary;
}

// The sweep's jobs as a batch, then its table and plots (the figures: --table, else the
// kind's key figures).
rdesign::StatusOr<rdesign::batch::BatchSummary> RunSweepCommand(BatchCommand& c) {
  RDESIGN_ASSIGN_OR_RETURN(const rdesign::sweep::Sweep sweep,
                           rdesign::sweep::ReadSweep(c.sweep_path));
  RDESIGN_ASSIGN_OR_RETURN(std::vector<std::string> table, Pointers(c.table, "--table"));
  if (table.empty()) table = rdesign::io::FindDesignKind(sweep.kind)->key_figures;
  c.batch.figures = table;
  const std::vector<rdesign::batch::Job> jobs = rdesign::sweep::Expand(sweep);
  RDESIGN_ASSIGN_OR_RETURN(const rdesign::batch::BatchSummary summary, RunJobs(jobs, c));
  std::filesystem::path csv = c.table_file;
  if (csv.empty()) csv = std::filesystem::path(c.batch.output).replace_extension(".csv");
  RDESIGN_ASSIGN_OR_RETURN(const rdesign::sweep::Table rows,
                           rdesign::sweep::MakeTable(sweep, jobs, c.batch.output, table));
  RDESIGN_RETURN_IF_ERROR(rdesign::sweep::WriteCsv(rows, csv));
  std::cout << "wrote " << csv.string() << "\n";
  if (c.no_plots && !c.report) return summary;
  const std::filesystem::path output = c.batch.output;
  auto plots = rdesign::sweep::PlotFigures(
      sweep, jobs, output, table, output.has_parent_path() ? output.parent_path() : ".",
      output.stem().string());
  if (!plots.ok()) {
    // The outcomes and the table are on disk; a missing gnuplot must not hide them.
    rdesign::cli::PrintError("rdesign", plots.status().WithContext("plots not written"));
    return summary;
  }
  for (const auto& f : *plots) std::cout << "wrote " << f.string() << "\n";
  if (c.report) {
    std::vector<std::filesystem::path> svgs;
    for (const auto& png : *plots) {
      RDESIGN_ASSIGN_OR_RETURN(
          auto svg, rdesign::io::RenderScriptAs(std::filesystem::path(png).replace_extension(".gp"),
                                                rdesign::io::ImageFormat::kSvg));
      svgs.push_back(std::move(svg));
    }
    RDESIGN_ASSIGN_OR_RETURN(const nlohmann::json spec,
                             rdesign::io::ReadJsonFile(c.sweep_path));
    const std::filesystem::path page = std::filesystem::path(output).replace_extension(".html");
    RDESIGN_RETURN_IF_ERROR(rdesign::report::WritePage(
        page, rdesign::report::SweepPage("rdesign sweep of " + sweep.kind, rows, svgs, spec)));
    std::cout << "wrote " << page.string() << "\n";
  }
  return summary;
}

// A report beside each kept result of the batch's jobs that succeeded.
rdesign::Status WriteJobReports(const std::vector<rdesign::batch::Job>& jobs,
                                const BatchCommand& c) {
  RDESIGN_ASSIGN_OR_RETURN(const auto outcomes, rdesign::batch::ReadOutcomes(c.batch.output));
  for (const auto& job : jobs) {
    const auto found = outcomes.find(job.id);
    if (found == outcomes.end() || !found->second.contains("result_file")) continue;
    const std::filesystem::path file = found->second["result_file"].get<std::string>();
    RDESIGN_ASSIGN_OR_RETURN(const nlohmann::json result, rdesign::io::ReadJsonFile(file.string()));
    const std::filesystem::path scratch = c.batch.results_dir / (job.id + ".report-figures");
    RDESIGN_ASSIGN_OR_RETURN(
        const std::string page,
        rdesign::report::ResultPage(*rdesign::io::FindDesignKind(job.kind), job.request, result,
                                    scratch));
    std::filesystem::remove_all(scratch);
    RDESIGN_RETURN_IF_ERROR(
        rdesign::report::WritePage(c.batch.results_dir / (job.id + ".report.html"), page));
  }
  return rdesign::Status();
}

int ReportBatch(const rdesign::StatusOr<rdesign::batch::BatchSummary>& summary,
                const BatchCommand& c) {
  if (!summary.ok()) {
    rdesign::cli::PrintError("rdesign", summary.status());
    return rdesign::cli::ExitCodeFor(summary.status());
  }
  std::cerr << "rdesign: " << summary->total << " jobs: " << summary->ok << " ok, "
            << summary->failed << " failed, " << summary->skipped << " answered before, "
            << summary->not_run << " not run; outcomes in " << c.batch.output.string() << "\n";
  if (summary->not_run > 0) return rdesign::cli::ExitCodeFor(rdesign::Status(
                                       rdesign::StatusCode::kCancelled, "cancelled"));
  return summary->failed > 0 ? 1 : 0;
}

// Options shared by batch and sweep: where outcomes go, resuming, and how the jobs run.
void AddJobOptions(CLI::App* sub, BatchCommand* c) {
  sub->add_option("-o,--output", c->batch.output, "outcomes file (JSON lines, appended)")
      ->required();
  sub->add_option("--results-dir", c->batch.results_dir,
                  "keep each full result there as ID.result.json");
  sub->add_flag("--resume", c->batch.resume, "skip the ids the output file already answered");
  sub->add_flag("--retry-failed", c->batch.retry_failed,
                "with --resume, run the jobs that failed again");
  sub->add_flag("--local", c->local, "run in this process instead of on the service");
  sub->add_option("--jobs", c->jobs, "with --local: jobs at once")->capture_default_str();
  sub->add_flag("--progress", c->batch.progress, "progress bar even if stderr is no terminal");
  sub->add_flag("--no-progress", c->batch.no_progress, "no progress output");
#ifdef RDESIGN_HAVE_SERVICE
  AddServiceOptions(sub, &c->client);
  sub->add_option("--concurrency", c->batch.concurrency, "requests in flight to the service")
      ->capture_default_str();
  sub->add_option("--timeout", c->timeout_s, "give up on a job after this many seconds (0: never)");
  sub->add_option("--retries", c->retries,
                  "re-sends of a job's request id after UNAVAILABLE, RESOURCE_EXHAUSTED or "
                  "SHUTTING_DOWN")
      ->capture_default_str();
#endif
}

struct ReportCommand {
  std::string result_path;
  std::string request_path;
  std::string output_path;
};

rdesign::Status RunReportCommand(const ReportCommand& c) {
  RDESIGN_ASSIGN_OR_RETURN(const nlohmann::json result, rdesign::io::ReadJsonFile(c.result_path));
  const std::string schema = result.is_object() ? result.value("schema", std::string()) : "";
  const rdesign::io::DesignKind* kind = rdesign::io::FindDesignKindOfResult(schema);
  if (kind == nullptr) {
    return rdesign::InvalidArgument("$.schema", "not the schema of an rdesign result (got \"" +
                                                    schema + "\")");
  }
  nlohmann::json request;
  if (!c.request_path.empty()) {
    RDESIGN_ASSIGN_OR_RETURN(request, rdesign::io::ReadJsonFile(c.request_path));
  }
  std::filesystem::path output = c.output_path;
  if (output.empty()) output = std::filesystem::path(c.result_path).replace_extension(".html");
  std::filesystem::path scratch = output;
  scratch += ".figures";
  RDESIGN_ASSIGN_OR_RETURN(const std::string page,
                           rdesign::report::ResultPage(*kind, request, result, scratch));
  std::filesystem::remove_all(scratch);
  RDESIGN_RETURN_IF_ERROR(rdesign::report::WritePage(output, page));
  std::cout << "wrote " << output.string() << "\n";
  return rdesign::Status();
}

void AddReportCommand(CLI::App& app, ReportCommand* c, int* exit_code) {
  CLI::App* sub = app.add_subcommand(
      "report", "one self-contained HTML page of a result: summary, key figures, notes, plots "
                "(inline SVG), the request");
  sub->add_option("result", c->result_path, "result JSON file")->required();
  sub->add_option("--request", c->request_path,
                  "the request that produced it (shown, and needed for the plots)");
  sub->add_option("-o,--output", c->output_path, "the page (default: the result's .html)");
  sub->callback([c, exit_code]() {
    const rdesign::Status s = RunReportCommand(*c);
    if (!s.ok()) rdesign::cli::PrintError("rdesign", s);
    *exit_code = rdesign::cli::ExitCodeFor(s);
  });
}

void AddBatchCommands(CLI::App& app, BatchCommand* c, int* exit_code) {
  CLI::App* batch = app.add_subcommand(
      "batch", "run the jobs of a JSON-lines file ({\"id\", \"kind\", \"request\" or "
               "\"request_file\"} a line), outcomes streamed to a JSON-lines file");
  batch->add_option("jobs", c->jobs_path, "jobs file (JSON lines)")->required();
  batch->add_option("--figures", c->figures,
                    "JSON pointers of the result figures each outcome line carries, comma-"
                    "separated (default: each kind's key figures)");
  batch->add_flag("--report", c->report,
                  "an HTML report beside each kept result (needs --results-dir)");
  AddJobOptions(batch, c);
  batch->callback([c, exit_code]() { *exit_code = ReportBatch(RunBatchCommand(*c), *c); });

  CLI::App* sweep = app.add_subcommand(
      "sweep", "a base request with parameters varied (JSON pointers; values, ranges or seeded "
               "draws; grid or zipped), run as a batch, with a table and plots of the results");
  sweep->add_option("sweep", c->sweep_path, "sweep file (JSON; docs/cli.md)")->required();
  sweep->add_option("--table", c->table,
                    "JSON pointers of the result figures in the table and plots, comma-"
                    "separated (default: the kind's key figures)");
  sweep->add_option("--table-file", c->table_file, "the table (default: the output's .csv)");
  sweep->add_flag("--no-plots", c->no_plots, "write no plots");
  sweep->add_flag("--report", c->report, "an HTML report of the table and plots (OUTCOMES.html)");
  AddJobOptions(sweep, c);
  sweep->callback([c, exit_code]() { *exit_code = ReportBatch(RunSweepCommand(*c), *c); });
}

// `rdesign excite REQUEST.json --output SIGNAL.csv [--report REPORT.json]`: the excitation
// signal as CSV (t and the input column), and what it is (crest factor, the lines it excites)
// as JSON on stdout or in REPORT.json.
int RunExcite(const std::string& request_path, const std::string& output_path,
              const std::string& report_path) {
  auto request = rdesign::io::ReadJsonFile(request_path);
  rdesign::StatusOr<rdesign::identification::ExcitationRequest> read =
      request.ok() ? rdesign::identification::ReadExcitationRequest(*request) : request.status();
  if (!read.ok()) {
    rdesign::cli::PrintError("rdesign", read.status());
    return rdesign::cli::ExitCodeFor(read.status());
  }
  // The request reader has validated the options: what is left to fail is not the request's.
  auto signal = rdesign::identification::GenerateExcitation(read->options);
  if (!signal.ok()) {
    rdesign::cli::PrintError("rdesign", signal.status());
    return rdesign::cli::ExitCodeFor(signal.status());
  }
  const std::string csv = rdesign::identification::ExcitationToCsv(*signal, read->input);
  if (rdesign::Status s = rdesign::cli::WriteTextFile(output_path, csv); !s.ok()) {
    rdesign::cli::PrintError("rdesign", s);
    return rdesign::cli::ExitCodeFor(s);
  }
  const nlohmann::json report = rdesign::identification::ExcitationReportToJson(*signal, read->options);
  std::cerr << "wrote " << output_path << ": " << signal->u.size() << " samples, "
            << signal->periods << " period(s) of " << signal->samples_per_period
            << ", crest factor " << signal->crest_factor << ", "
            << signal->excited_lines.size() << " excited lines\n";
  if (report_path.empty()) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  if (rdesign::Status s = rdesign::cli::WriteJsonFile(report_path, report); !s.ok()) {
    rdesign::cli::PrintError("rdesign", s);
    return rdesign::cli::ExitCodeFor(s);
  }
  std::cerr << "wrote " << report_path << "\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
#ifdef RDESIGN_HAVE_SERVICE
  if (const char* level = std::getenv("RDESIGN_LOG_LEVEL"); level != nullptr) {
    spdlog::set_level(spdlog::level::from_str(level));
    spdlog::set_pattern("%H:%M:%S.%e %v");
  }
#endif
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  CLI::App app{
      "rdesign: robust control design (weighting functions, sliding-mode pole "
      "placement, sim-to-real diagnosis)"};
  app.require_subcommand(1);
  Options options;
  int exit_code = 0;
  for (const auto& kind : rdesign::io::DesignKinds()) {
    CLI::App* sub = app.add_subcommand(kind.name, kind.summary);
    sub->add_option("request", options.request_path, "request JSON file")->required();
    sub->add_flag("--local", options.local, "run in this process instead of on the service");
    sub->add_option("-o,--output", options.output_path, "result JSON file");
    sub->add_option("--artifacts-dir", options.artifacts_dir,
                    "where plots and exports go (default: beside the result)");
    sub->add_flag("--no-artifacts", options.no_artifacts, "write the result JSON only");
#ifdef RDESIGN_HAVE_SERVICE
    AddServiceOptions(sub, &options.client);
    sub->add_option("--timeout", options.timeout_s, "give up after this many seconds (0: never)");
    sub->add_option("--deadline-ms", options.deadline_ms,
                    "deadline the service enforces for this request (0: none)");
    sub->add_flag("--progress", options.progress, "show progress even if stderr is no terminal");
    sub->add_flag("--no-progress", options.no_progress, "never show progress");
#endif
    sub->callback([&options, &kind, &exit_code]() { exit_code = RunKind(kind, options); });
  }
  BatchCommand batch;
  AddBatchCommands(app, &batch, &exit_code);
  ReportCommand report;
  AddReportCommand(app, &report, &exit_code);
  std::string excite_request, excite_output, excite_report;
  CLI::App* excite = app.add_subcommand(
      "excite", "design an excitation signal (odd multisine or chirp) and write it as CSV");
  excite->add_option("request", excite_request, "excitation request JSON file")->required();
  excite->add_option("-o,--output", excite_output, "signal CSV file (t and the input)")->required();
  excite->add_option("--report", excite_report,
                     "write the report (crest factor, excited lines) here instead of stdout");
  excite->callback([&]() { exit_code = RunExcite(excite_request, excite_output, excite_report); });
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  }
  return exit_code;
}
