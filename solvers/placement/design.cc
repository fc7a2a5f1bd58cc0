#include "rdesign/placement/design.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>

#include "IpIpoptApplication.hpp"
#include "placement/pole_design_internal.h"

namespace rdesign::placement {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Num(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}

// Debian's Ipopt 3.11 is built with the sequential MUMPS (libdmumps_seq), which keeps global
// state and is NOT thread-safe: two concurrent solves in one process corrupt each other. Every
// Ipopt solve in rdesign takes this process-wide lock (the only shared mutable state in
// solvers/, see docs/architecture.md). Concurrent requests therefore queue for the solver.
std::mutex& IpoptMutex() {
  static std::mutex mutex;
  return mutex;
}

double LargestInterlacingFrequency(const arm::ModalData& nominal) {
  double w = std::sqrt(nominal.h);
  for (double a : nominal.A) w = std::max(w, std::sqrt(a));
  return w;
}

double ResolvedModulus(const DesignProblem& problem) {
  return problem.options.max_pole_modulus > 0.0
             ? problem.options.max_pole_modulus
             : 20.0 * LargestInterlacingFrequency(problem.nominal);
}

double ResolvedRequiredSigma(const DesignProblem& problem) {
  return problem.options.required_sigma > 0.0
             ? problem.options.required_sigma
             : (1.0 + problem.options.sigma_margin) * problem.uncertainty.sup_abs_dA;
}

// |a - b|^2 / ((|a|^2 + |b|^2) / 2) - s^2 >= 0: the separation constraint in relative form.
double SeparationValue(Complex a, Complex b, double s) {
  return std::norm(a - b) / ((std::norm(a) + std::norm(b)) / 2.0) - s * s;
}

}  // namespace

std::string ObjectiveName(DesignOptions::Objective objective) {
  return objective == DesignOptions::Objective::kMaxMargin ? "max_margin" : "min_gain";
}

Status DesignOptions::Validate() const {
  if (!(phase_margin >= 0.0 && phase_margin < 0.7)) {
    return InvalidArgument("phase_margin", "must be in [0, 0.7) (got " + Num(phase_margin) + ")");
  }
  if (!(sigma_margin >= 0.0 && std::isfinite(sigma_margin))) {
    return InvalidArgument("sigma_margin", "must be >= 0");
  }
  if (!(std::isfinite(required_sigma) && required_sigma >= 0.0)) {
    return InvalidArgument("required_sigma", "must be >= 0");
  }
  if (!(min_pole_separation >= 0.0 && min_pole_separation < 1.0)) {
    return InvalidArgument("min_pole_separation", "must be in [0, 1)");
  }
  if (!(std::isfinite(max_pole_modulus) && max_pole_modulus >= 0.0)) {
    return InvalidArgument("max_pole_modulus", "must be >= 0 (0: automatic)");
  }
  if (!(tolerance > 0.0 && tolerance < 1e-2))
    return InvalidArgument("tolerance", "must be in (0, 1e-2)");
  if (!(std::isfinite(spread_weight) && spread_weight >= 0.0 && spread_weight <= 1.0)) {
    return InvalidArgument("spread_weight", "must be in [0, 1] (got " + Num(spread_weight) + ")");
  }
  if (max_iterations < 1 || max_iterations > 100000) {
    return InvalidArgument("max_iterations", "must be in [1, 100000]");
  }
  return Status::Ok();
}

double InterlacingMargin(const arm::ModalData& nominal, const PoleSet& poles) {
  double margin = std::numeric_limits<double>::infinity();
  for (const InterlacingPoint& p : InterlacingPoints(nominal)) {
    const Complex L = poles.Evaluate(Complex(0.0, p.omega));
    const double magnitude = std::abs(L);
    margin = std::min({margin, p.sign * L.real() / magnitude, p.sign * L.imag() / magnitude});
  }
  return margin;
}

bool ConstraintCheck::all_hold(double tolerance) const {
  return interlacing >= -tolerance && sigma_excess >= -tolerance && separation >= -tolerance &&
         modulus >= -tolerance;
}

ConstraintCheck CheckConstraints(const DesignProblem& problem, const PoleSet& poles,
                                 double max_pole_modulus, double required_sigma) {
  ConstraintCheck check;
  check.interlacing = InterlacingMargin(problem.nominal, poles) - problem.options.phase_margin;
  const std::vector<Complex> all = poles.All();
  double sigma = std::numeric_limits<double>::infinity(), largest = 0.0;
  for (const Complex& p : all) {
    sigma = std::min(sigma, -p.real());
    largest = std::max(largest, std::abs(p));
  }
  check.sigma_excess = (sigma - required_sigma) / max_pole_modulus;
  check.modulus = (max_pole_modulus - largest) / max_pole_modulus;
  check.separation = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t j = i + 1; j < all.size(); ++j) {
      check.separation = std::min(
          check.separation, SeparationValue(all[i], all[j], problem.options.min_pole_separation));
    }
  }
  return check;
}

StatusOr<ConstructiveStart> Theorem3Start(const DesignProblem& problem) {
  const arm::ModalData& nominal = problem.nominal;
  RDESIGN_RETURN_IF_ERROR(CheckTheorem1Preconditions(nominal));
  const std::vector<InterlacingPoint> points = InterlacingPoints(nominal);
  const int r = nominal.modes();
  const double modulus = ResolvedModulus(problem);
  const double w_top = points.back().omega;
  if (w_top >= 0.95 * modulus) {
    return Infeasible("condition i: the interlacing frequency sqrt(" + points.back().label +
                      ") = " + Num(w_top) + " rad/s is not below the pole modulus bound " +
                      Num(modulus) + " rad/s; no pole set can interlace with it");
  }
  ConstructiveStart best;
  best.phase_margin = -std::numeric_limits<double>::infinity();
  const double ts[] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9};
  const double zetas[] = {0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.5};
  const double epsilons[] = {kPi / 24, kPi / 12, kPi / 8, kPi / 6, kPi / 4};
  for (double t : ts) {
    for (double zeta : zetas) {
      for (double eps : epsilons) {
        PoleSet poles;
        bool usable = true;
        for (int k = 0; k <= r; ++k) {
          const double w_next = k < r ? points[k + 1].omega : 3.0 * points[k].omega;
          double omega = std::pow(points[k].omega, 1.0 - t) * std::pow(w_next, t);
          omega = std::min(omega, 0.95 * modulus / std::max(1.0, zeta + 1.0));
          if (zeta < 1.0) {
            const Complex pole(-zeta * omega, omega * std::sqrt(1.0 - zeta * zeta));
            poles.first.push_back(pole);
            poles.second.push_back(std::conj(pole));
          } else {
            const double root = std::sqrt(zeta * zeta - 1.0);
            poles.first.push_back(Complex(-omega * (zeta + root), 0.0));
            poles.second.push_back(Complex(-omega * (zeta - root), 0.0));
          }
        }
        poles.real = -std::min(w_top / std::tan(eps), 0.9 * modulus);
        if (!poles.Validate(1e-6).ok()) usable = false;
        if (!usable) continue;
        const ConstraintCheck check = CheckConstraints(problem, poles, modulus, 0.0);
        if (check.separation < 0.0 || check.modulus < 0.0) continue;
        const double margin = InterlacingMargin(nominal, poles);
        if (margin > best.phase_margin) {
          best.poles = poles;
          best.rho = t;
          best.zeta = zeta;
          best.eps = eps;
          best.phase_margin = margin;
        }
      }
    }
  }
  if (best.poles.pairs() == 0) {
    return Infeasible(
        "Theorem 3 start: no candidate satisfies the pole separation and modulus "
        "bounds");
  }
  best.sigma = internal::SigmaOf(best.poles);
  return best;
}

namespace {

struct SolveOutcome {
  Status status;
  PoleSet poles;
  int iterations = 0;
  std::string ipopt_status;
  internal::PrimalDual end;  // Ipopt's final point (for a warm start)
};

std::string ApplicationStatusName(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    default:
      return "Ipopt status " + std::to_string(static_cast<int>(status));
  }
}

// Solves from `start`: a cold start from its x, or, with duals, a warm start (the point of a
// solve of the same constraints, a nearby objective).
SolveOutcome Solve(const DesignProblem& problem, const internal::PoleDesignNlp& nlp,
                   const internal::PrimalDual& start, const RunControl& control,
                   int max_iterations) {
  SolveOutcome outcome;
  Ipopt::SmartPtr<internal::PoleDesignTnlp> tnlp =
      new internal::PoleDesignTnlp(nlp, start, control, max_iterations);
  std::lock_guard<std::mutex> lock(IpoptMutex());  // MUMPS is not thread-safe (see above)
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  app->Options()->SetNumericValue("tol", problem.options.tolerance);
  app->Options()->SetNumericValue("constr_viol_tol", 1e-9);
  app->Options()->SetIntegerValue("max_iter", max_iterations);
  if (start.has_duals()) {
    // Keep the previous optimum: no push into the interior, a barrier near its end value.
    app->Options()->SetStringValue("warm_start_init_point", "yes");
    app->Options()->SetNumericValue("warm_start_bound_push", 1e-9);
    app->Options()->SetNumericValue("warm_start_slack_bound_push", 1e-9);
    app->Options()->SetNumericValue("warm_start_mult_bound_push", 1e-9);
    app->Options()->SetNumericValue("mu_init", 1e-6);
  }
  // "": no options file. Initialize() would read ./ipopt.opt, so a stray file in the working
  // directory could silently change every design (it does: bound_push there changes sigma).
  if (app->Initialize("") != Ipopt::Solve_Succeeded) {
    outcome.status = InternalError("Ipopt failed to initialise");
    return outcome;
  }
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(tnlp);
  outcome.ipopt_status = ApplicationStatusName(status);
  outcome.iterations = tnlp->iterations();
  if (!tnlp->interrupted().ok()) {
    outcome.status = tnlp->interrupted();
    return outcome;
  }
  if (tnlp->solution().empty()) {
    outcome.status = InternalError("Ipopt returned no point (" + outcome.ipopt_status + ")");
    return outcome;
  }
  outcome.poles = nlp.ToPoles(tnlp->solution().data());
  outcome.end = tnlp->primal_dual_solution();
  // Prefer the best feasible point seen when the final one is infeasible or worse (Ipopt can
  // end at its iteration limit outside the feasible set).
  if (!tnlp->best_feasible().empty()) {
    std::vector<double> final_g(nlp.constraints());
    double final_f = 0.0;
    nlp.Evaluate(tnlp->solution().data(), &final_f, final_g.data());
    const bool final_feasible =
        std::all_of(final_g.begin(), final_g.end(), [](double g) { return g >= -1e-7; });
    std::vector<double> best_g(nlp.constraints());
    double best_f = 0.0;
    nlp.Evaluate(tnlp->best_feasible().data(), &best_f, best_g.data());
    if (!final_feasible || best_f < final_f) {
      outcome.poles = nlp.ToPoles(tnlp->best_feasible().data());
      outcome.end = internal::PrimalDual::Cold(tnlp->best_feasible());
      outcome.ipopt_status += " (best feasible iterate)";
    }
  }
  outcome.status = Status::Ok();
  return outcome;
}

internal::PoleLayout LayoutOf(const PoleSet& poles, double scale) {
  internal::PoleLayout layout;
  for (int n = 0; n < poles.pairs(); ++n)
    layout.complex_pair.push_back(poles.first[n].imag() != 0.0);
  layout.scale = scale;
  return layout;
}

// The condition that is violated most at `poles` (for INFEASIBLE messages).
std::string BindingCondition(const ConstraintCheck& check) {
  struct Item {
    double value;
    const char* name;
  };
  const Item items[] = {
      {check.interlacing, "Theorem 2 i-ii (interlacing of Lambda(j sqrt(h)), Lambda(j sqrt(A_j)))"},
      {check.sigma_excess, "Theorem 2 v (sigma > sup |dA_j|)"},
      {check.separation, "minimum pole separation"},
      {check.modulus, "pole modulus bound"}};
  const Item* worst = &items[0];
  for (const Item& item : items) {
    if (item.value < worst->value) worst = &item;
  }
  return worst->name;
}

// Polish, a proximal step: the strictly convex term re-centred on the optimum `a` with
// `weight`, warm-started from a's end, so it no longer pulls towards the Theorem 3 start (whose
// pull costs sigma). `a` is replaced only when Ipopt converges within kPolishIterations to a
// larger sigma with every constraint satisfied. Fails only when the run was cancelled.
constexpr int kPolishSteps = 2;  // weights spread_weight / 10, / 100
constexpr int kPolishIterations = 30;
Status Polish(double weight, const DesignProblem& margin_problem, const RunControl& control,
              internal::PoleDesignNlp* nlp, SolveOutcome* a, DesignResult* result) {
  nlp->SetAnchor(a->poles, weight);
  SolveOutcome polished =
      Solve(margin_problem, *nlp, a->end, control,
            std::min(kPolishIterations, margin_problem.options.max_iterations));
  if (!polished.status.ok() && !control.Check("pole design").ok()) return polished.status;
  result->iterations += polished.iterations;
  if (polished.status.ok() && polished.ipopt_status == "Solve_Succeeded" &&
      internal::SigmaOf(polished.poles) > internal::SigmaOf(a->poles) &&
      CheckConstraints(margin_problem, polished.poles, result->max_pole_modulus, 0.0)
          .all_hold(1e-7)) {
    *a = polished;
    result->ipopt_status = a->ipopt_status + " (polished)";
  }
  return Status::Ok();
}

}  // namespace

DesignResult DesignPoles(const DesignProblem& problem, const RunControl& control) {
  DesignResult result;
  if (Status s = problem.options.Validate(); !s.ok()) {
    result.status = s;
    return result;
  }
  const int r = problem.nominal.modes();
  if (r > internal::kMaxModes) {
    result.status = InvalidArgument(
        "modes", "the Ipopt design supports r <= " + std::to_string(internal::kMaxModes));
    return result;
  }
  result.max_pole_modulus = ResolvedModulus(problem);
  result.required_sigma = ResolvedRequiredSigma(problem);
  auto start = Theorem3Start(problem);
  if (!start.ok()) {
    result.status = start.status();
    return result;
  }
  result.start = *start;
  const double scale = LargestInterlacingFrequency(problem.nominal);
  const internal::PoleLayout layout = LayoutOf(start->poles, scale);

  // Phase A: the largest sigma with i-iii, separation and modulus bound.
  DesignProblem margin_problem = problem;
  margin_problem.options.objective = DesignOptions::Objective::kMaxMargin;
  internal::PoleDesignNlp margin_nlp(margin_problem, layout, start->poles,
                                     result.max_pole_modulus, 0.0, 1.0);
  margin_nlp.SetAnchor(start->poles, problem.options.spread_weight);
  SolveOutcome a = Solve(margin_problem, margin_nlp,
                         internal::PrimalDual::Cold(margin_nlp.FromPoles(start->poles)), control,
                         problem.options.max_iterations);
  result.iterations = a.iterations;
  result.ipopt_status = a.ipopt_status;
  if (!a.status.ok()) {
    result.status = a.status;
    return result;
  }
  for (int step = 1; step <= kPolishSteps && problem.options.spread_weight > 0.0; ++step) {
    Status polish = Polish(problem.options.spread_weight / std::pow(10.0, step), margin_problem,
                           control, &margin_nlp, &a, &result);
    if (!polish.ok()) {
      result.status = polish;
      return result;
    }
  }
  ConstraintCheck check_a = CheckConstraints(margin_problem, a.poles, result.max_pole_modulus, 0.0);
  if (!check_a.all_hold(1e-7)) {
    result.status = Infeasible("no poles satisfy the design constraints (Ipopt: " + a.ipopt_status +
                               "); binding: " + BindingCondition(check_a));
    return result;
  }
  const double sigma_a = internal::SigmaOf(a.poles);
  const bool sigma_short = sigma_a < result.required_sigma;
  if (sigma_short && problem.options.enforce_sigma_condition) {
    result.status = Infeasible(
        "binding: Theorem 2 v (sigma > sup |dA_j|): the uncertainty needs sigma >= " +
        Num(result.required_sigma) + " (sup |dA_j| = " + Num(problem.uncertainty.sup_abs_dA) +
        ", margin " + Num(problem.options.sigma_margin) +
        ") but the largest sigma with i-iii, the pole separation and |pole| <= " +
        Num(result.max_pole_modulus) + " is " + Num(sigma_a));
    result.poles = a.poles;
    result.sigma = sigma_a;
    return result;
  }
  PoleSet chosen = a.poles;
  if (problem.options.objective == DesignOptions::Objective::kMinGain && !sigma_short) {
    // Phase B: smallest coefficient norm with sigma >= required, from the phase A optimum.
    auto norm2 = [&](const PoleSet& poles) {
      auto c = ExplicitCoefficients(problem.nominal, poles);
      return c.ok() ? c->AsVector().squaredNorm() : std::numeric_limits<double>::infinity();
    };
    const double normaliser = std::max(norm2(a.poles), 1e-300);
    const internal::PoleDesignNlp gain_nlp(problem, layout, start->poles,
                                           result.max_pole_modulus, result.required_sigma,
                                           1.0 / normaliser);
    SolveOutcome b = Solve(problem, gain_nlp,
                           internal::PrimalDual::Cold(gain_nlp.FromPoles(a.poles)), control,
                           problem.options.max_iterations);
    result.iterations += b.iterations;
    result.ipopt_status = b.ipopt_status;
    if (!b.status.ok()) {
      result.status = b.status;
      return result;
    }
    const ConstraintCheck check_b =
        CheckConstraints(problem, b.poles, result.max_pole_modulus, result.required_sigma);
    if (check_b.all_hold(1e-7) && norm2(b.poles) <= norm2(a.poles)) chosen = b.poles;
  }
  auto coefficients = ExplicitCoefficients(problem.nominal, chosen);
  if (!coefficients.ok()) {
    result.status = coefficients.status().WithContext("designed poles");
    return result;
  }
  result.poles = chosen;
  result.coefficients = *coefficients;
  result.sigma = internal::SigmaOf(chosen);
  const ConstraintCheck final_check = CheckConstraints(
      problem, chosen, result.max_pole_modulus,
      problem.options.objective == DesignOptions::Objective::kMinGain && !sigma_short
          ? result.required_sigma
          : 0.0);
  result.max_constraint_violation =
      std::max({0.0, -final_check.interlacing, -final_check.sigma_excess, -final_check.separation,
                -final_check.modulus});
  if (problem.options.objective == DesignOptions::Objective::kMaxMargin) {
    result.objective = result.sigma;
    result.start_objective = start->sigma;
  } else {
    result.objective = result.coefficients.AsVector().norm();
    auto start_c = ExplicitCoefficients(problem.nominal, start->poles);
    result.start_objective =
        start_c.ok() ? start_c->AsVector().norm() : std::numeric_limits<double>::infinity();
  }
  result.summary = ObjectiveName(problem.options.objective) + ": sigma = " + Num(result.sigma) +
                   " (Theorem 3 start " + Num(start->sigma) + "), required " +
                   Num(result.required_sigma) + ", Ipopt " + result.ipopt_status;
  if (sigma_short) {
    result.summary += "; WARNING: sigma is below the required " + Num(result.required_sigma) +
                      " (Theorem 2 v fails; enforce_sigma_condition = false)";
  }
  result.status = Status::Ok();
  return result;
}

}  // namespace rdesign::placement
