// A single-link flexible arm: a hub with inertia driving a clamped Euler-Bernoulli beam that
// carries a point tip mass (the arm of Hu, Xu, Zhou & Lee 1996, after Yeung & Chen 1990).
//
// Everything here is free functions on immutable value types, so concurrent requests share
// nothing mutable. The modal data follow math-notes B.1:
//
//   phi_j(x)  clamped-at-the-hub beam modes with the tip mass in the boundary condition,
//             normalised so that phi_j(l) > 0 and M_j = rho_a l + m_tip (the arm's mass);
//   M_j = m phi_je^2 + rho_a int phi_j^2,  A_j = EI int (phi_j'')^2 / M_j (= omega_j^2),
//   B_j = (m l phi_je + rho_a int x phi_j) / M_j,  h = 2 g / (pi l),
//   beta = sum_j B_j phi_je h / (A_j l).
//
// The full model used for simulation and for linear frequency responses (math-notes C):
//
//   [ m_r      (M.*B)^T ] [theta'']   [ T - f_gtheta(theta, q)          ]
//   [ M.*B     diag(M)  ] [  q''  ] = [ -diag(M.*A) q - M.*B G(theta)   ]
//
// with m_r = I_hub + rho_a l^3 / 3 + m l^2 and the gravity term of the paper's model,
// G(theta) = (g / l) cos(theta) (theta from the horizontal), whose secant over
// theta in [-pi/2, 0] is h theta + g / l (the paper's h theta + h*; the constant only moves
// the equilibrium). f_gtheta comes from the same potential, so the model conserves energy.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <functional>
#include <vector>

#include "rdesign/core/status.h"

namespace rdesign::arm {

// Physical data of the arm (SI units).
struct ArmParameters {
  double EI = 0.0;             // flexural rigidity [N m^2], > 0
  double rho_a = 0.0;          // beam mass per unit length [kg/m], > 0
  double length = 0.0;         // beam length l [m], > 0
  double tip_mass = 0.0;       // payload at the tip [kg], >= 0
  double hub_inertia = 0.0;    // hub (motor) inertia [kg m^2], >= 0
  double g = 9.80665;          // gravitational acceleration [m/s^2], >= 0
  // Damping ratio of every elastic mode of the assembled arm (free hub: what a ring-down on the
  // rig measures), in [0, 1); the paper has 0.
  double damping_ratio = 0.0;

  // mu = m_tip / (rho_a l), the ratio in the frequency equation.
  double MassRatio() const { return tip_mass / (rho_a * length); }
  // INVALID_ARGUMENT naming the field ("EI", "rho_a", ...) of the first bad value.
  Status Validate() const;
};

// The frequency equation of a clamped beam with a tip mass, in x = beta l:
//   1 + cos x cosh x + mu x (cos x sinh x - sin x cosh x) = 0.
// Returned divided by cosh x (same roots, no overflow for large x).
double FrequencyEquationScaled(double x, double mass_ratio);

// The first `count` positive roots x_j = beta_j l (ascending). Root j lies in
// ((j-1) pi, j pi) for every mu >= 0 (the scaled equation has sign (-1)^j at j pi and is 2 at
// 0); each is found by Brent's method on that interval, after checking that the interval holds
// exactly one sign change on a fine scan. INVALID_ARGUMENT for count < 1 or mu < 0.
StatusOr<std::vector<double>> FrequencyEquationRoots(double mass_ratio, int count);

// One mode shape, phi(x) = c [cosh bx - cos bx - sigma (sinh bx - sin bx)], evaluated in a form
// that does not cancel catastrophically for high modes.
class ModeShape {
 public:
  // `beta_l` a root of the frequency equation; `length` l; `scale` the factor c.
  ModeShape(double beta_l, double length, double scale = 1.0);
  double beta_l() const { return beta_l_; }
  double beta() const { return beta_l_ / length_; }
  double scale() const { return scale_; }
  ModeShape Scaled(double factor) const { return ModeShape(beta_l_, length_, scale_ * factor); }
  // d^n phi / dx^n at x in [0, l], n = 0..3.
  double Derivative(int n, double x) const;
  double Value(double x) const { return Derivative(0, x); }

 private:
  double beta_l_;
  double length_;
  double scale_;
  double sigma_;                              // (cosh L + cos L) / (sinh L + sin L)
  double denominator_;                        // sinh L + sin L
  double one_minus_sigma_times_denominator_;  // sin L - cos L - exp(-L), exact, no cancellation
};

// Modal data of the first r modes (the quantities of math-notes B.1). Ascending A.
struct ModalData {
  std::vector<double> A;       // omega_j^2 [1/s^2]
  std::vector<double> B;       // rigid-flexible coupling (m l phi_e + rho_a int x phi) / M [m]
  std::vector<double> phi_e;   // tip value of phi_j
  std::vector<double> M;       // modal mass [kg]; empty when given directly as modal data
  std::vector<double> beta_l;  // frequency-equation roots; empty for direct modal data
  double length = 0.0;
  double g = 9.80665;
  double h = 0.0;     // 2 g / (pi l)
  double beta = 0.0;  // sum_j B_j phi_je h / (A_j l)

  int modes() const { return static_cast<int>(A.size()); }
  // Recomputes h and beta from A, B, phi_e, length, g.
  void UpdateDerived();
};

// Modal data given directly (A, B, phi_e per mode, l, g). Checks sizes, A ascending and > 0,
// B != 0; INVALID_ARGUMENT names "A[j]" etc. (the JSON layer prefixes its path).
StatusOr<ModalData> MakeModalData(std::vector<double> A, std::vector<double> B,
                                  std::vector<double> phi_e, double length, double g);

// How the modal integrals are computed.
struct ModalOptions {
  // Gauss-Legendre points per panel (composite rule on [0, l]); default 16.
  int quadrature_points = 16;
  // Panels = panels_base + 2 * mode index, so each panel covers less than a half wave.
  int panels_base = 4;
  Status Validate() const;
};

// The mode shapes of the first `modes` modes, normalised as in the header comment.
StatusOr<std::vector<ModeShape>> ArmModeShapes(const ArmParameters& arm, int modes);

// Modal data of the first `modes` modes, integrals by composite Gauss-Legendre quadrature.
StatusOr<ModalData> ComputeModalData(const ArmParameters& arm, int modes,
                                     const ModalOptions& options = {});

// The same quantities from closed forms (used as an independent check):
//   A_j = EI beta_j^4 / rho_a,  B_j M_j = rho_a phi_j''(0) / beta_j^4 (the hub moment),
//   int phi_j = (phi_j'''(l) - phi_j'''(0)) / beta_j^4.
StatusOr<ModalData> ComputeModalDataClosedForm(const ArmParameters& arm, int modes);

// The arm with payload and stiffness of `actual` written in the coordinates of the nominal
// arm's first r mode shapes phi0_j, w(x) = sum_j phi0_j(x) q_j: what a modal filter built on
// the nominal shapes measures (a Rayleigh-Ritz model with those shapes). The nominal shapes are
// orthogonal in the nominal mass and stiffness inner products, so
//   mass_qq   = diag(M0) + (m - m0) phi0(l) phi0(l)^T     (rho_a int phi0 phi0^T + m phi0 phi0^T)
//   coupling  = M0 B0 + (m - m0) l phi0(l)                  (rho_a int x phi0 + m l phi0(l))
//   stiffness = (EI / EI0) diag(M0 A0)                      (EI int phi0'' phi0''^T)
// `nominal` must be ComputeModalData(nominal_arm, r) (M filled in).
struct NominalShapeModel {
  Eigen::MatrixXd mass_qq;    // r x r
  Eigen::VectorXd coupling;   // r: the (theta, q) block of the mass matrix
  Eigen::MatrixXd stiffness;  // r x r
  Eigen::VectorXd phi_e;      // phi0_j(l)
  double rigid_inertia = 0.0;  // I_hub + rho_a l^3 / 3 + m l^2
  // The modal form of the q equations, q'' = -b (theta'' + h theta) - a q:
  // b = mass_qq^-1 coupling, a = mass_qq^-1 stiffness (B_j and diag A_j for exact modes).
  Eigen::VectorXd b() const;
  Eigen::MatrixXd a() const;
};
StatusOr<NominalShapeModel> BuildNominalShapeModel(const ModalData& nominal,
                                                   const ArmParameters& nominal_arm,
                                                   const ArmParameters& actual);

// Composite Gauss-Legendre integral of f over [a, b].
double IntegrateGaussLegendre(const std::function<double(double)>& f, double a, double b,
                              int panels, int points);

// The uncertainty of the arm: payload in [lo, hi], EI in [lo, hi] (lo == hi: known).
struct ArmUncertainty {
  double tip_mass_lo = 0.0;
  double tip_mass_hi = 0.0;
  double EI_lo = 0.0;
  double EI_hi = 0.0;
  // Payload samples (uniform grid, ends included) used to bound the modal data; default 33.
  int grid_points = 33;
  Status Validate(const ArmParameters& nominal) const;
};

// Elementwise ranges of the modal data over an uncertainty set, and the Theorem 2 quantities
// measured on it (sup |dA_j|, max |dB_j| / |B_j0|, max relative change of phi_je B_j / A_j).
struct ModalRange {
  ModalData nominal;
  std::vector<double> A_lo, A_hi, B_lo, B_hi, phi_e_lo, phi_e_hi;
  double sup_abs_dA = 0.0;             // max_j sup |A_j - A_j0|
  double max_rel_dB = 0.0;             // max_j sup |B_j - B_j0| / |B_j0|
  double max_rel_d_phiB_over_A = 0.0;  // max_j sup |phi B / A - (phi B / A)_0| / |(phi B / A)_0|
  bool order_preserved = true;         // A ascending and on the same side of h in every sample
  int samples = 0;                     // models evaluated
};

// Evaluates the modal data on the payload grid x {EI_lo, EI, EI_hi} (A is linear in EI; the
// shapes do not depend on it) and returns the ranges around `nominal` (the arm's own data).
StatusOr<ModalRange> ComputeModalRange(const ArmParameters& nominal,
                                       const ArmUncertainty& uncertainty, int modes,
                                       const ModalOptions& options = {});

// Ranges given directly for modal data: [lo, hi] per mode for A, B and phi_e.
struct ModalDataRanges {
  std::vector<double> A_lo, A_hi, B_lo, B_hi, phi_e_lo, phi_e_hi;
};
// The Theorem 2 quantities of a directly given range box (the extreme of |phi B / A| change is
// taken over the box's corners per mode, which bounds it because the expression is monotone in
// each variable with B, phi_e of fixed sign; the range must not contain B = 0).
StatusOr<ModalRange> ModalRangeFromBox(const ModalData& nominal, const ModalDataRanges& box);

// The physical arm model with n modes: mass matrix, stiffness, gravity data.
struct ArmModel {
  ArmParameters parameters;
  ModalData modal;  // n modes
  std::vector<ModeShape> shapes;
  double rigid_inertia = 0.0;   // m_r = I_hub + rho_a l^3 / 3 + m l^2
  double gravity_moment = 0.0;  // (rho_a l^2 / 2 + m l) g: hub gravity torque amplitude
  Eigen::MatrixXd mass;         // (n+1)x(n+1), coordinates [theta, q_1..q_n]
  Eigen::VectorXd stiffness;    // diag, n+1 (0 for theta)
  Eigen::VectorXd damping;      // diag, n+1 (0 for theta): see SetAssembledModalDamping
  // Gravity on the modes: the potential has the term sum_j G_j q_j cos(theta). The paper's
  // G_j = M_j B_j g / l and the Euler-Bernoulli beam's G_j = g (rho_a int phi_j + m phi_j(l))
  // differ (lab arm: 0.340 vs 0.407, -0.050 vs -0.212, 0.017 vs 0.123). `modal_gravity` is
  // what Accelerations and LinearStateSpace use; BuildArmModel sets it to the paper's.
  Eigen::VectorXd gravity_paper, gravity_distributed, modal_gravity;

  int modes() const { return modal.modes(); }
  // Generalised accelerations [theta'', q''] for torque T at (theta, q, theta', q') with the
  // trigonometric gravity term of the header comment (modal part from modal_gravity).
  Eigen::VectorXd Accelerations(double torque, const Eigen::VectorXd& position,
                                const Eigen::VectorXd& velocity) const;
  // Tip deflection w(l) = sum phi_je q_j.
  double TipDeflection(const Eigen::VectorXd& position) const;
};

StatusOr<ArmModel> BuildArmModel(const ArmParameters& arm, int modes,
                                 const ModalOptions& options = {});

// The undamped elastic modes of the assembled arm (the hub free), ascending: natural
// frequencies and mass-normalised shapes in the coordinates [theta, q_1..q_n].
struct AssembledModes {
  Eigen::VectorXd omega;   // n [rad/s]
  Eigen::MatrixXd shapes;  // (n+1) x n
};
AssembledModes ComputeAssembledModes(const ArmModel& model);

// Sets the model's damping (diagonal on the clamped coordinates q_j, none on theta) so that
// assembled elastic mode i has damping ratio zetas[i], to first order in the damping (the
// diagonal form keeps the clamped-mode equations of the sliding-mode design; off-diagonal
// modal damping is of second order for light damping).
void SetAssembledModalDamping(const std::vector<double>& zetas, ArmModel* model);

// Linear state-space model of the free arm, x = [theta, q_1..q_n, theta', q_1'..q_n'],
// input hub torque [N m], outputs y = [hub angle theta [rad], tip deflection w(l) [m]].
// With `linearise_gravity_at` set, the gravity terms are linearised about that hub angle
// (a stiffness/destiffening term); otherwise gravity is left out (horizontal-plane arm).
struct ArmStateSpace {
  Eigen::MatrixXd a, b, c;
};
struct ArmLinearOptions {
  bool include_gravity = false;  // default: no gravity (the usual frequency-response setting)
  double theta0 = 0.0;           // linearisation angle when include_gravity
};
ArmStateSpace LinearStateSpace(const ArmModel& model, const ArmLinearOptions& options = {});

// C (j omega I - A)^-1 B: [theta / T, w_tip / T] at each frequency (rows: frequencies).
Eigen::MatrixXcd FrequencyResponse(const ArmStateSpace& system,
                                   const std::vector<double>& omegas_rad_s);

}  // namespace rdesign::arm
