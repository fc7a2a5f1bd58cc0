#include <cmath>
#include <complex>

#include <gtest/gtest.h>

#include "rdesign/core/frequency.h"
#include "rdesign/core/polynomial.h"
#include "rdesign/core/status.h"
#include "rdesign/core/transfer_function.h"

namespace rdesign {
namespace {

TEST(Polynomial, FromRootsExpandsConjugatePairsToRealCoefficients) {
  // (s + 1)(s^2 + 2 s + 5) = s^3 + 3 s^2 + 7 s + 5
  const Polynomial p = Polynomial::FromRoots({{-1, 0}, {-1, 2}, {-1, -2}});
  ASSERT_EQ(p.degree(), 3);
  EXPECT_DOUBLE_EQ(p.descending()[0], 1.0);
  EXPECT_DOUBLE_EQ(p.descending()[1], 3.0);
  EXPECT_DOUBLE_EQ(p.descending()[2], 7.0);
  EXPECT_DOUBLE_EQ(p.descending()[3], 5.0);
}

TEST(Polynomial, RootsRecoverKnownRootsIncludingExactZeros) {
  const Polynomial p = Polynomial(std::vector<double>{1, -6, 11, -6, 0});  // s(s-1)(s-2)(s-3)
  auto roots = p.Roots();
  ASSERT_EQ(roots.size(), 4u);
  std::vector<double> re;
  for (auto r : roots) {
    EXPECT_NEAR(r.imag(), 0.0, 1e-12);
    re.push_back(r.real());
  }
  std::sort(re.begin(), re.end());
  EXPECT_EQ(re[0], 0.0);
  EXPECT_NEAR(re[1], 1.0, 1e-12);
  EXPECT_NEAR(re[2], 2.0, 1e-12);
  EXPECT_NEAR(re[3], 3.0, 1e-12);
}

TEST(Polynomial, EvaluatesAtComplexPointsByHorner) {
  const Polynomial p(std::vector<double>{2, 0, -1});  // 2 s^2 - 1
  const std::complex<double> s(0.5, 1.5);
  const std::complex<double> expected = 2.0 * s * s - 1.0;
  EXPECT_NEAR(std::abs(p(s) - expected), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(p(3.0), 17.0);
}

TEST(Polynomial, LeadingZerosAreStrippedAndArithmeticMatchesHandExpansion) {
  const Polynomial a(std::vector<double>{0, 0, 1, 2});  // s + 2
  EXPECT_EQ(a.degree(), 1);
  const Polynomial b(std::vector<double>{1, -2});  // s - 2
  const Polynomial product = a * b;                 // s^2 - 4
  EXPECT_EQ(product.ToVector(), (std::vector<double>{1, 0, -4}));
  EXPECT_EQ((a + b).ToVector(), (std::vector<double>{2, 0}));
  EXPECT_EQ((a - b).ToVector(), (std::vector<double>{4}));
  EXPECT_EQ(product.Derivative().ToVector(), (std::vector<double>{2, 0}));
}

TEST(TransferFunction, FirstOrderLagHasClosedFormResponseAndStability) {
  // 1 / (s + 2): at w = 2, |G| = 1 / (2 sqrt 2), phase -45 degrees.
  const TransferFunction g(Polynomial::Constant(1.0), Polynomial(std::vector<double>{1, 2}));
  const auto value = g.AtFrequency(2.0);
  EXPECT_NEAR(std::abs(value), 1.0 / (2.0 * std::sqrt(2.0)), 1e-15);
  EXPECT_NEAR(std::arg(value), -M_PI / 4, 1e-15);
  EXPECT_TRUE(g.IsStable());
  EXPECT_TRUE(g.IsMinimumPhase());
  const TransferFunction unstable(Polynomial(std::vector<double>{1, -1}),
                                  Polynomial(std::vector<double>{1, -3}));
  EXPECT_FALSE(unstable.IsStable());
  EXPECT_FALSE(unstable.IsMinimumPhase());
}

TEST(SigmaMax, MatchesTheClosedFormOfATwoByTwoMatrix) {
  Eigen::MatrixXcd m(2, 2);
  m << 3.0, 0.0, 4.0, 5.0;  // singular values sqrt(45), sqrt(5)
  EXPECT_NEAR(SigmaMax(m), std::sqrt(45.0), 1e-12);
}

TEST(FrequencyGrid, LogGridHasExactEndsAndConstantRatio) {
  const auto grid = MakeFrequencyGrid(1.0, 1000.0, 4, GridSpacing::kLog);
  ASSERT_EQ(grid.size(), 4u);
  EXPECT_EQ(grid.front(), 1.0);
  EXPECT_EQ(grid.back(), 1000.0);
  EXPECT_NEAR(grid[1], 10.0, 1e-12);
  EXPECT_NEAR(grid[2], 100.0, 1e-10);
  EXPECT_EQ(DenseLogGrid(grid, 10).size(), 31u);
}

TEST(Status, ToStringNamesCodeFieldAndMessage) {
  const Status s = InvalidArgument("$.plant.legs[0].R", "must be > 0 (got -1)");
  EXPECT_EQ(s.ToString(), "INVALID_ARGUMENT: $.plant.legs[0].R: must be > 0 (got -1)");
  EXPECT_EQ(StatusCodeFromName("RESOURCE_EXHAUSTED"), StatusCode::kResourceExhausted);
  EXPECT_FALSE(StatusCodeFromName("NOPE").has_value());
}

}  // namespace
}  // namespace rdesign
