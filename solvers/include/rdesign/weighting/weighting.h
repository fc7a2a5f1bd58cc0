// The uncertainty weighting-function design of Fu, Yao, Han (2009) (docs/weighting.md):
//
//   e_i  = max_k sigma_max(X_k(jw_i))   (X_k: the error form, default the input inverse-
//                                         multiplicative P_k^-1 (P0 - P_k) of eq. (7)/(13))
//   x_i  = |-w_i^2 + j kp w_i| sigma_max(G0(jw_i)),  d_i = b' + c1 x_i(kp),  c2 = kp c1
//   find b' >= 0, c1 >= 0, kp > 0 with d_i >= e_i for all i and sum_i (d_i - e_i)^2 least;
//   then W_c (wc.h) with |W_c(jw)| >= f(w) at every frequency, and W_tm = W_c (c1 s^2 + c2 s) G_F0.
//
// Three fits of (b', c1, kp) are provided:
//  - FitPaperGrid:       the paper's eq. (10): grid over kp, plain least squares for (b', c1);
//                        the covering constraint is NOT enforced (its violation is reported);
//  - FitConstrainedGrid: the reference: grid over kp, exact constrained least squares per kp;
//  - FitJointCeres:      the project's method: variable projection. For each kp the two linear
//                        parameters (b', c1) are the exact constrained least-squares solution
//                        (so d_i >= e_i holds by construction); Ceres minimises the resulting
//                        C^1 objective phi(kp) over log kp, from a deterministic start, with
//                        no grid over kp. The optimum is the joint optimum over (b', c1, kp).
//
// Problem data are const; every function here is free of shared mutable state.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/core/transfer_function.h"

namespace rdesign::weighting {

// The error X_k of a model P_k against the nominal P0, and the uncertainty model each form
// belongs to (so that P0, X_k and the model give back P_k exactly).
enum class ErrorForm {
  // X = P^-1 (P0 - P):  P = P0 (I + X)^-1, eq. (7) and (13), where the weight is used (default).
  kInputInverseMultiplicative,
  // X = (P0 - P) P^-1:  P = (I + X)^-1 P0, eq. (8)'s e = v - y = X y (similar to the input form,
  // X_out = P X_in P^-1, not equal).
  kOutputInverseMultiplicative,
  // X = P0^-1 (P - P0): P = P0 (I + X).
  kInputMultiplicative,
  // X = P - P0:         P = P0 + X (in rad/V: not normalised).
  kAdditive,
};
std::string_view ErrorFormName(ErrorForm form);

// Largest and smallest singular values of a 2x2 complex matrix, in closed form.
double SigmaMax2Squared(const Eigen::Matrix2cd& a);
double SigmaMax2(const Eigen::Matrix2cd& a);
double SigmaMin2(const Eigen::Matrix2cd& a);

// The 2x2 inverse by the adjugate; false when `a` is singular relative to its own scale
// (|det a| <= 1e-14 |a|_F^2).
bool Inverse2(const Eigen::Matrix2cd& a, Eigen::Matrix2cd* inverse);

// The error matrix X of `model` against `nominal` in `form`; nullopt when the matrix the form
// inverts is singular.
std::optional<Eigen::Matrix2cd> ErrorMatrix(const Eigen::Matrix2cd& nominal,
                                            const Eigen::Matrix2cd& model, ErrorForm form);
// sigma_max(ErrorMatrix(...)); +inf when it does not exist or is not a number.
double ModelError(const Eigen::Matrix2cd& nominal, const Eigen::Matrix2cd& model, ErrorForm form);

// The running worst case over models: e[i] = max over accumulated sources, and which source.
struct ErrorEnvelope {
  std::vector<double> e;
  std::vector<int> worst_source;
  explicit ErrorEnvelope(size_t num_frequencies = 0)
      : e(num_frequencies, 0.0), worst_source(num_frequencies, -1) {}
};
// Folds one model's (or experiment's) response into `envelope`.
void AccumulateError(const std::vector<Eigen::Matrix2cd>& nominal,
                     const std::vector<Eigen::Matrix2cd>& model, ErrorForm form, int source,
                     ErrorEnvelope* envelope);

// The constant data of the covering problem.
struct CoverProblem {
  std::vector<double> frequencies_rad_s;  // strictly increasing, > 0
  std::vector<double> e;                  // worst-case error, finite, >= 0
  std::vector<double> sigma_g0;           // sigma_max(G0(jw_i)) = sigma_max(G_F0(jw_i)), > 0

  // OK or INVALID_ARGUMENT (sizes, finiteness, monotonicity, at least 2 frequencies).
  Status Validate() const;
  int size() const { return static_cast<int>(e.size()); }
};

// x_i(kp) = w_i sqrt(w_i^2 + kp^2) sigma_g0_i.
std::vector<double> BoundBasis(const CoverProblem& problem, double kp);

// Exact solution of  min sum_i (b + c x_i - e_i)^2  s.t.  b + c x_i >= e_i, b >= 0, c >= 0.
// The reduced function of c (b eliminated in closed form) is convex and piecewise quadratic
// with breakpoints on the upper convex hull of the points (x_i, e_i); each piece is minimised
// in closed form. x_i > 0 required.
struct LinearFit {
  double b = 0.0;
  double c = 0.0;
  double objective = 0.0;   // sum of squares
  double min_margin = 0.0;  // min_i (b + c x_i - e_i)
};
LinearFit SolveCoverLeastSquares(const std::vector<double>& x, const std::vector<double>& e);
// The paper's eq. (10): plain least squares (b, c) = (A^T A)^-1 A^T e, no constraint, no signs.
LinearFit SolvePlainLeastSquares(const std::vector<double>& x, const std::vector<double>& e);

// A fitted (b', c1, kp), starting failed.
struct CoverFit {
  bool success = false;
  std::string summary = "not run";
  std::string method;
  double kp = 0.0;
  double b_prime = 0.0;
  double c1 = 0.0;
  double c2 = 0.0;
  double objective = 0.0;
  double min_margin = 0.0;
  std::vector<double> d;  // b' + c1 x_i(kp)
  // Grid methods: number of kp values tried; Ceres: number of starts. Ceres: iterations and
  // cost evaluations summed over the starts, and the start the best descent came from.
  int grid_size = 0;
  int iterations = 0;
  int evaluations = 0;
  double start_kp = 0.0;
  bool is_success() const { return success; }
};

// kp grid over [kp_min, kp_max] with `count` log-spaced points.
std::vector<double> LogKpGrid(double kp_min, double kp_max, int count);

CoverFit FitPaperGrid(const CoverProblem& problem, const std::vector<double>& kp_grid);
CoverFit FitConstrainedGrid(const CoverProblem& problem, const std::vector<double>& kp_grid);

// The deterministic start of the joint fit: the global optimum of a convex relaxation in which
// |-w^2 + j kp w| is replaced by w^2 + kp w (its 1-norm bound, exact for kp << w and kp >> w),
// making d_i linear in (b', c1, c2).
struct RelaxedStart {
  double kp = 0.0;  // c2 / c1 (+inf when c1 = 0)
  double b_prime = 0.0;
  double c1 = 0.0;
  double c2 = 0.0;
  double objective = 0.0;  // of the relaxed problem
};
RelaxedStart SolveRelaxedCover(const CoverProblem& problem);

struct JointFitOptions {
  // Search interval for kp; 0 means the default [w_min / 100, w_max * 100] of the problem's
  // band. Must satisfy 0 < kp_min < kp_max when given.
  double kp_min = 0.0;
  double kp_max = 0.0;
  // Start; 0 (default): the deterministic multi-start (kp of SolveRelaxedCover, kp_min,
  // kp_max and one start per decade between them; the best descent wins). phi(kp) can be flat
  // and have local maxima, so one local descent alone is not robust. A positive kp_start is
  // used alone (a start on the wrong plateau then ends at that plateau's local minimum).
  double kp_start = 0.0;
  // Ceres line-search iterations, default 100.
  int max_iterations = 100;
  // Ceres tolerances on the relative change of phi and on the gradient, defaults 1e-12, 1e-14.
  double function_tolerance = 1e-12;
  double gradient_tolerance = 1e-14;
  Status Validate() const;
};
CoverFit FitJointCeres(const CoverProblem& problem, const JointFitOptions& options,
                       const RunControl& control = RunControl());

}  // namespace rdesign::weighting
