#include "diagnosis/blind_cases.h"

#include <cmath>

#include "rdesign/arm/arm_json.h"
#include "rdesign/arm/flexible_arm.h"
#include "rdesign/core/frequency.h"
#include "rdesign/io/json_cursor.h"
#include "rdesign/rig/rig.h"
#include "rdesign/stewart/dido_plant.h"
#include "rdesign/stewart/stewart_json.h"

namespace rdesign::blind {
namespace {

using nlohmann::json;

rig::StateSpace FromArm(const arm::ArmStateSpace& ss) {
  rig::StateSpace out;
  out.a = ss.a;
  out.b = ss.b;
  out.c = ss.c;
  out.d = Eigen::MatrixXd::Zero(ss.c.rows(), ss.b.cols());
  return out;
}

arm::ArmParameters NominalArm() {
  arm::ArmParameters a;
  a.EI = 2.0;
  a.rho_a = 0.6;
  a.length = 0.8;
  a.tip_mass = 0.2;
  a.hub_inertia = 0.02;
  a.damping_ratio = 0.02;
  return a;
}

}  // namespace

std::string PlantName(Plant plant) {
  switch (plant) {
    case Plant::kTransferFunction:
      return "transfer_function";
    case Plant::kStewart:
      return "stewart_dido";
    case Plant::kArm:
      return "flexible_arm";
  }
  return "?";
}

std::vector<std::string> SuiteEffects(Plant plant) {
  switch (plant) {
    case Plant::kTransferFunction:
      return {"none",    "delay", "actuator_lag", "resonance", "gain_error", "coulomb_friction",
              "backlash"};
    case Plant::kStewart:
      return {"none",       "delay",          "actuator_lag",     "resonance",
              "gain_error", "cross_coupling", "coulomb_friction", "backlash"};
    case Plant::kArm:
      return {"none",       "delay",          "actuator_lag",     "resonance",
              "gain_error", "truncated_mode", "payload_mismatch", "coulomb_friction",
              "backlash"};
  }
  return {};
}

StatusOr<GeneratedCase> GenerateCase(Plant plant, const std::string& effect, uint64_t seed,
                                     const std::string& id, bool hard) {
  rig::RigRandom random(seed * 7919 + 17);
  GeneratedCase out;
  out.label.id = id;
  out.label.plant = PlantName(plant);
  out.label.effect = effect;
  rig::RigPlant truth;
  rig::RigOptions options;
  options.seed = seed;
  options.repeats = 3;
  options.noise_relative = hard ? 0.02 : 0.01;
  options.outlier_probability = 0.02;
  // Effect size: the hard tier draws from the lower third of each range.
  const auto size = [&](double lo, double hi) {
    return hard ? random.Uniform(lo / 3.0, lo) : random.Uniform(lo, hi);
  };
  json request;
  request["version"] = 1;
  double amplitude_base = 1.0;

  if (plant == Plant::kTransferFunction) {
    // A motor with a load: 20 / (s (0.05 s + 1)) from drive input to angle.
    request["nominal"] = {
        {"type", "transfer_function"}, {"num", {20.0}}, {"den", {0.05, 1.0, 0.0}}};
    request["uncertainty"] = {{"relative", 0.03}};
    const double gain = 20.0 * (1.0 + random.Uniform(-0.015, 0.015));
    TransferMatrix tm(1, 1);
    tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{gain}),
                                   Polynomial(std::vector<double>{0.05, 1.0, 0.0}));
    truth.inputs = {"u"};
    truth.outputs = {"y"};
    truth.response = [tm](double w) { return tm.AtFrequency(w); };
    RDESIGN_ASSIGN_OR_RETURN(auto ss, rig::Realize(tm));
    truth.state_space = ss;
    options.frequencies_rad_s = MakeFrequencyGrid(1.0, 300.0, 28, GridSpacing::kLog);
  } else if (plant == Plant::kStewart) {
    const stewart::DidoPlant nominal = stewart::PaperExamplePlant();
    stewart::PerturbationSpec spec;
    for (const char* name : {"Ke", "KV", "Kc", "J"}) {
      for (int k = 0; k < 10; ++k) {
        if (stewart::LegParameterNames()[k] == name) spec.leg[k] = 0.03;
      }
    }
    spec.J12 = 0.03;
    spec.count = 16;
    spec.seed = 7;
    request["nominal"] = stewart::StewartPlantToJson(nominal);
    request["uncertainty"] = stewart::PerturbationSpecToJson(spec);
    stewart::PerturbationSpec truth_spec = spec;
    for (double& r : truth_spec.leg) r *= 0.3;
    truth_spec.J12 *= 0.3;
    truth_spec.seed = seed + 1000;
    const stewart::DidoPlant real = stewart::PerturbedPlant(nominal, truth_spec, 0);
    truth.inputs = {"u1", "u2"};
    truth.outputs = {"theta1", "theta2"};
    truth.response = [real](double w) -> Eigen::MatrixXcd {
      return stewart::AngleResponse(real, w);
    };
    RDESIGN_ASSIGN_OR_RETURN(auto ss, rig::Realize(stewart::AngleTransferMatrix(real)));
    truth.state_space = ss;
    options.frequencies_rad_s = MakeFrequencyGrid(1.0, 1000.0, 26, GridSpacing::kLog);
  } else {
    const arm::ArmParameters nominal = NominalArm();
    const int modes = 2;
    request["nominal"] = {
        {"type", "flexible_arm"}, {"arm", arm::ArmToJson(nominal)}, {"modes", modes}};
    request["uncertainty"] = {{"tip_mass", {0.18, 0.22}}, {"EI", {1.9, 2.1}}, {"grid_points", 5}};
    arm::ArmParameters real = nominal;
    real.tip_mass = random.Uniform(0.19, 0.21);
    real.EI = random.Uniform(1.95, 2.05);
    int real_modes = modes;
    if (effect == "truncated_mode") real_modes = modes + 1;
    if (effect == "payload_mismatch") {
      const double factor =
          random.Uniform() < 0.5 ? random.Uniform(0.3, 0.6) : random.Uniform(1.6, 2.5);
      real.tip_mass = nominal.tip_mass * factor;
      out.label.truth["tip_mass"] = real.tip_mass;
    }
    RDESIGN_ASSIGN_OR_RETURN(arm::ArmModel model, arm::BuildArmModel(real, real_modes));
    RDESIGN_ASSIGN_OR_RETURN(arm::ArmModel reference, arm::BuildArmModel(nominal, modes + 1));
    if (effect == "truncated_mode")
      out.label.truth["mode_frequency_clamped"] = std::sqrt(model.modal.A.back());
    const arm::ArmStateSpace ss = arm::LinearStateSpace(model);
    truth.inputs = {"torque"};
    truth.outputs = {"theta", "tip_deflection"};
    truth.response = [ss](double w) -> Eigen::MatrixXcd {
      const Eigen::MatrixXcd row = arm::FrequencyResponse(ss, {w});
      Eigen::MatrixXcd m(2, 1);
      m(0, 0) = row(0, 0);
      m(1, 0) = row(0, 1);
      return m;
    };
    truth.state_space = FromArm(ss);
    // From a decade below the first mode to past the third (so a truncated mode is in band).
    const double w_top = std::sqrt(reference.modal.A.back());
    options.frequencies_rad_s = MakeFrequencyGrid(std::sqrt(reference.modal.A.front()) / 10.0,
                                                  1.6 * w_top, 32, GridSpacing::kLog);
    amplitude_base = 0.1;
  }
  options.amplitudes = {amplitude_base, 3.0 * amplitude_base};
  const double w_min = options.frequencies_rad_s.front();
  const double w_max = options.frequencies_rad_s.back();

  rig::HiddenEffect hidden;
  hidden.name = effect;
  if (effect == "truncated_mode" || effect == "payload_mismatch") hidden.name = "none";
  auto set = [&](const std::string& key, double value) {
    hidden.parameters[key] = value;
    out.label.truth[key] = value;
  };
  if (effect == "delay") {
    set("delay_s", size(0.3, 1.2) / w_max);
  } else if (effect == "actuator_lag") {
    set("time_constant_s", size(1.0, 5.0) / w_max);
  } else if (effect == "resonance") {
    set("natural_frequency", random.LogUniform(3.0 * w_min, w_max / 3.0));
    set("damping_ratio", hard ? random.Uniform(0.1, 0.3) : random.Uniform(0.02, 0.1));
    set("output", static_cast<double>(static_cast<int>(random.Uniform() * truth.outputs.size())));
    if (random.Uniform() < 0.5) {
      set("antiresonance_frequency",
          hidden.parameters["natural_frequency"] * random.Uniform(0.6, 0.85));
      set("antiresonance_damping_ratio", random.Uniform(0.02, 0.1));
    }
  } else if (effect == "gain_error") {
    const double off = size(0.15, 0.4);
    set("gain", random.Uniform() < 0.5 ? 1.0 - off : 1.0 + off);
  } else if (effect == "cross_coupling") {
    auto draw = [&] { return (random.Uniform() < 0.5 ? -1.0 : 1.0) * size(0.1, 0.3); };
    set("coupling", draw());
    set("coupling_21", draw());
  } else if (effect == "coulomb_friction") {
    set("friction", size(0.15, 0.4) * amplitude_base);
  } else if (effect == "backlash") {
    set("half_width", size(0.15, 0.4) * amplitude_base);
  }
  RDESIGN_ASSIGN_OR_RETURN(FrequencyResponseData data, rig::RunExperiments(truth, hidden, options));
  request["measured"] = io::WriteFrd(data);
  out.request = request;
  return out;
}

StatusOr<GeneratedCase> GenerateSuiteCase(int index, uint64_t seed, bool hard) {
  const Plant plant = static_cast<Plant>(index % 3);
  const auto effects = SuiteEffects(plant);
  const std::string effect = effects[(index / 3) % effects.size()];
  char id[32];
  std::snprintf(id, sizeof(id), "case%03d", index);
  return GenerateCase(plant, effect, seed * 1000003ull + static_cast<uint64_t>(index), id, hard);
}

}  // namespace rdesign::blind
