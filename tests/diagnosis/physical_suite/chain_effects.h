// Effects that act on the signals entering or leaving a rig's core (drives, amplifiers,
// sensors, the digital controller), each modelled from its own physics. A block maps the
// phasors of its channels at frequency w; linear blocks are a complex matrix, the rate-limited
// drive is simulated in the time domain.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Dense>

#include "linear_system.h"

namespace physical_suite {

class ChainBlock {
 public:
  virtual ~ChainBlock() = default;
  virtual Eigen::VectorXcd Apply(double w, const Eigen::VectorXcd& in) const = 0;
};

// A scalar factor f(jw) on selected channels (all others pass).
class ScalarOnChannels : public ChainBlock {
 public:
  explicit ScalarOnChannels(std::vector<int> channels) : channels_(std::move(channels)) {}
  Eigen::VectorXcd Apply(double w, const Eigen::VectorXcd& in) const override;
  virtual Complex Factor(double w) const = 0;

 private:
  std::vector<int> channels_;
};

// Transport delay T (a fieldbus or a network in the signal path): e^{-jwT}.
class TransportDelay : public ScalarOnChannels {
 public:
  TransportDelay(std::vector<int> ch, double delay) : ScalarOnChannels(std::move(ch)), T_(delay) {}
  Complex Factor(double w) const override;

 private:
  double T_;
};

// A digital drive command: sampled every Ts, held (zero-order hold) and applied t_c after the
// sample (computation delay). The first harmonic of the held staircase of a sampled sine:
// e^{-jw t_c} (1 - e^{-jw Ts}) / (jw Ts), exactly.
class SampledDataHold : public ScalarOnChannels {
 public:
  SampledDataHold(std::vector<int> ch, double sample_time, double computation_delay)
      : ScalarOnChannels(std::move(ch)), Ts_(sample_time), tc_(computation_delay) {}
  Complex Factor(double w) const override;

 private:
  double Ts_, tc_;
};

// A drive's current loop: an RL armature under a PI controller tuned by pole-zero
// cancellation (Ki/Kp = R/L), so i/i_ref = 1/(tau s + 1) exactly, tau = L/Kp.
class FirstOrderDrive : public ScalarOnChannels {
 public:
  FirstOrderDrive(std::vector<int> ch, double time_constant)
      : ScalarOnChannels(std::move(ch)), tau_(time_constant) {}
  Complex Factor(double w) const override;

 private:
  double tau_;
};

// A spring-mass element between a commanded and a delivered coordinate: an actuator's
// position servo (stiffness k, moving mass m, damping c on the mass) or a sensor on a
// compliant mount (an encoder disc on a flexible coupling): m x'' + c x' + k (x - u) = 0, so
// x/u = wn^2 / (s^2 + 2 zeta wn s + wn^2), wn = sqrt(k/m), zeta = c / (2 sqrt(k m)).
class SpringMassFilter : public ScalarOnChannels {
 public:
  SpringMassFilter(std::vector<int> ch, double natural_frequency, double damping_ratio)
      : ScalarOnChannels(std::move(ch)), wn_(natural_frequency), zeta_(damping_ratio) {}
  Complex Factor(double w) const override;

 private:
  double wn_, zeta_;
};

class StaticGain : public ScalarOnChannels {
 public:
  StaticGain(std::vector<int> ch, double factor) : ScalarOnChannels(std::move(ch)), k_(factor) {}
  Complex Factor(double) const override { return k_; }

 private:
  double k_;
};

// Static crosstalk between channels: out = (I + C) in (C with zero diagonal).
class Crosstalk : public ChainBlock {
 public:
  explicit Crosstalk(Eigen::MatrixXd coupling) : C_(std::move(coupling)) {}
  Eigen::VectorXcd Apply(double w, const Eigen::VectorXcd& in) const override;

 private:
  Eigen::MatrixXd C_;
};

// --- Effects outside the diagnoser's library (labelled not_explainable) ---

// A diffusion-type (eddy-current / skin-effect) element with a constant-phase region:
// (1 + jw/wc)^-alpha, 0 < alpha < 1: slope -20 alpha dB/dec and phase -90 alpha deg above wc.
class FractionalLag : public ScalarOnChannels {
 public:
  FractionalLag(std::vector<int> ch, double corner, double order)
      : ScalarOnChannels(std::move(ch)), wc_(corner), alpha_(order) {}
  Complex Factor(double w) const override;

 private:
  double wc_, alpha_;
};

// A DC-blocking (AC-coupled) signal conditioner, a first-order high pass jw / (jw + eps): on a
// position signal it makes the plant's integrator look leaky (pole shifted from 0 to -eps).
class AcCoupling : public ScalarOnChannels {
 public:
  AcCoupling(std::vector<int> ch, double corner) : ScalarOnChannels(std::move(ch)), eps_(corner) {}
  Complex Factor(double w) const override;

 private:
  double eps_;
};

// A drive's configured notch filter (zeros lightly damped, poles well damped: a dip without a
// resonance) in series with a lag-lead network whose gain steps up by w2/w1 between w1 and w2.
class NotchAndGainStep : public ScalarOnChannels {
 public:
  NotchAndGainStep(std::vector<int> ch, double notch_frequency, double zero_damping,
                   double pole_damping, double w1, double w2)
      : ScalarOnChannels(std::move(ch)), wn_(notch_frequency), zz_(zero_damping),
        zp_(pole_damping), w1_(w1), w2_(w2) {}
  Complex Factor(double w) const override;

 private:
  double wn_, zz_, zp_, w1_, w2_;
};

// A non-collocated sensor's right-half-plane zero: the all-pass (1 - s/z) / (1 + s/z) (flat
// gain, phase falling to -180 deg, unlike a delay's unbounded fall).
class NonMinimumPhaseZero : public ScalarOnChannels {
 public:
  NonMinimumPhaseZero(std::vector<int> ch, double zero) : ScalarOnChannels(std::move(ch)), z_(zero) {}
  Complex Factor(double w) const override;

 private:
  double z_;
};

// A first-order drive whose output slews at most at `rate` (units/s):
// dx/dt = clamp((u - x)/tau, -rate, rate). Simulated per channel (sine dwell) when the rate
// can be reached; linear (FirstOrderDrive) below it.
class RateLimitedDrive : public ChainBlock {
 public:
  RateLimitedDrive(std::vector<int> ch, double time_constant, double rate)
      : channels_(std::move(ch)), tau_(time_constant), rate_(rate) {}
  Eigen::VectorXcd Apply(double w, const Eigen::VectorXcd& in) const override;
  // First harmonic of x over that of u = amplitude cos(wt).
  Complex DescribingFunction(double w, double amplitude) const;

 private:
  std::vector<int> channels_;
  double tau_, rate_;
};

}  // namespace physical_suite
