// W_c: a stable, minimum-phase rational bound of f(w) (math-notes A.3), and W_tm.
//
// Parametrisation W_c(s) = K prod_j (s + z_j) / prod_j (s + p_j) with K = exp(kappa),
// z_j = exp(zeta_j), p_j = exp(pi_j): every zero and pole is real and in the open left half
// plane whatever Ceres does, so stability and minimum phase hold by construction. The fit is on
// log magnitudes, r_k = log|W_c(jw_k)| - log f(w_k):
//   1. plain least squares (Levenberg-Marquardt),
//   2. one-sided penalty continuation: negative residuals (W_c below f) weighted by
//      sqrt(1 + rho), rho = 1e2, 1e4, 1e6, pulling W_c onto f from above,
//   3. the gain K scaled so that min_k |W_c|/f = 1 over the fit and check grids: W_c covers f
//      on both, and the remaining over-bound is what step 2 could not remove.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "rdesign/weighting/weighting.h"

namespace rdesign::weighting {
namespace {

double LogMagnitude(const double* theta, int order, double w) {
  double value = theta[0];
  for (int j = 0; j < order; ++j) {
    value += 0.5 * std::log(w * w + std::exp(2.0 * theta[1 + j]));
    value -= 0.5 * std::log(w * w + std::exp(2.0 * theta[1 + order + j]));
  }
  return value;
}

class LogMagnitudeResiduals final : public ceres::CostFunction {
 public:
  LogMagnitudeResiduals(const std::vector<double>& w, const std::vector<double>& log_f, int order,
                        double rho)
      : w_(w), log_f_(log_f), order_(order), weight_below_(std::sqrt(1.0 + rho)) {
    set_num_residuals(static_cast<int>(w.size()));
    mutable_parameter_block_sizes()->push_back(1 + 2 * order);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* theta = parameters[0];
    const int np = 1 + 2 * order_;
    for (size_t k = 0; k < w_.size(); ++k) {
      const double w2 = w_[k] * w_[k];
      const double r = LogMagnitude(theta, order_, w_[k]) - log_f_[k];
      const double weight = r < 0.0 ? weight_below_ : 1.0;
      residuals[k] = weight * r;
      if (jacobians != nullptr && jacobians[0] != nullptr) {
        double* row = jacobians[0] + k * np;
        row[0] = weight;
        for (int j = 0; j < order_; ++j) {
          const double z2 = std::exp(2.0 * theta[1 + j]);
          const double p2 = std::exp(2.0 * theta[1 + order_ + j]);
          row[1 + j] = weight * z2 / (w2 + z2);
          row[1 + order_ + j] = -weight * p2 / (w2 + p2);
        }
      }
    }
    return true;
  }

 private:
  const std::vector<double>& w_;
  const std::vector<double>& log_f_;
  int order_;
  double weight_below_;
};

}  // namespace

Status WcFitOptions::Validate() const {
  if (order < 1 || order > 8) return InvalidArgument("order", "must be an integer in [1, 8]");
  if (check_density < 10) return InvalidArgument("check_density", "must be >= 10");
  if (fit_density < check_density) {
    return InvalidArgument("fit_density", "must be >= check_density");
  }
  if (max_iterations < 1) return InvalidArgument("max_iterations", "must be >= 1");
  if (max_fit_points < 100) return InvalidArgument("max_fit_points", "must be >= 100");
  return Status::Ok();
}

WcFit FitWc(const std::vector<double>& fit_frequencies, const std::vector<double>& fit_f,
            const std::vector<double>& check_frequencies, const std::vector<double>& check_f,
            const WcFitOptions& options) {
  WcFit result;
  if (Status s = options.Validate(); !s.ok()) {
    result.summary = s.ToString();
    return result;
  }
  const int m = options.order;
  std::vector<double> log_f(fit_f.size());
  for (size_t k = 0; k < fit_f.size(); ++k) {
    if (!(fit_f[k] > 0.0) || !std::isfinite(fit_f[k])) {
      result.summary =
          "f(w) is not finite and positive at w = " + std::to_string(fit_frequencies[k]);
      return result;
    }
    log_f[k] = std::log(fit_f[k]);
  }
  const double lw_min = std::log(fit_frequencies.front());
  const double lw_max = std::log(fit_frequencies.back());
  // Deterministic start: poles and zeros interleaved, log-spaced over the band; gain matching
  // the mean log magnitude.
  std::vector<double> theta(1 + 2 * m, 0.0);
  for (int j = 0; j < m; ++j) {
    theta[1 + j] = lw_min + (lw_max - lw_min) * (j + 0.75) / m;
    theta[1 + m + j] = lw_min + (lw_max - lw_min) * (j + 0.25) / m;
  }
  {
    double mean = 0.0;
    for (size_t k = 0; k < log_f.size(); ++k) {
      mean += log_f[k] - LogMagnitude(theta.data(), m, fit_frequencies[k]);
    }
    theta[0] = mean / static_cast<double>(log_f.size());
  }
  // Poles and zeros stay within 6 decades of the band (beyond that they no longer shape the
  // magnitude on it, and exp() must not overflow).
  const double bound_lo = lw_min - 6.0 * std::log(10.0);
  const double bound_hi = lw_max + 6.0 * std::log(10.0);

  int total_iterations = 0;
  for (double rho : {0.0, 100.0, 1e4, 1e6}) {
    ceres::Problem problem;
    problem.AddResidualBlock(new LogMagnitudeResiduals(fit_frequencies, log_f, m, rho), nullptr,
                             theta.data());
    for (int j = 1; j < 1 + 2 * m; ++j) {
      problem.SetParameterLowerBound(theta.data(), j, bound_lo);
      problem.SetParameterUpperBound(theta.data(), j, bound_hi);
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_QR;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.function_tolerance = 1e-12;
    solver_options.parameter_tolerance = 1e-12;
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    total_iterations += static_cast<int>(summary.iterations.size());
    if (summary.termination_type == ceres::FAILURE) {
      result.summary = "Ceres failed fitting W_c: " + summary.message;
      return result;
    }
  }
  // Cover exactly on every grid we know of.
  double worst_ratio = 0.0;
  auto track = [&](const std::vector<double>& w, const std::vector<double>& f) {
    for (size_t k = 0; k < w.size(); ++k) {
      worst_ratio = std::max(worst_ratio, std::log(f[k]) - LogMagnitude(theta.data(), m, w[k]));
    }
  };
  worst_ratio = -std::numeric_limits<double>::infinity();
  track(fit_frequencies, fit_f);
  track(check_frequencies, check_f);
  theta[0] += worst_ratio;

  result.gain = std::exp(theta[0]);
  std::vector<std::complex<double>> zero_roots, pole_roots;
  for (int j = 0; j < m; ++j) {
    result.zeros.push_back(std::exp(theta[1 + j]));
    result.poles.push_back(std::exp(theta[1 + m + j]));
    zero_roots.emplace_back(-result.zeros.back(), 0.0);
    pole_roots.emplace_back(-result.poles.back(), 0.0);
  }
  std::sort(result.zeros.begin(), result.zeros.end());
  std::sort(result.poles.begin(), result.poles.end());
  result.wc = TransferFunction(Polynomial::FromRoots(zero_roots) * result.gain,
                               Polynomial::FromRoots(pole_roots));
  result.check_frequencies_rad_s = check_frequencies;
  result.f = check_f;
  result.wc_magnitude.resize(check_frequencies.size());
  double sum_db = 0.0;
  result.overbound_max_db = -std::numeric_limits<double>::infinity();
  result.overbound_min_db = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < check_frequencies.size(); ++k) {
    // Evaluate through the polynomials (an independent path from the fit's log form).
    result.wc_magnitude[k] = std::abs(result.wc.AtFrequency(check_frequencies[k]));
    const double db = 20.0 * std::log10(result.wc_magnitude[k] / check_f[k]);
    result.overbound_max_db = std::max(result.overbound_max_db, db);
    result.overbound_min_db = std::min(result.overbound_min_db, db);
    sum_db += db;
  }
  result.overbound_mean_db = sum_db / static_cast<double>(check_frequencies.size());
  result.success = true;
  char text[256];
  std::snprintf(text, sizeof(text),
                "order %d real-pole/zero fit, %d Ceres iterations; over-bound on the %zu-point "
                "check grid: max %.3g dB, mean %.3g dB, min %.3g dB",
                m, total_iterations, check_frequencies.size(), result.overbound_max_db,
                result.overbound_mean_db, result.overbound_min_db);
  result.summary = text;
  return result;
}

TransferMatrix MakeWtm(const TransferFunction& wc, double c1, double c2, const TransferMatrix& g0) {
  const Polynomial shaping(std::vector<double>{c1, c2, 0.0});
  TransferMatrix wtm(2, 2);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      // Row r of G_F0 = [[0, 1], [1, 0]] G0 is row 1 - r of G0.
      const TransferFunction& g = g0.at(1 - r, c);
      wtm.at(r, c) = TransferFunction(wc.num() * shaping * g.num(), wc.den() * g.den());
    }
  }
  return wtm;
}

}  // namespace rdesign::weighting
