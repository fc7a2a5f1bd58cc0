// The time-domain blind suite's two commands: generate (requests with logs, labels apart) and
// score (labels against results). Only nlohmann_json and the physical suite's physics.
#pragma once

#include <cstdint>
#include <string>

namespace timeseries_suite {

struct GenerateOptions {
  uint64_t seed = 1;
  int cases_per_label = 10;
  std::string dir;
};
// DIR/cases/caseNNN.request.json (diagnose requests: a DC-drive nominal with a 3 % relative
// set, two logged runs at amplitudes a and 3 a) and DIR/labels.json. Returns 0, or 2 on an
// I/O error.
int Generate(const GenerateOptions& options);

// Reads DIR/labels.json and DIR/results/caseNNN.result.json, prints the report and writes
// DIR/score.json. Returns 1 when a case has no result (its diagnosis failed), else 0.
int Score(const std::string& dir);

}  // namespace timeseries_suite
