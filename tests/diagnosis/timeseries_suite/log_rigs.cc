#include "log_rigs.h"

#include <cmath>

#include "electromechanical.h"
#include "rng.h"
#include "time_domain.h"

namespace timeseries_suite {
namespace {

using physical_suite::AttachedElement;
using physical_suite::ElectroMechanical;
using physical_suite::StateSpace;

// The core: the drive, split into motor and load on a compliant shaft for the resonance.
ElectroMechanical Core(const LogRig& rig) {
  physical_suite::DcDrive drive = rig.plant;
  drive.velocity_output = true;
  ElectroMechanical core = physical_suite::BuildDcDrive(drive);
  if (rig.label == "resonance") {
    const double jm = rig.motor_fraction * drive.J, jl = drive.J - jm;
    const double reduced = jm * jl / drive.J;
    const int motor = physical_suite::SplitMotor(core, 0, jm, rig.motor_fraction * drive.b,
                                                 rig.sensor_on_motor);
    const double k = rig.mode * rig.mode * reduced;
    physical_suite::Connect(core, 0, motor, k, 2.0 * rig.shaft_damping * std::sqrt(k * reduced));
  }
  return core;
}

// A first-order drive v' = (u - v) / lag in front of `ss` (its state appended last).
StateSpace WithLag(const StateSpace& ss, double lag) {
  const int n = ss.states();
  StateSpace out;
  out.A = Eigen::MatrixXd::Zero(n + 1, n + 1);
  out.A.topLeftCorner(n, n) = ss.A;
  out.A.block(0, n, n, 1) = ss.B;
  out.A(n, n) = -1.0 / lag;
  out.B = Eigen::MatrixXd::Zero(n + 1, 1);
  out.B(n, 0) = 1.0 / lag;
  out.C = Eigen::MatrixXd::Zero(ss.outputs(), n + 1);
  out.C.leftCols(n) = ss.C;
  out.D = Eigen::MatrixXd::Zero(ss.outputs(), 1);
  return out;
}

physical_suite::Port Padded(physical_suite::Port port, int states) {
  const auto grow = [states](auto v) {
    auto out = v;
    out.setZero(states);
    out.head(v.size()) = v;
    return out;
  };
  port.force_column = grow(port.force_column);
  port.projection = grow(port.projection);
  port.position_row = grow(port.position_row);
  port.velocity_row = grow(port.velocity_row);
  return port;
}

}  // namespace

double Excitation::At(double t, double amplitude) const {
  double sum = 0.0;
  const double w0 = 2.0 * M_PI / (period * sample_time);
  for (size_t i = 0; i < lines.size(); ++i) sum += std::cos(w0 * lines[i] * t + phases[i]);
  return amplitude / peak * sum;
}

Log SimulateLog(const LogRig& rig, const Excitation& x, double amplitude, int substeps,
                uint64_t noise_seed) {
  const ElectroMechanical core = Core(rig);
  StateSpace ss = core.ToStateSpace();
  std::vector<AttachedElement> elements;
  if (rig.lag > 0.0) ss = WithLag(ss, rig.lag);
  if (rig.label == "coulomb_friction") {
    const physical_suite::Port port =
        Padded(physical_suite::MakePort(core, Eigen::VectorXd::Unit(core.dofs(), 0)), ss.states());
    elements.push_back({port, std::make_shared<physical_suite::StribeckFriction>(
                                  rig.coulomb, rig.stiction, rig.stribeck_velocity)});
  }
  physical_suite::RigSimulator sim(ss, elements);
  const double h = x.sample_time / substeps;
  sim.Start(h, Eigen::VectorXd::Zero(ss.states()));
  const int samples = x.period * x.periods;
  const auto drive = [&](double t) {
    return Eigen::VectorXd::Constant(1, t < rig.delay ? 0.0 : x.At(t - rig.delay, amplitude));
  };
  Log log;
  log.amplitude = amplitude;
  log.u.resize(samples);
  log.y.resize(samples);
  Eigen::VectorXd now = drive(0.0);
  for (int n = 0; n < samples; ++n) {
    const double t = n * x.sample_time;
    log.u[n] = x.At(t, amplitude);
    log.y[n] = sim.Output(now)(0);
    for (int j = 1; j <= substeps; ++j) {
      const Eigen::VectorXd next = drive(t + j * h);
      sim.Step(now, next);
      now = next;
    }
  }
  const double rms = std::sqrt(log.y.squaredNorm() / samples);
  physical_suite::Rng rng(noise_seed);
  for (int n = 0; n < samples; ++n) log.y[n] += rig.noise * rms * rng.Normal();
  return log;
}

}  // namespace timeseries_suite
