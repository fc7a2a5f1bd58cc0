// Nonlinear mechanical elements on a collocated port, advanced by the time-domain simulator.
// Each step the simulator holds every element's force constant and tells the element where
// its coordinate would end without its own force and how the end values move per unit force;
// set-valued laws (sticking, gear contact) then become a scalar choice per step, with no
// penalty stiffness and no small steps.
#pragma once

#include <memory>
#include <vector>

namespace physical_suite {

struct PortPrediction {
  double position = 0.0, velocity = 0.0;            // now
  double free_position = 0.0, free_velocity = 0.0;  // at the step's end with this force zero
  double position_gain = 0.0, velocity_gain = 0.0;  // d(end value) / d(force)
};

class NonlinearElement {
 public:
  virtual ~NonlinearElement() = default;
  virtual void Reset() = 0;
  // The generalised force along the port, held over the next step of length dt.
  virtual double Force(const PortPrediction& p, double dt) = 0;
  // Called with the port's coordinate after the step; returns a correction of the coordinate
  // to apply without changing velocities (a contact's position projection), usually 0.
  virtual double Commit(double end_position, double end_velocity) = 0;
  // A linear stiffness standing in for the element when the initial periodic state is
  // computed (a locked gear, a sticking joint); 0 when the element is simply left out.
  virtual double ReferenceStiffness() const { return 0.0; }
};

// Stribeck friction with stiction: while sliding, F(v) = -sign(v) (Fc + (Fs - Fc)
// exp(-(v/vs)^2)); at rest the friction takes whatever value in [-Fs, Fs] keeps the port at
// rest (stick), and breaks away when that is not enough.
class StribeckFriction : public NonlinearElement {
 public:
  StribeckFriction(double coulomb, double static_level, double stribeck_velocity)
      : coulomb_(coulomb), static_(static_level), vs_(stribeck_velocity) {}
  void Reset() override { stuck_ = false; }
  double Force(const PortPrediction& p, double dt) override;
  double Commit(double, double) override { return 0.0; }
  double Sliding(double speed) const;

 private:
  double StickOrBreak(const PortPrediction& p);
  double coulomb_, static_, vs_;
  bool stuck_ = false;
};

// Gear play between a motor and its load: the port coordinate is motor angle minus load angle;
// inside (-b, b) nothing is transmitted; at +-b the teeth are in contact, rigid and plastic
// (the relative velocity is taken to zero within the step of the impact, never reversed, and
// the coordinate projected onto the edge), and separate when the contact force would pull.
class GearBacklash : public NonlinearElement {
 public:
  GearBacklash(double half_width, double locked_stiffness)
      : half_width_(half_width), locked_stiffness_(locked_stiffness) {}
  void Reset() override { side_ = 0; }
  double Force(const PortPrediction& p, double dt) override;
  double Commit(double end_position, double) override;
  double ReferenceStiffness() const override { return locked_stiffness_; }

 private:
  double half_width_, locked_stiffness_;
  int side_ = 0;  // -1, 0 (free), +1
};

// Hysteretic joint of Iwan type (a discrete Preisach model): Jenkins elements (a spring k_i in
// series with a Coulomb slider of threshold F_i) in parallel. The springs' sum is a linear
// stiffness the rig carries itself (Connect); this element adds the sliders' offsets
// sum k_i z_i, updated after each step.
class IwanJoint : public NonlinearElement {
 public:
  IwanJoint(std::vector<double> stiffness, std::vector<double> threshold)
      : k_(std::move(stiffness)), f_(std::move(threshold)), z_(k_.size(), 0.0) {}
  void Reset() override { std::fill(z_.begin(), z_.end(), 0.0); }
  double Force(const PortPrediction& p, double dt) override;
  double Commit(double end_position, double end_velocity) override;
  // The restoring force of the Jenkins elements at a displacement (for tests).
  double JenkinsForce(double displacement) const;

 private:
  std::vector<double> k_, f_, z_;
};

}  // namespace physical_suite
