// W_c: the whole-axis bound, its proof, the order search, the two shape fits and W_tm, each
// checked by a computation that shares no code with the one under test: f from Eigen's SVD of
// the direct plant response G0(jw) (the library works from the polynomial G0^-1), |W_c| from the
// exported polynomials, poles and zeros from their companion matrices.
#include "rdesign/weighting/wc.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "rdesign/core/frequency.h"
#include "rdesign/weighting/design.h"

namespace rdesign::weighting {
namespace {

using Complex = std::complex<double>;

const stewart::DidoPlant& Plant() {
  static const stewart::DidoPlant plant = stewart::PaperExamplePlant();
  return plant;
}

// The paper example's bound (input inverse-multiplicative e_i, 100 models, 60 frequencies).
struct Bound {
  double b_prime = 0.04859, c1 = 8.081e-08, c2 = 0.0005925;
};

WcTarget TargetOf(const Bound& b) {
  return WcTarget(b.b_prime, b.c1, b.c2, stewart::InverseSpeedResponse(Plant()));
}

std::vector<double> Band() { return MakeFrequencyGrid(1.0, 1000.0, 60, GridSpacing::kLog); }

// f(w) = 1 + b' / (|c1 (jw)^2 + c2 jw| sigma_min(G0(jw))), sigma_min by Eigen's SVD.
double IndependentF(const Bound& b, double w) {
  const double sigma_min =
      Eigen::JacobiSVD<Eigen::Matrix2cd>(stewart::SpeedResponse(Plant(), w)).singularValues()[1];
  return 1.0 + b.b_prime / (std::abs(Complex(-b.c1 * w * w, b.c2 * w)) * sigma_min);
}

const WcFit& PaperWc() {
  static const WcFit fit = FitWc(TargetOf(Bound()), Band(), WcFitOptions());
  return fit;
}

// |W_c| >= f from 1e-8 to 1e10 rad/s at 400 points per decade, and at both ends of the axis:
// w |W_c| as w -> 0 from the polynomial coefficients against b' / (c2 sigma_min(G0(0))), and
// |W_c(inf)| (leading coefficients) against f at 1e12 rad/s.
TEST(WcBound, HoldsOnADenseGridAndAtBothAsymptotesByAnIndependentEvaluation) {
  const WcFit& fit = PaperWc();
  ASSERT_TRUE(fit.is_success()) << fit.summary;
  const Bound b;
  const std::vector<double> w = MakeFrequencyGrid(1e-8, 1e10, 18 * 400 + 1, GridSpacing::kLog);
  double worst = 1e300;
  for (double omega : w) {
    worst = std::min(worst, std::abs(fit.wc.AtFrequency(omega)) / IndependentF(b, omega));
  }
  EXPECT_GE(worst, 1.0 - 1e-12);
  // lim w |W_c|: den = s d(s), so w |N(jw) / (jw d(jw))| -> |N(0) / d(0)|.
  const Eigen::VectorXd num = fit.wc.num().descending(), den = fit.wc.den().descending();
  ASSERT_EQ(den[den.size() - 1], 0.0) << "a pole at s = 0";
  const double low_wc = std::abs(num[num.size() - 1] / den[den.size() - 2]);
  const double sigma0 =
      Eigen::JacobiSVD<Eigen::Matrix2cd>(stewart::SpeedResponse(Plant(), 0.0)).singularValues()[1];
  EXPECT_GE(low_wc, b.b_prime / (b.c2 * sigma0));
  ASSERT_EQ(fit.wc.num().degree(), fit.wc.den().degree()) << "biproper";
  EXPECT_GE(num[0] / den[0], IndependentF(b, 1e12));
  // The certified range contains what the dense grid saw.
  EXPECT_LE(fit.proof.ratio_lower, worst * (1.0 + 1e-12));
}

// The proof is not a tautology: a weight that covers f at every fit-grid point but dips
// between two of them (a lightly damped notch) is caught, and its certified minimum is below
// 1 where an independent dense evaluation finds the dip.
TEST(WcBound, TheProofCatchesADipBetweenGridPoints) {
  const WcFit& fit = PaperWc();
  ASSERT_TRUE(fit.is_success());
  const std::vector<double>& grid = fit.check_frequencies_rad_s;
  // A notch between two grid points near 30 rad/s: (s^2 + 2 zz w0 s + w0^2) over
  // (s^2 + 2 zp w0 s + w0^2) is zz/zp = 0.1 at w0 and within 0.5 % of 1 at the grid points.
  size_t k = 0;
  while (grid[k + 1] < 30.0) ++k;
  const double w0 = std::sqrt(grid[k] * grid[k + 1]), zz = 0.001, zp = 0.01;
  RationalWeight dipped = fit.weight;
  for (double sign : {1.0, -1.0}) {
    dipped.zeros.push_back(w0 * Complex(-zz, sign * std::sqrt(1.0 - zz * zz)));
    dipped.poles.push_back(w0 * Complex(-zp, sign * std::sqrt(1.0 - zp * zp)));
  }
  const WcTarget target = TargetOf(Bound());
  double grid_min = 1e300, dense_min = 1e300;
  for (double w : grid) grid_min = std::min(grid_min, dipped.Magnitude(w) / target.At(w));
  const TransferFunction tf = dipped.ToTransferFunction();
  for (double w : MakeFrequencyGrid(0.98 * w0, 1.02 * w0, 40001, GridSpacing::kLog)) {
    dense_min = std::min(dense_min, std::abs(tf.AtFrequency(w)) / IndependentF(Bound(), w));
  }
  ASSERT_GE(grid_min, 1.0) << "the dip must hide between the grid points";
  ASSERT_LT(dense_min, 0.2);
  const WcProof proof = ProveRatio(dipped, target, grid.front(), grid.back(), WcProofOptions());
  EXPECT_LE(proof.ratio_lower, dense_min * (1.0 + 1e-9));
  EXPECT_GE(proof.ratio_lower, dense_min * (1.0 - 2e-4));
  EXPECT_GT(proof.frequency_of_min, grid[k]);
  EXPECT_LT(proof.frequency_of_min, grid[k + 1]);
}

// The enclosures contain what they enclose, on random intervals (from below 1e-4 to above 1e7
// rad/s, widths up to a decade) for random weights with real and complex roots, each checked on
// 200 points inside by the exported polynomial and by Eigen's SVD of G0.
TEST(WcBound, EnclosuresContainTheFunctionsOnRandomIntervals) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Bound b;
  const WcTarget target = TargetOf(b);
  for (int trial = 0; trial < 200; ++trial) {
    RationalWeight w;
    w.gain = 0.5 + u(rng);
    w.integrators = trial % 2;
    for (int j = 0; j < 3; ++j) {
      const double r = std::pow(10.0, -3.0 + 7.0 * u(rng));
      w.zeros.push_back({-r, 0.0});
      if (j < 2) w.poles.push_back({-r * (0.3 + 3.0 * u(rng)), 0.0});
    }
    const double wn = std::pow(10.0, -2.0 + 5.0 * u(rng)), zeta = 0.01 + 0.8 * u(rng);
    const Complex pair = wn * Complex(-zeta, std::sqrt(1.0 - zeta * zeta));
    (trial % 3 == 0 ? w.zeros : w.poles).push_back(pair);
    (trial % 3 == 0 ? w.zeros : w.poles).push_back(std::conj(pair));
    const double wa = std::pow(10.0, -4.0 + 11.0 * u(rng)), wb = wa * std::pow(10.0, u(rng));
    const auto [w_lo, w_hi] = EncloseMagnitude(w, wa, wb);
    const auto [f_lo, f_hi] = target.Enclose(wa, wb);
    const TransferFunction tf = w.ToTransferFunction();
    for (double omega : MakeFrequencyGrid(wa, wb, 200, GridSpacing::kLog)) {
      const double m = std::abs(tf.AtFrequency(omega));
      EXPECT_GE(m, w_lo * (1.0 - 1e-12)) << "trial " << trial << " w " << omega;
      EXPECT_LE(m, w_hi * (1.0 + 1e-12)) << "trial " << trial << " w " << omega;
      const double f = IndependentF(b, omega);
      EXPECT_GE(f, f_lo * (1.0 - 1e-12)) << "trial " << trial << " w " << omega;
      EXPECT_LE(f, f_hi * (1.0 + 1e-12)) << "trial " << trial << " w " << omega;
    }
  }
}

// The order is the lowest that meets the tolerance: the order below it, fitted on its own,
// over-bounds by more (certified), and a tighter tolerance needs a higher order.
TEST(WcFit, ChoosesTheLowestOrderThatMeetsTheTolerance) {
  const WcFit& fit = PaperWc();
  ASSERT_TRUE(fit.is_success());
  EXPECT_TRUE(fit.meets_tolerance);
  EXPECT_LE(fit.overbound_max_db, 1.0);
  const int order = fit.weight.order();
  ASSERT_GE(order, 2);
  WcFitOptions lower;
  lower.order = order - 1;
  const WcFit below = FitWc(TargetOf(Bound()), Band(), lower);
  ASSERT_TRUE(below.is_success()) << below.summary;
  EXPECT_GT(below.overbound_max_db, 1.0);
  WcFitOptions tight;
  tight.max_overbound_db = 0.5 * fit.overbound_max_db;
  const WcFit higher = FitWc(TargetOf(Bound()), Band(), tight);
  ASSERT_TRUE(higher.is_success()) << higher.summary;
  EXPECT_GT(higher.weight.order(), order);
  EXPECT_LE(higher.overbound_max_db, tight.max_overbound_db);
}

// Stable, minimum phase, biproper, one pole at s = 0, from the exported polynomials' roots.
TEST(WcFit, ExportedWcIsBiproperWithOnePoleAtZeroAndTheRestInTheLeftHalfPlane) {
  for (WcMethod method : {WcMethod::kMinimax, WcMethod::kLogChebyshevLp}) {
    WcFitOptions options;
    options.method = method;
    const WcFit fit = FitWc(TargetOf(Bound()), Band(), options);
    ASSERT_TRUE(fit.is_success()) << fit.summary;
    EXPECT_EQ(fit.wc.num().degree(), fit.wc.den().degree());
    int at_zero = 0;
    for (const Complex& p : fit.wc.Poles()) {
      if (std::abs(p) < 1e-9) {
        ++at_zero;
      } else {
        EXPECT_LT(p.real(), 0.0) << WcMethodName(method);
      }
    }
    EXPECT_EQ(at_zero, 1) << WcMethodName(method);
    for (const Complex& z : fit.wc.Zeros()) EXPECT_LT(z.real(), 0.0) << WcMethodName(method);
  }
}

// A zero/pole pair closer than the tolerance (relative to |Re p|) is removed and changes |W| by
// no more than that anywhere; no pair of the paper W_c is that close.
TEST(WcFit, CancellingPairsAreRemovedAndChangeTheMagnitudeByLessThanTheTolerance) {
  RationalWeight w = PaperWc().weight;
  for (const Complex& z : w.zeros) {
    for (const Complex& p : w.poles) EXPECT_GT(std::abs(z - p), 1e-3 * std::abs(p.real()));
  }
  RationalWeight near = w;
  near.zeros.push_back({-6.7707, 0.0});
  near.poles.push_back({-6.7707 * (1 + 2e-7), 0.0});
  const RationalWeight before = near;
  EXPECT_EQ(RemoveCancellingPairs(1e-3, &near), 1);
  EXPECT_EQ(near.zeros.size(), w.zeros.size());
  for (double omega : MakeFrequencyGrid(1e-4, 1e7, 500, GridSpacing::kLog)) {
    const double ratio = std::abs(near.ToTransferFunction().AtFrequency(omega) /
                                  before.ToTransferFunction().AtFrequency(omega));
    EXPECT_NEAR(ratio, 1.0, 1e-3);
  }
}

// Both shape fits recover targets that are exactly rational, a real first-order one and a
// lightly damped resonance (which real poles alone cannot follow), to a spread of 0.01 dB.
TEST(WcFit, BothMethodsRecoverExactlyRationalTargetsIncludingAResonance) {
  const std::vector<double> w = MakeFrequencyGrid(0.1, 1000.0, 81, GridSpacing::kLog);
  auto real = [](double x) { return 3.0 * std::hypot(x, 50.0) / std::hypot(x, 2.0); };
  auto resonance = [](double x) {
    return std::abs(Complex(400.0 - x * x, 2.0 * 0.05 * 20.0 * x) /
                    Complex(400.0 - x * x, 2.0 * 0.5 * 20.0 * x)) *
           2.0;
  };
  for (int shape = 0; shape < 2; ++shape) {
    std::vector<double> f;
    for (double x : w) f.push_back(shape == 0 ? real(x) : resonance(x));
    const int order = shape == 0 ? 1 : 2;
    for (WcMethod method : {WcMethod::kMinimax, WcMethod::kLogChebyshevLp}) {
      auto fit = method == WcMethod::kMinimax ? FitMinimaxShape(w, f, 0, 0.0, 0.0, order, 200)
                                              : FitLogChebyshevLp(w, f, 0, order);
      ASSERT_TRUE(fit.ok()) << fit.status().ToString();
      double lo = 1e300, hi = 0.0;
      for (size_t k = 0; k < w.size(); ++k) {
        const double r = std::abs(fit->ToTransferFunction().AtFrequency(w[k])) / f[k];
        lo = std::min(lo, r);
        hi = std::max(hi, r);
      }
      EXPECT_LT(20.0 * std::log10(hi / lo), 0.01)
          << WcMethodName(method) << (shape == 0 ? " real" : " resonance");
      EXPECT_GE(lo, 1.0 - 1e-9);
    }
  }
}

// W_tm = W_c (c1 s^2 + c2 s) [[0, 1], [1, 0]] G0, evaluated here from the direct plant
// response, down to 1e-4 rad/s where W_c's pole at 0 must have cancelled; W_tm is proper and
// its poles (roots of the exported denominators) are in the open left half plane.
TEST(Wtm, EqualsWcTimesShapingTimesSwappedG0AndIsStableAndProper) {
  const WcFit& fit = PaperWc();
  const Bound b;
  const TransferMatrix wtm = MakeWtm(fit.weight, b.c1, b.c2, stewart::SpeedTransferMatrix(Plant()));
  Eigen::Matrix2cd swap;
  swap << 0, 1, 1, 0;
  for (double w : {1e-4, 1.0, 30.0, 700.0, 1e6}) {
    const Complex s(0.0, w);
    const Eigen::Matrix2cd expected = fit.wc.AtFrequency(w) * (b.c1 * s * s + b.c2 * s) * swap *
                                      stewart::SpeedResponse(Plant(), w);
    EXPECT_LT((wtm.AtFrequency(w) - expected).norm(), 1e-9 * expected.norm()) << w;
  }
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      EXPECT_TRUE(wtm.at(r, c).IsProper());
      for (const Complex& p : wtm.at(r, c).Poles()) EXPECT_LT(p.real(), 0.0) << r << c;
    }
  }
}

}  // namespace
}  // namespace rdesign::weighting
