#include "rdesign/diagnosis/plant_nominals.h"

#include <cmath>
#include <limits>
#include <memory>

namespace rdesign::diagnosis {

NominalModel MakeStewartNominal(const stewart::DidoPlant& plant,
                                const std::optional<stewart::PerturbationSpec>& uncertainty) {
  NominalModel model;
  model.type = "stewart_dido";
  model.inputs = {"u1", "u2"};
  model.outputs = {"theta1", "theta2"};
  model.response = [plant](double w) -> Eigen::MatrixXcd {
    return stewart::AngleResponse(plant, w);
  };
  if (uncertainty) {
    auto members = std::make_shared<const std::vector<stewart::DidoPlant>>(
        stewart::SamplePerturbedPlants(plant, *uncertainty));
    model.allowance = [plant, members](double w) -> Eigen::MatrixXd {
      const Eigen::Matrix2cd n = stewart::AngleResponse(plant, w);
      Eigen::MatrixXd worst = Eigen::MatrixXd::Zero(2, 2);
      for (const auto& member : *members) {
        worst = worst.cwiseMax((stewart::AngleResponse(member, w) - n).cwiseAbs());
      }
      return worst;
    };
    model.notes.push_back("model set: " + std::to_string(uncertainty->count) +
                          " perturbed plants of the perturbation spec; allowance = largest "
                          "|P_k - N| per channel and frequency");
  }
  return model;
}

namespace {

// Responses of one model at any frequency, with its state space built once.
struct ArmEvaluator {
  arm::ArmStateSpace ss;
  Eigen::MatrixXcd At(double w) const {
    const Eigen::MatrixXcd row = arm::FrequencyResponse(ss, {w});
    Eigen::MatrixXcd out(2, 1);
    out(0, 0) = row(0, 0);
    out(1, 0) = row(0, 1);
    return out;
  }
};

// The variation's `prepare`: the arm built for the parameters, once, then evaluated anywhere.
std::function<std::function<Eigen::MatrixXcd(double)>(const double*)> Preparer(
    std::function<StatusOr<arm::ArmModel>(const double*)> build) {
  return [build](const double* p) -> std::function<Eigen::MatrixXcd(double)> {
    auto model = build(p);
    if (!model.ok()) return {};
    auto evaluator = std::make_shared<const ArmEvaluator>(ArmEvaluator{arm::LinearStateSpace(*model)});
    return [evaluator](double w) { return evaluator->At(w); };
  };
}

}  // namespace

StatusOr<NominalModel> MakeArmNominal(const arm::ArmParameters& arm, int modes,
                                      const std::optional<arm::ArmUncertainty>& uncertainty) {
  RDESIGN_ASSIGN_OR_RETURN(arm::ArmModel base, arm::BuildArmModel(arm, modes));
  RDESIGN_ASSIGN_OR_RETURN(arm::ArmModel extended, arm::BuildArmModel(arm, modes + 1));
  auto nominal_eval = std::make_shared<ArmEvaluator>(ArmEvaluator{arm::LinearStateSpace(base)});
  NominalModel model;
  model.type = "flexible_arm";
  model.inputs = {"torque"};
  model.outputs = {"theta", "tip_deflection"};
  model.response = [nominal_eval](double w) { return nominal_eval->At(w); };
  if (uncertainty) {
    auto members = std::make_shared<std::vector<ArmEvaluator>>();
    const int points = uncertainty->grid_points;
    for (int i = 0; i < points; ++i) {
      for (double ei : {uncertainty->EI_lo, uncertainty->EI_hi}) {
        arm::ArmParameters member = arm;
        member.tip_mass = uncertainty->tip_mass_lo +
                          (uncertainty->tip_mass_hi - uncertainty->tip_mass_lo) * i / (points - 1);
        member.EI = ei;
        RDESIGN_ASSIGN_OR_RETURN(arm::ArmModel m, arm::BuildArmModel(member, modes));
        members->push_back(ArmEvaluator{arm::LinearStateSpace(m)});
      }
    }
    model.allowance = [nominal_eval, members](double w) -> Eigen::MatrixXd {
      const Eigen::MatrixXcd n = nominal_eval->At(w);
      Eigen::MatrixXd worst = Eigen::MatrixXd::Zero(2, 1);
      for (const auto& m : *members) worst = worst.cwiseMax((m.At(w) - n).cwiseAbs());
      return worst;
    };
    model.notes.push_back("model set: payload grid x {EI_lo, EI_hi} (" +
                          std::to_string(members->size()) +
                          " arms); allowance = largest deviation");
  }
  // truncated_mode: mode `modes + 1` added, its clamped stiffness scaled by exp(2 p0), the
  // damping ratio of the assembled arm's last mode exp(p1) (the others keep the stated one).
  // Reported: that mode's frequency and damping ratio in the assembled arm, what a measurement
  // of the rig shows.
  {
    const double omega_clamped = std::sqrt(extended.modal.A.back());
    const double mass_next = extended.modal.M.back();
    const double zeta = arm.damping_ratio;
    auto build = [extended, omega_clamped, mass_next, zeta](const double* p) {
      arm::ArmModel m = extended;
      const int j = m.modes();
      const double f = std::exp(p[0]);
      m.stiffness[j] = mass_next * omega_clamped * omega_clamped * f * f;
      std::vector<double> zetas(j, zeta);
      zetas.back() = std::exp(p[1]);
      arm::SetAssembledModalDamping(zetas, &m);
      return m;
    };
    auto assembled_frequency = [build](const double* p) {
      return arm::ComputeAssembledModes(build(p)).omega.tail(1)(0);
    };
    const double omega_next = assembled_frequency(std::vector<double>{0.0, 0.0}.data());
    NominalVariation v;
    v.prepare = Preparer([build](const double* p) -> StatusOr<arm::ArmModel> { return build(p); });
    v.effect = Effect::kTruncatedMode;
    v.parameter_names = {"natural_frequency", "damping_ratio"};
    v.parameter_units = {"rad/s", ""};
    v.starts = {{0.0, std::log(0.02)},
                {0.0, std::log(0.1)},
                {std::log(0.9), std::log(0.03)},
                {std::log(1.1), std::log(0.03)}};
    v.physical = [assembled_frequency](const double* p, std::vector<double>* value,
                                       std::vector<double>* slope) {
      const double w = assembled_frequency(p);
      const double step = 1e-6;
      const double shifted[2] = {p[0] + step, p[1]};
      value->assign({w, std::exp(p[1])});
      slope->assign({(assembled_frequency(shifted) - w) / step, std::exp(p[1])});
    };
    v.where = "mode " + std::to_string(modes + 1);
    model.variations.push_back(std::move(v));
    model.notes.push_back("truncated_mode: mode " + std::to_string(modes + 1) +
                          " of the arm added (nominal " +
                          std::to_string(static_cast<int>(std::lround(omega_next))) +
                          " rad/s in the assembled arm)");
  }
  // payload_mismatch: tip mass = reference * exp(p0).
  {
    const double reference = std::max(arm.tip_mass, 0.05 * arm.rho_a * arm.length);
    NominalVariation v;
    v.prepare = Preparer([arm, modes, reference](const double* p) -> StatusOr<arm::ArmModel> {
      arm::ArmParameters changed = arm;
      changed.tip_mass = reference * std::exp(p[0]);
      return arm::BuildArmModel(changed, modes);
    });
    v.effect = Effect::kPayloadMismatch;
    v.parameter_names = {"tip_mass"};
    v.parameter_units = {"kg"};
    const double start = std::log(std::max(arm.tip_mass, 1e-9) / reference);
    v.starts = {{start + std::log(0.5)}, {start + std::log(1.5)}, {start + std::log(3.0)}};
    v.physical = [reference](const double* p, std::vector<double>* value,
                             std::vector<double>* slope) {
      value->assign({reference * std::exp(p[0])});
      slope->assign({reference * std::exp(p[0])});
    };
    v.where = "tip mass";
    model.variations.push_back(std::move(v));
  }
  return model;
}

}  // namespace rdesign::diagnosis
