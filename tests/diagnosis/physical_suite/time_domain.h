// Time-domain simulation of a rig: its linear part discretised exactly (first-order hold on
// the inputs, zero-order hold on the element forces) and its nonlinear elements decided per
// step. A sine dwell and its first-harmonic extraction are built on it; any other sampled
// input (a chirp, a multisine) can be fed through Step() the same way.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Dense>

#include "electromechanical.h"
#include "linear_system.h"
#include "nonlinear_elements.h"

namespace physical_suite {

struct AttachedElement {
  Port port;
  std::shared_ptr<NonlinearElement> element;
};

class RigSimulator {
 public:
  RigSimulator(StateSpace linear, std::vector<AttachedElement> elements);
  // Sets the step length (rediscretises) and the state; resets the elements.
  void Start(double dt, const Eigen::VectorXd& x0);
  // One step with the input going linearly from u_now to u_next.
  void Step(const Eigen::VectorXd& u_now, const Eigen::VectorXd& u_next);
  Eigen::VectorXd Output(const Eigen::VectorXd& u) const { return linear_.C * x_ + linear_.D * u; }
  const Eigen::VectorXd& state() const { return x_; }
  // The linear part with every element replaced by its reference stiffness.
  StateSpace ReferenceLinear() const;
  const StateSpace& linear() const { return linear_; }

 private:
  StateSpace linear_;
  std::vector<AttachedElement> elements_;
  Discretized step_;
  Eigen::MatrixXd force_gamma_;  // states x elements
  Eigen::VectorXd x_;
  double dt_ = 0.0;
};

struct DwellOptions {
  int steps_per_period = 256;
  int settle_periods = 3;
  int measure_periods = 4;
  // Upper bound on the step (s) for elements that need the rig's fast dynamics resolved
  // (a hysteretic joint); 0 = none.
  double max_step = 0.0;
};

// Drives the rig with u(t) = Re(U e^{jwt}) from the reference system's periodic state and
// returns the outputs' first harmonics Y (y ~ c0 + c1 t + Re(Y e^{jwt}) + higher harmonics,
// fitted by least squares over the measured periods; the constant and ramp take up drift).
Eigen::VectorXcd SineDwell(RigSimulator& sim, double w, const Eigen::VectorXcd& input_phasor,
                           const DwellOptions& options = {});

// First harmonic of samples y(t_k) at frequency w (least squares with a constant, a ramp and
// harmonics 2..7).
Complex FirstHarmonic(const std::vector<double>& t, const std::vector<double>& y, double w);

}  // namespace physical_suite
