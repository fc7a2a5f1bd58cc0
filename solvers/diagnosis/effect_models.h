// Internal: the parametrised augmentations of the nominal that the fit adjusts. Parameters are
// in free internal coordinates (logarithms of positive quantities, a logistic map for bounded
// ones), so the fit needs no bounds.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "rdesign/diagnosis/diagnosis.h"
#include "rdesign/diagnosis/nominal.h"

namespace rdesign::diagnosis::internal {

// What the starts of a fit are derived from.
struct FitContext {
  double omega_min = 1.0;
  double omega_max = 10.0;
  // Centres of the gap bands (all channels); empty when there are none.
  std::vector<double> band_centres;
  double band_lo = 1.0;  // union of the bands
  double band_hi = 10.0;
  double min_amplitude = 1.0;  // smallest stated excitation amplitude
};

class EffectModel {
 public:
  virtual ~EffectModel() = default;
  Effect effect() const { return effect_; }
  const std::string& variant() const { return variant_; }
  const std::string& where() const { return where_; }
  int num_parameters() const { return num_parameters_; }
  int target_output() const { return target_output_; }
  double reference_amplitude() const { return reference_amplitude_; }

  // The augmented response at omega given the nominal there and the group's amplitude (NaN
  // when not stated).
  virtual Eigen::MatrixXcd Evaluate(const double* p, double omega, const Eigen::MatrixXcd& nominal,
                                    double amplitude) const = 0;
  virtual std::vector<std::vector<double>> Starts(const FitContext& context) const = 0;
  // Physical names, units, values and d(value)/d(internal).
  virtual void Describe(const double* p, std::vector<FittedParameter>* out,
                        std::vector<double>* slope) const = 0;

 protected:
  Effect effect_ = Effect::kDelay;
  std::string variant_;
  std::string where_;
  int num_parameters_ = 0;
  int target_output_ = -1;
  double reference_amplitude_ = 0.0;
};

// The models (variants) of `effect` for this nominal and data, or an empty list and the reason
// when the effect does not apply. `target_output` is where a resonance is placed;
// `reference_amplitude` the smallest stated amplitude (backlash is bounded by it).
std::vector<std::unique_ptr<EffectModel>> MakeEffectModels(
    Effect effect, const NominalModel& nominal, int target_output, double reference_amplitude,
    int amplitude_groups, double band_lo, double band_hi, std::string* skipped_reason);

// The model of one fitted variant (for AugmentedResponse).
std::unique_ptr<EffectModel> MakeEffectModelVariant(Effect effect, const std::string& variant,
                                                    const NominalModel& nominal, int target_output,
                                                    double reference_amplitude, double band_lo,
                                                    double band_hi);

}  // namespace rdesign::diagnosis::internal
