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
double Confidence(VerdictStatus status, int effects, const VerdictEvidence& evidence);

}  // namespace rdesign::diagnosis::internal
