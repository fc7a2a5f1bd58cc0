#include "plants.h"

#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

namespace physical_suite {

ElectroMechanical BuildDcDrive(const DcDrive& d) {
  ElectroMechanical r = ElectroMechanical::Zero(1, d.voltage_driven ? 1 : 0, 1, 1);
  r.M(0, 0) = d.J;
  r.C(0, 0) = d.b;
  if (d.voltage_driven) {
    r.inductance(0) = d.L;
    r.resistance(0) = d.R;
    r.back_emf(0, 0) = d.Ke;
    r.voltage_input(0, 0) = 1.0;
    r.torque_per_current(0, 0) = d.KT;
  } else {
    r.force_input(0, 0) = d.KT;
  }
  (d.velocity_output ? r.velocity_output : r.position_output)(0, 0) = 1.0;
  return r;
}

TransferFunction DcDriveTransferFunction(const DcDrive& d) {
  // Velocity: KT / ((L s + R)(J s + b) + KT Ke), or KT / (J s + b) when current driven.
  Polynomial den = d.voltage_driven ? Add(Multiply({d.L, d.R}, {d.J, d.b}), {d.KT * d.Ke})
                                    : Polynomial{d.J, d.b};
  if (!d.velocity_output) den = Multiply(den, {1.0, 0.0});
  return {{d.KT}, den};
}

double DcDriveTorquePerInput(const DcDrive& d) { return d.voltage_driven ? d.KT / d.R : d.KT; }

ElectroMechanical BuildStewartPair(const StewartPair& p) {
  ElectroMechanical r = ElectroMechanical::Zero(2, 2, 2, 2);
  r.M << p.legs[0].J, p.J12, p.J12, p.legs[1].J;
  for (int i = 0; i < 2; ++i) {
    const StewartLeg& leg = p.legs[i];
    const double kcs = leg.Kc * leg.Ks;
    r.C(i, i) = leg.B;
    r.inductance(i) = leg.L;
    r.resistance(i) = leg.R + kcs * leg.Kf;
    r.back_emf(i, i) = leg.Ke;
    r.voltage_input(i, i) = kcs * leg.KV;
    r.torque_per_current(i, i) = leg.KT;
    r.position_output(i, i) = 1.0;
  }
  return r;
}

double StewartTorquePerInput(const StewartLeg& leg) {
  const double kcs = leg.Kc * leg.Ks;
  return leg.KT * kcs * leg.KV / (leg.R + kcs * leg.Kf);
}

Eigen::VectorXd NaturalFrequencies(const Eigen::MatrixXd& K, const Eigen::MatrixXd& M) {
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(K, M);
  const double top = eig.eigenvalues().maxCoeff();
  std::vector<double> w;
  for (int k = 0; k < eig.eigenvalues().size(); ++k) {
    const double lambda = eig.eigenvalues()(k);
    if (lambda > 1e-12 * top) w.push_back(std::sqrt(lambda));
  }
  return Eigen::Map<Eigen::VectorXd>(w.data(), static_cast<int>(w.size()));
}

namespace {

// Hermite cubic shape functions on an element of length h at s in [0, h].
Eigen::Vector4d Hermite(double s, double h) {
  const double x = s / h;
  return {1 - 3 * x * x + 2 * x * x * x, h * (x - 2 * x * x + x * x * x), 3 * x * x - 2 * x * x * x,
          h * (x * x * x - x * x)};
}

struct BeamElement {
  Eigen::Matrix4d mass, stiffness;
  Eigen::Vector4d hub_coupling;  // int rho_a x N_i dx
  double hub_inertia;            // int rho_a x^2 dx
};

BeamElement MakeElement(const ArmParameters& p, double x0, double h) {
  BeamElement e;
  const double h2 = h * h;
  e.mass << 156, 22 * h, 54, -13 * h, 22 * h, 4 * h2, 13 * h, -3 * h2, 54, 13 * h, 156, -22 * h,
      -13 * h, -3 * h2, -22 * h, 4 * h2;
  e.mass *= p.rho_a * h / 420.0;
  e.stiffness << 12, 6 * h, -12, 6 * h, 6 * h, 4 * h2, -6 * h, 2 * h2, -12, -6 * h, 12, -6 * h,
      6 * h, 2 * h2, -6 * h, 4 * h2;
  e.stiffness *= p.EI / (h2 * h);
  // Three-point Gauss is exact for the quartic integrand x N_i(x).
  const double gp[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)};
  const double gw[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  e.hub_coupling.setZero();
  for (int q = 0; q < 3; ++q) {
    const double s = 0.5 * h * (gp[q] + 1.0);
    e.hub_coupling += 0.5 * h * gw[q] * p.rho_a * (x0 + s) * Hermite(s, h);
  }
  e.hub_inertia = p.rho_a * (std::pow(x0 + h, 3) - std::pow(x0, 3)) / 3.0;
  return e;
}

}  // namespace

ArmFe BuildArmFe(const ArmParameters& p, int elements) {
  const int n = 1 + 2 * elements;
  ArmFe arm;
  arm.rig = ElectroMechanical::Zero(n, 0, 1, 2);
  Eigen::MatrixXd& M = arm.rig.M;
  Eigen::MatrixXd& K = arm.rig.K;
  const double h = p.length / elements;
  // Node k (1..elements) has deflection dof 2k-1 and slope dof 2k; node 0 is clamped.
  auto dof = [](int node, int component) { return node == 0 ? -1 : 2 * node - 1 + component; };
  for (int e = 0; e < elements; ++e) {
    const BeamElement el = MakeElement(p, e * h, h);
    const int idx[4] = {dof(e, 0), dof(e, 1), dof(e + 1, 0), dof(e + 1, 1)};
    M(0, 0) += el.hub_inertia;
    for (int a = 0; a < 4; ++a) {
      if (idx[a] < 0) continue;
      M(0, idx[a]) += el.hub_coupling(a);
      M(idx[a], 0) += el.hub_coupling(a);
      for (int b = 0; b < 4; ++b) {
        if (idx[b] < 0) continue;
        M(idx[a], idx[b]) += el.mass(a, b);
        K(idx[a], idx[b]) += el.stiffness(a, b);
      }
    }
  }
  const int tip = dof(elements, 0);
  M(0, 0) += p.hub_inertia + p.tip_mass * p.length * p.length;
  M(0, tip) += p.tip_mass * p.length;
  M(tip, 0) += p.tip_mass * p.length;
  M(tip, tip) += p.tip_mass;

  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(K, M);
  const Eigen::MatrixXd& V = eig.eigenvectors();  // V^T M V = I
  Eigen::VectorXd modal = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < n; ++k)
    modal(k) = 2.0 * p.damping_ratio * std::sqrt(std::max(eig.eigenvalues()(k), 0.0));
  arm.rig.C = M * V * modal.asDiagonal() * V.transpose() * M;
  arm.rig.force_input(0, 0) = 1.0;
  arm.rig.position_output(0, 0) = 1.0;
  arm.rig.position_output(1, tip) = 1.0;
  arm.natural_frequencies = NaturalFrequencies(K, M);
  arm.hub_dof = 0;
  arm.tip_dof = tip;
  return arm;
}

}  // namespace physical_suite
