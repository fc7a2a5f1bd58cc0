// A higher-fidelity "real rig" that produces frd/1 measurements the way a test bench would:
// the plant's true parameters (drawn by the caller inside the stated uncertainty), one hidden
// effect of a given size (or none), measurement noise with occasional outliers, repeated runs,
// and, for the amplitude-dependent effects (Coulomb friction, backlash), a time-domain
// sine-dwell simulation at every frequency and amplitude with the first harmonic extracted.
//
// The rig implements its effects itself (it is the truth the diagnosis is checked against),
// from the physical description, not from the diagnosis' fit models.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "rdesign/core/frequency.h"
#include "rdesign/core/status.h"
#include "rdesign/core/transfer_function.h"

namespace rdesign::rig {

// Continuous-time x' = a x + b u, y = c x + d u.
struct StateSpace {
  Eigen::MatrixXd a, b, c, d;
  int states() const { return static_cast<int>(a.rows()); }
};

// A realisation of a proper transfer matrix: one controllable-canonical block per nonzero
// entry, each in frequency-scaled coordinates (s = w0 p, w0 from the entry's poles) so that
// the companion coefficients stay well conditioned. INVALID_ARGUMENT for an improper entry.
StatusOr<StateSpace> Realize(const TransferMatrix& matrix);
// c (j w I - a)^-1 b + d.
Eigen::MatrixXcd StateSpaceResponse(const StateSpace& system, double omega_rad_s);

// The rig's true linear plant.
struct RigPlant {
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::function<Eigen::MatrixXcd(double omega_rad_s)> response;
  // The same plant as a state space, needed for the time-domain (amplitude-dependent) effects.
  std::optional<StateSpace> state_space;
};

// The hidden effect. `name` is an effect name of the diagnosis library or "none". Parameters:
//   delay: "delay_s"; actuator_lag: "time_constant_s";
//   resonance: "natural_frequency", "damping_ratio", "output" (index), and optionally
//              "antiresonance_frequency", "antiresonance_damping_ratio";
//   gain_error: "gain" (factor on every output);
//   cross_coupling: "coupling" (c12 = c21 = coupling; with "coupling_21" they differ);
//   coulomb_friction: "friction" (level in input units, at every input, acting on the velocity
//                     of the output with the same index; square plants);
//   backlash: "half_width" (play at every input, in input units).
// Plant-specific effects (truncated_mode, payload_mismatch) live in the RigPlant itself: the
// caller builds the true plant with the extra mode or the other payload and passes "none".
struct HiddenEffect {
  std::string name = "none";
  std::map<std::string, double> parameters;
};

struct RigOptions {
  std::vector<double> frequencies_rad_s;   // strictly increasing, > 0
  std::vector<double> amplitudes = {1.0};  // excitation amplitudes, one group of repeats each
  int repeats = 3;                         // runs per amplitude; default 3
  double noise_relative = 0.01;            // per-component noise std relative to |H| (default 1 %)
  double noise_absolute = 0.0;             // per-component noise std, absolute (a sensor floor)
  double outlier_probability = 0.02;       // chance that one sample is an outlier; default 2 %
  double outlier_scale = 0.5;              // an outlier adds this times |H| in a random direction
  uint64_t seed = 1;
  // Sine dwell: periods discarded (settling), periods used for the harmonic, steps per period.
  int settle_periods = 4;
  int measure_periods = 4;
  int steps_per_period = 200;
  // Friction is sign(v) smoothed as tanh(v / (this x the linear velocity amplitude)).
  double friction_smoothing = 0.01;

  Status Validate() const;
};

// Time-domain sine dwell of input `column` at amplitude a: x' = a x + b u_eff with ZOH steps,
// u_eff the input after backlash and minus Coulomb friction, the first harmonic of each output
// (fitted together with a constant and a ramp, which absorb drift) divided by a.
struct DwellNonlinearity {
  double friction = 0.0;    // Coulomb level at every input (0: none)
  double half_width = 0.0;  // backlash half-width at every input (0: none)
};
Eigen::VectorXcd SineDwell(const StateSpace& system, int column, double omega_rad_s,
                           double amplitude, const DwellNonlinearity& nonlinearity,
                           const RigOptions& options);

// Runs the experiments: for each amplitude, `repeats` runs over the frequencies, each a
// noisy copy (with outliers) of the true response with the hidden effect.
StatusOr<FrequencyResponseData> RunExperiments(const RigPlant& plant, const HiddenEffect& effect,
                                               const RigOptions& options);

// A small deterministic generator (splitmix64 + Box-Muller) so that generated data do not
// depend on the C++ library.
class RigRandom {
 public:
  explicit RigRandom(uint64_t seed) : state_(seed) {}
  uint64_t Next();
  double Uniform();  // [0, 1)
  double Uniform(double lo, double hi);
  double LogUniform(double lo, double hi);
  double Normal();

 private:
  uint64_t state_;
};

}  // namespace rdesign::rig
