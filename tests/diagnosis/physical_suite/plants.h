// The suite's plants, each built from its physics: a DC drive, the Stewart leg pair of
// math-notes A.1, and a flexible arm as a finite-element Euler-Bernoulli beam on a hub.
#pragma once

#include <array>

#include <Eigen/Dense>

#include "electromechanical.h"
#include "linear_system.h"

namespace physical_suite {

// A one-mass DC drive. Voltage driven: L di/dt = u - R i - Ke w, J dw/dt = KT i - b w.
// Current driven (a fast current amplifier): J dw/dt = KT u - b w (u the current command).
struct DcDrive {
  bool voltage_driven = true;
  double R = 1.0, L = 1e-3, Ke = 0.05, KT = 0.05;
  double J = 1e-4, b = 1e-5;
  bool velocity_output = false;
};
ElectroMechanical BuildDcDrive(const DcDrive& d);
// The same rigid model as the polynomial a user writes (derived by hand, not from the rig).
TransferFunction DcDriveTransferFunction(const DcDrive& d);
// Torque at the shaft per unit input at standstill (KT/R or KT).
double DcDriveTorquePerInput(const DcDrive& d);

// One leg of the pair: current loop L di/dt = -(R + Kc Ks Kf) i - Ke w + Kc Ks KV u,
// torque KT i; inertia J at the motor shaft, viscous B.
struct StewartLeg {
  double KT = 1.3, L = 0.034, R = 13.1, Ke = 0.23, Kc = 500.0, Ks = 0.3, Kf = 1.0, KV = 1.0;
  double B = 0.004, J = 0.011;
};
struct StewartPair {
  std::array<StewartLeg, 2> legs;
  double J12 = -0.008;  // inertial coupling of the two legs' loads
};
// Dofs: the two motor shaft angles theta1, theta2 (mass matrix [[J1, J12], [J12, J2]]);
// circuits: the two armature currents; outputs theta1, theta2.
ElectroMechanical BuildStewartPair(const StewartPair& p);
double StewartTorquePerInput(const StewartLeg& leg);

// Flexible arm: a hub of inertia hub_inertia turning a clamped Euler-Bernoulli beam (EI,
// rho_a per length, length) with a point tip mass, no gravity. Hermite cubic elements; the
// generalised coordinates are the hub angle and the nodal deflections and slopes of the beam
// in the rotating frame. Damping: the stated ratio on every elastic mode of the assembled
// (free-hub) system.
struct ArmParameters {
  double EI = 2.0, rho_a = 0.6, length = 0.8, tip_mass = 0.2, hub_inertia = 0.02;
  double damping_ratio = 0.02;
};
struct ArmFe {
  ElectroMechanical rig;  // input: hub torque; outputs: hub angle, tip deflection
  Eigen::VectorXd natural_frequencies;  // elastic modes of the free-hub system, ascending
  int hub_dof = 0, tip_dof = 0;
};
ArmFe BuildArmFe(const ArmParameters& p, int elements = 16);

// Undamped natural frequencies sqrt(eig(K, M)), ascending, without the rigid-body modes
// (those below 1e-6 of the highest).
Eigen::VectorXd NaturalFrequencies(const Eigen::MatrixXd& K, const Eigen::MatrixXd& M);

}  // namespace physical_suite
