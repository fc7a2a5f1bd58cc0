// The JSON layer of the weighting design: request parsing (the ONE validation, used by the CLI
// and the service), result encoding, and artefacts (plots, MATLAB and python-control exports).
// Formats: docs/weighting.md, docs/schemas/weighting-request.schema.json.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/weighting/design.h"

namespace rdesign::weighting {

inline constexpr const char* kWeightingResultSchema = "rdesign/weighting-result/1";

// Validates `request` (every error names its JSON path) and returns the engine's input.
StatusOr<WeightingRequest> ParseWeightingRequest(const nlohmann::json& request);

// The result document (keys in docs/weighting.md).
nlohmann::json WeightingResultToJson(const WeightingRequest& request,
                                     const WeightingResult& result);

// Parse + DesignWeighting + encode.
StatusOr<nlohmann::json> RunWeighting(const nlohmann::json& request, const RunControl& control);

// Writes, from the request and the result JSON (so a remote client can do it from a reply):
// <stem>_d_e.png (d_i and e_i, the paper's Fig. 4), <stem>_wc.png (|W_c| against f),
// <stem>_weights.mat (libmatio), <stem>_weights.m (MATLAB script), <stem>_weights.py
// (python-control). Returns the files written.
StatusOr<std::vector<std::filesystem::path>> WriteWeightingArtifacts(
    const nlohmann::json& request, const nlohmann::json& result,
    const std::filesystem::path& directory, const std::string& stem);

// The registry entry of the kind "weighting".
io::DesignKind WeightingDesignKind();

}  // namespace rdesign::weighting
