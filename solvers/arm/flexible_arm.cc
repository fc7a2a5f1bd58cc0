#include "rdesign/arm/flexible_arm.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

namespace rdesign::arm {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Num(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

// Gauss-Legendre nodes and weights on [-1, 1] by Newton's method on P_n.
struct GaussLegendreRule {
  std::vector<double> nodes, weights;
};

GaussLegendreRule MakeGaussLegendre(int n) {
  GaussLegendreRule rule;
  rule.nodes.resize(n);
  rule.weights.resize(n);
  for (int i = 0; i < n; ++i) {
    double x = std::cos(kPi * (i + 0.75) / (n + 0.5));
    double dp = 0.0;
    for (int iteration = 0; iteration < 100; ++iteration) {
      double p0 = 1.0, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) p0 = 1.0;
      dp = n * (x * p1 - p0) / (x * x - 1.0);
      const double step = p1 / dp;
      x -= step;
      if (std::abs(step) < 1e-16) break;
    }
    rule.nodes[i] = x;
    rule.weights[i] = 2.0 / ((1.0 - x * x) * dp * dp);
  }
  return rule;
}

const GaussLegendreRule& CachedRule(int n) {
  // Built once per size at first use; immutable afterwards (thread-safe static init).
  static const std::array<GaussLegendreRule, 65> rules = [] {
    std::array<GaussLegendreRule, 65> all;
    for (int k = 1; k <= 64; ++k) all[k] = MakeGaussLegendre(k);
    return all;
  }();
  return rules[std::clamp(n, 1, 64)];
}

// Brent's method on a bracket [a, b] with f(a) f(b) < 0.
double Brent(const std::function<double(double)>& f, double a, double b) {
  double fa = f(a), fb = f(b);
  if (std::abs(fa) < std::abs(fb)) {
    std::swap(a, b);
    std::swap(fa, fb);
  }
  double c = a, fc = fa, d = b - a;
  bool bisected = true;
  for (int iteration = 0; iteration < 200; ++iteration) {
    if (fb == 0.0 || std::abs(b - a) < 4e-16 * std::max(1.0, std::abs(b))) return b;
    double s;
    if (fa != fc && fb != fc) {
      s = a * fb * fc / ((fa - fb) * (fa - fc)) + b * fa * fc / ((fb - fa) * (fb - fc)) +
          c * fa * fb / ((fc - fa) * (fc - fb));
    } else {
      s = b - fb * (b - a) / (fb - fa);
    }
    const double lo = (3.0 * a + b) / 4.0;
    const bool outside = !((s > std::min(lo, b) && s < std::max(lo, b)));
    if (outside || (bisected && std::abs(s - b) >= std::abs(b - c) / 2.0) ||
        (!bisected && std::abs(s - b) >= std::abs(c - d) / 2.0)) {
      s = (a + b) / 2.0;
      bisected = true;
    } else {
      bisected = false;
    }
    const double fs = f(s);
    d = c;
    c = b;
    fc = fb;
    if (fa * fs < 0.0) {
      b = s;
      fb = fs;
    } else {
      a = s;
      fa = fs;
    }
    if (std::abs(fa) < std::abs(fb)) {
      std::swap(a, b);
      std::swap(fa, fb);
    }
  }
  return b;
}

Status CheckCount(int count) {
  if (count < 1 || count > 200) {
    return InvalidArgument("modes",
                           "must be an integer in [1, 200] (got " + std::to_string(count) + ")");
  }
  return Status::Ok();
}

}  // namespace

Status ArmParameters::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!positive(EI)) return InvalidArgument("EI", "must be > 0 (got " + Num(EI) + ")");
  if (!positive(rho_a)) return InvalidArgument("rho_a", "must be > 0 (got " + Num(rho_a) + ")");
  if (!positive(length)) return InvalidArgument("length", "must be > 0 (got " + Num(length) + ")");
  if (!non_negative(tip_mass)) {
    return InvalidArgument("tip_mass", "must be >= 0 (got " + Num(tip_mass) + ")");
  }
  if (!non_negative(hub_inertia)) {
    return InvalidArgument("hub_inertia", "must be >= 0 (got " + Num(hub_inertia) + ")");
  }
  if (!non_negative(g)) return InvalidArgument("g", "must be >= 0 (got " + Num(g) + ")");
  if (!(std::isfinite(damping_ratio) && damping_ratio >= 0.0 && damping_ratio < 1.0)) {
    return InvalidArgument("damping_ratio", "must be in [0, 1) (got " + Num(damping_ratio) + ")");
  }
  return Status::Ok();
}

double FrequencyEquationScaled(double x, double mass_ratio) {
  // (1 + cos x cosh x + mu x (cos x sinh x - sin x cosh x)) / cosh x
  const double c = std::cos(x), s = std::sin(x);
  return 1.0 / std::cosh(x) + c + mass_ratio * x * (c * std::tanh(x) - s);
}

StatusOr<std::vector<double>> FrequencyEquationRoots(double mass_ratio, int count) {
  RDESIGN_RETURN_IF_ERROR(CheckCount(count));
  if (!(std::isfinite(mass_ratio) && mass_ratio >= 0.0)) {
    return InvalidArgument("tip_mass", "mass ratio must be >= 0 (got " + Num(mass_ratio) + ")");
  }
  auto f = [mass_ratio](double x) { return FrequencyEquationScaled(x, mass_ratio); };
  std::vector<double> roots;
  roots.reserve(count);
  constexpr int kScan = 256;
  for (int j = 1; j <= count; ++j) {
    const double lo = (j - 1) * kPi, hi = j * kPi;
    // Uniqueness check: exactly one sign change on a fine scan of the interval.
    int changes = 0;
    double a = lo, fa = f(lo), bracket_a = lo, bracket_b = hi;
    for (int i = 1; i <= kScan; ++i) {
      const double b = lo + (hi - lo) * i / kScan;
      const double fb = f(b);
      if ((fa > 0.0) != (fb > 0.0)) {
        ++changes;
        bracket_a = a;
        bracket_b = b;
      }
      a = b;
      fa = fb;
    }
    if (changes != 1) {
      return InternalError("frequency equation: interval " + std::to_string(j) + " holds " +
                           std::to_string(changes) + " sign changes (mu = " + Num(mass_ratio) +
                           ")");
    }
    roots.push_back(Brent(f, bracket_a, bracket_b));
  }
  return roots;
}

ModeShape::ModeShape(double beta_l, double length, double scale)
    : beta_l_(beta_l), length_(length), scale_(scale) {
  const double L = beta_l;
  denominator_ = std::sinh(L) + std::sin(L);
  sigma_ = (std::cosh(L) + std::cos(L)) / denominator_;
  one_minus_sigma_times_denominator_ = std::sin(L) - std::cos(L) - std::exp(-L);
}

double ModeShape::Derivative(int n, double x) const {
  const double b = beta_l_ / length_;
  const double y = b * x;
  const double decay = std::exp(-y);
  // (1 - sigma) sinh y and (1 - sigma) cosh y without forming cosh y - sigma sinh y.
  const double k = one_minus_sigma_times_denominator_ / denominator_;
  const double s = std::sin(y), c = std::cos(y);
  double value = 0.0;
  switch (n) {
    case 0:
      value = decay + k * std::sinh(y) - c + sigma_ * s;
      break;
    case 1:
      value = (-decay + k * std::cosh(y) + s + sigma_ * c) * b;
      break;
    case 2:
      value = (decay + k * std::sinh(y) + c - sigma_ * s) * b * b;
      break;
    case 3:
      value = (-decay + k * std::cosh(y) - s - sigma_ * c) * b * b * b;
      break;
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
  return scale_ * value;
}

void ModalData::UpdateDerived() {
  h = 2.0 * g / (kPi * length);
  beta = 0.0;
  for (int j = 0; j < modes(); ++j) beta += B[j] * phi_e[j] * h / (A[j] * length);
}

StatusOr<ModalData> MakeModalData(std::vector<double> A, std::vector<double> B,
                                  std::vector<double> phi_e, double length, double g) {
  const size_t r = A.size();
  if (r == 0) return InvalidArgument("A", "needs at least one mode");
  if (B.size() != r) return InvalidArgument("B", "must have as many entries as A");
  if (phi_e.size() != r) return InvalidArgument("phi_e", "must have as many entries as A");
  if (!(std::isfinite(length) && length > 0.0)) {
    return InvalidArgument("length", "must be > 0 (got " + Num(length) + ")");
  }
  if (!(std::isfinite(g) && g >= 0.0)) return InvalidArgument("g", "must be >= 0");
  for (size_t j = 0; j < r; ++j) {
    const std::string index = "[" + std::to_string(j) + "]";
    if (!(std::isfinite(A[j]) && A[j] > 0.0)) {
      return InvalidArgument("A" + index, "must be > 0 (got " + Num(A[j]) + ")");
    }
    if (j > 0 && !(A[j] > A[j - 1])) {
      return InvalidArgument("A" + index,
                             "must be strictly ascending (0 < A_1 < ... < A_r, eq. 2.5)");
    }
    if (!(std::isfinite(B[j]) && B[j] != 0.0)) {
      return InvalidArgument("B" + index, "must be finite and != 0 (eq. 2.5)");
    }
    if (!std::isfinite(phi_e[j])) return InvalidArgument("phi_e" + index, "must be finite");
  }
  ModalData data;
  data.A = std::move(A);
  data.B = std::move(B);
  data.phi_e = std::move(phi_e);
  data.length = length;
  data.g = g;
  data.UpdateDerived();
  return data;
}

Status ModalOptions::Validate() const {
  if (quadrature_points < 2 || quadrature_points > 64) {
    return InvalidArgument("quadrature_points", "must be in [2, 64]");
  }
  if (panels_base < 1 || panels_base > 1000)
    return InvalidArgument("panels_base", "must be in [1, 1000]");
  return Status::Ok();
}

double IntegrateGaussLegendre(const std::function<double(double)>& f, double a, double b,
                              int panels, int points) {
  const GaussLegendreRule& rule = CachedRule(points);
  const double width = (b - a) / panels;
  double sum = 0.0;
  for (int p = 0; p < panels; ++p) {
    const double mid = a + (p + 0.5) * width, half = 0.5 * width;
    double panel = 0.0;
    for (size_t i = 0; i < rule.nodes.size(); ++i) {
      panel += rule.weights[i] * f(mid + half * rule.nodes[i]);
    }
    sum += panel * half;
  }
  return sum;
}

namespace {

// The base shapes (scale 1), with the normalising factor that gives M_j = rho_a l + m and
// phi_j(l) > 0. The modal mass of the base shape uses quadrature (closed form elsewhere).
StatusOr<std::vector<ModeShape>> NormalisedShapes(const ArmParameters& arm, int modes,
                                                  const ModalOptions& options) {
  RDESIGN_RETURN_IF_ERROR(arm.Validate());
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  RDESIGN_ASSIGN_OR_RETURN(const std::vector<double> roots,
                           FrequencyEquationRoots(arm.MassRatio(), modes));
  const double l = arm.length;
  std::vector<ModeShape> shapes;
  for (int j = 0; j < modes; ++j) {
    const ModeShape base(roots[j], l);
    const double tip = base.Value(l);
    const double integral = IntegrateGaussLegendre(
        [&base](double x) {
          const double v = base.Value(x);
          return v * v;
        },
        0.0, l, options.panels_base + 2 * j, options.quadrature_points);
    const double base_mass = arm.tip_mass * tip * tip + arm.rho_a * integral;
    const double target = arm.rho_a * l + arm.tip_mass;
    const double factor = std::sqrt(target / base_mass) * (tip >= 0.0 ? 1.0 : -1.0);
    shapes.push_back(base.Scaled(factor));
  }
  return shapes;
}

}  // namespace

StatusOr<std::vector<ModeShape>> ArmModeShapes(const ArmParameters& arm, int modes) {
  return NormalisedShapes(arm, modes, ModalOptions{});
}

StatusOr<ModalData> ComputeModalData(const ArmParameters& arm, int modes,
                                     const ModalOptions& options) {
  RDESIGN_ASSIGN_OR_RETURN(const std::vector<ModeShape> shapes,
                           NormalisedShapes(arm, modes, options));
  const double l = arm.length, m = arm.tip_mass;
  ModalData data;
  data.length = l;
  data.g = arm.g;
  for (int j = 0; j < modes; ++j) {
    const ModeShape& phi = shapes[j];
    const int panels = options.panels_base + 2 * j;
    const int points = options.quadrature_points;
    const double tip = phi.Value(l);
    const double int_phi2 = IntegrateGaussLegendre(
        [&phi](double x) { return phi.Value(x) * phi.Value(x); }, 0.0, l, panels, points);
    const double int_curv2 = IntegrateGaussLegendre(
        [&phi](double x) {
          const double c = phi.Derivative(2, x);
          return c * c;
        },
        0.0, l, panels, points);
    const double int_x_phi = IntegrateGaussLegendre([&phi](double x) { return x * phi.Value(x); },
                                                    0.0, l, panels, points);
    const double M = m * tip * tip + arm.rho_a * int_phi2;
    data.M.push_back(M);
    data.A.push_back(arm.EI * int_curv2 / M);
    data.B.push_back((m * l * tip + arm.rho_a * int_x_phi) / M);
    data.phi_e.push_back(tip);
    data.beta_l.push_back(phi.beta_l());
  }
  data.UpdateDerived();
  return data;
}

StatusOr<ModalData> ComputeModalDataClosedForm(const ArmParameters& arm, int modes) {
  RDESIGN_ASSIGN_OR_RETURN(const std::vector<ModeShape> shapes,
                           NormalisedShapes(arm, modes, ModalOptions{}));
  const double l = arm.length;
  ModalData data;
  data.length = l;
  data.g = arm.g;
  for (int j = 0; j < modes; ++j) {
    const ModeShape& phi = shapes[j];
    const double b = phi.beta();
    const double b4 = b * b * b * b;
    const double M = arm.rho_a * l + arm.tip_mass;  // by the normalisation
    data.M.push_back(M);
    data.A.push_back(arm.EI * b4 / arm.rho_a);
    data.B.push_back(arm.rho_a * phi.Derivative(2, 0.0) / (b4 * M));
    data.phi_e.push_back(phi.Value(l));
    data.beta_l.push_back(phi.beta_l());
  }
  data.UpdateDerived();
  return data;
}

Status ArmUncertainty::Validate(const ArmParameters& nominal) const {
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(tip_mass_lo) && tip_mass_lo >= 0.0)) {
    return InvalidArgument("tip_mass_range[0]", "must be >= 0 (got " + Num(tip_mass_lo) + ")");
  }
  if (!(finite(tip_mass_hi) && tip_mass_hi >= tip_mass_lo)) {
    return InvalidArgument("tip_mass_range[1]", "must be >= tip_mass_range[0]");
  }
  if (nominal.tip_mass < tip_mass_lo || nominal.tip_mass > tip_mass_hi) {
    return InvalidArgument("tip_mass_range",
                           "must contain the nominal tip_mass " + Num(nominal.tip_mass));
  }
  if (!(finite(EI_lo) && EI_lo > 0.0)) {
    return InvalidArgument("EI_range[0]", "must be > 0 (got " + Num(EI_lo) + ")");
  }
  if (!(finite(EI_hi) && EI_hi >= EI_lo)) {
    return InvalidArgument("EI_range[1]", "must be >= EI_range[0]");
  }
  if (nominal.EI < EI_lo || nominal.EI > EI_hi) {
    return InvalidArgument("EI_range", "must contain the nominal EI " + Num(nominal.EI));
  }
  if (grid_points < 2 || grid_points > 10000) {
    return InvalidArgument("grid_points", "must be in [2, 10000]");
  }
  return Status::Ok();
}

namespace {

void Accumulate(const ModalData& sample, ModalRange* range) {
  const ModalData& n = range->nominal;
  const int r = n.modes();
  for (int j = 0; j < r; ++j) {
    range->A_lo[j] = std::min(range->A_lo[j], sample.A[j]);
    range->A_hi[j] = std::max(range->A_hi[j], sample.A[j]);
    range->B_lo[j] = std::min(range->B_lo[j], sample.B[j]);
    range->B_hi[j] = std::max(range->B_hi[j], sample.B[j]);
    range->phi_e_lo[j] = std::min(range->phi_e_lo[j], sample.phi_e[j]);
    range->phi_e_hi[j] = std::max(range->phi_e_hi[j], sample.phi_e[j]);
    range->sup_abs_dA = std::max(range->sup_abs_dA, std::abs(sample.A[j] - n.A[j]));
    range->max_rel_dB =
        std::max(range->max_rel_dB, std::abs(sample.B[j] - n.B[j]) / std::abs(n.B[j]));
    const double ratio0 = n.phi_e[j] * n.B[j] / n.A[j];
    const double ratio = sample.phi_e[j] * sample.B[j] / sample.A[j];
    range->max_rel_d_phiB_over_A =
        std::max(range->max_rel_d_phiB_over_A, std::abs(ratio - ratio0) / std::abs(ratio0));
    const bool side0 = n.A[j] > n.h, side = sample.A[j] > n.h;
    if (side0 != side || (j > 0 && !(sample.A[j] > sample.A[j - 1]))) {
      range->order_preserved = false;
    }
  }
  ++range->samples;
}

ModalRange StartRange(const ModalData& nominal) {
  ModalRange range;
  range.nominal = nominal;
  range.A_lo = range.A_hi = nominal.A;
  range.B_lo = range.B_hi = nominal.B;
  range.phi_e_lo = range.phi_e_hi = nominal.phi_e;
  return range;
}

}  // namespace

StatusOr<ModalRange> ComputeModalRange(const ArmParameters& nominal,
                                       const ArmUncertainty& uncertainty, int modes,
                                       const ModalOptions& options) {
  RDESIGN_RETURN_IF_ERROR(uncertainty.Validate(nominal));
  RDESIGN_ASSIGN_OR_RETURN(const ModalData nominal_data, ComputeModalData(nominal, modes, options));
  ModalRange range = StartRange(nominal_data);
  const int n = uncertainty.grid_points;
  for (int i = 0; i < n; ++i) {
    ArmParameters sample = nominal;
    sample.tip_mass = uncertainty.tip_mass_lo +
                      (uncertainty.tip_mass_hi - uncertainty.tip_mass_lo) * i / (n - 1.0);
    RDESIGN_ASSIGN_OR_RETURN(const ModalData data, ComputeModalData(sample, modes, options));
    // A is proportional to EI; B and phi_e do not depend on it.
    for (double EI : {uncertainty.EI_lo, nominal.EI, uncertainty.EI_hi}) {
      ModalData scaled = data;
      for (double& a : scaled.A) a *= EI / nominal.EI;
      scaled.UpdateDerived();
      Accumulate(scaled, &range);
    }
  }
  return range;
}

StatusOr<ModalRange> ModalRangeFromBox(const ModalData& nominal, const ModalDataRanges& box) {
  const int r = nominal.modes();
  auto check = [r](const std::vector<double>& lo, const std::vector<double>& hi,
                   const std::vector<double>& value, const std::string& name) -> Status {
    if (static_cast<int>(lo.size()) != r || static_cast<int>(hi.size()) != r) {
      return InvalidArgument(name + "_range", "needs one [lo, hi] per mode");
    }
    for (int j = 0; j < r; ++j) {
      if (!(lo[j] <= value[j] && value[j] <= hi[j])) {
        return InvalidArgument(name + "_range[" + std::to_string(j) + "]",
                               "must contain the nominal value " + Num(value[j]));
      }
    }
    return Status::Ok();
  };
  RDESIGN_RETURN_IF_ERROR(check(box.A_lo, box.A_hi, nominal.A, "A"));
  RDESIGN_RETURN_IF_ERROR(check(box.B_lo, box.B_hi, nominal.B, "B"));
  RDESIGN_RETURN_IF_ERROR(check(box.phi_e_lo, box.phi_e_hi, nominal.phi_e, "phi_e"));
  for (int j = 0; j < r; ++j) {
    if (!(box.A_lo[j] > 0.0)) {
      return InvalidArgument("A_range[" + std::to_string(j) + "][0]", "must be > 0");
    }
    if (box.B_lo[j] <= 0.0 && box.B_hi[j] >= 0.0) {
      return InvalidArgument("B_range[" + std::to_string(j) + "]",
                             "must not contain 0 (B_j != 0, eq. 2.5)");
    }
  }
  ModalRange range = StartRange(nominal);
  // Corners per mode: the expressions are monotone in each of A, B, phi_e separately.
  for (int corner = 0; corner < 8; ++corner) {
    ModalData sample = nominal;
    for (int j = 0; j < r; ++j) {
      sample.A[j] = (corner & 1) ? box.A_hi[j] : box.A_lo[j];
      sample.B[j] = (corner & 2) ? box.B_hi[j] : box.B_lo[j];
      sample.phi_e[j] = (corner & 4) ? box.phi_e_hi[j] : box.phi_e_lo[j];
    }
    sample.UpdateDerived();
    Accumulate(sample, &range);
  }
  // Ascending order must hold for every point of the box, not just the corners.
  for (int j = 1; j < r; ++j) {
    if (!(box.A_lo[j] > box.A_hi[j - 1])) range.order_preserved = false;
  }
  for (int j = 0; j < r; ++j) {
    if ((box.A_lo[j] > nominal.h) != (box.A_hi[j] > nominal.h)) range.order_preserved = false;
  }
  return range;
}

Eigen::VectorXd NominalShapeModel::b() const { return mass_qq.ldlt().solve(coupling); }
Eigen::MatrixXd NominalShapeModel::a() const { return mass_qq.ldlt().solve(stiffness); }

StatusOr<NominalShapeModel> BuildNominalShapeModel(const ModalData& nominal,
                                                   const ArmParameters& nominal_arm,
                                                   const ArmParameters& actual) {
  const int r = nominal.modes();
  if (static_cast<int>(nominal.M.size()) != r) {
    return InvalidArgument("modal", "the nominal-shape model needs physical modal data (M)");
  }
  RDESIGN_RETURN_IF_ERROR(actual.Validate());
  const double dm = actual.tip_mass - nominal_arm.tip_mass, l = actual.length;
  NominalShapeModel model;
  model.phi_e = Eigen::Map<const Eigen::VectorXd>(nominal.phi_e.data(), r);
  const Eigen::VectorXd M = Eigen::Map<const Eigen::VectorXd>(nominal.M.data(), r);
  const Eigen::VectorXd B = Eigen::Map<const Eigen::VectorXd>(nominal.B.data(), r);
  const Eigen::VectorXd A = Eigen::Map<const Eigen::VectorXd>(nominal.A.data(), r);
  model.mass_qq = Eigen::MatrixXd(M.asDiagonal()) + dm * model.phi_e * model.phi_e.transpose();
  model.coupling = M.cwiseProduct(B) + dm * l * model.phi_e;
  model.stiffness = (actual.EI / nominal_arm.EI) * Eigen::MatrixXd(M.cwiseProduct(A).asDiagonal());
  model.rigid_inertia = actual.hub_inertia + actual.rho_a * l * l * l / 3.0 + actual.tip_mass * l * l;
  return model;
}

double ArmModel::TipDeflection(const Eigen::VectorXd& position) const {
  double w = 0.0;
  for (int j = 0; j < modes(); ++j) w += modal.phi_e[j] * position[1 + j];
  return w;
}

Eigen::VectorXd ArmModel::Accelerations(double torque, const Eigen::VectorXd& position,
                                        const Eigen::VectorXd& velocity) const {
  const int n = modes();
  const double theta = position[0];
  Eigen::VectorXd force = Eigen::VectorXd::Zero(n + 1);
  // Potential V = gravity_moment sin(theta) + sum_j G_j q_j cos(theta), G = modal_gravity.
  const double coupling = modal_gravity.dot(position.segment(1, n));
  force[0] = torque - (gravity_moment * std::cos(theta) - coupling * std::sin(theta));
  for (int j = 0; j < n; ++j) {
    force[1 + j] = -stiffness[1 + j] * position[1 + j] - damping[1 + j] * velocity[1 + j] -
                   modal_gravity[j] * std::cos(theta);
  }
  return mass.ldlt().solve(force);
}

StatusOr<ArmModel> BuildArmModel(const ArmParameters& arm, int modes, const ModalOptions& options) {
  RDESIGN_ASSIGN_OR_RETURN(std::vector<ModeShape> shapes, NormalisedShapes(arm, modes, options));
  RDESIGN_ASSIGN_OR_RETURN(ModalData modal, ComputeModalData(arm, modes, options));
  ArmModel model;
  model.parameters = arm;
  model.modal = std::move(modal);
  model.shapes = std::move(shapes);
  const double l = arm.length, m = arm.tip_mass;
  model.rigid_inertia = arm.hub_inertia + arm.rho_a * l * l * l / 3.0 + m * l * l;
  model.gravity_moment = (arm.rho_a * l * l / 2.0 + m * l) * arm.g;
  model.mass = Eigen::MatrixXd::Zero(modes + 1, modes + 1);
  model.stiffness = Eigen::VectorXd::Zero(modes + 1);
  model.damping = Eigen::VectorXd::Zero(modes + 1);
  model.mass(0, 0) = model.rigid_inertia;
  model.gravity_paper = Eigen::VectorXd::Zero(modes);
  model.gravity_distributed = Eigen::VectorXd::Zero(modes);
  for (int j = 0; j < modes; ++j) {
    const ModeShape& phi = model.shapes[j];
    const double int_phi = IntegrateGaussLegendre([&phi](double x) { return phi.Value(x); }, 0.0,
                                                  l, options.panels_base + 2 * j,
                                                  options.quadrature_points);
    model.gravity_paper[j] = model.modal.M[j] * model.modal.B[j] * arm.g / l;
    model.gravity_distributed[j] = arm.g * (arm.rho_a * int_phi + m * phi.Value(l));
  }
  model.modal_gravity = model.gravity_paper;
  for (int j = 0; j < modes; ++j) {
    const double M = model.modal.M[j], B = model.modal.B[j], A = model.modal.A[j];
    model.mass(0, 1 + j) = model.mass(1 + j, 0) = M * B;
    model.mass(1 + j, 1 + j) = M;
    model.stiffness[1 + j] = M * A;
  }
  // Positive definite in exact arithmetic: the Schur complement m_r - sum M_j B_j^2 is the hub
  // inertia plus the rigid inertia that the truncated modes do not carry.
  Eigen::LLT<Eigen::MatrixXd> llt(model.mass);
  if (llt.info() != Eigen::Success) {
    return InvalidArgument("hub_inertia",
                           "the arm's mass matrix is not positive definite (hub_inertia too small "
                           "for the number of modes)");
  }
  SetAssembledModalDamping(std::vector<double>(modes, arm.damping_ratio), &model);
  return model;
}

AssembledModes ComputeAssembledModes(const ArmModel& model) {
  const Eigen::MatrixXd stiffness = model.stiffness.asDiagonal();
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> solver(stiffness, model.mass);
  AssembledModes out;
  const int n = model.modes();
  out.omega.resize(n);
  out.shapes.resize(n + 1, n);
  // Eigenvalue 0 is the free hub's rigid rotation; the elastic modes follow, ascending.
  for (int i = 0; i < n; ++i) {
    out.omega[i] = std::sqrt(std::max(0.0, solver.eigenvalues()[i + 1]));
    out.shapes.col(i) = solver.eigenvectors().col(i + 1);
  }
  return out;
}

void SetAssembledModalDamping(const std::vector<double>& zetas, ArmModel* model) {
  const int n = model->modes();
  model->damping = Eigen::VectorXd::Zero(n + 1);
  if (std::all_of(zetas.begin(), zetas.end(), [](double z) { return z == 0.0; })) return;
  // A diagonal damping c_j on the clamped coordinates gives assembled mode i (mass-normalised
  // shape v_i) the ratio sum_j c_j v_ij^2 / (2 omega_i) to first order in the damping: solve
  // that for the stated ratios (non-negative, least squares if the system is singular).
  const AssembledModes modes = ComputeAssembledModes(*model);
  Eigen::MatrixXd a(n, n);
  Eigen::VectorXd rhs(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) a(i, j) = modes.shapes(1 + j, i) * modes.shapes(1 + j, i);
    rhs[i] = 2.0 * zetas[i] * modes.omega[i];
  }
  const Eigen::VectorXd c = a.colPivHouseholderQr().solve(rhs);
  for (int j = 0; j < n; ++j) model->damping[1 + j] = std::max(0.0, c[j]);
}

ArmStateSpace LinearStateSpace(const ArmModel& model, const ArmLinearOptions& options) {
  const int n = model.modes() + 1;
  Eigen::MatrixXd stiffness = model.stiffness.asDiagonal();
  if (options.include_gravity) {
    const double s = std::sin(options.theta0);
    // Second derivatives of the gravity potential at (theta0, q = 0).
    stiffness(0, 0) += -model.gravity_moment * s;
    for (int j = 0; j < model.modes(); ++j) {
      const double coupling = -model.modal_gravity[j] * s;
      stiffness(0, 1 + j) += coupling;
      stiffness(1 + j, 0) += coupling;
    }
  }
  const Eigen::MatrixXd mass_inverse = model.mass.inverse();
  ArmStateSpace system;
  system.a = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  system.a.block(0, n, n, n) = Eigen::MatrixXd::Identity(n, n);
  system.a.block(n, 0, n, n) = -mass_inverse * stiffness;
  system.a.block(n, n, n, n) = -mass_inverse * Eigen::MatrixXd(model.damping.asDiagonal());
  system.b = Eigen::MatrixXd::Zero(2 * n, 1);
  system.b.block(n, 0, n, 1) = mass_inverse.col(0);
  system.c = Eigen::MatrixXd::Zero(2, 2 * n);
  system.c(0, 0) = 1.0;
  for (int j = 0; j < model.modes(); ++j) system.c(1, 1 + j) = model.modal.phi_e[j];
  return system;
}

Eigen::MatrixXcd FrequencyResponse(const ArmStateSpace& system,
                                   const std::vector<double>& omegas_rad_s) {
  const int n = static_cast<int>(system.a.rows());
  Eigen::MatrixXcd response(omegas_rad_s.size(), system.c.rows());
  const Eigen::MatrixXcd a = system.a.cast<std::complex<double>>();
  const Eigen::MatrixXcd b = system.b.cast<std::complex<double>>();
  const Eigen::MatrixXcd c = system.c.cast<std::complex<double>>();
  for (size_t i = 0; i < omegas_rad_s.size(); ++i) {
    const Eigen::MatrixXcd shifted =
        std::complex<double>(0.0, omegas_rad_s[i]) * Eigen::MatrixXcd::Identity(n, n) - a;
    const Eigen::MatrixXcd x = shifted.partialPivLu().solve(b);
    response.row(i) = (c * x).transpose();
  }
  return response;
}

}  // namespace rdesign::arm
