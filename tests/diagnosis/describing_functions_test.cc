// The describing functions' numerics against independent computations: Dawson's integral
// against published values, the two-mass gear's motor amplitude against a plain bisection of
// its defining equation, friction at several inputs against the harmonic balance of the
// friction laws integrated by quadrature.
#include "diagnosis/describing_functions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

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

// The motor amplitude A of the gear solves A = engaged / |s + (1 - s) N_b(A / b)|.
double MotorAmplitudeByBisection(double engaged, double half_width, double share) {
  double lo = engaged, hi = engaged / share;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    const double d = std::abs(share + (1.0 - share) * BacklashDescribingFunction(mid, half_width));
    (mid - engaged / d > 0.0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(GearBacklash, MotorSideFactorSolvesItsAmplitudeEquation) {
  const std::complex<double> response(0.3, -0.4);  // |response| = 0.5
  for (double share : {0.05, 0.3, 0.7, 0.98}) {
    for (double half_width : {1e-3, 0.05, 0.2, 0.49, 2.0}) {
      const double amplitude = 1.0;
      const double engaged = amplitude * std::abs(response);
      const double a = MotorAmplitudeByBisection(engaged, half_width, share);
      const std::complex<double> expected =
          1.0 / (share + (1.0 - share) * BacklashDescribingFunction(a, half_width));
      const std::complex<double> motor =
          GearBacklashFactor(response, amplitude, half_width, share, false);
      const std::complex<double> load =
          GearBacklashFactor(response, amplitude, half_width, share, true);
      SCOPED_TRACE("share " + std::to_string(share) + " half_width " + std::to_string(half_width));
      EXPECT_NEAR(std::abs(motor - expected), 0.0, 1e-9 * std::abs(expected));
      EXPECT_NEAR(std::abs(load - expected * BacklashDescribingFunction(a, half_width)), 0.0,
                  1e-9 * std::abs(expected));
    }
  }
}

TEST(GearBacklash, PlayWiderThanTheMotionLeavesTheMotorAlone) {
  // Never engaged: the motor carries its own inertia only, a gain of 1 / share.
  const std::complex<double> f = GearBacklashFactor({0.0, 1.0}, 1.0, 10.0, 0.25, false);
  EXPECT_NEAR(f.real(), 4.0, 1e-12);
  EXPECT_NEAR(f.imag(), 0.0, 1e-12);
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
