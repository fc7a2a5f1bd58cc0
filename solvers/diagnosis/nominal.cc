#include "rdesign/diagnosis/nominal.h"

#include "diagnosis/small_matrix.h"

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
  internal::SmallReals small_levels(levels.size());
  for (size_t c = 0; c < levels.size(); ++c) small_levels(c) = levels[c];
  return internal::FrictionColumn(plant, column, amplitude, small_levels);
}

Eigen::VectorXcd FrictionColumnResponse(const Eigen::MatrixXcd& plant, int column,
                                        double amplitude, double friction) {
  return FrictionColumnResponse(plant, column, amplitude,
                                std::vector<double>(plant.cols(), friction));
}

namespace internal {

SmallVector FrictionColumn(const SmallMatrix& plant, int column, double amplitude,
                           const SmallReals& levels) {
  const int n_out = static_cast<int>(plant.rows());
  const int n_in = static_cast<int>(plant.cols());
  bool any = false;
  for (int c = 0; c < n_in && c < n_out; ++c) any = any || levels(c) > 0.0;
  if (!any || !(amplitude > 0.0)) return plant.col(column);
  // The friction force at input c is F_c sign(v_c), v_c the velocity of output c; its describing
  // function on the velocity amplitude V_c = omega Y_c is 4 F_c / (pi V_c), so
  // f_c = j (4 F_c / (pi Y_c)) y_c and y = P (u - f).
  if (n_in == 1) {
    // |Y + j kappa P_0| = a |P_0| solved for Y > 0; sticking (no real root) gives no motion.
    const double kappa = 4.0 * levels(0) / kPi;
    const cd p = plant(0, 0);
    const double disc = amplitude * amplitude * std::norm(p) - kappa * kappa * p.real() * p.real();
    const double y = disc > 0.0 ? kappa * p.imag() + std::sqrt(disc) : 0.0;
    if (y <= 0.0) return SmallVector::Zero(n_out);
    const cd y0 = amplitude * p / (1.0 + cd(0.0, kappa) * p / y);
    const cd force = cd(0.0, kappa / y) * y0;
    return plant.col(0) * ((amplitude - force) / amplitude);
  }
  // Several inputs: a relaxed fixed point on the amplitudes of the outputs at the frictions.
  // Near sticking it converges slowly; 80 steps bound the cost and are deterministic, so the
  // fits' numeric derivatives stay consistent.
  const SmallVector linear = plant.col(column) * amplitude;
  SmallReals amplitudes(n_in);
  for (int c = 0; c < n_in; ++c) amplitudes(c) = Magnitude(linear(c));
  double peak = 0.0;
  for (int r = 0; r < n_out; ++r) peak = std::max(peak, Magnitude(linear(r)));
  const double floor = 1e-9 * std::max(peak, 1e-300);
  SmallVector y = linear;
  for (int iteration = 0; iteration < 80; ++iteration) {
    SmallMatrix system = SmallMatrix::Identity(n_out, n_out);
    for (int c = 0; c < n_in; ++c) {
      if (!(levels(c) > 0.0)) continue;
      const double kappa = 4.0 * levels(c) / kPi;
      system.col(c) += plant.col(c) * cd(0.0, kappa / std::max(amplitudes(c), floor));
    }
    y = system.partialPivLu().solve(linear);
    double change = 0.0;
    double size = 0.0;
    for (int c = 0; c < n_in; ++c) {
      const double next = Magnitude(y(c));
      change += (next - amplitudes(c)) * (next - amplitudes(c));
      size += amplitudes(c) * amplitudes(c);
      amplitudes(c) = 0.2 * amplitudes(c) + 0.8 * next;
    }
    if (change <= 1e-20 * std::max(size, floor * floor)) break;
  }
  return y / amplitude;
}

}  // namespace internal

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
