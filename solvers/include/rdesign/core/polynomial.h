// Real polynomials with coefficients in descending powers of s (the convention of every JSON
// request and result: [a_n, ..., a_1, a_0]).
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>

namespace rdesign {

class Polynomial {
 public:
  Polynomial() : coefficients_(1) { coefficients_[0] = 0.0; }
  // Leading zeros are stripped (a zero polynomial keeps one coefficient).
  explicit Polynomial(Eigen::VectorXd descending);
  explicit Polynomial(const std::vector<double>& descending);

  static Polynomial Constant(double value);
  // prod (s - root); complex roots must come in conjugate pairs (checked to 1e-9 relative).
  static Polynomial FromRoots(const std::vector<std::complex<double>>& roots);

  int degree() const { return static_cast<int>(coefficients_.size()) - 1; }
  const Eigen::VectorXd& descending() const { return coefficients_; }
  std::vector<double> ToVector() const;
  double leading() const { return coefficients_[0]; }
  bool IsZero() const { return coefficients_.size() == 1 && coefficients_[0] == 0.0; }

  // Horner evaluation.
  std::complex<double> operator()(std::complex<double> s) const;
  double operator()(double s) const;

  Polynomial Derivative() const;
  // Roots from the eigenvalues of the companion matrix (balanced by Eigen).
  std::vector<std::complex<double>> Roots() const;

  Polynomial operator+(const Polynomial& other) const;
  Polynomial operator-(const Polynomial& other) const;
  Polynomial operator*(const Polynomial& other) const;
  Polynomial operator*(double scale) const;

 private:
  Eigen::VectorXd coefficients_;
};

}  // namespace rdesign
