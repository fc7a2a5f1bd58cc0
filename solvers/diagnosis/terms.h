// Internal: the effect library as terms. A term is one effect, in one variant, at one location
// of the plant (an input, an output, every channel, between channels, the plant itself). Its
// parameters are free internal coordinates (logarithms of positive quantities, logistic maps
// for bounded ones), so no fit needs bounds. Terms are immutable: concurrent fits share them.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "diagnosis/describing_functions.h"
#include "diagnosis/small_matrix.h"
#include "rdesign/diagnosis/diagnosis.h"
#include "rdesign/diagnosis/nominal.h"

namespace rdesign::diagnosis::internal {

enum class Side {
  kInput,           // one input (a drive)
  kOutput,          // one output (a sensor)
  kEveryChannel,    // one scalar factor on the whole plant
  kBetweenInputs,   // P (I + C)
  kBetweenOutputs,  // (I + C) P
  kChannel,         // one entry of the plant, index = output * inputs + input
  kPlant,           // a re-parametrised nominal (arm payload, next mode)
};

struct Location {
  Side side = Side::kEveryChannel;
  int index = -1;  // the input or output of kInput / kOutput, the entry of kChannel
  bool operator==(const Location& other) const {
    return side == other.side && index == other.index;
  }
};

// What the terms contribute at one frequency; the model composes it as
//   M = (I + C_out) [channel_factor .* (diag(output_factor) P_nl diag(input_factor))] (I + C_in)
// where P_nl is the (possibly re-parametrised) plant with play and friction at its inputs, then
// its drives split by gears or shafts (describing_functions.h), driven at the excitation amplitude times
// |input_factor|. A part no term writes stays empty (identity, ones, linear): it is made on a
// term's first write, so composing a model costs only what its terms use.
struct AmplitudeDependence {
  explicit AmplitudeDependence(int inputs);
  FrictionLaws friction;        // per input (zero: none)
  SmallReals play;              // play between drive and plant, half-width per input
  bool active() const;
};

class Composition {
 public:
  Composition(int outputs, int inputs);
  int outputs() const { return outputs_; }
  int inputs() const { return inputs_; }
  SmallVector input_factor;
  SmallVector output_factor;
  SmallMatrix& InputMix();       // I + C_in
  SmallMatrix& OutputMix();      // I + C_out
  SmallMatrix& ChannelFactor();  // per entry
  AmplitudeDependence& Nonlinear();
  DriveSplits& Splits();
  const std::optional<SmallMatrix>& input_mix() const { return input_mix_; }
  const std::optional<DriveSplits>& splits() const { return splits_; }
  const std::optional<SmallMatrix>& output_mix() const { return output_mix_; }
  const std::optional<SmallMatrix>& channel_factor() const { return channel_factor_; }
  // The amplitude-dependent part, when a term wrote a non-zero one.
  const AmplitudeDependence* nonlinear() const;

 private:
  int outputs_;
  int inputs_;
  std::optional<SmallMatrix> input_mix_;
  std::optional<SmallMatrix> output_mix_;
  std::optional<SmallMatrix> channel_factor_;
  std::optional<AmplitudeDependence> nonlinear_;
  std::optional<DriveSplits> splits_;
};

// The training data a term's starts are derived from.
struct StartContext {
  double omega_min = 1.0;
  double omega_max = 10.0;
  // Frequencies where the training data depart most from the current model (peaks and dips of
  // the log-magnitude ratio, largest first).
  std::vector<double> feature_frequencies;
  double min_amplitude = 1.0;  // smallest stated excitation amplitude
  // Typical size of the drives' own outputs at the smallest amplitude, and of their rates
  // (medians over the training frequencies): scales for play and Stribeck velocity.
  double output_scale = 1.0;
  double velocity_scale = 1.0;
};

// A varied plant for given parameters (kPlant terms): its response at omega.
using PlantResponse = std::function<Eigen::MatrixXcd(double omega_rad_s)>;

class Term {
 public:
  virtual ~Term() = default;
  Effect effect() const { return effect_; }
  const std::string& variant() const { return variant_; }
  const Location& location() const { return location_; }
  const std::string& where() const { return where_; }
  int num_parameters() const { return num_parameters_; }

  // Writes the term's action at omega into the composition (kPlant terms write nothing).
  virtual void Apply(const double* p, double omega, Composition* composition) const = 0;
  // kPlant terms: the varied plant for these parameters, built once per parameter vector;
  // others: an empty function.
  virtual PlantResponse PreparePlant(const double* p) const { return {}; }
  virtual std::vector<std::vector<double>> Starts(const StartContext& context) const = 0;
  // Physical names, units and values, and d(value)/d(internal) for the standard errors.
  virtual void Describe(const double* p, std::vector<FittedParameter>* out,
                        std::vector<double>* slope) const = 0;
  // The same term at another input with the same response for every input and amplitude (a
  // split drive's twin, CoupledTwin): that input and the values Describe would give there.
  struct Twin {
    int input = -1;
    std::vector<double> values;
  };
  virtual std::optional<Twin> TwinOf(const double* p, const DrivesAtRest& rest) const {
    return std::nullopt;
  }

 protected:
  Term(Effect effect, std::string variant, Location location, std::string where,
       int num_parameters)
      : effect_(effect),
        variant_(std::move(variant)),
        location_(location),
        where_(std::move(where)),
        num_parameters_(num_parameters) {}

 private:
  Effect effect_;
  std::string variant_;
  Location location_;
  std::string where_;
  int num_parameters_;
};

using TermPtr = std::shared_ptr<const Term>;

// What the library may try on this nominal and data.
struct LibraryScope {
  std::vector<Effect> effects;  // empty: every effect
  int amplitude_groups = 1;
  double min_amplitude = 0.0;     // smallest stated amplitude (0: none stated)
  double largest_motion = 0.0;    // largest measured output amplitude of a drive (0: unknown)
  double omega_min = 1.0;         // the measured band
  double omega_max = 10.0;
  // Closed-loop data: the amplitude at a drive is set by the loop, not by the stated
  // excitation, so the amplitude-dependent effects are not tried.
  bool closed_loop = false;
};

// Every term of the library at every location that means something for this plant (linear
// scalar factors on every input equal those on every output, so each is tried once), and, for
// each effect that cannot apply, the reason.
struct Library {
  std::vector<TermPtr> terms;
  std::vector<std::pair<Effect, std::string>> skipped;
};
Library MakeLibrary(const NominalModel& nominal, const LibraryScope& scope);

// Two terms that may not stand in one model together (the same effect twice at overlapping
// locations, two plant re-parametrisations, two nonlinearities at one input).
bool Conflicts(const Term& a, const Term& b);

}  // namespace rdesign::diagnosis::internal
