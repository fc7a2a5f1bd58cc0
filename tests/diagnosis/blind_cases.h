// Generated diagnosis cases for the tests and the blind suite: a plant (transfer function,
// Stewart DIDO, flexible arm), its true parameters drawn inside the stated uncertainty, one
// hidden effect of random size (or none), rig data (noise, outliers, repeats, two amplitudes).
// The request carries no trace of the effect; the label is returned separately.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rdesign/core/status.h"

namespace rdesign::blind {

enum class Plant { kTransferFunction, kStewart, kArm };
std::string PlantName(Plant plant);
// The effects (and "none") that the suite hides in cases of this plant.
std::vector<std::string> SuiteEffects(Plant plant);

struct CaseLabel {
  std::string id;
  std::string plant;
  std::string effect;                   // hidden effect name or "none"
  std::map<std::string, double> truth;  // the hidden effect's true parameters
};

struct GeneratedCase {
  nlohmann::json request;  // a complete `diagnose` request (inline frd/1)
  CaseLabel label;
};

// `hard`: 2 % noise and effects about three times smaller (a stress tier, reported but not a
// target).
StatusOr<GeneratedCase> GenerateCase(Plant plant, const std::string& effect, uint64_t seed,
                                     const std::string& id, bool hard = false);

// Case `index` of a suite of `count`: plants in turn, effects in turn within a plant.
StatusOr<GeneratedCase> GenerateSuiteCase(int index, uint64_t seed, bool hard = false);

}  // namespace rdesign::blind
