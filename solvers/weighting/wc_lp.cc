// The baseline W_c shape fit users know from MATLAB's fitmagfrd / ucover and dkpy: one-sided
// log-Chebyshev magnitude fitting by linear programming with bisection, then a spectral
// factorisation.
//
// |W(jw)|^2 = A(u) / (u^I B(u)), u = w^2, with A of degree n and B of degree n - I. For a fixed
// gamma the conditions T_k B(u_k) <= A(u_k) <= gamma^2 T_k B(u_k) (T_k = u_k^I f_k^2, which
// also make A, B > 0 on the grid) are linear in the coefficients: an LP feasibility problem
// (GLPK's simplex), with B(u_c) = 1 as normalisation, u in units of the grid's centre u_c. The
// smallest feasible gamma is found by bisection on log gamma. Then W's zeros are the roots
// s = -sqrt(-u_r) (Re s < 0) of A(-s^2), one per root u_r of A, and its poles those of B.
// A >= 0 and B > 0 are imposed on the grid and at 3 points inside each of its intervals; where
// A or B still changes sign between them, no spectral factor exists and the order fails (the
// LP method's known weakness; the proof exposes what is left, zeros close to the axis).
#include <glpk.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>

#include "rdesign/weighting/wc.h"

namespace rdesign::weighting {
namespace {

// B(u) >= this, relative to the largest |u^i| of its row.
constexpr double kPositive = 1e-9;

// GLPK keeps global state; one LP at a time.
std::mutex& GlpkMutex() {
  static std::mutex mutex;
  return mutex;
}

class BoundLp {
 public:
  // `u_between`: points between the samples where A >= 0 and B > 0 are imposed too.
  BoundLp(const std::vector<double>& u, const std::vector<double>& t,
          const std::vector<double>& u_between, int degree_a, int degree_b)
      : u_(u), t_(t), na_(degree_a + 1), nb_(degree_b + 1), lp_(glp_create_prob()) {
    const int samples = static_cast<int>(u.size());
    const int between = static_cast<int>(u_between.size());
    const int rows = 3 * samples + 2 * between + 1;
    glp_add_rows(lp_, rows);
    glp_add_cols(lp_, na_ + nb_);
    for (int j = 1; j <= na_ + nb_; ++j) glp_set_col_bnds(lp_, j, GLP_FR, 0.0, 0.0);
    // A >= 0 and B > 0 at u = 0 and as u -> inf (their constant and leading coefficients): a
    // B without them has roots at u = 0, poles of W on the axis.
    for (int j : {1, na_}) glp_set_col_bnds(lp_, j, GLP_LO, 0.0, 0.0);
    for (int j : {na_ + 1, na_ + nb_}) glp_set_col_bnds(lp_, j, GLP_LO, kPositive, 0.0);
    int row = 1;
    for (int k = 0; k < samples; ++k, row += 3) {
      SetRow(row, u[k], 1.0, -t[k]);  // A - T B >= 0; row + 1: gamma^2 T B - A >= 0
      glp_set_row_bnds(lp_, row, GLP_LO, 0.0, 0.0);
      glp_set_row_bnds(lp_, row + 1, GLP_LO, 0.0, 0.0);
      // B > 0 strictly (relative to the row's scale): without it A = B = 0 at a sample meets
      // both bounds there, and A / B has a common root on the axis.
      SetRow(row + 2, u[k], 0.0, 1.0);
      glp_set_row_bnds(lp_, row + 2, GLP_LO, kPositive, 0.0);
    }
    for (int k = 0; k < between; ++k, row += 2) {
      SetRow(row, u_between[k], 1.0, 0.0);
      glp_set_row_bnds(lp_, row, GLP_LO, 0.0, 0.0);
      SetRow(row + 1, u_between[k], 0.0, 1.0);
      glp_set_row_bnds(lp_, row + 1, GLP_LO, kPositive, 0.0);
    }
    // B(1) = 1.
    std::vector<int> index(1);
    std::vector<double> value(1);
    for (int i = 0; i < nb_; ++i) {
      index.push_back(na_ + i + 1);
      value.push_back(1.0);
    }
    glp_set_mat_row(lp_, rows, nb_, index.data(), value.data());
    glp_set_row_bnds(lp_, rows, GLP_FX, 1.0, 1.0);
    glp_init_smcp(&parm_);
    parm_.msg_lev = GLP_MSG_OFF;
    parm_.presolve = GLP_OFF;
  }
  ~BoundLp() { glp_delete_prob(lp_); }
  BoundLp(const BoundLp&) = delete;
  BoundLp& operator=(const BoundLp&) = delete;

  // Feasible for gamma^2? (the solution is then in coefficients()).
  bool Feasible(double gamma2) {
    for (size_t k = 0; k < u_.size(); ++k) {
      SetRow(static_cast<int>(3 * k + 2), u_[k], -1.0, gamma2 * t_[k]);  // gamma^2 T B - A >= 0
    }
    if (!scaled_) {
      glp_scale_prob(lp_, GLP_SF_AUTO);
      glp_adv_basis(lp_, 0);
      scaled_ = true;
    }
    if (glp_simplex(lp_, &parm_) != 0) {
      glp_adv_basis(lp_, 0);  // a singular warm basis: start again from a fresh one
      if (glp_simplex(lp_, &parm_) != 0) return false;
    }
    if (glp_get_status(lp_) != GLP_OPT && glp_get_status(lp_) != GLP_FEAS) return false;
    return Satisfied(gamma2);
  }
  // The simplex works in scaled rows with relative tolerances; in the monomial basis over many
  // decades its "feasible" point can still break the bounds once A and B are evaluated (a
  // cancelling sum of large terms). Only a point that meets them to 1e-6 counts.
  bool Satisfied(double gamma2) const {
    const std::vector<double> c = Coefficients();
    for (size_t k = 0; k < u_.size(); ++k) {
      double a = 0.0, b = 0.0, power = 1.0;
      for (int i = 0; i < std::max(na_, nb_); ++i, power *= u_[k]) {
        if (i < na_) a += c[i] * power;
        if (i < nb_) b += c[na_ + i] * power;
      }
      if (!(b > 0.0) || a < t_[k] * b * (1.0 - 1e-6) || a > gamma2 * t_[k] * b * (1.0 + 1e-6)) {
        return false;
      }
    }
    return true;
  }
  std::vector<double> Coefficients() const {
    std::vector<double> c(static_cast<size_t>(na_ + nb_));
    for (int j = 0; j < na_ + nb_; ++j) c[j] = glp_get_col_prim(lp_, j + 1);
    return c;
  }

 private:
  // Row `row` = a_sign * A(u) + b_scale * B(u), scaled to a largest entry of 1.
  void SetRow(int row, double u, double a_sign, double b_scale) {
    std::vector<int> index(1);
    std::vector<double> value(1);
    double power = 1.0, largest = 0.0;
    std::vector<double> powers;
    for (int i = 0; i < std::max(na_, nb_); ++i, power *= u) powers.push_back(power);
    for (int i = 0; i < na_; ++i) largest = std::max(largest, std::abs(a_sign * powers[i]));
    for (int i = 0; i < nb_; ++i) largest = std::max(largest, std::abs(b_scale * powers[i]));
    // Rows of only A or only B keep the zero entries of the other out.
    for (int i = 0; i < na_; ++i) {
      index.push_back(i + 1);
      value.push_back(a_sign * powers[i] / largest);
    }
    for (int i = 0; i < nb_; ++i) {
      index.push_back(na_ + i + 1);
      value.push_back(b_scale * powers[i] / largest);
    }
    glp_set_mat_row(lp_, row, na_ + nb_, index.data(), value.data());
  }

  const std::vector<double>& u_;
  const std::vector<double>& t_;
  int na_, nb_;
  glp_prob* lp_;
  glp_smcp parm_;
  bool scaled_ = false;
};

// Stable spectral factor roots of a polynomial in u (ascending coefficients, u in units of
// u_c): s = -sqrt(-u_r) for each root u_r, in rad/s. A positive real root (a zero of |W| on the
// axis) must be double: its two copies become the conjugate pair +-j sqrt(u_r), just inside the
// left half plane. A single one means the polynomial changes sign between the grid points,
// where no spectral factor exists.
StatusOr<std::vector<std::complex<double>>> StableRoots(const std::vector<double>& ascending,
                                                        double u_c, const char* which) {
  std::vector<double> descending(ascending.rbegin(), ascending.rend());
  const Polynomial polynomial(descending);
  const Polynomial derivative = polynomial.Derivative();
  std::vector<std::complex<double>> out;
  std::vector<double> on_axis;
  for (std::complex<double> root : polynomial.Roots()) {
    if (root == 0.0) {
      return InternalError(std::string("the LP's ") + which + "(w^2) vanishes at w = 0");
    }
    // Newton steps: the companion eigenvalues of a polynomial whose roots span many decades are
    // accurate only relative to the largest root.
    for (int k = 0; k < 30; ++k) {
      const std::complex<double> d = derivative(root);
      if (d == 0.0) break;
      const std::complex<double> step = polynomial(root) / d;
      if (!std::isfinite(std::abs(step))) break;
      root -= step;
      if (std::abs(step) <= 1e-15 * std::abs(root)) break;
    }
    if (root.real() > 0.0 && std::abs(root.imag()) <= 1e-9 * std::abs(root)) {
      on_axis.push_back(root.real() * u_c);
      continue;
    }
    std::complex<double> s = std::sqrt(-root * u_c);
    if (s.real() > 0.0) s = -s;
    out.push_back(s);
  }
  std::sort(on_axis.begin(), on_axis.end());
  if (on_axis.size() % 2 == 1) {
    return InternalError(std::string("the LP's ") + which +
                         "(w^2) changes sign at w = " + std::to_string(std::sqrt(on_axis.back())) +
                         " rad/s, between the grid points: no spectral factor");
  }
  for (size_t k = 0; k < on_axis.size(); k += 2) {
    const double w = std::sqrt(0.5 * (on_axis[k] + on_axis[k + 1]));
    out.emplace_back(-1e-9 * w, w);
    out.emplace_back(-1e-9 * w, -w);
  }
  return out;
}

}  // namespace

StatusOr<RationalWeight> FitLogChebyshevLp(const std::vector<double>& frequencies,
                                           const std::vector<double>& target, int integrators,
                                           int order) {
  if (order < std::max(1, integrators) || frequencies.size() < 2 ||
      target.size() != frequencies.size()) {
    return InvalidArgument("order", "need order >= max(1, integrators) and matching samples");
  }
  const double u_c = frequencies.front() * frequencies.back();
  std::vector<double> u(frequencies.size()), t(frequencies.size());
  for (size_t k = 0; k < frequencies.size(); ++k) {
    const double wk = frequencies[k];
    u[k] = wk * wk / u_c;
    t[k] = std::pow(wk, 2 * integrators) * target[k] * target[k];
  }
  std::vector<double> between;  // 3 points inside each interval of the grid
  for (size_t k = 0; k + 1 < u.size(); ++k) {
    for (int j = 1; j <= 3; ++j) between.push_back(u[k] * std::pow(u[k + 1] / u[k], j / 4.0));
  }
  std::lock_guard<std::mutex> lock(GlpkMutex());
  glp_term_out(GLP_OFF);
  BoundLp lp(u, t, between, order, order - integrators);
  // Bracket: double log gamma^2 until feasible, then bisect to 0.001 dB.
  double lo = 0.0, hi = 0.25;
  std::vector<double> best;
  for (int k = 0; k < 24 && best.empty(); ++k, hi *= 2.0) {
    if (lp.Feasible(std::exp(hi))) best = lp.Coefficients();
    if (best.empty()) lo = hi;
  }
  if (best.empty()) {
    return InternalError("the LP found no feasible log-Chebyshev bound of order " +
                         std::to_string(order));
  }
  hi /= 2.0;  // the loop doubled once more after the feasible value
  while (hi - lo > 0.001 * std::log(10.0) / 10.0) {
    const double mid = 0.5 * (lo + hi);
    if (lp.Feasible(std::exp(mid))) {
      hi = mid;
      best = lp.Coefficients();
    } else {
      lo = mid;
    }
  }
  RationalWeight weight;
  weight.integrators = integrators;
  RDESIGN_ASSIGN_OR_RETURN(
      weight.zeros,
      StableRoots(std::vector<double>(best.begin(), best.begin() + order + 1), u_c, "A"));
  RDESIGN_ASSIGN_OR_RETURN(
      weight.poles,
      StableRoots(std::vector<double>(best.begin() + order + 1, best.end()), u_c, "B"));
  // The gain that makes the smallest ratio on the samples 1.
  double smallest = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < frequencies.size(); ++k) {
    smallest = std::min(smallest, weight.Magnitude(frequencies[k]) / target[k]);
  }
  if (!(smallest > 0.0) || !std::isfinite(smallest)) {
    return InternalError("the spectral factor of the order-" + std::to_string(order) +
                         " LP bound vanishes on the grid");
  }
  weight.gain = 1.0 / smallest;
  return weight;
}

}  // namespace rdesign::weighting
