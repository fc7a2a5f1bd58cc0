// Frequency grids and measured / computed frequency-response data (the frd/1 container).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rdesign {

enum class GridSpacing { kLog, kLinear };

// `count` points from `min` to `max` inclusive (count >= 2, 0 < min < max for kLog).
// Preconditions are validated by the callers' request parsers; asserted here.
std::vector<double> MakeFrequencyGrid(double min, double max, int count, GridSpacing spacing);

// A grid `factor` times denser than `grid` covering the same band with log spacing; used to
// check bounds between the data points.
std::vector<double> DenseLogGrid(const std::vector<double>& grid, int factor);

// One experiment (or one model) of a frequency response: response[i] is the outputs x inputs
// complex matrix at frequencies[i].
struct FrdExperiment {
  std::string id;
  std::optional<double> amplitude;  // excitation amplitude, where the experiment states one
  std::vector<Eigen::MatrixXcd> response;
  // Standard deviation of each component (real and imaginary part alike) of the response at
  // each frequency, where the data come with one (an estimate from a logged time series);
  // empty otherwise (the spread of repeated experiments is then the noise).
  std::vector<Eigen::MatrixXd> standard_deviation;
};

struct FrequencyResponseData {
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::vector<double> frequencies_rad_s;
  std::vector<FrdExperiment> experiments;

  int num_inputs() const { return static_cast<int>(inputs.size()); }
  int num_outputs() const { return static_cast<int>(outputs.size()); }
  int num_frequencies() const { return static_cast<int>(frequencies_rad_s.size()); }
};

}  // namespace rdesign
