// e_i, the bound basis x_i(kp), and the exact two-parameter constrained least squares.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "rdesign/core/frequency.h"
#include "rdesign/weighting/weighting.h"

namespace rdesign::weighting {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Sums of the data, so each piece of the reduced objective is a closed-form quadratic.
struct Moments {
  double n = 0, se = 0, see = 0, sx = 0, sxx = 0, sxe = 0;
};

Moments ComputeMoments(const std::vector<double>& x, const std::vector<double>& e) {
  Moments m;
  m.n = static_cast<double>(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    m.se += e[i];
    m.see += e[i] * e[i];
    m.sx += x[i];
    m.sxx += x[i] * x[i];
    m.sxe += x[i] * e[i];
  }
  return m;
}

// With b = alpha + beta c: sum_i ((alpha - e_i) + (beta + x_i) c)^2 = A + 2 B c + C c^2.
// Returns the minimiser over [lo, hi] and its value.
std::pair<double, double> MinimiseQuadraticPiece(const Moments& m, double alpha, double beta,
                                                 double lo, double hi) {
  const double a = m.n * alpha * alpha - 2.0 * alpha * m.se + m.see;
  const double b = m.n * alpha * beta + alpha * m.sx - beta * m.se - m.sxe;
  const double c = m.n * beta * beta + 2.0 * beta * m.sx + m.sxx;
  double t = c > 0.0 ? -b / c : (b > 0.0 ? lo : hi);
  t = std::clamp(t, lo, hi);
  if (!std::isfinite(t)) t = lo;
  return {t, a + 2.0 * b * t + c * t * t};
}

LinearFit Evaluate(const std::vector<double>& x, const std::vector<double>& e, double b, double c) {
  LinearFit fit;
  fit.b = b;
  fit.c = c;
  fit.min_margin = kInf;
  for (size_t i = 0; i < x.size(); ++i) {
    const double r = b + c * x[i] - e[i];
    fit.objective += r * r;
    fit.min_margin = std::min(fit.min_margin, r);
  }
  return fit;
}

}  // namespace

std::string_view ErrorFormName(ErrorForm form) {
  switch (form) {
    case ErrorForm::kOutputInverseMultiplicative:
      return "output_inverse_multiplicative";
    case ErrorForm::kInputMultiplicative:
      return "input_multiplicative";
    case ErrorForm::kAdditive:
      return "additive";
  }
  return "unknown";
}

double SigmaMax2(const Eigen::Matrix2cd& a) {
  // sigma_max^2 = (|A|_F^2 + sqrt(|A|_F^4 - 4 |det A|^2)) / 2.
  const double f2 = a.squaredNorm();
  const double det = std::abs(a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0));
  const double disc = std::max(0.0, f2 * f2 - 4.0 * det * det);
  return std::sqrt(0.5 * (f2 + std::sqrt(disc)));
}

double SigmaMin2(const Eigen::Matrix2cd& a) {
  const double smax = SigmaMax2(a);
  if (smax == 0.0) return 0.0;
  return std::abs(a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0)) / smax;
}

namespace {
bool Inverse2(const Eigen::Matrix2cd& a, Eigen::Matrix2cd* inverse) {
  const std::complex<double> det = a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0);
  // Singular relative to the matrix's own scale: the error form is undefined there.
  if (!(std::abs(det) > 1e-14 * a.squaredNorm())) return false;
  (*inverse) << a(1, 1), -a(0, 1), -a(1, 0), a(0, 0);
  *inverse /= det;
  return true;
}
}  // namespace

double ModelError(const Eigen::Matrix2cd& nominal, const Eigen::Matrix2cd& model, ErrorForm form) {
  Eigen::Matrix2cd inverse;
  switch (form) {
    case ErrorForm::kOutputInverseMultiplicative:
      if (!Inverse2(model, &inverse)) return kInf;
      return SigmaMax2((nominal - model) * inverse);
    case ErrorForm::kInputMultiplicative:
      if (!Inverse2(nominal, &inverse)) return kInf;
      return SigmaMax2(inverse * (model - nominal));
    case ErrorForm::kAdditive:
      return SigmaMax2(model - nominal);
  }
  return kInf;
}

void AccumulateError(const std::vector<Eigen::Matrix2cd>& nominal,
                     const std::vector<Eigen::Matrix2cd>& model, ErrorForm form, int source,
                     ErrorEnvelope* envelope) {
  for (size_t i = 0; i < nominal.size(); ++i) {
    const double value = ModelError(nominal[i], model[i], form);
    // NaN never wins a comparison: map it to +inf so it cannot hide.
    const double v = std::isnan(value) ? kInf : value;
    if (envelope->worst_source[i] < 0 || v > envelope->e[i]) {
      envelope->e[i] = v;
      envelope->worst_source[i] = source;
    }
  }
}

Status CoverProblem::Validate() const {
  const size_t n = frequencies_rad_s.size();
  if (n < 2) return InvalidArgument("frequencies_rad_s", "at least 2 frequencies are needed");
  if (e.size() != n || sigma_g0.size() != n) {
    return InvalidArgument("e", "e, sigma_g0 and the frequencies must have the same length");
  }
  for (size_t i = 0; i < n; ++i) {
    if (!(frequencies_rad_s[i] > 0.0) || !std::isfinite(frequencies_rad_s[i]) ||
        (i > 0 && !(frequencies_rad_s[i] > frequencies_rad_s[i - 1]))) {
      return InvalidArgument("frequencies_rad_s[" + std::to_string(i) + "]",
                             "frequencies must be positive, finite and strictly increasing");
    }
    if (!std::isfinite(e[i]) || e[i] < 0.0) {
      return InvalidArgument("e[" + std::to_string(i) + "]",
                             "the worst-case error must be finite and >= 0 (a model or "
                             "experiment is singular at this frequency)");
    }
    if (!std::isfinite(sigma_g0[i]) || !(sigma_g0[i] > 0.0)) {
      return InvalidArgument("sigma_g0[" + std::to_string(i) + "]", "must be finite and > 0");
    }
  }
  return Status::Ok();
}

std::vector<double> BoundBasis(const CoverProblem& problem, double kp) {
  std::vector<double> x(problem.e.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const double w = problem.frequencies_rad_s[i];
    x[i] = w * std::hypot(w, kp) * problem.sigma_g0[i];
  }
  return x;
}

LinearFit SolveCoverLeastSquares(const std::vector<double>& x, const std::vector<double>& e) {
  const size_t n = x.size();
  const Moments m = ComputeMoments(x, e);
  const double e_mean = m.se / m.n;
  const double x_mean = m.sx / m.n;

  // Upper convex hull of the points (x_i, e_i), left to right (monotone chain). The active
  // line of h(c) = max_i (e_i - c x_i) for c >= 0 walks this hull from its highest vertex
  // towards the leftmost one; the breakpoints are the slopes of the hull edges.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return x[a] < x[b] || (x[a] == x[b] && e[a] > e[b]); });
  std::vector<int> hull;
  for (int idx : order) {
    if (!hull.empty() && x[hull.back()] == x[idx]) continue;  // same x, lower e: dominated
    while (hull.size() >= 2) {
      const int o = hull[hull.size() - 2];
      const int a = hull.back();
      const double cross = (x[a] - x[o]) * (e[idx] - e[o]) - (e[a] - e[o]) * (x[idx] - x[o]);
      if (cross >= 0.0) {
        hull.pop_back();
      } else {
        break;
      }
    }
    hull.push_back(idx);
  }
  size_t top = 0;
  for (size_t k = 1; k < hull.size(); ++k) {
    if (e[hull[k]] > e[hull[top]]) top = k;
  }

  double best_c = 0.0;
  double best_value = kInf;
  auto consider_piece = [&](double alpha, double beta, double lo, double hi) {
    // b(c) = max(m(c), alpha + beta c) with m(c) = e_mean - x_mean c: split where they cross.
    std::vector<double> cuts = {lo};
    const double slope_gap = x_mean + beta;
    if (slope_gap != 0.0) {
      const double cross = (e_mean - alpha) / slope_gap;
      if (cross > lo && cross < hi) cuts.push_back(cross);
    }
    cuts.push_back(hi);
    for (size_t k = 0; k + 1 < cuts.size(); ++k) {
      const double pl = cuts[k];
      const double pr = cuts[k + 1];
      const double probe = std::isfinite(pr) ? 0.5 * (pl + pr) : pl + 1.0 + std::abs(pl);
      const bool mean_wins = e_mean - x_mean * probe >= alpha + beta * probe;
      const auto [c, value] = mean_wins ? MinimiseQuadraticPiece(m, e_mean, -x_mean, pl, pr)
                                        : MinimiseQuadraticPiece(m, alpha, beta, pl, pr);
      if (value < best_value) {
        best_value = value;
        best_c = c;
      }
    }
  };
  double lo = 0.0;
  for (size_t k = top + 1; k-- > 0;) {
    const int j = hull[k];
    const double hi = k == 0 ? kInf : (e[j] - e[hull[k - 1]]) / (x[j] - x[hull[k - 1]]);
    if (hi > lo) {
      // Lower bound on b: max(e_j - x_j c, 0); it reaches 0 at c = e_j / x_j.
      const double zero_at = e[j] / x[j];
      if (zero_at > lo) consider_piece(e[j], -x[j], lo, std::min(hi, zero_at));
      if (zero_at < hi) consider_piece(0.0, 0.0, std::max(lo, zero_at), hi);
      lo = hi;
    }
  }
  // Recompute b from its definition at the chosen c, so feasibility holds to rounding.
  const double c = std::max(0.0, best_c);
  double h = 0.0;
  for (size_t i = 0; i < n; ++i) h = std::max(h, e[i] - c * x[i]);
  const double b = std::max(e_mean - x_mean * c, h);
  return Evaluate(x, e, b, c);
}

LinearFit SolvePlainLeastSquares(const std::vector<double>& x, const std::vector<double>& e) {
  const double n = static_cast<double>(x.size());
  const double x_mean = std::accumulate(x.begin(), x.end(), 0.0) / n;
  const double e_mean = std::accumulate(e.begin(), e.end(), 0.0) / n;
  double sxx = 0.0, sxe = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - x_mean) * (x[i] - x_mean);
    sxe += (x[i] - x_mean) * (e[i] - e_mean);
  }
  const double c = sxx > 0.0 ? sxe / sxx : 0.0;
  return Evaluate(x, e, e_mean - c * x_mean, c);
}

std::vector<double> LogKpGrid(double kp_min, double kp_max, int count) {
  if (count == 1) return {std::sqrt(kp_min * kp_max)};
  return MakeFrequencyGrid(kp_min, kp_max, count, GridSpacing::kLog);
}

namespace {
CoverFit FitGrid(const CoverProblem& problem, const std::vector<double>& kp_grid,
                 bool constrained) {
  CoverFit best;
  best.method = constrained ? "constrained_grid" : "paper_grid_eq10";
  best.grid_size = static_cast<int>(kp_grid.size());
  double best_objective = kInf;
  for (double kp : kp_grid) {
    const std::vector<double> x = BoundBasis(problem, kp);
    const LinearFit fit =
        constrained ? SolveCoverLeastSquares(x, problem.e) : SolvePlainLeastSquares(x, problem.e);
    if (fit.objective < best_objective) {
      best_objective = fit.objective;
      best.kp = kp;
      best.b_prime = fit.b;
      best.c1 = fit.c;
      best.objective = fit.objective;
      best.min_margin = fit.min_margin;
    }
  }
  if (!std::isfinite(best_objective)) {
    best.summary = "no kp value gave a finite objective";
    return best;
  }
  best.c2 = best.kp * best.c1;
  const std::vector<double> x = BoundBasis(problem, best.kp);
  best.d.resize(x.size());
  for (size_t i = 0; i < x.size(); ++i) best.d[i] = best.b_prime + best.c1 * x[i];
  best.success = true;
  best.summary =
      "best of " + std::to_string(kp_grid.size()) + " kp values" +
      (constrained ? " (exact constrained least squares per kp)"
                   : (best.min_margin < 0.0 ? " (eq. 10 least squares: d_i >= e_i is violated)"
                                            : " (eq. 10 least squares)"));
  return best;
}
}  // namespace

CoverFit FitPaperGrid(const CoverProblem& problem, const std::vector<double>& kp_grid) {
  return FitGrid(problem, kp_grid, false);
}

CoverFit FitConstrainedGrid(const CoverProblem& problem, const std::vector<double>& kp_grid) {
  return FitGrid(problem, kp_grid, true);
}

double WcTarget(double omega, double sigma_min_g0, double b_prime, double c1, double c2) {
  return b_prime / (omega * std::hypot(c1 * omega, c2) * sigma_min_g0) + 1.0;
}

}  // namespace rdesign::weighting
