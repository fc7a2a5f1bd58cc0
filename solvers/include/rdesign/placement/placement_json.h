// The JSON layer of the sliding-mode pole placement: request parsing (the ONE validation, used
// by the CLI and the service), the engine run, result encoding and artefacts (pole map,
// simulation traces). Formats: docs/placement.md, docs/schemas/placement-request.schema.json.
#pragma once

#include <complex>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rdesign/arm/flexible_arm.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/placement/design.h"
#include "rdesign/placement/simulation.h"
#include "rdesign/placement/verification.h"

namespace rdesign::placement {

inline constexpr const char* kPlacementResultSchema = "rdesign/placement-result/1";

// The validated input of one placement request.
struct PlacementRequest {
  bool physical = true;  // "arm" (true) or "modal" (false)
  arm::ArmParameters arm;
  arm::ArmUncertainty uncertainty;  // physical input
  arm::ModalData modal;             // modal input (nominal)
  arm::ModalDataRanges modal_box;   // modal input ranges (degenerate when not given)
  int modes = 0;
  // Given poles: Theorem 1 + checks + verification only (no Ipopt).
  std::optional<std::vector<std::complex<double>>> poles;
  DesignOptions design;
  MonteCarloOptions monte_carlo;
  double payload_search_max = 0.0;  // resolved (> 0)
  // verification.gravity_slope_scan: also scan the local gravity slope (default true: it
  // costs about 0.15 ms of CPU next to a verification of about 100 ms, and reports a risk
  // Theorem 2 does not cover).
  bool gravity_slope_scan = true;
  bool simulate = true;
  SimulationOptions simulation;
  // The modal data and the uncertainty measure, computed while validating.
  arm::ModalRange range;
};

// Validates `request` (every error names its JSON path, first error wins).
StatusOr<PlacementRequest> ParsePlacementRequest(const nlohmann::json& request);

// Runs the whole chain and returns the result document (keys in docs/placement.md).
StatusOr<nlohmann::json> RunPlacement(const PlacementRequest& request, const RunControl& control);
// Parse + RunPlacement.
StatusOr<nlohmann::json> RunPlacementJson(const nlohmann::json& request, const RunControl& control);

// <stem>_poles.png (pole map with the -sigma line, the Theorem 3 start and the interlacing
// frequencies) and, when the result has a simulation, <stem>_simulation.png (theta, tip
// deflection, s, torque). Made from the result JSON only.
StatusOr<std::vector<std::filesystem::path>> WritePlacementArtifacts(
    const nlohmann::json& request, const nlohmann::json& result,
    const std::filesystem::path& directory, const std::string& stem);

// The registry entry of the kind "placement".
io::DesignKind PlacementDesignKind();

}  // namespace rdesign::placement
