#include "chain_effects.h"

#include <algorithm>
#include <cmath>

#include "time_domain.h"

namespace physical_suite {

namespace {
const Complex kJ(0.0, 1.0);
}

Eigen::VectorXcd ScalarOnChannels::Apply(double w, const Eigen::VectorXcd& in) const {
  Eigen::VectorXcd out = in;
  const Complex f = Factor(w);
  for (int c : channels_) out(c) *= f;
  return out;
}

Complex TransportDelay::Factor(double w) const { return std::exp(-kJ * w * T_); }

Complex SampledDataHold::Factor(double w) const {
  const Complex jwT = kJ * w * Ts_;
  return std::exp(-kJ * w * tc_) * (1.0 - std::exp(-jwT)) / jwT;
}

Complex FirstOrderDrive::Factor(double w) const { return 1.0 / (1.0 + kJ * w * tau_); }

Complex SpringMassFilter::Factor(double w) const {
  const Complex s = kJ * w;
  return wn_ * wn_ / (s * s + 2.0 * zeta_ * wn_ * s + wn_ * wn_);
}

Eigen::VectorXcd Crosstalk::Apply(double, const Eigen::VectorXcd& in) const {
  return in + C_.cast<Complex>() * in;
}

Complex FractionalLag::Factor(double w) const { return std::pow(1.0 + kJ * w / wc_, -alpha_); }

Complex AcCoupling::Factor(double w) const { return kJ * w / (kJ * w + eps_); }

Complex NotchAndGainStep::Factor(double w) const {
  const Complex s = kJ * w;
  const Complex notch = (s * s + 2.0 * zz_ * wn_ * s + wn_ * wn_) / (s * s + 2.0 * zp_ * wn_ * s + wn_ * wn_);
  return notch * (1.0 + s / w1_) / (1.0 + s / w2_);
}

Complex NonMinimumPhaseZero::Factor(double w) const {
  const Complex s = kJ * w;
  return (1.0 - s / z_) / (1.0 + s / z_);
}

Complex RateLimitedDrive::DescribingFunction(double w, double amplitude) const {
  const double period = 2.0 * M_PI / w;
  const int steps = 4096;
  const double dt = period / steps;
  const double decay = std::exp(-dt / tau_);
  // Start on the linear periodic solution, within the reach of the slew (a triangle of
  // amplitude pi rate / (2 w)); three periods settle, two are measured.
  const Complex linear = amplitude / (1.0 + kJ * w * tau_);
  const double reach = M_PI * rate_ / (2.0 * w);
  double x = std::clamp(linear.real(), -reach, reach);
  std::vector<double> t, y;
  for (int k = 0; k < 5 * steps; ++k) {
    const double u0 = amplitude * std::cos(w * k * dt), u1 = amplitude * std::cos(w * (k + 1) * dt);
    // Exact step of dx/dt = (u - x)/tau for u linear over the step, then the slew bound.
    const double slope = (u1 - u0) / dt;
    const double unlimited = u1 - slope * tau_ + (x - u0 + slope * tau_) * decay;
    const double bound = rate_ * dt;
    x = x + std::clamp(unlimited - x, -bound, bound);
    if (k + 1 > 3 * steps) {
      t.push_back((k + 1) * dt);
      y.push_back(x);
    }
  }
  return FirstHarmonic(t, y, w) / amplitude;
}

Eigen::VectorXcd RateLimitedDrive::Apply(double w, const Eigen::VectorXcd& in) const {
  Eigen::VectorXcd out = in;
  for (int c : channels_) {
    const double a = std::abs(in(c));
    if (a == 0.0) continue;
    // Below the slew limit at every instant the drive is linear.
    const double peak_rate = a * w / std::sqrt(1.0 + w * w * tau_ * tau_);
    out(c) = peak_rate < rate_ ? in(c) / (1.0 + kJ * w * tau_) : in(c) * DescribingFunction(w, a);
  }
  return out;
}

}  // namespace physical_suite
