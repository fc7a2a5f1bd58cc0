#include "rdesign/core/polynomial.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace rdesign {
namespace {
Eigen::VectorXd StripLeadingZeros(const Eigen::VectorXd& c) {
  Eigen::Index first = 0;
  while (first + 1 < c.size() && c[first] == 0.0) ++first;
  if (c.size() == 0) return Eigen::VectorXd::Zero(1);
  return c.segment(first, c.size() - first);
}
}  // namespace

Polynomial::Polynomial(Eigen::VectorXd descending)
    : coefficients_(StripLeadingZeros(descending)) {}

Polynomial::Polynomial(const std::vector<double>& descending)
    : Polynomial(Eigen::Map<const Eigen::VectorXd>(descending.data(),
                                                   static_cast<Eigen::Index>(descending.size()))) {}

Polynomial Polynomial::Constant(double value) {
  Eigen::VectorXd c(1);
  c[0] = value;
  return Polynomial(c);
}

Polynomial Polynomial::FromRoots(const std::vector<std::complex<double>>& roots) {
  // Multiply complex factors, then take the real part; conjugate pairs make it real.
  std::vector<std::complex<double>> c{1.0};
  for (const auto& root : roots) {
    std::vector<std::complex<double>> next(c.size() + 1, 0.0);
    for (size_t i = 0; i < c.size(); ++i) {
      next[i] += c[i];
      next[i + 1] -= c[i] * root;
    }
    c = std::move(next);
  }
  Eigen::VectorXd real(c.size());
  double scale = 0.0;
  for (const auto& v : c) scale = std::max(scale, std::abs(v));
  for (size_t i = 0; i < c.size(); ++i) {
    assert(std::abs(c[i].imag()) <= 1e-9 * std::max(1.0, scale) &&
           "FromRoots needs complex roots in conjugate pairs");
    real[static_cast<Eigen::Index>(i)] = c[i].real();
  }
  return Polynomial(real);
}

std::vector<double> Polynomial::ToVector() const {
  return std::vector<double>(coefficients_.data(), coefficients_.data() + coefficients_.size());
}

std::complex<double> Polynomial::operator()(std::complex<double> s) const {
  std::complex<double> value = 0.0;
  for (Eigen::Index i = 0; i < coefficients_.size(); ++i) value = value * s + coefficients_[i];
  return value;
}

double Polynomial::operator()(double s) const {
  double value = 0.0;
  for (Eigen::Index i = 0; i < coefficients_.size(); ++i) value = value * s + coefficients_[i];
  return value;
}

Polynomial Polynomial::Derivative() const {
  const int n = degree();
  if (n == 0) return Constant(0.0);
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) d[i] = coefficients_[i] * (n - i);
  return Polynomial(d);
}

std::vector<std::complex<double>> Polynomial::Roots() const {
  const int n = degree();
  std::vector<std::complex<double>> roots;
  if (n <= 0) return roots;
  // Zero roots are split off exactly; the companion matrix handles the rest.
  int trailing_zeros = 0;
  while (trailing_zeros < n && coefficients_[n - trailing_zeros] == 0.0) ++trailing_zeros;
  const int m = n - trailing_zeros;
  if (m > 0) {
    Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(m, m);
    for (int j = 0; j < m; ++j) companion(0, j) = -coefficients_[j + 1] / coefficients_[0];
    for (int i = 1; i < m; ++i) companion(i, i - 1) = 1.0;
    Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, /*computeEigenvectors=*/false);
    for (int i = 0; i < m; ++i) roots.push_back(solver.eigenvalues()[i]);
  }
  for (int i = 0; i < trailing_zeros; ++i) roots.emplace_back(0.0, 0.0);
  return roots;
}

Polynomial Polynomial::operator+(const Polynomial& other) const {
  const Eigen::Index n = std::max(coefficients_.size(), other.coefficients_.size());
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(n);
  sum.tail(coefficients_.size()) += coefficients_;
  sum.tail(other.coefficients_.size()) += other.coefficients_;
  return Polynomial(sum);
}

Polynomial Polynomial::operator-(const Polynomial& other) const { return *this + other * -1.0; }

Polynomial Polynomial::operator*(const Polynomial& other) const {
  const Eigen::Index n = coefficients_.size() + other.coefficients_.size() - 1;
  Eigen::VectorXd product = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < coefficients_.size(); ++i) {
    for (Eigen::Index j = 0; j < other.coefficients_.size(); ++j) {
      product[i + j] += coefficients_[i] * other.coefficients_[j];
    }
  }
  return Polynomial(product);
}

Polynomial Polynomial::operator*(double scale) const { return Polynomial(coefficients_ * scale); }

}  // namespace rdesign
