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
// play's square wave and dissipates the impacts' energy; the motor-side response is the
// nominal times Z / (Z_motor + t Z_load), t = k' / (k' + Z_load) the load's share of the
// motor's motion (GearBacklash).
#pragma once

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

// The factors a gear with play `half_width` and motor share `motor_share` puts on the drive's
// response `response` (the nominal's entry from drive j to its own angle) at drive amplitude
// `amplitude`: on the motor's angle, and on the load's (and on what the load drives).
struct GearFactors {
  cd motor;
  cd load;
};
GearFactors GearBacklash(cd response, double amplitude, double half_width, double motor_share);

}  // namespace rdesign::diagnosis::internal
