// From logged inputs and outputs to a frequency response with the standard deviation of each
// estimate (docs/identification.md).
//
//   EstimationOptions options;  // documented defaults
//   StatusOr<EstimatedResponse> estimate = EstimateFrequencyResponse(series, options, control);
//
// Methods (Pintelon & Schoukens, System Identification, 2nd ed., ch. 2 and 13; Bendat & Piersol,
// Random Data, ch. 9):
// - periodic: whole periods of a periodic excitation, the DFT of every period at the exact
//   lines k / (P T); G = mean(Y) / mean(U) at the excited lines, its variance from the
//   period-to-period variation (sum_m |Y_m - G U_m|^2 / (M (M - 1) |mean U|^2)). Exact for a
//   linear system in periodic steady state. One input (any number of outputs). An input with
//   only odd harmonics of a period that the log holds fewer than twice (u[k + P/2] = -u[k]) is
//   estimated over its half periods, each with its sign, at the odd lines (antiperiodic).
// - welch: H1 = S_yu S_uu^-1 from Hann-windowed, overlapping segments; variance
//   S_nn [S_uu^-1]_jj / (n_eff - inputs), n_eff the number of segments corrected for their
//   overlap (Welch 1967). MIMO where every input is excited at once by signals that are not
//   coherent with each other; otherwise an error.
// - auto: periodic when every experiment's input is periodic (one input), else welch.
//
// All experiments share one frequency grid: the frequencies usable in every experiment (an
// error when there is none). Experiments stay separate (an amplitude each), so effects that
// depend on the amplitude remain visible.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rdesign/core/frequency.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/identification/timeseries.h"

namespace rdesign::identification {

enum class EstimationMethod { kAuto, kWelch, kPeriodic };
std::string_view EstimationMethodName(EstimationMethod method);  // "auto", "welch", "periodic"

enum class Detrend {
  kNone,    // nothing removed
  kMean,    // each channel's mean (per Welch segment)
  kLinear,  // a straight line from every channel (per Welch segment; on periodic data the
            // ramp measured from period to period, which leaves the periodic part untouched)
  kDrift,   // an integrating plant's drift: a ramp from the outputs only, measured like kLinear
};
std::string_view DetrendName(Detrend detrend);  // "none", "mean", "linear", "drift"

struct WelchOptions {
  // Samples per segment, >= 16; 0 (default): the largest 2^a 3^b 5^c not above 2 N / 9 for the
  // shortest experiment (eight segments at 50 % overlap, as MATLAB's tfestimate).
  int segment_samples = 0;
  // Fraction of a segment shared with the next one, in [0, 0.9]; default 0.5.
  double overlap = 0.5;
  // Every bin_stride-th bin is estimated (1, 1 + s, ...), 1..8; default 1 (every bin). The Hann
  // window correlates a bin's DFT with its neighbour's by -2/3 and with the next by 1/6 (0
  // beyond), so H1's errors by about 4/9 and 1/36: with 2, the estimates are nearly
  // independent, as the diagnosis' fits assume (with every bin they count the noise about
  // twice). It does not make the diagnosis faster (BM_DiagnoseLog).
  int bin_stride = 1;
};

struct PeriodicOptions {
  // Samples per period; 0 (default): detected from the input (the smallest lag at which the
  // input repeats within `period_tolerance`).
  int period_samples = 0;
  // The input repeats when sum (u[k + P] - u[k])^2 / sum (u[k + P]^2 + u[k]^2) (mean removed,
  // summed over inputs) is at most this; in (0, 0.5); default 0.01 (input SNR about 20 dB).
  double period_tolerance = 0.01;
  // Whole periods dropped at the start of each experiment (a transient), >= 0; or -1
  // (default): found from the output, the leading periods that differ from the next by more
  // than twice what the later periods do (a ramp and an offset do not count), keeping at least
  // two (with only two whole periods nothing is dropped: state it or log more). Partial
  // periods are always dropped at the start.
  int discard_periods = -1;
};

struct EstimationOptions {
  EstimationMethod method = EstimationMethod::kAuto;
  WelchOptions welch;
  PeriodicOptions periodic;
  // Default kMean (affects only the lowest two Welch bins; nothing on periodic data).
  Detrend detrend = Detrend::kMean;
  // A frequency is excited when the input's power there is at least this fraction of the
  // strongest line (periodic) or bin (welch) of that input; in (0, 1); default 1e-4 (-40 dB).
  double excitation_floor = 1e-4;
  // Welch: a frequency is usable when the (multiple) coherence of every output is at least
  // this; in [0, 1); default 0.5.
  double min_coherence = 0.5;
  // Periodic: a frequency is usable when |G|^2 / var(G) of every output is at least this
  // (relative standard deviation at most 1 / sqrt(min_snr)); >= 0; default 10 (10 dB).
  double min_snr = 10.0;
  // MIMO welch: a frequency is usable when the smallest eigenvalue of the inputs' coherence
  // matrix is at least this (1: uncorrelated, 0: coherent); in (0, 1); default 0.1.
  double min_input_independence = 0.1;
  // Only frequencies in [min, max] rad/s are estimated; default everything below Nyquist.
  double min_frequency_rad_s = 0.0;
  double max_frequency_rad_s = std::numeric_limits<double>::infinity();
  // Odd multisines: bands (equal log width over the excited lines) of the distortion report,
  // 1..100; default 4.
  int distortion_bands = 4;

  // Field names as in the JSON form ("welch.overlap", "min_coherence", ...).
  Status Validate() const;
};

// Odd multisine: the output at the lines that were not excited, per band. Levels are the
// amplitude of a sinusoid (2 |Y_k| / P), rms over the band's lines, per output. Even lines
// show even nonlinear distortion, odd non-excited lines odd distortion; both at the noise
// level for a linear system.
struct DistortionBand {
  double min_rad_s = 0;
  double max_rad_s = 0;
  int excited_lines = 0;
  int odd_detection_lines = 0;  // odd lines left out of the excitation
  int even_lines = 0;
  Eigen::VectorXd excited_level;  // at the excited lines
  Eigen::VectorXd odd_level;      // NaN without such lines in the band
  Eigen::VectorXd even_level;
  Eigen::VectorXd noise_level;    // standard deviation of the averaged output, all lines
};

struct ExperimentEstimate {
  std::string id;
  EstimationMethod method = EstimationMethod::kAuto;  // the one used: kWelch or kPeriodic
  int samples_used = 0;
  int samples_skipped = 0;  // at the start: partial and discarded periods
  // Periodic.
  int period_samples = 0;
  int periods = 0;              // whole periods averaged (antiperiodic: half_periods / 2)
  bool antiperiodic = false;    // averaged over half periods, each with its sign (odd lines)
  int half_periods = 0;         // antiperiodic: the half periods averaged
  int transient_periods = 0;   // of samples_skipped: periods found to hold the transient
  double period_mismatch = 0;  // the detection measure at the period (0: exactly periodic)
  bool odd_multisine = false;  // every excited line odd
  std::vector<DistortionBand> distortion;
  // Welch.
  int segment_samples = 0;
  int segments = 0;
  double effective_segments = 0;
  // Every DFT line (periodic) or bin (welch) in the frequency range, with what was found there.
  std::vector<double> frequencies_rad_s;
  std::vector<bool> excited;
  std::vector<bool> usable;
  std::vector<double> coherence;  // welch: the smallest over outputs
  std::vector<double> snr;        // periodic: |G|^2 / var(G), the smallest over outputs
  // The usable frequencies: count and extent (0 when none).
  int usable_count = 0;
  double usable_min_rad_s = 0;
  double usable_max_rad_s = 0;
};

struct EstimatedResponse {
  // One grid for all experiments; each experiment's standard_deviation is filled.
  FrequencyResponseData data;
  std::vector<ExperimentEstimate> experiments;
  std::string summary;
};

// Option errors name the option's field ("welch.overlap"); data errors the series' paths.
StatusOr<EstimatedResponse> EstimateFrequencyResponse(const TimeSeries& series,
                                                      const EstimationOptions& options,
                                                      const RunControl& control);

// The period in samples of a logged input (N x inputs), found as the periodic estimate finds
// it (the smallest lag at which u repeats within `tolerance`, PeriodicOptions; else twice the
// smallest at which it changes sign); 0 when u does neither within its first half.
int DetectInputPeriod(const Eigen::MatrixXd& u, double tolerance = PeriodicOptions{}.period_tolerance);

}  // namespace rdesign::identification
