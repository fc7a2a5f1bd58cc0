// Sim-to-real gap diagnosis: where measured frequency responses leave the model set, which
// unmodelled effect explains the gap, and how far the gap shrinks on held-out data.
//
//   DiagnosisOptions options;                 // documented defaults
//   DiagnosisResult result = Diagnose(nominal, measured, options, control);
//   if (!result.is_success()) ... result.status
//
// Method (docs/diagnosis.md): experiments are grouped by excitation amplitude; within a group
// the repeats give a per-channel medoid (robust to outliers) and a noise floor (pooled median
// spread). The gap is the distance of the medoid from the nominal beyond the model-set
// allowance, in units of the noise. Each candidate effect is fitted with Ceres (Huber loss)
// on the training frequencies and scored on the held-out ones.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "rdesign/core/frequency.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/diagnosis/nominal.h"

namespace rdesign::diagnosis {

enum class SplitMethod {
  kInterleaved,  // every k-th frequency is held out (k = round(1 / holdout_fraction))
  kRandom,       // a seeded random subset of the frequencies is held out
};

struct DiagnosisOptions {
  // Effects to consider; empty: every effect that applies to the nominal and the data.
  std::vector<Effect> effects;
  // Split of the frequencies into training and held-out; default interleaved.
  SplitMethod split = SplitMethod::kInterleaved;
  // Fraction of the frequencies held out, in [0.1, 0.5]; default 1/3.
  double holdout_fraction = 1.0 / 3.0;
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
  // An effect explains the gap when its held-out shrink is at least this (percent); default 50.
  double min_shrink_pct = 50.0;
  // Effects whose BIC lies within this of the best are contenders (ambiguous); default 6.
  double ambiguity_delta_bic = 6.0;
  // Ceres iterations per start; default 60.
  int max_iterations = 60;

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
  // Bands that remain with the verdict's effect added (empty for none / unexplained).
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
  double std_error = 0.0;  // from the Gauss-Newton covariance at the optimum
};

struct EffectFit {
  Effect effect = Effect::kDelay;
  bool applicable = false;
  std::string skipped_reason;  // when not applicable
  std::string variant;         // e.g. "mode_with_antiresonance"
  std::string where;           // e.g. "output y1"
  std::vector<FittedParameter> parameters;
  int num_parameters = 0;
  double training_cost = 0.0;   // robust chi^2 on the training data (2 x Ceres cost)
  double heldout_before = 0.0;  // RMS excess on held-out data, noise units, nominal
  double heldout_after = 0.0;   // the same with this effect
  double shrink_pct = 0.0;      // 100 (1 - after / before)
  double bic = 0.0;             // training chi^2 + k ln n
  double aic = 0.0;             // training chi^2 + 2 k
  int ceres_iterations = 0;
  bool converged = false;
  std::vector<double> internal;    // fitted internal coordinates (for the augmented response)
  int target_output = -1;          // resonance: the output it sits on
  double reference_amplitude = 0;  // backlash: bound of the half-width (smallest amplitude)
  double band_lo_rad_s = 0;        // resonance: the measured band (frequencies bounded to
  double band_hi_rad_s = 0;        // [lo / 2, 2 hi])
};

struct Verdict {
  std::string effect = "unexplained";  // effect name, "none", "ambiguous", "unexplained"
  std::string where;
  double shrink_pct = 0.0;
  double confidence = 0.0;  // BIC weight of the winner among the effects that explain
  std::vector<std::string> contenders;
  std::string reason;
};

struct DiagnosisResult {
  Status status = InternalError("not run");
  std::string summary;
  GapReport gap;
  std::vector<EffectFit> ranking;  // applicable effects by BIC, then the skipped ones
  Verdict verdict;
  std::vector<std::string> interpretation;
  // For plots: frequencies, amplitude of each group, the medoid per group, the nominal and the
  // winner's augmented response per group (empty when no winner).
  std::vector<double> frequencies_rad_s;
  std::vector<double> group_amplitudes;  // NaN: not stated
  std::vector<std::vector<Eigen::MatrixXcd>> measured;
  std::vector<Eigen::MatrixXcd> nominal;
  std::vector<std::vector<Eigen::MatrixXcd>> augmented;
  std::vector<bool> heldout;  // per frequency

  bool is_success() const { return status.ok(); }
};

// Checks that the data are finite, shaped like the nominal (same channel counts) and that the
// frequencies increase; INVALID_ARGUMENT with a path relative to the frd object.
Status CheckMeasuredData(const NominalModel& nominal, const FrequencyResponseData& measured);

DiagnosisResult Diagnose(const NominalModel& nominal, const FrequencyResponseData& measured,
                         const DiagnosisOptions& options, const RunControl& control);

// The response of `nominal` augmented by `fit` (as fitted by Diagnose) at omega and amplitude
// (NaN for none), for plots and for the rig-free checks in tests.
Eigen::MatrixXcd AugmentedResponse(const NominalModel& nominal, const EffectFit& fit,
                                   double omega_rad_s, double amplitude);

}  // namespace rdesign::diagnosis
