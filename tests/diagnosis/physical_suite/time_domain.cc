#include "time_domain.h"

#include <algorithm>
#include <cmath>

namespace physical_suite {

RigSimulator::RigSimulator(StateSpace linear, std::vector<AttachedElement> elements)
    : linear_(std::move(linear)), elements_(std::move(elements)) {
  x_ = Eigen::VectorXd::Zero(linear_.states());
}

void RigSimulator::Start(double dt, const Eigen::VectorXd& x0) {
  if (dt != dt_) {
    const int n = linear_.states(), m = linear_.inputs(), e = static_cast<int>(elements_.size());
    Eigen::MatrixXd B(n, m + e);
    B.leftCols(m) = linear_.B;
    for (int k = 0; k < e; ++k) B.col(m + k) = elements_[k].port.force_column;
    const Discretized d = DiscretizeFirstOrderHold(linear_.A, B, dt);
    step_ = {d.Phi, d.Gamma0.leftCols(m), d.Gamma1.leftCols(m)};
    force_gamma_ = d.Gamma0.rightCols(e);
    dt_ = dt;
  }
  x_ = x0;
  for (auto& e : elements_) e.element->Reset();
}

void RigSimulator::Step(const Eigen::VectorXd& u_now, const Eigen::VectorXd& u_next) {
  const Eigen::VectorXd free = step_.Phi * x_ + step_.Gamma0 * u_now + step_.Gamma1 * (u_next - u_now);
  const int e = static_cast<int>(elements_.size());
  Eigen::VectorXd forces = Eigen::VectorXd::Zero(e);
  // Coupled elements (both legs' friction) settle in two Gauss-Seidel passes.
  const int passes = e > 1 ? 2 : 1;
  for (int pass = 0; pass < passes; ++pass) {
    for (int k = 0; k < e; ++k) {
      const Port& port = elements_[k].port;
      forces(k) = 0.0;
      const Eigen::VectorXd without = free + force_gamma_ * forces;
      PortPrediction p;
      p.position = port.position_row * x_;
      p.velocity = port.velocity_row * x_;
      p.free_position = port.position_row * without;
      p.free_velocity = port.velocity_row * without;
      p.position_gain = port.position_row * force_gamma_.col(k);
      p.velocity_gain = port.velocity_row * force_gamma_.col(k);
      forces(k) = elements_[k].element->Force(p, dt_);
    }
  }
  x_ = free + force_gamma_ * forces;
  for (auto& el : elements_) {
    const double correction = el.element->Commit(el.port.position_row * x_, el.port.velocity_row * x_);
    if (correction != 0.0) x_ += el.port.projection * correction;
  }
}

StateSpace RigSimulator::ReferenceLinear() const {
  StateSpace ref = linear_;
  for (const auto& el : elements_)
    ref.A -= el.element->ReferenceStiffness() * el.port.force_column * el.port.position_row;
  return ref;
}

Complex FirstHarmonic(const std::vector<double>& t, const std::vector<double>& y, double w) {
  // Basis: constant, ramp, and harmonics 1..7 (the higher harmonics of a nonlinear response
  // would otherwise leak through the ramp, which is not orthogonal to sin(wt)).
  constexpr int kHarmonics = 7, kBasis = 2 + 2 * kHarmonics;
  Eigen::Matrix<double, kBasis, kBasis> normal = Eigen::Matrix<double, kBasis, kBasis>::Zero();
  Eigen::Matrix<double, kBasis, 1> rhs = Eigen::Matrix<double, kBasis, 1>::Zero();
  const double t0 = t.front(), span = t.back() - t.front();
  Eigen::Matrix<double, kBasis, 1> phi;
  for (size_t k = 0; k < t.size(); ++k) {
    phi(0) = 1.0;
    phi(1) = (t[k] - t0) / span;
    for (int h = 1; h <= kHarmonics; ++h) {
      phi(2 * h) = std::cos(h * w * t[k]);
      phi(2 * h + 1) = std::sin(h * w * t[k]);
    }
    normal += phi * phi.transpose();
    rhs += phi * y[k];
  }
  const Eigen::Matrix<double, kBasis, 1> c = normal.ldlt().solve(rhs);
  return {c(2), -c(3)};
}

Eigen::VectorXcd SineDwell(RigSimulator& sim, double w, const Eigen::VectorXcd& input_phasor,
                           const DwellOptions& options) {
  const double period = 2.0 * M_PI / w;
  int steps = options.steps_per_period;
  if (options.max_step > 0.0)
    steps = std::max(steps, static_cast<int>(std::ceil(period / options.max_step)));
  const double dt = period / steps;
  const Eigen::VectorXd x0 = sim.ReferenceLinear().SteadyStatePhasor(w, input_phasor).real();
  sim.Start(dt, x0);
  auto input = [&](double t) -> Eigen::VectorXd {
    return (input_phasor * std::exp(Complex(0.0, w * t))).real();
  };
  const int settle = options.settle_periods * steps;
  const int total = settle + options.measure_periods * steps;
  const int p = sim.linear().outputs();
  std::vector<double> times;
  std::vector<std::vector<double>> outputs(p);
  times.reserve(total - settle + 1);
  Eigen::VectorXd u_now = input(0.0);
  for (int k = 0; k < total; ++k) {
    const Eigen::VectorXd u_next = input((k + 1) * dt);
    sim.Step(u_now, u_next);
    u_now = u_next;
    if (k + 1 >= settle) {
      times.push_back((k + 1) * dt);
      const Eigen::VectorXd y = sim.Output(u_now);
      for (int i = 0; i < p; ++i) outputs[i].push_back(y(i));
    }
  }
  // One sample per step over whole periods: drop the duplicate end point of the window.
  times.pop_back();
  Eigen::VectorXcd Y(p);
  for (int i = 0; i < p; ++i) {
    outputs[i].pop_back();
    Y(i) = FirstHarmonic(times, outputs[i], w);
  }
  return Y;
}

}  // namespace physical_suite
