#include "rig.h"

#include <stdexcept>

namespace physical_suite {

Eigen::MatrixXcd Rig::LinearResponse(double w) const {
  const int m = core.inputs();
  const Eigen::MatrixXcd G = core.Response(w);
  Eigen::MatrixXcd H(core.outputs(), m);
  for (int j = 0; j < m; ++j) {
    Eigen::VectorXcd u = Eigen::VectorXcd::Unit(m, j);
    for (const auto& block : input_chain) u = block->Apply(w, u);
    Eigen::VectorXcd y = G * u;
    for (const auto& block : output_chain) y = block->Apply(w, y);
    H.col(j) = y;
  }
  return H;
}

namespace {

Eigen::MatrixXcd DigitalResponse(const Rig& rig, double w) {
  const Rig::Digital& d = *rig.digital;
  const double ws = 2.0 * M_PI / d.sample_time;
  Eigen::MatrixXcd H = Eigen::MatrixXcd::Zero(rig.core.outputs(), rig.core.inputs());
  for (int k = -d.alias_terms; k <= d.alias_terms; ++k) {
    const double nu = w + k * ws;
    const Complex jnu(0.0, nu);
    const Complex hold = (1.0 - std::exp(-jnu * d.sample_time)) / jnu *
                         std::exp(-jnu * d.computation_delay);
    H += rig.LinearResponse(nu) * hold;
  }
  return H / d.sample_time;
}

}  // namespace

std::vector<Eigen::MatrixXcd> Rig::Measure(const std::vector<double>& w, double amplitude) const {
  const int m = core.inputs(), p = core.outputs();
  std::vector<Eigen::MatrixXcd> H;
  H.reserve(w.size());
  if (digital && !linear_core())
    throw std::logic_error("Rig: a digital measurement needs a linear core");
  std::unique_ptr<RigSimulator> sim;
  if (!linear_core()) {
    std::vector<AttachedElement> attached;
    for (const auto& e : elements) {
      // Dofs added after an element was attached (a second split) come last: pad with zeros.
      Eigen::VectorXd d = Eigen::VectorXd::Zero(core.dofs());
      d.head(e.direction.size()) = e.direction;
      attached.push_back({MakePort(core, d), e.element});
    }
    sim = std::make_unique<RigSimulator>(core.ToStateSpace(), std::move(attached));
  }
  for (double wk : w) {
    if (digital) {
      H.push_back(DigitalResponse(*this, wk));
      continue;
    }
    Eigen::MatrixXcd G;
    if (linear_core()) G = core.Response(wk);
    Eigen::MatrixXcd Hk(p, m);
    for (int j = 0; j < m; ++j) {
      Eigen::VectorXcd u = Eigen::VectorXcd::Zero(m);
      u(j) = amplitude;
      for (const auto& block : input_chain) u = block->Apply(wk, u);
      Eigen::VectorXcd y = linear_core() ? Eigen::VectorXcd(G * u) : SineDwell(*sim, wk, u, dwell);
      for (const auto& block : output_chain) y = block->Apply(wk, y);
      Hk.col(j) = y / amplitude;
    }
    H.push_back(Hk);
  }
  return H;
}

}  // namespace physical_suite
