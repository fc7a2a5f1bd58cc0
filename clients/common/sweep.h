// `rdesign sweep`: a base request and the parameters to vary (JSON pointers into it), expanded
// into batch jobs; afterwards a CSV table of chosen result figures per job and a plot of each
// figure against the first swept parameter.
//
//   {"kind": "placement", "base": {...} | "base_file": "PATH",
//    "parameters": [{"pointer": "/design/required_sigma", "values": [1, 2, 3]},
//                   {"pointer": "/modal/A/0", "range": {"from": 100, "to": 140, "count": 5,
//                                                       "scale": "linear" | "log"}},
//                   {"pointer": "/verification/seed",
//                    "random": {"low": 1, "high": 1000, "count": 4, "seed": 7,
//                               "integer": true}}],
//    "combine": "grid" | "zip"}
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/batch.h"
#include "rdesign/core/status.h"

namespace rdesign::sweep {

struct Parameter {
  std::string pointer;
  std::vector<nlohmann::json> values;
};

struct Sweep {
  std::string kind;
  nlohmann::json base;
  std::vector<Parameter> parameters;
  bool zip = false;  // the k-th values together; otherwise every combination (the last fastest)
};

// Reads a sweep file (base_file relative to its directory). Errors name the JSON path in the
// sweep file: an unknown kind, a pointer that is malformed or not in the base request, empty or
// malformed values, ranges and draws, zipped parameters of different lengths, more than
// 100,000 jobs.
StatusOr<Sweep> ReadSweep(const std::filesystem::path& path);

// One job per point, ids "sweep-00001", ...; each request is the base with the point's values.
std::vector<batch::Job> Expand(const Sweep& sweep);

// The value of each parameter in a job's request.
std::vector<nlohmann::json> PointOf(const Sweep& sweep, const batch::Job& job);

// The table of a sweep: a header row (id, status, the swept pointers, the `figures`), then one
// row per job in order, from the outcome lines in `outcomes`; empty cells where a job failed or
// a figure is absent.
using Table = std::vector<std::vector<std::string>>;
StatusOr<Table> MakeTable(const Sweep& sweep, const std::vector<batch::Job>& jobs,
                          const std::filesystem::path& outcomes,
                          const std::vector<std::string>& figures);

// The table as CSV (cells with a comma, quote or newline quoted).
Status WriteCsv(const Table& table, const std::filesystem::path& csv);

// One PNG per numeric figure against the first swept parameter (a series per combination of
// the others) into `directory`; returns the files written.
StatusOr<std::vector<std::filesystem::path>> PlotFigures(
    const Sweep& sweep, const std::vector<batch::Job>& jobs,
    const std::filesystem::path& outcomes, const std::vector<std::string>& figures,
    const std::filesystem::path& directory, const std::string& stem);

}  // namespace rdesign::sweep
