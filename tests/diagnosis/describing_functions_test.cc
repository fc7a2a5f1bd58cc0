// The describing functions' numerics against independent computations: Dawson's integral
// against published values, the two-mass gear against an event-driven simulation of its
// teeth, the two-mass drive against the drive solved directly, friction at several inputs against the harmonic balance of the friction laws
// integrated by quadrature.
#include "diagnosis/describing_functions.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <utility>

#include "rdesign/diagnosis/nominal.h"

namespace rdesign::diagnosis::internal {
namespace {

// F(x) = int_0^x exp(t^2 - x^2) dt by composite Simpson (the definition, no ODE, no series).
double DawsonBySimpson(double x) {
  const int n = 200000;
  const double h = x / n;
  double sum = std::exp(-x * x) + 1.0;
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * std::exp((i * h) * (i * h) - x * x);
  return sum * h / 3.0;
}

TEST(Dawson, MatchesPublishedValuesAndItsDefinition) {
  // Abramowitz & Stegun, table 7.5.
  EXPECT_NEAR(Dawson(0.5), 0.4244363835020223, 1e-10);
  EXPECT_NEAR(Dawson(1.0), 0.5380795069127684, 1e-10);
  EXPECT_NEAR(Dawson(2.0), 0.3013403889237920, 1e-10);
  EXPECT_NEAR(Dawson(-1.0), -0.5380795069127684, 1e-10);
  // Inside the table, between its points, and beyond its end (the asymptotic series).
  for (double x : {0.013, 0.77, 3.3, 7.0001, 9.99, 10.5, 12.0, 30.0}) {
    EXPECT_NEAR(Dawson(x), DawsonBySimpson(x), 1e-9 * DawsonBySimpson(x)) << "x = " << x;
  }
  EXPECT_TRUE(std::isnan(Dawson(std::nan(""))));
}

// A motor (inertia JM, viscous c) drives a load (inertia JL) through a gear with play +-b and
// rigid, plastic teeth, under the torque sin(w t), integrated event by event: engaged, one body until
// the contact force would have to pull; free, two bodies until the play closes, then a
// plastic impact that conserves momentum. Returns the first harmonics of the motor's and the
// load's angle (fitted with a constant and a ramp over whole periods after settling).
struct GearHarmonics {
  std::complex<double> motor;
  std::complex<double> load;
};
GearHarmonics SimulateGear(double JM, double JL, double c, double b, double w) {
  const double pi = std::acos(-1.0);
  const double J = JM + JL;
  const double period = 2.0 * pi / w;
  const int steps_per_period = 20000;
  const double h = period / steps_per_period;
  // The rigid drive's periodic steady state x = Im(X e^{j w t}).
  const std::complex<double> X = 1.0 / std::complex<double>(-J * w * w, c * w);
  double xm = X.imag(), vm = (std::complex<double>(0.0, w) * X).imag();
  double xl = xm - b, vl = vm;  // in contact, the motor ahead by the play
  int side = 1;
  auto torque = [&](double t) { return std::sin(w * t); };
  // One step (RK4) of a body of inertia `inertia` carrying the motor's damping.
  auto step = [&](double t, double inertia, double& x, double& v) {
    auto acceleration = [&](double tt, double vv) { return (torque(tt) - c * vv) / inertia; };
    const double k1x = v, k1v = acceleration(t, v);
    const double k2x = v + 0.5 * h * k1v, k2v = acceleration(t + 0.5 * h, k2x);
    const double k3x = v + 0.5 * h * k2v, k3v = acceleration(t + 0.5 * h, k3x);
    const double k4x = v + h * k3v, k4v = acceleration(t + h, k4x);
    x += h * (k1x + 2.0 * k2x + 2.0 * k3x + k4x) / 6.0;
    v += h * (k1v + 2.0 * k2v + 2.0 * k3v + k4v) / 6.0;
  };
  const int settle = 6, measured = 4;
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs_motor = Eigen::Vector4d::Zero(), rhs_load = Eigen::Vector4d::Zero();
  for (int i = 0; i < (settle + measured) * steps_per_period; ++i) {
    const double t = i * h;
    // Engaged, the load needs the force JL a; the teeth push only towards `side`.
    if (side != 0 && side * (torque(t) - c * vm) < 0.0) side = 0;
    if (side != 0) {
      step(t, J, xm, vm);
      xl = xm - side * b;
      vl = vm;
    } else {
      step(t, JM, xm, vm);
      xl += vl * h;  // the load coasts
      if (std::abs(xm - xl) >= b) {
        side = xm > xl ? 1 : -1;
        const double v = (JM * vm + JL * vl) / J;
        vm = vl = v;
        xm = xl + side * b;
      }
    }
    if (i >= settle * steps_per_period) {
      const double tt = t + h;
      const Eigen::Vector4d basis(std::sin(w * tt), std::cos(w * tt), 1.0, tt);
      normal += basis * basis.transpose();
      rhs_motor += basis * xm;
      rhs_load += basis * xl;
    }
  }
  const Eigen::Vector4d m = normal.ldlt().solve(rhs_motor), l = normal.ldlt().solve(rhs_load);
  return {{m(0), m(1)}, {l(0), l(1)}};
}

// The gear's first-harmonic model against the event-driven simulation: the motor and the load
// side, three motor shares, light damping, rigid motion 3 to 30 times the play. The model
// must carry the gear's effect (the harmonic's departure from the rigid drive) to within 12 %
// of that effect (the play operator's describing function in its place is off by 105-133 %).
DriveSplits Gear(double share, double play, bool load_side) {
  DriveSplits s(1);
  s.motor_share(0) = share;
  s.gear_play(0) = play;
  s.load_side[0] = load_side;
  return s;
}

DriveSplits Shaft(double share, double mode, double zeta, bool load_side) {
  DriveSplits s(1);
  s.motor_share(0) = share;
  s.mode_frequency(0) = mode;
  s.damping_ratio(0) = zeta;
  s.load_side[0] = load_side;
  return s;
}

// The split one-drive plant over the rigid one, driven at unit amplitude; `rest`: the rigid
// drive's impedance's Taylor terms at zero frequency, Z_0 to Z_3.
std::complex<double> SplitFactor(std::complex<double> rigid, double w,
                                 std::array<double, 4> rest, const DriveSplits& splits) {
  SmallMatrix plant(1, 1);
  plant(0, 0) = rigid;
  const DrivesAtRest at_rest{{rest[0]}, {rest[1]}, {rest[2]}, {rest[3]}, {}};
  return SplitDrivesResponse(plant, SmallReals::Ones(1), w, splits, at_rest)(0, 0) / rigid;
}

// The w at which an inertia with viscous damping c swings `swing` under a unit torque:
// 1 / |inertia w^2 - j c w| = swing, by bisection.
double FrequencyOfSwing(double inertia, double c, double swing) {
  double lo = 1e-3, hi = 1e5;
  for (int k = 0; k < 200; ++k) {
    const double mid = std::sqrt(lo * hi);
    (1.0 / std::abs(std::complex<double>(-inertia * mid * mid, c * mid)) > swing ? lo : hi) = mid;
  }
  return std::sqrt(lo * hi);
}

// The model's motor and load factors over the rigid drive (J = 1) within `bound` of the gear's
// effect in the event-driven simulation at w.
void ExpectGearModelNearSimulation(double share, double c, double b, double w, double bound) {
  const std::complex<double> rigid = 1.0 / std::complex<double>(-w * w, c * w);
  const GearHarmonics sim = SimulateGear(share, 1.0 - share, c, b, w);
  for (bool load : {false, true}) {
    const std::complex<double> simulated = (load ? sim.load : sim.motor) / rigid;
    const std::complex<double> model = SplitFactor(rigid, w, {0.0, c, 1.0, 0.0}, Gear(share, b, load));
    EXPECT_LT(std::abs(model - simulated), bound * std::abs(simulated - 1.0))
        << (load ? "load" : "motor") << ": simulated " << simulated << ", model " << model;
  }
}

TEST(GearBacklash, FirstHarmonicMatchesAnEventDrivenSimulationOfRigidPlasticTeeth) {
  const double b = 1e-3, c = 0.1;
  for (double share : {0.2, 0.5, 0.8}) {
    for (double ratio : {3.0, 10.0, 30.0}) {
      SCOPED_TRACE("share " + std::to_string(share) + " ratio " + std::to_string(ratio));
      // The rigid drive (J = 1) swings ratio * b.
      ExpectGearModelNearSimulation(share, c, b, FrequencyOfSwing(1.0, c, ratio * b), 0.12);
    }
  }
}

// Near the engagement (the motor alone would swing 1.1 to 3 times the play) the teeth meet
// briefly each half period and the relative motion is the play operator's, a sinusoid of
// amplitude b at the threshold rather than the square wave. The model must carry the gear's
// effect to within 55, 30, 18 and 10 % of it at 1.1, 1.5, 2 and 3 times the play (it comes to
// 49, 26, 15 and 7.5 %; the square wave in its place is off by 124, 45, 24 and 12 %, and says
// the load stands still at 1.1).
TEST(GearBacklash, NearTheEngagementTheTeethMeetAsTheEventDrivenSimulationHasIt) {
  const double b = 1e-3, c = 0.02;
  const std::array<std::pair<double, double>, 4> reach_and_bound = {
      {{1.1, 0.55}, {1.5, 0.30}, {2.0, 0.18}, {3.0, 0.10}}};
  for (double share : {0.2, 0.5}) {
    for (const auto& [reach, bound] : reach_and_bound) {
      SCOPED_TRACE("share " + std::to_string(share) + " reach " + std::to_string(reach));
      // The motor alone swings reach * b.
      ExpectGearModelNearSimulation(share, c, b, FrequencyOfSwing(share, c, reach * b), bound);
    }
  }
}

TEST(GearBacklash, PlayWiderThanTheMotionLeavesTheMotorAlone) {
  // Never engaged: the motor carries its own inertia only, a gain of 1 / share on the
  // inertia's response 1 / (-J w^2), and the load does not move.
  const std::complex<double> inertia(-1.0, 0.0);
  const std::complex<double> motor = SplitFactor(inertia, 1.0, {0.0, 0.0, 1.0, 0.0}, Gear(0.25, 10.0, false));
  EXPECT_NEAR(motor.real(), 4.0, 1e-12);
  EXPECT_NEAR(motor.imag(), 0.0, 1e-12);
  EXPECT_EQ(SplitFactor(inertia, 1.0, {0.0, 0.0, 1.0, 0.0}, Gear(0.25, 10.0, true)),
            std::complex<double>(0.0));
}

// A voltage-driven two-mass drive solved as it is built: motor and load angles and the
// armature current, u = (R + j w L) i + Ke j w theta_m, Kt i = motor torque.
struct TwoMassRig {
  double motor = 0.3, load = 0.7, shaft = 40.0, shaft_damping = 0.05;
  double motor_damping = 0.0, resistance = 2.0, inductance = 0.05, kt = 0.8, ke = 0.8;
  // theta_m / u and theta_l / u at w.
  std::array<std::complex<double>, 2> Response(double w) const {
    const std::complex<double> jw(0.0, w), cs = shaft + jw * shaft_damping;
    Eigen::Matrix3cd a;
    a << -motor * w * w + jw * motor_damping + cs, -cs, -kt,
         -cs, -load * w * w + cs, 0.0,
         jw * ke, 0.0, resistance + jw * inductance;
    const Eigen::Vector3cd x = a.partialPivLu().solve(Eigen::Vector3cd(0.0, 0.0, 1.0));
    return {x(0), x(1)};
  }
  // The rigid drive (one inertia) the nominal states: u / theta = (R + j w L) (-J w^2 + j w b)
  // / Kt + j w Ke.
  std::complex<double> Rigid(double w) const {
    const std::complex<double> jw(0.0, w);
    const std::complex<double> mechanical = -(motor + load) * w * w + jw * motor_damping;
    return 1.0 / ((resistance + jw * inductance) * mechanical / kt + jw * ke);
  }
};

TEST(TwoMassDrive, EqualsTheTwoMassDriveWithItsWindingSolvedDirectly) {
  const TwoMassRig rig;
  const double share = rig.motor / (rig.motor + rig.load);
  const double reduced = rig.motor * rig.load / (rig.motor + rig.load);
  const double mode = std::sqrt(rig.shaft / reduced);
  const double zeta = rig.shaft_damping / (2.0 * reduced * mode);
  // The rigid drive's impedance u / theta = (R + s L) J s^2 / Kt + Ke s: no spring, the
  // back-EMF Ke, the inertia R J / Kt and the winding's share L J / Kt.
  const double j = rig.motor + rig.load;
  const std::array<double, 4> rest{0.0, rig.ke, rig.resistance * j / rig.kt,
                                   rig.inductance * j / rig.kt};
  for (double w : {0.3, 3.0, 0.8 * mode, mode, 1.3 * mode, 40.0, 300.0}) {
    SCOPED_TRACE("w " + std::to_string(w));
    const auto exact = rig.Response(w);
    const std::complex<double> rigid = rig.Rigid(w);
    for (bool load : {false, true}) {
      const std::complex<double> f =
          SplitFactor(rigid, w, rest, Shaft(share, mode, zeta, load));
      EXPECT_LT(std::abs(rigid * f - exact[load]), 1e-8 * std::abs(exact[load]));
    }
  }
}

TEST(DrivesAtRest, ReadsAWoundMotorsTaylorTermsFromItsResponse) {
  // u / theta = (R + s L) (J s^2 + b s) / Kt + Ke s + k: every term known in closed form.
  const double r = 2.0, l = 0.05, j = 1.3, b = 0.07, kt = 0.8, ke = 0.6, k = 0.4;
  auto plant = [&](double w) {
    const std::complex<double> s(0.0, w);
    Eigen::MatrixXcd p(1, 1);
    p(0, 0) = 1.0 / ((r + s * l) * (j * s * s + b * s) / kt + ke * s + k);
    return p;
  };
  const DrivesAtRest rest = DrivesAtRestOf(plant, 1, 0.5);
  EXPECT_NEAR(rest.stiffness[0], k, 1e-9);
  EXPECT_NEAR(rest.damping[0], r * b / kt + ke, 1e-9);
  EXPECT_NEAR(rest.inertia[0], (r * j + l * b) / kt, 1e-9);
  EXPECT_NEAR(rest.winding[0], l * j / kt, 1e-6);
}

TEST(TwoMassDrive, AStiffShaftIsTheRigidDrive) {
  const std::complex<double> rigid = 1.0 / std::complex<double>(-4.0, 0.2);
  for (bool load : {false, true}) {
    EXPECT_LT(std::abs(SplitFactor(rigid, 2.0, {0.0, 0.1, 1.0, 0.0}, Shaft(0.4, 1e7, 0.02, load)) - 1.0),
              1e-9);
  }
}

TEST(TwoMassDrive, InOneDriveOfACoupledPairActsOnBothColumnsAsTheThreeMassSystemDoes) {
  // Two torque-driven drives whose loads share inertia (J12), drive 0 split into motor and load
  // by a shaft, solved directly on (motor 0, load 0, drive 1).
  const double j1 = 2.0, j2 = 1.5, j12 = -0.6, c1 = 0.3, c2 = 0.2, share = 0.35;
  const double jm = share * j1, jl = j1 - jm, shaft = 50.0, shaft_c = 0.08;
  const double reduced = jm * jl / j1, mode = std::sqrt(shaft / reduced);
  const double zeta = shaft_c / (2.0 * reduced * mode);
  for (double w : {0.5, 0.7 * mode, mode, 1.4 * mode, 60.0}) {
    SCOPED_TRACE("w " + std::to_string(w));
    const std::complex<double> jw(0.0, w), cs = shaft + jw * shaft_c;
    Eigen::Matrix3cd a;
    a << -jm * w * w + jw * c1 + cs, -cs, 0.0,
         -cs, -jl * w * w + cs, -j12 * w * w,
         0.0, -j12 * w * w, -j2 * w * w + jw * c2;
    const Eigen::Matrix3cd exact = a.inverse();  // columns: torque on motor 0, -, on drive 1
    Eigen::Matrix2cd z;
    z << -j1 * w * w + jw * c1, -j12 * w * w, -j12 * w * w, -j2 * w * w + jw * c2;
    const SmallMatrix rigid = z.inverse();
    DriveSplits splits(2);
    splits.motor_share(0) = share;
    splits.mode_frequency(0) = mode;
    splits.damping_ratio(0) = zeta;
    const DrivesAtRest rest{{0.0, 0.0}, {c1, c2}, {j1, j2}, {0.0, 0.0}, {}};
    for (bool load_side : {false, true}) {
      splits.load_side[0] = load_side;
      const SmallMatrix split =
          SplitDrivesResponse(rigid, SmallReals::Constant(2, std::nan("")), w, splits, rest);
      for (int column : {0, 1}) {
        const SmallVector model = split.col(column);
        const int input = column == 0 ? 0 : 2;
        const std::complex<double> drive0 = exact(load_side ? 1 : 0, input), drive1 = exact(2, input);
        EXPECT_LT(std::abs(model(0) - drive0), 1e-9 * std::abs(drive0)) << "column " << column;
        EXPECT_LT(std::abs(model(1) - drive1), 1e-9 * std::abs(drive1)) << "column " << column;
      }
    }
  }
}

// The pair above with the shaft in drive 1 (motor-side angle), solved directly on (drive 0,
// motor 1, load 1): the diagnosis' split at drive 0 with CoupledTwin's parameters gives the same
// plant, and so does a gear at either drive with its twin's play, at any amplitude.
TEST(CoupledTwin, AMotorSideSplitInOneDriveOfACoupledPairIsExactlyOneInTheOther) {
  const double j1 = 2.0, j2 = 1.5, j12 = -0.6, c1 = 0.3, c2 = 0.2, share = 0.4;
  const double jm = share * j2, jl = j2 - jm, shaft = 50.0, shaft_c = 0.08;
  const double reduced = jm * jl / j2, mode = std::sqrt(shaft / reduced);
  const double zeta = shaft_c / (2.0 * reduced * mode);
  DrivesAtRest rest{{0.0, 0.0}, {c1, c2}, {j1, j2}, {0.0, 0.0}, {}};
  rest.inertia_matrix = (Eigen::Matrix2d() << j1, j12, j12, j2).finished();
  const auto twin = CoupledTwin(rest, 1, share, mode, zeta, 0.0);
  ASSERT_TRUE(twin.has_value());
  EXPECT_EQ(twin->drive, 0);
  DriveSplits at_twin(2);
  at_twin.motor_share(0) = twin->motor_share;
  at_twin.mode_frequency(0) = twin->mode_frequency;
  at_twin.damping_ratio(0) = twin->damping_ratio;
  for (double w : {0.5, 0.7 * mode, mode, 1.4 * mode, 60.0}) {
    SCOPED_TRACE("w " + std::to_string(w));
    const std::complex<double> jw(0.0, w), cs = shaft + jw * shaft_c;
    Eigen::Matrix3cd a;
    a << -j1 * w * w + jw * c1, 0.0, -j12 * w * w,
         0.0, -jm * w * w + jw * c2 + cs, -cs,
         -j12 * w * w, -cs, -jl * w * w + cs;
    const Eigen::Matrix3cd exact = a.inverse();  // rows and columns: drive 0, motor 1, load 1
    Eigen::Matrix2cd z;
    z << -j1 * w * w + jw * c1, -j12 * w * w, -j12 * w * w, -j2 * w * w + jw * c2;
    const SmallMatrix rigid = z.inverse();
    const SmallMatrix split =
        SplitDrivesResponse(rigid, SmallReals::Constant(2, std::nan("")), w, at_twin, rest);
    for (int row : {0, 1}) {
      for (int column : {0, 1}) {
        const std::complex<double> direct = exact(row, column);
        EXPECT_LT(std::abs(split(row, column) - direct), 1e-9 * std::abs(direct))
            << row << "," << column;
      }
    }
  }
  const double play = 0.02;
  const auto gear_twin = CoupledTwin(rest, 1, share, 0.0, 0.0, play);
  ASSERT_TRUE(gear_twin.has_value());
  DriveSplits gear(2), gear_at_twin(2);
  gear.motor_share(1) = share;
  gear.gear_play(1) = play;
  gear_at_twin.motor_share(0) = gear_twin->motor_share;
  gear_at_twin.gear_play(0) = gear_twin->gear_play;
  for (double w : {0.5, 2.0, 8.0}) {
    const std::complex<double> jw(0.0, w);
    Eigen::Matrix2cd z;
    z << -j1 * w * w + jw * c1, -j12 * w * w, -j12 * w * w, -j2 * w * w + jw * c2;
    const SmallMatrix rigid = z.inverse();
    const SmallMatrix one = SplitDrivesResponse(rigid, SmallReals::Ones(2), w, gear, rest);
    const SmallMatrix other = SplitDrivesResponse(rigid, SmallReals::Ones(2), w, gear_at_twin, rest);
    EXPECT_LT((one - other).norm(), 1e-8 * one.norm()) << "w " << w;
    EXPECT_GT((one - rigid).norm(), 1e-3 * rigid.norm()) << "the gear acts at w " << w;
  }
}

TEST(CoupledTwin, DrivesThatDoNotCoupleHaveNone) {
  DrivesAtRest rest{{0.0, 0.0}, {0.3, 0.2}, {2.0, 1.5}, {0.0, 0.0}, {}};
  rest.inertia_matrix = (Eigen::Matrix2d() << 2.0, 0.0, 0.0, 1.5).finished();
  EXPECT_FALSE(CoupledTwin(rest, 1, 0.4, 10.0, 0.05, 0.0).has_value());
  // A load too light for the coupling (kappa^2 = 0.12 above its share 0.05) has no twin either.
  rest.inertia_matrix = (Eigen::Matrix2d() << 2.0, -0.6, -0.6, 1.5).finished();
  EXPECT_FALSE(CoupledTwin(rest, 1, 0.95, 10.0, 0.05, 0.0).has_value());
}

// The first harmonic b1 = (2 / pi) int_0^pi F(V sin p) sin p dp of the friction law
// F(v) = [Fc + (Fs - Fc) exp(-(v / vs)^2)] sign(v), by composite Simpson.
double FrictionFirstHarmonic(double coulomb, double excess, double stribeck_velocity,
                             double velocity_amplitude) {
  const double pi = std::acos(-1.0);
  const int n = 20000;
  const double h = pi / n;
  auto integrand = [&](double p) {
    const double v = velocity_amplitude * std::sin(p);
    const double x = v / stribeck_velocity;
    return (coulomb + excess * std::exp(-x * x)) * std::sin(p);
  };
  double sum = integrand(0.0) + integrand(pi);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * integrand(i * h);
  return (2.0 / pi) * sum * h / 3.0;
}

// y = P (u - f), f_c the first harmonic of input c's friction, in phase with the velocity
// j omega y_c: the residual of that balance relative to |y|.
double HarmonicBalanceResidual(const SmallMatrix& plant, int column, double amplitude,
                               double omega, const FrictionLaws& laws, const SmallVector& y) {
  SmallVector balance = plant.col(column) * amplitude;
  for (int c = 0; c < laws.rows(); ++c) {
    const double velocity = omega * std::abs(y(c));
    const double b1 = FrictionFirstHarmonic(laws(c, 0), laws(c, 1), laws(c, 2), velocity);
    balance -= plant.col(c) * (std::complex<double>(0.0, b1) * y(c) / std::abs(y(c)));
  }
  return (y - balance).norm() / y.norm();
}

TEST(FrictionAtSeveralInputs, SolvesTheHarmonicBalanceOfTheLaws) {
  using cd = std::complex<double>;
  SmallMatrix two(2, 2);
  two << cd(0.8, -0.5), cd(0.2, 0.1), cd(0.15, -0.05), cd(0.6, -0.7);
  FrictionLaws two_laws(2, 3);
  two_laws << 0.03, 0.02, 0.5,  //
      0.02, 0.0, 1.0;
  SmallMatrix three(3, 3);
  three << cd(0.9, -0.3), cd(0.1, 0.05), cd(-0.05, 0.02),  //
      cd(0.12, -0.04), cd(0.5, -0.9), cd(0.08, 0.0),       //
      cd(-0.1, 0.02), cd(0.07, -0.02), cd(1.1, -0.2);
  FrictionLaws three_laws(3, 3);
  three_laws << 0.01, 0.03, 0.2,  //
      0.02, 0.01, 2.0,            //
      0.0, 0.0, 1.0;              // no friction at the third input
  struct Case {
    const SmallMatrix* plant;
    const FrictionLaws* laws;
  };
  for (const Case& k : {Case{&two, &two_laws}, Case{&three, &three_laws}}) {
    for (int column = 0; column < k.plant->cols(); ++column) {
      for (double omega : {0.3, 3.0, 30.0}) {
        const double amplitude = 1.0;
        const SmallVector y = FrictionColumn(*k.plant, column, amplitude, omega, *k.laws) *
                              amplitude;
        SCOPED_TRACE("inputs " + std::to_string(k.plant->cols()) + " column " +
                     std::to_string(column) + " omega " + std::to_string(omega));
        ASSERT_TRUE(y.allFinite());
        EXPECT_LT(HarmonicBalanceResidual(*k.plant, column, amplitude, omega, *k.laws, y), 1e-7);
        // Friction opposes the motion: the driven channel moves less than without it.
        EXPECT_LT(std::abs(y(column)), std::abs((*k.plant)(column, column)) * amplitude);
      }
    }
  }
}

TEST(FrictionAtSeveralInputs, AnInputItsCouplingCannotMoveSticks) {
  // Drive input 0; input 1 sees only the coupling, below its friction: it stays still, held by
  // a force f = P10 u / P11 no larger than its static friction, and output 0 moves as the
  // plant with input 1 held: (P00 - P01 P10 / P11) u.
  using cd = std::complex<double>;
  SmallMatrix plant(2, 2);
  plant << cd(0.8, -0.5), cd(0.2, 0.1), cd(0.15, -0.05), cd(0.6, -0.7);
  FrictionLaws laws(2, 3);
  laws << 0.0, 0.0, 1.0,  //
      0.3, 0.1, 1.0;
  const double amplitude = 1.0;
  const SmallVector y = FrictionColumn(plant, 0, amplitude, 2.0, laws) * amplitude;
  const cd hold = plant(1, 0) * amplitude / plant(1, 1);
  const double pi = std::acos(-1.0);
  ASSERT_LT(std::abs(hold), 4.0 / pi * (0.3 + 0.1));
  EXPECT_LT(std::abs(y(1)), 1e-6 * std::abs(y(0)));
  const cd held = (plant(0, 0) - plant(0, 1) * plant(1, 0) / plant(1, 1)) * amplitude;
  EXPECT_NEAR(std::abs(y(0) - held), 0.0, 1e-6 * std::abs(held));
}

}  // namespace
}  // namespace rdesign::diagnosis::internal
