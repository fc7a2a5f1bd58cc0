#include "rdesign/identification/excitation.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "identification/fft.h"

namespace rdesign::identification {
namespace {

using cd = std::complex<double>;

// Uniform in [0, 1) from the top 53 bits: the same on every platform (the standard fixes
// mt19937_64's sequence, not uniform_real_distribution's).
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// The clip level of crest factor reduction, relative to the best crest factor met so far.
constexpr double kClipFraction = 0.9;

struct Timing {
  int samples_per_period = 0;
  int periods = 0;
};

Timing ResolveTiming(const ExcitationOptions& o) {
  Timing t;
  if (o.samples_per_period > 0) {
    t.samples_per_period = o.samples_per_period;
    t.periods = o.periods > 0 ? o.periods
                              : static_cast<int>(std::floor(o.duration_s / (o.samples_per_period * o.sample_time_s) + 1e-9));
  } else {
    t.samples_per_period = static_cast<int>(std::lround(o.duration_s / o.sample_time_s));
    t.periods = 1;
  }
  return t;
}

// The DFT lines of one period in the band.
std::vector<int> BandLines(const ExcitationOptions& o, int period) {
  const double omega0 = 2.0 * M_PI / (period * o.sample_time_s);
  std::vector<int> lines;
  for (int k = 1; 2 * k < period; ++k) {
    const double w = k * omega0;
    // Rounding of a band edge given as a line's frequency must not drop the line.
    if (w >= o.min_frequency_rad_s * (1 - 1e-12) && w <= o.max_frequency_rad_s * (1 + 1e-12)) {
      lines.push_back(k);
    }
  }
  return lines;
}

// u[n] = sum_k cos(2 pi k n / P + phi_k): the inverse DFT of (P / 2) e^{i phi} at k and P - k.
Eigen::VectorXd Synthesize(const std::vector<int>& lines, const std::vector<double>& phases,
                           int period, internal::Dft& dft) {
  Eigen::VectorXcd spectrum = Eigen::VectorXcd::Zero(period);
  for (size_t i = 0; i < lines.size(); ++i) {
    const cd line = std::polar(0.5 * period, phases[i]);
    spectrum[lines[i]] = line;
    spectrum[period - lines[i]] = std::conj(line);
  }
  return dft.Inverse(spectrum).real();
}

double CrestFactor(const Eigen::VectorXd& x) {
  return x.cwiseAbs().maxCoeff() / std::sqrt(x.squaredNorm() / static_cast<double>(x.size()));
}

// Clipping at a level that falls with the best crest factor met, then back to the equal line
// amplitudes with the clipped signal's phases: the classic time/frequency alternation.
Eigen::VectorXd ReduceCrestFactor(const std::vector<int>& lines, std::vector<double> phases,
                                  int period, int iterations, internal::Dft& dft) {
  Eigen::VectorXd best = Synthesize(lines, phases, period, dft);
  double best_crest = CrestFactor(best);
  Eigen::VectorXd x = best;
  for (int it = 0; it < iterations; ++it) {
    const double rms = std::sqrt(x.squaredNorm() / period);
    const double level = kClipFraction * best_crest * rms;
    const Eigen::VectorXd clipped = x.cwiseMax(-level).cwiseMin(level);
    const Eigen::VectorXcd spectrum = dft.ForwardReal(clipped, period);
    for (size_t i = 0; i < lines.size(); ++i) phases[i] = std::arg(spectrum[lines[i]]);
    x = Synthesize(lines, phases, period, dft);
    const double crest = CrestFactor(x);
    if (crest < best_crest) {
      best_crest = crest;
      best = x;
    }
  }
  return best;
}

// One period of the odd multisine with unit line amplitude, and its lines.
Eigen::VectorXd OddMultisinePeriod(const ExcitationOptions& o, int period, Excitation* out) {
  std::mt19937_64 rng(o.seed);
  std::vector<int> odd;
  for (int k : BandLines(o, period)) {
    if (k % 2 == 1) odd.push_back(k);
  }
  for (size_t g = 0; g < odd.size(); g += std::max(1, o.detection_group)) {
    const size_t size = std::min<size_t>(std::max(1, o.detection_group), odd.size() - g);
    const size_t left_out =
        o.detection_group >= 2 && size == static_cast<size_t>(o.detection_group)
            ? g + static_cast<size_t>(Uniform(rng) * size)
            : odd.size();
    for (size_t i = g; i < g + size; ++i) {
      (i == left_out ? out->detection_lines : out->excited_lines).push_back(odd[i]);
    }
  }
  std::vector<double> phases;
  for (size_t i = 0; i < out->excited_lines.size(); ++i) phases.push_back(2.0 * M_PI * Uniform(rng));
  internal::Dft dft;
  return ReduceCrestFactor(out->excited_lines, std::move(phases), period,
                           o.crest_factor_iterations, dft);
}

Eigen::VectorXd ChirpPeriod(const ExcitationOptions& o, int period, Excitation* out) {
  out->excited_lines = BandLines(o, period);
  const double length_s = period * o.sample_time_s;
  const double w1 = o.min_frequency_rad_s, w2 = o.max_frequency_rad_s;
  Eigen::VectorXd u(period);
  for (int n = 0; n < period; ++n) {
    const double t = n * o.sample_time_s;
    double phase;
    if (o.sweep == ChirpSweep::kLogarithmic) {
      const double rate = length_s / std::log(w2 / w1);  // w(t) = w1 exp(t / rate)
      phase = w1 * rate * std::expm1(t / rate);
    } else {
      phase = w1 * t + 0.5 * (w2 - w1) * t * t / length_s;
    }
    u[n] = o.amplitude * std::sin(phase);
  }
  return u;
}

}  // namespace

Status ExcitationOptions::Validate() const {
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) {
    return InvalidArgument("sample_time_s", "must be a finite number > 0");
  }
  if (!(min_frequency_rad_s > 0.0) || !std::isfinite(min_frequency_rad_s)) {
    return InvalidArgument("band_rad_s[0]", "must be a finite number > 0");
  }
  const double nyquist = M_PI / sample_time_s;
  if (!(max_frequency_rad_s > min_frequency_rad_s && max_frequency_rad_s < nyquist)) {
    return InvalidArgument("band_rad_s[1]", "must be above band_rad_s[0] and below the Nyquist "
                                            "frequency pi / sample_time_s = " +
                                                std::to_string(nyquist) + " rad/s");
  }
  if (!(amplitude > 0.0) || !std::isfinite(amplitude)) {
    return InvalidArgument("amplitude", "must be a finite number > 0");
  }
  if (crest_factor_iterations < 0) {
    return InvalidArgument("crest_factor_iterations", "must be >= 0");
  }
  if (detection_group == 1 || detection_group < 0) {
    return InvalidArgument("detection_group", "must be 0 (no detection lines) or >= 2");
  }
  if (samples_per_period < 0) return InvalidArgument("samples_per_period", "must be >= 4");
  if (periods < 0) return InvalidArgument("periods", "must be >= 1");
  if (!(duration_s >= 0.0) || !std::isfinite(duration_s)) {
    return InvalidArgument("duration_s", "must be a finite number > 0");
  }
  if (periods > 0 && duration_s > 0.0) {
    return InvalidArgument("duration_s", "give periods or duration_s, not both");
  }
  if (samples_per_period == 0 && periods > 0) {
    return InvalidArgument("samples_per_period", "is needed with periods");
  }
  if (samples_per_period == 0 && duration_s == 0.0) {
    return InvalidArgument("duration_s", "give samples_per_period and periods, or duration_s");
  }
  if (samples_per_period > 0 && periods == 0 && duration_s == 0.0) {
    return InvalidArgument("periods", "give periods or duration_s");
  }
  const Timing t = ResolveTiming(*this);
  const std::string timing_field = samples_per_period > 0 ? "samples_per_period" : "duration_s";
  if (t.samples_per_period < 4) {
    return InvalidArgument(timing_field, "a period must hold at least 4 samples");
  }
  if (t.periods < 1) {
    return InvalidArgument("duration_s", "is shorter than one period of " +
                                             std::to_string(t.samples_per_period) + " samples");
  }
  if (static_cast<double>(t.samples_per_period) * t.periods > 1e8) {
    return InvalidArgument(timing_field, "more than 1e8 samples");
  }
  const double omega0 = 2.0 * M_PI / (t.samples_per_period * sample_time_s);
  if (signal == ExcitationSignal::kChirp && min_frequency_rad_s < omega0 * (1 - 1e-12)) {
    return InvalidArgument("band_rad_s[0]", "is below the period's lowest line 2 pi / (P T) = " +
                                                std::to_string(omega0) + " rad/s: lengthen the period");
  }
  std::vector<int> lines = BandLines(*this, t.samples_per_period);
  const bool has_odd = std::any_of(lines.begin(), lines.end(), [](int k) { return k % 2 == 1; });
  if (lines.empty() || (signal == ExcitationSignal::kOddMultisine && !has_odd)) {
    return InvalidArgument("band_rad_s", "holds no " +
                                             std::string(signal == ExcitationSignal::kChirp ? "" : "odd ") +
                                             "line of the period's grid (spacing 2 pi / (P T) = " +
                                             std::to_string(omega0) + " rad/s): lengthen the period");
  }
  return Status::Ok();
}

StatusOr<Excitation> GenerateExcitation(const ExcitationOptions& options) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  const Timing timing = ResolveTiming(options);
  const int period = timing.samples_per_period;
  Excitation out;
  out.sample_time_s = options.sample_time_s;
  out.samples_per_period = period;
  out.periods = timing.periods;
  Eigen::VectorXd one = options.signal == ExcitationSignal::kChirp
                            ? ChirpPeriod(options, period, &out)
                            : OddMultisinePeriod(options, period, &out);
  if (options.signal == ExcitationSignal::kOddMultisine) {
    const double scale = options.amplitude / one.cwiseAbs().maxCoeff();
    one *= scale;
    out.line_amplitude = scale;
  }
  out.u = one.replicate(timing.periods, 1);
  out.peak = one.cwiseAbs().maxCoeff();
  out.rms = std::sqrt(one.squaredNorm() / period);
  out.crest_factor = out.peak / out.rms;
  const double omega0 = 2.0 * M_PI / (period * options.sample_time_s);
  for (int k : out.excited_lines) out.excited_frequencies_rad_s.push_back(k * omega0);
  return out;
}

}  // namespace rdesign::identification
