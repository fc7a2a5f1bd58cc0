// SISO rational transfer functions and matrices of them, evaluated in the frequency domain.
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>

#include "rdesign/core/polynomial.h"

namespace rdesign {

class TransferFunction {
 public:
  TransferFunction() : num_(Polynomial::Constant(0.0)), den_(Polynomial::Constant(1.0)) {}
  TransferFunction(Polynomial num, Polynomial den) : num_(std::move(num)), den_(std::move(den)) {}

  const Polynomial& num() const { return num_; }
  const Polynomial& den() const { return den_; }

  std::complex<double> operator()(std::complex<double> s) const { return num_(s) / den_(s); }
  std::complex<double> AtFrequency(double omega_rad_s) const {
    return (*this)(std::complex<double>(0.0, omega_rad_s));
  }
  std::vector<std::complex<double>> Poles() const { return den_.Roots(); }
  std::vector<std::complex<double>> Zeros() const { return num_.Roots(); }
  // All poles strictly in the open left half plane.
  bool IsStable() const;
  // All zeros strictly in the open left half plane (a constant numerator qualifies).
  bool IsMinimumPhase() const;
  bool IsProper() const { return num_.degree() <= den_.degree(); }

  TransferFunction operator*(const TransferFunction& other) const;
  TransferFunction operator+(const TransferFunction& other) const;

 private:
  Polynomial num_;
  Polynomial den_;
};

// A rows x cols matrix of SISO transfer functions (outputs x inputs).
class TransferMatrix {
 public:
  TransferMatrix(int rows, int cols) : rows_(rows), cols_(cols), entries_(rows * cols) {}
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  TransferFunction& at(int row, int col) { return entries_[row * cols_ + col]; }
  const TransferFunction& at(int row, int col) const { return entries_[row * cols_ + col]; }
  Eigen::MatrixXcd operator()(std::complex<double> s) const;
  Eigen::MatrixXcd AtFrequency(double omega_rad_s) const {
    return (*this)(std::complex<double>(0.0, omega_rad_s));
  }

 private:
  int rows_;
  int cols_;
  std::vector<TransferFunction> entries_;
};

// Largest singular value.
double SigmaMax(const Eigen::MatrixXcd& matrix);

}  // namespace rdesign
