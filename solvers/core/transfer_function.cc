#include "rdesign/core/transfer_function.h"

#include <Eigen/SVD>

namespace rdesign {
namespace {
bool AllInOpenLeftHalfPlane(const std::vector<std::complex<double>>& roots) {
  for (const auto& r : roots) {
    if (!(r.real() < 0.0)) return false;
  }
  return true;
}
}  // namespace

bool TransferFunction::IsStable() const { return AllInOpenLeftHalfPlane(Poles()); }
bool TransferFunction::IsMinimumPhase() const { return AllInOpenLeftHalfPlane(Zeros()); }

TransferFunction TransferFunction::operator*(const TransferFunction& other) const {
  return TransferFunction(num_ * other.num_, den_ * other.den_);
}

TransferFunction TransferFunction::operator+(const TransferFunction& other) const {
  return TransferFunction(num_ * other.den_ + other.num_ * den_, den_ * other.den_);
}

Eigen::MatrixXcd TransferMatrix::operator()(std::complex<double> s) const {
  Eigen::MatrixXcd value(rows_, cols_);
  for (int i = 0; i < rows_; ++i) {
    for (int j = 0; j < cols_; ++j) value(i, j) = at(i, j)(s);
  }
  return value;
}

double SigmaMax(const Eigen::MatrixXcd& matrix) {
  if (matrix.size() == 0) return 0.0;
  if (matrix.rows() == 1 || matrix.cols() == 1) return matrix.norm();
  Eigen::JacobiSVD<Eigen::MatrixXcd> svd(matrix);
  return svd.singularValues()[0];
}

}  // namespace rdesign
