// The project's fit of (b', c1, kp): variable projection with an exact constrained inner solve.
//
// phi(kp) = min over (b', c1) of sum_i (b' + c1 x_i(kp) - e_i)^2 subject to d_i >= e_i,
// b' >= 0, c1 >= 0, solved exactly by SolveCoverLeastSquares. The inner problem is a strictly
// convex QP whose active constraints have independent gradients (1, x_j), so phi is C^1
// (its derivative is the Lagrangian's partial derivative in kp). Ceres minimises phi over
// t = log kp with a BFGS line search; the gradient is a central difference of phi (exact to
// O(h^2) on each smooth piece). Every iterate is feasible, so there is no final projection and
// no penalty parameter to tune.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "rdesign/weighting/weighting.h"

namespace rdesign::weighting {
namespace {

class ProjectedObjective final : public ceres::FirstOrderFunction {
 public:
  ProjectedObjective(const CoverProblem& problem, double t_min, double t_max, double scale)
      : problem_(problem), t_min_(t_min), t_max_(t_max), scale_(scale) {}

  double Phi(double t) const {
    return SolveCoverLeastSquares(BoundBasis(problem_, std::exp(t)), problem_.e).objective / scale_;
  }

  bool Evaluate(const double* parameters, double* cost, double* gradient) const override {
    const double t = parameters[0];
    ++evaluations_;
    if (!std::isfinite(t)) return false;
    // Outside [t_min, t_max]: phi at the nearest end plus a quadratic wall, so the line
    // search is pushed back instead of seeing a flat (zero-gradient) plateau.
    const double tc = std::clamp(t, t_min_, t_max_);
    const double wall = 1e3 * (t - tc) * (t - tc);
    *cost = Phi(tc) + wall;
    if (!std::isfinite(*cost)) return false;
    if (gradient != nullptr) {
      const double h = 1e-6;
      const double lo = std::max(t_min_, tc - h);
      const double hi = std::min(t_max_, tc + h);
      gradient[0] = (Phi(hi) - Phi(lo)) / (hi - lo) + 2e3 * (t - tc);
    }
    return true;
  }
  int NumParameters() const override { return 1; }
  int evaluations() const { return evaluations_; }

 private:
  const CoverProblem& problem_;
  double t_min_;
  double t_max_;
  double scale_;
  mutable int evaluations_ = 0;
};

class StopOnControl final : public ceres::IterationCallback {
 public:
  explicit StopOnControl(const RunControl& control) : control_(control) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    status = control_.Check("the joint Ceres fit");
    return status.ok() ? ceres::SOLVER_CONTINUE : ceres::SOLVER_ABORT;
  }
  Status status;

 private:
  const RunControl& control_;
};

}  // namespace

RelaxedStart SolveRelaxedCover(const CoverProblem& problem) {
  // |-w^2 + j kp w| <= w^2 + kp w (the 1-norm of (w^2, kp w)), with equality in the limits
  // kp << w and kp >> w, so d_lin = b' + c1 s w^2 + c2 s w is linear in (b', c1, c2) and the
  // covering problem becomes a convex QP. For fixed c2 it is the exact two-parameter problem
  // with e_i - c2 s_i w_i in place of e_i; its value is convex in c2 (partial minimisation of
  // a convex QP), so a golden-section search on c2 finds the global optimum.
  const size_t n = problem.e.size();
  std::vector<double> quadratic(n), linear(n);
  double e_max = 0.0, linear_min = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    const double w = problem.frequencies_rad_s[i];
    quadratic[i] = problem.sigma_g0[i] * w * w;
    linear[i] = problem.sigma_g0[i] * w;
    e_max = std::max(e_max, problem.e[i]);
    linear_min = std::min(linear_min, linear[i]);
  }
  std::vector<double> shifted(n);
  auto value = [&](double c2, LinearFit* fit) {
    for (size_t i = 0; i < n; ++i) shifted[i] = problem.e[i] - c2 * linear[i];
    *fit = SolveCoverLeastSquares(quadratic, shifted);
    return fit->objective;
  };
  // Beyond c2 = max e / min(s w) every shifted target is <= 0 and the value only grows.
  double lo = 0.0, hi = e_max / linear_min;
  const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
  LinearFit fit_a, fit_b;
  double a = hi - golden * (hi - lo), b = lo + golden * (hi - lo);
  double fa = value(a, &fit_a), fb = value(b, &fit_b);
  for (int iteration = 0; iteration < 100 && hi - lo > 1e-15 * hi; ++iteration) {
    if (fa <= fb) {
      hi = b;
      b = a;
      fb = fa;
      a = hi - golden * (hi - lo);
      fa = value(a, &fit_a);
    } else {
      lo = a;
      a = b;
      fa = fb;
      b = lo + golden * (hi - lo);
      fb = value(b, &fit_b);
    }
  }
  RelaxedStart start;
  start.c2 = 0.5 * (lo + hi);
  LinearFit fit;
  start.objective = value(start.c2, &fit);
  start.b_prime = fit.b;
  start.c1 = fit.c;
  start.kp = fit.c > 0.0 ? start.c2 / fit.c : std::numeric_limits<double>::infinity();
  return start;
}

Status JointFitOptions::Validate() const {
  const bool given = kp_min != 0.0 || kp_max != 0.0;
  if (given && !(kp_min > 0.0 && kp_max > kp_min && std::isfinite(kp_max))) {
    return InvalidArgument("kp_max", "kp range must satisfy 0 < kp_min < kp_max");
  }
  if (kp_start != 0.0 && !(kp_start > 0.0 && std::isfinite(kp_start))) {
    return InvalidArgument("kp_start", "must be > 0");
  }
  if (max_iterations < 1) return InvalidArgument("max_iterations", "must be >= 1");
  if (!(function_tolerance > 0.0) || !(gradient_tolerance > 0.0)) {
    return InvalidArgument("function_tolerance", "tolerances must be > 0");
  }
  return Status::Ok();
}

namespace {

struct LocalSolve {
  double t = 0.0;
  double objective = 0.0;
  int iterations = 0;
  int evaluations = 0;
  std::string termination;
};

// One BFGS descent of phi over t = log kp from `t_start`.
StatusOr<LocalSolve> DescendFrom(const CoverProblem& problem, const JointFitOptions& options,
                                 double t_start, double t_min, double t_max,
                                 const RunControl& control) {
  const double start_objective =
      SolveCoverLeastSquares(BoundBasis(problem, std::exp(t_start)), problem.e).objective;
  // Scale the cost to about 1 at the start, so the tolerances are relative.
  const double scale = start_objective > 0.0 ? start_objective : 1.0;
  ceres::GradientProblemSolver::Options solver_options;
  solver_options.line_search_direction_type = ceres::BFGS;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.logging_type = ceres::SILENT;
  // Bisection: phi is exactly flat in places, where polynomial interpolation degenerates.
  solver_options.line_search_interpolation_type = ceres::BISECTION;
  StopOnControl stop(control);
  solver_options.callbacks.push_back(&stop);
  auto* objective = new ProjectedObjective(problem, t_min, t_max, scale);
  ceres::GradientProblem gradient_problem(objective);
  ceres::GradientProblemSolver::Summary summary;
  LocalSolve local;
  local.t = t_start;
  ceres::Solve(solver_options, gradient_problem, &local.t, &summary);
  RDESIGN_RETURN_IF_ERROR(stop.status);
  if (summary.termination_type == ceres::FAILURE || !std::isfinite(local.t)) {
    return InternalError("Ceres failed: " + summary.message);
  }
  local.t = std::clamp(local.t, t_min, t_max);
  local.objective =
      SolveCoverLeastSquares(BoundBasis(problem, std::exp(local.t)), problem.e).objective;
  // A line search never returns worse than its start; keep the start if rounding says so.
  if (!(local.objective <= start_objective)) {
    local.t = t_start;
    local.objective = start_objective;
  }
  local.iterations = std::max(0, static_cast<int>(summary.iterations.size()) - 1);
  local.evaluations = objective->evaluations();
  local.termination = ceres::TerminationTypeToString(summary.termination_type);
  return local;
}

}  // namespace

CoverFit FitJointCeres(const CoverProblem& problem, const JointFitOptions& options,
                       const RunControl& control) {
  CoverFit fit;
  fit.method = "ceres_variable_projection";
  if (Status s = problem.Validate(); !s.ok()) {
    fit.summary = s.ToString();
    return fit;
  }
  if (Status s = options.Validate(); !s.ok()) {
    fit.summary = s.ToString();
    return fit;
  }
  const double w_min = problem.frequencies_rad_s.front();
  const double w_max = problem.frequencies_rad_s.back();
  const double kp_min = options.kp_min > 0.0 ? options.kp_min : w_min / 100.0;
  const double kp_max = options.kp_max > 0.0 ? options.kp_max : w_max * 100.0;
  const double t_min = std::log(kp_min);
  const double t_max = std::log(kp_max);

  // Starts. phi(kp) can be flat (exactly, where the optimal c1 is 0, or nearly, as kp -> 0)
  // and has local maxima in measured cases, so no single local start is robust. Default: the
  // convex relaxation's kp, both ends of the interval, and one start per decade in between
  // (deterministic); each is refined by Ceres and the best kept. A given kp_start is used alone.
  std::vector<double> starts;
  if (options.kp_start > 0.0) {
    starts.push_back(std::clamp(options.kp_start, kp_min, kp_max));
  } else {
    const RelaxedStart relaxed = SolveRelaxedCover(problem);
    starts.push_back(relaxed.c2 > 0.0 ? std::clamp(relaxed.kp, kp_min, kp_max) : kp_min);
    starts.push_back(kp_min);
    starts.push_back(kp_max);
    for (double kp = kp_min * 10.0; kp < kp_max; kp *= 10.0) starts.push_back(kp);
  }
  LocalSolve best;
  best.objective = std::numeric_limits<double>::infinity();
  for (double start : starts) {
    auto local = DescendFrom(problem, options, std::log(start), t_min, t_max, control);
    if (!local.ok()) {
      fit.summary = local.status().ToString();
      return fit;
    }
    fit.iterations += local->iterations;
    fit.evaluations += local->evaluations;
    if (local->objective < best.objective) {
      best = *local;
      fit.start_kp = start;
    }
  }
  fit.grid_size = static_cast<int>(starts.size());
  fit.kp = std::exp(best.t);
  const std::vector<double> x = BoundBasis(problem, fit.kp);
  const LinearFit inner = SolveCoverLeastSquares(x, problem.e);
  fit.b_prime = inner.b;
  fit.c1 = inner.c;
  fit.c2 = fit.kp * inner.c;
  fit.objective = inner.objective;
  fit.min_margin = inner.min_margin;
  fit.d.resize(x.size());
  for (size_t i = 0; i < x.size(); ++i) fit.d[i] = inner.b + inner.c * x[i];
  fit.success = true;
  const bool at_bound = fit.kp <= kp_min * (1 + 1e-9) || fit.kp >= kp_max * (1 - 1e-9);
  fit.summary = "Ceres BFGS on log kp with exact constrained (b', c1), " +
                std::to_string(starts.size()) +
                " start(s), best from kp = " + std::to_string(fit.start_kp) + ": " +
                best.termination + "; " + std::to_string(fit.iterations) + " iterations in all" +
                (at_bound ? "; kp is at an end of its search interval" : "");
  return fit;
}

}  // namespace rdesign::weighting
