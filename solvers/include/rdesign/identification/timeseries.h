// Logged time series of a rig run (the `timeseries/1` data): uniformly sampled inputs and
// outputs, one or more experiments on the same channels.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rdesign/core/status.h"

namespace rdesign::identification {

struct TimeSeriesExperiment {
  std::string id;
  std::optional<double> amplitude;  // excitation amplitude, where the experiment states one
  Eigen::MatrixXd u;                // N x inputs
  Eigen::MatrixXd y;                // N x outputs
  // Time of u.row(0) from the start of the log: the samples before it were dropped (a
  // transient); a whole number of sample times.
  double start_s = 0;
  // Where the experiment came from, for messages ("$.measured.experiments[1]", a file name);
  // empty: "experiments[i]".
  std::string source;
};

struct TimeSeries {
  double sample_time_s = 0;
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::map<std::string, std::string> units;  // channel name -> unit, where stated
  std::vector<TimeSeriesExperiment> experiments;

  int num_inputs() const { return static_cast<int>(inputs.size()); }
  int num_outputs() const { return static_cast<int>(outputs.size()); }
};

// The path that names experiment `index` in messages (its `source`, or "experiments[index]").
std::string ExperimentPath(const TimeSeries& series, size_t index);

// Finite positive sample time, at least one input and one output with distinct non-empty
// names, at least one experiment, each with u and y of the channels' widths, the same number
// of rows (at least 2) and finite values. Errors name the experiment's path.
Status ValidateTimeSeries(const TimeSeries& series);

}  // namespace rdesign::identification
