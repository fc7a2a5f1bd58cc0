// `physical_suite score`: reads labels.json and the diagnoser's result files (JSON only) and
// scores them against the contract (README.md "Scoring").
#pragma once

#include <map>
#include <string>

#include <nlohmann/json.hpp>

namespace physical_suite {

struct ScoreOptions {
  std::string dir;
  bool report_only = false;
};

// The location class the scorer compares (README "Locations"), for an effect on a plant
// with the given numbers of inputs and outputs.
std::string LocationClass(const std::string& effect, const std::string& where, int inputs, int outputs);

// Scores labels (the labels.json document) against results (case id -> result JSON, or a
// missing entry for a failed diagnosis); returns the report JSON.
nlohmann::json ScoreCases(const nlohmann::json& labels, const std::map<int, nlohmann::json>& results,
                          const std::map<int, std::string>& failures);
std::string ReportMarkdown(const nlohmann::json& report);

// Reads dir, writes dir/report.json and dir/report.md; exit code 0 when the contract's
// targets hold (or report_only), 1 otherwise, 2 on unreadable input.
int Score(const ScoreOptions& options);

}  // namespace physical_suite
