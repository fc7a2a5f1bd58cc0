// Logged time series of a rig run (the `timeseries/1` data): uniformly sampled inputs and
// outputs, one or more experiments on the same channels.
#pragma once

#include <functional>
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
  // Where the experiment came from, for messages (a file name); empty: the series' field
  // path of it ("$.measured.experiments[1]").
  std::string source;
};

struct TimeSeries {
  // The path of the series in messages ("$.measured"); its fields are named below it
  // ("$.measured.sample_time_s"). Empty: the bare field names.
  std::string source;
  double sample_time_s = 0;
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::map<std::string, std::string> units;  // channel name -> unit, where stated
  std::vector<TimeSeriesExperiment> experiments;

  int num_inputs() const { return static_cast<int>(inputs.size()); }
  int num_outputs() const { return static_cast<int>(outputs.size()); }
};

// The path of `field` of the series in messages: "<source>.<field>", or `field` alone.
std::string SeriesPath(const TimeSeries& series, const std::string& field);
// The path that names experiment `index` in messages (its `source`, or the series' path of
// "experiments[index]").
std::string ExperimentPath(const TimeSeries& series, size_t index);

// Finite positive sample time, at least one input and one output with distinct non-empty
// names, at least one experiment, each with u and y of the channels' widths, the same number
// of rows (at least 2) and finite values. Errors name the experiment's path.
Status ValidateTimeSeries(const TimeSeries& series);

// The sample time of a logged time column: (t.back() - t.front()) / (N - 1), when every step
// t[i] - t[i - 1] is within `jitter` times the median step of it (default 0.01: a clock's
// jitter and the rounding of a printed time pass, a dropped sample does not). Errors name the first offending
// sample through `where(i)` ("line 14", "t[13]"): a time that does not increase, a gap, a
// non-finite time, fewer than 2 samples.
StatusOr<double> UniformSampleTime(const std::vector<double>& t,
                                   const std::function<std::string(size_t)>& where,
                                   double jitter = 0.01);

}  // namespace rdesign::identification
