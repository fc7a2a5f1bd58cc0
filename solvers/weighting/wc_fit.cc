// The project's W_c shape fit (minimax in log magnitude over second-order sections) and the
// order search with its proof (FitWc).
//
// Shape: W(s) = prod (s^2 + a s + b) [(s + z)] / (s^I prod (s^2 + c s + d) [(s + p)]) with every
// coefficient exp(theta): exactly the Hurwitz factors, so stability and minimum phase hold for
// any theta, and complex pairs (resonances) are as reachable as real ones. The residuals are
// r_k = log|W(jw_k)| - log f_k on the fit grid and at the two asymptotes (w -> 0: log of
// w^I |W|, w -> inf: log |W|). Stage 1 is least squares with a free log gain (Ceres LM), stage 2
// the one-sided log-Chebyshev objective max r - min r, smoothed as
// LSE_beta(r) + LSE_beta(-r) (LSE_beta(x) = log(sum exp(beta x)) / beta, within log(N) / beta
// of the max) and minimised by Ceres BFGS for beta = 30, 200, 1500 (1/Np).
#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "rdesign/core/frequency.h"
#include "rdesign/weighting/wc.h"
#include "rdesign/weighting/weighting.h"

namespace rdesign::weighting {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Order <= 8: at most 8 zeros and 8 poles, one parameter each.
constexpr int kMaxParameters = 16;

// The factor layout of an order: counts of sections and first-order factors.
struct Layout {
  int integrators, zero_sections, zero_reals, pole_sections, pole_reals;
  int size() const { return 2 * zero_sections + zero_reals + 2 * pole_sections + pole_reals; }
};

Layout LayoutFor(int order, int integrators) {
  const int zeros = order, poles = order - integrators;
  return {integrators, zeros / 2, zeros % 2, poles / 2, poles % 2};
}

// The samples and what the residuals compare against.
struct ShapeData {
  std::vector<double> u;                                       // w_k^2
  std::vector<double> log_f;                                   // log f_k
  double log_low = std::numeric_limits<double>::quiet_NaN();   // log lim w^I f, if known
  double log_high = std::numeric_limits<double>::quiet_NaN();  // log lim f, if known
  int count() const {
    return static_cast<int>(u.size()) + (std::isnan(log_low) ? 0 : 1) +
           (std::isnan(log_high) ? 0 : 1);
  }
};

// All residuals r_k and, when `jacobian` is given, d r_k / d theta (row-major,
// count() x layout.size()).
class ShapeModel {
 public:
  ShapeModel(const Layout& layout, const ShapeData& data) : layout_(layout), data_(data) {
    for (double u : data.u) half_log_u_.push_back(0.5 * std::log(u));
  }
  int parameters() const { return layout_.size(); }
  int residuals() const { return data_.count(); }

  // False when a residual is not finite.
  bool Residuals(const double* theta, double* r, double* jacobian) const {
    const int np = layout_.size();
    // The factors' coefficients once per evaluation: sections (a^2, b), first order z^2.
    double coefficient[kMaxParameters];
    int i = 0;
    auto prepare = [&](int sections, int reals) {
      for (int j = 0; j < sections; ++j, i += 2) {
        coefficient[i] = std::exp(2.0 * theta[i]);    // a^2
        coefficient[i + 1] = std::exp(theta[i + 1]);  // b
      }
      for (int j = 0; j < reals; ++j, ++i) coefficient[i] = std::exp(2.0 * theta[i]);  // z^2
    };
    prepare(layout_.zero_sections, layout_.zero_reals);
    prepare(layout_.pole_sections, layout_.pole_reals);
    const int n = static_cast<int>(data_.u.size());
    for (int k = 0; k < n; ++k) {
      const double u = data_.u[k];
      double* g = jacobian != nullptr ? jacobian + k * np : nullptr;
      double ratio = 1.0;
      int p = 0;
      auto factors = [&](bool zero, int sections, int reals) {
        const double sign = zero ? 1.0 : -1.0;
        for (int j = 0; j < sections; ++j, p += 2) {
          const double a2 = coefficient[p], b = coefficient[p + 1];
          const double f = (b - u) * (b - u) + a2 * u;
          ratio = zero ? ratio * f : ratio / f;
          if (g != nullptr) {
            g[p] = sign * a2 * u / f;
            g[p + 1] = sign * (b - u) * b / f;
          }
        }
        for (int j = 0; j < reals; ++j, ++p) {
          const double f = u + coefficient[p];
          ratio = zero ? ratio * f : ratio / f;
          if (g != nullptr) g[p] = sign * coefficient[p] / f;
        }
      };
      factors(true, layout_.zero_sections, layout_.zero_reals);
      factors(false, layout_.pole_sections, layout_.pole_reals);
      r[k] = 0.5 * std::log(ratio) - layout_.integrators * half_log_u_[k] - data_.log_f[k];
      if (!std::isfinite(r[k])) return false;
    }
    int k = n;
    if (!std::isnan(data_.log_low)) {
      // log lim w^I |W(jw)| as w -> 0: sum of log b (sections) and log z (first order).
      double* g = jacobian != nullptr ? jacobian + k * np : nullptr;
      if (g != nullptr) std::fill(g, g + np, 0.0);
      double value = 0.0;
      int q = 0;
      auto add = [&](double sign, int sections, int reals) {
        for (int j = 0; j < sections; ++j, q += 2) {
          value += sign * theta[q + 1];
          if (g != nullptr) g[q + 1] = sign;
        }
        for (int j = 0; j < reals; ++j, ++q) {
          value += sign * theta[q];
          if (g != nullptr) g[q] = sign;
        }
      };
      add(1.0, layout_.zero_sections, layout_.zero_reals);
      add(-1.0, layout_.pole_sections, layout_.pole_reals);
      r[k++] = value - data_.log_low;
    }
    if (!std::isnan(data_.log_high)) {
      // Monic and biproper: log |W(inf)| = 0.
      if (jacobian != nullptr) std::fill(jacobian + k * np, jacobian + (k + 1) * np, 0.0);
      r[k++] = -data_.log_high;
    }
    return true;
  }

 private:
  Layout layout_;
  const ShapeData& data_;
  std::vector<double> half_log_u_;
};

// Stage 1: r_k + kappa (kappa the log gain) by Levenberg-Marquardt.
class LeastSquaresCost final : public ceres::CostFunction {
 public:
  explicit LeastSquaresCost(const ShapeModel& model)
      : model_(model), jacobian_(static_cast<size_t>(model.residuals() * model.parameters())) {
    set_num_residuals(model.residuals());
    mutable_parameter_block_sizes()->push_back(model.parameters() + 1);
  }
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const int np = model_.parameters();
    const bool want = jacobians != nullptr && jacobians[0] != nullptr;
    if (!model_.Residuals(p[0], residuals, want ? jacobian_.data() : nullptr)) return false;
    for (int k = 0; k < num_residuals(); ++k) {
      residuals[k] += p[0][np];
      if (!want) continue;
      double* row = jacobians[0] + k * (np + 1);
      std::copy(&jacobian_[k * np], &jacobian_[(k + 1) * np], row);
      row[np] = 1.0;
    }
    return true;
  }

 private:
  const ShapeModel& model_;
  mutable std::vector<double> jacobian_;
};

// Stage 2: LSE_beta(r) + LSE_beta(-r), plus a wall keeping theta in [lo, hi].
class MinimaxCost final : public ceres::FirstOrderFunction {
 public:
  MinimaxCost(const ShapeModel& model, double beta, double lo, double hi)
      : model_(model),
        beta_(beta),
        lo_(lo),
        hi_(hi),
        r_(model.residuals()),
        p_(model.residuals()),
        q_(model.residuals()),
        jacobian_(static_cast<size_t>(model.residuals() * model.parameters())) {}

  bool Evaluate(const double* theta, double* cost, double* gradient) const override {
    const int n = model_.residuals(), np = model_.parameters();
    if (!model_.Residuals(theta, r_.data(), gradient ? jacobian_.data() : nullptr)) return false;
    const double r_max = *std::max_element(r_.begin(), r_.end());
    const double r_min = *std::min_element(r_.begin(), r_.end());
    double sum_p = 0.0, sum_q = 0.0;
    for (int k = 0; k < n; ++k) {
      p_[k] = std::exp(beta_ * (r_[k] - r_max));
      q_[k] = std::exp(-beta_ * (r_[k] - r_min));
      sum_p += p_[k];
      sum_q += q_[k];
    }
    *cost = (r_max + std::log(sum_p) / beta_) - (r_min - std::log(sum_q) / beta_);
    if (gradient != nullptr) std::fill(gradient, gradient + np, 0.0);
    for (int j = 0; j < np; ++j) {
      const double below = std::max(0.0, lo_ - theta[j]), above = std::max(0.0, theta[j] - hi_);
      *cost += kWall * (below * below + above * above);
      if (gradient != nullptr) gradient[j] += 2.0 * kWall * (above - below);
    }
    if (gradient == nullptr) return true;
    for (int k = 0; k < n; ++k) {
      const double weight = p_[k] / sum_p - q_[k] / sum_q;
      const double* row = &jacobian_[k * np];
      for (int j = 0; j < np; ++j) gradient[j] += weight * row[j];
    }
    return true;
  }
  int NumParameters() const override { return model_.parameters(); }

 private:
  static constexpr double kWall = 10.0;
  const ShapeModel& model_;
  double beta_, lo_, hi_;
  mutable std::vector<double> r_, p_, q_, jacobian_;
};

// theta from real roots (positive numbers: factors s + r), paired into sections in order.
void PackRoots(const std::vector<double>& roots, int sections, int reals,
               std::vector<double>* theta) {
  for (int j = 0; j < sections; ++j) {
    const double r1 = roots[2 * j], r2 = roots[2 * j + 1];
    theta->push_back(std::log(r1 + r2));
    theta->push_back(std::log(r1 * r2));
  }
  if (reals > 0) theta->push_back(std::log(roots.back()));
}

// Zeros and poles log-spaced over [lo, hi], interleaved (zero, pole, zero, ...).
std::vector<double> InterleavedStart(const Layout& layout, double lo, double hi) {
  const int zeros = 2 * layout.zero_sections + layout.zero_reals;
  const int poles = 2 * layout.pole_sections + layout.pole_reals;
  const int total = zeros + poles;
  std::vector<double> z, p;
  for (int k = 0, iz = 0, ip = 0; k < total; ++k) {
    const double w = lo * std::pow(hi / lo, (k + 0.5) / total);
    const bool take_zero = ip >= poles || (iz < zeros && (k % 2 == 0 || zeros - iz > poles - ip));
    (take_zero ? z : p).push_back(w);
    (take_zero ? iz : ip)++;
  }
  std::vector<double> theta;
  PackRoots(z, layout.zero_sections, layout.zero_reals, &theta);
  PackRoots(p, layout.pole_sections, layout.pole_reals, &theta);
  return theta;
}

// theta for `count` roots (conjugate pairs as sections, reals paired into sections in order,
// the last one alone when the count is odd), plus one more real root `extra` when > 0.
void PackWeightRoots(const std::vector<std::complex<double>>& roots, double extra,
                     std::vector<double>* theta) {
  std::vector<double> reals;
  for (const std::complex<double>& r : roots) {
    if (std::abs(r.imag()) <= 1e-12 * std::abs(r)) {
      reals.push_back(-r.real());
    } else if (r.imag() > 0.0) {
      theta->push_back(std::log(-2.0 * r.real()));
      theta->push_back(std::log(std::norm(r)));
    }
  }
  if (extra > 0.0) reals.push_back(extra);
  for (size_t j = 0; j + 1 < reals.size(); j += 2) {
    theta->push_back(std::log(reals[j] + reals[j + 1]));
    theta->push_back(std::log(reals[j] * reals[j + 1]));
  }
  if (reals.size() % 2 == 1) theta->push_back(std::log(reals.back()));
}

// Roots of s^2 + a s + b (or s + z) as complex numbers.
void AppendRoots(const double* theta, int sections, int reals,
                 std::vector<std::complex<double>>* roots) {
  for (int j = 0; j < sections; ++j) {
    const double a = std::exp(theta[2 * j]), b = std::exp(theta[2 * j + 1]);
    const double disc = a * a - 4.0 * b;
    if (disc >= 0.0) {
      // Stable form of the two real roots (no cancellation in -a + sqrt(disc)).
      const double big = -0.5 * (a + std::sqrt(disc));
      roots->emplace_back(big, 0.0);
      roots->emplace_back(b / big, 0.0);
    } else {
      roots->emplace_back(-0.5 * a, 0.5 * std::sqrt(-disc));
      roots->emplace_back(-0.5 * a, -0.5 * std::sqrt(-disc));
    }
  }
  for (int j = 0; j < reals; ++j) roots->emplace_back(-std::exp(theta[2 * sections + j]), 0.0);
}

RationalWeight ToWeight(const Layout& layout, const std::vector<double>& theta) {
  RationalWeight w;
  w.integrators = layout.integrators;
  AppendRoots(theta.data(), layout.zero_sections, layout.zero_reals, &w.zeros);
  AppendRoots(theta.data() + 2 * layout.zero_sections + layout.zero_reals, layout.pole_sections,
              layout.pole_reals, &w.poles);
  return w;
}

// max r - min r of theta on the data (inf when a residual is not finite).
double Spread(const ShapeModel& model, const std::vector<double>& theta, double* r_min = nullptr) {
  std::vector<double> r(static_cast<size_t>(model.residuals()));
  if (!model.Residuals(theta.data(), r.data(), nullptr)) return kInf;
  if (r_min != nullptr) *r_min = *std::min_element(r.begin(), r.end());
  return *std::max_element(r.begin(), r.end()) - *std::min_element(r.begin(), r.end());
}

Status LeastSquaresStage(const ShapeModel& model, int max_iterations, std::vector<double>* theta) {
  const int n = static_cast<int>(theta->size());
  std::vector<double> x(*theta);
  x.push_back(0.0);
  ceres::Problem problem;
  problem.AddResidualBlock(new LeastSquaresCost(model), nullptr, x.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-8;
  options.parameter_tolerance = 1e-8;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (summary.termination_type == ceres::FAILURE) {
    return InternalError("Ceres failed (least-squares stage): " + summary.message);
  }
  theta->assign(x.begin(), x.begin() + n);
  return Status::Ok();
}

void MinimaxStage(const ShapeModel& model, int max_iterations, double lo, double hi,
                  std::vector<double>* theta) {
  for (double beta : {30.0, 200.0, 1500.0}) {
    std::vector<double> x(*theta);
    ceres::GradientProblemSolver::Options options;
    options.line_search_direction_type = ceres::BFGS;
    options.max_num_iterations = max_iterations;
    options.function_tolerance = 1e-10;
    options.gradient_tolerance = 1e-10;
    options.parameter_tolerance = 1e-10;
    options.logging_type = ceres::SILENT;
    ceres::GradientProblem problem(new MinimaxCost(model, beta, lo, hi));
    ceres::GradientProblemSolver::Summary summary;
    ceres::Solve(options, problem, x.data(), &summary);
    // Keep a stage only if it improved the exact spread (a failed line search may not).
    if (summary.termination_type != ceres::FAILURE && Spread(model, x) <= Spread(model, *theta)) {
      *theta = x;
    }
  }
}

}  // namespace

std::string_view WcMethodName(WcMethod method) {
  return method == WcMethod::kMinimax ? "minimax_sections" : "log_chebyshev_lp";
}

StatusOr<RationalWeight> FitMinimaxShape(const std::vector<double>& frequencies,
                                         const std::vector<double>& target, int integrators,
                                         double low_limit, double high_limit, int order,
                                         int max_iterations, const RationalWeight* start) {
  if (order < std::max(1, integrators) || frequencies.size() < 2 ||
      target.size() != frequencies.size()) {
    return InvalidArgument("order", "need order >= max(1, integrators) and matching samples");
  }
  ShapeData data;
  for (size_t k = 0; k < frequencies.size(); ++k) {
    if (!(target[k] > 0.0) || !std::isfinite(target[k])) {
      return InvalidArgument("f", "the target must be finite and > 0 (at " +
                                      std::to_string(frequencies[k]) + " rad/s)");
    }
    data.u.push_back(frequencies[k] * frequencies[k]);
    data.log_f.push_back(std::log(target[k]));
  }
  if (low_limit > 0.0) data.log_low = std::log(low_limit);
  if (high_limit > 0.0) data.log_high = std::log(high_limit);
  const Layout layout = LayoutFor(order, integrators);
  const ShapeModel model(layout, data);
  const double lo = frequencies.front(), hi = frequencies.back();
  // Parameters (logs of a, b, z) stay within reach of the grid: 6 decades beyond it (b is a
  // squared frequency, so its range is covered twice over).
  const double theta_lo = 2.0 * std::log(lo) - 6.0 * std::log(10.0);
  const double theta_hi = 2.0 * std::log(hi) + 6.0 * std::log(10.0);
  std::vector<double> theta;
  const bool warm = start != nullptr && start->integrators == integrators &&
                    static_cast<int>(start->zeros.size()) + 1 == order &&
                    start->order() + 1 == order;
  if (warm) {
    // The previous order's shape with a coinciding zero and pole (no effect on |W|) where its
    // residual is worst: the new pair starts from the old optimum.
    std::vector<double> r(frequencies.size());
    double r_max = -kInf, r_min = kInf;
    for (size_t k = 0; k < frequencies.size(); ++k) {
      r[k] = std::log(start->Magnitude(frequencies[k])) - data.log_f[k];
      r_max = std::max(r_max, r[k]);
      r_min = std::min(r_min, r[k]);
    }
    size_t worst = 0;
    for (size_t k = 0; k < r.size(); ++k) {
      if (std::abs(r[k] - 0.5 * (r_max + r_min)) > std::abs(r[worst] - 0.5 * (r_max + r_min))) {
        worst = k;
      }
    }
    PackWeightRoots(start->zeros, frequencies[worst], &theta);
    PackWeightRoots(start->poles, frequencies[worst], &theta);
  } else {
    theta = InterleavedStart(layout, lo, hi);
    RDESIGN_RETURN_IF_ERROR(LeastSquaresStage(model, max_iterations, &theta));
  }
  MinimaxStage(model, max_iterations, theta_lo, theta_hi, &theta);
  RationalWeight weight = ToWeight(layout, theta);
  // The gain that makes the smallest ratio on the data (and limits) 1.
  double r_min = 0.0;
  if (!std::isfinite(Spread(model, theta, &r_min))) {
    return InternalError("the order-" + std::to_string(order) + " fit is not finite on the grid");
  }
  weight.gain = std::exp(-r_min);
  return weight;
}

}  // namespace rdesign::weighting
