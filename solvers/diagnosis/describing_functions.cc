#include "diagnosis/describing_functions.h"

#include <Eigen/LU>
#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "rdesign/diagnosis/nominal.h"

namespace rdesign::diagnosis::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTableEnd = 10.0;
constexpr int kTableSteps = 2000;

// The law of input c from its row of `laws` (Coulomb level, Stribeck excess, Stribeck velocity).
FrictionLaw LawAt(const FrictionLaws& laws, int c) { return {laws(c, 0), laws(c, 1), laws(c, 2)}; }

// D on [0, 10] at kTableSteps + 1 points, integrated from the ODE D' = 1 - 2 x D by RK4 on a
// grid ten times finer (error far below what the fits resolve).
const std::array<double, kTableSteps + 1>& DawsonTable() {
  static const std::array<double, kTableSteps + 1> table = [] {
    std::array<double, kTableSteps + 1> t{};
    const int refine = 10;
    const double h = kTableEnd / (kTableSteps * refine);
    auto f = [](double x, double d) { return 1.0 - 2.0 * x * d; };
    double x = 0.0;
    double d = 0.0;
    t[0] = 0.0;
    for (int i = 1; i <= kTableSteps; ++i) {
      for (int k = 0; k < refine; ++k) {
        const double k1 = f(x, d);
        const double k2 = f(x + 0.5 * h, d + 0.5 * h * k1);
        const double k3 = f(x + 0.5 * h, d + 0.5 * h * k2);
        const double k4 = f(x + h, d + h * k3);
        d += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
        x += h;
      }
      t[i] = d;
    }
    return t;
  }();
  return table;
}

// Solves system * y = rhs; the 2 x 2 systems of the Stewart pairs by Eigen's closed form, which
// avoids the pivot search's complex magnitudes (most of the cost at this size).
SmallVector SolveSmall(const SmallMatrix& system, const SmallVector& rhs) {
  if (system.rows() == 2) {
    const Eigen::Matrix2cd s = system;
    const Eigen::Vector2cd b = rhs;
    return s.inverse() * b;
  }
  return system.partialPivLu().solve(rhs);
}

// The inverse of a small square matrix: closed form up to 2 x 2 (as SolveSmall), LU above.
SmallMatrix InverseSmall(const SmallMatrix& m) {
  if (m.rows() == 1) return SmallMatrix::Constant(1, 1, Quotient(1.0, m(0, 0)));
  if (m.rows() == 2) {
    const Eigen::Matrix2cd s = m;
    return s.inverse();
  }
  return m.partialPivLu().inverse();
}

// The outputs for given input amplitudes: y = P (u - f), f_c = j kappa_c / a_c y_c with kappa_c
// from the law at the velocity amplitude omega a_c.
SmallVector OutputsAt(const SmallMatrix& plant, const SmallVector& linear, const SmallReals& a,
                      double omega, const FrictionLaws& laws) {
  const int n_out = static_cast<int>(plant.rows());
  SmallMatrix system = SmallMatrix::Identity(n_out, n_out);
  for (int c = 0; c < a.size(); ++c) {
    const FrictionLaw law = LawAt(laws, c);
    if (!law.active()) continue;
    const double kappa = 4.0 * law.Effective(omega * a(c)) / kPi;
    system.col(c) += plant.col(c) * cd(0.0, kappa / a(c));
  }
  return SolveSmall(system, linear);
}

// y = P (u - f) for column excitation at `amplitude`, the kappas from the laws at the output
// amplitudes: a fixed point a = |y(a)| on the amplitudes, solved by Anderson acceleration
// (depth kDepth) of the damped iteration, which alone converges slowly or oscillates near
// sticking. A step that would leave the amplitudes non-positive restarts the history with a
// damped step. Deterministic, so the fits' numeric derivatives stay consistent.
SmallVector SeveralInputs(const SmallMatrix& plant, int column, double amplitude, double omega,
                          const FrictionLaws& laws) {
  constexpr int kDepth = 3;
  constexpr int kMaxIterations = 80;
  constexpr double kDamping = 0.8;
  const int n_out = static_cast<int>(plant.rows());
  const int n_in = static_cast<int>(plant.cols());
  const SmallVector linear = plant.col(column) * amplitude;
  double peak = 0.0;
  for (int r = 0; r < n_out; ++r) peak = std::max(peak, Magnitude(linear(r)));
  const double floor = 1e-9 * std::max(peak, 1e-300);
  using History = Eigen::Matrix<double, Eigen::Dynamic, kDepth, 0, kMaxChannels, kDepth>;
  SmallReals x(n_in);
  for (int c = 0; c < n_in; ++c) x(c) = std::max(Magnitude(linear(c)), floor);
  History dx(n_in, kDepth), df(n_in, kDepth);
  SmallReals previous_x, previous_f, f(n_in);
  int added = 0;
  SmallVector y = linear;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    y = OutputsAt(plant, linear, x, omega, laws);
    for (int c = 0; c < n_in; ++c) f(c) = std::max(Magnitude(y(c)), floor) - x(c);
    if (f.squaredNorm() <= 1e-20 * std::max(x.squaredNorm(), floor * floor)) break;
    if (iteration > 0) {
      dx.col(added % kDepth) = x - previous_x;
      df.col(added % kDepth) = f - previous_f;
      ++added;
    }
    previous_x = x;
    previous_f = f;
    SmallReals next = x + kDamping * f;
    const int m = std::min(added, kDepth);
    if (m > 0) {
      // The least-squares mixing weights from the m x m normal equations, lightly regularised:
      // differences can be nearly parallel close to convergence.
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kDepth, kDepth> gram =
          df.leftCols(m).transpose() * df.leftCols(m);
      gram.diagonal().array() += 1e-12 * gram.trace() + 1e-300;
      const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kDepth, 1> gamma =
          gram.ldlt().solve(df.leftCols(m).transpose() * f);
      next -= (dx.leftCols(m) + kDamping * df.leftCols(m)) * gamma;
    }
    if (!next.allFinite() || !(next.minCoeff() > 0.0)) {
      next = x + kDamping * f;
      added = 0;
    }
    x = next.cwiseMax(floor);
  }
  return y / amplitude;
}

// One input: |Y + j kappa(Y) P| = a |P| for the output amplitude Y > 0, by a damped fixed point
// (kappa depends on Y through the law; for Coulomb it is one closed-form step). No real root:
// the drive cannot overcome the friction, no motion.
SmallVector OneInput(const SmallMatrix& plant, double amplitude, double omega,
                     const FrictionLaw& law) {
  const int n_out = static_cast<int>(plant.rows());
  const cd p = plant(0, 0);
  double y = amplitude * Magnitude(p);
  double kappa = 0.0;
  const bool velocity_dependent = law.excess > 0.0;
  for (int iteration = 0; iteration < (velocity_dependent ? 60 : 1); ++iteration) {
    kappa = 4.0 * law.Effective(omega * y) / kPi;
    const double disc = amplitude * amplitude * std::norm(p) - kappa * kappa * p.real() * p.real();
    const double next = disc > 0.0 ? kappa * p.imag() + std::sqrt(disc) : 0.0;
    if (next <= 0.0) return SmallVector::Zero(n_out);
    const double previous = y;
    y = velocity_dependent ? 0.5 * (y + next) : next;
    if (std::abs(y - previous) <= 1e-12 * y) break;
  }
  const cd y0 = amplitude * p / (1.0 + cd(0.0, kappa) * p / y);
  const cd force = cd(0.0, kappa / y) * y0;
  return plant.col(0) * ((amplitude - force) / amplitude);
}

}  // namespace

double Dawson(double x) {
  if (std::isnan(x)) return x;  // a trial point of a fit can be NaN; never index the table with it
  if (x < 0.0) return -Dawson(-x);
  if (x >= kTableEnd) {
    const double r = 1.0 / (x * x);
    // The asymptotic series sum_k (2k - 1)!! / (2 x^2)^k to k = 6: its first omitted term is
    // below 2e-10 relative at x = 10.
    return (0.5 / x) *
           (1.0 + 0.5 * r *
                      (1.0 + 1.5 * r *
                                 (1.0 + 2.5 * r *
                                            (1.0 + 3.5 * r * (1.0 + 4.5 * r * (1.0 + 5.5 * r))))));
  }
  const auto& t = DawsonTable();
  const double h = kTableEnd / kTableSteps;
  const int i = std::min(static_cast<int>(x / h), kTableSteps - 1);
  const double x0 = i * h;
  const double s = (x - x0) / h;
  const double d0 = t[i];
  const double d1 = t[i + 1];
  const double m0 = (1.0 - 2.0 * x0 * d0) * h;
  const double m1 = (1.0 - 2.0 * (x0 + h) * d1) * h;
  // Cubic Hermite with the exact slopes of the ODE.
  const double s2 = s * s;
  const double s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * d0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * d1 +
         (s3 - s2) * m1;
}

double FrictionLaw::Effective(double velocity_amplitude) const {
  if (!(excess > 0.0)) return coulomb;
  const double x = velocity_amplitude / stribeck_velocity;
  // D(x) / x -> 1 as x -> 0 (the static level at rest).
  const double ratio = x < 1e-6 ? 1.0 - 2.0 * x * x / 3.0 : Dawson(x) / x;
  return coulomb + excess * ratio;
}

SmallVector FrictionColumn(const SmallMatrix& plant, int column, double amplitude, double omega,
                           const FrictionLaws& laws) {
  const int n_out = static_cast<int>(plant.rows());
  const int n_in = static_cast<int>(plant.cols());
  bool any = false;
  for (int c = 0; c < n_in && c < n_out; ++c) any = any || LawAt(laws, c).active();
  if (!any || !(amplitude > 0.0)) return plant.col(column);
  if (n_in == 1) return OneInput(plant, amplitude, omega, LawAt(laws, 0));
  return SeveralInputs(plant, column, amplitude, omega, laws);
}

namespace {

// The first harmonic of the relative motion x = u - y of the play operator y (half-width b)
// driven by u = A sin(w t), over b, for A / b = `reach` >= 1: |1 - N(A)| A / b with N the
// operator's describing function (Gelb and Vander Velde), N = 1/2 + [asin(1 - 2 beta) + 2 (1 -
// 2 beta) sqrt(beta (1 - beta))] / pi - j 4 beta (1 - beta) / pi, beta = b / A. It is 1 when
// the motion just spans the play (x a sinusoid of amplitude b) and rises to the square wave's
// 4 / pi when the play is crossed in an instant.
double PlayRelativeMotion(double reach) {
  const double beta = 1.0 / reach;
  const std::complex<double> n(
      0.5 + (std::asin(1.0 - 2.0 * beta) + 2.0 * (1.0 - 2.0 * beta) * std::sqrt(beta * (1.0 - beta))) / kPi,
      -4.0 * beta * (1.0 - beta) / kPi);
  return reach * std::abs(1.0 - n);
}

// To first harmonic rigid teeth are a stiffness k (1 + j eta) that keeps the relative motion
// x = drive / |k (1 + j eta) ratio + offset| within +-b: its first harmonic is the play
// operator's for the free swing drive / |offset| (PlayRelativeMotion), which fixes k. Plastic impacts dissipate mu v^2 per cycle, v the
// relative speed after crossing the play under the contact force that vanished:
// eta = c (mu w^2 / k)^(1/3), mu w^2 = `inertial`, minus the real part of the impedance the
// contact sees. A force vanishing linearly over the whole crossing gives
// c = 12^(4/3) / (4 pi) = 2.19; c = 1.7 matches an event-driven simulation of the gear within a
// few per cent of the effect (describing_functions_test.cc). Returns k (1 + j eta), or 0 when
// the teeth never meet.
cd ContactStiffness(cd ratio, cd offset, double drive, double half_width, double inertial) {
  const double free_motion = drive / Magnitude(offset);
  if (!(free_motion > half_width)) return 0.0;  // inside the play even when free
  const double square_wave = half_width * PlayRelativeMotion(free_motion / half_width);
  const double reach = drive / square_wave;
  const double impact = 1.7;
  auto eta_at = [&](double k) { return k > 0.0 ? impact * std::cbrt(inertial / k) : 0.0; };
  // The k for a given eta (the larger root of the quadratic), or -1 when there is none.
  auto stiffness_for = [&](double eta) {
    const cd v = cd(1.0, eta) * ratio;
    const double linear = (v * std::conj(offset)).real();
    const double discriminant = linear * linear - std::norm(v) * (std::norm(offset) - reach * reach);
    if (!(discriminant >= 0.0)) return -1.0;
    const double k = (-linear + std::sqrt(discriminant)) / std::norm(v);
    return k > 0.0 ? k : -1.0;
  };
  // The fixed point k = stiffness_for(eta_at(k)), by Steffensen's acceleration of the plain
  // iteration (a few rounds instead of tens of steps near the engagement).
  auto next = [&](double k) { return stiffness_for(eta_at(k)); };
  double k = stiffness_for(0.0);
  for (int round = 0; round < 12 && k > 0.0; ++round) {
    const double k1 = next(k);
    if (!(k1 > 0.0)) return 0.0;
    if (std::abs(k1 - k) <= 1e-10 * k1) {
      k = k1;
      break;
    }
    const double k2 = next(k1);
    if (!(k2 > 0.0)) return 0.0;
    const double curvature = k2 - 2.0 * k1 + k;
    const double accelerated = curvature != 0.0 ? k - (k1 - k) * (k1 - k) / curvature : k2;
    k = accelerated > 0.0 ? accelerated : k2;
  }
  if (!(k > 0.0)) return 0.0;
  return k * cd(1.0, eta_at(k));
}

// One split drive: the load's and the motor's impedance, the phase of the drive's units, and
// the shaft's or contact's stiffness between them (drive units).
struct MotorAndLoad {
  int drive = 0;
  cd load;
  cd motor;
  cd phase;
  cd coupling;
  bool gear = false;
};

// The drives' impedance Z = P_d^-1 (P_d the drives' own angles) split: per split drive j the
// motor is a rotor, Z_m = Z_0 + Z_1 s + alpha (Z_2 s^2 + Z_3 s^3) from Z_jj's Taylor terms at
// rest (its spring, damping and back-EMF, and the share alpha of the low-frequency inertia,
// which a winding's (R + s L) / K makes Z_2 + Z_3 s), and the load is the rest of Z_jj,
// whatever stands behind the gear or shaft (a beam's modes included). E = Z_2 + j w Z_3 is the
// inertia in the drive's units: its phase is the one a stiffness in those units carries too.
// Without the Taylor terms the load is (1 - alpha) Re Z_jj. Without `gears` (no stated
// amplitude) the gears stay rigid and only the shafts split their drives.
std::vector<MotorAndLoad> MotorsAndLoads(const SmallMatrix& z, const DriveSplits& splits,
                                         const DrivesAtRest& rest, double omega, bool gears) {
  std::vector<MotorAndLoad> split;
  for (int j = 0; j < z.rows(); ++j) {
    if (!(splits.motor_share(j) > 0.0)) continue;
    if (splits.gear_play(j) > 0.0 && !gears) continue;
    MotorAndLoad d;
    d.drive = j;
    const double alpha = splits.motor_share(j);
    const cd s(0.0, omega);
    cd inertia;  // E, per (j w)^2
    if (rest.Known(j)) {
      inertia = cd(rest.inertia[j], omega * rest.winding[j]);
      d.motor = rest.stiffness[j] + rest.damping[j] * s + alpha * inertia * s * s;
    } else {
      inertia = omega > 0.0 ? -z(j, j).real() / (omega * omega) : cd(0.0);
      d.motor = z(j, j) - (1.0 - alpha) * z(j, j).real();
    }
    d.load = z(j, j) - d.motor;
    const double size = std::abs(inertia);
    d.phase = size > 0.0 ? inertia / size : cd(1.0, 0.0);
    d.gear = splits.gear_play(j) > 0.0;
    if (!d.gear) {
      // The shaft k + j w c with k = J_red w_r^2 and c = 2 zeta w_r J_red, J_red = alpha (1 -
      // alpha) J the isolated two-mass mode's reduced inertia (in the drive's units, E).
      const double wr = splits.mode_frequency(j);
      d.coupling = alpha * (1.0 - alpha) * inertia *
                   cd(wr * wr, 2.0 * splits.damping_ratio(j) * wr * omega);
    }
    split.push_back(d);
  }
  return split;
}

// The loads' equations with each motor eliminated: it hangs on its load through k in series
// (k Z_m / (k + Z_m) on the diagonal) and passes k / (k + Z_m) of its input on; well
// conditioned however stiff k is. `drive`: the excited input.
struct LoadSystem {
  SmallMatrix impedance;
  SmallVector force;
};
LoadSystem Loads(const SmallMatrix& z, const std::vector<MotorAndLoad>& split, int drive) {
  LoadSystem s{z, SmallVector::Zero(z.rows())};
  s.force(drive) = 1.0;
  for (const MotorAndLoad& d : split) {
    const cd through = Quotient(d.coupling, d.coupling + d.motor);
    s.impedance(d.drive, d.drive) = d.load + through * d.motor;
    s.force(d.drive) *= through;
  }
  return s;
}

// Each gear's contact stiffness for the others' (Gauss-Seidel sweeps; one gear: one step).
// The relative motion x of gear g is x0 / (1 + k' s0) (the contact is a rank-one change of the
// drives' equations): x0 = (u_g - Z_m theta_L(0)) / Z_m and s0 = 1 / Z_m + (Z_0^-1)_gg from the
// loads' equations without it; the scalar problem of ContactStiffness with ratio = phase s0,
// offset 1, and 1 / s0 the impedance the contact sees.
void SolveContacts(const SmallMatrix& z, int drive, double amplitude, const SmallReals& play,
                   std::vector<MotorAndLoad>* split) {
  const int gears = static_cast<int>(std::count_if(
      split->begin(), split->end(), [](const MotorAndLoad& d) { return d.gear; }));
  for (int sweep = 0; sweep < (gears > 1 ? 12 : 1); ++sweep) {
    double change = 0.0;
    for (MotorAndLoad& d : *split) {
      if (!d.gear) continue;
      const cd previous = d.coupling;
      d.coupling = 0.0;
      const LoadSystem s = Loads(z, *split, drive);
      const SmallMatrix inverse = InverseSmall(s.impedance);
      const cd load_angle = (inverse * s.force)(d.drive);
      const cd input = d.drive == drive ? 1.0 : 0.0;
      const cd x0 = Quotient(input - d.motor * load_angle, d.motor);
      const cd s0 = Quotient(1.0, d.motor) + inverse(d.drive, d.drive);
      const double inertial = std::max(-Quotient(1.0, s0 * d.phase).real(), 0.0);
      const cd k = ContactStiffness(d.phase * s0, 1.0, amplitude * Magnitude(x0), play(d.drive),
                                    inertial) *
                   d.phase;
      change = std::max(change, Magnitude(k - previous) / std::max(Magnitude(k), 1e-300));
      d.coupling = k;
    }
    if (change <= 1e-10) break;
  }
}

}  // namespace

DriveSplits::DriveSplits(int inputs)
    : motor_share(SmallReals::Zero(inputs)),
      gear_play(SmallReals::Zero(inputs)),
      mode_frequency(SmallReals::Ones(inputs)),
      damping_ratio(SmallReals::Zero(inputs)) {}

bool DriveSplits::any(bool with_gears) const {
  for (int j = 0; j < motor_share.size(); ++j) {
    if (motor_share(j) > 0.0 && (with_gears || !(gear_play(j) > 0.0))) return true;
  }
  return false;
}

DrivesAtRest DrivesAtRestOf(const std::function<Eigen::MatrixXcd(double)>& plant, int drives,
                            double lowest_omega) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  DrivesAtRest rest;
  for (auto* v : {&rest.stiffness, &rest.damping, &rest.inertia, &rest.winding}) {
    v->assign(drives, nan);
  }
  const double e = 1e-2 * lowest_omega;
  if (!(e > 0.0)) return rest;
  const Eigen::MatrixXcd p1 = plant(e), p2 = plant(2.0 * e);
  if (p1.rows() < drives || p1.cols() != drives || p2.rows() != p1.rows() ||
      p2.cols() != drives) {
    return rest;
  }
  const Eigen::MatrixXcd z1 = p1.topRows(drives).partialPivLu().inverse();
  const Eigen::MatrixXcd z2 = p2.topRows(drives).partialPivLu().inverse();
  const Eigen::MatrixXd inertias = (z1.real() - z2.real()) / (3.0 * e * e);
  if (inertias.allFinite()) rest.inertia_matrix = inertias;
  for (int j = 0; j < drives; ++j) {
    const cd a = z1(j, j), b = z2(j, j);
    const double inertia = inertias(j, j);
    const double winding = (a.imag() / e - b.imag() / (2.0 * e)) / (3.0 * e * e);
    const double stiffness = a.real() + e * e * inertia;
    const double damping = a.imag() / e + e * e * winding;
    if (!std::isfinite(inertia + winding + stiffness + damping)) continue;
    rest.stiffness[j] = stiffness;
    rest.damping[j] = damping;
    rest.inertia[j] = inertia;
    rest.winding[j] = winding;
  }
  return rest;
}

std::optional<SplitTwin> CoupledTwin(const DrivesAtRest& rest, int drive, double motor_share,
                                     double mode_frequency, double damping_ratio,
                                     double gear_play) {
  const Eigen::MatrixXd& e = rest.inertia_matrix;
  const int n = static_cast<int>(e.rows());
  if (drive < 0 || drive >= n || e.cols() != n || !(motor_share > 0.0 && motor_share < 1.0)) {
    return std::nullopt;
  }
  // Coupling below this share of the inertias is taken as none (the Taylor terms' own error).
  auto couple = [&e](int i, int k) {
    const double scale = 1e-9 * std::sqrt(std::abs(e(i, i) * e(k, k)));
    return std::abs(e(i, k)) > scale || std::abs(e(k, i)) > scale;
  };
  int other = -1;
  for (int k = 0; k < n; ++k) {
    if (k == drive || !couple(drive, k)) continue;
    if (other >= 0) return std::nullopt;
    other = k;
  }
  if (other < 0) return std::nullopt;
  for (int k = 0; k < n; ++k) {
    if (k != drive && k != other && couple(other, k)) return std::nullopt;
  }
  const double kappa2 = e(other, drive) * e(drive, other) / (e(other, other) * e(drive, drive));
  const double load = 1.0 - motor_share;
  const double share = 1.0 - kappa2 / load;
  if (!(kappa2 > 0.0) || !(share > 0.0 && share < 1.0)) return std::nullopt;
  SplitTwin twin;
  twin.drive = other;
  twin.motor_share = share;
  twin.mode_frequency = mode_frequency * std::sqrt(motor_share / share);
  twin.damping_ratio = mode_frequency > 0.0 ? damping_ratio * twin.mode_frequency / mode_frequency
                                            : damping_ratio;
  twin.gear_play = gear_play * std::abs(load * e(drive, drive) / e(drive, other));
  return twin;
}

SmallMatrix SplitDrivesResponse(const SmallMatrix& plant, const SmallReals& amplitudes,
                                double omega, const DriveSplits& splits,
                                const DrivesAtRest& rest) {
  const int n = static_cast<int>(plant.cols());
  const bool gears = std::isfinite(amplitudes(0)) && amplitudes(0) > 0.0;
  if (!splits.any(gears) || plant.rows() < n) return plant;
  const SmallMatrix z = InverseSmall(plant.topRows(n));
  if (!z.allFinite()) return plant;
  const std::vector<MotorAndLoad> drives = MotorsAndLoads(z, splits, rest, omega, gears);
  SmallMatrix out(plant.rows(), n);
  for (int column = 0; column < n; ++column) {
    std::vector<MotorAndLoad> split = drives;
    SolveContacts(z, column, amplitudes(column), splits.gear_play, &split);
    const LoadSystem s = Loads(z, split, column);
    const SmallVector load = SolveSmall(s.impedance, s.force);
    // The drives' own outputs: the motor's or the load's angle, as sensed; every other output
    // moves with the loads, as the rigid plant has it (P_other Z theta_load).
    out.col(column).head(n) = load;
    for (const MotorAndLoad& d : split) {
      if (splits.load_side[d.drive]) continue;
      const cd input = d.drive == column ? 1.0 : 0.0;
      out(d.drive, column) = Quotient(input + d.coupling * load(d.drive), d.motor + d.coupling);
    }
    if (plant.rows() > n) {
      out.col(column).tail(plant.rows() - n) = plant.bottomRows(plant.rows() - n) * (z * load);
    }
  }
  return out;
}

}  // namespace rdesign::diagnosis::internal
