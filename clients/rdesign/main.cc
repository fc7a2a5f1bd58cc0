// rdesign: the command-line client. `rdesign KIND REQUEST.json --local --output RESULT.json`
// runs a design in-process; the same request goes to the service without --local.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <mutex>

#include "common/cli_common.h"
#include "rdesign/identification/timeseries_json.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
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
    sub->add_option("--domain", options.client.dds.domain, "DDS domain id (env RDESIGN_DOMAIN)")
        ->each([&](const std::string&) { options.client.dds.invalid_domain_text.clear(); });
    sub->add_option("--profile", options.client.dds.profile,
                    "DDS participant profile (env RDESIGN_DDS_PROFILE)");
    sub->add_option("--profiles-file", options.client.dds.profiles_file,
                    "DDS XML profiles (env RDESIGN_DDS_PROFILES_FILE)");
    sub->add_option("--instance", options.client.target_instance,
                    "send to this rdesignd instance only (default: the least loaded)");
    sub->add_option("--client-id", options.client.client_id,
                    "this client's id, naming its reply partition (default: "
                    "<host>-<pid>-<random>); with DDS Security NAME or NAME-..., NAME the "
                    "certificate's CN")
        ->envname("RDESIGN_CLIENT_ID");
    sub->add_option("--timeout", options.timeout_s, "give up after this many seconds (0: never)");
    sub->add_option("--deadline-ms", options.deadline_ms,
                    "deadline the service enforces for this request (0: none)");
    sub->add_option("--failover-timeout", options.client.failover_timeout_s,
                    "seconds to wait for a live service (at start and after a loss)")
        ->capture_default_str();
    sub->add_flag("--progress", options.progress, "show progress even if stderr is no terminal");
    sub->add_flag("--no-progress", options.no_progress, "never show progress");
#endif
    sub->callback([&options, &kind, &exit_code]() { exit_code = RunKind(kind, options); });
  }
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
