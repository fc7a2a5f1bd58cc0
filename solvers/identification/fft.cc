#include "identification/fft.h"

#include <cmath>

namespace rdesign::identification::internal {
namespace {

using cd = std::complex<double>;

bool IsFast(Eigen::Index n) {
  for (int p : {2, 3, 5}) {
    while (n % p == 0) n /= p;
  }
  return n == 1;
}

Eigen::Index LargestPrimeFactor(Eigen::Index n) {
  Eigen::Index largest = 1;
  for (Eigen::Index p = 2; p * p <= n; ++p) {
    while (n % p == 0) {
      largest = p;
      n /= p;
    }
  }
  return n > 1 ? n : largest;
}

// Above this prime factor kissfft's generic butterfly costs more than Bluestein's three
// transforms of about twice the length.
constexpr Eigen::Index kLargestDirectPrime = 61;

}  // namespace

Eigen::Index NextFastLength(Eigen::Index n) {
  while (!IsFast(n)) ++n;
  return n;
}

Eigen::Index LargestFastLengthAtMost(Eigen::Index n) {
  while (n > 1 && !IsFast(n)) --n;
  return n;
}

Eigen::VectorXcd Dft::FastForward(const Eigen::VectorXcd& x) {
  Eigen::VectorXcd out(x.size());
  fft_.fwd(out, x);
  return out;
}

Eigen::VectorXcd Dft::Forward(const Eigen::VectorXcd& x) {
  if (x.size() <= 1) return x;
  if (LargestPrimeFactor(x.size()) <= kLargestDirectPrime) return FastForward(x);
  return Bluestein(x);
}

Eigen::VectorXcd Dft::ForwardReal(const Eigen::VectorXd& x, Eigen::Index length) {
  Eigen::VectorXcd padded = Eigen::VectorXcd::Zero(length);
  padded.head(x.size()) = x.cast<cd>();
  return Forward(padded);
}

Eigen::VectorXcd Dft::Inverse(const Eigen::VectorXcd& spectrum) {
  const Eigen::Index n = spectrum.size();
  if (n <= 1) return spectrum;
  // conj(DFT(conj(X))) / N: the forward path (and its Bluestein branch) serves both ways.
  Eigen::VectorXcd out = Forward(spectrum.conjugate()).conjugate();
  return out / static_cast<double>(n);
}

// X[k] = w[k] sum_n (x[n] w[n]) conj(w[k - n]), w[n] = exp(-i pi n^2 / N): a convolution with
// the conjugate chirp, done by fast transforms of length >= 2 N - 1.
Eigen::VectorXcd Dft::Bluestein(const Eigen::VectorXcd& x) {
  const Eigen::Index n = x.size();
  auto found = chirps_.find(n);
  if (found == chirps_.end()) {
    const Eigen::Index m = NextFastLength(2 * n - 1);
    Chirp chirp;
    chirp.w.resize(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      // k^2 mod 2N keeps the angle exact for long transforms.
      const long long r = static_cast<long long>((static_cast<__int128>(k) * k) % (2 * n));
      chirp.w[k] = std::polar(1.0, -M_PI * static_cast<double>(r) / static_cast<double>(n));
    }
    Eigen::VectorXcd kernel = Eigen::VectorXcd::Zero(m);
    kernel[0] = std::conj(chirp.w[0]);
    for (Eigen::Index k = 1; k < n; ++k) {
      kernel[k] = std::conj(chirp.w[k]);
      kernel[m - k] = std::conj(chirp.w[k]);
    }
    chirp.kernel_dft = FastForward(kernel);
    found = chirps_.emplace(n, std::move(chirp)).first;
  }
  const Chirp& chirp = found->second;
  const Eigen::Index m = chirp.kernel_dft.size();
  Eigen::VectorXcd a = Eigen::VectorXcd::Zero(m);
  a.head(n) = x.cwiseProduct(chirp.w);
  Eigen::VectorXcd product = FastForward(a).cwiseProduct(chirp.kernel_dft);
  Eigen::VectorXcd convolution(m);
  fft_.inv(convolution, product);  // scaled by 1 / m
  return convolution.head(n).cwiseProduct(chirp.w);
}

}  // namespace rdesign::identification::internal
