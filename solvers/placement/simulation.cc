#include "rdesign/placement/simulation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rdesign::placement {
namespace {

// theta'' = (T + N) / m_eff for an r-mode model at (theta, q, q'), see the header comment.
struct RigidReduction {
  double m_eff = 0.0;
  const arm::ArmModel* model = nullptr;

  double N(double theta, const double* q, const double* q_dot) const {
    const arm::ModalData& m = model->modal;
    double coupling = 0.0, sum = 0.0;
    for (int j = 0; j < m.modes(); ++j) {
      const double G = model->modal_gravity[j];
      coupling += G * q[j];
      sum += m.B[j] * (model->stiffness[1 + j] * q[j] + model->damping[1 + j] * q_dot[j] +
                       G * std::cos(theta));
    }
    const double f_gtheta = model->gravity_moment * std::cos(theta) - coupling * std::sin(theta);
    return -f_gtheta + sum;
  }
};

RigidReduction Reduce(const arm::ArmModel& model) {
  RigidReduction reduction;
  reduction.model = &model;
  reduction.m_eff = model.rigid_inertia;
  for (int j = 0; j < model.modes(); ++j) {
    reduction.m_eff -= model.modal.M[j] * model.modal.B[j] * model.modal.B[j];
  }
  return reduction;
}

double Saturate(double x) { return std::clamp(x, -1.0, 1.0); }

}  // namespace

Status SimulationOptions::Validate() const {
  if (!(duration > 0.0 && duration <= 1000.0))
    return InvalidArgument("duration", "must be in (0, 1000] s");
  if (!(time_step >= 0.0 && time_step < duration)) {
    return InvalidArgument("time_step", "must be >= 0 (0: automatic) and below the duration");
  }
  if (extra_modes < 0 || extra_modes > 20)
    return InvalidArgument("extra_modes", "must be in [0, 20]");
  const double half_pi = 1.5707963267948966;
  if (!(theta_initial >= -half_pi - 1e-12 && theta_initial <= 1e-12)) {
    return InvalidArgument("theta_initial", "must be in [-pi/2, 0] (the paper's workspace)");
  }
  if (!(theta_target >= -half_pi - 1e-12 && theta_target <= 1e-12)) {
    return InvalidArgument("theta_target", "must be in [-pi/2, 0] (the paper's workspace)");
  }
  if (!(std::isnan(plant_tip_mass) || plant_tip_mass >= 0.0)) {
    return InvalidArgument("plant_tip_mass", "must be >= 0");
  }
  if (!(reaching_rate > 0.0 && std::isfinite(reaching_rate))) {
    return InvalidArgument("reaching_rate", "must be > 0");
  }
  if (!(boundary_layer_bandwidth >= 0.0 && std::isfinite(boundary_layer_bandwidth))) {
    return InvalidArgument("boundary_layer_bandwidth", "must be >= 0 (0: automatic)");
  }
  if (output_points < 10 || output_points > 100000) {
    return InvalidArgument("output_points", "must be in [10, 100000]");
  }
  if (!(settling_band > 0.0 && settling_band < 1.0)) {
    return InvalidArgument("settling_band", "must be in (0, 1)");
  }
  return Status::Ok();
}

SimulationResult SimulateClosedLoop(const arm::ArmParameters& nominal,
                                    const arm::ArmUncertainty& uncertainty,
                                    const arm::ModalData& design_modal,
                                    const SwitchingCoefficients& c, double largest_pole_modulus,
                                    const SimulationOptions& options, const RunControl& control) {
  SimulationResult result;
  if (Status s = options.Validate(); !s.ok()) {
    result.status = s;
    return result;
  }
  const int r = design_modal.modes();
  arm::ArmParameters plant_arm = nominal;
  if (!std::isnan(options.plant_tip_mass)) plant_arm.tip_mass = options.plant_tip_mass;
  const int n = r + options.extra_modes;
  auto plant = arm::BuildArmModel(plant_arm, n);
  auto nominal_model = arm::BuildArmModel(nominal, r);
  if (!plant.ok() || !nominal_model.ok()) {
    result.status = !plant.ok() ? plant.status() : nominal_model.status();
    return result;
  }
  // The plant feels the gravity of the beam it simulates; the controller's model (nominal and
  // corners) keeps the paper's modal gravity, so the difference is what that idealisation costs.
  if (options.distributed_gravity) plant->modal_gravity = plant->gravity_distributed;
  std::vector<arm::ArmModel> corners;
  for (double m : {uncertainty.tip_mass_lo, uncertainty.tip_mass_hi}) {
    for (double EI : {uncertainty.EI_lo, uncertainty.EI_hi}) {
      arm::ArmParameters corner = nominal;
      corner.tip_mass = m;
      corner.EI = EI;
      auto model = arm::BuildArmModel(corner, r);
      if (!model.ok()) {
        result.status = model.status();
        return result;
      }
      corners.push_back(*model);
    }
  }
  const RigidReduction nominal_reduction = Reduce(*nominal_model);
  std::vector<RigidReduction> corner_reductions;
  for (const arm::ArmModel& model : corners) corner_reductions.push_back(Reduce(model));
  double dm_eff = 0.0;
  for (const RigidReduction& red : corner_reductions) {
    dm_eff = std::max(dm_eff, std::abs(red.m_eff - nominal_reduction.m_eff));
  }
  const Eigen::MatrixXd plant_mass_inverse = plant->mass.inverse();
  const double l = nominal.length, target = options.theta_target;

  // State X = [theta, q_1..q_n, theta', q_1'..q_n', v1, v2].
  const int dim = 2 * (n + 1) + 2;
  const int i_v1 = 2 * (n + 1), i_v2 = i_v1 + 1;
  // What the controller measures of the modes: the plant's own first r coordinates (a filter
  // that knows the payload), or the projection of the deflection on the nominal shapes in the
  // nominal mass inner product, q0_j = <phi0_j, w>_0 / M0_j (a real modal filter).
  Eigen::MatrixXd filter = Eigen::MatrixXd::Zero(r, n);
  for (int j = 0; j < r; ++j) {
    if (options.nominal_shape_filter) {
      const arm::ModeShape& pj = nominal_model->shapes[j];
      for (int k = 0; k < n; ++k) {
        const arm::ModeShape& pk = plant->shapes[k];
        const double inner =
            nominal.rho_a * arm::IntegrateGaussLegendre(
                                [&](double y) { return pj.Value(y) * pk.Value(y); }, 0.0, l,
                                4 + 2 * std::max(j, k), 16) +
            nominal.tip_mass * pj.Value(l) * pk.Value(l);
        filter(j, k) = inner / nominal_model->modal.M[j];
      }
    } else {
      filter(j, j) = 1.0;
    }
  }
  auto measured = [&](const Eigen::VectorXd& state) {
    Eigen::VectorXd y = state;
    y.segment(1, r) = filter * state.segment(1, n);
    y.segment(n + 2, r) = filter * state.segment(n + 2, n);
    return y;
  };
  auto v1_dot = [&](const Eigen::VectorXd& x) {
    double value = c.p0 * x[n + 1] + c.pb0 * (x[0] - target) + c.k * x[i_v2];
    for (int j = 0; j < r; ++j) value += c.p[j] * x[n + 2 + j] + c.pb[j] * x[1 + j];
    return value;
  };
  auto gain = [&](const Eigen::VectorXd& x, double v1d) {
    const double* q = x.data() + 1;
    const double* q_dot = x.data() + n + 2;
    const double n0 = nominal_reduction.N(x[0], q, q_dot);
    double dn = 0.0;
    for (const RigidReduction& red : corner_reductions) {
      dn = std::max(dn, std::abs(red.N(x[0], q, q_dot) - n0));
    }
    return 1.2 * (dn + dm_eff * std::abs(v1d)) / nominal_reduction.m_eff + options.reaching_rate;
  };

  Eigen::VectorXd x = Eigen::VectorXd::Zero(dim);
  x[0] = options.theta_initial;
  // Start at rest in the static gravity deflection, on the sliding surface (v1 = -theta' = 0).
  // Static modal deflection: M_j A_j q_j = -G_j cos(theta) (stiffness against gravity).
  for (int j = 0; j < n; ++j) {
    x[1 + j] = -plant->modal_gravity[j] * std::cos(options.theta_initial) / plant->stiffness[1 + j];
  }
  const double bandwidth = options.boundary_layer_bandwidth > 0.0 ? options.boundary_layer_bandwidth
                                                                  : 2.0 * largest_pole_modulus;
  const Eigen::VectorXd y0 = measured(x);
  const double phi = gain(y0, v1_dot(y0)) / bandwidth;
  result.boundary_layer = phi;

  auto torque_of = [&](const Eigen::VectorXd& state, double* s_out) {
    const Eigen::VectorXd y = measured(state);
    const double v1d = v1_dot(y);
    const double s = y[n + 1] + y[i_v1];
    const double n0 = nominal_reduction.N(y[0], y.data() + 1, y.data() + n + 2);
    const double T = -n0 - nominal_reduction.m_eff * v1d -
                     nominal_reduction.m_eff * gain(y, v1d) * Saturate(s / phi);
    if (s_out != nullptr) *s_out = s;
    return T;
  };
  auto derivative = [&](const Eigen::VectorXd& state) {
    Eigen::VectorXd d(dim);
    const double T = torque_of(state, nullptr);
    const double theta = state[0];
    Eigen::VectorXd force(n + 1);
    const double coupling = plant->modal_gravity.dot(state.segment(1, n));
    force[0] = T - (plant->gravity_moment * std::cos(theta) - coupling * std::sin(theta));
    for (int j = 0; j < n; ++j) {
      force[1 + j] = -plant->stiffness[1 + j] * state[1 + j] -
                     plant->damping[1 + j] * state[n + 2 + j] - plant->modal_gravity[j] * std::cos(theta);
    }
    d.head(n + 1) = state.segment(n + 1, n + 1);
    d.segment(n + 1, n + 1) = plant_mass_inverse * force;
    const Eigen::VectorXd y = measured(state);
    d[i_v1] = v1_dot(y);
    double tip_angle = y[0] - target;
    for (int j = 0; j < r; ++j) tip_angle += design_modal.phi_e[j] * y[1 + j] / l;
    d[i_v2] = tip_angle;
    return d;
  };

  double omega_max = std::sqrt(plant->modal.A.back());
  double dt = options.time_step > 0.0 ? options.time_step
                                      : std::min({1e-3, 0.25 / omega_max, 0.25 / bandwidth,
                                                  0.25 / std::max(largest_pole_modulus, 1e-9)});
  const int steps = static_cast<int>(std::ceil(options.duration / dt));
  dt = options.duration / steps;
  result.time_step = dt;
  result.plant_modes = n;
  result.plant_tip_mass = plant_arm.tip_mass;
  const int stride = std::max(1, steps / options.output_points);
  const double step_size = std::abs(target - options.theta_initial);
  const double band = options.settling_band * std::max(step_size, 1e-9);
  const double direction = target >= options.theta_initial ? 1.0 : -1.0;
  double last_outside = 0.0, max_over = 0.0, energy = 0.0, t = 0.0;
  std::vector<double> tail_w;
  auto record = [&](const Eigen::VectorXd& state, double time) {
    double s = 0.0;
    const double T = torque_of(state, &s);
    result.time.push_back(time);
    result.theta.push_back(state[0]);
    double w = 0.0;
    for (int j = 0; j < n; ++j) w += plant->modal.phi_e[j] * state[1 + j];
    result.tip_deflection.push_back(w);
    result.s.push_back(s);
    result.torque.push_back(T);
  };
  record(x, 0.0);
  for (int step = 1; step <= steps; ++step) {
    if (step % 2000 == 0) {
      if (Status s = control.Check("closed-loop simulation"); !s.ok()) {
        result.status = s;
        return result;
      }
      control.Report(static_cast<double>(step) / steps, "simulation");
    }
    const Eigen::VectorXd k1 = derivative(x);
    const Eigen::VectorXd k2 = derivative(x + 0.5 * dt * k1);
    const Eigen::VectorXd k3 = derivative(x + 0.5 * dt * k2);
    const Eigen::VectorXd k4 = derivative(x + dt * k3);
    x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    t = step * dt;
    // The model is meaningless once the arm has swung round several times: call it diverged.
    if (!x.allFinite() || std::abs(x[0]) > 10.0 * 3.14159265358979323846) {
      result.status = InternalError(
          "closed loop diverged at t = " + std::to_string(t) + " s (|theta| > 10 pi; time step " +
          std::to_string(dt) + " s): unstable with the plant's " + std::to_string(n) +
          " modes, its payload and the trigonometric gravity, although the design model may be "
          "stable");
      return result;
    }
    double s = 0.0;
    const double T = torque_of(x, &s);
    energy += T * T * dt;
    result.max_abs_torque = std::max(result.max_abs_torque, std::abs(T));
    result.max_abs_s = std::max(result.max_abs_s, std::abs(s));
    // Settling and overshoot of the tip angle theta + w(l)/l, the quantity the integral state
    // v2 regulates (the hub angle itself ends offset by the static gravity sag).
    double error = x[0] - target;
    for (int j = 0; j < n; ++j) error += plant->modal.phi_e[j] * x[1 + j] / l;
    if (std::abs(error) > band) last_outside = t;
    max_over = std::max(max_over, direction * error);
    if (t >= 0.8 * options.duration) {
      double w = 0.0;
      for (int j = 0; j < n; ++j) w += plant->modal.phi_e[j] * x[1 + j];
      tail_w.push_back(w);
    }
    if (step % stride == 0 || step == steps) record(x, t);
  }
  control.Report(1.0, "simulation");
  result.settling_time = last_outside;
  result.settled = last_outside < 0.95 * options.duration;
  result.overshoot_percent = 100.0 * max_over / std::max(step_size, 1e-12);
  double mean = 0.0;
  for (double w : tail_w) mean += w;
  mean /= std::max<size_t>(tail_w.size(), 1);
  for (double w : tail_w)
    result.residual_tip_vibration = std::max(result.residual_tip_vibration, std::abs(w - mean));
  double tip = x[0] - target;
  for (int j = 0; j < n; ++j) tip += plant->modal.phi_e[j] * x[1 + j] / l;
  result.final_tip_angle_error = tip;
  result.control_energy = energy;
  result.rms_torque = std::sqrt(energy / options.duration);
  result.status = Status::Ok();
  return result;
}

}  // namespace rdesign::placement
