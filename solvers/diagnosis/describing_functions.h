// Internal: first-harmonic (describing-function) models of the amplitude-dependent effects, on
// the small per-frequency matrices of the fits.
//
// Friction at input c acts on the velocity of output c (inputs <= outputs). A friction law
// F(v) = [Fc + (Fs - Fc) exp(-(v / vs)^2)] sign(v) (Coulomb, with the Stribeck drop from the
// static level; Fs = Fc is plain Coulomb) has, for a sinusoidal velocity of amplitude V, the
// first harmonic of a Coulomb friction with the effective level
//   F_eff(V) = Fc + (Fs - Fc) D(V / vs) / (V / vs),
// D the Dawson function (the integral (1/2) int_0^pi F(V sin p) sin p dp in closed form).
// Sticking (dwell at the reversals) is outside a describing function.
//
// Backlash: `input play` is play between the drive and the plant (the plant sees the play
// operator of the input); `gear` is a two-mass gear with rigid, plastic teeth: the load takes
// the share 1 - alpha of the drive's inertia, the motor the rest of its impedance. To first
// harmonic the contact is a stiffness k' = k (1 + j eta) that keeps the relative motion at the
// play operator's (a square wave far above the engagement) and dissipates the impacts' energy
// (SplitDrivesResponse). A two-mass drive (a
// resonance at the drive) is the same split with a linear shaft k + j w c in place of k'.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <functional>
#include <optional>
#include <vector>

#include "diagnosis/small_matrix.h"

namespace rdesign::diagnosis::internal {

// Dawson's integral D(x) = exp(-x^2) int_0^x exp(t^2) dt, x >= 0 (table of the ODE
// D' = 1 - 2 x D with Hermite interpolation below 10, asymptotic series above).
double Dawson(double x);

struct FrictionLaw {
  double coulomb = 0.0;            // Fc
  double excess = 0.0;             // Fs - Fc >= 0
  double stribeck_velocity = 1.0;  // vs > 0 (output units per second)
  bool active() const { return coulomb > 0.0 || excess > 0.0; }
  double Effective(double velocity_amplitude) const;
};
using FrictionLaws = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxChannels, 3>;

// The column `column` of the plant with friction `laws` (row c: coulomb, excess, velocity of
// input c) driven by a sinusoid of `amplitude` at `omega`, divided by the amplitude.
SmallVector FrictionColumn(const SmallMatrix& plant, int column, double amplitude, double omega,
                           const FrictionLaws& laws);

// Drives split into a motor and its load (drive j moves output j; inputs <= outputs): through a
// gear with play (to first harmonic, at the drive's amplitude) or a compliant shaft (a two-mass
// drive, linear).
struct DriveSplits {
  explicit DriveSplits(int inputs);
  SmallReals motor_share;     // the motor's share of the drive's inertia; 0: a rigid drive
  SmallReals gear_play;       // > 0: a gear with this half-width (drive units); 0: a shaft
  SmallReals mode_frequency;  // a shaft's isolated two-mass mode w_r (w_r^2 = k / J_red)
  SmallReals damping_ratio;   // and its damping ratio
  std::array<bool, kMaxChannels> load_side{};  // drive j's output is the load's angle
  // A drive is split (with `with_gears` false, gears count as rigid).
  bool any(bool with_gears) const;
};

// Per drive j, the Taylor terms at zero frequency of the drives' impedance Z_jj, Z = P_d^-1,
// Z_jj(s) = Z_0 + Z_1 s + Z_2 s^2 + Z_3 s^3 + ...: a spring, the damping and back-EMF, the
// inertia, a winding's share of it (NaN or missing when the nominal gives none; the split then
// falls back to Z_jj's real part as the inertia's).
struct DrivesAtRest {
  std::vector<double> stiffness;  // Z_0
  std::vector<double> damping;    // Z_1
  std::vector<double> inertia;    // Z_2
  std::vector<double> winding;    // Z_3
  // Z_2 of every pair of drives (the diagonal is `inertia`): the drives' inertial coupling.
  Eigen::MatrixXd inertia_matrix;
  bool Known(int j) const {
    return j < static_cast<int>(stiffness.size()) && j < static_cast<int>(winding.size()) &&
           std::isfinite(stiffness[j]) && std::isfinite(damping[j]) && std::isfinite(inertia[j]) &&
           std::isfinite(winding[j]);
  }
};

// The Taylor terms of the first `drives` drives of `plant` (outputs x inputs, the drives' own
// angles first) below `lowest_omega`: with real coefficients, Re Z_jj(j e) = Z_0 - e^2 Z_2 +
// O(e^4) and Im Z_jj(j e) / e = Z_1 - e^2 Z_3 + O(e^4), solved from e and 2 e at a hundredth
// of `lowest_omega` (the O(e^4) terms are then 1e-4 of those kept).
DrivesAtRest DrivesAtRestOf(const std::function<Eigen::MatrixXcd(double)>& plant, int drives,
                            double lowest_omega);

// A motor-side split of one drive of a pair that couples through its inertias has an exact twin
// in the other drive. With the load's coordinate q moved to q' = (theta_j + a theta_i - q) / a,
// a = -E_ji / E_jL, the same equations hold with the shaft (or the play) between theta_i and q'
// and q' coupled to theta_j through the inertia: no measurement at the drives tells them apart.
// With kappa^2 = E_ij E_ji / (E_ii E_jj) and the load's share 1 - alpha: alpha' = 1 - kappa^2 /
// (1 - alpha), w_r' = w_r sqrt(alpha / alpha'), zeta' = zeta w_r' / w_r, b' = b |E_jL / E_ji|
// (E_jL = (1 - alpha) E_jj).
struct SplitTwin {
  int drive = -1;
  double motor_share = 0.0;
  double mode_frequency = 0.0;
  double damping_ratio = 0.0;
  double gear_play = 0.0;
};
// The twin of drive `drive`'s motor-side split (share, and the shaft's mode or the gear's play),
// or none: the nominal gives no inertia matrix, the drive couples to no drive or to more than
// one, or the load is too light to carry the coupling (alpha' outside (0, 1)).
std::optional<SplitTwin> CoupledTwin(const DrivesAtRest& rest, int drive, double motor_share,
                                     double mode_frequency, double damping_ratio,
                                     double gear_play);

// `plant` at `omega` with the drives split as `splits` says, each column's gear contacts for
// that input's excitation amplitude (`amplitudes`; NaN: gears rigid, shafts still in). Every
// drive's motion is solved together, so a gear or shaft in one drive of a coupled plant acts
// on every column.
SmallMatrix SplitDrivesResponse(const SmallMatrix& plant, const SmallReals& amplitudes,
                                double omega, const DriveSplits& splits,
                                const DrivesAtRest& rest);

}  // namespace rdesign::diagnosis::internal
