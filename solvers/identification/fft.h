// Discrete Fourier transforms of any length: Eigen's FFT (kissfft: radix 2, 3, 4, 5 and a
// generic butterfly) for lengths whose prime factors are small, Bluestein's chirp-z through a
// fast length otherwise (a generic butterfly costs O(p) per sample for a prime factor p).
#pragma once

#include <complex>
#include <map>
#include <vector>

#include <Eigen/Core>
#include <unsupported/Eigen/FFT>

namespace rdesign::identification::internal {

// X[k] = sum_n x[n] exp(-2 pi i k n / N). Holds plans: one per thread of work, never shared.
class Dft {
 public:
  Eigen::VectorXcd Forward(const Eigen::VectorXcd& x);
  // Zero-padded to `length` (>= x.size()).
  Eigen::VectorXcd ForwardReal(const Eigen::VectorXd& x, Eigen::Index length);
  // x[n] = (1 / N) sum_k X[k] exp(+2 pi i k n / N).
  Eigen::VectorXcd Inverse(const Eigen::VectorXcd& spectrum);

 private:
  Eigen::VectorXcd Bluestein(const Eigen::VectorXcd& x);
  Eigen::VectorXcd FastForward(const Eigen::VectorXcd& x);

  Eigen::FFT<double> fft_;
  struct Chirp {
    Eigen::VectorXcd w;           // exp(-i pi n^2 / N), n < N
    Eigen::VectorXcd kernel_dft;  // DFT of the conjugate chirp, wrapped, at the fast length
  };
  std::map<Eigen::Index, Chirp> chirps_;
};

// The smallest 2^a 3^b 5^c >= n, and the largest <= n (n >= 1).
Eigen::Index NextFastLength(Eigen::Index n);
Eigen::Index LargestFastLengthAtMost(Eigen::Index n);

}  // namespace rdesign::identification::internal
