// Robust pole choice for the sliding motion: the constructive start (Theorem 3, re-derived from
// the interlacing argument, see docs/placement.md) and the Ipopt design that maximises the
// stability margin sigma ("max_margin") or minimises the coefficient norm for a required sigma
// ("min_gain") subject to Theorem 2 i-iii with explicit margins.
#pragma once

#include <string>
#include <vector>

#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/placement/sliding_mode.h"

namespace rdesign::placement {

// Options of the pole design. Frequencies in rad/s.
struct DesignOptions {
  enum class Objective { kMaxMargin, kMinGain };
  // "max_margin": largest sigma (so largest tolerated sup |dA_j|); "min_gain": smallest
  // ||[k, p0, pb0, p, pb]||_2 for sigma >= required_sigma. Default max_margin.
  Objective objective = Objective::kMaxMargin;
  // Margin on conditions i-ii: sign Re L / |L| >= phase_margin and sign Im L / |L| >=
  // phase_margin (the sine of the angular distance of L from its quadrant's edges). Default
  // sin(5 deg) = 0.0872.
  double phase_margin = 0.08715574274765817;
  // sigma must exceed (1 + sigma_margin) sup |dA_j| (condition v with a margin). Default 0.1.
  double sigma_margin = 0.1;
  // For min_gain: the sigma to reach; <= 0 means (1 + sigma_margin) sup |dA_j|. Default 0.
  double required_sigma = 0.0;
  // |lambda_a - lambda_b|^2 >= s^2 (|lambda_a|^2 + |lambda_b|^2) / 2 for every two poles:
  // keeps the distinct-pole formulas and the eigenvalues accurate. Default s = 0.1.
  double min_pole_separation = 0.1;
  // |lambda| <= max_pole_modulus (a bandwidth limit); <= 0 means 20 x the largest of sqrt(h),
  // sqrt(A_j0). Default 0.
  double max_pole_modulus = 0.0;
  // When true (default), a design whose best sigma cannot exceed the required sigma is
  // INFEASIBLE (binding: condition v). When false, the best-sigma design is returned anyway
  // and Theorem 2 reports v as failing (to study how conservative the theorem is).
  bool enforce_sigma_condition = true;
  // max_margin: weight of a strictly convex term, the squared distance of the pole variables
  // (logarithms of every decay and frequency) from the Theorem 3 start, added to -log sigma.
  // sigma alone leaves the poles it does not depend on free and the interior point method
  // stalls; the term makes the optimum unique and regular, and a proximal polish re-centred
  // on the first optimum recovers most of the sigma it costs (docs/placement.md). In [0, 1];
  // default 0.001.
  double spread_weight = 0.001;
  // Ipopt: convergence tolerance (default 1e-8) and iteration limit (default 500).
  double tolerance = 1e-8;
  int max_iterations = 500;

  Status Validate() const;
};

std::string ObjectiveName(DesignOptions::Objective objective);

// Constant problem data of one design (immutable, shareable).
struct DesignProblem {
  arm::ModalData nominal;
  UncertaintyMeasure uncertainty;
  DesignOptions options;
};

// The Theorem 3 start: pair k (k = 0..r, in the order of the ascending interlacing frequencies
// w_k) gets natural frequency rho w_k and damping zeta, the real pole sits at
// -max(w_r cot(eps), ...) within the modulus bound; (rho, zeta, eps) are chosen on a grid to
// maximise the smallest margin of conditions i-ii. See docs/placement.md for why this lands
// Lambda(j w_k) in the quadrant that i-ii need.
struct ConstructiveStart {
  PoleSet poles;
  double rho = 0.0, zeta = 0.0, eps = 0.0;
  double phase_margin = 0.0;  // smallest normalised margin of i-ii (> 0: i-ii hold)
  double sigma = 0.0;         // -max Re(pole)
};
StatusOr<ConstructiveStart> Theorem3Start(const DesignProblem& problem);

// Smallest normalised margin of conditions i-ii for `poles` (see EvaluateTheorem2).
double InterlacingMargin(const arm::ModalData& nominal, const PoleSet& poles);

// The result of the Ipopt design. Starts failed.
struct DesignResult {
  Status status = InternalError("design not run");
  PoleSet poles;
  SwitchingCoefficients coefficients;
  double sigma = 0.0;            // achieved -max Re(pole)
  double objective = 0.0;        // sigma (max_margin) or coefficient norm (min_gain)
  double start_objective = 0.0;  // the same quantity at the Theorem 3 start
  ConstructiveStart start;
  int iterations = 0;
  std::string ipopt_status;
  double max_constraint_violation = 0.0;  // measured at the returned poles
  double max_pole_modulus = 0.0;          // the bound used
  double required_sigma = 0.0;            // the sigma condition v needs (with margin)
  std::string summary;

  bool is_success() const { return status.ok(); }
};

// Runs the design. Ipopt 3.11 on Debian uses MUMPS, which is not thread-safe: solves are
// serialised by a process-wide mutex (design.cc). Polls control.Check each Ipopt iteration.
// INFEASIBLE, naming the binding condition, when no poles satisfy the constraints.
DesignResult DesignPoles(const DesignProblem& problem, const RunControl& control);

// The constraint values of a pole set, grouped by condition, for the tests and the report:
// each >= 0 when satisfied (scaled by the modulus bound where dimensional).
struct ConstraintCheck {
  double interlacing = 0.0;   // min over i-ii of (normalised margin - phase_margin)
  double sigma_excess = 0.0;  // sigma - required sigma (min_gain) or sigma - 0 (max_margin)
  double separation = 0.0;    // min over pole pairs of the separation constraint (normalised)
  double modulus = 0.0;       // max_pole_modulus - max |pole|
  bool all_hold(double tolerance = 1e-7) const;
};
ConstraintCheck CheckConstraints(const DesignProblem& problem, const PoleSet& poles,
                                 double max_pole_modulus, double required_sigma);

}  // namespace rdesign::placement
