// Rigs that produce logs: a voltage-driven DC drive (velocity sensed) built from the physical
// suite's own physics (tests/diagnosis/physical_suite: electromechanical model, exact
// first-order-hold discretisation, Stribeck friction with stiction decided per step), with one
// effect made in the time domain, driven by an odd random-phase multisine and sampled. Nothing
// here uses rdesign code.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "plants.h"

namespace timeseries_suite {

// The labels: one effect each, or none.
inline const std::vector<std::string>& Labels() {
  static const std::vector<std::string> labels = {"delay", "actuator_lag", "resonance",
                                                  "coulomb_friction", "none"};
  return labels;
}

struct Excitation {
  double sample_time = 1e-3;  // s
  int period = 2000;          // samples (lines 2 pi / (period T) = pi rad/s apart)
  int periods = 6;
  std::vector<int> lines;     // odd lines excited
  std::vector<double> phases;
  double peak = 1.0;          // the largest sample of the unit-amplitude signal, for scaling
  // The signal scaled so that its largest sample is `amplitude`, at any time t >= 0.
  double At(double t, double amplitude) const;
};

// One case's physics. Parameters the scorer may check are in `truth` by their result names.
struct LogRig {
  physical_suite::DcDrive nominal, plant;  // the user's model and the rig's drive
  std::string label;
  double delay = 0.0;                      // s, in the command path
  double lag = 0.0;                        // s, first-order drive (amplifier bandwidth)
  double motor_fraction = 0.0;             // resonance: motor share of the inertia
  double mode = 0.0, shaft_damping = 0.0;  // resonance: locked-free mode (rad/s), ratio
  bool sensor_on_motor = true;
  double coulomb = 0.0, stiction = 0.0, stribeck_velocity = 0.0;  // N m, N m, rad/s
  double noise = 0.0;                      // output noise sd / output rms
  struct Truth {
    std::string name;
    double value;
    bool exact;
  };
  std::vector<Truth> truth;
};

struct Log {
  double amplitude = 0.0;
  Eigen::VectorXd u, y;
};

// The sampled run at `amplitude`: the rig simulated from rest with `substeps` steps per sample,
// output noise drawn from `noise_seed`.
Log SimulateLog(const LogRig& rig, const Excitation& x, double amplitude, int substeps,
                uint64_t noise_seed);

}  // namespace timeseries_suite
