// rdesign: the command-line client. `rdesign KIND REQUEST.json --local --output RESULT.json`
// runs a design in-process; the same request goes to the service without --local.
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/cli_common.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"

namespace {
std::atomic<bool> g_cancel{false};
void OnSignal(int) { g_cancel.store(true); }

struct Options {
  std::string request_path;
  bool local = false;
  std::string output_path;
  std::string artifacts_dir;
  bool no_artifacts = false;
};

int RunKind(const rdesign::io::DesignKind& kind, const Options& options) {
  using rdesign::Status;
  auto request = rdesign::io::ReadJsonFile(options.request_path);
  if (!request.ok()) {
    rdesign::cli::PrintError("rdesign", request.status());
    return rdesign::cli::ExitCodeFor(request.status());
  }
  if (!options.local) {
    const Status status(rdesign::StatusCode::kUnavailable,
                        "this build has no service transport yet; run with --local");
    rdesign::cli::PrintError("rdesign", status);
    return rdesign::cli::ExitCodeFor(status);
  }
  rdesign::RunControl control;
  control.cancel_flag = &g_cancel;
  auto result = kind.run(*request, control);
  if (!result.ok()) {
    rdesign::cli::PrintError("rdesign", result.status());
    return rdesign::cli::ExitCodeFor(result.status());
  }
  const std::filesystem::path output =
      options.output_path.empty() ? std::filesystem::path(kind.name + "-result.json")
                                  : std::filesystem::path(options.output_path);
  if (Status s = rdesign::cli::WriteJsonFile(output, *result); !s.ok()) {
    rdesign::cli::PrintError("rdesign", s);
    return rdesign::cli::ExitCodeFor(s);
  }
  std::cout << "wrote " << output.string() << "\n";
  if (!options.no_artifacts && kind.write_artifacts) {
    const std::filesystem::path dir = options.artifacts_dir.empty()
                                          ? (output.has_parent_path() ? output.parent_path()
                                                                      : std::filesystem::path("."))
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
}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  CLI::App app{"rdesign: robust control design (weighting functions, sliding-mode pole "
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
    sub->callback([&options, &kind, &exit_code]() { exit_code = RunKind(kind, options); });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  }
  return exit_code;
}
