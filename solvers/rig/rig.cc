#include "rdesign/rig/rig.h"

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <unsupported/Eigen/MatrixFunctions>

namespace rdesign::rig {
namespace {
constexpr double kPi = 3.14159265358979323846;
using cd = std::complex<double>;
}  // namespace

uint64_t RigRandom::Next() {
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
double RigRandom::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
double RigRandom::Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
double RigRandom::LogUniform(double lo, double hi) {
  return std::exp(Uniform(std::log(lo), std::log(hi)));
}
double RigRandom::Normal() {
  double u1 = Uniform();
  while (u1 <= 0.0) u1 = Uniform();
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

Status RigOptions::Validate() const {
  if (frequencies_rad_s.size() < 2) return InvalidArgument("frequencies_rad_s", "needs >= 2");
  for (size_t i = 0; i < frequencies_rad_s.size(); ++i) {
    if (!(frequencies_rad_s[i] > 0.0) ||
        (i > 0 && !(frequencies_rad_s[i] > frequencies_rad_s[i - 1]))) {
      return InvalidArgument("frequencies_rad_s[" + std::to_string(i) + "]",
                             "must be > 0 and increasing");
    }
  }
  if (amplitudes.empty()) return InvalidArgument("amplitudes", "needs >= 1");
  for (size_t i = 0; i < amplitudes.size(); ++i) {
    if (!(amplitudes[i] > 0.0))
      return InvalidArgument("amplitudes[" + std::to_string(i) + "]", "must be > 0");
  }
  if (repeats < 1) return InvalidArgument("repeats", "must be >= 1");
  if (!(noise_relative >= 0.0) || !(noise_absolute >= 0.0))
    return InvalidArgument("noise_relative", "must be >= 0");
  if (!(outlier_probability >= 0.0 && outlier_probability <= 1.0)) {
    return InvalidArgument("outlier_probability", "must be in [0, 1]");
  }
  if (settle_periods < 0 || measure_periods < 1 || steps_per_period < 16) {
    return InvalidArgument("steps_per_period", "needs measure_periods >= 1 and >= 16 steps");
  }
  if (!(friction_smoothing > 0.0)) return InvalidArgument("friction_smoothing", "must be > 0");
  return Status::Ok();
}

StatusOr<StateSpace> Realize(const TransferMatrix& matrix) {
  struct Block {
    Eigen::MatrixXd a;
    Eigen::VectorXd b, c;
    double d;
    int row, col;
  };
  std::vector<Block> blocks;
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(matrix.rows(), matrix.cols());
  int total = 0;
  for (int r = 0; r < matrix.rows(); ++r) {
    for (int c = 0; c < matrix.cols(); ++c) {
      const TransferFunction& tf = matrix.at(r, c);
      if (tf.num().IsZero()) continue;
      if (!tf.IsProper()) {
        return InvalidArgument("(" + std::to_string(r) + "," + std::to_string(c) + ")",
                               "entry is improper; it has no state-space realisation");
      }
      const Eigen::VectorXd den = tf.den().descending();
      const int n = tf.den().degree();
      Eigen::VectorXd num = Eigen::VectorXd::Zero(n + 1);
      num.tail(tf.num().degree() + 1) = tf.num().descending();
      if (n == 0) {
        d(r, c) += num(0) / den(0);
        continue;
      }
      // Scale: w0 = geometric mean of the nonzero pole magnitudes.
      double log_sum = 0.0;
      int count = 0;
      for (const auto& p : tf.den().Roots()) {
        if (std::abs(p) > 1e-12) {
          log_sum += std::log(std::abs(p));
          ++count;
        }
      }
      const double w0 = count > 0 ? std::exp(log_sum / count) : 1.0;
      // Coefficients of p^k (ascending) after s = w0 p, made monic.
      Eigen::VectorXd alpha(n + 1), beta(n + 1);
      for (int k = 0; k <= n; ++k) {
        alpha(k) = den(n - k) * std::pow(w0, k);
        beta(k) = num(n - k) * std::pow(w0, k);
      }
      const double lead = alpha(n);
      alpha /= lead;
      beta /= lead;
      Block block;
      block.row = r;
      block.col = c;
      block.d = beta(n);
      block.a = Eigen::MatrixXd::Zero(n, n);
      for (int k = 0; k + 1 < n; ++k) block.a(k, k + 1) = 1.0;
      for (int k = 0; k < n; ++k) block.a(n - 1, k) = -alpha(k);
      block.b = Eigen::VectorXd::Zero(n);
      block.b(n - 1) = 1.0;
      block.c.resize(n);
      for (int k = 0; k < n; ++k) block.c(k) = beta(k) - beta(n) * alpha(k);
      // Back to real time: dx/dt = w0 (A_p x + B_p u).
      block.a *= w0;
      block.b *= w0;
      total += n;
      blocks.push_back(block);
    }
  }
  StateSpace ss;
  ss.a = Eigen::MatrixXd::Zero(total, total);
  ss.b = Eigen::MatrixXd::Zero(total, matrix.cols());
  ss.c = Eigen::MatrixXd::Zero(matrix.rows(), total);
  ss.d = d;
  int offset = 0;
  for (const auto& blk : blocks) {
    const int n = static_cast<int>(blk.a.rows());
    ss.a.block(offset, offset, n, n) = blk.a;
    ss.b.block(offset, blk.col, n, 1) = blk.b;
    ss.c.block(blk.row, offset, 1, n) = blk.c.transpose();
    ss.d(blk.row, blk.col) += blk.d;
    offset += n;
  }
  return ss;
}

Eigen::MatrixXcd StateSpaceResponse(const StateSpace& system, double omega) {
  const int n = system.states();
  if (n == 0) return system.d.cast<cd>();
  Eigen::MatrixXcd m = cd(0.0, omega) * Eigen::MatrixXcd::Identity(n, n) - system.a.cast<cd>();
  return system.c.cast<cd>() * m.partialPivLu().solve(system.b.cast<cd>()) + system.d.cast<cd>();
}

Eigen::VectorXcd SineDwell(const StateSpace& system, int column, double omega, double amplitude,
                           const DwellNonlinearity& nl, const RigOptions& options) {
  const int n = system.states();
  const int inputs = static_cast<int>(system.b.cols());
  const int outputs = static_cast<int>(system.c.rows());
  const double period = 2.0 * kPi / omega;
  const double h = period / options.steps_per_period;
  // ZOH discretisation of the linear part.
  Eigen::MatrixXd augmented = Eigen::MatrixXd::Zero(n + inputs, n + inputs);
  augmented.topLeftCorner(n, n) = system.a * h;
  augmented.topRightCorner(n, inputs) = system.b * h;
  const Eigen::MatrixXd phi = augmented.exp();
  const Eigen::MatrixXd ad = phi.topLeftCorner(n, n);
  const Eigen::MatrixXd bd = phi.topRightCorner(n, inputs);
  // Linear steady state as the initial condition (only the nonlinearity has to settle).
  const Eigen::MatrixXcd resolvent =
      (cd(0.0, omega) * Eigen::MatrixXcd::Identity(n, n) - system.a.cast<cd>())
          .partialPivLu()
          .solve(system.b.col(column).cast<cd>() * amplitude);
  Eigen::VectorXd x = resolvent.imag();
  // Velocity of output k: c_k (a x + b u) (+ d u' neglected: the plants here are strictly
  // proper from input to the friction's velocity).
  const Eigen::MatrixXd ca = system.c * system.a;
  const Eigen::MatrixXd cb = system.c * system.b;
  const Eigen::MatrixXcd linear = StateSpaceResponse(system, omega);
  double velocity_scale = 0.0;
  for (int k = 0; k < outputs; ++k)
    velocity_scale = std::max(velocity_scale, omega * std::abs(linear(k, column)) * amplitude);
  const double eps = std::max(options.friction_smoothing * velocity_scale, 1e-300);

  Eigen::VectorXd backlash_out = Eigen::VectorXd::Zero(inputs);
  Eigen::VectorXd u_eff = Eigen::VectorXd::Zero(inputs);
  const int settle = options.settle_periods * options.steps_per_period;
  const int measure = options.measure_periods * options.steps_per_period;
  // Least squares of y(t) on [1, t, sin, cos] over the measurement window, per output.
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(4, outputs);
  for (int step = 0; step < settle + measure; ++step) {
    const double t = step * h;
    Eigen::VectorXd u = Eigen::VectorXd::Zero(inputs);
    // The held input is the sine at the middle of the step (a ZOH of the start value would
    // delay the drive by half a step).
    u(column) = amplitude * std::sin(omega * (t + 0.5 * h));
    Eigen::VectorXd drive = u;
    if (nl.half_width > 0.0) {
      for (int k = 0; k < inputs; ++k) {
        if (u(k) - backlash_out(k) > nl.half_width) backlash_out(k) = u(k) - nl.half_width;
        if (u(k) - backlash_out(k) < -nl.half_width) backlash_out(k) = u(k) + nl.half_width;
      }
      drive = backlash_out;
    }
    if (nl.friction > 0.0) {
      const Eigen::VectorXd velocity = ca * x + cb * u_eff;
      for (int k = 0; k < inputs && k < outputs; ++k) {
        drive(k) -= nl.friction * std::tanh(velocity(k) / eps);
      }
    }
    u_eff = drive;
    if (step >= settle) {
      const Eigen::VectorXd y = system.c * x + system.d * u_eff;
      const double tm = t - settle * h;
      Eigen::Vector4d phi_row(1.0, tm / period, std::sin(omega * t), std::cos(omega * t));
      normal += phi_row * phi_row.transpose();
      rhs += phi_row * y.transpose();
    }
    x = ad * x + bd * u_eff;
  }
  const Eigen::MatrixXd coef = normal.ldlt().solve(rhs);
  Eigen::VectorXcd out(outputs);
  for (int k = 0; k < outputs; ++k) out(k) = cd(coef(2, k), coef(3, k)) / amplitude;
  return out;
}

StatusOr<FrequencyResponseData> RunExperiments(const RigPlant& plant, const HiddenEffect& effect,
                                               const RigOptions& options) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  const auto param = [&](const std::string& key, double fallback) {
    auto it = effect.parameters.find(key);
    return it == effect.parameters.end() ? fallback : it->second;
  };
  const bool amplitude_effect = effect.name == "coulomb_friction" || effect.name == "backlash";
  if (amplitude_effect && !plant.state_space) {
    return InvalidArgument("effect", effect.name + " needs the plant as a state space");
  }
  const int rows = static_cast<int>(plant.outputs.size());
  const int cols = static_cast<int>(plant.inputs.size());
  const auto truth = [&](double w, double a) -> Eigen::MatrixXcd {
    const cd s(0.0, w);
    Eigen::MatrixXcd h = plant.response(w);
    if (effect.name == "delay") {
      h *= std::exp(-s * param("delay_s", 0.0));
    } else if (effect.name == "actuator_lag") {
      h /= (1.0 + s * param("time_constant_s", 0.0));
    } else if (effect.name == "resonance") {
      const double wn = param("natural_frequency", 1.0);
      const double zn = param("damping_ratio", 0.05);
      cd factor = 1.0 / (s * s / (wn * wn) + 2.0 * zn * s / wn + 1.0);
      const double wz = param("antiresonance_frequency", 0.0);
      if (wz > 0.0) {
        const double zz = param("antiresonance_damping_ratio", 0.05);
        factor *= s * s / (wz * wz) + 2.0 * zz * s / wz + 1.0;
      }
      h.row(static_cast<int>(param("output", 0.0))) *= factor;
    } else if (effect.name == "gain_error") {
      h *= param("gain", 1.0);
    } else if (effect.name == "cross_coupling") {
      Eigen::MatrixXcd mix = Eigen::MatrixXcd::Identity(rows, rows);
      const double c12 = param("coupling", 0.0);
      const double c21 = param("coupling_21", c12);
      if (rows >= 2) {
        mix(0, 1) = c12;
        mix(1, 0) = c21;
      }
      h = mix * h;
    } else if (amplitude_effect) {
      DwellNonlinearity nl;
      if (effect.name == "coulomb_friction") nl.friction = param("friction", 0.0);
      if (effect.name == "backlash") nl.half_width = param("half_width", 0.0);
      for (int c = 0; c < cols; ++c) h.col(c) = SineDwell(*plant.state_space, c, w, a, nl, options);
    }
    return h;
  };
  FrequencyResponseData data;
  data.inputs = plant.inputs;
  data.outputs = plant.outputs;
  data.frequencies_rad_s = options.frequencies_rad_s;
  RigRandom random(options.seed);
  for (size_t ai = 0; ai < options.amplitudes.size(); ++ai) {
    const double a = options.amplitudes[ai];
    std::vector<Eigen::MatrixXcd> clean;
    for (double w : options.frequencies_rad_s) clean.push_back(truth(w, a));
    for (int k = 0; k < options.repeats; ++k) {
      FrdExperiment e;
      e.id = "a" + std::to_string(ai) + "-run" + std::to_string(k);
      e.amplitude = a;
      for (const auto& m : clean) {
        Eigen::MatrixXcd noisy = m;
        for (int r = 0; r < rows; ++r) {
          for (int c = 0; c < cols; ++c) {
            const double scale =
                options.noise_relative * std::abs(m(r, c)) + options.noise_absolute;
            noisy(r, c) += cd(random.Normal(), random.Normal()) * scale;
            if (random.Uniform() < options.outlier_probability) {
              const double angle = random.Uniform(0.0, 2.0 * kPi);
              noisy(r, c) +=
                  options.outlier_scale * std::abs(m(r, c)) * cd(std::cos(angle), std::sin(angle));
            }
          }
        }
        e.response.push_back(noisy);
      }
      data.experiments.push_back(std::move(e));
    }
  }
  return data;
}

}  // namespace rdesign::rig
