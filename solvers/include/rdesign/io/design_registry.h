// The one table of design request kinds. The CLI's --local path and the service both run a
// request through RunDesign(), so they share the same validation and the same engines; they
// differ only in transport. Artefacts (plots, exports) are made from the request and the
// *result JSON*, so a remote client can make them from a reply exactly as --local does.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"

namespace rdesign::io {

struct DesignKind {
  // Subcommand and IDL name: "weighting", "placement", "diagnose".
  std::string name;
  // One-line description for --help.
  std::string summary;
  // Validates the request only (the same parse that `run` starts with), cheap enough for the
  // service to reject a bad request before it takes a queue slot, and for the fuzzer.
  std::function<Status(const nlohmann::json& request)> validate;
  // Validates the request (errors carry its JSON path) and runs the engine.
  std::function<StatusOr<nlohmann::json>(const nlohmann::json& request, const RunControl&)> run;
  // Writes plots and exports for a finished result into `directory`, file names starting with
  // `stem`; returns the files written.
  std::function<StatusOr<std::vector<std::filesystem::path>>(
      const nlohmann::json& request, const nlohmann::json& result,
      const std::filesystem::path& directory, const std::string& stem)>
      write_artifacts;
};

// All kinds, in a fixed order.
const std::vector<DesignKind>& DesignKinds();
// nullptr for an unknown name.
const DesignKind* FindDesignKind(std::string_view name);

// Validates `request` as `kind_name` without running it.
Status ValidateDesign(std::string_view kind_name, const nlohmann::json& request);

// Runs `request` as `kind_name`: INVALID_ARGUMENT at "$" for an unknown kind.
StatusOr<nlohmann::json> RunDesign(std::string_view kind_name, const nlohmann::json& request,
                                   const RunControl& control);

// The error body that every surface writes for a failed request.
nlohmann::json StatusToJson(const Status& status);

}  // namespace rdesign::io
