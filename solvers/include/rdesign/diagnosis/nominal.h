// The model that measured data are compared with: a nominal frequency response, the model set
// around it (the stated uncertainty, as an allowance per channel), and plant-specific
// re-parametrisations that some effects need (flexible arm: the next mode, the payload).
//
// A NominalModel is immutable after construction and holds only pure functions, so concurrent
// diagnoses may share one.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rdesign/core/status.h"
#include "rdesign/core/transfer_function.h"

namespace rdesign::diagnosis {

// The effect library. The names (EffectName) are fixed by the interface; more may be added.
enum class Effect {
  kDelay,            // transport delay e^{-sT} in a drive, a sensor or the whole loop
  kActuatorLag,      // drive dynamics: first order, or well damped second order (damping >= 0.5)
  kResonance,        // an unmodelled lightly damped mode (optionally with its anti-resonance)
  kGainError,        // a static gain of a drive or a sensor beyond the stated uncertainty
  kCrossCoupling,    // (I + C) N or N (I + C), C off-diagonal: coupling the nominal lacks
  kCoulombFriction,  // Coulomb friction at a drive (describing function; amplitude-dependent)
  kBacklash,         // backlash (play) at a drive (describing function; amplitude-dependent)
  kTruncatedMode,    // flexible arm: the next beam mode beyond the modelled r
  kPayloadMismatch,  // flexible arm: tip mass other than the nominal
};

std::string_view EffectName(Effect effect);
std::optional<Effect> EffectFromName(std::string_view name);
// Every effect, in the order above.
const std::vector<Effect>& AllEffects();
bool IsAmplitudeDependent(Effect effect);

// A plant-specific re-parametrisation of the nominal (used by kTruncatedMode and
// kPayloadMismatch). Parameters are in free internal coordinates (the provider maps them, e.g.
// through exp, to physical values); `starts` are the initial points tried by the fit.
struct NominalVariation {
  Effect effect = Effect::kTruncatedMode;
  std::vector<std::string> parameter_names;  // physical names, e.g. "tip_mass"
  std::vector<std::string> parameter_units;
  std::vector<std::vector<double>> starts;  // internal coordinates
  // The varied plant for internal parameters `p` (size = parameter_names.size()), built once
  // and then evaluated at any frequency; an empty function when `p` gives no valid plant.
  std::function<std::function<Eigen::MatrixXcd(double omega_rad_s)>(const double* p)> prepare;
  // Physical value of each parameter and d(physical)/d(internal), for the reported uncertainty.
  std::function<void(const double* p, std::vector<double>* value, std::vector<double>* slope)>
      physical;
  std::string where;  // e.g. "mode 3", "tip mass"
};

// Data measured in a closed loop with unity feedback: reference r -> output y of
// T = P C (I + P C)^-1, with P the plant (the nominal with the effects inserted) and C the
// controller (inputs x outputs). The plant is square, so T has P's shape; its inputs are the
// references, one per output, named `references`.
struct FeedbackLoop {
  std::function<Eigen::MatrixXcd(double omega_rad_s)> controller;
  std::vector<std::string> references;
};

struct NominalModel {
  std::string type;  // "transfer_function", "stewart_dido", "flexible_arm"
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  // outputs x inputs response at s = j omega.
  std::function<Eigen::MatrixXcd(double omega_rad_s)> response;
  // Largest distance |P_k(jw) - N(jw)| per channel over the model set (the uncertainty);
  // empty function: the model set is the nominal alone.
  std::function<Eigen::MatrixXd(double omega_rad_s)> allowance;
  std::vector<NominalVariation> variations;
  // Notes on how the nominal and its model set were read (copied into `interpretation`).
  std::vector<std::string> notes;
  // Set when the data are the closed loop around the plant (`response` stays the plant's).
  std::optional<FeedbackLoop> loop;
  // Outputs that measure their drive's velocity rather than its position (a tachometer):
  // friction acts on them directly and a gear's play lies in their integral. Empty: every
  // output a position.
  std::vector<bool> velocity_outputs;
  bool VelocityOutput(int output) const {
    return output >= 0 && output < static_cast<int>(velocity_outputs.size()) &&
           velocity_outputs[output];
  }

  // The names of the data's inputs: the plant's, or the loop's references.
  const std::vector<std::string>& data_inputs() const { return loop ? loop->references : inputs; }
  int num_inputs() const { return static_cast<int>(inputs.size()); }
  int num_outputs() const { return static_cast<int>(outputs.size()); }
};

// A nominal from a matrix of rational transfer functions (outputs x inputs), with a relative
// model set |P - N| <= relative_uncertainty |N| per channel (0: nominal only).
NominalModel MakeTransferFunctionNominal(TransferMatrix matrix, std::vector<std::string> outputs,
                                         std::vector<std::string> inputs,
                                         double relative_uncertainty);

// The poles of the unity-feedback loop around a rational plant (outputs x inputs) under a
// rational controller (inputs x outputs): the eigenvalues of the closed loop of their
// state-space realisations (rig::Realize, one block per nonzero entry, so an entry's pole is a
// pole even where another entry shares it). INVALID_ARGUMENT with path "controller" when the
// loop is not well posed (I + D_c D_p singular) or an entry is improper.
StatusOr<std::vector<std::complex<double>>> ClosedLoopPoles(const TransferMatrix& plant,
                                                            const TransferMatrix& controller);
// Every pole strictly in the left half plane, by a margin that rounding cannot cross:
// Re p < -1e-9 (1 + |p|). A pole on the imaginary axis is not stable.
bool AllPolesStable(const std::vector<std::complex<double>>& poles);

// The nominal restricted to the named channels (in that order); INVALID_ARGUMENT with path
// "outputs[k]" / "inputs[k]" (relative: the caller prefixes its own path) for a name the
// nominal does not have.
StatusOr<NominalModel> SelectChannels(const NominalModel& nominal,
                                      const std::vector<std::string>& outputs,
                                      const std::vector<std::string>& inputs);

// Coulomb friction describing function solved for the response amplitude: the first-harmonic
// response of y = P (u - f), f_c = F_c sign(dy_c/dt) at input c (acting on the velocity of
// output c; inputs <= outputs), to u = amplitude * e_column, divided by the amplitude.
// `levels[c]` is the friction at input c (0: none). Closed form for one input, fixed-point
// iteration on the output amplitudes otherwise.
Eigen::VectorXcd FrictionColumnResponse(const Eigen::MatrixXcd& plant, int column,
                                        double amplitude, const std::vector<double>& levels);
// The same level at every input.
Eigen::VectorXcd FrictionColumnResponse(const Eigen::MatrixXcd& plant, int column,
                                        double amplitude, double friction);

// Describing function of backlash with half-width b (input amplitude a): 0 when a <= b.
std::complex<double> BacklashDescribingFunction(double amplitude, double half_width);

}  // namespace rdesign::diagnosis
