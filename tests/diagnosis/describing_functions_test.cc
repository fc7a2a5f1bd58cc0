// The describing functions' numerics against independent computations: Dawson's integral
// against published values, the two-mass gear's motor amplitude against a plain bisection of
// its defining equation.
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

}  // namespace
}  // namespace rdesign::diagnosis::internal
