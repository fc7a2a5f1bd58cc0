// Tests of the suite's physics against closed forms and independent methods.
#include <algorithm>
#include <cmath>
#include <functional>

#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "chain_effects.h"
#include "electromechanical.h"
#include "plant_catalogue.h"
#include "plants.h"
#include "rig.h"
#include "time_domain.h"

namespace physical_suite {
namespace {

double Relative(Complex a, Complex b) { return std::abs(a - b) / std::abs(b); }

// Roots of a frequency equation f(beta l) = 0, bracketed on a fine grid and bisected.
std::vector<double> Roots(const std::function<double(double)>& f, double lo, double hi, int count) {
  std::vector<double> roots;
  const int grid = 20000;
  double a = lo, fa = f(a);
  for (int k = 1; k <= grid && static_cast<int>(roots.size()) < count; ++k) {
    const double b = lo + (hi - lo) * k / grid, fb = f(b);
    if (fa * fb < 0.0) {
      double x0 = a, x1 = b;
      for (int it = 0; it < 200; ++it) {
        const double mid = 0.5 * (x0 + x1);
        (f(x0) * f(mid) <= 0.0 ? x1 : x0) = mid;
      }
      roots.push_back(0.5 * (x0 + x1));
    }
    a = b;
    fa = fb;
  }
  return roots;
}

double BeamFrequency(double beta_l, const ArmParameters& p) {
  return beta_l * beta_l * std::sqrt(p.EI / (p.rho_a * std::pow(p.length, 4)));
}

TEST(PhysicalSuiteFlexibleArmFe, WithAHugeHubTheModesAreThoseOfTheClampedFreeBeam) {
  ArmParameters p{2.0, 0.6, 0.8, 0.0, 1e9, 0.02};
  const ArmFe arm = BuildArmFe(p);
  const double beta_l[3] = {1.8751041, 4.6940911, 7.8547574};
  for (int n = 0; n < 3; ++n)
    EXPECT_NEAR(arm.natural_frequencies(n) / BeamFrequency(beta_l[n], p), 1.0, 5e-5) << n;
}

TEST(PhysicalSuiteFlexibleArmFe, WithoutHubInertiaTheModesAreThoseOfThePinnedFreeBeam) {
  ArmParameters p{2.0, 0.6, 0.8, 0.0, 0.0, 0.02};
  const ArmFe arm = BuildArmFe(p);
  // tan(beta l) = tanh(beta l).
  const auto roots = Roots([](double x) { return std::sin(x) * std::cosh(x) - std::cos(x) * std::sinh(x); },
                           1.0, 12.0, 3);
  ASSERT_EQ(roots.size(), 3u);
  EXPECT_NEAR(roots[0], 3.9266, 1e-4);
  // Its third mode (beta l = 10.2) is the most demanding: cubic elements converge as h^4.
  for (int n = 0; n < 3; ++n)
    EXPECT_NEAR(arm.natural_frequencies(n) / BeamFrequency(roots[n], p), 1.0, 2e-4) << n;
}

TEST(PhysicalSuiteFlexibleArmFe, ATipMassOnAClampedBeamMatchesTheFrequencyEquation) {
  ArmParameters p{2.0, 0.6, 0.8, 0.2, 1e9, 0.02};
  const double mu = p.tip_mass / (p.rho_a * p.length);
  // 1 + cos x cosh x + mu x (cos x sinh x - sin x cosh x) = 0.
  const auto roots = Roots(
      [mu](double x) {
        return 1 + std::cos(x) * std::cosh(x) + mu * x * (std::cos(x) * std::sinh(x) - std::sin(x) * std::cosh(x));
      },
      0.5, 12.0, 3);
  ASSERT_EQ(roots.size(), 3u);
  const ArmFe arm = BuildArmFe(p);
  for (int n = 0; n < 3; ++n)
    EXPECT_NEAR(arm.natural_frequencies(n) / BeamFrequency(roots[n], p), 1.0, 5e-5) << n;
}

TEST(PhysicalSuiteFlexibleArmFe, ModalDampingGivesTheStatedRatioOnEveryElasticMode) {
  const ArmParameters p{2.0, 0.6, 0.8, 0.2, 0.02, 0.03};
  const ArmFe arm = BuildArmFe(p, 8);
  Eigen::ComplexEigenSolver<Eigen::MatrixXd> eig(arm.rig.ToStateSpace().A);
  std::vector<Complex> modes;
  for (int k = 0; k < eig.eigenvalues().size(); ++k)
    if (eig.eigenvalues()(k).imag() > 1.0) modes.push_back(eig.eigenvalues()(k));
  std::sort(modes.begin(), modes.end(), [](Complex a, Complex b) { return std::abs(a) < std::abs(b); });
  ASSERT_GE(modes.size(), 3u);
  for (int n = 0; n < 3; ++n) {
    EXPECT_NEAR(-modes[n].real() / std::abs(modes[n]), p.damping_ratio, 1e-7) << n;
    EXPECT_NEAR(std::abs(modes[n]) / arm.natural_frequencies(n), 1.0, 1e-7) << n;
  }
}

TEST(PhysicalSuiteFlexibleArmFe, TheHubWithSixClampedModesMatchesTheFullModelUpToPastTheThirdMode) {
  for (const ArmParameters& p : {ArmParameters{2.0, 0.6, 0.8, 0.2, 0.02, 0.02},
                                 ArmParameters{1.3, 0.9, 1.0, 0.05, 0.006, 0.01}}) {
    const ArmFe full = BuildArmFe(p);
    const ElectroMechanical reduced = ReducedArm(p, 6);
    const Eigen::VectorXd w_reduced = NaturalFrequencies(reduced.K, reduced.M);
    for (int n = 0; n < 3; ++n) EXPECT_NEAR(w_reduced(n) / full.natural_frequencies(n), 1.0, 1e-4) << n;
    double worst = 0.0;
    for (double w : LogGrid(full.natural_frequencies(0) / 12, 1.6 * full.natural_frequencies(2), 200))
      worst = std::max(worst, (reduced.Response(w) - full.rig.Response(w)).cwiseAbs().cwiseQuotient(
                                  full.rig.Response(w).cwiseAbs()).maxCoeff());
    EXPECT_LT(worst, 2e-3);
  }
}

TEST(PhysicalSuiteTwoMassDrive, ResonanceAndAntiresonanceAreAtTheClosedForms) {
  DcDrive d;
  d.voltage_driven = false;
  d.J = 3e-4;
  d.b = 0.0;
  const double JM = 1e-4, JL = 2e-4, k = 5.0;
  ElectroMechanical rig = BuildDcDrive(d);
  const int motor = SplitMotor(rig, 0, JM, 0.0, /*sensor_on_motor=*/true);
  Connect(rig, motor, 0, k, 0.0);
  const double w_res = std::sqrt(k * (JM + JL) / (JM * JL)), w_anti = std::sqrt(k / JL);
  const Eigen::VectorXd w = NaturalFrequencies(rig.K, rig.M);
  ASSERT_EQ(w.size(), 1);
  EXPECT_NEAR(w(0) / w_res, 1.0, 1e-12);
  const StateSpace ss = rig.ToStateSpace();
  // The motor-side response vanishes at the anti-resonance (no damping) and not next to it.
  EXPECT_LT(std::abs(ss.Response(w_anti)(0, 0)), 1e-9 * std::abs(ss.Response(0.9 * w_anti)(0, 0)));
  // With the sensor on the load the anti-resonance is gone.
  ElectroMechanical load_side = BuildDcDrive(d);
  Connect(load_side, SplitMotor(load_side, 0, JM, 0.0, false), 0, k, 0.0);
  const Complex h = load_side.ToStateSpace().Response(w_anti)(0, 0);
  const Complex rigid = d.KT / (Complex(0.0, w_anti) * Complex(0.0, w_anti) * (JM + JL));
  EXPECT_NEAR(std::abs(h / rigid), 1.0 / (1.0 - std::pow(w_anti / w_res, 2)), 1e-9);
}

TEST(PhysicalSuiteDcDrive, TheRigMatchesTheHandDerivedTransferFunction) {
  for (bool voltage : {true, false}) {
    for (bool velocity : {true, false}) {
      DcDrive d{voltage, 1.7, 2.2e-3, 0.06, 0.06, 2.5e-4, 3e-5, velocity};
      const StateSpace ss = BuildDcDrive(d).ToStateSpace();
      const TransferFunction tf = DcDriveTransferFunction(d);
      for (double w : {0.3, 10.0, 700.0, 5e4})
        EXPECT_LT(Relative(ss.Response(w)(0, 0), tf.Response(w)), 1e-10) << voltage << velocity << w;
    }
  }
}

TEST(PhysicalSuiteElectroMechanical, SecondOrderAndStateSpaceResponsesAgree) {
  ElectroMechanical rig = BuildStewartPair(StewartPair{});
  const int motor = SplitMotor(rig, 0, 0.004, 0.002, true);
  Connect(rig, motor, 0, 300.0, 0.05);
  rig.velocity_output(1, 1) = 0.3;
  const ArmFe arm = BuildArmFe({2.0, 0.6, 0.8, 0.2, 0.02, 0.02}, 8);
  for (const ElectroMechanical& r : {rig, arm.rig})
    for (double w : {0.5, 80.0, 3000.0}) {
      const Eigen::MatrixXcd a = r.Response(w), b = r.ToStateSpace().Response(w);
      EXPECT_LT((a - b).norm() / b.norm(), 1e-9) << w;
    }
}

TEST(PhysicalSuiteStewartPair, TheRigMatchesTheMathNotesTransferMatrix) {
  const StewartPair p;
  const StateSpace ss = BuildStewartPair(p).ToStateSpace();
  for (double w : {1.0, 37.0, 900.0}) {
    const Complex s(0.0, w);
    Eigen::Matrix2cd G1 = Eigen::Matrix2cd::Zero(), G2 = Eigen::Matrix2cd::Zero();
    for (int i = 0; i < 2; ++i) {
      const StewartLeg& l = p.legs[i];
      const double kcs = l.Kc * l.Ks, r = l.R + kcs * l.Kf;
      const double a1 = l.B / l.J + r / l.L, a2 = (l.Ke * l.KT + l.B * r) / (l.J * l.L);
      G1(i, i) = kcs * l.KT / (l.J * l.L) / (s * s + a1 * s + a2);
      G2(i, 1 - i) = p.J12 / kcs * (l.L / l.KT * s * s + r / l.KT * s);
    }
    const Eigen::Matrix2cd P = (Eigen::Matrix2cd::Identity() + G1 * G2).inverse() * G1 * p.legs[0].KV / s;
    const Eigen::MatrixXcd H = ss.Response(w);
    EXPECT_LT((H - P).norm() / P.norm(), 1e-10) << w;
  }
}

TEST(PhysicalSuiteSineDwell, ALinearRigGivesItsExactFrequencyResponse) {
  const ArmFe arm = BuildArmFe({2.0, 0.6, 0.8, 0.2, 0.02, 0.02}, 8);
  for (const ElectroMechanical& core : {arm.rig, BuildStewartPair(StewartPair{})}) {
    const StateSpace ss = core.ToStateSpace();
    RigSimulator sim(ss, {});
    for (double w : {0.7, 13.0, 160.0}) {
      const Eigen::VectorXcd u = Eigen::VectorXcd::Unit(core.inputs(), 0) * 0.3;
      const Eigen::VectorXcd y = SineDwell(sim, w, u);
      const Eigen::VectorXcd exact = ss.Response(w) * u;
      EXPECT_LT((y - exact).norm() / exact.norm(), 1e-4) << w;
    }
  }
}

// The held staircase of a sampled cosine, simulated on a grid of q steps per sample.
struct Staircase {
  double Ts, tc, w;
  int q;
  double At(int step) const {  // input value on fine step `step`
    const double t = step * Ts / q - tc;
    const int sample = static_cast<int>(std::floor(t / Ts + 1e-9));
    return std::cos(w * sample * Ts);
  }
};

TEST(PhysicalSuiteSampledDataHold, TheSimulatedStaircaseHasTheHoldsFirstHarmonic) {
  DcDrive d{true, 1.7, 2.2e-3, 0.06, 0.06, 2.5e-4, 3e-5, false};
  const StateSpace ss = BuildDcDrive(d).ToStateSpace();
  const double Ts = 1e-3, tc = 0.375e-3;
  const int samples_per_period = 20, q = 16;
  const double w = 2.0 * M_PI / (samples_per_period * Ts);
  RigSimulator sim(ss, {});
  sim.Start(Ts / q, ss.SteadyStatePhasor(w, Eigen::VectorXcd::Ones(1)).real());
  const Staircase u{Ts, tc, w, q};
  std::vector<double> t, y;
  const int per_period = samples_per_period * q;
  for (int k = 0; k < 40 * per_period; ++k) {
    const Eigen::VectorXd uk = Eigen::VectorXd::Constant(1, u.At(k));
    sim.Step(uk, uk);
    if (k >= 36 * per_period) {
      t.push_back((k + 1) * Ts / q);
      y.push_back(sim.Output(uk)(0));
    }
  }
  const Complex measured = FirstHarmonic(t, y, w);
  const Complex expected = SampledDataHold({0}, Ts, tc).Factor(w) * ss.Response(w)(0, 0);
  EXPECT_LT(Relative(measured, expected), 2e-3);
}

// x[k+1] = Phi x[k] + Gamma_a u[k-m-1] + Gamma_b u[k-m] for t_c = (m + alpha) Ts.
Complex ModifiedZTransform(const StateSpace& ss, double Ts, double tc, double w) {
  const int m = static_cast<int>(std::floor(tc / Ts));
  const double alpha = tc / Ts - m;
  auto zoh = [&](double tau) {
    return DiscretizeFirstOrderHold(ss.A, ss.B, tau);
  };
  const Discretized late = zoh((1.0 - alpha) * Ts), early = zoh(alpha * Ts);
  const Eigen::MatrixXd Gb = late.Gamma0, Ga = late.Phi * early.Gamma0;
  const Eigen::MatrixXd Phi = (ss.A * Ts).exp();
  const Complex z = std::exp(Complex(0.0, w * Ts));
  Eigen::MatrixXcd zI_Phi = -Phi.cast<Complex>();
  zI_Phi.diagonal().array() += z;
  const Eigen::MatrixXcd Gamma = Gb.cast<Complex>() + Ga.cast<Complex>() / z;
  return (ss.C.cast<Complex>() * zI_Phi.partialPivLu().solve(Gamma))(0, 0) * std::pow(z, -m);
}

TEST(PhysicalSuiteDigitalMeasurement, TheAliasSumEqualsTheModifiedZTransformAndTheSimulation) {
  DcDrive d{true, 1.7, 2.2e-3, 0.06, 0.06, 2.5e-4, 3e-5, false};
  for (double tc : {0.4e-3, 1.3e-3}) {
    Rig rig;
    rig.core = BuildDcDrive(d);
    const double Ts = 1e-3;
    rig.digital = Rig::Digital{Ts, tc, 400};
    const StateSpace ss = rig.core.ToStateSpace();
    const int samples_per_period = 25;
    const double w = 2.0 * M_PI / (samples_per_period * Ts);
    const Complex alias_sum = rig.Measure({w}, 1.0)[0](0, 0);
    const Complex z_transform = ModifiedZTransform(ss, Ts, tc, w);
    EXPECT_LT(Relative(alias_sum, z_transform), 1e-6) << tc;
    // Simulated: the staircase through the plant, outputs taken at the sample instants.
    const int q = 20;  // t_c on the simulation grid
    RigSimulator sim(ss, {});
    sim.Start(Ts / q, Eigen::VectorXd::Zero(ss.states()));
    const Staircase u{Ts, tc, w, q};
    std::vector<double> t, y;
    for (int k = 0; k < 300 * samples_per_period * q; ++k) {
      const Eigen::VectorXd uk = Eigen::VectorXd::Constant(1, u.At(k));
      sim.Step(uk, uk);
      if ((k + 1) % q == 0 && k >= 296 * samples_per_period * q) {
        t.push_back((k + 1) * Ts / q);
        y.push_back(sim.Output(uk)(0));
      }
    }
    EXPECT_LT(Relative(FirstHarmonic(t, y, w), z_transform), 1e-6) << tc;
  }
}

TEST(PhysicalSuiteRateLimitedDrive, BelowTheLimitItIsTheFirstOrderDrive) {
  const RateLimitedDrive drive({0}, 2e-3, 1e9);
  for (double w : {3.0, 500.0, 4000.0})
    EXPECT_LT(Relative(drive.DescribingFunction(w, 1.0), FirstOrderDrive({0}, 2e-3).Factor(w)), 1e-5);
}

TEST(PhysicalSuiteRateLimitedDrive, FarAboveTheLimitTheOutputIsATriangleWave) {
  // A fast drive slewing at `rate` the whole time: a triangle of slope rate, first harmonic
  // amplitude 4 rate / (pi w).
  const double rate = 2.0, w = 50.0, amplitude = 100.0;
  const RateLimitedDrive drive({0}, 1e-6, rate);
  EXPECT_NEAR(std::abs(drive.DescribingFunction(w, amplitude)) * amplitude, 4.0 * rate / (M_PI * w),
              1e-3 * 4.0 * rate / (M_PI * w));
}


// A current-driven drive split into motor and load with nothing between them yet.
ElectroMechanical SplitDrive(double JM, double JL, bool sensor_on_motor, int* motor) {
  DcDrive d;
  d.voltage_driven = false;
  d.KT = 1.0;
  d.J = JM + JL;
  d.b = 1e-4;
  ElectroMechanical rig = BuildDcDrive(d);
  *motor = SplitMotor(rig, 0, JM, 1e-4, sensor_on_motor);
  return rig;
}

Eigen::VectorXd Direction(int n, int plus, int minus) {
  Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
  d(plus) = 1.0;
  if (minus >= 0) d(minus) = -1.0;
  return d;
}

TEST(PhysicalSuiteGearBacklash, WithoutPlayTheDriveIsRigidAndWithHugePlayOnlyTheMotorMoves) {
  int motor = 0;
  const ElectroMechanical rig = SplitDrive(1e-4, 2e-4, true, &motor);
  const Eigen::VectorXd d = Direction(2, motor, 0);
  DcDrive rigid{false, 1.0, 1e-3, 0.0, 1.0, 3e-4, 1e-4, false};
  DcDrive motor_only = rigid;
  motor_only.J = 1e-4;
  for (double w : {2.0, 40.0}) {
    for (auto [play, reference] : {std::pair{1e-12, rigid}, std::pair{1e6, motor_only}}) {
      RigSimulator sim(rig.ToStateSpace(), {{MakePort(rig, d), std::make_shared<GearBacklash>(play, 1e4)}});
      const Complex y = SineDwell(sim, w, Eigen::VectorXcd::Constant(1, 0.2))(0);
      EXPECT_LT(Relative(y / 0.2, DcDriveTransferFunction(reference).Response(w)), 2e-3) << w << " " << play;
    }
  }
}

TEST(PhysicalSuiteGearBacklash, AnImpactIsPlasticAndConservesMomentum) {
  int motor = 0;
  ElectroMechanical rig = SplitDrive(1e-4, 3e-4, true, &motor);
  rig.C.setZero();
  const StateSpace ss = rig.ToStateSpace();
  RigSimulator sim(ss, {{MakePort(rig, Direction(2, motor, 0)), std::make_shared<GearBacklash>(1e-3, 0.0)}});
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(ss.states());
  x0(2 + motor) = 0.5;  // the motor turns at 0.5 rad/s, the load is at rest, 1 mrad of play
  sim.Start(1e-4, x0);
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(1);
  for (int k = 0; k < 200; ++k) sim.Step(u, u);
  const double common = 1e-4 * 0.5 / 4e-4;
  EXPECT_NEAR(sim.state()(2 + motor), common, 1e-9);
  EXPECT_NEAR(sim.state()(2), common, 1e-9);
  // The teeth rest against each other at the play's edge.
  EXPECT_NEAR(sim.state()(motor) - sim.state()(0), 1e-3, 2e-5);
}

// Den Hartog's continuous-sliding solution of m v' = F0 cos(wt) - Fc sign(v): v changes sign at
// w t = theta0 (+ pi) with sin theta0 = -pi Fc / (2 F0); on the positive half
// v = (F0/(m w)) (sin wt - sin theta0) - (Fc/m)(t - t0).
Complex DenHartogVelocity(double m, double F0, double Fc, double w) {
  const double theta0 = std::asin(-M_PI * Fc / (2.0 * F0)), t0 = theta0 / w, T = 2.0 * M_PI / w;
  const int n = 200000;
  Complex V = 0.0;
  for (int k = 0; k < n; ++k) {
    const double t = t0 + (k + 0.5) * (T / 2) / n;
    const double v = F0 / (m * w) * (std::sin(w * t) - std::sin(theta0)) - Fc / m * (t - t0);
    V += v * std::exp(Complex(0.0, -w * t));
  }
  return 2.0 * (2.0 / T) * V * (T / 2) / static_cast<double>(n);  // odd symmetry doubles the half
}

TEST(PhysicalSuiteStribeckFriction, ADrivenMassSlidesAsDenHartogsExactSolution) {
  ElectroMechanical rig = ElectroMechanical::Zero(1, 0, 1, 1);
  rig.M(0, 0) = 0.02;
  rig.force_input(0, 0) = 1.0;
  rig.velocity_output(0, 0) = 1.0;
  const double F0 = 1.0, Fc = 0.25, w = 15.0;
  RigSimulator sim(rig.ToStateSpace(), {{MakePort(rig, Direction(1, 0, -1)),
                                         std::make_shared<StribeckFriction>(Fc, Fc, 1.0)}});
  DwellOptions options;
  options.settle_periods = 30;
  options.steps_per_period = 2048;
  const Complex v = SineDwell(sim, w, Eigen::VectorXcd::Constant(1, F0), options)(0);
  const Complex exact = DenHartogVelocity(0.02, F0, Fc, w);
  EXPECT_LT(Relative(v, exact), 2e-3);
  // And it is not the frictionless response.
  EXPECT_GT(Relative(v, F0 / Complex(0.0, 0.02 * w)), 0.05);
}

TEST(PhysicalSuiteStribeckFriction, BelowTheBreakawayLevelTheDriveSticks) {
  ElectroMechanical rig = ElectroMechanical::Zero(1, 0, 1, 1);
  rig.M(0, 0) = 0.02;
  rig.C(0, 0) = 0.01;
  rig.force_input(0, 0) = 1.0;
  rig.position_output(0, 0) = 1.0;
  RigSimulator sim(rig.ToStateSpace(), {{MakePort(rig, Direction(1, 0, -1)),
                                         std::make_shared<StribeckFriction>(0.3, 0.5, 0.01)}});
  sim.Start(1e-3, Eigen::VectorXd::Zero(2));
  double largest = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const Eigen::VectorXd u0 = Eigen::VectorXd::Constant(1, 0.45 * std::cos(3.0 * k * 1e-3));
    const Eigen::VectorXd u1 = Eigen::VectorXd::Constant(1, 0.45 * std::cos(3.0 * (k + 1) * 1e-3));
    sim.Step(u0, u1);
    largest = std::max(largest, std::abs(sim.state()(1)));
  }
  EXPECT_LT(largest, 1e-12);
}

TEST(PhysicalSuiteIwanJoint, UnloadingFollowsMasingsRule) {
  // Four Jenkins elements, springs 1 each, thresholds 0.5, 1, 1.5, 2: virgin curve F0(x).
  IwanJoint joint({1, 1, 1, 1}, {0.5, 1.0, 1.5, 2.0});
  auto virgin = [](double x) {
    double f = 0.0;
    for (double th : {0.5, 1.0, 1.5, 2.0}) f += std::clamp(x, -th, th);
    return f;
  };
  const double X = 1.7;
  for (int k = 1; k <= 170; ++k) joint.Commit(X * k / 170.0, 0.0);
  EXPECT_NEAR(joint.JenkinsForce(X), virgin(X), 1e-12);
  for (int k = 1; k <= 300; ++k) {
    const double x = X - 3.0 * k / 300.0;  // unload to -1.3
    joint.Commit(x, 0.0);
    EXPECT_NEAR(joint.JenkinsForce(x), virgin(X) - 2.0 * virgin((X - x) / 2.0), 1e-12) << x;
  }
}

}  // namespace
}  // namespace physical_suite
