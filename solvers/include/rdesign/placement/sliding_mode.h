// The sliding motion of a flexible arm under gravity and its pole assignment (Hu, Xu, Zhou &
// Lee 1996; read as in math-notes B): Theorem 1 (explicit coefficients, plus a generic solve of
// the same interpolation equations), the (2r+3)x(2r+3) state matrix of the sliding motion, its
// characteristic polynomial (eq. 3.2) and Theorem 2 (robust-stability conditions i-vi).
//
// State x = [theta, theta', q_1..q_r, q_1'..q_r', v2]; on s = 0
//   theta'' = -p0 theta' - pb0 theta - sum_j (p_j q_j' + pb_j q_j) - k v2
//   q_j''   = -B_j (theta'' + h theta) - A_j q_j          (the constant h* only shifts x_eq)
//   v2'     = theta + (1/l) sum_j phi_je q_j
#pragma once

#include <Eigen/Core>
#include <complex>
#include <string>
#include <vector>

#include "rdesign/arm/flexible_arm.h"
#include "rdesign/core/status.h"

namespace rdesign::placement {

using Complex = std::complex<double>;

// The 2r+3 poles of the sliding motion: r+1 pairs (each a complex-conjugate pair or two reals)
// and one real pole. Pair n is (first[n], second[n]).
struct PoleSet {
  std::vector<Complex> first;
  std::vector<Complex> second;
  double real = 0.0;

  int pairs() const { return static_cast<int>(first.size()); }
  // All 2r+3 poles: first[0], second[0], ..., real.
  std::vector<Complex> All() const;
  // Lambda(s) = (s - real) prod_n (s - first[n]) (s - second[n]).
  Complex Evaluate(Complex s) const;
  // A pole set from a flat list of 2r+3 poles: conjugate pairs are paired, the remaining reals
  // are paired in ascending order and the last real left over is `real`. INVALID_ARGUMENT for
  // an even count, a complex pole without its conjugate (relative 1e-9), or a repeated pole.
  static StatusOr<PoleSet> FromList(const std::vector<Complex>& poles);
  // INVALID_ARGUMENT for non-conjugate pairs, a non-real `real`, or repeated poles (closer
  // than `relative_tolerance` times their modulus).
  Status Validate(double relative_tolerance = 1e-9) const;
};

// The 2r+3 switching-function coefficients.
struct SwitchingCoefficients {
  double k = 0.0;
  double p0 = 0.0;
  double pb0 = 0.0;
  std::vector<double> p;   // p_1..p_r
  std::vector<double> pb;  // pb_1..pb_r
  // [k, p0, pb0, p_1..p_r, pb_1..pb_r]
  Eigen::VectorXd AsVector() const;
  static SwitchingCoefficients FromVector(const Eigen::VectorXd& v);
};

// f(u) = prod_j (u + A_j) and g_j(u) = prod_{n != j} (u + A_n) for modal data `modal`.
double ModalProduct(const arm::ModalData& modal, double u);
double ModalProductExcept(const arm::ModalData& modal, int j, double u);

// Theorem 1 preconditions: beta != 1, A_j != h, B_j != 0, A_j distinct. INVALID_ARGUMENT
// (field "modal...") otherwise; `tolerance` is relative.
Status CheckTheorem1Preconditions(const arm::ModalData& modal, double tolerance = 1e-12);

// Theorem 1, the explicit formulas of math-notes B.2.
StatusOr<SwitchingCoefficients> ExplicitCoefficients(const arm::ModalData& modal,
                                                     const PoleSet& poles);
// The same interpolation equations, Re/Im of G0(z) = Lambda(z) at z = 0, j sqrt(h),
// j sqrt(A_j), assembled as a (2r+3)x(2r+3) real linear system and solved by pivoted LU.
StatusOr<SwitchingCoefficients> GenericCoefficients(const arm::ModalData& modal,
                                                    const PoleSet& poles);

// The sliding-motion state matrix for modal data `modal` and coefficients `c`.
Eigen::MatrixXd SlidingStateMatrix(const arm::ModalData& modal, const SwitchingCoefficients& c);
// The same with the q equations q'' = -b (theta'' + h theta) - a q (a full r x r matrix), the
// tip estimate v2' = theta + phi_e.q / length.
Eigen::MatrixXd SlidingStateMatrix(const Eigen::VectorXd& b, const Eigen::MatrixXd& a,
                                   const Eigen::VectorXd& phi_e, double h, double length,
                                   const SwitchingCoefficients& c);
// The real arm as a controller with a nominal-shape modal filter sees it (b, a of `model`,
// the nominal tip values, h and length of `nominal`).
Eigen::MatrixXd SlidingStateMatrix(const arm::NominalShapeModel& model,
                                   const arm::ModalData& nominal, const SwitchingCoefficients& c);
// G(lambda) of eq. (3.2) for modal data `modal` (nominal or perturbed) and coefficients `c`.
Complex CharacteristicPolynomial(const arm::ModalData& modal, const SwitchingCoefficients& c,
                                 Complex lambda);
// Eigenvalues of a real matrix.
std::vector<Complex> Eigenvalues(const Eigen::MatrixXd& matrix);
// kappa_2(V) of the eigenvector matrix of `matrix` with unit-norm columns, in the coordinates
// given: the Bauer-Fike constant (every eigenvalue of matrix + E lies within kappa ||E||_2 of
// one of matrix's). Infinite for a defective or failed decomposition.
double EigenvectorConditionNumber(const Eigen::MatrixXd& matrix);
// The same for the sliding state matrix, in the coordinates (a diagonal scaling, equal on q_j
// and q_j', rows of V equilibrated) where the perturbation of the A_j still has the norm
// sup |dA_j|: kappa sup |dA_j| < sigma is then Bauer-Fike's condition for stability under
// dA. The smallest kappa over the equilibration sweeps.
double SlidingEigenvectorCondition(const arm::ModalData& modal, const SwitchingCoefficients& c);
// max Re over the eigenvalues.
double SpectralAbscissa(const Eigen::MatrixXd& matrix);
// Worst relative distance between each wanted pole and its matched eigenvalue (one-to-one,
// nearest-first matching), |lambda - mu| / |lambda|.
double WorstRelativePoleError(const std::vector<Complex>& wanted,
                              const std::vector<Complex>& achieved);

// ---------------------------------------------------------------------------------------------
// Theorem 2.

// One condition of Theorem 2 with its measured value and verdict.
struct ConditionReport {
  std::string name;       // "i", "ii", ... or an assumption ("2.5", "4.4")
  std::string statement;  // what was checked
  double value = 0.0;     // the worst (smallest) margin quantity; > 0 passes unless noted
  bool holds = false;
  std::string detail;  // per-mode numbers, human-readable
};

// What the uncertainty does to the modal data (arm::ModalRange or a modal box).
struct UncertaintyMeasure {
  double sup_abs_dA = 0.0;
  double max_rel_dB = 0.0;             // -> mu
  double max_rel_d_phiB_over_A = 0.0;  // -> eta
  bool order_preserved = true;         // A ascending and the same J in every sample
};
UncertaintyMeasure MeasureOf(const arm::ModalRange& range);

struct Theorem2Report {
  std::vector<ConditionReport> conditions;  // i, ii, iii, iv, v, vi, then assumptions 2.5, 4.4
  double sigma = 0.0;                       // -max Re(pole): the largest sigma for which iii holds
  double mu = 0.0;                          // chosen: the measured max |dB_j| / |B_j0|
  double eta = 0.0;    // chosen: max(measured relative change of phi B / A, mu) (mu < eta)
  int J = 0;           // number of modes with A_j0 < h
  // kappa_2 of the nominal sliding motion's eigenvector matrix (SlidingEigenvectorCondition).
  double kappa_V = 0.0;
  // Condition v as the paper prints it, sup |dA_j| < sigma, from its Lemma 3, which holds for
  // normal matrices only (the state matrix is not one); condition v itself is Bauer-Fike's
  // kappa_V sup |dA_j| < sigma.
  bool v_as_printed_holds = false;
  bool holds = false;  // every condition and assumption holds
  // Whether the report certifies robust stability, and by what: Theorem 2 with condition v
  // from Bauer-Fike when every condition and assumption holds; otherwise nothing, and
  // `certificate` says so and names what the design rests on instead.
  bool certifies = false;
  std::string certificate;
  // The first failing condition's name, empty when all hold.
  std::string first_failure;
};

// Evaluates Theorem 2 for nominal modal data, designed poles and the measured uncertainty.
// Conditions vi and 2.5 are evaluated with the sign facts stated (see docs/placement.md: for a
// real clamped beam B_j phi_je alternates in sign, so 2.5 fails for r >= 2 and vi is read with
// |phi_j0 B_j0|).
Theorem2Report EvaluateTheorem2(const arm::ModalData& nominal, const PoleSet& poles,
                                const UncertaintyMeasure& uncertainty);

// The ascending "interlacing frequencies" sqrt(h), sqrt(A_j0) and, for each, the quadrant that
// Lambda(j w) must lie in for conditions i-ii: returns (w, sign_re, sign_im) with
// sign * Re Lambda(j w) > 0 and sign * Im Lambda(j w) > 0 required. Index 0..r in ascending w;
// `label` says "h" or "A_j".
struct InterlacingPoint {
  double omega = 0.0;
  double sign = 1.0;  // the same sign applies to Re and Im
  std::string label;  // "h" or "A1", "A2", ...
  int mode = -1;      // j (0-based) or -1 for h
};
std::vector<InterlacingPoint> InterlacingPoints(const arm::ModalData& nominal);

}  // namespace rdesign::placement
