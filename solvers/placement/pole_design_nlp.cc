// The pole-design NLP as a sum of small terms, each a smooth function of at most four variables
// (the min_gain norm excepted), and its Ipopt adapter. Derivatives come from Ceres Jets sized to
// each term: the gradient, the sparse Jacobian and the exact Hessian of the Lagrangian (nested
// Jets) cost a few hundred small evaluations instead of one evaluation in 24-dimensional nested
// Jets per constraint.
#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "placement/pole_design_internal.h"

namespace rdesign::placement::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInfinity = 2e19;  // Ipopt's "no bound"

// A constant of the scalar type T (double, Jet or nested Jet).
template <typename T>
struct ConstantOf {
  static T Make(double v) { return T(v); }
};
template <typename S, int N>
struct ConstantOf<ceres::Jet<S, N>> {
  static ceres::Jet<S, N> Make(double v) { return ceres::Jet<S, N>(ConstantOf<S>::Make(v)); }
};
template <typename T>
T Const(double v) {
  return ConstantOf<T>::Make(v);
}

// Calls f(std::integral_constant<int, N>) with N = n: 1..4 for the local terms, 2r + 3
// (r = 1..10, odd) for the min_gain norm over every pole variable.
template <typename F>
void WithLocalSize(int n, F&& f) {
  switch (n) {
    case 1:
      return f(std::integral_constant<int, 1>());
    case 2:
      return f(std::integral_constant<int, 2>());
    case 3:
      return f(std::integral_constant<int, 3>());
    case 4:
      return f(std::integral_constant<int, 4>());
    case 5:
      return f(std::integral_constant<int, 5>());
    case 7:
      return f(std::integral_constant<int, 7>());
    case 9:
      return f(std::integral_constant<int, 9>());
    case 11:
      return f(std::integral_constant<int, 11>());
    case 13:
      return f(std::integral_constant<int, 13>());
    case 15:
      return f(std::integral_constant<int, 15>());
    case 17:
      return f(std::integral_constant<int, 17>());
    case 19:
      return f(std::integral_constant<int, 19>());
    case 21:
      return f(std::integral_constant<int, 21>());
    default:
      return f(std::integral_constant<int, kMaxVariables - 1>());
  }
}

// Value, gradient and (if `hessian` is not null) row-major Hessian of term(y), y in R^N.
template <int N, typename F>
void LocalDerivatives(const double* y, const F& term, double* gradient, double* hessian) {
  using J = ceres::Jet<double, N>;
  if (hessian == nullptr) {
    J yj[N];
    for (int i = 0; i < N; ++i) yj[i] = J(y[i], i);
    const J value = term(yj);
    for (int i = 0; i < N; ++i) gradient[i] = value.v[i];
    return;
  }
  using J2 = ceres::Jet<J, N>;
  J2 yj[N];
  for (int i = 0; i < N; ++i) {
    yj[i] = J2(J(y[i], i));
    yj[i].v[i] = J(1.0);
  }
  const J2 value = term(yj);
  for (int i = 0; i < N; ++i) {
    gradient[i] = value.a.v[i];
    for (int j = 0; j < N; ++j) hessian[i * N + j] = value.v[i].v[j];
  }
}

}  // namespace

double SigmaOf(const PoleSet& poles) {
  double sigma = std::numeric_limits<double>::infinity();
  for (const Complex& p : poles.All()) sigma = std::min(sigma, -p.real());
  return sigma;
}

PoleDesignNlp::PoleDesignNlp(const DesignProblem& problem, PoleLayout layout,
                             const PoleSet& reference, double max_modulus, double sigma_lower,
                             double objective_scale)
    : problem_(problem),
      layout_(std::move(layout)),
      max_modulus_(max_modulus),
      sigma_lower_(sigma_lower),
      objective_scale_(objective_scale),
      points_(InterlacingPoints(problem.nominal)) {
  const int pairs = layout_.pairs();
  for (int n = 0; n < pairs; ++n) {
    if (layout_.complex_pair[n]) {
      reps_.push_back({2 * n, 2 * n + 1});
    } else {
      reps_.push_back({2 * n, -1});
      reps_.push_back({2 * n + 1, -1});
    }
  }
  reps_.push_back({2 * pairs, -1});
  BuildConstraints(reference);
  BuildObjective();
  BuildJacobianStructure();
}

void PoleDesignNlp::AddTerm(Term term) {
  term.count = static_cast<int>(term.vars.size());
  terms_.push_back(std::move(term));
}

std::vector<int> PoleDesignNlp::RepVariables(const Rep& rep) {
  return rep.complex() ? std::vector<int>{rep.u, rep.v} : std::vector<int>{rep.u};
}

void PoleDesignNlp::BuildConstraints(const PoleSet& reference) {
  int row = 0;
  // Conditions i-ii: the unwrapped phase of Lambda(j w_k), a sum of per-pole phases, inside its
  // window [base + delta, base + pi/2 - delta], delta = asin(phase_margin): the same set as
  // s cos Theta >= margin, s sin Theta >= margin. i-ii hold iff Theta(w_k) - k pi lies in
  // (0, pi/2) modulo 2 pi; the reference fixes the multiple of 2 pi (the iterates cannot leave
  // it without violating i-ii on the way, Theta being continuous in the poles).
  const double delta = std::asin(problem_.options.phase_margin);
  for (size_t k = 0; k < points_.size(); ++k) {
    double theta = 0.0;
    for (const Complex& pole : reference.All()) {
      theta += std::atan2(points_[k].omega - pole.imag(), -pole.real());
    }
    const double offset = theta - static_cast<double>(k) * kPi - kPi / 4.0;
    const double base = static_cast<double>(k) * kPi + 2.0 * kPi * std::round(offset / (2.0 * kPi));
    const double w = points_[k].omega / layout_.scale;
    for (const int lower_row : {row, row + 1}) {
      const double sign = lower_row == row ? 1.0 : -1.0;
      for (const Rep& rep : reps_) {
        AddTerm({Term::Kind::kPhase, lower_row, sign, RepVariables(rep), w, rep.complex()});
      }
    }
    constant_.push_back(-(base + delta));
    constant_.push_back(base + kPi / 2.0 - delta);
    row += 2;
  }
  // Condition iii: every log decay >= log sigma.
  for (const Rep& rep : reps_) {
    AddTerm({Term::Kind::kVariable, row, 1.0, {rep.u}});
    AddTerm({Term::Kind::kVariable, row, -1.0, {layout_.sigma_index()}});
    constant_.push_back(0.0);
    ++row;
  }
  // Modulus bound of complex pairs (reals are bounded by their variable bounds).
  for (const Rep& rep : reps_) {
    if (!rep.complex()) continue;
    AddTerm({Term::Kind::kLogModulus, row, -1.0, RepVariables(rep)});
    constant_.push_back(std::log(max_modulus_ / layout_.scale));
    ++row;
  }
  // Separation, relative: |la - lb|^2 / ((|la|^2 + |lb|^2) / 2) >= s^2.
  const double s = problem_.options.min_pole_separation;
  auto add_separation = [&](const Rep& a, const Rep& b, bool conjugate) {
    std::vector<int> vars = RepVariables(a);
    for (int v : RepVariables(b)) vars.push_back(v);
    Term term{Term::Kind::kSeparation, row, 1.0, vars, 0.0, a.complex()};
    term.second_complex = b.complex();
    term.conjugate = conjugate;
    AddTerm(std::move(term));
    constant_.push_back(-s * s);
    ++row;
  };
  for (const Rep& rep : reps_) {
    if (rep.complex()) add_separation(rep, rep, true);
  }
  for (size_t i = 0; i < reps_.size(); ++i) {
    for (size_t j = i + 1; j < reps_.size(); ++j) {
      add_separation(reps_[i], reps_[j], false);
      if (reps_[i].complex() && reps_[j].complex()) add_separation(reps_[i], reps_[j], true);
    }
  }
  constraints_ = row;
}

void PoleDesignNlp::BuildObjective() {
  if (problem_.options.objective == DesignOptions::Objective::kMaxMargin) {
    AddTerm({Term::Kind::kVariable, kObjectiveRow, -1.0, {layout_.sigma_index()}});
    return;
  }
  std::vector<int> poles(layout_.sigma_index());
  for (int i = 0; i < layout_.sigma_index(); ++i) poles[i] = i;
  AddTerm({Term::Kind::kGainNorm, kObjectiveRow, objective_scale_, poles});
}

void PoleDesignNlp::BuildJacobianStructure() {
  std::vector<std::vector<int>> columns(constraints_);
  for (const Term& term : terms_) {
    if (term.row == kObjectiveRow) continue;
    for (int v : term.vars) columns[term.row].push_back(v);
  }
  std::vector<std::vector<int>> position(constraints_);
  for (int row = 0; row < constraints_; ++row) {
    std::vector<int>& c = columns[row];
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
    for (int v : c) {
      jacobian_rows_.push_back(row);
      jacobian_columns_.push_back(v);
    }
  }
  for (Term& term : terms_) {
    term.jacobian_position.clear();
    if (term.row == kObjectiveRow) continue;
    for (int v : term.vars) {
      int k = 0;
      while (jacobian_rows_[k] != term.row || jacobian_columns_[k] != v) ++k;
      term.jacobian_position.push_back(k);
    }
  }
}

void PoleDesignNlp::SetAnchor(const PoleSet& poles, double weight) {
  terms_.erase(std::remove_if(terms_.begin(), terms_.end(),
                              [](const Term& t) { return t.kind == Term::Kind::kSquaredDistance; }),
               terms_.end());
  if (weight <= 0.0 || problem_.options.objective != DesignOptions::Objective::kMaxMargin) return;
  const std::vector<double> anchor = FromPoles(poles);
  for (int i = 0; i < layout_.sigma_index(); ++i) {
    AddTerm({Term::Kind::kSquaredDistance, kObjectiveRow, weight, {i}, anchor[i]});
  }
}

template <typename T>
T PoleDesignNlp::TermValue(const Term& term, const T* y) const {
  const auto C = [](double v) { return Const<T>(v); };
  using std::atan2;
  using std::exp;
  using std::log;
  switch (term.kind) {
    case Term::Kind::kVariable:
      return y[0];
    case Term::Kind::kSquaredDistance: {
      const T d = y[0] - C(term.parameter);
      return d * d;
    }
    case Term::Kind::kPhase: {
      // arg(j w - lambda) for the pole -a (+- j b): each in (-pi/2, pi/2), continuous.
      const T a = exp(y[0]);
      if (!term.first_complex) return atan2(C(term.parameter), a);
      const T b = exp(y[1]);
      return atan2(C(term.parameter) - b, a) + atan2(C(term.parameter) + b, a);
    }
    case Term::Kind::kLogModulus:
      return C(0.5) * log(exp(C(2.0) * y[0]) + exp(C(2.0) * y[1]));
    case Term::Kind::kSeparation: {
      const int second = term.first_complex ? 2 : 1;
      const T re1 = -exp(y[0]), im1 = term.first_complex ? exp(y[1]) : C(0.0);
      const T re2 = -exp(y[second]);
      T im2 = term.second_complex ? exp(y[second + 1]) : C(0.0);
      if (term.conjugate) im2 = -im2;
      const T d2 = (re1 - re2) * (re1 - re2) + (im1 - im2) * (im1 - im2);
      const T n2 = re1 * re1 + im1 * im1 + re2 * re2 + im2 * im2;
      return d2 / (n2 / C(2.0));
    }
    case Term::Kind::kGainNorm:
      return GainNorm(y);
  }
  return C(0.0);
}

// ||[k, p0, pb0, p, pb]||^2 from the explicit Theorem 1 formulas (physical units), y the pole
// variables.
template <typename T>
T PoleDesignNlp::GainNorm(const T* y) const {
  const auto C = [](double v) { return Const<T>(v); };
  using std::exp;
  const arm::ModalData& m = problem_.nominal;
  const int r = m.modes();
  const double unit = std::pow(layout_.scale, 2 * r + 3);
  // Lambda(j w) = prod over the poles of (j w - lambda).
  auto lambda_at = [&](double w_physical, T* re_out, T* im_out) {
    const double w = w_physical / layout_.scale;
    T re = C(1.0), im = C(0.0);
    auto multiply = [&](const T& fr, const T& fi) {
      const T nr = re * fr - im * fi, ni = re * fi + im * fr;
      re = nr;
      im = ni;
    };
    for (const Rep& rep : reps_) {
      const T a = exp(y[rep.u]);
      if (!rep.complex()) {
        multiply(a, C(w));
        continue;
      }
      const T b = exp(y[rep.v]);
      multiply(a, C(w) - b);
      multiply(a, C(w) + b);
    }
    *re_out = re * C(unit);
    *im_out = im * C(unit);
  };
  double A0 = 1.0;
  for (double a : m.A) A0 *= a;
  T l0r, l0i, lhr, lhi;
  lambda_at(0.0, &l0r, &l0i);
  const T k = l0r / C(A0 * (1.0 - m.beta));
  const double h = m.h, f_h = ModalProduct(m, -h);
  lambda_at(std::sqrt(h), &lhr, &lhi);
  const T p0 = k / C(h) - lhr / C(h * f_h);
  const T pb0 = C(h) + lhi / C(std::sqrt(h) * f_h);
  T sum = k * k + p0 * p0 + pb0 * pb0;
  for (int j = 0; j < r; ++j) {
    const double a = m.A[j], alpha = a - h, gj = ModalProductExcept(m, j, -a);
    T ljr, lji;
    lambda_at(std::sqrt(a), &ljr, &lji);
    const T pj = k * C(m.phi_e[j] / (a * m.length)) - ljr / C(a * m.B[j] * alpha * gj);
    const T pbj = lji / C(std::sqrt(a) * m.B[j] * alpha * gj);
    sum += pj * pj + pbj * pbj;
  }
  return sum;
}

void PoleDesignNlp::Evaluate(const double* x, double* objective, double* g) const {
  *objective = 0.0;
  std::copy(constant_.begin(), constant_.end(), g);
  double y[kMaxVariables];
  for (const Term& term : terms_) {
    for (int i = 0; i < term.count; ++i) y[i] = x[term.vars[i]];
    const double value = term.weight * TermValue(term, y);
    (term.row == kObjectiveRow ? *objective : g[term.row]) += value;
  }
}

void PoleDesignNlp::Derivatives(const double* x, double* gradient, double* jacobian) const {
  std::fill(gradient, gradient + layout_.variables(), 0.0);
  std::fill(jacobian, jacobian + jacobian_rows_.size(), 0.0);
  double y[kMaxVariables], local[kMaxVariables];
  for (const Term& term : terms_) {
    for (int i = 0; i < term.count; ++i) y[i] = x[term.vars[i]];
    WithLocalSize(term.count, [&](auto size) {
      constexpr int N = decltype(size)::value;
      LocalDerivatives<N>(
          y, [&](const auto* yj) { return TermValue(term, yj); }, local, nullptr);
    });
    for (int i = 0; i < term.count; ++i) {
      if (term.row == kObjectiveRow) {
        gradient[term.vars[i]] += term.weight * local[i];
      } else {
        jacobian[term.jacobian_position[i]] += term.weight * local[i];
      }
    }
  }
}

void PoleDesignNlp::LagrangianHessian(const double* x, double objective_factor,
                                      const double* multipliers, double* lower) const {
  const int n = layout_.variables();
  std::fill(lower, lower + n * (n + 1) / 2, 0.0);
  double y[kMaxVariables], gradient[kMaxVariables];
  std::vector<double> local(kMaxVariables * kMaxVariables);
  for (const Term& term : terms_) {
    const double factor =
        term.weight * (term.row == kObjectiveRow ? objective_factor : multipliers[term.row]);
    if (factor == 0.0 || term.kind == Term::Kind::kVariable) continue;  // linear: no curvature
    for (int i = 0; i < term.count; ++i) y[i] = x[term.vars[i]];
    WithLocalSize(term.count, [&](auto size) {
      constexpr int N = decltype(size)::value;
      LocalDerivatives<N>(
          y, [&](const auto* yj) { return TermValue(term, yj); }, gradient, local.data());
    });
    for (int i = 0; i < term.count; ++i) {
      for (int j = 0; j < term.count; ++j) {
        const int a = term.vars[i], b = term.vars[j];
        if (a >= b) lower[a * (a + 1) / 2 + b] += factor * local[i * term.count + j];
      }
    }
  }
}

std::vector<double> PoleDesignNlp::FromPoles(const PoleSet& poles) const {
  std::vector<double> x(layout_.variables());
  const auto log_scaled = [&](double v) { return std::log(std::abs(v) / layout_.scale); };
  for (int n = 0; n < poles.pairs(); ++n) {
    x[2 * n] = log_scaled(poles.first[n].real());
    x[2 * n + 1] = layout_.complex_pair[n] ? log_scaled(poles.first[n].imag())
                                           : log_scaled(poles.second[n].real());
  }
  x[2 * poles.pairs()] = log_scaled(poles.real);
  x[layout_.sigma_index()] = log_scaled(std::max(SigmaOf(poles), sigma_lower_));
  return x;
}

PoleSet PoleDesignNlp::ToPoles(const double* x) const {
  PoleSet poles;
  const auto physical = [&](double v) { return std::exp(v) * layout_.scale; };
  for (int n = 0; n < layout_.pairs(); ++n) {
    if (layout_.complex_pair[n]) {
      const Complex pole(-physical(x[2 * n]), physical(x[2 * n + 1]));
      poles.first.push_back(pole);
      poles.second.push_back(std::conj(pole));
    } else {
      poles.first.push_back(Complex(-physical(x[2 * n]), 0.0));
      poles.second.push_back(Complex(-physical(x[2 * n + 1]), 0.0));
    }
  }
  poles.real = -physical(x[2 * layout_.pairs()]);
  return poles;
}

PoleDesignTnlp::PoleDesignTnlp(const PoleDesignNlp& nlp, PrimalDual start,
                               const RunControl& control, int max_iterations)
    : nlp_(nlp),
      start_(std::move(start)),
      control_(control),
      max_iterations_(std::max(1, max_iterations)) {}

bool PoleDesignTnlp::get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                                  Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) {
  n = nlp_.layout().variables();
  m = nlp_.constraints();
  nnz_jac_g = static_cast<Ipopt::Index>(nlp_.jacobian_rows().size());
  nnz_h_lag = n * (n + 1) / 2;  // dense lower triangle: the separations couple every two poles
  index_style = C_STYLE;
  return true;
}

bool PoleDesignTnlp::get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u,
                                     Ipopt::Index m, Ipopt::Number* g_l, Ipopt::Number* g_u) {
  const PoleLayout& layout = nlp_.layout();
  // Logarithms of the decays, frequencies and sigma, divided by the scale: |pole| in
  // [1e-9, 1] x the modulus bound.
  const double log_w = std::log(nlp_.max_modulus() / layout.scale);
  for (int i = 0; i < n; ++i) {
    x_l[i] = log_w + std::log(1e-9);
    x_u[i] = log_w;
  }
  if (nlp_.sigma_lower() > 0.0) {
    x_l[layout.sigma_index()] = std::log(nlp_.sigma_lower() / layout.scale);
  }
  for (int i = 0; i < m; ++i) {
    g_l[i] = 0.0;
    g_u[i] = kInfinity;
  }
  return true;
}

bool PoleDesignTnlp::get_starting_point(Ipopt::Index, bool init_x, Ipopt::Number* x, bool init_z,
                                        Ipopt::Number* z_L, Ipopt::Number* z_U, Ipopt::Index,
                                        bool init_lambda, Ipopt::Number* lambda) {
  if (init_x) std::copy(start_.x.begin(), start_.x.end(), x);
  if ((init_z || init_lambda) && !start_.has_duals()) return false;
  if (init_z) {
    std::copy(start_.z_lower.begin(), start_.z_lower.end(), z_L);
    std::copy(start_.z_upper.begin(), start_.z_upper.end(), z_U);
  }
  if (init_lambda) std::copy(start_.lambda.begin(), start_.lambda.end(), lambda);
  return true;
}

void PoleDesignTnlp::EvaluateAt(const double* x) {
  const int n = nlp_.layout().variables(), m = nlp_.constraints();
  if (!cached_x_.empty() && std::equal(cached_x_.begin(), cached_x_.end(), x)) return;
  cached_g_.resize(m);
  cached_gradient_.resize(n);
  cached_jacobian_.resize(nlp_.jacobian_rows().size());
  nlp_.Evaluate(x, &cached_f_, cached_g_.data());
  nlp_.Derivatives(x, cached_gradient_.data(), cached_jacobian_.data());
  cached_x_.assign(x, x + n);
  bool feasible = std::isfinite(cached_f_);
  for (double g : cached_g_) feasible = feasible && g >= -1e-8;
  if (feasible && cached_f_ < best_f_) {
    best_f_ = cached_f_;
    best_x_ = cached_x_;
  }
}

bool PoleDesignTnlp::eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& obj_value) {
  EvaluateAt(x);
  obj_value = cached_f_;
  return std::isfinite(obj_value);
}

bool PoleDesignTnlp::eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool,
                                 Ipopt::Number* grad_f) {
  EvaluateAt(x);
  std::copy(cached_gradient_.begin(), cached_gradient_.begin() + n, grad_f);
  return true;
}

bool PoleDesignTnlp::eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m,
                            Ipopt::Number* g) {
  EvaluateAt(x);
  std::copy(cached_g_.begin(), cached_g_.begin() + m, g);
  return true;
}

bool PoleDesignTnlp::eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index,
                                Ipopt::Index nele_jac, Ipopt::Index* iRow, Ipopt::Index* jCol,
                                Ipopt::Number* values) {
  if (values == nullptr) {
    std::copy(nlp_.jacobian_rows().begin(), nlp_.jacobian_rows().end(), iRow);
    std::copy(nlp_.jacobian_columns().begin(), nlp_.jacobian_columns().end(), jCol);
    return true;
  }
  EvaluateAt(x);
  std::copy(cached_jacobian_.begin(), cached_jacobian_.begin() + nele_jac, values);
  return true;
}

bool PoleDesignTnlp::eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number obj_factor,
                            Ipopt::Index, const Ipopt::Number* lambda, bool, Ipopt::Index,
                            Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) {
  if (values == nullptr) {
    int k = 0;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j <= i; ++j) {
        iRow[k] = i;
        jCol[k] = j;
        ++k;
      }
    }
    return true;
  }
  nlp_.LagrangianHessian(x, obj_factor, lambda, values);
  return std::all_of(values, values + n * (n + 1) / 2, [](double v) { return std::isfinite(v); });
}

bool PoleDesignTnlp::intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number,
                                           Ipopt::Number, Ipopt::Number, Ipopt::Number,
                                           Ipopt::Number, Ipopt::Number, Ipopt::Number,
                                           Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                                           Ipopt::IpoptCalculatedQuantities*) {
  iterations_ = iter;
  control_.Report(std::min(1.0, static_cast<double>(iter) / max_iterations_), "pole design");
  const Status status = control_.Check("pole design (Ipopt)");
  if (!status.ok()) {
    interrupted_ = status;
    return false;
  }
  return true;
}

void PoleDesignTnlp::finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x,
                                       const Ipopt::Number* z_L, const Ipopt::Number* z_U,
                                       Ipopt::Index m, const Ipopt::Number*,
                                       const Ipopt::Number* lambda, Ipopt::Number,
                                       const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) {
  solution_.x.assign(x, x + n);
  solution_.z_lower.assign(z_L, z_L + n);
  solution_.z_upper.assign(z_U, z_U + n);
  solution_.lambda.assign(lambda, lambda + m);
}

}  // namespace rdesign::placement::internal
