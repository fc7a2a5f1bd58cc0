// Internal: from the search to the verdict: the status, each effect with its location,
// parameters and incremental test shrink, the alternatives, what the combination leaves, the
// calibrated confidence, the ranking of single effects and the plot data.
#pragma once

#include "diagnosis/gap.h"

namespace rdesign::diagnosis::internal {

void BuildVerdict(const Dataset& data, const Folds& folds, const Folds& block_folds,
                  const Library& library, const SearchTrace& trace, bool gap,
                  const SearchSettings& settings, const DiagnosisOptions& options,
                  DiagnosisResult* result);

// Features the confidence is computed from (also reported, for the calibration).
struct ConfidenceFeatures {
  VerdictStatus status = VerdictStatus::kNone;
  double gap_peak_sigma = 0.0;     // largest excess of the nominal (none: how close to a gap)
  double accept_ratio = 0.0;       // cross-validation drop of the last addition / required
  double refused_ratio = 0.0;      // the same for the best refused addition
  double residual_peak_sigma = 0.0;  // largest out-of-fold excess the combination leaves
  int effects = 0;
};
double Confidence(const ConfidenceFeatures& features);

}  // namespace rdesign::diagnosis::internal
