// Excitation signals for a frequency-response measurement: a periodic chirp or a random-phase
// odd multisine, with the DFT lines they excite (docs/identification.md). Logged back, their
// period is found by EstimateFrequencyResponse.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rdesign/core/status.h"

namespace rdesign::identification {

enum class ExcitationSignal {
  kOddMultisine,  // equal-amplitude cosines at odd lines of the period, random phases
  kChirp,         // a sine sweep over one period, repeated
};
enum class ChirpSweep { kLogarithmic, kLinear };

struct ExcitationOptions {
  ExcitationSignal signal = ExcitationSignal::kOddMultisine;
  // Band [min, max] in rad/s, 0 < min < max < pi / sample_time_s; no default (required).
  double min_frequency_rad_s = 0;
  double max_frequency_rad_s = 0;
  double sample_time_s = 0;  // > 0; required
  // Samples per period (>= 4) and number of periods (>= 1). Give both, or `duration_s` with
  // samples_per_period (periods = floor(duration / (P T))), or `duration_s` alone (one period
  // of round(duration / T) samples). 0 = not given.
  int samples_per_period = 0;
  int periods = 0;
  double duration_s = 0;
  // Largest |u|: the chirp's sine amplitude; the multisine is scaled so that its largest
  // sample has it. > 0; default 1.
  double amplitude = 1.0;
  uint64_t seed = 1;  // phases and detection lines (std::mt19937_64, same on every platform)
  // Multisine: of every `detection_group` consecutive excited odd lines one, chosen at random,
  // is left out (a detection line of odd nonlinear distortion); 0: every odd line in the band
  // (no odd detection lines); 0 or >= 2; default 3 (Pintelon & Schoukens' random-odd multisine).
  int detection_group = 3;
  ChirpSweep sweep = ChirpSweep::kLogarithmic;
  // Multisine: iterations of crest factor reduction by clipping (Van der Ouderaa, Schoukens
  // and Renneboog 1988): clip the period, keep the phases of its excited lines, restore their
  // equal amplitudes; the lowest crest factor met is kept. The lines and amplitudes stay
  // exact, the phases are no longer independent and uniform. >= 0; default 0 (random phases,
  // the signal the nonlinear-distortion theory assumes).
  int crest_factor_iterations = 0;

  // Field names as in the JSON form ("band_rad_s", "samples_per_period", ...).
  Status Validate() const;
};

struct Excitation {
  double sample_time_s = 0;
  int samples_per_period = 0;
  int periods = 0;
  Eigen::VectorXd u;  // periods * samples_per_period samples, u[n] at t = n T
  double peak = 0;
  double rms = 0;
  double crest_factor = 0;  // peak / rms
  // The excited DFT lines of one period (k: frequency 2 pi k / (P T)) and their frequencies.
  // Chirp: every line in the band (its spectrum is continuous there).
  std::vector<int> excited_lines;
  std::vector<double> excited_frequencies_rad_s;
  // Multisine: the odd lines of the band left out for detection.
  std::vector<int> detection_lines;
  double line_amplitude = 0;  // multisine: the amplitude of each cosine
};

StatusOr<Excitation> GenerateExcitation(const ExcitationOptions& options);

}  // namespace rdesign::identification
