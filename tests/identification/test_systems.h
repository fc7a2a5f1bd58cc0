// Systems simulated by the tests themselves, independently of the identification module: a
// difference equation, a continuous state-space model integrated by Runge-Kutta, and signals
// written as sums of cosines. Each comes with its analytic frequency response.
#pragma once

#include <cmath>
#include <complex>
#include <functional>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

namespace rdesign::identification::testing {

using cd = std::complex<double>;

// y[n] = sum_i b[i] u[n - i] - sum_{i >= 1} a[i] y[n - i], a[0] = 1; starts at rest.
struct DifferenceEquation {
  std::vector<double> b;
  std::vector<double> a;

  Eigen::VectorXd Filter(const Eigen::VectorXd& u) const {
    Eigen::VectorXd y = Eigen::VectorXd::Zero(u.size());
    for (Eigen::Index n = 0; n < u.size(); ++n) {
      double acc = 0.0;
      for (size_t i = 0; i < b.size() && static_cast<Eigen::Index>(i) <= n; ++i) acc += b[i] * u[n - i];
      for (size_t i = 1; i < a.size() && static_cast<Eigen::Index>(i) <= n; ++i) acc -= a[i] * y[n - i];
      y[n] = acc;
    }
    return y;
  }
  // B(z^-1) / A(z^-1) at z = exp(i omega T).
  cd Response(double omega, double sample_time_s) const {
    const cd z_inv = std::polar(1.0, -omega * sample_time_s);
    cd num = 0.0, den = 0.0, power = 1.0;
    for (size_t i = 0; i < std::max(a.size(), b.size()); ++i) {
      if (i < b.size()) num += b[i] * power;
      if (i < a.size()) den += a[i] * power;
      power *= z_inv;
    }
    return num / den;
  }
};

// A resonance (poles r e^{+-i theta}) with a zero: stable, |H| between about 0.2 and 5.
inline DifferenceEquation Resonance(double r = 0.85, double theta = 0.4) {
  return {{0.3, 0.2, -0.1}, {1.0, -2.0 * r * std::cos(theta), r * r}};
}

// x' = A x + B u(t), y = C x; u continuous in time. Sampled every T with `substeps` RK4 steps.
struct ContinuousSystem {
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  Eigen::RowVectorXd C;

  Eigen::VectorXd Simulate(const std::function<double(double)>& u, double sample_time_s,
                           Eigen::Index samples, int substeps) const {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(A.rows());
    Eigen::VectorXd y(samples);
    const double h = sample_time_s / substeps;
    auto f = [&](double t, const Eigen::VectorXd& s) -> Eigen::VectorXd { return A * s + B * u(t); };
    for (Eigen::Index n = 0; n < samples; ++n) {
      y[n] = C.dot(x);
      for (int j = 0; j < substeps; ++j) {
        const double t = n * sample_time_s + j * h;
        const Eigen::VectorXd k1 = f(t, x);
        const Eigen::VectorXd k2 = f(t + 0.5 * h, x + 0.5 * h * k1);
        const Eigen::VectorXd k3 = f(t + 0.5 * h, x + 0.5 * h * k2);
        const Eigen::VectorXd k4 = f(t + h, x + h * k3);
        x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      }
    }
    return y;
  }
  cd Response(double omega) const {
    const Eigen::MatrixXcd m = cd(0.0, omega) * Eigen::MatrixXcd::Identity(A.rows(), A.cols()) -
                               A.cast<cd>();
    return C.cast<cd>() * m.inverse() * B.cast<cd>();
  }
};

// u(t) = offset + amplitude sum_k cos(2 pi k t / period_s + phi_k) over `lines`.
struct Multisine {
  std::vector<int> lines;
  std::vector<double> phases;
  double period_s = 1.0;
  double amplitude = 1.0;
  double offset = 0.0;

  static Multisine Random(std::vector<int> lines, double period_s, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
    Multisine m;
    m.lines = std::move(lines);
    for (size_t i = 0; i < m.lines.size(); ++i) m.phases.push_back(phase(rng));
    m.period_s = period_s;
    return m;
  }
  double operator()(double t) const {
    double sum = 0.0;
    for (size_t i = 0; i < lines.size(); ++i) {
      sum += std::cos(2.0 * M_PI * lines[i] * t / period_s + phases[i]);
    }
    return offset + amplitude * sum;
  }
  Eigen::VectorXd Sample(double sample_time_s, Eigen::Index samples) const {
    Eigen::VectorXd u(samples);
    for (Eigen::Index n = 0; n < samples; ++n) u[n] = (*this)(n * sample_time_s);
    return u;
  }
};

inline std::vector<int> OddLines(int first, int last) {
  std::vector<int> lines;
  for (int k = first; k <= last; ++k) {
    if (k % 2 == 1) lines.push_back(k);
  }
  return lines;
}

inline Eigen::VectorXd WhiteNoise(Eigen::Index samples, double sd, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sd);
  Eigen::VectorXd v(samples);
  for (Eigen::Index n = 0; n < samples; ++n) v[n] = normal(rng);
  return v;
}

// The DFT sum itself, O(N^2).
inline Eigen::VectorXcd DirectDft(const Eigen::VectorXcd& x) {
  const Eigen::Index n = x.size();
  Eigen::VectorXcd out = Eigen::VectorXcd::Zero(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    for (Eigen::Index j = 0; j < n; ++j) {
      out[k] += x[j] * std::polar(1.0, -2.0 * M_PI * static_cast<double>((k * j) % n) / n);
    }
  }
  return out;
}

}  // namespace rdesign::identification::testing
