#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>

#include "rdesign/diagnosis/nominal.h"
#include "rdesign/rig/rig.h"

namespace rdesign::diagnosis {

StatusOr<std::vector<std::complex<double>>> ClosedLoopPoles(const TransferMatrix& plant,
                                                            const TransferMatrix& controller) {
  auto p = rig::Realize(plant);
  if (!p.ok()) return InvalidArgument("nominal", "plant " + p.status().message());
  auto c = rig::Realize(controller);
  if (!c.ok()) return InvalidArgument("controller", c.status().message());
  auto finite = [](const rig::StateSpace& x) {
    return x.a.allFinite() && x.b.allFinite() && x.c.allFinite() && x.d.allFinite();
  };
  if (!finite(*p)) return InvalidArgument("nominal", "the plant's realisation is not finite");
  if (!finite(*c)) {
    return InvalidArgument("controller", "its realisation is not finite (coefficients out of "
                                         "range, e.g. a huge gain over a tiny leading coefficient)");
  }
  // u = C_c x_c + D_c e and e = r - (C_p x_p + D_p u), so (I + D_c D_p) u = C_c x_c - D_c C_p x_p
  // with r = 0.
  const Eigen::MatrixXd well_posed =
      Eigen::MatrixXd::Identity(plant.cols(), plant.cols()) + c->d * p->d;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(well_posed);
  if (!lu.isInvertible()) {
    return InvalidArgument("controller",
                           "the loop is not well posed: I + D_c D_p is singular (the direct "
                           "feedthroughs cancel)");
  }
  const Eigen::MatrixXd u_from_plant = -lu.solve(c->d * p->c);
  const Eigen::MatrixXd u_from_controller = lu.solve(c->c);
  const Eigen::MatrixXd e_from_plant = -(p->c + p->d * u_from_plant);
  const Eigen::MatrixXd e_from_controller = -(p->d * u_from_controller);
  const int np = p->states();
  const int nc = c->states();
  if (np + nc == 0) return std::vector<std::complex<double>>{};
  Eigen::MatrixXd a(np + nc, np + nc);
  a.topLeftCorner(np, np) = p->a + p->b * u_from_plant;
  a.topRightCorner(np, nc) = p->b * u_from_controller;
  a.bottomLeftCorner(nc, np) = c->b * e_from_plant;
  a.bottomRightCorner(nc, nc) = c->a + c->b * e_from_controller;
  Eigen::EigenSolver<Eigen::MatrixXd> solver(a, false);
  if (solver.info() != Eigen::Success) {
    return InvalidArgument("controller", "the closed-loop eigenvalues did not converge");
  }
  const Eigen::VectorXcd values = solver.eigenvalues();
  return std::vector<std::complex<double>>(values.data(), values.data() + values.size());
}

bool AllPolesStable(const std::vector<std::complex<double>>& poles) {
  for (const auto& pole : poles) {
    if (!(pole.real() < -1e-9 * (1.0 + std::abs(pole)))) return false;
  }
  return true;
}

}  // namespace rdesign::diagnosis
