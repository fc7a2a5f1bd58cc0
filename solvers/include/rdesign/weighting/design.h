// The whole weighting design of one request: models or experiments -> e_i -> baseline,
// reference and Ceres fits (and the best in-band fit when kp leaves the band) -> W_c -> W_tm. The JSON layer (weighting_json.h) parses requests
// into WeightingRequest and encodes WeightingResult.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "rdesign/core/frequency.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/stewart/dido_plant.h"
#include "rdesign/weighting/wc.h"
#include "rdesign/weighting/weighting.h"

namespace rdesign::weighting {

struct WeightingOptions {
  // Error form of e_k; default input inverse-multiplicative, the model eq. (13) uses the weight in.
  ErrorForm error_form = ErrorForm::kInputInverseMultiplicative;
  // Threads of the e_i sweep over the perturbed models (at most one per model); 0 (default): the
  // machine's cores, but no more than one per 16384 (model, frequency) pairs (a thread costs
  // more than it saves below that). The result does not depend on it, bit for bit.
  int threads = 0;
  JointFitOptions joint;  // the Ceres fit (defaults documented there)
  WcFitOptions wc;        // the W_c fit (defaults documented there)
  // kp values of the paper's grid baseline; empty (default): 31 log-spaced values over the
  // band [w_min, w_max] (10 per decade on the paper's 1..1000 rad/s).
  std::vector<double> baseline_kp_grid;
  // Size of the dense reference grid (log-spaced over the Ceres search interval, exact
  // constrained least squares per kp); default 2001; 0 skips the reference.
  int reference_grid_count = 2001;
  Status Validate() const;
};

struct WeightingRequest {
  stewart::DidoPlant plant;  // the nominal model (P0, G0)
  std::optional<stewart::PerturbationSpec> perturbation;
  // Measured P(jw) (theta per u, 2 outputs x 2 inputs) on `frequencies_rad_s`.
  std::optional<FrequencyResponseData> experiments;
  std::vector<double> frequencies_rad_s;
  WeightingOptions options;
  // Consistency (at least one source of models; experiments 2x2 on the same grid).
  Status Validate() const;
};

struct WeightingTiming {
  double errors_ms = 0.0;
  double baseline_ms = 0.0;
  double reference_ms = 0.0;
  double ceres_ms = 0.0;
  double in_band_ms = 0.0;
  double wc_ms = 0.0;
  double baseline_wc_ms = 0.0;
  double total_ms = 0.0;
};

struct WeightingResult {
  bool success = false;
  std::string summary = "not run";
  CoverProblem problem;           // frequencies, e_i, sigma_max(G0)
  std::vector<int> worst_source;  // per frequency: model index, or num_models + experiment
  int num_models = 0;
  int num_experiments = 0;
  CoverFit ceres;
  CoverFit baseline;
  CoverFit reference;  // not run when options.reference_grid_count == 0
  // The best fit with kp inside the band, run only when ceres.kp lies outside it.
  CoverFit in_band;
  WcFit wc;
  WcFit baseline_wc;  // fitted only when the baseline has b' > 0, c1 > 0, c2 > 0
  TransferMatrix wtm{2, 2};
  TransferMatrix baseline_wtm{2, 2};
  TransferMatrix g0{2, 2};
  WeightingTiming timing;
  // Findings a user should read (kp outside the band, a W_c over the over-bound tolerance).
  std::vector<std::string> warnings;
  bool is_success() const { return success; }
};

// Runs the design. INVALID_ARGUMENT for inconsistent requests, CANCELLED / DEADLINE_EXCEEDED
// from `control`, INTERNAL when a fit fails.
StatusOr<WeightingResult> DesignWeighting(const WeightingRequest& request,
                                          const RunControl& control = RunControl());

// The worst-case error e_i (and which source) over the request's models and experiments
// (options.error_form, options.threads).
StatusOr<ErrorEnvelope> ComputeErrorEnvelope(const WeightingRequest& request,
                                             const RunControl& control = RunControl());

// Each interval of `grid` split into `factor` geometric sub-intervals: exactly `factor` times
// denser than the data for any spacing (log or linear), data points included.
std::vector<double> RefineGrid(const std::vector<double>& grid, int factor);

// W_c for the bound of `fit` on the nominal plant, `band` the data frequencies (FitWc). b' = 0
// gives f = 1 and W_c = 1; c1 = 0 or c2 = 0 (no unified weight) gives an unfitted result
// saying so.
WcFit FitWcForBound(const stewart::DidoPlant& plant, const CoverFit& fit,
                    const std::vector<double>& band, const WcFitOptions& options,
                    const RunControl& control = RunControl());

}  // namespace rdesign::weighting
