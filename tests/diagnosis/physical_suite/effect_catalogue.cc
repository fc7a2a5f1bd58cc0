#include "effect_catalogue.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "chain_effects.h"
#include "nonlinear_elements.h"
#include "plant_catalogue.h"

namespace physical_suite {

namespace detail {

std::string Format(const char* fmt, ...) {
  char buffer[1024];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buffer, sizeof buffer, fmt, args);
  va_end(args);
  return buffer;
}

std::vector<int> Channels(size_t count, int channel) {
  if (channel >= 0) return {channel};
  std::vector<int> all;
  for (size_t k = 0; k < count; ++k) all.push_back(static_cast<int>(k));
  return all;
}

std::string Where(const PlantInstance& p, Side side, int channel) {
  auto one = [&](const std::vector<std::string>& names, const char* kind) {
    if (channel < 0 && names.size() > 1) return std::string("every ") + kind;
    return std::string(kind) + " " + names[std::max(channel, 0)];
  };
  switch (side) {
    case Side::kInput: return one(p.inputs, "input");
    case Side::kOutput: return one(p.outputs, "output");
    case Side::kBetweenInputs: return "between inputs";
    case Side::kBetweenOutputs: return "between outputs";
    case Side::kMode3: return "mode 3";
    case Side::kTipMass: return "tip mass";
  }
  return "?";
}

Eigen::VectorXd Unit(int n, int k) { return Eigen::VectorXd::Unit(n, k); }

Target TargetOf(const Placement& at, const PlantInstance& p) {
  const bool input = at.side == Side::kInput;
  return {input, Channels(input ? p.inputs.size() : p.outputs.size(), at.channel)};
}

std::function<void(RigBuilder&)> AppendBlock(bool input, std::shared_ptr<ChainBlock> block) {
  return [input, block](RigBuilder& b) { (input ? b.rig.input_chain : b.rig.output_chain).push_back(block); };
}

DriveSide SplitDriveSide(const PlantInstance& p, int c, Rng& rng) {
  switch (p.kind) {
    case PlantKind::kStewart: {
      const StewartLeg& leg = p.stewart_truth.legs[c];
      // The loads' mass matrix must stay positive definite with J12: at most ~half to the motor.
      return {leg.J, leg.J * rng.Uniform(0.15, 0.4), leg.B, true};
    }
    case PlantKind::kArm: {
      const double total = BuildArmFe(p.arm_truth).rig.M(0, 0);
      return {total, p.arm_truth.hub_inertia * rng.Uniform(0.3, 0.8), 0.0, false};
    }
    default:
      return {p.drive_truth.J, p.drive_truth.J * rng.Uniform(0.25, 0.75), p.drive_truth.b,
              rng.Bernoulli(0.5)};
  }
}

}  // namespace detail

namespace {

using namespace detail;

Effect Base(const std::string& name, const Placement& at, const PlantInstance& p) {
  Effect e;
  e.name = name;
  e.variant = at.variant;
  e.where = Where(p, at.side, at.channel);
  return e;
}

void DrawSampling(double w_max, Rng& rng, double* Ts, double* tc) {
  do {
    *Ts = 2.0 * rng.Uniform(0.08, 0.35) / w_max;
    *tc = *Ts * rng.Uniform(0.2, 1.0);
  } while (w_max * (*Ts / 2 + *tc) < 0.3 || w_max * (*Ts / 2 + *tc) > 1.2);
}

Effect DrawDelay(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("delay", at, p);
  const auto [input, ch] = TargetOf(at, p);
  if (at.variant == "transport") {
    const double T = rng.Uniform(0.3, 1.2) / p.w_max();
    e.stage = input ? Stage::kInputDelay : Stage::kOutputDelay;
    e.parameters = {{"delay", T, true}};
    e.physics = Format("transport delay %.4g ms (%s)", T * 1e3,
                       input ? "fieldbus latency of the drive command" : "sensor readout latency");
    e.apply = AppendBlock(input, std::make_shared<TransportDelay>(ch, T));
    return e;
  }
  double Ts, tc;
  DrawSampling(p.w_max(), rng, &Ts, &tc);
  e.parameters = {{"delay", Ts / 2 + tc, false}};
  if (at.variant == "digital_loop") {
    e.stage = Stage::kMeasurement;
    e.digital = true;
    e.physics = Format("digital controller: excitation sampled every Ts = %.4g ms, zero-order hold, "
                       "computation delay %.4g ms, outputs sampled (discrete-time response with "
                       "aliases); equivalent delay Ts/2 + t_c", Ts * 1e3, tc * 1e3);
    e.apply = [Ts, tc](RigBuilder& b) { b.rig.digital = Rig::Digital{Ts, tc, 40}; };
  } else {
    e.stage = Stage::kInputDelay;
    e.physics = Format("digital drive: command sampled every Ts = %.4g ms, zero-order hold, "
                       "computation delay %.4g ms, outputs measured in continuous time; "
                       "equivalent delay Ts/2 + t_c", Ts * 1e3, tc * 1e3);
    e.apply = AppendBlock(true, std::make_shared<SampledDataHold>(ch, Ts, tc));
  }
  return e;
}

Effect DrawActuatorLag(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("actuator_lag", at, p);
  const auto [input, ch] = TargetOf(at, p);
  e.stage = input ? Stage::kInputDynamics : Stage::kOutputDynamics;
  if (at.variant == "second_order") {
    const double wn = rng.LogUniform(p.w_max() / 5, p.w_max() / 1.2), zeta = rng.Uniform(0.5, 1.0);
    e.parameters = {{"natural_frequency", wn, true}, {"damping_ratio", zeta, true}};
    e.physics = Format("second-order drive stage (moving mass on a servo spring, damped): "
                       "w_n = %.4g rad/s, zeta = %.3f", wn, zeta);
    e.apply = AppendBlock(input, std::make_shared<SpringMassFilter>(ch, wn, zeta));
    return e;
  }
  const double tau = rng.Uniform(1.0, 5.0) / p.w_max();
  e.variant = "first_order";
  e.parameters = {{"time_constant", tau, true}};
  if (at.variant == "rate_limited") {
    const double a = p.amplitudes.back(), wm = p.w_max();
    const double margin = rng.Uniform(2.0, 5.0);
    const double rate = margin * a * wm / std::sqrt(1.0 + wm * wm * tau * tau);
    e.physics = Format("current loop (PI, pole-zero cancelled) tau = %.4g ms with a slew limit "
                       "%.4g units/s, %.2f x above the largest rate the excitation asks for "
                       "(never reached)", tau * 1e3, rate, margin);
    e.apply = AppendBlock(true, std::make_shared<RateLimitedDrive>(ch, tau, rate));
    return e;
  }
  e.physics = input ? Format("current loop (PI, pole-zero cancelled) tau = %.4g ms", tau * 1e3)
                    : Format("sensor RC anti-aliasing filter tau = %.4g ms", tau * 1e3);
  e.apply = AppendBlock(input, std::make_shared<FirstOrderDrive>(ch, tau));
  return e;
}

Effect DrawTwoMassDrive(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("resonance", at, p);
  e.stage = Stage::kStructure;
  const auto ch = Channels(p.inputs.size(), at.channel);
  const double wr = rng.LogUniform(4.0 * p.w_min(), p.w_max() / 2.5), zeta = rng.Uniform(0.02, 0.1);
  struct Shaft { int channel; double JM, k, c, viscous; bool on_motor; };
  std::vector<Shaft> shafts;
  double JL0 = 0.0;
  for (int c : ch) {
    const DriveSide s = SplitDriveSide(p, c, rng);
    const double JL = s.inertia - s.motor_inertia, Jred = s.motor_inertia * JL / s.inertia;
    const double k = wr * wr * Jred;
    shafts.push_back({c, s.motor_inertia, k, 2.0 * zeta * std::sqrt(k * Jred), s.viscous, s.sensor_on_motor});
    if (shafts.size() == 1) JL0 = JL;
  }
  const Shaft& s0 = shafts.front();
  e.variant = s0.on_motor ? "with_antiresonance" : "without_antiresonance";
  e.parameters = {{"natural_frequency", wr, false}, {"damping_ratio", zeta, false}};
  if (s0.on_motor) {
    e.parameters.push_back({"antiresonance_frequency", std::sqrt(s0.k / JL0), false});
    e.parameters.push_back({"antiresonance_damping_ratio", s0.c / (2.0 * std::sqrt(s0.k * JL0)), false});
  }
  e.physics = Format("two-mass drive: motor inertia %.3g kg m^2 on a shaft k = %.4g N m/rad, "
                     "c = %.3g N m s/rad to the load (%.3g kg m^2), angle sensed on the %s; the "
                     "isolated two-mass mode w_r = %.4g rad/s, zeta = %.3f (equivalent values: the "
                     "plant's coupling and back-EMF move them)",
                     s0.JM, s0.k, s0.c, JL0, s0.on_motor ? "motor" : "load", wr, zeta);
  e.apply = [shafts](RigBuilder& b) {
    for (const Shaft& s : shafts) {
      const int load = b.drive_dof[s.channel];
      const int motor = SplitMotor(b.rig.core, load, s.JM, s.viscous, s.on_motor);
      Connect(b.rig.core, motor, load, s.k, s.c);
      b.drive_dof[s.channel] = motor;
    }
  };
  return e;
}

Effect DrawResonance(const Placement& at, const PlantInstance& p, Rng& rng) {
  if (at.side == Side::kInput) return DrawTwoMassDrive(at, p, rng);
  Effect e = Base("resonance", at, p);
  e.stage = Stage::kOutputDynamics;
  const std::vector<int> ch = TargetOf(at, p).channels;
  const double wn = rng.LogUniform(4.0 * p.w_min(), p.w_max() / 2.0), zeta = rng.Uniform(0.02, 0.1);
  e.variant = "without_antiresonance";
  e.parameters = {{"natural_frequency", wn, true}, {"damping_ratio", zeta, true}};
  e.physics = Format("sensor on a compliant mount (sensor mass on a spring): w_n = %.4g rad/s, "
                     "zeta = %.3f", wn, zeta);
  e.apply = AppendBlock(false, std::make_shared<SpringMassFilter>(ch, wn, zeta));
  return e;
}

Effect DrawGainError(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("gain_error", at, p);
  const auto [input, ch] = TargetOf(at, p);
  e.stage = input ? Stage::kInputGain : Stage::kOutputGain;
  const double k = rng.Bernoulli(0.5) ? rng.Uniform(0.6, 0.85) : rng.Uniform(1.18, 1.5);
  e.parameters = {{"gain_factor", k, true}};
  e.physics = Format("%s off by a factor %.4f", input ? "amplifier gain" : "sensor scale", k);
  e.apply = AppendBlock(input, std::make_shared<StaticGain>(ch, k));
  return e;
}

Effect DrawCrossCoupling(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("cross_coupling", at, p);
  const double c12 = rng.Sign() * rng.Uniform(0.08, 0.3), c21 = rng.Sign() * rng.Uniform(0.08, 0.3);
  Eigen::MatrixXd C(2, 2);
  C << 0.0, c12, c21, 0.0;
  const bool outputs = at.side == Side::kBetweenOutputs;
  const auto& names = outputs ? p.outputs : p.inputs;
  const bool exact = at.variant != "mechanical";
  e.parameters = {{"coupling[" + names[0] + "<-" + names[1] + "]", c12, exact},
                  {"coupling[" + names[1] + "<-" + names[0] + "]", c21, exact}};
  if (at.variant == "mechanical") {
    e.stage = Stage::kTorqueCoupling;
    e.physics = Format("torque crosstalk: motor i feels KT_i (i_i + c_ij i_j), c12 = %.3f, c21 = "
                       "%.3f (equivalent input coupling through the current loops)", c12, c21);
    const double KT[2] = {p.stewart_truth.legs[0].KT, p.stewart_truth.legs[1].KT};
    e.apply = [C, KT](RigBuilder& b) {
      for (int i = 0; i < 2; ++i) b.rig.core.torque_per_current(b.drive_dof[i], 1 - i) += KT[i] * C(i, 1 - i);
    };
    return e;
  }
  e.stage = outputs ? Stage::kOutputCrosstalk : Stage::kInputCrosstalk;
  e.physics = Format("%s crosstalk (I + C), c12 = %.3f, c21 = %.3f",
                     outputs ? "sensor signal" : "drive command wiring", c12, c21);
  e.apply = AppendBlock(!outputs, std::make_shared<Crosstalk>(C));
  return e;
}

Effect DrawFriction(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("coulomb_friction", at, p);
  e.stage = Stage::kFriction;
  e.time_domain = e.amplitude_dependent = true;
  e.variant = "stribeck";
  const auto ch = Channels(p.inputs.size(), at.channel);
  const double ratio = rng.Uniform(0.12, 0.35), a = p.amplitude, wc = p.w_centre();
  const double static_ratio = rng.Uniform(1.2, 1.6), vs_ratio = rng.Uniform(0.05, 0.3);
  struct Level { int channel; double Fc, Fs, vs; };
  std::vector<Level> levels;
  for (int c : ch) {
    const double Fc = ratio * a * p.torque_per_input[c];
    levels.push_back({c, Fc, static_ratio * Fc, vs_ratio * wc * DriveAngleAmplitude(p, c, a, wc)});
  }
  e.parameters = {{"friction_level", ratio * a, false}};
  e.physics = Format("Stribeck friction with stiction on the drive shaft: Coulomb %.4g N m, static "
                     "%.4g N m, Stribeck velocity %.4g rad/s; friction_level = the Coulomb torque "
                     "in input units (static torque gain of the drive)",
                     levels[0].Fc, levels[0].Fs, levels[0].vs);
  e.apply = [levels](RigBuilder& b) {
    for (const Level& l : levels)
      b.rig.elements.push_back({Unit(b.rig.core.dofs(), b.drive_dof[l.channel]),
                                std::make_shared<StribeckFriction>(l.Fc, l.Fs, l.vs)});
  };
  return e;
}

Effect DrawBacklash(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("backlash", at, p);
  e.stage = Stage::kStructure;
  e.time_domain = e.amplitude_dependent = true;
  e.variant = "two_mass_gear";
  const auto ch = Channels(p.inputs.size(), at.channel);
  const double rho = rng.LogUniform(0.005, 0.1), a = p.amplitude, wc = p.w_centre();
  struct Gear { int channel; double JM, viscous, play, lock; bool on_motor; };
  std::vector<Gear> gears;
  for (int c : ch) {
    const DriveSide s = SplitDriveSide(p, c, rng);
    const double Jred = s.motor_inertia * (s.inertia - s.motor_inertia) / s.inertia;
    gears.push_back({c, s.motor_inertia, s.viscous, rho * DriveAngleAmplitude(p, c, a, wc),
                     Jred * std::pow(30.0 * p.w_max(), 2), s.sensor_on_motor});
  }
  e.parameters = {{"half_width", rho * a, false}};
  e.physics = Format("gear play +-%.4g rad between motor (%.3g kg m^2) and load, rigid plastic "
                     "contact, angle sensed on the %s; half_width = the input amplitude whose "
                     "linear motor-angle amplitude at w = %.4g rad/s equals the play (equivalent)",
                     gears[0].play, gears[0].JM, gears[0].on_motor ? "motor" : "load", wc);
  e.apply = [gears](RigBuilder& b) {
    for (const Gear& g : gears) {
      const int load = b.drive_dof[g.channel];
      const int motor = SplitMotor(b.rig.core, load, g.JM, g.viscous, g.on_motor);
      Eigen::VectorXd d = Unit(b.rig.core.dofs(), motor) - Unit(b.rig.core.dofs(), load);
      b.rig.elements.push_back({d, std::make_shared<GearBacklash>(g.play, g.lock)});
      b.drive_dof[g.channel] = motor;
    }
  };
  return e;
}

Effect DrawTruncatedMode(const Placement& at, const PlantInstance& p, Rng&) {
  Effect e = Base("truncated_mode", at, p);
  e.stage = Stage::kPlantParameters;
  const double w3 = BuildArmFe(p.arm_truth).natural_frequencies(2);
  e.parameters = {{"natural_frequency", w3, true}};
  e.physics = Format("the beam's third elastic mode (finite elements, free hub) at %.4g rad/s lies "
                     "inside the band, which ends at %.4g rad/s; the nominal has 2 modes", w3, p.w_max());
  e.apply = [](RigBuilder&) {};
  return e;
}

Effect DrawPayload(const Placement& at, const PlantInstance& p, Rng& rng) {
  Effect e = Base("payload_mismatch", at, p);
  e.stage = Stage::kPlantParameters;
  const double factor = rng.Bernoulli(0.5) ? rng.Uniform(0.3, 0.6) : rng.Uniform(1.6, 2.5);
  const double m = p.arm_nominal.tip_mass * factor;
  e.parameters = {{"tip_mass", m, true}};
  e.physics = Format("tip mass %.4g kg (x%.2f of the nominal), outside the stated range", m, factor);
  e.apply = [m](RigBuilder& b) { b.arm.tip_mass = m; };
  return e;
}

}  // namespace

std::vector<std::string> LibraryEffects(PlantKind kind) {
  std::vector<std::string> e = {"delay", "actuator_lag", "resonance", "gain_error", "coulomb_friction", "backlash"};
  if (kind == PlantKind::kStewart) e.push_back("cross_coupling");
  if (kind == PlantKind::kArm) {
    e.push_back("truncated_mode");
    e.push_back("payload_mismatch");
  }
  return e;
}

std::vector<Placement> Placements(const std::string& effect, PlantKind kind) {
  using S = Side;
  const bool siso = IsSiso(kind), stewart = kind == PlantKind::kStewart;
  if (effect == "delay") {
    if (siso) return {{"transport", S::kInput, 0}, {"transport", S::kOutput, 0}, {"digital_loop", S::kInput, -1}, {"digital_drive", S::kInput, 0}};
    if (stewart) return {{"transport", S::kInput, 0}, {"transport", S::kInput, 1}, {"transport", S::kOutput, 0}, {"transport", S::kOutput, 1},
                         {"digital_loop", S::kInput, -1}, {"transport", S::kOutput, -1}, {"digital_drive", S::kInput, 0}, {"digital_drive", S::kInput, 1}};
    return {{"transport", S::kInput, 0}, {"digital_drive", S::kInput, 0}, {"digital_loop", S::kInput, -1},
            {"transport", S::kOutput, 0}, {"transport", S::kOutput, 1}, {"transport", S::kOutput, -1}};
  }
  if (effect == "actuator_lag") {
    if (siso) return {{"first_order", S::kInput, 0}, {"second_order", S::kInput, 0}, {"rate_limited", S::kInput, 0}, {"sensor_first_order", S::kOutput, 0}};
    if (stewart) return {{"first_order", S::kInput, 0}, {"second_order", S::kInput, 1}, {"first_order", S::kInput, -1}, {"second_order", S::kInput, -1},
                         {"rate_limited", S::kInput, 0}, {"sensor_first_order", S::kOutput, 0}, {"sensor_first_order", S::kOutput, 1}, {"sensor_first_order", S::kOutput, -1}};
    return {{"first_order", S::kInput, 0}, {"second_order", S::kInput, 0}, {"rate_limited", S::kInput, 0},
            {"sensor_first_order", S::kOutput, 0}, {"sensor_first_order", S::kOutput, 1}, {"sensor_first_order", S::kOutput, -1}};
  }
  if (effect == "resonance") {
    if (siso) return {{"two_mass", S::kInput, 0}, {"two_mass", S::kInput, 0}, {"sensor_mount", S::kOutput, 0}};
    if (stewart) return {{"two_mass", S::kInput, 0}, {"two_mass", S::kInput, 1}, {"two_mass", S::kInput, -1},
                         {"sensor_mount", S::kOutput, 0}, {"sensor_mount", S::kOutput, 1}, {"sensor_mount", S::kOutput, -1}};
    return {{"two_mass", S::kInput, 0}, {"sensor_mount", S::kOutput, 0}, {"sensor_mount", S::kOutput, 1}};
  }
  if (effect == "gain_error") {
    if (siso) return {{"amplifier", S::kInput, 0}, {"sensor", S::kOutput, 0}};
    if (stewart) return {{"amplifier", S::kInput, 0}, {"amplifier", S::kInput, 1}, {"amplifier", S::kInput, -1},
                         {"sensor", S::kOutput, 0}, {"sensor", S::kOutput, 1}, {"sensor", S::kOutput, -1}};
    return {{"amplifier", S::kInput, 0}, {"sensor", S::kOutput, 0}, {"sensor", S::kOutput, 1}, {"sensor", S::kOutput, -1}};
  }
  if (effect == "cross_coupling")
    return {{"electrical", S::kBetweenInputs, -1}, {"mechanical", S::kBetweenInputs, -1}, {"sensor", S::kBetweenOutputs, -1}};
  if (effect == "coulomb_friction" || effect == "backlash") {
    if (stewart) return {{"", S::kInput, 0}, {"", S::kInput, 1}, {"", S::kInput, -1}};
    return {{"", S::kInput, 0}};
  }
  if (effect == "truncated_mode") return {{"", S::kMode3, -1}};
  if (effect == "payload_mismatch") return {{"", S::kTipMass, -1}};
  throw std::invalid_argument("unknown effect " + effect);
}

bool IsAmplitudeDependent(const std::string& effect, const Placement& at) {
  return effect == "coulomb_friction" || effect == "backlash" ||
         at.variant == "rate_limit_reached" || at.variant == "iwan_joint";
}

Effect DrawEffect(const std::string& effect, const Placement& at, const PlantInstance& p, Rng& rng) {
  if (effect == "delay") return DrawDelay(at, p, rng);
  if (effect == "actuator_lag") return DrawActuatorLag(at, p, rng);
  if (effect == "resonance") return DrawResonance(at, p, rng);
  if (effect == "gain_error") return DrawGainError(at, p, rng);
  if (effect == "cross_coupling") return DrawCrossCoupling(at, p, rng);
  if (effect == "coulomb_friction") return DrawFriction(at, p, rng);
  if (effect == "backlash") return DrawBacklash(at, p, rng);
  if (effect == "truncated_mode") return DrawTruncatedMode(at, p, rng);
  if (effect == "payload_mismatch") return DrawPayload(at, p, rng);
  throw std::invalid_argument("unknown effect " + effect);
}

}  // namespace physical_suite
