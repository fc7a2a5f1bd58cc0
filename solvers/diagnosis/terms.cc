#include "diagnosis/terms.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace rdesign::diagnosis::internal {
namespace {

double Logistic(double x) { return 1.0 / (1.0 + std::exp(-x)); }
double Logit(double y) {
  y = std::clamp(y, 1e-9, 1.0 - 1e-9);
  return std::log(y / (1.0 - y));
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A logistic map saturated to within 1e-6 of a bound: the value sits at the end of its search
// range, where the fit's curvature says nothing about its spread (the slope is NaN there, so
// its standard error is reported as not determined rather than as zero).
bool AtBound(double y) { return y * (1.0 - y) < 1e-6; }

std::vector<double> LogGrid(double lo, double hi, int count) {
  std::vector<double> out;
  if (count == 1 || hi <= lo) return {std::sqrt(lo * hi)};
  for (int k = 0; k < count; ++k) out.push_back(lo * std::pow(hi / lo, double(k) / (count - 1)));
  return out;
}

// A value in [lo, hi] on a log scale through a logistic map: bounded, free internal coordinate.
struct LogBounded {
  double log_lo = 0.0;
  double log_hi = 1.0;
  LogBounded(double lo, double hi) : log_lo(std::log(lo)), log_hi(std::log(hi)) {}
  double Value(double p) const { return std::exp(log_lo + (log_hi - log_lo) * Logistic(p)); }
  double Internal(double value) const {
    return Logit((std::log(value) - log_lo) / (log_hi - log_lo));
  }
  double Slope(double p) const {
    const double y = Logistic(p);
    return AtBound(y) ? kNaN : Value(p) * (log_hi - log_lo) * y * (1.0 - y);
  }
};

// A value in [lo, hi] on a linear scale through a logistic map.
struct Bounded {
  double lo = 0.0;
  double hi = 1.0;
  double Value(double p) const { return lo + (hi - lo) * Logistic(p); }
  double Internal(double value) const { return Logit((value - lo) / (hi - lo)); }
  double Slope(double p) const {
    const double y = Logistic(p);
    return AtBound(y) ? kNaN : (hi - lo) * y * (1.0 - y);
  }
};

// Multiplies `factor` in where a scalar term sits: on one input or output, or on every
// channel (on the input side for drive effects, on the output side for structural ones).
void MultiplyAt(const Location& at, bool output_side_when_common, cd factor, Composition* c) {
  switch (at.side) {
    case Side::kInput:
      c->input_factor[at.index] *= factor;
      return;
    case Side::kOutput:
      c->output_factor[at.index] *= factor;
      return;
    case Side::kChannel:
      c->ChannelFactor()(at.index / c->inputs(), at.index % c->inputs()) *= factor;
      return;
    case Side::kEveryChannel:
      if (output_side_when_common) {
        for (auto& f : c->output_factor) f *= factor;
      } else {
        for (auto& f : c->input_factor) f *= factor;
      }
      return;
    default:
      return;
  }
}

class DelayTerm : public Term {
 public:
  DelayTerm(Location at, std::string where)
      : Term(Effect::kDelay, "transport_delay", at, std::move(where), 1) {}
  void Apply(const double* p, double omega, Composition* c) const override {
    MultiplyAt(location(), false, std::exp(cd(0.0, -omega * std::exp(p[0]))), c);
  }
  std::vector<std::vector<double>> Starts(const StartContext& c) const override {
    // Phase lags from 0.05 to 3 rad at the highest measured frequency.
    std::vector<std::vector<double>> starts;
    for (double lag : LogGrid(0.05, 3.0, 6)) starts.push_back({std::log(lag / c.omega_max)});
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    out->push_back({"delay", "s", std::exp(p[0]), 0.0});
    slope->push_back(std::exp(p[0]));
  }
};

class FirstOrderLagTerm : public Term {
 public:
  FirstOrderLagTerm(Location at, std::string where)
      : Term(Effect::kActuatorLag, "first_order", at, std::move(where), 1) {}
  void Apply(const double* p, double omega, Composition* c) const override {
    MultiplyAt(location(), false, 1.0 / cd(1.0, omega * std::exp(p[0])), c);
  }
  std::vector<std::vector<double>> Starts(const StartContext& c) const override {
    std::vector<std::vector<double>> starts;
    for (double w : LogGrid(c.omega_min, 3.0 * c.omega_max, 8)) starts.push_back({-std::log(w)});
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    out->push_back({"time_constant", "s", std::exp(p[0]), 0.0});
    slope->push_back(std::exp(p[0]));
  }
};

// A well damped second-order drive: w^2 / (s^2 + 2 z w s + w^2), z in [0.5, 2], its corner w
// inside the measured band (above it, a second order is indistinguishable from a delay: its
// phase is linear in omega there and its magnitude flat). A lightly damped one is a resonance,
// so the two never overlap.
class SecondOrderLagTerm : public Term {
 public:
  SecondOrderLagTerm(Location at, std::string where, double omega_min, double omega_max)
      : Term(Effect::kActuatorLag, "second_order", at, std::move(where), 2),
        frequency_(omega_min / 2.0, omega_max) {}
  void Apply(const double* p, double omega, Composition* c) const override {
    const double w = frequency_.Value(p[0]);
    const double z = damping_.Value(p[1]);
    const cd s(0.0, omega);
    MultiplyAt(location(), false, w * w / (s * s + 2.0 * z * w * s + w * w), c);
  }
  std::vector<std::vector<double>> Starts(const StartContext& c) const override {
    std::vector<std::vector<double>> starts;
    for (double w : LogGrid(c.omega_min, c.omega_max, 8)) {
      for (double zeta : {0.6, 1.0, 1.6}) {
        starts.push_back({frequency_.Internal(w), damping_.Internal(zeta)});
      }
    }
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    out->push_back({"natural_frequency", "rad/s", frequency_.Value(p[0]), 0.0});
    out->push_back({"damping_ratio", "", damping_.Value(p[1]), 0.0});
    slope->push_back(frequency_.Slope(p[0]));
    slope->push_back(damping_.Slope(p[1]));
  }

 private:
  LogBounded frequency_;
  Bounded damping_{0.5, 2.0};
};

// The inputs a drive-side term acts on: one, or every one.
template <typename Action>
void AtInputs(const Location& at, int inputs, const Action& action) {
  if (at.side == Side::kInput) {
    action(at.index);
    return;
  }
  for (int j = 0; j < inputs; ++j) action(j);
}

// Where a mode's starts sit: around each of the residual's first features and on a grid over
// the band.
std::vector<double> ModeStartFrequencies(const StartContext& c) {
  std::vector<double> centres;
  for (size_t k = 0; k < c.feature_frequencies.size() && k < 4; ++k) {
    for (double f : {0.85, 1.0, 1.18}) centres.push_back(c.feature_frequencies[k] * f);
  }
  for (double w : LogGrid(c.omega_min, c.omega_max, 8)) centres.push_back(w);
  return centres;
}

// A lightly damped mode (damping ratios in (0, 0.5)) inside the measured band widened by 2,
// optionally with its anti-resonance; unit gain at DC.
class ResonanceTerm : public Term {
 public:
  ResonanceTerm(bool with_zero, Location at, std::string where, double omega_min, double omega_max)
      : Term(Effect::kResonance, with_zero ? "mode_with_antiresonance" : "mode", at,
             std::move(where), with_zero ? 4 : 2),
        with_zero_(with_zero),
        frequency_(omega_min / 2.0, 2.0 * omega_max) {}
  void Apply(const double* p, double omega, Composition* c) const override {
    const cd s(0.0, omega);
    const double wn = frequency_.Value(p[0]);
    const double zn = damping_.Value(p[1]);
    cd factor = wn * wn / (s * s + 2.0 * zn * wn * s + wn * wn);
    if (with_zero_) {
      const double wz = frequency_.Value(p[2]);
      const double zz = damping_.Value(p[3]);
      factor *= (s * s + 2.0 * zz * wz * s + wz * wz) / (wz * wz);
    }
    MultiplyAt(location(), true, factor, c);
  }
  // Starts are cheap to score (the fit tries only the best few), so they are many: around
  // each feature of the residual and on a grid over the band, sharp and broad, with the
  // anti-resonance below and above.
  std::vector<std::vector<double>> Starts(const StartContext& c) const override {
    std::vector<std::vector<double>> starts;
    for (double w : ModeStartFrequencies(c)) {
      for (double zeta : {0.03, 0.15}) {
        if (!with_zero_) {
          starts.push_back({frequency_.Internal(w), damping_.Internal(zeta)});
          continue;
        }
        for (double ratio : {0.6, 0.8, 1.25, 1.6}) {
          starts.push_back({frequency_.Internal(w), damping_.Internal(zeta),
                            frequency_.Internal(w * ratio), damping_.Internal(zeta)});
        }
      }
    }
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    static const char* kNames[] = {"natural_frequency", "damping_ratio", "antiresonance_frequency",
                                   "antiresonance_damping_ratio"};
    for (int k = 0; k < num_parameters(); ++k) {
      const bool frequency = k % 2 == 0;
      out->push_back({kNames[k], frequency ? "rad/s" : "",
                      frequency ? frequency_.Value(p[k]) : damping_.Value(p[k]), 0.0});
      slope->push_back(frequency ? frequency_.Slope(p[k]) : damping_.Slope(p[k]));
    }
  }

 private:
  bool with_zero_;
  LogBounded frequency_;
  Bounded damping_{0.0, 0.5};
};

// A resonance inside a drive: a compliant shaft between the motor and its load (two masses),
// the drive's angle sensed on the motor (with the anti-resonance of the load alone) or on the
// load. Physical where a mode at one input has the drive's own inertia split in two: three
// parameters (the isolated mode's frequency and damping, the motor's share of the inertia)
// where a mode with anti-resonance needs four. The mode inside the measured band: outside it
// the split is only a gain (1 / share above the mode) or nothing.
class TwoMassDriveTerm : public Term {
 public:
  TwoMassDriveTerm(bool load_side, Location at, std::string where, double omega_min,
                   double omega_max)
      : Term(Effect::kResonance, load_side ? "two_mass_load_side" : "two_mass_motor_side", at,
             std::move(where), 3),
        load_side_(load_side),
        frequency_(omega_min, omega_max) {}
  void Apply(const double* p, double, Composition* c) const override {
    DriveSplits& d = c->Splits();
    AtInputs(location(), c->inputs(), [&](int j) {
      d.mode_frequency(j) = frequency_.Value(p[0]);
      d.damping_ratio(j) = damping_.Value(p[1]);
      d.motor_share(j) = share_.Value(p[2]);
      d.load_side[j] = load_side_;
    });
  }
  std::vector<std::vector<double>> Starts(const StartContext& c) const override {
    std::vector<std::vector<double>> starts;
    for (double w : ModeStartFrequencies(c)) {
      for (double zeta : {0.03, 0.15}) {
        for (double share : {0.1, 0.3, 0.6}) {
          starts.push_back({frequency_.Internal(w), damping_.Internal(zeta), share_.Internal(share)});
        }
      }
    }
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    out->push_back({"natural_frequency", "rad/s", frequency_.Value(p[0]), 0.0});
    out->push_back({"damping_ratio", "", damping_.Value(p[1]), 0.0});
    out->push_back({"motor_inertia_share", "", share_.Value(p[2]), 0.0});
    slope->push_back(frequency_.Slope(p[0]));
    slope->push_back(damping_.Slope(p[1]));
    slope->push_back(share_.Slope(p[2]));
  }
  std::optional<Twin> TwinOf(const double* p, const DrivesAtRest& rest) const override {
    if (load_side_ || location().side != Side::kInput) return std::nullopt;
    const auto twin = CoupledTwin(rest, location().index, share_.Value(p[2]),
                                  frequency_.Value(p[0]), damping_.Value(p[1]), 0.0);
    if (!twin) return std::nullopt;
    return Twin{twin->drive, {twin->mode_frequency, twin->damping_ratio, twin->motor_share}};
  }

 private:
  bool load_side_;
  LogBounded frequency_;
  Bounded damping_{0.0, 0.5};
  Bounded share_{0.02, 0.98};
};

class GainTerm : public Term {
 public:
  GainTerm(Location at, std::string where)
      : Term(Effect::kGainError, "static_gain", at, std::move(where), 1) {}
  void Apply(const double* p, double, Composition* c) const override {
    MultiplyAt(location(), false, std::exp(p[0]), c);
  }
  std::vector<std::vector<double>> Starts(const StartContext&) const override {
    return {{0.0}, {std::log(0.7)}, {std::log(1.4)}};
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    out->push_back({"gain_factor", "", std::exp(p[0]), 0.0});
    slope->push_back(std::exp(p[0]));
  }
};

// (I + C) P between outputs or P (I + C) between inputs, C off-diagonal and static.
class CouplingTerm : public Term {
 public:
  CouplingTerm(bool outputs, std::vector<std::string> names)
      : Term(Effect::kCrossCoupling, outputs ? "output_coupling" : "input_coupling",
             Location{outputs ? Side::kBetweenOutputs : Side::kBetweenInputs, -1},
             outputs ? "between outputs" : "between inputs",
             static_cast<int>(names.size() * (names.size() - 1))),
        names_(std::move(names)) {}
  void Apply(const double* p, double, Composition* c) const override {
    SmallMatrix& mix = location().side == Side::kBetweenOutputs ? c->OutputMix() : c->InputMix();
    const int n = static_cast<int>(names_.size());
    int k = 0;
    for (int r = 0; r < n; ++r) {
      for (int q = 0; q < n; ++q) {
        if (r != q) mix(r, q) += p[k++];
      }
    }
  }
  std::vector<std::vector<double>> Starts(const StartContext&) const override {
    return {std::vector<double>(num_parameters(), 0.0)};
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    const int n = static_cast<int>(names_.size());
    int k = 0;
    for (int r = 0; r < n; ++r) {
      for (int q = 0; q < n; ++q) {
        if (r == q) continue;
        out->push_back({"coupling[" + names_[r] + "<-" + names_[q] + "]", "", p[k++], 0.0});
        slope->push_back(1.0);
      }
    }
  }

 private:
  std::vector<std::string> names_;
};

// Friction at one input or every input: Coulomb, or with the Stribeck drop from a static level
// (describing_functions.h).
class FrictionTerm : public Term {
 public:
  FrictionTerm(bool stribeck, Location at, std::string where)
      : Term(Effect::kCoulombFriction, stribeck ? "stribeck" : "coulomb", at, std::move(where),
             stribeck ? 3 : 1),
        stribeck_(stribeck) {}
  void Apply(const double* p, double, Composition* c) const override {
    const double coulomb = std::exp(p[0]);
    const double excess = stribeck_ ? coulomb * ratio_.Value(p[1]) : 0.0;
    const double velocity = stribeck_ ? std::exp(p[2]) : 1.0;
    FrictionLaws& friction = c->Nonlinear().friction;
    AtInputs(location(), c->inputs(), [&](int j) {
      friction(j, 0) += coulomb;
      friction(j, 1) += excess;
      friction(j, 2) = velocity;
    });
  }
  std::vector<std::vector<double>> Starts(const StartContext& c) const override {
    std::vector<std::vector<double>> starts;
    for (double level : {0.05, 0.15, 0.3, 0.5}) {
      const double coulomb = std::log(level * c.min_amplitude);
      if (!stribeck_) {
        starts.push_back({coulomb});
        continue;
      }
      for (double velocity : {0.1, 1.0, 10.0}) {
        starts.push_back({coulomb, ratio_.Internal(0.4), std::log(velocity * c.velocity_scale)});
      }
    }
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    out->push_back({"friction_level", "input units", std::exp(p[0]), 0.0});
    slope->push_back(std::exp(p[0]));
    if (!stribeck_) return;
    out->push_back({"static_to_coulomb_ratio", "", 1.0 + ratio_.Value(p[1]), 0.0});
    out->push_back({"stribeck_velocity", "output units/s", std::exp(p[2]), 0.0});
    slope->push_back(ratio_.Slope(p[1]));
    slope->push_back(std::exp(p[2]));
  }

 private:
  bool stribeck_;
  Bounded ratio_{0.0, 2.0};  // (Fs - Fc) / Fc
};

// Backlash at one input or every input: play between the drive and the plant (its half-width
// below the smallest amplitude), or a two-mass gear whose load follows the motor through the
// play, measured on the motor side or the load side (describing_functions.h). A gear's play is
// below the largest motion measured: a wider one never engages, and a motor free of its load is
// a gain change (1 / motor share), not something the data can call backlash.
class BacklashTerm : public Term {
 public:
  enum class Kind { kInputPlay, kGearMotorSide, kGearLoadSide };
  BacklashTerm(Kind kind, Location at, std::string where, double reference_amplitude,
               double largest_motion)
      : Term(Effect::kBacklash,
             kind == Kind::kInputPlay       ? "input_play"
             : kind == Kind::kGearMotorSide ? "gear_motor_side"
                                            : "gear_load_side",
             at, std::move(where), kind == Kind::kInputPlay ? 1 : 2),
        kind_(kind),
        width_{0.0, reference_amplitude},
        gear_width_{0.0, largest_motion > 0.0 ? largest_motion : 1.0} {}
  void Apply(const double* p, double, Composition* c) const override {
    if (kind_ == Kind::kInputPlay) {
      AmplitudeDependence& n = c->Nonlinear();
      const double b = width_.Value(p[0]);
      AtInputs(location(), c->inputs(), [&](int j) { n.play(j) = std::max(n.play(j), b); });
      return;
    }
    DriveSplits& d = c->Splits();
    const double b = gear_width_.Value(p[0]);
    const double share = share_.Value(p[1]);
    AtInputs(location(), c->inputs(), [&](int j) {
      d.gear_play(j) = b;
      d.motor_share(j) = share;
      d.load_side[j] = kind_ == Kind::kGearLoadSide;
    });
  }
  std::vector<std::vector<double>> Starts(const StartContext& c) const override {
    std::vector<std::vector<double>> starts;
    if (kind_ == Kind::kInputPlay) {
      for (double f : {0.05, 0.2, 0.5}) starts.push_back({width_.Internal(f * width_.hi)});
      return starts;
    }
    for (double f : {0.003, 0.01, 0.03, 0.1, 0.3}) {
      for (double share : {0.1, 0.3, 0.6}) {
        const double width = std::min(f * c.output_scale, 0.5 * gear_width_.hi);
        starts.push_back({gear_width_.Internal(width), share_.Internal(share)});
      }
    }
    return starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    if (kind_ == Kind::kInputPlay) {
      out->push_back({"half_width", "input units", width_.Value(p[0]), 0.0});
      slope->push_back(width_.Slope(p[0]));
      return;
    }
    out->push_back({"half_width", "output units", gear_width_.Value(p[0]), 0.0});
    out->push_back({"motor_inertia_share", "", share_.Value(p[1]), 0.0});
    slope->push_back(gear_width_.Slope(p[0]));
    slope->push_back(share_.Slope(p[1]));
  }
  std::optional<Twin> TwinOf(const double* p, const DrivesAtRest& rest) const override {
    if (kind_ != Kind::kGearMotorSide || location().side != Side::kInput) return std::nullopt;
    const auto twin =
        CoupledTwin(rest, location().index, share_.Value(p[1]), 0.0, 0.0, gear_width_.Value(p[0]));
    if (!twin) return std::nullopt;
    return Twin{twin->drive, {twin->gear_play, twin->motor_share}};
  }

 private:
  Kind kind_;
  Bounded width_;
  Bounded gear_width_;
  Bounded share_{0.02, 0.98};
};

class PlantTerm : public Term {
 public:
  explicit PlantTerm(const NominalVariation& variation)
      : Term(variation.effect, "physical", Location{Side::kPlant, -1}, variation.where,
             static_cast<int>(variation.parameter_names.size())),
        variation_(variation) {}
  void Apply(const double*, double, Composition*) const override {}
  PlantResponse PreparePlant(const double* p) const override { return variation_.prepare(p); }
  std::vector<std::vector<double>> Starts(const StartContext&) const override {
    return variation_.starts;
  }
  void Describe(const double* p, std::vector<FittedParameter>* out,
                std::vector<double>* slope) const override {
    std::vector<double> values;
    std::vector<double> slopes;
    variation_.physical(p, &values, &slopes);
    for (int k = 0; k < num_parameters(); ++k) {
      out->push_back(
          {variation_.parameter_names[k], variation_.parameter_units[k], values[k], 0.0});
      slope->push_back(slopes[k]);
    }
  }

 private:
  NominalVariation variation_;
};

bool Wanted(const LibraryScope& scope, Effect effect) {
  return scope.effects.empty() ||
         std::find(scope.effects.begin(), scope.effects.end(), effect) != scope.effects.end();
}

// Where a scalar term may sit: each input (several inputs), each output (several outputs,
// when `outputs_too`), and every channel. With one input, "every channel" is that input.
struct Place {
  Location location;
  std::string where;
};
std::vector<Place> ScalarPlaces(const NominalModel& n, bool inputs_too, bool outputs_too,
                                bool common_on_output_side) {
  std::vector<Place> places;
  const std::string common =
      common_on_output_side
          ? (n.num_outputs() == 1 ? "output " + n.outputs[0] : std::string("every output"))
          : (n.num_inputs() == 1 ? "input " + n.inputs[0] : std::string("every input"));
  places.push_back({Location{Side::kEveryChannel, -1}, common});
  if (inputs_too && n.num_inputs() > 1) {
    for (int j = 0; j < n.num_inputs(); ++j) {
      places.push_back({Location{Side::kInput, j}, "input " + n.inputs[j]});
    }
  }
  if (outputs_too && n.num_outputs() > 1) {
    for (int i = 0; i < n.num_outputs(); ++i) {
      places.push_back({Location{Side::kOutput, i}, "output " + n.outputs[i]});
    }
  }
  return places;
}

void AddNonlinearTerms(const NominalModel& n, const LibraryScope& scope, Library* library) {
  const bool amplitudes = scope.amplitude_groups >= 2 && scope.min_amplitude > 0.0;
  for (Effect effect : {Effect::kCoulombFriction, Effect::kBacklash}) {
    if (!Wanted(scope, effect)) continue;
    if (scope.closed_loop) {
      library->skipped.push_back(
          {effect,
           "closed-loop data: the amplitude at the drive is set by the loop, not by the "
           "stated excitation amplitude"});
      continue;
    }
    if (!amplitudes) {
      library->skipped.push_back(
          {effect, "needs experiments at two or more stated excitation amplitudes"});
      continue;
    }
    if (n.num_inputs() > n.num_outputs()) {
      library->skipped.push_back(
          {effect, "needs inputs <= outputs (the effect at input c acts on output c's motion)"});
      continue;
    }
    for (const Place& place : ScalarPlaces(n, true, false, false)) {
      if (effect == Effect::kCoulombFriction) {
        for (bool stribeck : {false, true}) {
          library->terms.push_back(
              std::make_shared<FrictionTerm>(stribeck, place.location, place.where));
        }
        continue;
      }
      for (auto kind : {BacklashTerm::Kind::kInputPlay, BacklashTerm::Kind::kGearMotorSide,
                        BacklashTerm::Kind::kGearLoadSide}) {
        library->terms.push_back(std::make_shared<BacklashTerm>(
            kind, place.location, place.where, scope.min_amplitude, scope.largest_motion));
      }
    }
  }
}

}  // namespace

Composition::Composition(int outputs, int inputs)
    : input_factor(SmallVector::Ones(inputs)),
      output_factor(SmallVector::Ones(outputs)),
      outputs_(outputs),
      inputs_(inputs) {}

SmallMatrix& Composition::InputMix() {
  if (!input_mix_) input_mix_ = SmallMatrix::Identity(inputs_, inputs_);
  return *input_mix_;
}

SmallMatrix& Composition::OutputMix() {
  if (!output_mix_) output_mix_ = SmallMatrix::Identity(outputs_, outputs_);
  return *output_mix_;
}

SmallMatrix& Composition::ChannelFactor() {
  if (!channel_factor_) channel_factor_ = SmallMatrix::Ones(outputs_, inputs_);
  return *channel_factor_;
}

DriveSplits& Composition::Splits() {
  if (!splits_) splits_.emplace(inputs_);
  return *splits_;
}

AmplitudeDependence& Composition::Nonlinear() {
  if (!nonlinear_) nonlinear_.emplace(inputs_);
  return *nonlinear_;
}

const AmplitudeDependence* Composition::nonlinear() const {
  return nonlinear_ && nonlinear_->active() ? &*nonlinear_ : nullptr;
}

AmplitudeDependence::AmplitudeDependence(int inputs)
    : friction(FrictionLaws::Zero(inputs, 3)),
      play(SmallReals::Zero(inputs)) {
  friction.col(2).setOnes();
}

bool AmplitudeDependence::active() const {
  return (friction.col(0).array() > 0.0).any() || (play.array() > 0.0).any();
}

Library MakeLibrary(const NominalModel& n, const LibraryScope& scope) {
  Library library;
  const double lo = scope.omega_min;
  const double hi = scope.omega_max;
  if (Wanted(scope, Effect::kDelay)) {
    for (const Place& p : ScalarPlaces(n, true, true, false)) {
      library.terms.push_back(std::make_shared<DelayTerm>(p.location, p.where));
    }
  }
  if (Wanted(scope, Effect::kActuatorLag)) {
    // On an output too: a sensor's filter (anti-aliasing, a tachometer's RC) lags alike.
    for (const Place& p : ScalarPlaces(n, true, true, false)) {
      library.terms.push_back(std::make_shared<FirstOrderLagTerm>(p.location, p.where));
      library.terms.push_back(std::make_shared<SecondOrderLagTerm>(p.location, p.where, lo, hi));
    }
  }
  if (Wanted(scope, Effect::kResonance)) {
    for (const Place& p : ScalarPlaces(n, true, true, true)) {
      for (bool with_zero : {false, true}) {
        library.terms.push_back(
            std::make_shared<ResonanceTerm>(with_zero, p.location, p.where, lo, hi));
      }
    }
    // Inside a drive (drive c moves output c, as for backlash).
    if (n.num_inputs() <= n.num_outputs()) {
      for (const Place& p : ScalarPlaces(n, true, false, false)) {
        for (bool load_side : {false, true}) {
          library.terms.push_back(
              std::make_shared<TwoMassDriveTerm>(load_side, p.location, p.where, lo, hi));
        }
      }
    }
  }
  if (Wanted(scope, Effect::kGainError)) {
    for (const Place& p : ScalarPlaces(n, true, true, false)) {
      library.terms.push_back(std::make_shared<GainTerm>(p.location, p.where));
    }
    // One entry alone (a channel's own sensor or cabling gain) where inputs and outputs are
    // both several; otherwise it is one of the places above.
    if (n.num_inputs() > 1 && n.num_outputs() > 1) {
      for (int i = 0; i < n.num_outputs(); ++i) {
        for (int j = 0; j < n.num_inputs(); ++j) {
          library.terms.push_back(
              std::make_shared<GainTerm>(Location{Side::kChannel, i * n.num_inputs() + j},
                                         "channel " + n.outputs[i] + " <- " + n.inputs[j]));
        }
      }
    }
  }
  if (Wanted(scope, Effect::kCrossCoupling)) {
    if (n.num_outputs() < 2 && n.num_inputs() < 2) {
      library.skipped.push_back({Effect::kCrossCoupling, "needs two or more channels"});
    }
    if (n.num_outputs() >= 2)
      library.terms.push_back(std::make_shared<CouplingTerm>(true, n.outputs));
    if (n.num_inputs() >= 2)
      library.terms.push_back(std::make_shared<CouplingTerm>(false, n.inputs));
  }
  AddNonlinearTerms(n, scope, &library);
  for (Effect effect : {Effect::kTruncatedMode, Effect::kPayloadMismatch}) {
    if (!Wanted(scope, effect)) continue;
    bool found = false;
    for (const auto& v : n.variations) {
      if (v.effect != effect) continue;
      library.terms.push_back(std::make_shared<PlantTerm>(v));
      found = true;
    }
    if (!found) library.skipped.push_back({effect, "only for a flexible_arm nominal"});
  }
  return library;
}

namespace {
// A gear or a shaft between a drive's motor and its load: one split per drive.
bool SplitsDrive(const Term& t) {
  return (t.effect() == Effect::kBacklash && t.variant().rfind("gear_", 0) == 0) ||
         (t.effect() == Effect::kResonance && t.variant().rfind("two_mass_", 0) == 0);
}
bool Overlap(const Location& a, const Location& b) {
  return a.side == Side::kEveryChannel || b.side == Side::kEveryChannel || a == b;
}
}  // namespace

bool Conflicts(const Term& a, const Term& b) {
  const Side sa = a.location().side;
  const Side sb = b.location().side;
  if (sa == Side::kPlant && sb == Side::kPlant) return true;
  if (SplitsDrive(a) && SplitsDrive(b) && Overlap(a.location(), b.location())) return true;
  if (a.effect() != b.effect()) return false;
  // Two modes may sit anywhere, the same place included (a structure has several); the second
  // one's starts come from what the first leaves.
  if (a.effect() == Effect::kResonance) return false;
  // Any other effect twice: only at two different single inputs or outputs (two drives with
  // their own delay), never overlapping with the common location or itself.
  return Overlap(a.location(), b.location());
}

}  // namespace rdesign::diagnosis::internal
