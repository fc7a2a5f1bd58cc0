#include "nonlinear_elements.h"

#include <algorithm>
#include <cmath>

namespace physical_suite {

namespace {
double SignOf(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }
}  // namespace

double StribeckFriction::Sliding(double speed) const {
  const double r = speed / vs_;
  return coulomb_ + (static_ - coulomb_) * std::exp(-r * r);
}

double StribeckFriction::StickOrBreak(const PortPrediction& p) {
  const double hold = -p.free_velocity / p.velocity_gain;
  if (std::abs(hold) <= static_) {
    stuck_ = true;
    return hold;
  }
  stuck_ = false;
  return -SignOf(p.free_velocity) * static_;
}

double StribeckFriction::Force(const PortPrediction& p, double) {
  if (stuck_ || p.velocity == 0.0) return StickOrBreak(p);
  const double direction = SignOf(p.velocity);
  const double slide = -direction * Sliding(std::abs(p.velocity));
  const double end_velocity = p.free_velocity + p.velocity_gain * slide;
  if (SignOf(end_velocity) != direction) return StickOrBreak(p);
  return slide;
}

double GearBacklash::Force(const PortPrediction& p, double) {
  int side = side_;
  if (side == 0) {
    if (std::abs(p.free_position) < half_width_) return 0.0;
    side = p.free_position > 0.0 ? 1 : -1;
  }
  // In contact (or arriving): the force that ends the step with no relative velocity.
  const double force = -p.free_velocity / p.velocity_gain;
  if (side * force > 0.0) {  // the teeth would have to pull: they separate
    side_ = 0;
    return 0.0;
  }
  side_ = side;
  return force;
}

double GearBacklash::Commit(double end_position, double) {
  return side_ == 0 ? 0.0 : side_ * half_width_ - end_position;
}

double IwanJoint::Force(const PortPrediction&, double) {
  double f = 0.0;
  for (size_t i = 0; i < k_.size(); ++i) f += k_[i] * z_[i];
  return f;
}

double IwanJoint::Commit(double end_position, double) {
  for (size_t i = 0; i < k_.size(); ++i) {
    const double elastic = k_[i] * (end_position - z_[i]);
    if (std::abs(elastic) > f_[i]) z_[i] = end_position - SignOf(elastic) * f_[i] / k_[i];
  }
  return 0.0;
}

double IwanJoint::JenkinsForce(double displacement) const {
  double f = 0.0;
  for (size_t i = 0; i < k_.size(); ++i) f += k_[i] * (displacement - z_[i]);
  return f;
}

}  // namespace physical_suite
