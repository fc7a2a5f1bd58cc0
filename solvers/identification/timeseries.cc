#include "rdesign/identification/timeseries.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace rdesign::identification {
namespace {

Status CheckNames(const std::vector<std::string>& names, const std::string& field,
                  std::set<std::string>* seen) {
  if (names.empty()) return InvalidArgument(field, "needs at least one channel");
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string path = field + "[" + std::to_string(i) + "]";
    if (names[i].empty()) return InvalidArgument(path, "must not be empty");
    if (!seen->insert(names[i]).second) {
      return InvalidArgument(path, "channel \"" + names[i] + "\" is named twice");
    }
  }
  return Status::Ok();
}

Status CheckFinite(const Eigen::MatrixXd& values, const std::string& path) {
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    for (Eigen::Index c = 0; c < values.cols(); ++c) {
      if (!std::isfinite(values(r, c))) {
        return InvalidArgument(path + "[" + std::to_string(r) + "][" + std::to_string(c) + "]",
                               "must be a finite number");
      }
    }
  }
  return Status::Ok();
}

}  // namespace

std::string SeriesPath(const TimeSeries& series, const std::string& field) {
  return series.source.empty() ? field : series.source + "." + field;
}

std::string ExperimentPath(const TimeSeries& series, size_t index) {
  if (index < series.experiments.size() && !series.experiments[index].source.empty()) {
    return series.experiments[index].source;
  }
  return SeriesPath(series, "experiments[" + std::to_string(index) + "]");
}

Status ValidateTimeSeries(const TimeSeries& series) {
  if (!(series.sample_time_s > 0.0) || !std::isfinite(series.sample_time_s)) {
    return InvalidArgument(SeriesPath(series, "sample_time_s"), "must be a finite number > 0");
  }
  std::set<std::string> seen;
  RDESIGN_RETURN_IF_ERROR(CheckNames(series.inputs, SeriesPath(series, "inputs"), &seen));
  RDESIGN_RETURN_IF_ERROR(CheckNames(series.outputs, SeriesPath(series, "outputs"), &seen));
  if (series.experiments.empty()) {
    return InvalidArgument(SeriesPath(series, "experiments"), "needs at least one");
  }
  for (size_t i = 0; i < series.experiments.size(); ++i) {
    const TimeSeriesExperiment& e = series.experiments[i];
    const std::string path = ExperimentPath(series, i);
    if (e.u.cols() != series.num_inputs()) {
      return InvalidArgument(path + ".u", "has " + std::to_string(e.u.cols()) + " columns for " +
                                              std::to_string(series.num_inputs()) + " inputs");
    }
    if (e.y.cols() != series.num_outputs()) {
      return InvalidArgument(path + ".y", "has " + std::to_string(e.y.cols()) + " columns for " +
                                              std::to_string(series.num_outputs()) + " outputs");
    }
    if (e.u.rows() < 2) return InvalidArgument(path + ".u", "needs at least 2 samples");
    if (e.y.rows() != e.u.rows()) {
      return InvalidArgument(path + ".y", "has " + std::to_string(e.y.rows()) +
                                              " samples, u has " + std::to_string(e.u.rows()));
    }
    RDESIGN_RETURN_IF_ERROR(CheckFinite(e.u, path + ".u"));
    RDESIGN_RETURN_IF_ERROR(CheckFinite(e.y, path + ".y"));
    if (e.amplitude && !(*e.amplitude > 0.0 && std::isfinite(*e.amplitude))) {
      return InvalidArgument(path + ".amplitude", "must be a finite number > 0");
    }
    for (size_t j = 0; j < i; ++j) {
      if (!e.id.empty() && series.experiments[j].id == e.id) {
        return InvalidArgument(path + ".id", "\"" + e.id + "\" names two experiments");
      }
    }
  }
  return Status::Ok();
}

StatusOr<double> UniformSampleTime(const std::vector<double>& t,
                                   const std::function<std::string(size_t)>& where,
                                   double jitter) {
  if (t.size() < 2) return InvalidArgument(where(0), "a time column needs at least 2 samples");
  for (size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i])) return InvalidArgument(where(i), "the time must be a finite number");
    if (i > 0 && !(t[i] > t[i - 1])) {
      std::ostringstream m;
      m.precision(12);
      m << "the time does not increase (" << t[i] << " after " << t[i - 1] << ")";
      return InvalidArgument(where(i), m.str());
    }
  }
  // Steps are checked one by one against the median step, so that the error names the gap
  // itself and not a sample where accumulated deviation first shows.
  std::vector<double> steps(t.size() - 1);
  for (size_t i = 1; i < t.size(); ++i) steps[i - 1] = t[i] - t[i - 1];
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (size_t i = 1; i < t.size(); ++i) {
    if (std::abs(steps[i - 1] - median) > jitter * median) {
      std::ostringstream m;
      m.precision(12);
      m << "the sampling is not uniform: a step of " << steps[i - 1] << " s ("
        << steps[i - 1] / median << " sample times of " << median << " s) from the previous sample";
      return InvalidArgument(where(i), m.str());
    }
  }
  const double step = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  return step;
}

}  // namespace rdesign::identification
