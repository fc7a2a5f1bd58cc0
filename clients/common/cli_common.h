// Pieces every command-line client shares: exit codes, result files, error printing.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "rdesign/core/status.h"

namespace rdesign::cli {

// 0 for OK, otherwise 1 + the StatusCode number (INVALID_ARGUMENT -> 2, INFEASIBLE -> 3, ...),
// so scripts can tell a bad request from an infeasible design. Documented in docs/cli.md.
int ExitCodeFor(const Status& status);

// Writes JSON to `path` atomically (temporary file, then rename), so a failed run never leaves
// a half-written result behind.
Status WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& value);
// The same for any text.
Status WriteTextFile(const std::filesystem::path& path, const std::string& text);

// "rdesign: INVALID_ARGUMENT: $.plant.legs[0].R: must be > 0 (got -1)" on stderr.
void PrintError(const std::string& program, const Status& status);

}  // namespace rdesign::cli
