// The output of a linear model, given by its frequency response, for a logged input; and the
// usual fit measure.
#pragma once

#include <complex>
#include <functional>

#include <Eigen/Core>

#include "rdesign/core/status.h"

namespace rdesign::identification {

enum class LinearSimulation {
  // The log is whole periods of a periodic input and the model is in periodic steady state:
  // circular convolution over the N samples. Exact (to rounding) for the response of the model
  // to the trigonometric (band-limited) interpolation of the samples. A model with a pole at
  // 0 rad/s needs a zero-mean input; its output then has zero mean.
  kPeriodicSteadyState,
  // The model starts at rest at the first sample: u is padded with zeros to at least 2 N
  // samples. This approximates the response from rest: exact when the model's impulse
  // response has decayed within the padding (the rest aliases onto the output), and, like the
  // periodic mode, for the band-limited interpolation of the samples (not a zero-order hold:
  // multiply the response by the hold's if the rig's actuator holds its samples).
  kFromRest,
};

// `response(omega)` is the outputs x inputs matrix at omega rad/s (omega >= 0); u is N x inputs.
// Returns N x outputs. Errors: non-finite u or sample time, a response of the wrong size or
// non-finite where it is needed.
StatusOr<Eigen::MatrixXd> SimulateLinear(
    const std::function<Eigen::MatrixXcd(double omega)>& response, const Eigen::MatrixXd& u,
    double sample_time_s, LinearSimulation mode = LinearSimulation::kFromRest);

// Fit in percent, 100 (1 - ||y - y_hat|| / ||y - mean(y)||): 100 is a perfect fit, 0 no better
// than the mean, negative worse. NaN when the sizes differ or y is constant.
double Nrmse(const Eigen::VectorXd& measured, const Eigen::VectorXd& simulated);
// Per column (the fit of each output).
Eigen::VectorXd NrmsePerColumn(const Eigen::MatrixXd& measured, const Eigen::MatrixXd& simulated);

}  // namespace rdesign::identification
