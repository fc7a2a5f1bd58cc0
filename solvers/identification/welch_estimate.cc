// H1 by Welch's method: Hann-windowed overlapping segments, S_yu S_uu^-1 per bin; variance
// from the residual spectrum S_nn = S_yy - S_yu S_uu^-1 S_uy (Bendat & Piersol 2010, sec. 9.2).
#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "identification/estimation_internal.h"

namespace rdesign::identification::internal {
namespace {

using cd = std::complex<double>;

Eigen::VectorXd HannWindow(int length) {
  // Periodic (DFT-even) Hann: a constant leaks into bins 0 and 1 only.
  Eigen::VectorXd w(length);
  for (int n = 0; n < length; ++n) w[n] = 0.5 - 0.5 * std::cos(2.0 * M_PI * n / length);
  return w;
}

// Welch (1967): the variance of an average of K overlapping windowed segments is that of
// K / (1 + 2 sum_j (1 - j / K) rho(j)) independent ones, rho(j) = (sum w[n] w[n + j S])^2 /
// (sum w^2)^2.
double EffectiveSegments(const Eigen::VectorXd& w, int step, int segments) {
  const double energy = w.squaredNorm();
  double sum = 0.0;
  for (int j = 1; j < segments && j * step < w.size(); ++j) {
    const Eigen::Index overlap = w.size() - j * step;
    const double rho = std::pow(w.head(overlap).dot(w.tail(overlap)) / energy, 2);
    sum += (1.0 - static_cast<double>(j) / segments) * rho;
  }
  return segments / (1.0 + 2.0 * sum);
}

struct Spectra {
  std::vector<Eigen::MatrixXcd> suu;  // inputs x inputs, per bin
  std::vector<Eigen::MatrixXcd> syu;  // outputs x inputs
  std::vector<Eigen::VectorXd> syy;   // diagonal, outputs
};

Spectra AverageSpectra(const TimeSeriesExperiment& e, int length, int step, int segments,
                       const std::vector<int>& bins, Detrend detrend, Dft& dft) {
  const Eigen::Index nu = e.u.cols(), ny = e.y.cols();
  const Eigen::VectorXd w = HannWindow(length);
  Spectra s;
  s.suu.assign(bins.size(), Eigen::MatrixXcd::Zero(nu, nu));
  s.syu.assign(bins.size(), Eigen::MatrixXcd::Zero(ny, nu));
  s.syy.assign(bins.size(), Eigen::VectorXd::Zero(ny));
  Eigen::MatrixXcd uk(nu, bins.size()), yk(ny, bins.size());
  for (int seg = 0; seg < segments; ++seg) {
    Eigen::MatrixXd u = e.u.middleRows(static_cast<Eigen::Index>(seg) * step, length);
    Eigen::MatrixXd y = e.y.middleRows(static_cast<Eigen::Index>(seg) * step, length);
    if (detrend == Detrend::kLinear) {
      RemoveLine(u);
    } else if (detrend != Detrend::kNone) {
      RemoveMean(u);
    }
    if (detrend == Detrend::kLinear || detrend == Detrend::kDrift) {
      RemoveLine(y);
    } else if (detrend == Detrend::kMean) {
      RemoveMean(y);
    }
    for (Eigen::Index c = 0; c < nu; ++c) {
      const Eigen::VectorXcd f = dft.ForwardReal(u.col(c).cwiseProduct(w), length);
      for (size_t b = 0; b < bins.size(); ++b) uk(c, b) = f[bins[b]];
    }
    for (Eigen::Index c = 0; c < ny; ++c) {
      const Eigen::VectorXcd f = dft.ForwardReal(y.col(c).cwiseProduct(w), length);
      for (size_t b = 0; b < bins.size(); ++b) yk(c, b) = f[bins[b]];
    }
    for (size_t b = 0; b < bins.size(); ++b) {
      s.suu[b].noalias() += uk.col(b) * uk.col(b).adjoint();
      s.syu[b].noalias() += yk.col(b) * uk.col(b).adjoint();
      s.syy[b] += yk.col(b).cwiseAbs2();
    }
  }
  for (size_t b = 0; b < bins.size(); ++b) {
    s.suu[b] /= segments;
    s.syu[b] /= segments;
    s.syy[b] /= segments;
  }
  return s;
}

// Smallest eigenvalue of D^-1/2 S_uu D^-1/2: 1 for uncorrelated inputs, 0 for coherent ones.
double InputIndependence(const Eigen::MatrixXcd& suu) {
  if (suu.rows() == 1) return 1.0;
  const Eigen::VectorXd d = suu.diagonal().real().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXcd c = d.asDiagonal() * suu * d.asDiagonal();
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXcd>(c, Eigen::EigenvaluesOnly).eigenvalues()[0];
}

// H1, its standard deviation per component and the coherence at every bin; whether any bin
// had independent inputs.
bool EstimateAtBins(const Spectra& s, const Eigen::VectorXd& strongest, double n_eff,
                    const EstimationOptions& options, NativeEstimate* out) {
  const int nu = static_cast<int>(strongest.size());
  ExperimentEstimate& r = out->report;
  bool any_independent = false;
  for (size_t b = 0; b < s.suu.size(); ++b) {
    const Eigen::MatrixXcd& suu = s.suu[b];
    bool excited = true;
    for (int j = 0; j < nu; ++j) {
      excited = excited && suu(j, j).real() >= options.excitation_floor * strongest[j];
    }
    const double independence = excited ? InputIndependence(suu) : 0.0;
    const bool independent = excited && independence >= options.min_input_independence;
    any_independent = any_independent || independent;
    Eigen::MatrixXcd g = Eigen::MatrixXcd::Zero(s.syu[b].rows(), nu);
    Eigen::MatrixXd sd = Eigen::MatrixXd::Zero(s.syu[b].rows(), nu);
    double coherence = 0.0;
    if (independent) {
      const Eigen::LLT<Eigen::MatrixXcd> llt(suu);
      g = llt.solve(s.syu[b].adjoint()).adjoint();  // S_uu is Hermitian
      const Eigen::VectorXd suu_inv_diag =
          llt.solve(Eigen::MatrixXcd::Identity(nu, nu)).diagonal().real();
      const Eigen::VectorXd explained = (g * s.syu[b].adjoint()).diagonal().real();
      coherence = 1.0;
      for (Eigen::Index i = 0; i < g.rows(); ++i) {
        const double syy = s.syy[b][i];
        const double snn = std::max(0.0, syy - explained[i]);
        coherence = std::min(coherence, syy > 0.0 ? 1.0 - snn / syy : 0.0);
        for (int j = 0; j < nu; ++j) {
          sd(i, j) = std::sqrt(0.5 * snn * suu_inv_diag[j] / (n_eff - nu));
        }
      }
    }
    r.excited.push_back(excited);
    r.coherence.push_back(coherence);
    r.usable.push_back(independent && coherence >= options.min_coherence);
    out->response.push_back(g);
    out->standard_deviation.push_back(sd);
  }
  return any_independent;
}

}  // namespace

StatusOr<NativeEstimate> EstimateWelch(const TimeSeriesExperiment& e, const std::string& path,
                                       const TimeSeries& series, int segment_samples,
                                       const EstimationOptions& options, Dft& dft) {
  const int n = static_cast<int>(e.u.rows());
  const int nu = static_cast<int>(e.u.cols());
  const int length = segment_samples;
  if (n < length) {
    return InvalidArgument(path + ".u", std::to_string(n) + " samples are fewer than one segment of " +
                                            std::to_string(length));
  }
  const int step = std::max(1, length - static_cast<int>(std::lround(options.welch.overlap * length)));
  const int segments = (n - length) / step + 1;
  const double n_eff = EffectiveSegments(HannWindow(length), step, segments);
  if (n_eff < nu + 1.0) {
    return InvalidArgument(path + ".u",
                           std::to_string(segments) + " segment(s) of " + std::to_string(length) +
                               " samples are too few for " + std::to_string(nu) +
                               " input(s): shorten welch.segment_samples");
  }
  NativeEstimate out;
  ExperimentEstimate& r = out.report;
  r.id = e.id;
  r.method = EstimationMethod::kWelch;
  r.segment_samples = length;
  r.segments = segments;
  r.effective_segments = n_eff;
  r.samples_used = (segments - 1) * step + length;
  r.samples_skipped = 0;
  std::vector<int> bins;
  for (int k = 1; k <= (length - 1) / 2; k += options.welch.bin_stride) {
    const double w = 2.0 * M_PI * k / (length * series.sample_time_s);
    if (w < options.min_frequency_rad_s || w > options.max_frequency_rad_s) continue;
    bins.push_back(k);
    r.frequencies_rad_s.push_back(w);
  }
  const Spectra s = AverageSpectra(e, length, step, segments, bins, options.detrend, dft);
  // The floor is relative to each input's strongest bin in range.
  Eigen::VectorXd strongest = Eigen::VectorXd::Zero(nu);
  for (const auto& suu : s.suu) strongest = strongest.cwiseMax(suu.diagonal().real());
  for (int j = 0; j < nu; ++j) {
    if (!(strongest[j] > 0.0)) {
      return InvalidArgument(path + ".u", "input \"" + series.inputs[j] +
                                              "\" carries no excitation (several inputs must be "
                                              "excited at once, by uncorrelated signals)");
    }
  }
  const bool any_independent = EstimateAtBins(s, strongest, n_eff, options, &out);
  if (nu > 1 && !any_independent) {
    return InvalidArgument(path + ".u",
                           "the inputs are coherent with each other at every excited frequency: "
                           "several inputs need uncorrelated signals (or one experiment per "
                           "input, estimated separately)");
  }
  return out;
}

}  // namespace rdesign::identification::internal
