// The periodic estimate: the DFT of every whole period at the exact lines, averaged; noise
// from the period-to-period variation (Pintelon & Schoukens 2012, sec. 2.4 and 13.2).
#include <algorithm>
#include <cmath>
#include <limits>

#include "identification/estimation_internal.h"

namespace rdesign::identification::internal {
namespace {

using cd = std::complex<double>;

// Lines 1 .. (P - 1) / 2 of every block of every column: result[c] is lines x blocks. A block
// is a period, or (antiperiodic) a half period b_m that enters with its sign s_m = (-1)^m as
// the period [s_m b_m, -s_m b_m]: its odd lines are twice the half period's transform there,
// its even lines zero.
std::vector<Eigen::MatrixXcd> PeriodSpectra(const Eigen::MatrixXd& x, int period, bool antiperiodic,
                                            Dft& dft) {
  const int block = antiperiodic ? period / 2 : period;
  const Eigen::Index blocks = x.rows() / block;
  const int lines = (period - 1) / 2;
  std::vector<Eigen::MatrixXcd> out(x.cols(), Eigen::MatrixXcd(lines, blocks));
  Eigen::VectorXd one(period);
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    for (Eigen::Index m = 0; m < blocks; ++m) {
      if (antiperiodic) {
        const double sign = m % 2 == 0 ? 1.0 : -1.0;
        one.head(block) = sign * x.col(c).segment(m * block, block);
        one.tail(block) = -one.head(block);
      } else {
        one = x.col(c).segment(m * block, block);
      }
      out[c].col(m) = dft.ForwardReal(one, period).segment(1, lines);
    }
  }
  return out;
}

// Distortion per band of equal log width between the lowest and highest excited line in
// range. y[o] holds lines 1 .. (P - 1) / 2 by periods; `lines` are the lines in range.
std::vector<DistortionBand> DistortionReport(const std::vector<Eigen::MatrixXcd>& y,
                                             const std::vector<int>& lines,
                                             const std::vector<bool>& excited,
                                             const std::vector<double>& omega, int period,
                                             int bands) {
  int first = -1, last = -1;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!excited[i]) continue;
    if (first < 0) first = static_cast<int>(i);
    last = static_cast<int>(i);
  }
  if (first < 0) return {};
  const double k_lo = lines[first];
  const double k_hi = lines[last];
  const int outputs = static_cast<int>(y.size());
  const double periods = static_cast<double>(y[0].cols());
  struct Sums {
    Eigen::VectorXd excited, odd, even, noise;
    int lines = 0;
  };
  std::vector<DistortionBand> report(bands);
  std::vector<Sums> sums(bands, {Eigen::VectorXd::Zero(outputs), Eigen::VectorXd::Zero(outputs),
                                 Eigen::VectorXd::Zero(outputs), Eigen::VectorXd::Zero(outputs)});
  for (int i = first; i <= last; ++i) {
    const int k = lines[i];
    const int b = k_hi > k_lo ? std::min(bands - 1, static_cast<int>(bands * std::log(k / k_lo) /
                                                                      std::log(k_hi / k_lo)))
                              : 0;
    DistortionBand& band = report[b];
    Sums& s = sums[b];
    if (s.lines++ == 0) band.min_rad_s = omega[i];
    band.max_rad_s = omega[i];
    int& count = excited[i] ? band.excited_lines : k % 2 == 1 ? band.odd_detection_lines : band.even_lines;
    ++count;
    Eigen::VectorXd& power = excited[i] ? s.excited : k % 2 == 1 ? s.odd : s.even;
    for (int o = 0; o < outputs; ++o) {
      const auto row = y[o].row(k - 1);
      const cd mean = row.mean();
      power[o] += std::norm(mean);
      s.noise[o] += (row.array() - mean).abs2().sum() / (periods * (periods - 1.0));
    }
  }
  const double scale = 2.0 / period;
  auto level = [scale](const Eigen::VectorXd& power, int n) -> Eigen::VectorXd {
    if (n == 0) return Eigen::VectorXd::Constant(power.size(), std::numeric_limits<double>::quiet_NaN());
    return scale * (power / n).cwiseSqrt();
  };
  std::vector<DistortionBand> out;
  for (int b = 0; b < bands; ++b) {
    if (sums[b].lines == 0) continue;
    DistortionBand& band = report[b];
    band.excited_level = level(sums[b].excited, band.excited_lines);
    band.odd_level = level(sums[b].odd, band.odd_detection_lines);
    band.even_level = level(sums[b].even, band.even_lines);
    band.noise_level = level(sums[b].noise, sums[b].lines);
    out.push_back(std::move(band));
  }
  return out;
}

// G = mean Y / mean U at each of `lines` whose input power is at least `floor`, its standard
// deviation per component from the period-to-period variation, and the smallest SNR.
void EstimateAtLines(const Eigen::MatrixXcd& uk, const std::vector<Eigen::MatrixXcd>& yk,
                     const std::vector<int>& lines, double floor, double min_snr,
                     NativeEstimate* out) {
  const int outputs = static_cast<int>(yk.size());
  const double periods = static_cast<double>(uk.cols());
  ExperimentEstimate& r = out->report;
  for (int line : lines) {
    const int row = line - 1;
    const cd um = uk.row(row).mean();
    const bool excited = std::norm(um) >= floor;
    Eigen::MatrixXcd g = Eigen::MatrixXcd::Zero(outputs, 1);
    Eigen::MatrixXd sd = Eigen::MatrixXd::Zero(outputs, 1);
    double snr = excited ? std::numeric_limits<double>::infinity() : 0.0;
    if (excited) {
      for (int o = 0; o < outputs; ++o) {
        g(o, 0) = yk[o].row(row).mean() / um;
        const double variance = (yk[o].row(row) - g(o, 0) * uk.row(row)).cwiseAbs2().sum() /
                                (periods * (periods - 1.0) * std::norm(um));
        sd(o, 0) = std::sqrt(0.5 * variance);
        if (variance > 0.0) snr = std::min(snr, std::norm(g(o, 0)) / variance);
      }
    }
    r.excited.push_back(excited);
    r.snr.push_back(snr);
    r.usable.push_back(excited && snr >= min_snr);
    out->response.push_back(g);
    out->standard_deviation.push_back(sd);
  }
}

// The output's transient in whole periods: the leading periods that differ from the next one
// by more than twice what the later periods do (or, noise-free, by more than 1e-12 of the
// signal's energy), for any output. Differences lose their mean first, so an integrating
// plant's ramp and an offset are no transient. y holds M >= 3 whole periods; at most M - 2 go.
int TransientPeriods(const Eigen::MatrixXd& y, int period) {
  const int periods = static_cast<int>(y.rows() / period);
  int transient = 0;
  for (Eigen::Index o = 0; o < y.cols(); ++o) {
    std::vector<double> change(periods - 1);  // ||d_m - mean d_m||^2, d_m = y_{m+1} - y_m
    for (int m = 0; m + 1 < periods; ++m) {
      Eigen::VectorXd d = y.col(o).segment((m + 1) * period, period) - y.col(o).segment(m * period, period);
      d.array() -= d.mean();
      change[m] = d.squaredNorm();
    }
    // The later half of the changes is the steady state's (noise): its median is the reference.
    std::vector<double> later(change.begin() + change.size() / 2, change.end());
    std::nth_element(later.begin(), later.begin() + later.size() / 2, later.end());
    const Eigen::VectorXd last = y.col(o).tail(period).array() - y.col(o).tail(period).mean();
    const double threshold = std::max(2.0 * later[later.size() / 2], 1e-12 * last.squaredNorm());
    int leading = 0;
    while (leading < periods - 2 && change[leading] > threshold) ++leading;
    transient = std::max(transient, leading);
  }
  return transient;
}

// The blocks of an antiperiodic record with every other one negated (a record periodic in
// half periods once its mean is gone), for the transient's search.
Eigen::MatrixXd Unfolded(const Eigen::MatrixXd& x, int block) {
  Eigen::MatrixXd out = x;
  RemoveMean(out);
  for (Eigen::Index m = 1; (m + 1) * block <= out.rows(); m += 2) out.middleRows(m * block, block) *= -1.0;
  return out;
}

// An antiperiodic record's offset (and ramp) from whole periods, which the signal does not
// reach: the ramp from the mean of the first period to that of the last (three half periods
// or more), then the mean over whole periods. A half period's mean would reach the odd lines.
void RemoveAntiperiodicTrend(Eigen::Ref<Eigen::MatrixXd> x, int half, bool ramp) {
  const Eigen::Index blocks = x.rows() / half;
  const Eigen::Index whole = 2 * (blocks / 2) * half;
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(x.rows(), 0.0, static_cast<double>(x.rows() - 1));
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    if (ramp && blocks >= 3) {
      const double first = x.col(c).head(2 * half).mean();
      const double last = x.col(c).segment((blocks - 2) * half, 2 * half).mean();
      x.col(c) -= (last - first) / static_cast<double>((blocks - 2) * half) * t;
    }
    x.col(c).array() -= x.col(c).head(whole).mean();
  }
}

// Detrending of the blocks in use. Periodic: the mean is never seen (no DC line) and a ramp
// is measured from period to period. Antiperiodic: the offset reaches the odd lines once the
// half periods are signed, so it goes first (RemoveAntiperiodicTrend).
void DetrendBlocks(Detrend detrend, bool antiperiodic, int period, Eigen::MatrixXd* u,
                   Eigen::MatrixXd* y) {
  const bool input = detrend == Detrend::kLinear;
  const bool output = detrend == Detrend::kLinear || detrend == Detrend::kDrift;
  if (!antiperiodic) {
    if (input) RemovePeriodicRamp(*u, period);
    if (output) RemovePeriodicRamp(*y, period);
    return;
  }
  if (detrend == Detrend::kNone) return;
  RemoveAntiperiodicTrend(*u, period / 2, input);
  RemoveAntiperiodicTrend(*y, period / 2, output);
}

}  // namespace

StatusOr<NativeEstimate> EstimatePeriodic(const TimeSeriesExperiment& e, const std::string& path,
                                          double sample_time_s, const PeriodSearch& found,
                                          const EstimationOptions& options, Dft& dft) {
  if (e.u.cols() != 1) {
    return InvalidArgument(path + ".u",
                           "the periodic estimate takes one input (got " + std::to_string(e.u.cols()) +
                               "): several inputs excited at once need uncorrelated random signals "
                               "and the welch method");
  }
  const int period = found.period;
  const bool anti = found.antiperiodic;
  const int block = anti ? period / 2 : period;  // one realisation: a period or a half period
  const int n = static_cast<int>(e.u.rows());
  const int whole = n / block;
  const int stated = options.periodic.discard_periods;
  const Eigen::MatrixXd tail = e.y.bottomRows(static_cast<Eigen::Index>(whole) * block);
  const int discarded = stated >= 0 || whole < 3
                            ? std::max(stated, 0) * (anti ? 2 : 1)
                            : TransientPeriods(anti ? Unfolded(tail, block) : tail, block);
  const int blocks = whole - discarded;
  if (period < 3 || blocks < 2) {
    return InvalidArgument(
        path + ".u", std::to_string(n) + " samples hold " + std::to_string(whole) +
                         (anti ? " whole half period(s) of " : " whole period(s) of ") +
                         std::to_string(block) + " samples" +
                         (stated > 0 ? " (" + std::to_string(stated) + " discarded)" : std::string()) +
                         ": fewer than two " + (anti ? "half periods" : "periods") +
                         " remain (the noise is measured from period to period)");
  }
  NativeEstimate out;
  ExperimentEstimate& r = out.report;
  r.id = e.id;
  r.method = EstimationMethod::kPeriodic;
  r.period_samples = period;
  r.antiperiodic = anti;
  r.periods = anti ? blocks / 2 : blocks;
  r.half_periods = anti ? blocks : 0;
  r.transient_periods = stated >= 0 ? 0 : anti ? discarded / 2 : discarded;
  r.period_mismatch = found.mismatch;
  r.samples_used = blocks * block;
  r.samples_skipped = n - r.samples_used;
  Eigen::MatrixXd u = e.u.bottomRows(r.samples_used);
  Eigen::MatrixXd y = e.y.bottomRows(r.samples_used);
  DetrendBlocks(options.detrend, anti, period, &u, &y);
  const Eigen::MatrixXcd uk = PeriodSpectra(u, period, anti, dft)[0];
  const std::vector<Eigen::MatrixXcd> yk = PeriodSpectra(y, period, anti, dft);
  const Eigen::VectorXcd u_mean = uk.rowwise().mean();
  const double strongest = u_mean.cwiseAbs2().maxCoeff();
  if (!(strongest > 0.0)) return InvalidArgument(path + ".u", "the input carries no excitation");

  const double omega0 = 2.0 * M_PI / (period * sample_time_s);
  std::vector<int> lines;
  for (int k = 1; k <= (period - 1) / 2; ++k) {
    const double w = k * omega0;
    if (w < options.min_frequency_rad_s || w > options.max_frequency_rad_s) continue;
    lines.push_back(k);
    r.frequencies_rad_s.push_back(w);
  }
  bool all_odd = true;
  int excited_count = 0;
  for (int k = 1; k <= (period - 1) / 2; ++k) {
    if (std::norm(u_mean[k - 1]) >= options.excitation_floor * strongest) {
      ++excited_count;
      if (k % 2 == 0) all_odd = false;
    }
  }
  EstimateAtLines(uk, yk, lines, options.excitation_floor * strongest, options.min_snr, &out);
  // Folded half periods show no even line: the distortion report needs whole periods.
  r.odd_multisine = !anti && all_odd && excited_count >= 2;
  if (r.odd_multisine) {
    r.distortion = DistortionReport(yk, lines, r.excited, r.frequencies_rad_s, period,
                                    options.distortion_bands);
  }
  return out;
}

}  // namespace rdesign::identification::internal
