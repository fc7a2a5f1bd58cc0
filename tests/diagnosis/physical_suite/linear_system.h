// Continuous-time linear systems: state space, frequency response, exact discretisation with
// first-order-hold inputs, and polynomial transfer functions.
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Dense>

namespace physical_suite {

using Complex = std::complex<double>;

struct StateSpace {
  Eigen::MatrixXd A, B, C, D;
  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  int outputs() const { return static_cast<int>(C.rows()); }
  // C (jw I - A)^-1 B + D.
  Eigen::MatrixXcd Response(double w) const;
  // The state phasor X of the periodic steady state x(t) = Re(X e^{jwt}) under u = Re(U e^{jwt}).
  Eigen::VectorXcd SteadyStatePhasor(double w, const Eigen::VectorXcd& input) const;
};

// x(t+dt) = Phi x(t) + Gamma0 u(t) + Gamma1 (u(t+dt) - u(t)) for an input that is linear over
// the step (first-order hold); Gamma0 alone is the zero-order-hold input matrix. Computed
// exactly from one block matrix exponential (Van Loan), so stiff parts (a current loop, a
// finite-element beam's high modes) need no small steps.
struct Discretized {
  Eigen::MatrixXd Phi, Gamma0, Gamma1;
};
Discretized DiscretizeFirstOrderHold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                     double dt);

// Polynomials in descending powers of s.
using Polynomial = std::vector<double>;
Polynomial Multiply(const Polynomial& a, const Polynomial& b);
Polynomial Add(const Polynomial& a, const Polynomial& b);
Complex Evaluate(const Polynomial& p, Complex s);

struct TransferFunction {
  Polynomial num, den;
  Complex Response(double w) const { return Evaluate(num, {0.0, w}) / Evaluate(den, {0.0, w}); }
};

}  // namespace physical_suite
