// rdesign-cyclone KIND REQUEST.json --output RESULT.json: one request to rdesignd over Cyclone
// DDS (clients/cyclone/cyclone_client.h). The result file holds the result JSON exactly as
// `rdesign KIND REQUEST.json --output RESULT.json` writes it. Cyclone is configured the Cyclone
// way (CYCLONEDDS_URI); docs/service.md shows a configuration that reaches rdesignd.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "common/cli_common.h"
#include "cyclone_client.h"
#include "rdesign/io/json_cursor.h"

namespace {

constexpr const char* kProgram = "rdesign-cyclone";

// RDESIGN_DOMAIN as rdesignd reads it; a text that is not an integer is refused by name.
rdesign::StatusOr<int> DomainFromEnvironment() {
  const char* text = std::getenv("RDESIGN_DOMAIN");
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (*end != '\0') {
    return rdesign::InvalidArgument(
        "--domain", std::string("RDESIGN_DOMAIN is not an integer: \"") + text + "\"");
  }
  return static_cast<int>(value);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"One request to rdesignd over Cyclone DDS (set CYCLONEDDS_URI to reach it)"};
  std::string kind, request_path, output_path;
  rdesign::cyclone::ClientOptions options;
  app.add_option("kind", kind, "Request kind (placement, weighting, diagnose, ...)")->required();
  app.add_option("request", request_path, "Request JSON file")->required();
  app.add_option("--output", output_path, "Where to write the result JSON")->required();
  auto* domain =
      app.add_option("--domain", options.domain, "DDS domain (default RDESIGN_DOMAIN or 0)");
  app.add_option("--client-id", options.client_id,
                 "Client id; names the reply partition rdesign.client.<id>");
  app.add_option("--instance", options.instance, "Only this rdesignd instance");
  app.add_option("--timeout", options.timeout_s, "Seconds to wait for an instance and the reply")
      ->default_val(120);
  app.add_option("--resend-interval", options.resend_interval_s,
                 "Seconds without a reply before the request is sent again (same request id)")
      ->default_val(10);
  CLI11_PARSE(app, argc, argv);

  if (domain->count() == 0) {
    auto from_environment = DomainFromEnvironment();
    if (!from_environment.ok()) {
      rdesign::cli::PrintError(kProgram, from_environment.status());
      return rdesign::cli::ExitCodeFor(from_environment.status());
    }
    options.domain = *from_environment;
  }
  auto request = rdesign::io::ReadJsonFile(request_path);
  if (!request.ok()) {
    rdesign::cli::PrintError(kProgram, request.status());
    return rdesign::cli::ExitCodeFor(request.status());
  }
  auto client = rdesign::cyclone::Client::Create(options);
  if (!client.ok()) {
    rdesign::cli::PrintError(kProgram, client.status());
    return rdesign::cli::ExitCodeFor(client.status());
  }
  const rdesign::cyclone::CallOutcome outcome = (*client)->Call(kind, *request);
  if (!outcome.status.ok()) {
    rdesign::cli::PrintError(kProgram, outcome.status);
    return rdesign::cli::ExitCodeFor(outcome.status);
  }
  if (auto written = rdesign::cli::WriteJsonFile(output_path, outcome.result); !written.ok()) {
    rdesign::cli::PrintError(kProgram, written);
    return rdesign::cli::ExitCodeFor(written);
  }
  std::cerr << kProgram << ": " << kind << " answered by " << outcome.instance << "\n";
  return 0;
}
