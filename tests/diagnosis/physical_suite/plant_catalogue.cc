#include "plant_catalogue.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace physical_suite {

using nlohmann::json;

std::string PlantName(PlantKind kind) {
  switch (kind) {
    case PlantKind::kMotorPosition: return "dc_motor_position";
    case PlantKind::kMotorVelocity: return "dc_motor_velocity";
    case PlantKind::kServoPosition: return "current_driven_servo_position";
    case PlantKind::kStewart: return "stewart_leg_pair";
    case PlantKind::kArm: return "flexible_arm";
  }
  return "?";
}

bool IsSiso(PlantKind kind) { return kind != PlantKind::kStewart && kind != PlantKind::kArm; }

std::vector<double> LogGrid(double lo, double hi, int count) {
  std::vector<double> w(count);
  for (int k = 0; k < count; ++k) w[k] = lo * std::pow(hi / lo, k / (count - 1.0));
  return w;
}

namespace {

json TransferFunctionJson(const TransferFunction& tf) {
  const double lead = tf.den.front();
  json num = json::array(), den = json::array();
  for (double c : tf.num) num.push_back(c / lead);
  for (double c : tf.den) den.push_back(c / lead);
  return {{"type", "transfer_function"}, {"num", num}, {"den", den},
          {"inputs", {"u"}}, {"outputs", {"y"}}};
}

double LargestRelativeDeviation(const DcDrive& a, const DcDrive& b, const std::vector<double>& w) {
  const TransferFunction ta = DcDriveTransferFunction(a), tb = DcDriveTransferFunction(b);
  double worst = 0.0;
  for (double wk : w) worst = std::max(worst, std::abs(ta.Response(wk) / tb.Response(wk) - 1.0));
  return worst;
}

// The truth: every physical parameter off by up to r, scaled back until the response stays
// within half the stated relative bound over the band.
DcDrive PerturbDrive(const DcDrive& nominal, double r, const std::vector<double>& w, Rng& rng) {
  double d[5];
  for (double& x : d) x = rng.Uniform(-r, r);
  double scale = 1.0;
  DcDrive truth = nominal;
  for (int it = 0; it < 30; ++it) {
    truth = nominal;
    truth.J *= 1.0 + scale * d[0];
    truth.b *= 1.0 + scale * d[1];
    truth.R *= 1.0 + scale * d[2];
    truth.L *= 1.0 + scale * d[3];
    truth.KT *= 1.0 + scale * d[4];
    truth.Ke = nominal.Ke * truth.KT / nominal.KT;  // one motor constant
    const double dev = LargestRelativeDeviation(truth, nominal, w);
    if (dev <= 0.5 * r) break;
    scale *= 0.9 * 0.5 * r / dev;
  }
  return truth;
}

PlantInstance DrawDrive(PlantKind kind, Rng& rng) {
  PlantInstance p;
  p.kind = kind;
  p.inputs = {"u"};
  p.outputs = {"y"};
  DcDrive& d = p.drive_nominal;
  d.voltage_driven = kind != PlantKind::kServoPosition;
  d.velocity_output = kind == PlantKind::kMotorVelocity;
  if (d.voltage_driven) {
    d.R = rng.LogUniform(0.5, 5.0);
    d.L = d.R * rng.LogUniform(0.3e-3, 3e-3);
    d.KT = d.Ke = rng.LogUniform(0.02, 0.2);
  } else {
    d.KT = rng.LogUniform(0.05, 1.0);
  }
  d.J = rng.LogUniform(1e-5, 1e-3);
  d.b = d.J * rng.LogUniform(0.1, 2.0);
  const double w_min = rng.LogUniform(0.5, 5.0);
  double w_max = w_min * std::pow(10.0, rng.Uniform(2.3, 3.0));
  if (d.voltage_driven) w_max = std::min(w_max, 3.0 * d.R / d.L);
  p.w = LogGrid(w_min, w_max, 60 + rng.Index(61));
  const double r = rng.Uniform(0.03, 0.08);
  p.drive_truth = PerturbDrive(d, r, p.w, rng);
  p.nominal = TransferFunctionJson(DcDriveTransferFunction(d));
  if (d.velocity_output) p.nominal["outputs_measure"] = {"velocity"};
  p.uncertainty = {{"relative", r}};
  p.amplitude = d.voltage_driven ? rng.LogUniform(0.5, 3.0) : rng.LogUniform(0.2, 2.0);
  p.torque_per_input = {DcDriveTorquePerInput(p.drive_truth)};
  return p;
}

json LegJson(const StewartLeg& l) {
  return {{"KT", l.KT}, {"L", l.L}, {"R", l.R}, {"Ke", l.Ke}, {"Kc", l.Kc}, {"Ks", l.Ks},
          {"Kf", l.Kf}, {"KV", l.KV}, {"B", l.B}, {"J", l.J}};
}

// Scales the parameters the spec perturbs (Ke, KV, Kc, J per leg; J12 once) by 1 + delta,
// delta uniform in [-r, r].
StewartPair PerturbPair(const StewartPair& p, double r, Rng& rng) {
  StewartPair q = p;
  for (StewartLeg& l : q.legs) {
    l.Ke *= 1.0 + rng.Uniform(-r, r);
    l.KV *= 1.0 + rng.Uniform(-r, r);
    l.Kc *= 1.0 + rng.Uniform(-r, r);
    l.J *= 1.0 + rng.Uniform(-r, r);
  }
  q.J12 *= 1.0 + rng.Uniform(-r, r);
  return q;
}

PlantInstance DrawStewart(Rng& rng) {
  PlantInstance p;
  p.kind = PlantKind::kStewart;
  p.inputs = {"u1", "u2"};
  p.outputs = {"theta1", "theta2"};
  StewartPair& n = p.stewart_nominal;  // the paper's pair (math-notes A.1), loads varied
  n.legs[0].J = 0.011 * rng.LogUniform(0.8, 1.25);
  n.legs[1].J = 0.012 * rng.LogUniform(0.8, 1.25);
  for (StewartLeg& l : n.legs) l.B = 0.004 * rng.LogUniform(0.5, 2.0);
  n.J12 = -rng.Uniform(0.55, 0.75) * std::sqrt(n.legs[0].J * n.legs[1].J);
  const double r = rng.Uniform(0.02, 0.05);
  p.stewart_truth = PerturbPair(n, 0.3 * r, rng);
  p.nominal = {{"type", "stewart_dido"}, {"legs", {LegJson(n.legs[0]), LegJson(n.legs[1])}},
               {"J12", n.J12}};
  p.uncertainty = {{"relative", {{"Ke", r}, {"KV", r}, {"Kc", r}, {"J", r}, {"J12", r}}},
                   {"distribution", "uniform"}, {"count", 16 + rng.Index(17)},
                   {"seed", 1 + rng.Index(1000)}, {"legs", "independent"}};
  p.w = LogGrid(1.0, 1000.0, 50 + rng.Index(31));
  p.amplitude = rng.LogUniform(0.5, 2.0);
  for (const StewartLeg& l : p.stewart_truth.legs) p.torque_per_input.push_back(StewartTorquePerInput(l));
  return p;
}

PlantInstance DrawArm(bool band_with_mode3, Rng& rng) {
  PlantInstance p;
  p.kind = PlantKind::kArm;
  p.inputs = {"torque"};
  p.outputs = {"theta", "tip_deflection"};
  ArmParameters& a = p.arm_nominal;
  a.EI = rng.LogUniform(1.2, 4.0);
  a.rho_a = rng.LogUniform(0.3, 1.0);
  a.length = rng.Uniform(0.5, 1.0);
  a.tip_mass = rng.LogUniform(0.05, 0.4);
  a.hub_inertia = rng.LogUniform(0.005, 0.05);
  a.damping_ratio = rng.Uniform(0.01, 0.03);
  p.arm_nominal_modes = BuildArmFe(a).natural_frequencies;
  const double w1 = p.arm_nominal_modes(0), w2 = p.arm_nominal_modes(1), w3 = p.arm_nominal_modes(2);
  const double w_max = band_with_mode3 ? w3 * rng.Uniform(1.15, 1.6)
                                       : std::min(w2 * rng.Uniform(1.3, 1.8), 0.6 * w3);
  p.w = LogGrid(w1 / rng.LogUniform(6.0, 12.0), w_max, 60 + rng.Index(41));
  const double um = rng.Uniform(0.08, 0.15), ue = rng.Uniform(0.03, 0.06);
  const double m_lo = a.tip_mass * (1 - um), m_hi = a.tip_mass * (1 + um);
  const double e_lo = a.EI * (1 - ue), e_hi = a.EI * (1 + ue);
  p.arm_truth = a;
  p.arm_truth.tip_mass = rng.Uniform(m_lo + 0.1 * (m_hi - m_lo), m_hi - 0.1 * (m_hi - m_lo));
  p.arm_truth.EI = rng.Uniform(e_lo + 0.1 * (e_hi - e_lo), e_hi - 0.1 * (e_hi - e_lo));
  p.nominal = {{"type", "flexible_arm"},
               {"arm", {{"EI", a.EI}, {"rho_a", a.rho_a}, {"length", a.length},
                        {"tip_mass", a.tip_mass}, {"hub_inertia", a.hub_inertia},
                        {"damping_ratio", a.damping_ratio}, {"g", 9.80665}}},
               {"modes", 2}};
  p.uncertainty = {{"tip_mass", {m_lo, m_hi}}, {"EI", {e_lo, e_hi}}, {"grid_points", 5}};
  p.amplitude = rng.LogUniform(0.05, 0.5);
  p.torque_per_input = {1.0};
  return p;
}

}  // namespace

PlantInstance DrawPlant(PlantKind kind, bool band_with_mode3, Rng& rng) {
  if (kind == PlantKind::kStewart) return DrawStewart(rng);
  if (kind == PlantKind::kArm) return DrawArm(band_with_mode3, rng);
  return DrawDrive(kind, rng);
}

ElectroMechanical ReducedArm(const ArmParameters& p, int modes) {
  ArmFe fe = BuildArmFe(p);
  const ElectroMechanical& full = fe.rig;
  const int n = full.dofs();
  // Clamped modes: the beam block with the hub held.
  const Eigen::MatrixXd Kb = full.K.bottomRightCorner(n - 1, n - 1), Mb = full.M.bottomRightCorner(n - 1, n - 1);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> clamped(Kb, Mb);
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(n, 1 + modes);
  T(0, 0) = 1.0;
  T.bottomRightCorner(n - 1, modes) = clamped.eigenvectors().leftCols(modes);
  ElectroMechanical r = ElectroMechanical::Zero(1 + modes, 0, 1, 2);
  r.M = T.transpose() * full.M * T;
  r.K = T.transpose() * full.K * T;
  r.force_input = T.transpose() * full.force_input;
  r.position_output = full.position_output * T;
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> coupled(r.K, r.M);
  Eigen::VectorXd modal(1 + modes);
  for (int k = 0; k <= modes; ++k)
    modal(k) = 2.0 * p.damping_ratio * std::sqrt(std::max(coupled.eigenvalues()(k), 0.0));
  const Eigen::MatrixXd& V = coupled.eigenvectors();
  r.C = r.M * V * modal.asDiagonal() * V.transpose() * r.M;
  return r;
}

namespace {

ModelSet DriveModelSet(const PlantInstance& p) {
  ModelSet s;
  const TransferFunction tf = DcDriveTransferFunction(p.drive_nominal);
  const double r = p.uncertainty["relative"].get<double>();
  for (double w : p.w) {
    const Complex n = tf.Response(w);
    s.nominal.push_back(Eigen::MatrixXcd::Constant(1, 1, n));
    s.allowance.push_back(Eigen::MatrixXd::Constant(1, 1, r * std::abs(n)));
  }
  return s;
}

}  // namespace

ModelSet NominalModelSet(const PlantInstance& p, Rng& rng) {
  if (IsSiso(p.kind)) return DriveModelSet(p);
  ModelSet s;
  std::vector<ElectroMechanical> members;
  ElectroMechanical nominal;
  if (p.kind == PlantKind::kStewart) {
    nominal = BuildStewartPair(p.stewart_nominal);
    const double r = p.uncertainty["relative"]["J"].get<double>();
    for (int k = 0; k < 24; ++k) members.push_back(BuildStewartPair(PerturbPair(p.stewart_nominal, r, rng)));
  } else {
    nominal = ReducedArm(p.arm_nominal, 2);
    const auto m = p.uncertainty["tip_mass"], e = p.uncertainty["EI"];
    for (int i = 0; i < 5; ++i)
      for (double EI : {e[0].get<double>(), e[1].get<double>()}) {
        ArmParameters a = p.arm_nominal;
        a.tip_mass = m[0].get<double>() + (m[1].get<double>() - m[0].get<double>()) * i / 4.0;
        a.EI = EI;
        members.push_back(ReducedArm(a, 2));
      }
  }
  for (double w : p.w) {
    const Eigen::MatrixXcd n = nominal.Response(w);
    Eigen::MatrixXd allowance = Eigen::MatrixXd::Zero(n.rows(), n.cols());
    for (const auto& member : members) allowance = allowance.cwiseMax((member.Response(w) - n).cwiseAbs());
    s.nominal.push_back(n);
    s.allowance.push_back(allowance);
  }
  return s;
}

double DriveAngleAmplitude(const PlantInstance& p, int input, double a, double w) {
  if (IsSiso(p.kind)) {
    DcDrive d = p.drive_truth;
    d.velocity_output = false;
    return a * std::abs(DcDriveTransferFunction(d).Response(w));
  }
  const ElectroMechanical rig = p.kind == PlantKind::kStewart ? BuildStewartPair(p.stewart_truth)
                                                              : BuildArmFe(p.arm_truth).rig;
  return a * std::abs(rig.Response(w)(input, input));
}

}  // namespace physical_suite
