// Pieces of EstimateFrequencyResponse shared by its files.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "identification/fft.h"
#include "rdesign/identification/estimation.h"

namespace rdesign::identification::internal {

// One experiment's estimate on its own grid (every line or bin in the frequency range).
struct NativeEstimate {
  ExperimentEstimate report;
  std::vector<Eigen::MatrixXcd> response;          // outputs x inputs, per report frequency
  std::vector<Eigen::MatrixXd> standard_deviation;  // per component, per report frequency
};

// The input's period: the smallest lag P in [2, N / 2] that is a local minimum of the
// mismatch (see PeriodicOptions::period_tolerance) and at most `tolerance`. When there is
// none, the smallest lag H in [2, N / 2] at which the input changes sign, u[k + H] = -u[k]
// (a local maximum of the mismatch with 2 - mismatch at most `tolerance`): period 2 H,
// `antiperiodic`. 0 when neither.
struct PeriodSearch {
  int period = 0;
  bool antiperiodic = false;
  double mismatch = 1.0;  // at `period` (antiperiodic: 2 - mismatch at P / 2); the smallest
                          // found when none qualifies
};
PeriodSearch DetectPeriod(const Eigen::MatrixXd& u, double tolerance, Dft& dft);
// The mismatch at one lag, computed directly (0 <= result <= 2; 1 for a mean-only input).
double PeriodMismatch(const Eigen::MatrixXd& u, int period);

// Experiment `e` at `path` over whole periods of `found.period` samples (antiperiodic: over
// whole half periods, each with its sign, at the odd lines of the period).
StatusOr<NativeEstimate> EstimatePeriodic(const TimeSeriesExperiment& e, const std::string& path,
                                          double sample_time_s, const PeriodSearch& found,
                                          const EstimationOptions& options, Dft& dft);
// Experiment `e` at `path` by Welch's method with segments of `segment_samples`.
StatusOr<NativeEstimate> EstimateWelch(const TimeSeriesExperiment& e, const std::string& path,
                                       const TimeSeries& series, int segment_samples,
                                       const EstimationOptions& options, Dft& dft);

// Detrending, in place, column by column.
void RemoveMean(Eigen::Ref<Eigen::MatrixXd> x);
void RemoveLine(Eigen::Ref<Eigen::MatrixXd> x);  // the least-squares straight line
// The ramp that grows by the same amount every period: (mean of the last period - mean of the
// first) / ((M - 1) P) per sample. Leaves a periodic signal unchanged; x holds M >= 2 periods.
void RemovePeriodicRamp(Eigen::Ref<Eigen::MatrixXd> x, int period);

}  // namespace rdesign::identification::internal
