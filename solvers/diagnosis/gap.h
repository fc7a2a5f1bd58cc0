// Internal: from the measured repeats to the data the fits see (folds, medoids, noise), where
// the data leave the model set (the gap report), and what the starts of a fit look at.
#pragma once

#include <vector>

#include "diagnosis/search.h"

namespace rdesign::diagnosis::internal {

constexpr int kTestFold = -1;

// The fold of each of `count` frequencies: kTestFold for `holdout` of them, else the index of
// its cross-validation fold in [0, cv_folds). Interleaved folds follow the golden-ratio sequence
// (evenly spread frequencies); block folds hold out contiguous blocks of about a tenth of the
// band; random folds a seeded shuffle (own generator: platform-independent). The
// cross-validation folds interleave the remaining frequencies in every method.
std::vector<int> MakeFolds(int count, SplitMethod method, double holdout, uint64_t seed,
                           int cv_folds);

// Groups the experiments by stated amplitude and fills data->measured (the medoid of each
// group's repeats) and data->noise (per-component sigma of one measurement from the repeats'
// spread about the medoid, pooled over the nearest frequencies of the same fold, so that no
// noise estimate mixes test and training frequencies).
void GroupRepeats(const FrequencyResponseData& measured, const std::vector<int>& fold,
                  const DiagnosisOptions& options, Dataset* data, DiagnosisResult* result);

// The gap report (all frequencies): per channel the excess over the model set in noise units,
// its bands, the noise-floor flags; amplitude dependence between groups.
void LocateGap(const Dataset& data, const DiagnosisOptions& options, DiagnosisResult* result);
// Whether the training frequencies alone show a gap (a band of consecutive training
// frequencies, or amplitude dependence among them): the decision to search at all, which the
// test fold must not inform.
bool TrainingShowsGap(const Dataset& data, const std::vector<int>& fold,
                      const DiagnosisOptions& options);

// Runs of at least `min_points` frequencies with excess above `threshold`.
std::vector<GapBand> FindBands(const std::vector<double>& excess, const std::vector<double>& rel,
                               const std::vector<double>& omega, double threshold,
                               int min_points);

// Per channel and frequency, the largest excess of `values[g][i]` over the data (noise units)
// and its size relative to the nominal.
struct ChannelExcess {
  std::vector<std::vector<double>> sigma;     // [channel][frequency]
  std::vector<std::vector<double>> relative;  // [channel][frequency]
};
// `margin` (optional, [group][frequency]) widens the model set point by point.
ChannelExcess ExcessOf(const Dataset& data,
                       const std::vector<std::vector<Eigen::MatrixXcd>>& values,
                       const std::vector<std::vector<Eigen::MatrixXd>>* margin = nullptr);

double SmallestAmplitude(const Dataset& data);  // 0 when no amplitude is stated
// The largest |y_c| = amplitude |H_cc| of a drive's own output at the training points (0 when
// no amplitude is stated).
double LargestMotion(const Dataset& data, const std::vector<Point>& train);

// The starts' view of the training data against the current model.
StartContextFn StartContextFor(const Dataset& data, const Folds& folds);

}  // namespace rdesign::diagnosis::internal
