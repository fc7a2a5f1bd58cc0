// Sim-to-real gap diagnosis: where measured frequency responses leave the model set, which
// combination of unmodelled effects explains the gap and where each sits, and how far the gap
// shrinks on data that nothing else touched.
//
//   DiagnosisOptions options;                 // documented defaults
//   DiagnosisResult result = Diagnose(nominal, measured, options, control);
//   if (!result.is_success()) ... result.status
//
// Method (docs/diagnosis.md): experiments are grouped by excitation amplitude; within a group
// the repeats give a per-channel medoid (robust to outliers) and a noise floor (median spread).
// The gap is the distance of the medoid from the nominal beyond the model-set allowance, in
// noise units. The frequencies are split into a test fold and training frequencies: terms (an
// effect in a variant at a location) are fitted with Ceres (Huber loss) on the training
// frequencies, the combination is chosen by greedy forward selection with a backward step on
// cross-validation folds of them, and the shrink is reported on the test fold.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <cstdint>
#include <string>
#include <vector>

#include "rdesign/core/frequency.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/diagnosis/nominal.h"

namespace rdesign::diagnosis {

// Most inputs and most outputs a diagnosed plant may have (the fits keep every per-frequency
// matrix on the stack).
constexpr int kMaxChannels = 6;

enum class SplitMethod {
  kInterleaved,  // test frequencies spread evenly over the band
  kRandom,       // a seeded random choice of them
  kBlock,        // contiguous blocks of frequencies (extrapolation across whole ranges)
};

struct DiagnosisOptions {
  // Effects to consider; empty: every effect that applies to the nominal and the data.
  std::vector<Effect> effects;
  // How the test frequencies are chosen; default interleaved. The result reports the chosen
  // combination's test shrink under the block split too.
  SplitMethod split = SplitMethod::kInterleaved;
  // Fraction of the frequencies held out as the test fold, in [0.1, 0.5]; default 0.25.
  double holdout_fraction = 0.25;
  // Cross-validation folds over the other frequencies (the choice of the combination), 2..10;
  // default 4.
  int cv_folds = 4;
  // Seed of the random split; default 1.
  uint64_t seed = 1;
  // A frequency is in a gap when its excess over the model set exceeds this many noise
  // standard deviations; default 4.
  double gap_threshold_sigma = 4.0;
  // Fewest consecutive gap frequencies that form a band (single points are taken as outliers);
  // default 2.
  int min_band_points = 2;
  // Relative noise assumed when no experiment is repeated (no repeats, no estimate); default 0.02.
  double assumed_noise_relative = 0.02;
  // Noise floor never below this fraction of the largest measured magnitude of the channel (a
  // measurement resolution; plants span many decades, so it is tiny); default 1e-9.
  double noise_floor_fraction = 1e-9;
  // A measurement whose magnitude is below this many noise standard deviations is at the noise
  // floor: it can show a gap only where the model predicts more than was measured (magnitudes
  // compared); default 3.
  double min_snr = 3.0;
  // Huber loss scale, in noise standard deviations; default 3.
  double huber_scale_sigma = 3.0;
  // An effect is added only when it lowers the cross-validation criterion (the out-of-fold gap
  // beyond the model set under a Cauchy loss) by at least this percent of it (and by 8 at
  // least); default 10.
  double min_shrink_pct = 10.0;
  // Combinations within this training BIC of the chosen one whose cross-validation criteria
  // differ by less than an addition must bring are indistinguishable (ambiguous); default 6.
  double ambiguity_delta_bic = 6.0;
  // The first-harmonic models of friction and backlash are trusted to this fraction of the
  // effect they model: what the final combination leaves within it, point by point, is not
  // a gap left, and an addition on top of them must also pay with the model set widened by
  // it (the gear against an event-driven simulation of its teeth: within 12 % for
  // inertial loads, more for damped ones; friction's sticking is outside it). Chosen on the
  // physical suite's tuning seed (0.3: 218 right of 312, 0.5: 221). In [0, 1); default 0.5.
  double first_harmonic_tolerance = 0.5;
  // Most effects in one combination, 1..3; default 3.
  int max_effects = 3;
  // Ceres iterations per fit; default 60.
  int max_iterations = 60;
  // Threads for the fits; 0: the machine's cores (at most 4); default 0.
  int threads = 0;

  // OK, or INVALID_ARGUMENT naming the field ("holdout_fraction", ...).
  Status Validate() const;
};

// A contiguous frequency band of one channel where the data leave the model set.
struct GapBand {
  double omega_lo_rad_s = 0.0;
  double omega_hi_rad_s = 0.0;
  double omega_peak_rad_s = 0.0;
  double peak_relative_excess = 0.0;  // (|H - N| - allowance) / |N| at the peak
  double peak_excess_sigma = 0.0;     // the same in noise standard deviations
  int points = 0;
};

struct ChannelGap {
  int output = 0;
  int input = 0;
  std::vector<double> relative_error;  // |H - N| / max(|N|, floor) per frequency (all groups)
  std::vector<double> excess_sigma;    // max(0, |H - N| - allowance) / noise per frequency
  std::vector<double> noise_relative;  // noise / |H| per frequency
  std::vector<bool> at_noise_floor;    // |H| < min_snr x noise (in every amplitude group)
  std::vector<GapBand> bands;
  // Bands that remain with the verdict's combination added (empty when no effect is claimed).
  std::vector<GapBand> residual_bands;
};

struct GapReport {
  std::vector<ChannelGap> channels;  // row-major over (output, input)
  bool noise_from_repeats = false;
  int amplitude_groups = 1;
  // Data at different amplitudes differ beyond their noise (fraction of frequencies where they
  // do, and the decision at 20 %).
  bool amplitude_dependent = false;
  double amplitude_dependent_fraction = 0.0;
  // ||H - N||_F / ||N||_F over every group, frequency and channel.
  double overall_relative_error = 0.0;
  int frequencies_in_gap = 0;
};

struct FittedParameter {
  std::string name;
  std::string unit;
  double value = 0.0;
  // The larger of the fit's sandwich covariance (the model set's share correlated over
  // frequency) and the jackknife over the cross-validation folds; NaN when not determined.
  double std_error = 0.0;
};

// One effect alone on the nominal, at its best location and variant (the first step of the
// search): the ranking.
struct EffectFit {
  Effect effect = Effect::kDelay;
  bool applicable = false;
  std::string skipped_reason;  // when not applicable
  std::string variant;         // e.g. "mode_with_antiresonance"
  std::string where;           // e.g. "output y1"
  std::vector<FittedParameter> parameters;
  int num_parameters = 0;
  double training_cost = 0.0;   // robust chi^2 on the training frequencies
  double validation_cost = 0.0; // cross-validation criterion (NaN: not shortlisted)
  double heldout_before = 0.0;  // RMS |H - N| / noise on the test fold
  double heldout_after = 0.0;   // the same with this effect
  double shrink_pct = 0.0;      // 100 (1 - after / before)
  double bic = 0.0;             // training chi^2 + k ln n
  double aic = 0.0;             // training chi^2 + 2 k
  int ceres_iterations = 0;
  bool converged = false;
};

// Another location where an effect gives the same response, with its parameters there (no
// standard errors: they are the fitted ones, mapped).
struct EquivalentLocation {
  std::string where;
  std::vector<FittedParameter> parameters;
};

// One effect of the verdict's combination.
struct VerdictEffect {
  std::string effect;
  std::string variant;
  std::string where;
  std::vector<FittedParameter> parameters;  // from the joint fit of the whole combination
  // Test-fold shrink this effect adds to those before it (their sum is the total).
  double shrink_pct = 0.0;
  // Locations the data cannot tell from `where`: a motor-side shaft or gear in one drive of a
  // pair that couples through its inertias is exactly the same as one in the other drive.
  std::vector<EquivalentLocation> equivalents;
};

enum class VerdictStatus {
  kNone,         // the data lie within the model set and the noise
  kExplained,    // a combination of library effects leaves no structured gap
  kPartial,      // the best combination leaves a structured gap (residual bands)
  kUnexplained,  // there is a gap and no library effect pays in cross-validation
  kAmbiguous,    // two combinations explain it equally well (both listed)
};
std::string_view VerdictStatusName(VerdictStatus status);

// What `confidence` is computed from, so that a user can judge it.
struct VerdictEvidence {
  double gap_peak_sigma = 0.0;       // largest excess of the nominal over the model set (sigma)
  double accept_ratio = 0.0;         // cross-validation drop of the last addition / required
  double refused_ratio = 0.0;        // the same for the best addition refused
  double residual_peak_sigma = 0.0;  // largest out-of-fold excess the combination leaves
};

struct Verdict {
  VerdictStatus status = VerdictStatus::kUnexplained;
  // The first effect's name, or "none" / "unexplained".
  std::string effect = "unexplained";
  std::string where;
  std::vector<VerdictEffect> effects;  // in the order they were added
  // Other combinations the data cannot tell from `effects` (status ambiguous).
  std::vector<std::vector<VerdictEffect>> alternatives;
  std::vector<std::string> contenders;  // effect names of the alternatives' differing effects
  double shrink_pct = 0.0;        // total test-fold shrink of the combination
  double block_shrink_pct = 0.0;  // the same with a contiguous-block split (extrapolation)
  double confidence = 0.0;        // probability that the verdict is right (calibrated)
  VerdictEvidence evidence;
  std::string reason;
  std::vector<std::string> search_notes;
};

// What the search tried at one step: every term with its training BIC (screened on top of the
// model so far) and, for the shortlisted ones, the cross-validation criterion.
struct SearchCandidate {
  std::string effect;
  std::string variant;
  std::string where;
  double bic = 0.0;
  double cv = 0.0;  // NaN: not shortlisted
  bool chosen = false;
};
struct SearchStep {
  double cv_before = 0.0;     // the model so far
  double required_drop = 0.0;  // what an addition had to bring
  std::vector<SearchCandidate> candidates;
};

// A model's response as the data see it (outputs x data inputs) at any frequency, for an
// excitation amplitude (NaN: not stated, the model is evaluated linearly).
using ModelResponse = std::function<Eigen::MatrixXcd(double omega_rad_s, double amplitude)>;

struct DiagnosisResult {
  Status status = InternalError("not run");
  std::string summary;
  GapReport gap;
  std::vector<EffectFit> ranking;  // applicable effects by BIC, then the skipped ones
  std::vector<SearchStep> search;  // the search, step by step
  Verdict verdict;
  std::vector<std::string> interpretation;
  // For plots: frequencies, amplitude of each group, the medoid per group, the nominal and the
  // model after each step of the search per group (empty when no effect is claimed).
  std::vector<double> frequencies_rad_s;
  std::vector<double> group_amplitudes;  // NaN: not stated
  std::vector<std::vector<Eigen::MatrixXcd>> measured;
  std::vector<Eigen::MatrixXcd> nominal;
  std::vector<std::string> step_labels;                          // "+ resonance at output y", ...
  std::vector<std::vector<std::vector<Eigen::MatrixXcd>>> steps;  // [step][group][frequency]
  std::vector<int> fold;  // per frequency: -1 test, else its cross-validation fold
  // The nominal, and the verdict's combination as fitted on the training frequencies (empty
  // when no effect is claimed), at any frequency: for a check on other data.
  ModelResponse nominal_at;
  ModelResponse augmented_at;

  bool is_success() const { return status.ok(); }
};

// Checks that the data are finite, shaped like the nominal (same channel counts) and that the
// frequencies increase; INVALID_ARGUMENT with a path relative to the frd object.
Status CheckMeasuredData(const NominalModel& nominal, const FrequencyResponseData& measured);

DiagnosisResult Diagnose(const NominalModel& nominal, const FrequencyResponseData& measured,
                         const DiagnosisOptions& options, const RunControl& control);

}  // namespace rdesign::diagnosis
