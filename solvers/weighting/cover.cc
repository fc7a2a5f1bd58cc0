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

// Centred sums of the data (two passes), so each piece of the reduced objective is a
// closed-form quadratic whose coefficients do not cancel when x spans many decades.
struct Moments {
  double n = 0, x_mean = 0, e_mean = 0, sxx = 0, sxe = 0;
};

Moments ComputeMoments(const std::vector<double>& x, const std::vector<double>& e) {
  Moments m;
  m.n = static_cast<double>(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    m.x_mean += x[i];
    m.e_mean += e[i];
  }
  m.x_mean /= m.n;
  m.e_mean /= m.n;
  for (size_t i = 0; i < x.size(); ++i) {
    const double dx = x[i] - m.x_mean;
    m.sxx += dx * dx;
    m.sxe += dx * (e[i] - m.e_mean);
  }
  return m;
}

// A piece of the reduced objective: b = alpha + beta c on [lo, hi]. With centred data,
// sum_i ((alpha - e_i) + (beta + x_i) c)^2 = n (a0 + b0 c)^2 + Sxx c^2 - 2 Sxe c + See with
// a0 = alpha - mean(e), b0 = beta + mean(x); its derivative in c is 2 slope(c).
struct Piece {
  double a0, b0, lo, hi;
  double Slope(const Moments& m, double c) const {
    return m.n * b0 * (a0 + b0 * c) + (m.sxx * c - m.sxe);
  }
  // The unconstrained minimiser of the piece's quadratic (+-inf when it is linear).
  double Minimiser(const Moments& m) const {
    const double curvature = m.n * b0 * b0 + m.sxx;
    const double slope0 = m.n * a0 * b0 - m.sxe;
    if (curvature > 0.0) return -slope0 / curvature;
    return slope0 > 0.0 ? -kInf : kInf;
  }
};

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
    case ErrorForm::kInputInverseMultiplicative:
      return "input_inverse_multiplicative";
    case ErrorForm::kOutputInverseMultiplicative:
      return "output_inverse_multiplicative";
    case ErrorForm::kInputMultiplicative:
      return "input_multiplicative";
    case ErrorForm::kAdditive:
      return "additive";
  }
  return "unknown";
}

double SigmaMax2Squared(const Eigen::Matrix2cd& a) {
  // Eigenvalues of A A^H = [[p, r], [conj r, q]]: (p + q + sqrt((p - q)^2 + 4 |r|^2)) / 2, a
  // sum of squares under the root (no cancellation when the singular values are close).
  const double p = std::norm(a(0, 0)) + std::norm(a(0, 1));
  const double q = std::norm(a(1, 0)) + std::norm(a(1, 1));
  const std::complex<double> r = a(0, 0) * std::conj(a(1, 0)) + a(0, 1) * std::conj(a(1, 1));
  return 0.5 * (p + q + std::sqrt((p - q) * (p - q) + 4.0 * std::norm(r)));
}

double SigmaMax2(const Eigen::Matrix2cd& a) { return std::sqrt(SigmaMax2Squared(a)); }

double SigmaMin2(const Eigen::Matrix2cd& a) {
  const double smax = SigmaMax2(a);
  if (smax == 0.0) return 0.0;
  return std::abs(a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0)) / smax;
}

bool Inverse2(const Eigen::Matrix2cd& a, Eigen::Matrix2cd* inverse) {
  const std::complex<double> det = a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0);
  // Singular relative to the matrix's own scale: the error form is undefined there.
  if (!(std::abs(det) > 1e-14 * a.squaredNorm())) return false;
  (*inverse) << a(1, 1), -a(0, 1), -a(1, 0), a(0, 0);
  *inverse /= det;
  return true;
}

std::optional<Eigen::Matrix2cd> ErrorMatrix(const Eigen::Matrix2cd& nominal,
                                            const Eigen::Matrix2cd& model, ErrorForm form) {
  Eigen::Matrix2cd inverse;
  switch (form) {
    case ErrorForm::kInputInverseMultiplicative:
      if (!Inverse2(model, &inverse)) return std::nullopt;
      return Eigen::Matrix2cd(inverse * (nominal - model));
    case ErrorForm::kOutputInverseMultiplicative:
      if (!Inverse2(model, &inverse)) return std::nullopt;
      return Eigen::Matrix2cd((nominal - model) * inverse);
    case ErrorForm::kInputMultiplicative:
      if (!Inverse2(nominal, &inverse)) return std::nullopt;
      return Eigen::Matrix2cd(inverse * (model - nominal));
    case ErrorForm::kAdditive:
      return Eigen::Matrix2cd(model - nominal);
  }
  return std::nullopt;
}

double ModelError(const Eigen::Matrix2cd& nominal, const Eigen::Matrix2cd& model, ErrorForm form) {
  const std::optional<Eigen::Matrix2cd> x = ErrorMatrix(nominal, model, form);
  if (!x) return kInf;
  const double value = SigmaMax2(*x);
  // NaN never wins a comparison: map it to +inf so it cannot hide.
  return std::isnan(value) ? kInf : value;
}

void AccumulateError(const std::vector<Eigen::Matrix2cd>& nominal,
                     const std::vector<Eigen::Matrix2cd>& model, ErrorForm form, int source,
                     ErrorEnvelope* envelope) {
  for (size_t i = 0; i < nominal.size(); ++i) {
    const double v = ModelError(nominal[i], model[i], form);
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
    x[i] = w * std::sqrt(w * w + kp * kp) * problem.sigma_g0[i];
  }
  return x;
}

LinearFit SolveCoverLeastSquares(const std::vector<double>& x, const std::vector<double>& e) {
  const size_t n = x.size();
  const Moments m = ComputeMoments(x, e);

  // Upper convex hull of the points (x_i, e_i), left to right (monotone chain). The active
  // line of h(c) = max_i (e_i - c x_i) for c >= 0 walks this hull from its highest vertex
  // towards the leftmost one; the breakpoints are the slopes of the hull edges.
  struct Point {
    double x, e;
  };
  std::vector<Point> points(n);
  for (size_t i = 0; i < n; ++i) points[i] = {x[i], e[i]};
  auto before = [](const Point& a, const Point& b) { return a.x < b.x || (a.x == b.x && a.e > b.e); };
  // x_i(kp) is monotone in i, or made of a few monotone runs (w sigma_max(G0) is nearly flat
  // over a band where the plant acts like an inertia): sort run by run and merge, O(n) then.
  for (auto run = points.begin(); run != points.end();) {
    auto end = std::is_sorted_until(run, points.end(), before);
    auto down = std::is_sorted_until(run, points.end(), [&](const Point& a, const Point& b) {
      return before(b, a);
    });
    if (down - run > end - run) {
      std::reverse(run, down);
      end = down;
    }
    std::inplace_merge(points.begin(), run, end, before);
    run = end;
  }
  std::vector<Point> hull;
  for (const Point& point : points) {
    if (!hull.empty() && hull.back().x == point.x) continue;  // same x, lower e: dominated
    while (hull.size() >= 2) {
      const Point& o = hull[hull.size() - 2];
      const Point& a = hull.back();
      const double cross = (a.x - o.x) * (point.e - o.e) - (a.e - o.e) * (point.x - o.x);
      if (cross >= 0.0) {
        hull.pop_back();
      } else {
        break;
      }
    }
    hull.push_back(point);
  }
  size_t top = 0;
  for (size_t k = 1; k < hull.size(); ++k) {
    if (hull[k].e > hull[top].e) top = k;
  }

  // The reduced objective V(c) (b at its best for each c) is convex, so its minimiser is the
  // first point, walking the pieces in increasing c, where the slope turns nonnegative. The
  // test uses slopes, not values: values of nearly exact fits are below the rounding of the
  // quadratics' constant terms, slopes are not.
  double best_c = 0.0;
  bool found = false;
  auto walk = [&](double alpha, double beta, double lo, double hi) {
    // b(c) = max(mean(e) - mean(x) c, alpha + beta c): split where the two lines cross.
    double cuts[3] = {lo, hi, hi};
    int count = 2;
    const double slope_gap = m.x_mean + beta;
    if (slope_gap != 0.0) {
      const double cross = (m.e_mean - alpha) / slope_gap;
      if (cross > lo && cross < hi) {
        cuts[1] = cross;
        count = 3;
      }
    }
    for (int k = 0; k + 1 < count && !found; ++k) {
      const double pl = cuts[k], pr = cuts[k + 1];
      const double probe = std::isfinite(pr) ? 0.5 * (pl + pr) : pl + 1.0 + std::abs(pl);
      const bool mean_wins = m.e_mean - m.x_mean * probe >= alpha + beta * probe;
      const Piece piece = mean_wins ? Piece{0.0, 0.0, pl, pr}
                                    : Piece{alpha - m.e_mean, beta + m.x_mean, pl, pr};
      if (piece.Slope(m, pl) >= 0.0) {
        best_c = pl;
        found = true;
      } else if (!std::isfinite(pr) || piece.Slope(m, pr) > 0.0) {
        best_c = std::clamp(piece.Minimiser(m), pl, pr);
        if (!std::isfinite(best_c)) best_c = pl;
        found = true;
      }
    }
  };
  double lo = 0.0;
  for (size_t k = top + 1; k-- > 0 && !found;) {
    const Point& j = hull[k];
    const double hi = k == 0 ? kInf : (j.e - hull[k - 1].e) / (j.x - hull[k - 1].x);
    if (hi > lo) {
      // Lower bound on b: max(e_j - x_j c, 0); it reaches 0 at c = e_j / x_j.
      const double zero_at = j.e / j.x;
      if (zero_at > lo) walk(j.e, -j.x, lo, std::min(hi, zero_at));
      if (zero_at < hi && !found) walk(0.0, 0.0, std::max(lo, zero_at), hi);
      lo = hi;
    }
  }
  // Recompute b from its definition at the chosen c, so feasibility holds to rounding.
  const double c = std::max(0.0, best_c);
  double h = 0.0;
  for (size_t i = 0; i < n; ++i) h = std::max(h, e[i] - c * x[i]);
  const double b = std::max(m.e_mean - m.x_mean * c, h);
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
