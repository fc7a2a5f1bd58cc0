#include "rdesign/diagnosis/nominal.h"

#include "diagnosis/describing_functions.h"

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <memory>

namespace rdesign::diagnosis {
namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

std::string_view EffectName(Effect effect) {
  switch (effect) {
    case Effect::kDelay:
      return "delay";
    case Effect::kActuatorLag:
      return "actuator_lag";
    case Effect::kResonance:
      return "resonance";
    case Effect::kGainError:
      return "gain_error";
    case Effect::kCrossCoupling:
      return "cross_coupling";
    case Effect::kCoulombFriction:
      return "coulomb_friction";
    case Effect::kBacklash:
      return "backlash";
    case Effect::kTruncatedMode:
      return "truncated_mode";
    case Effect::kPayloadMismatch:
      return "payload_mismatch";
  }
  return "unknown";
}

const std::vector<Effect>& AllEffects() {
  static const std::vector<Effect> all = {
      Effect::kDelay,     Effect::kActuatorLag,   Effect::kResonance,
      Effect::kGainError, Effect::kCrossCoupling, Effect::kCoulombFriction,
      Effect::kBacklash,  Effect::kTruncatedMode, Effect::kPayloadMismatch};
  return all;
}

std::optional<Effect> EffectFromName(std::string_view name) {
  for (Effect e : AllEffects()) {
    if (EffectName(e) == name) return e;
  }
  return std::nullopt;
}

bool IsAmplitudeDependent(Effect effect) {
  return effect == Effect::kCoulombFriction || effect == Effect::kBacklash;
}

NominalModel MakeTransferFunctionNominal(TransferMatrix matrix, std::vector<std::string> outputs,
                                         std::vector<std::string> inputs,
                                         double relative_uncertainty) {
  NominalModel model;
  model.type = "transfer_function";
  model.outputs = std::move(outputs);
  model.inputs = std::move(inputs);
  auto shared = std::make_shared<const TransferMatrix>(std::move(matrix));
  model.response = [shared](double omega) { return shared->AtFrequency(omega); };
  if (relative_uncertainty > 0.0) {
    model.allowance = [shared, relative_uncertainty](double omega) {
      return Eigen::MatrixXd(shared->AtFrequency(omega).cwiseAbs() * relative_uncertainty);
    };
    model.notes.push_back("model set: |P - N| <= " + std::to_string(relative_uncertainty) +
                          " |N| per channel (relative uncertainty)");
  }
  return model;
}

StatusOr<NominalModel> SelectChannels(const NominalModel& nominal,
                                      const std::vector<std::string>& outputs,
                                      const std::vector<std::string>& inputs) {
  auto find = [](const std::vector<std::string>& names, const std::string& name) {
    for (size_t k = 0; k < names.size(); ++k) {
      if (names[k] == name) return static_cast<int>(k);
    }
    return -1;
  };
  std::vector<int> rows;
  std::vector<int> cols;
  for (size_t k = 0; k < outputs.size(); ++k) {
    const int r = find(nominal.outputs, outputs[k]);
    if (r < 0) {
      std::string have;
      for (const auto& n : nominal.outputs) have += (have.empty() ? "" : ", ") + n;
      return InvalidArgument(
          "outputs[" + std::to_string(k) + "]",
          "the nominal has no output \"" + outputs[k] + "\" (it has " + have + ")");
    }
    rows.push_back(r);
  }
  for (size_t k = 0; k < inputs.size(); ++k) {
    const int c = find(nominal.inputs, inputs[k]);
    if (c < 0) {
      std::string have;
      for (const auto& n : nominal.inputs) have += (have.empty() ? "" : ", ") + n;
      return InvalidArgument(
          "inputs[" + std::to_string(k) + "]",
          "the nominal has no input \"" + inputs[k] + "\" (it has " + have + ")");
    }
    cols.push_back(c);
  }
  bool identity = rows.size() == nominal.outputs.size() && cols.size() == nominal.inputs.size();
  for (size_t k = 0; identity && k < rows.size(); ++k) identity = rows[k] == static_cast<int>(k);
  for (size_t k = 0; identity && k < cols.size(); ++k) identity = cols[k] == static_cast<int>(k);
  if (identity) return nominal;

  auto pick = [rows, cols](const auto& m) {
    using Matrix = std::decay_t<decltype(m)>;
    Matrix out(rows.size(), cols.size());
    for (size_t r = 0; r < rows.size(); ++r) {
      for (size_t c = 0; c < cols.size(); ++c) out(r, c) = m(rows[r], cols[c]);
    }
    return out;
  };
  NominalModel selected = nominal;
  selected.outputs = outputs;
  selected.inputs = inputs;
  if (!nominal.velocity_outputs.empty()) {
    selected.velocity_outputs.clear();
    for (int r : rows) selected.velocity_outputs.push_back(nominal.VelocityOutput(r));
  }
  auto response = nominal.response;
  selected.response = [response, pick](double omega) -> Eigen::MatrixXcd {
    return pick(response(omega));
  };
  if (nominal.allowance) {
    auto allowance = nominal.allowance;
    selected.allowance = [allowance, pick](double omega) -> Eigen::MatrixXd {
      return pick(allowance(omega));
    };
  }
  for (auto& variation : selected.variations) {
    auto prepare = variation.prepare;
    variation.prepare = [prepare, pick](const double* p) {
      std::function<Eigen::MatrixXcd(double)> varied = prepare(p);
      if (!varied) return varied;
      return std::function<Eigen::MatrixXcd(double)>(
          [varied, pick](double omega) -> Eigen::MatrixXcd { return pick(varied(omega)); });
    };
  }
  return selected;
}

Eigen::VectorXcd FrictionColumnResponse(const Eigen::MatrixXcd& plant, int column,
                                        double amplitude, const std::vector<double>& levels) {
  internal::FrictionLaws laws = internal::FrictionLaws::Zero(plant.cols(), 3);
  for (size_t c = 0; c < levels.size(); ++c) laws(c, 0) = levels[c];
  laws.col(2).setOnes();
  return internal::FrictionColumn(plant, column, amplitude, 1.0, laws);
}

Eigen::VectorXcd FrictionColumnResponse(const Eigen::MatrixXcd& plant, int column,
                                        double amplitude, double friction) {
  return FrictionColumnResponse(plant, column, amplitude,
                                std::vector<double>(plant.cols(), friction));
}


std::complex<double> BacklashDescribingFunction(double amplitude, double half_width) {
  if (half_width <= 0.0) return 1.0;
  if (amplitude <= half_width) return 0.0;
  const double r = half_width / amplitude;  // in (0, 1)
  const double x = 1.0 - 2.0 * r;
  const double re = (kPi / 2.0 + std::asin(x) + 2.0 * x * std::sqrt(r * (1.0 - r))) / kPi;
  const double im = -(4.0 * r / kPi) * (1.0 - r);
  return {re, im};
}

}  // namespace rdesign::diagnosis
