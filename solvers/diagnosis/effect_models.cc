#include "diagnosis/effect_models.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <string>
#include <utility>

namespace rdesign::diagnosis::internal {
namespace {

using cd = std::complex<double>;

double Logistic(double x) { return 1.0 / (1.0 + std::exp(-x)); }
double Logit(double y) { return std::log(y / (1.0 - y)); }

std::vector<double> LogGrid(double lo, double hi, int count) {
  std::vector<double> out;
  if (count == 1 || hi <= lo) {
    out.push_back(std::sqrt(lo * hi));
    return out;
  }
  for (int k = 0; k < count; ++k) {
    out.push_back(lo * std::pow(hi / lo, static_cast<double>(k) / (count - 1)));
  }
  return out;
}

// A model of one positive parameter, fitted as its logarithm so that it stays positive: the
// starts are given as values, the description is the value and d(value)/d(log value) = value.
class LogScaleModel : public EffectModel {
 public:
  std::vector<std::vector<double>> Starts(const FitContext& c) const final {
    std::vector<std::vector<double>> starts;
    for (double value : StartValues(c)) starts.push_back({std::log(value)});
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const final {
    out->push_back({parameter_name_, parameter_unit_, Value(p), 0.0});
    slope->push_back(Value(p));
  }

 protected:
  LogScaleModel(std::string parameter_name, std::string parameter_unit)
      : parameter_name_(std::move(parameter_name)), parameter_unit_(std::move(parameter_unit)) {
    num_parameters_ = 1;
  }
  static double Value(const double* p) { return std::exp(p[0]); }
  virtual std::vector<double> StartValues(const FitContext& c) const = 0;

 private:
  std::string parameter_name_;
  std::string parameter_unit_;
};

class DelayModel : public LogScaleModel {
 public:
  DelayModel() : LogScaleModel("delay", "s") {
    effect_ = Effect::kDelay;
    variant_ = "transport_delay";
    where_ = "every channel";
  }
  Eigen::MatrixXcd Evaluate(const double* p, double omega, const Eigen::MatrixXcd& nominal,
                            double) const override {
    return nominal * std::exp(cd(0.0, -omega * Value(p)));
  }

 protected:
  std::vector<double> StartValues(const FitContext& c) const override {
    // Phase lags of 0.1, 0.5 and 1.5 rad at the highest measured frequency.
    return {0.1 / c.omega_max, 0.5 / c.omega_max, 1.5 / c.omega_max};
  }
};

class LagModel : public LogScaleModel {
 public:
  LagModel() : LogScaleModel("time_constant", "s") {
    effect_ = Effect::kActuatorLag;
    variant_ = "first_order_lag";
    where_ = "every input";
  }
  Eigen::MatrixXcd Evaluate(const double* p, double omega, const Eigen::MatrixXcd& nominal,
                            double) const override {
    return nominal / cd(1.0, omega * Value(p));
  }

 protected:
  std::vector<double> StartValues(const FitContext& c) const override {
    std::vector<double> starts;
    for (double w : LogGrid(c.omega_min, c.omega_max, 4)) starts.push_back(1.0 / w);
    return starts;
  }
};

// A lightly damped mode: damping ratios are bounded to (0, 0.5) and the frequencies to the
// measured band widened by a factor 2 (a mode outside the band is not identifiable as a mode),
// through logistic maps.
class ResonanceModel : public EffectModel {
 public:
  ResonanceModel(bool with_zero, int output, const std::string& output_name)
      : with_zero_(with_zero) {
    effect_ = Effect::kResonance;
    variant_ = with_zero ? "mode_with_antiresonance" : "mode";
    where_ = "output " + output_name;
    num_parameters_ = with_zero ? 4 : 2;
    target_output_ = output;
  }
  void SetBand(double lo, double hi) {
    log_lo_ = std::log(lo / 2.0);
    log_hi_ = std::log(hi * 2.0);
  }
  Eigen::MatrixXcd Evaluate(const double* p, double omega, const Eigen::MatrixXcd& nominal,
                            double) const override {
    const cd s(0.0, omega);
    const double wn = Frequency(p[0]);
    const double zn = Damping(p[1]);
    cd factor = wn * wn / (s * s + 2.0 * zn * wn * s + wn * wn);
    if (with_zero_) {
      const double wz = Frequency(p[2]);
      const double zz = Damping(p[3]);
      factor *= (s * s + 2.0 * zz * wz * s + wz * wz) / (wz * wz);
    }
    Eigen::MatrixXcd out = nominal;
    out.row(target_output_) *= factor;
    return out;
  }
  std::vector<std::vector<double>> Starts(const FitContext& c) const override {
    std::vector<double> centres = c.band_centres;
    for (double w :
         LogGrid(std::max(c.band_lo, c.omega_min), std::min(c.band_hi, c.omega_max), 3)) {
      centres.push_back(w);
    }
    std::vector<std::vector<double>> starts;
    for (double w : centres) {
      if (!with_zero_) {
        starts.push_back({FrequencyInverse(w), DampingInverse(0.05)});
      } else {
        for (double ratio : {0.75, 1.33}) {
          starts.push_back({FrequencyInverse(w), DampingInverse(0.05), FrequencyInverse(w * ratio),
                            DampingInverse(0.05)});
        }
      }
    }
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    const char* names[] = {"natural_frequency", "damping_ratio", "antiresonance_frequency",
                           "antiresonance_damping_ratio"};
    for (int k = 0; k < num_parameters_; ++k) {
      const bool frequency = k % 2 == 0;
      const double value = frequency ? Frequency(p[k]) : Damping(p[k]);
      const double y = Logistic(p[k]);
      const double d =
          frequency ? value * (log_hi_ - log_lo_) * y * (1.0 - y) : 0.5 * y * (1.0 - y);
      out->push_back({names[k], frequency ? "rad/s" : "", value, 0.0});
      slope->push_back(d);
    }
  }

 private:
  double Frequency(double p) const { return std::exp(log_lo_ + (log_hi_ - log_lo_) * Logistic(p)); }
  double FrequencyInverse(double w) const {
    const double y = std::clamp((std::log(w) - log_lo_) / (log_hi_ - log_lo_), 1e-6, 1.0 - 1e-6);
    return Logit(y);
  }
  static double Damping(double p) { return 0.5 * Logistic(p); }
  static double DampingInverse(double z) { return Logit(z / 0.5); }

  bool with_zero_;
  double log_lo_ = std::log(0.5);
  double log_hi_ = std::log(2000.0);
};

class GainModel : public EffectModel {
 public:
  explicit GainModel(const std::vector<std::string>& outputs) : outputs_(outputs) {
    effect_ = Effect::kGainError;
    variant_ = outputs.size() == 1 ? "static_gain" : "static_gain_per_output";
    where_ = "every output";
    num_parameters_ = static_cast<int>(outputs.size());
  }
  Eigen::MatrixXcd Evaluate(const double* p, double, const Eigen::MatrixXcd& nominal,
                            double) const override {
    Eigen::MatrixXcd out = nominal;
    for (int r = 0; r < out.rows(); ++r) out.row(r) *= std::exp(p[r]);
    return out;
  }
  std::vector<std::vector<double>> Starts(const FitContext&) const override {
    return {std::vector<double>(num_parameters_, 0.0)};
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    for (int r = 0; r < num_parameters_; ++r) {
      out->push_back({"gain_factor[" + outputs_[r] + "]", "", std::exp(p[r]), 0.0});
      slope->push_back(std::exp(p[r]));
    }
  }

 private:
  std::vector<std::string> outputs_;
};

class CouplingModel : public EffectModel {
 public:
  explicit CouplingModel(const std::vector<std::string>& outputs) : outputs_(outputs) {
    effect_ = Effect::kCrossCoupling;
    variant_ = "output_coupling";
    where_ = "between outputs";
    const int n = static_cast<int>(outputs.size());
    num_parameters_ = n * (n - 1);
  }
  Eigen::MatrixXcd Evaluate(const double* p, double, const Eigen::MatrixXcd& nominal,
                            double) const override {
    const int n = static_cast<int>(nominal.rows());
    Eigen::MatrixXcd mix = Eigen::MatrixXcd::Identity(n, n);
    int k = 0;
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c) {
        if (r != c) mix(r, c) = p[k++];
      }
    }
    return mix * nominal;
  }
  std::vector<std::vector<double>> Starts(const FitContext&) const override {
    return {std::vector<double>(num_parameters_, 0.0)};
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    const int n = static_cast<int>(outputs_.size());
    int k = 0;
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c) {
        if (r == c) continue;
        out->push_back({"coupling[" + outputs_[r] + "<-" + outputs_[c] + "]", "", p[k], 0.0});
        slope->push_back(1.0);
        ++k;
      }
    }
  }

 private:
  std::vector<std::string> outputs_;
};

class FrictionModel : public LogScaleModel {
 public:
  explicit FrictionModel(double reference) : LogScaleModel("friction_level", "input units") {
    effect_ = Effect::kCoulombFriction;
    variant_ = "describing_function";
    where_ = "every input";
    reference_amplitude_ = reference;
  }
  Eigen::MatrixXcd Evaluate(const double* p, double, const Eigen::MatrixXcd& nominal,
                            double amplitude) const override {
    if (!std::isfinite(amplitude)) return nominal;
    Eigen::MatrixXcd out(nominal.rows(), nominal.cols());
    for (int c = 0; c < nominal.cols(); ++c) {
      out.col(c) = FrictionColumnResponse(nominal, c, amplitude, Value(p));
    }
    return out;
  }

 protected:
  std::vector<double> StartValues(const FitContext& c) const override {
    return {0.05 * c.min_amplitude, 0.2 * c.min_amplitude, 0.5 * c.min_amplitude};
  }
};

class BacklashModel : public EffectModel {
 public:
  explicit BacklashModel(double reference) {
    effect_ = Effect::kBacklash;
    variant_ = "describing_function";
    where_ = "every input";
    num_parameters_ = 1;
    reference_amplitude_ = reference;
  }
  Eigen::MatrixXcd Evaluate(const double* p, double, const Eigen::MatrixXcd& nominal,
                            double amplitude) const override {
    if (!std::isfinite(amplitude)) return nominal;
    return nominal * BacklashDescribingFunction(amplitude, HalfWidth(p));
  }
  std::vector<std::vector<double>> Starts(const FitContext&) const override {
    std::vector<std::vector<double>> starts;
    for (double f : {0.05, 0.2, 0.5}) starts.push_back({Logit(f)});
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    const double y = Logistic(p[0]);
    out->push_back({"half_width", "input units", reference_amplitude_ * y, 0.0});
    slope->push_back(reference_amplitude_ * y * (1.0 - y));
  }

 private:
  double HalfWidth(const double* p) const { return reference_amplitude_ * Logistic(p[0]); }
};

class VariationModel : public EffectModel {
 public:
  explicit VariationModel(const NominalVariation& variation) : variation_(variation) {
    effect_ = variation.effect;
    variant_ = "physical";
    where_ = variation.where;
    num_parameters_ = static_cast<int>(variation.parameter_names.size());
  }
  Eigen::MatrixXcd Evaluate(const double* p, double omega, const Eigen::MatrixXcd&,
                            double) const override {
    return variation_.response(omega, p);
  }
  std::vector<std::vector<double>> Starts(const FitContext&) const override {
    return variation_.starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    std::vector<double> values;
    std::vector<double> slopes;
    variation_.physical(p, &values, &slopes);
    for (int k = 0; k < num_parameters_; ++k) {
      out->push_back(
          {variation_.parameter_names[k], variation_.parameter_units[k], values[k], 0.0});
      slope->push_back(slopes[k]);
    }
  }

 private:
  NominalVariation variation_;
};

const NominalVariation* FindVariation(const NominalModel& nominal, Effect effect) {
  for (const auto& v : nominal.variations) {
    if (v.effect == effect) return &v;
  }
  return nullptr;
}

}  // namespace

std::unique_ptr<EffectModel> MakeEffectModelVariant(Effect effect, const std::string& variant,
                                                    const NominalModel& nominal, int target_output,
                                                    double reference_amplitude, double band_lo,
                                                    double band_hi) {
  switch (effect) {
    case Effect::kDelay:
      return std::make_unique<DelayModel>();
    case Effect::kActuatorLag:
      return std::make_unique<LagModel>();
    case Effect::kResonance: {
      auto model = std::make_unique<ResonanceModel>(variant == "mode_with_antiresonance",
                                                    std::max(target_output, 0),
                                                    nominal.outputs[std::max(target_output, 0)]);
      model->SetBand(band_lo, band_hi);
      return model;
    }
    case Effect::kGainError:
      return std::make_unique<GainModel>(nominal.outputs);
    case Effect::kCrossCoupling:
      return std::make_unique<CouplingModel>(nominal.outputs);
    case Effect::kCoulombFriction:
      return std::make_unique<FrictionModel>(reference_amplitude);
    case Effect::kBacklash:
      return std::make_unique<BacklashModel>(reference_amplitude);
    case Effect::kTruncatedMode:
    case Effect::kPayloadMismatch: {
      const NominalVariation* v = FindVariation(nominal, effect);
      if (v == nullptr) return nullptr;
      return std::make_unique<VariationModel>(*v);
    }
  }
  return nullptr;
}

std::vector<std::unique_ptr<EffectModel>> MakeEffectModels(
    Effect effect, const NominalModel& nominal, int target_output, double reference_amplitude,
    int amplitude_groups, double band_lo, double band_hi, std::string* skipped_reason) {
  std::vector<std::unique_ptr<EffectModel>> models;
  switch (effect) {
    case Effect::kResonance:
      models.push_back(
          MakeEffectModelVariant(effect, "mode", nominal, target_output, 0.0, band_lo, band_hi));
      models.push_back(MakeEffectModelVariant(effect, "mode_with_antiresonance", nominal,
                                              target_output, 0.0, band_lo, band_hi));
      return models;
    case Effect::kCrossCoupling:
      if (nominal.num_outputs() < 2) {
        *skipped_reason = "needs at least two outputs";
        return models;
      }
      break;
    case Effect::kCoulombFriction:
    case Effect::kBacklash:
      if (amplitude_groups < 2 || !(reference_amplitude > 0.0)) {
        *skipped_reason = "needs experiments at two or more stated excitation amplitudes";
        return models;
      }
      if (effect == Effect::kCoulombFriction && nominal.num_inputs() > nominal.num_outputs()) {
        *skipped_reason = "needs inputs <= outputs (friction at input c acts on output c)";
        return models;
      }
      break;
    case Effect::kTruncatedMode:
    case Effect::kPayloadMismatch:
      if (FindVariation(nominal, effect) == nullptr) {
        *skipped_reason = "only for a flexible_arm nominal";
        return models;
      }
      break;
    default:
      break;
  }
  models.push_back(MakeEffectModelVariant(effect, "", nominal, target_output, reference_amplitude,
                                          band_lo, band_hi));
  return models;
}

}  // namespace rdesign::diagnosis::internal
