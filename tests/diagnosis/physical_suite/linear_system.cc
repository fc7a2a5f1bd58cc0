#include "linear_system.h"

#include <algorithm>

#include <unsupported/Eigen/MatrixFunctions>

namespace physical_suite {

Eigen::MatrixXcd StateSpace::Response(double w) const {
  const int n = states();
  Eigen::MatrixXcd sI_minus_A = -A.cast<Complex>();
  sI_minus_A.diagonal().array() += Complex(0.0, w);
  Eigen::MatrixXcd X = sI_minus_A.partialPivLu().solve(B.cast<Complex>());
  if (n == 0) return D.cast<Complex>();
  return C.cast<Complex>() * X + D.cast<Complex>();
}

Eigen::VectorXcd StateSpace::SteadyStatePhasor(double w, const Eigen::VectorXcd& input) const {
  Eigen::MatrixXcd sI_minus_A = -A.cast<Complex>();
  sI_minus_A.diagonal().array() += Complex(0.0, w);
  return sI_minus_A.partialPivLu().solve(B.cast<Complex>() * input);
}

Discretized DiscretizeFirstOrderHold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                     double dt) {
  const int n = static_cast<int>(A.rows());
  const int m = static_cast<int>(B.cols());
  // d/dt [x; u; v] = [[A, B, 0], [0, 0, I/dt], [0, 0, 0]] [x; u; v]: u(t) = u0 + v t/dt.
  Eigen::MatrixXd block = Eigen::MatrixXd::Zero(n + 2 * m, n + 2 * m);
  block.topLeftCorner(n, n) = A * dt;
  block.block(0, n, n, m) = B * dt;
  block.block(n, n + m, m, m) = Eigen::MatrixXd::Identity(m, m);
  const Eigen::MatrixXd E = block.exp();
  return {E.topLeftCorner(n, n), E.block(0, n, n, m), E.block(0, n + m, n, m)};
}

Polynomial Multiply(const Polynomial& a, const Polynomial& b) {
  Polynomial c(a.size() + b.size() - 1, 0.0);
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  return c;
}

Polynomial Add(const Polynomial& a, const Polynomial& b) {
  const size_t n = std::max(a.size(), b.size());
  Polynomial c(n, 0.0);
  for (size_t i = 0; i < a.size(); ++i) c[n - a.size() + i] += a[i];
  for (size_t i = 0; i < b.size(); ++i) c[n - b.size() + i] += b[i];
  return c;
}

Complex Evaluate(const Polynomial& p, Complex s) {
  Complex value = 0.0;
  for (double c : p) value = value * s + c;
  return value;
}

}  // namespace physical_suite
