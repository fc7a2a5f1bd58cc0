#include "rdesign/placement/sliding_mode.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace rdesign::placement {
namespace {

std::string Num(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}

ConditionReport Condition(std::string name, std::string statement) {
  ConditionReport report;
  report.name = std::move(name);
  report.statement = std::move(statement);
  return report;
}

bool Close(Complex a, Complex b, double tolerance) {
  return std::abs(a - b) <= tolerance * std::max({std::abs(a), std::abs(b), 1e-300});
}

}  // namespace

std::vector<Complex> PoleSet::All() const {
  std::vector<Complex> all;
  for (int n = 0; n < pairs(); ++n) {
    all.push_back(first[n]);
    all.push_back(second[n]);
  }
  all.push_back(real);
  return all;
}

Complex PoleSet::Evaluate(Complex s) const {
  Complex value = s - real;
  for (int n = 0; n < pairs(); ++n) value *= (s - first[n]) * (s - second[n]);
  return value;
}

Status PoleSet::Validate(double tolerance) const {
  if (first.size() != second.size() || first.empty()) {
    return InvalidArgument("poles", "needs r+1 pairs and one real pole");
  }
  if (!std::isfinite(real)) return InvalidArgument("poles", "the single pole must be real");
  for (int n = 0; n < pairs(); ++n) {
    const Complex a = first[n], b = second[n];
    if (!(std::isfinite(a.real()) && std::isfinite(a.imag()) && std::isfinite(b.real()) &&
          std::isfinite(b.imag()))) {
      return InvalidArgument("poles", "pole pair " + std::to_string(n) + " is not finite");
    }
    const bool both_real = a.imag() == 0.0 && b.imag() == 0.0;
    if (!both_real && !Close(a, std::conj(b), tolerance)) {
      return InvalidArgument(
          "poles", "pair " + std::to_string(n) + " is neither complex-conjugate nor two reals");
    }
  }
  const std::vector<Complex> all = All();
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t j = i + 1; j < all.size(); ++j) {
      if (Close(all[i], all[j], tolerance)) {
        return InvalidArgument("poles", "repeated pole " + Num(all[i].real()) + "+" +
                                            Num(all[i].imag()) +
                                            "j (Theorem 1 needs distinct poles)");
      }
    }
  }
  return Status::Ok();
}

StatusOr<PoleSet> PoleSet::FromList(const std::vector<Complex>& poles) {
  if (poles.size() < 3 || poles.size() % 2 == 0) {
    return InvalidArgument(
        "poles", "needs 2r+3 poles (an odd number >= 3), got " + std::to_string(poles.size()));
  }
  std::vector<Complex> reals, upper;
  std::vector<bool> used(poles.size(), false);
  for (size_t i = 0; i < poles.size(); ++i) {
    if (poles[i].imag() == 0.0) {
      reals.push_back(poles[i]);
      used[i] = true;
    }
  }
  PoleSet set;
  for (size_t i = 0; i < poles.size(); ++i) {
    if (used[i]) continue;
    used[i] = true;
    bool found = false;
    for (size_t j = i + 1; j < poles.size(); ++j) {
      if (!used[j] && Close(poles[j], std::conj(poles[i]), 1e-9)) {
        used[j] = true;
        found = true;
        // Make the pair exactly conjugate.
        const Complex upper_pole(poles[i].real(), std::abs(poles[i].imag()));
        set.first.push_back(upper_pole);
        set.second.push_back(std::conj(upper_pole));
        break;
      }
    }
    if (!found) {
      return InvalidArgument("poles[" + std::to_string(i) + "]",
                             "complex pole without its conjugate");
    }
  }
  std::sort(reals.begin(), reals.end(), [](Complex a, Complex b) { return a.real() < b.real(); });
  // reals count is odd (total odd, complex even); the largest (slowest) is left as `real`.
  for (size_t i = 0; i + 1 < reals.size(); i += 2) {
    set.first.push_back(reals[i]);
    set.second.push_back(reals[i + 1]);
  }
  set.real = reals.back().real();
  RDESIGN_RETURN_IF_ERROR(set.Validate());
  return set;
}

Eigen::VectorXd SwitchingCoefficients::AsVector() const {
  const int r = static_cast<int>(p.size());
  Eigen::VectorXd v(2 * r + 3);
  v[0] = k;
  v[1] = p0;
  v[2] = pb0;
  for (int j = 0; j < r; ++j) {
    v[3 + j] = p[j];
    v[3 + r + j] = pb[j];
  }
  return v;
}

SwitchingCoefficients SwitchingCoefficients::FromVector(const Eigen::VectorXd& v) {
  const int r = static_cast<int>((v.size() - 3) / 2);
  SwitchingCoefficients c;
  c.k = v[0];
  c.p0 = v[1];
  c.pb0 = v[2];
  for (int j = 0; j < r; ++j) {
    c.p.push_back(v[3 + j]);
    c.pb.push_back(v[3 + r + j]);
  }
  return c;
}

double ModalProduct(const arm::ModalData& modal, double u) {
  double value = 1.0;
  for (double a : modal.A) value *= u + a;
  return value;
}

double ModalProductExcept(const arm::ModalData& modal, int j, double u) {
  double value = 1.0;
  for (int n = 0; n < modal.modes(); ++n) {
    if (n != j) value *= u + modal.A[n];
  }
  return value;
}

Status CheckTheorem1Preconditions(const arm::ModalData& modal, double tolerance) {
  const int r = modal.modes();
  if (r < 1) return InvalidArgument("modal.A", "needs at least one mode");
  if (std::abs(1.0 - modal.beta) <= tolerance) {
    return InvalidArgument("modal",
                           "beta = sum_j B_j phi_je h / (A_j l) = 1: Theorem 1 has no "
                           "solution (k = Lambda(0) / (A0 (1 - beta)))");
  }
  for (int j = 0; j < r; ++j) {
    const std::string at = "modal.A[" + std::to_string(j) + "]";
    if (std::abs(modal.A[j] - modal.h) <= tolerance * modal.h) {
      return InvalidArgument(at,
                             "A_j0 = h = 2g/(pi l): +-j sqrt(h) is a fixed root of G0, no "
                             "pole placement possible (remark 1)");
    }
    if (modal.B[j] == 0.0) {
      return InvalidArgument("modal.B[" + std::to_string(j) + "]",
                             "B_j0 = 0: mode " + std::to_string(j + 1) + " is uncontrollable");
    }
    for (int n = 0; n < j; ++n) {
      if (std::abs(modal.A[j] - modal.A[n]) <= tolerance * modal.A[j]) {
        return InvalidArgument(at, "repeated A_j0 (modes " + std::to_string(n + 1) + " and " +
                                       std::to_string(j + 1) + "): the modes are not separable");
      }
    }
  }
  return Status::Ok();
}

StatusOr<SwitchingCoefficients> ExplicitCoefficients(const arm::ModalData& modal,
                                                     const PoleSet& poles) {
  RDESIGN_RETURN_IF_ERROR(CheckTheorem1Preconditions(modal));
  RDESIGN_RETURN_IF_ERROR(poles.Validate());
  const int r = modal.modes();
  if (poles.pairs() != r + 1) {
    return InvalidArgument(
        "poles", "needs " + std::to_string(2 * r + 3) + " poles for r = " + std::to_string(r));
  }
  const double h = modal.h, l = modal.length, sqrt_h = std::sqrt(h);
  double A0 = 1.0;
  for (double a : modal.A) A0 *= a;
  SwitchingCoefficients c;
  const Complex lambda0 = poles.Evaluate(0.0);
  c.k = lambda0.real() / (A0 * (1.0 - modal.beta));
  const Complex Lh = poles.Evaluate(Complex(0.0, sqrt_h));
  const double f_h = ModalProduct(modal, -h);
  c.p0 = c.k / h - Lh.real() / (h * f_h);
  c.pb0 = h + Lh.imag() / (sqrt_h * f_h);
  for (int j = 0; j < r; ++j) {
    const double a = modal.A[j], alpha = a - h, sqrt_a = std::sqrt(a);
    const Complex Lj = poles.Evaluate(Complex(0.0, sqrt_a));
    const double g = ModalProductExcept(modal, j, -a);
    c.p.push_back(c.k * modal.phi_e[j] / (a * l) - Lj.real() / (a * modal.B[j] * alpha * g));
    c.pb.push_back(Lj.imag() / (sqrt_a * modal.B[j] * alpha * g));
  }
  return c;
}

namespace {

// G0(z) = base(z) + sum_i c_i basis_i(z), with c = [k, p0, pb0, p, pb].
Complex BasisTerm(const arm::ModalData& modal, int index, Complex z) {
  const int r = modal.modes();
  const double h = modal.h, l = modal.length;
  const Complex u = z * z;
  auto f = [&](Complex v) {
    Complex value = 1.0;
    for (double a : modal.A) value *= v + a;
    return value;
  };
  auto g = [&](int j, Complex v) {
    Complex value = 1.0;
    for (int n = 0; n < r; ++n) {
      if (n != j) value *= v + modal.A[n];
    }
    return value;
  };
  if (index < 0) return u * z * f(u);  // the coefficient-free part lambda^3 f(lambda^2)
  if (index == 0) {
    Complex value = f(u);
    for (int j = 0; j < r; ++j) value -= modal.B[j] * modal.phi_e[j] / l * (u + h) * g(j, u);
    return value;
  }
  if (index == 1) return u * f(u);
  if (index == 2) return z * f(u);
  if (index < 3 + r) {
    const int j = index - 3;
    return -modal.B[j] * u * (u + h) * g(j, u);
  }
  const int j = index - 3 - r;
  return -modal.B[j] * z * (u + h) * g(j, u);
}

}  // namespace

StatusOr<SwitchingCoefficients> GenericCoefficients(const arm::ModalData& modal,
                                                    const PoleSet& poles) {
  RDESIGN_RETURN_IF_ERROR(CheckTheorem1Preconditions(modal));
  RDESIGN_RETURN_IF_ERROR(poles.Validate());
  const int r = modal.modes();
  if (poles.pairs() != r + 1) return InvalidArgument("poles", "needs 2r+3 poles");
  const int n = 2 * r + 3;
  std::vector<Complex> points = {Complex(0.0, 0.0), Complex(0.0, std::sqrt(modal.h))};
  for (double a : modal.A) points.emplace_back(0.0, std::sqrt(a));
  Eigen::MatrixXd system(n, n);
  Eigen::VectorXd rhs(n);
  int row = 0;
  for (size_t p = 0; p < points.size(); ++p) {
    const Complex z = points[p];
    const Complex target = poles.Evaluate(z) - BasisTerm(modal, -1, z);
    Eigen::VectorXcd coefficients(n);
    for (int i = 0; i < n; ++i) coefficients[i] = BasisTerm(modal, i, z);
    // Row scaling keeps the equations at different frequencies comparable.
    const double scale = 1.0 / std::max(coefficients.cwiseAbs().maxCoeff(), 1e-300);
    system.row(row) = coefficients.real().transpose() * scale;
    rhs[row++] = target.real() * scale;
    if (p > 0) {
      system.row(row) = coefficients.imag().transpose() * scale;
      rhs[row++] = target.imag() * scale;
    }
  }
  // Column scaling: the unknowns differ by orders of magnitude.
  const Eigen::VectorXd column_scale = system.colwise().norm().cwiseInverse();
  const Eigen::MatrixXd scaled = system * column_scale.asDiagonal();
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(scaled);
  if (!lu.isInvertible()) return InternalError("Theorem 1 interpolation system is singular");
  const Eigen::VectorXd solution = column_scale.asDiagonal() * lu.solve(rhs);
  return SwitchingCoefficients::FromVector(solution);
}

Eigen::MatrixXd SlidingStateMatrix(const Eigen::VectorXd& b, const Eigen::MatrixXd& a,
                                   const Eigen::VectorXd& phi_e, double h, double length,
                                   const SwitchingCoefficients& c) {
  const int r = static_cast<int>(b.size());
  const int n = 2 * r + 3;
  // Indices: theta 0, theta' 1, q_j 2+j, q_j' 2+r+j, v2 2+2r.
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n, n);
  const int v2 = 2 + 2 * r;
  m(0, 1) = 1.0;
  Eigen::RowVectorXd theta_dd = Eigen::RowVectorXd::Zero(n);
  theta_dd[0] = -c.pb0;
  theta_dd[1] = -c.p0;
  for (int j = 0; j < r; ++j) {
    theta_dd[2 + j] = -c.pb[j];
    theta_dd[2 + r + j] = -c.p[j];
  }
  theta_dd[v2] = -c.k;
  m.row(1) = theta_dd;
  for (int j = 0; j < r; ++j) {
    m(2 + j, 2 + r + j) = 1.0;
    Eigen::RowVectorXd q_dd = -b[j] * theta_dd;
    q_dd[0] -= b[j] * h;
    for (int k = 0; k < r; ++k) q_dd[2 + k] -= a(j, k);
    m.row(2 + r + j) = q_dd;
  }
  m(v2, 0) = 1.0;
  for (int j = 0; j < r; ++j) m(v2, 2 + j) = phi_e[j] / length;
  return m;
}

Eigen::MatrixXd SlidingStateMatrix(const arm::ModalData& modal, const SwitchingCoefficients& c) {
  const int r = modal.modes();
  const Eigen::VectorXd a = Eigen::Map<const Eigen::VectorXd>(modal.A.data(), r);
  return SlidingStateMatrix(Eigen::Map<const Eigen::VectorXd>(modal.B.data(), r),
                            Eigen::MatrixXd(a.asDiagonal()),
                            Eigen::Map<const Eigen::VectorXd>(modal.phi_e.data(), r), modal.h,
                            modal.length, c);
}

Eigen::MatrixXd SlidingStateMatrix(const arm::NominalShapeModel& model, const arm::ModalData& nominal,
                                   const SwitchingCoefficients& c) {
  return SlidingStateMatrix(model.b(), model.a(), model.phi_e, nominal.h, nominal.length, c);
}

Complex CharacteristicPolynomial(const arm::ModalData& modal, const SwitchingCoefficients& c,
                                 Complex lambda) {
  const int r = modal.modes();
  const Complex u = lambda * lambda;
  Complex f = 1.0;
  for (double a : modal.A) f *= u + a;
  Complex value = (u + c.p0 * lambda + c.pb0) * lambda * f + c.k * f;
  for (int j = 0; j < r; ++j) {
    Complex g = 1.0;
    for (int n = 0; n < r; ++n) {
      if (n != j) g *= u + modal.A[n];
    }
    value -= modal.B[j] * (c.p[j] * u + c.pb[j] * lambda + c.k * modal.phi_e[j] / modal.length) *
             (u + modal.h) * g;
  }
  return value;
}

namespace {

// Diagonal similarity D^-1 M D with powers of two (LAPACK's xGEBAL scaling step, Parlett &
// Reinsch): the sliding matrix mixes entries from 1 to k ~ 1e5, and unbalanced its computed
// eigenvalues lose digits. Exact in floating point (powers of two), so the spectrum is unchanged.
// Returns the balanced matrix; `scaling` (if given) receives D, m_balanced = D^-1 m D.
Eigen::MatrixXd Balanced(Eigen::MatrixXd m, Eigen::VectorXd* scaling = nullptr) {
  const int n = static_cast<int>(m.rows());
  constexpr double kRadix = 2.0;
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  bool converged = false;
  for (int sweep = 0; sweep < 100 && !converged; ++sweep) {
    converged = true;
    for (int i = 0; i < n; ++i) {
      double column = 0.0, row = 0.0;
      for (int j = 0; j < n; ++j) {
        if (j == i) continue;
        column += std::abs(m(j, i));
        row += std::abs(m(i, j));
      }
      if (column == 0.0 || row == 0.0) continue;
      double g = row / kRadix, f = 1.0;
      const double total = column + row;
      while (column < g) {
        f *= kRadix;
        column *= kRadix * kRadix;
      }
      g = row * kRadix;
      while (column > g) {
        f /= kRadix;
        column /= kRadix * kRadix;
      }
      if ((column + row) / f < 0.95 * total) {
        converged = false;
        m.row(i) /= f;
        m.col(i) *= f;
        d[i] *= f;
      }
    }
  }
  if (scaling != nullptr) *scaling = d;
  return m;
}

// Eigenvectors of `matrix` in its own coordinates (computed on the balanced matrix); empty on
// failure.
Eigen::MatrixXcd Eigenvectors(const Eigen::MatrixXd& matrix) {
  Eigen::VectorXd d;
  const Eigen::MatrixXd balanced = Balanced(matrix, &d);
  Eigen::EigenSolver<Eigen::MatrixXd> solver(balanced, true);
  if (solver.info() != Eigen::Success) return Eigen::MatrixXcd();
  return d.asDiagonal() * solver.eigenvectors();
}

// kappa_2 of V after scaling its columns to unit norm.
double ConditionOfUnitColumns(Eigen::MatrixXcd v) {
  for (int j = 0; j < v.cols(); ++j) {
    const double norm = v.col(j).norm();
    if (!(norm > 0.0)) return std::numeric_limits<double>::infinity();
    v.col(j) /= norm;
  }
  Eigen::JacobiSVD<Eigen::MatrixXcd> svd(v);
  const Eigen::VectorXd s = svd.singularValues();
  const double smallest = s[s.size() - 1];
  return smallest > 0.0 ? s[0] / smallest : std::numeric_limits<double>::infinity();
}

}  // namespace

std::vector<Complex> Eigenvalues(const Eigen::MatrixXd& matrix) {
  Eigen::EigenSolver<Eigen::MatrixXd> solver(Balanced(matrix), false);
  std::vector<Complex> values;
  if (solver.info() != Eigen::Success) {
    values.assign(matrix.rows(), Complex(std::numeric_limits<double>::quiet_NaN(), 0.0));
    return values;
  }
  for (int i = 0; i < solver.eigenvalues().size(); ++i) values.push_back(solver.eigenvalues()[i]);
  return values;
}

double EigenvectorConditionNumber(const Eigen::MatrixXd& matrix) {
  const Eigen::MatrixXcd v = Eigenvectors(matrix);
  if (v.size() == 0 || !v.allFinite()) return std::numeric_limits<double>::infinity();
  return ConditionOfUnitColumns(v);
}

double SlidingEigenvectorCondition(const arm::ModalData& modal, const SwitchingCoefficients& c) {
  Eigen::MatrixXcd v = Eigenvectors(SlidingStateMatrix(modal, c));
  if (v.size() == 0 || !v.allFinite()) return std::numeric_limits<double>::infinity();
  const int r = modal.modes();
  // Row equilibration D^-1 V with one factor for q_j and q_j' (rows 2 + j, 2 + r + j): the
  // perturbation dA_j sits at (q_j', q_j), so D^-1 dA D keeps the norm sup |dA_j|. Any such D
  // gives a valid Bauer-Fike constant; equilibrated rows give a small one (van der Sluis).
  double best = ConditionOfUnitColumns(v);
  for (int sweep = 0; sweep < 8; ++sweep) {
    Eigen::VectorXd row_norm(v.rows());
    for (int i = 0; i < v.rows(); ++i) row_norm[i] = v.row(i).norm();
    for (int j = 0; j < r; ++j) {
      const double tied = std::sqrt(row_norm[2 + j] * row_norm[2 + r + j]);
      row_norm[2 + j] = row_norm[2 + r + j] = tied;
    }
    for (int i = 0; i < v.rows(); ++i) {
      if (row_norm[i] > 0.0) v.row(i) /= row_norm[i];
    }
    for (int j = 0; j < v.cols(); ++j) v.col(j) /= v.col(j).norm();
    best = std::min(best, ConditionOfUnitColumns(v));
  }
  return best;
}

double SpectralAbscissa(const Eigen::MatrixXd& matrix) {
  double worst = -std::numeric_limits<double>::infinity();
  for (const Complex& e : Eigenvalues(matrix)) {
    if (std::isnan(e.real())) return std::numeric_limits<double>::quiet_NaN();
    worst = std::max(worst, e.real());
  }
  return worst;
}

double WorstRelativePoleError(const std::vector<Complex>& wanted,
                              const std::vector<Complex>& achieved) {
  if (wanted.size() != achieved.size()) return std::numeric_limits<double>::infinity();
  // Greedy one-to-one matching by increasing distance.
  struct Candidate {
    double distance;
    size_t i, j;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < wanted.size(); ++i) {
    for (size_t j = 0; j < achieved.size(); ++j) {
      candidates.push_back({std::abs(wanted[i] - achieved[j]), i, j});
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  std::vector<bool> used_i(wanted.size(), false), used_j(achieved.size(), false);
  double worst = 0.0;
  for (const Candidate& c : candidates) {
    if (used_i[c.i] || used_j[c.j]) continue;
    used_i[c.i] = used_j[c.j] = true;
    if (std::isnan(c.distance)) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, c.distance / std::max(std::abs(wanted[c.i]), 1e-300));
  }
  return worst;
}

UncertaintyMeasure MeasureOf(const arm::ModalRange& range) {
  UncertaintyMeasure m;
  m.sup_abs_dA = range.sup_abs_dA;
  m.max_rel_dB = range.max_rel_dB;
  m.max_rel_d_phiB_over_A = range.max_rel_d_phiB_over_A;
  m.order_preserved = range.order_preserved;
  return m;
}

std::vector<InterlacingPoint> InterlacingPoints(const arm::ModalData& nominal) {
  const int r = nominal.modes();
  int J = 0;
  for (double a : nominal.A) J += a < nominal.h ? 1 : 0;
  std::vector<InterlacingPoint> points;
  InterlacingPoint ph;
  ph.omega = std::sqrt(nominal.h);
  ph.sign = (J % 2 == 0) ? 1.0 : -1.0;  // (-1)^J
  ph.label = "h";
  points.push_back(ph);
  for (int j = 0; j < r; ++j) {
    InterlacingPoint p;
    p.omega = std::sqrt(nominal.A[j]);
    const double alpha = nominal.A[j] - nominal.h;
    p.sign = (((j + 1) % 2 == 0) ? 1.0 : -1.0) * (alpha > 0.0 ? 1.0 : -1.0);  // (-1)^j sgn(alpha)
    p.label = "A" + std::to_string(j + 1);
    p.mode = j;
    points.push_back(p);
  }
  std::sort(points.begin(), points.end(),
            [](const InterlacingPoint& a, const InterlacingPoint& b) { return a.omega < b.omega; });
  return points;
}

Theorem2Report EvaluateTheorem2(const arm::ModalData& nominal, const PoleSet& poles,
                                const UncertaintyMeasure& uncertainty) {
  Theorem2Report report;
  const int r = nominal.modes();
  for (double a : nominal.A) report.J += a < nominal.h ? 1 : 0;

  // i) (-1)^j alpha_j0 Re L_j > 0 and (-1)^j alpha_j0 Im L_j > 0. Value: the smallest of the
  // normalised quantities sign Re L / |L|, sign Im L / |L| (sine of the angular distance of
  // sign L_j from the quadrant's edges).
  const std::vector<InterlacingPoint> points = InterlacingPoints(nominal);
  ConditionReport ci =
      Condition("i", "(-1)^j alpha_j0 Re L_j > 0 and (-1)^j alpha_j0 Im L_j > 0, j = 1..r");
  ConditionReport cii = Condition("ii", "(-1)^J Re L_h > 0 and (-1)^J Im L_h > 0");
  ci.value = std::numeric_limits<double>::infinity();
  std::ostringstream detail_i;
  for (const InterlacingPoint& p : points) {
    const Complex L = poles.Evaluate(Complex(0.0, p.omega));
    const double magnitude = std::abs(L);
    const double re = p.sign * L.real() / magnitude, im = p.sign * L.imag() / magnitude;
    const double worst = std::min(re, im);
    if (p.mode < 0) {
      cii.value = worst;
      cii.detail = "normalised (Re, Im) = (" + Num(re) + ", " + Num(im) + ")";
    } else {
      ci.value = std::min(ci.value, worst);
      detail_i << p.label << ": (" << Num(re) << ", " << Num(im) << ") ";
    }
  }
  ci.detail = detail_i.str();
  ci.holds = ci.value > 0.0;
  cii.holds = cii.value > 0.0;

  // iii) every pole in Re < -sigma, lambda_{r+1} real.
  double sigma = std::numeric_limits<double>::infinity();
  for (const Complex& pole : poles.All()) sigma = std::min(sigma, -pole.real());
  report.sigma = sigma;
  ConditionReport ciii =
      Condition("iii", "all poles in Re < -sigma (sigma > 0), lambda_{r+1} real");
  ciii.value = sigma;
  ciii.holds = sigma > 0.0;
  ciii.detail = "sigma = -max Re(pole) = " + Num(sigma);

  // iv) beta in (0, 1).
  ConditionReport civ = Condition("iv", "beta in (0, 1)");
  civ.value = nominal.beta;
  civ.holds = nominal.beta > 0.0 && nominal.beta < 1.0;
  civ.detail = "beta = " + Num(nominal.beta);

  // v) The paper's Lemma 3 (an eigenvalue moves by less than ||dA|| when ||dA|| < sigma) holds
  // for normal matrices only; the proof applies it to the sliding matrix with the A_j perturbed
  // (the Phi_1, Psi_1 step). Bauer-Fike: kappa(V) ||dA|| < sigma is what keeps those roots left.
  report.mu = uncertainty.max_rel_dB;
  const auto coefficients = ExplicitCoefficients(nominal, poles);
  report.kappa_V = coefficients.ok() ? SlidingEigenvectorCondition(nominal, *coefficients)
                                     : std::numeric_limits<double>::infinity();
  const double bound = report.kappa_V * uncertainty.sup_abs_dA;
  report.v_as_printed_holds = uncertainty.sup_abs_dA < sigma;
  ConditionReport cv =
      Condition("v", "kappa(V) sup |dA_j| < sigma (Bauer-Fike; the paper's Lemma 3 drops kappa) "
                     "and |dB_j| <= mu |B_j0|");
  cv.value = sigma - bound;
  cv.holds = bound < sigma;
  cv.detail = "kappa(V) = " + Num(report.kappa_V) + ", sup|dA| = " + Num(uncertainty.sup_abs_dA) +
              ", kappa sup|dA| = " + Num(bound) + ", sigma = " + Num(sigma) +
              "; as printed (sup|dA| < sigma, not a bound for this non-normal matrix): " +
              (report.v_as_printed_holds ? "holds" : "fails") +
              "; mu = max|dB_j|/|B_j0| = " + Num(report.mu);

  // vi) |phi B / A - (phi B / A)_0| <= eta |phi_j0 B_j0| / A_j0 with 0 <= mu < min(1, eta),
  // 0 < eta < (1 - beta) / beta. eta is chosen as small as the data allow.
  const double eta_needed = uncertainty.max_rel_d_phiB_over_A;
  report.eta = std::max(eta_needed, report.mu * (1.0 + 1e-9) + 1e-12);
  const double eta_limit = nominal.beta > 0.0 ? (1.0 - nominal.beta) / nominal.beta
                                              : std::numeric_limits<double>::infinity();
  ConditionReport cvi = Condition("vi",
                                  "|phi_je B_j/A_j - phi_j0 B_j0/A_j0| <= eta |phi_j0 B_j0|/A_j0, "
                                  "0 <= mu < min(1, eta), 0 < eta < (1 - beta)/beta");
  cvi.value = eta_limit - report.eta;
  cvi.holds =
      report.mu < 1.0 && report.mu < report.eta && report.eta > 0.0 && report.eta < eta_limit;
  cvi.detail = "eta = " + Num(report.eta) + " (measured " + Num(eta_needed) +
               "), (1 - beta)/beta = " + Num(eta_limit);

  // (2.5) B_j phi_je >= 0 for every mode (the proof's sign fact).
  ConditionReport c25 = Condition("2.5", "B_j0 phi_j0 >= 0 for every mode (assumed by the paper)");
  c25.value = std::numeric_limits<double>::infinity();
  std::ostringstream detail_25;
  for (int j = 0; j < r; ++j) {
    const double product = nominal.B[j] * nominal.phi_e[j];
    c25.value = std::min(c25.value, product);
    if (product < 0.0) detail_25 << "mode " << j + 1 << ": B phi_e = " << Num(product) << " ";
  }
  c25.holds = c25.value >= 0.0;
  c25.detail = c25.holds ? "all modes" : detail_25.str();

  // (4.4) the uncertainty keeps A ascending and every A_j on the same side of h.
  ConditionReport c44 = Condition("4.4", "A_j stays ascending and on the same side of h (same J)");
  c44.value = uncertainty.order_preserved ? 1.0 : 0.0;
  c44.holds = uncertainty.order_preserved;

  report.conditions = {ci, cii, ciii, civ, cv, cvi, c25, c44};
  report.holds = true;
  for (const ConditionReport& c : report.conditions) {
    if (!c.holds && report.holds) {
      report.holds = false;
      report.first_failure = c.name;
    }
  }
  report.certifies = report.holds;
  report.certificate =
      report.holds
          ? "Theorem 2 with condition v from Bauer-Fike (kappa(V) sup|dA_j| < sigma) in place "
            "of Lemma 3: robust stability over the measured uncertainty"
          : "none: Theorem 2 fails at " + report.first_failure +
                "; the design rests on the verification (Monte Carlo over the uncertainty with "
                "exact modes, the stable payload range scan, the simulation), "
                "which is sampled evidence, not a proof";
  return report;
}

}  // namespace rdesign::placement
