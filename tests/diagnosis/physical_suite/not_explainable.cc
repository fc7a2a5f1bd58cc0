// Effects outside the diagnoser's library, each with a signature no library effect (delay,
// lags, a lightly damped mode, static gains or coupling, friction, backlash, arm payload or
// mode) reproduces across the band.
#include <cmath>
#include <memory>

#include "chain_effects.h"
#include "effect_catalogue.h"
#include "nonlinear_elements.h"
#include "plant_catalogue.h"

namespace physical_suite {

using namespace detail;

std::vector<Placement> NotExplainablePlacements(PlantKind kind) {
  using S = Side;
  switch (kind) {
    case PlantKind::kMotorVelocity:
      return {{"fractional_lag", S::kInput, 0}, {"notch_gain_step", S::kInput, 0}, {"nonminimum_phase_zero", S::kOutput, 0},
              {"rate_limit_reached", S::kInput, 0}, {"iwan_joint", S::kInput, 0}};
    case PlantKind::kStewart:
      return {{"fractional_lag", S::kInput, -1}, {"ac_coupling", S::kOutput, -1}, {"notch_gain_step", S::kInput, 0},
              {"nonminimum_phase_zero", S::kOutput, 1}, {"rate_limit_reached", S::kInput, 1}, {"iwan_joint", S::kInput, 0},
              {"ac_coupling", S::kOutput, 0}, {"fractional_lag", S::kInput, 1}};
    case PlantKind::kArm:
      return {{"fractional_lag", S::kInput, 0}, {"ac_coupling", S::kOutput, 0}, {"notch_gain_step", S::kInput, 0},
              {"nonminimum_phase_zero", S::kOutput, 1}, {"rate_limit_reached", S::kInput, 0}};
    default:
      return {{"fractional_lag", S::kInput, 0}, {"ac_coupling", S::kOutput, 0}, {"notch_gain_step", S::kInput, 0},
              {"nonminimum_phase_zero", S::kOutput, 0}, {"rate_limit_reached", S::kInput, 0}, {"iwan_joint", S::kInput, 0}};
  }
}

namespace {

Effect IwanJointDrive(Effect e, const Placement& at, const PlantInstance& p, Rng& rng) {
  const int c = at.channel < 0 ? 0 : at.channel;
  const DriveSide s = SplitDriveSide(p, c, rng);
  const double JL = s.inertia - s.motor_inertia, Jred = s.motor_inertia * JL / s.inertia;
  const double wj = rng.LogUniform(4.0 * p.w_min(), p.w_max() / 3.0);
  const double k_total = wj * wj * Jred, linear_share = rng.Uniform(0.3, 0.6);
  const double damping = 2.0 * 0.02 * std::sqrt(k_total * Jred);
  // Joint torque below the mode ~ the load's share of the drive torque, at the larger amplitude.
  const double torque = (JL / s.inertia) * p.amplitudes.back() * p.torque_per_input[c];
  const double top = rng.Uniform(0.3, 0.8) * torque;
  const int n = 8;
  std::vector<double> k(n, (1.0 - linear_share) * k_total / n), thresholds(n);
  for (int i = 0; i < n; ++i) thresholds[i] = top * (i + 1) / n;
  e.stage = Stage::kStructure;
  e.time_domain = e.amplitude_dependent = true;
  e.physics = Format("hysteretic shaft (Iwan/discrete Preisach joint) between motor and load: "
                     "stuck-joint mode %.4g rad/s, %.0f %% of the stiffness linear, 8 Jenkins "
                     "elements slipping from %.3g to %.3g N m: rate-independent, amplitude-dependent "
                     "stiffness and loss, neither a dead zone nor a friction at the drive",
                     wj, 100 * linear_share, thresholds.front(), thresholds.back());
  const bool on_motor = s.sensor_on_motor;
  const double JM = s.motor_inertia, viscous = s.viscous;
  e.apply = [=](RigBuilder& b) {
    const int load = b.drive_dof[c];
    const int motor = SplitMotor(b.rig.core, load, JM, viscous, on_motor);
    Connect(b.rig.core, motor, load, k_total, damping);
    const Eigen::VectorXd d = Unit(b.rig.core.dofs(), motor) - Unit(b.rig.core.dofs(), load);
    b.rig.elements.push_back({d, std::make_shared<IwanJoint>(k, thresholds)});
    b.rig.dwell.max_step = 0.1 / wj;
    b.drive_dof[c] = motor;
  };
  return e;
}

}  // namespace

Effect DrawNotExplainable(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e;
  e.name = "not_explainable";
  e.variant = at.variant;
  e.where = Where(p, at.side, at.channel);
  const auto [input, ch] = TargetOf(at, p);
  e.stage = input ? Stage::kInputDynamics : Stage::kOutputDynamics;
  auto push = [input = input](std::shared_ptr<ChainBlock> block) { return AppendBlock(input, std::move(block)); };
  const double wmin = p.w_min(), wmax = p.w_max(), wc = p.w_centre();
  if (at.variant == "fractional_lag") {
    const double corner = rng.LogUniform(wmin, std::sqrt(wmin * wc)), alpha = rng.Uniform(0.3, 0.6);
    e.physics = Format("eddy-current (diffusion) loss in the drive: (1 + s/%.4g)^-%.3f, a "
                       "constant-phase lag of %.0f deg over more than a decade", corner, alpha, 90 * alpha);
    e.apply = push(std::make_shared<FractionalLag>(ch, corner, alpha));
  } else if (at.variant == "ac_coupling") {
    const double eps = wmin * rng.Uniform(2.0, 6.0);
    e.physics = Format("AC-coupled position conditioner, high pass s/(s + %.4g): the integrator "
                       "looks leaky (pole at -%.4g rad/s, phase lead at low frequency)", eps, eps);
    e.apply = push(std::make_shared<AcCoupling>(ch, eps));
  } else if (at.variant == "notch_gain_step") {
    const double wn = rng.LogUniform(4.0 * wmin, wmax / 4.0), zz = rng.Uniform(0.03, 0.1), zp = rng.Uniform(0.5, 0.8);
    const double w1 = rng.LogUniform(2.0 * wmin, wmax / 10.0), step = rng.Uniform(1.5, 2.2);
    e.physics = Format("drive notch filter at %.4g rad/s (zeros zeta %.3f, poles zeta %.2f: a dip "
                       "without a resonance) and a lag-lead stage whose gain steps up x%.2f from %.4g "
                       "to %.4g rad/s", wn, zz, zp, step, w1, w1 * step);
    e.apply = push(std::make_shared<NotchAndGainStep>(ch, wn, zz, zp, w1, w1 * step));
  } else if (at.variant == "nonminimum_phase_zero") {
    const double z = rng.LogUniform(5.0 * wmin, wmax / 5.0);
    e.physics = Format("non-collocated sensing: an all-pass (1 - s/%.4g)/(1 + s/%.4g), flat gain "
                       "and a phase that saturates at -180 deg (not a delay)", z, z);
    e.apply = push(std::make_shared<NonMinimumPhaseZero>(ch, z));
  } else if (at.variant == "rate_limit_reached") {
    const double tau = rng.Uniform(0.2, 0.6) / wmax, w_onset = rng.LogUniform(wc, wmax / 3.0);
    const double rate = p.amplitude * w_onset / std::sqrt(1.0 + w_onset * w_onset * tau * tau);
    e.amplitude_dependent = e.time_domain = true;
    e.physics = Format("slew-rate-limited drive (tau = %.4g ms, limit %.4g units/s) reached above "
                       "%.4g rad/s at the smaller amplitude and lower at the larger: attenuation and "
                       "lag growing with frequency x amplitude", tau * 1e3, rate, w_onset);
    e.apply = push(std::make_shared<RateLimitedDrive>(ch, tau, rate));
  } else {
    return IwanJointDrive(e, at, p, rng);
  }
  return e;
}

}  // namespace physical_suite
