// A small deterministic random number generator of the suite's own (splitmix64 with its own
// uniform, normal and Student-t transforms), so that a seed gives the same cases on every
// platform and nothing depends on the standard library's distributions.
#pragma once

#include <cmath>
#include <cstdint>

namespace physical_suite {

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}

  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // An independent stream for a sub-task (a case, an effect), so adding draws in one place does
  // not shift every later case.
  Rng Fork(uint64_t stream) {
    Rng mixer(state_ ^ (0xD1B54A32D192ED03ull * (stream + 1)));
    return Rng(mixer.Next());
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double LogUniform(double lo, double hi) {
    return std::exp(Uniform(std::log(lo), std::log(hi)));
  }
  int Index(int n) { return static_cast<int>(Uniform() * n); }
  bool Bernoulli(double p) { return Uniform() < p; }
  double Sign() { return Bernoulli(0.5) ? 1.0 : -1.0; }
  // Standard normal by the Box-Muller transform (both values used).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = 0.0;
    while (u1 <= 0.0) u1 = Uniform();
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }
  // Student-t with an integer number of degrees of freedom (> 2), scaled to unit variance.
  double StudentT(int dof) {
    double chi2 = 0.0;
    for (int k = 0; k < dof; ++k) {
      const double z = Normal();
      chi2 += z * z;
    }
    const double t = Normal() / std::sqrt(chi2 / dof);
    return t * std::sqrt((dof - 2.0) / dof);
  }

 private:
  uint64_t state_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace physical_suite
