#include "rdesign/weighting/weighting.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <thread>

#include "rdesign/core/frequency.h"
#include "rdesign/weighting/design.h"

namespace rdesign::weighting {
namespace {

using Complex = std::complex<double>;

stewart::PerturbationSpec PaperSpec(int count, uint64_t seed) {
  stewart::PerturbationSpec spec;
  for (const char* name : {"Ke", "KV", "Ks", "Kc", "Kf", "J"}) {
    for (int p = 0; p < 10; ++p) {
      if (stewart::LegParameterNames()[p] == name) spec.leg[p] = 0.05;
    }
  }
  spec.J12 = 0.05;
  spec.count = count;
  spec.seed = seed;
  return spec;
}

WeightingRequest PaperRequest() {
  WeightingRequest r;
  r.plant = stewart::PaperExamplePlant();
  r.perturbation = PaperSpec(100, 1);
  r.frequencies_rad_s = MakeFrequencyGrid(1.0, 1000.0, 60, GridSpacing::kLog);
  return r;
}

CoverProblem ProblemOf(const WeightingRequest& request) {
  CoverProblem problem;
  problem.frequencies_rad_s = request.frequencies_rad_s;
  problem.e = ComputeErrorEnvelope(request).value().e;
  for (double w : request.frequencies_rad_s) {
    problem.sigma_g0.push_back(SigmaMax2(stewart::SpeedResponse(request.plant, w)));
  }
  return problem;
}

// A shared, computed-once paper design (the W_c tests read it).
const WeightingResult& PaperResult() {
  static const WeightingResult result = DesignWeighting(PaperRequest()).value();
  return result;
}

TEST(Sigma2x2, ClosedFormMatchesTheSvd) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    Eigen::Matrix2cd a;
    for (int i = 0; i < 4; ++i)
      a(i / 2, i % 2) = Complex(n(rng), n(rng)) * std::pow(10.0, k % 7 - 3);
    Eigen::JacobiSVD<Eigen::Matrix2cd> svd(a);
    EXPECT_NEAR(SigmaMax2(a), svd.singularValues()[0], 1e-12 * svd.singularValues()[0]);
    EXPECT_NEAR(SigmaMin2(a), svd.singularValues()[1], 1e-9 * svd.singularValues()[0]);
    EXPECT_NEAR(SigmaMax2(a), SigmaMax(a), 1e-12 * SigmaMax(a));
  }
}

constexpr ErrorForm kAllForms[] = {ErrorForm::kInputInverseMultiplicative,
                                   ErrorForm::kOutputInverseMultiplicative,
                                   ErrorForm::kInputMultiplicative, ErrorForm::kAdditive};

TEST(ErrorEnvelope, IsZeroForUnperturbedModels) {
  for (ErrorForm form : kAllForms) {
    WeightingRequest r = PaperRequest();
    r.perturbation = stewart::PerturbationSpec();  // all spreads 0
    r.perturbation->count = 5;
    r.options.error_form = form;
    const ErrorEnvelope env = ComputeErrorEnvelope(r).value();
    for (size_t i = 0; i < env.e.size(); ++i) {
      // Rounding only: relative to 1 for the normalised forms, to |P0| for the additive one.
      const double scale = form == ErrorForm::kAdditive
                               ? SigmaMax2(stewart::AngleResponse(r.plant, r.frequencies_rad_s[i]))
                               : 1.0;
      EXPECT_LE(env.e[i], 1e-14 * scale) << ErrorFormName(form);
    }
  }
}

// Each form's X_k put into its own uncertainty model gives P_k back (the model is built here
// with Eigen's inverse, not the library's): eq. (7)/(13) P0 (I + X)^-1 for the default.
TEST(ErrorForms, EachFormsErrorRebuildsTheModelInItsOwnUncertaintyModel) {
  const stewart::DidoPlant nominal = stewart::PaperExamplePlant();
  const stewart::PerturbationSpec spec = PaperSpec(10, 3);
  const Eigen::Matrix2cd identity = Eigen::Matrix2cd::Identity();
  for (int k = 0; k < spec.count; ++k) {
    const stewart::DidoPlant model = stewart::PerturbedPlant(nominal, spec, k);
    for (double w : {0.3, 1.0, 40.0, 1000.0, 2e4}) {
      const Eigen::Matrix2cd p0 = stewart::AngleResponse(nominal, w);
      const Eigen::Matrix2cd pk = stewart::AngleResponse(model, w);
      auto x = [&](ErrorForm form) { return ErrorMatrix(p0, pk, form).value(); };
      const Eigen::Matrix2cd rebuilt[] = {
          p0 * (identity + x(ErrorForm::kInputInverseMultiplicative)).inverse(),
          (identity + x(ErrorForm::kOutputInverseMultiplicative)).inverse() * p0,
          p0 * (identity + x(ErrorForm::kInputMultiplicative)),
          p0 + x(ErrorForm::kAdditive)};
      for (int f = 0; f < 4; ++f) {
        EXPECT_LT((rebuilt[f] - pk).norm(), 1e-11 * pk.norm())
            << ErrorFormName(kAllForms[f]) << " model " << k << " w " << w;
      }
      // The two inverse forms are similar matrices, X_out = P_k X_in P_k^-1, and differ.
      const Eigen::Matrix2cd x_in = x(ErrorForm::kInputInverseMultiplicative);
      const Eigen::Matrix2cd x_out = x(ErrorForm::kOutputInverseMultiplicative);
      EXPECT_LT((x_out - pk * x_in * pk.inverse()).norm(), 1e-10 * x_in.norm());
      EXPECT_GT((x_out - x_in).norm(), 1e-3 * x_in.norm());
    }
  }
}

// The sweep's division-free path (A_k M_i - I from the inverse plant polynomial, threads)
// against the definition evaluated here with Eigen's inverse and SVD, for every form; and the
// thread count changes nothing, bit for bit.
TEST(ErrorEnvelope, SweepEqualsTheDefinitionForEveryFormAndAnyThreadCount) {
  WeightingRequest r = PaperRequest();
  r.perturbation = PaperSpec(300, 5);
  r.frequencies_rad_s = MakeFrequencyGrid(0.05, 3e4, 80, GridSpacing::kLog);
  for (ErrorForm form : kAllForms) {
    r.options.error_form = form;
    r.options.threads = 1;
    const ErrorEnvelope serial = ComputeErrorEnvelope(r).value();
    for (size_t i = 0; i < r.frequencies_rad_s.size(); ++i) {
      const double w = r.frequencies_rad_s[i];
      const Eigen::Matrix2cd p0 = stewart::AngleResponse(r.plant, w);
      double worst = -1.0;
      int source = -1;
      for (int k = 0; k < r.perturbation->count; ++k) {
        const Eigen::Matrix2cd pk =
            stewart::AngleResponse(stewart::PerturbedPlant(r.plant, *r.perturbation, k), w);
        Eigen::Matrix2cd x;
        switch (form) {
          case ErrorForm::kInputInverseMultiplicative: x = pk.inverse() * (p0 - pk); break;
          case ErrorForm::kOutputInverseMultiplicative: x = (p0 - pk) * pk.inverse(); break;
          case ErrorForm::kInputMultiplicative: x = p0.inverse() * (pk - p0); break;
          case ErrorForm::kAdditive: x = pk - p0; break;
        }
        const double value = Eigen::JacobiSVD<Eigen::Matrix2cd>(x).singularValues()[0];
        if (value > worst) {
          worst = value;
          source = k;
        }
      }
      EXPECT_NEAR(serial.e[i], worst, 1e-10 * worst) << ErrorFormName(form) << " w " << w;
      // Ties within rounding may pick another model; its error must then equal the maximum.
      if (serial.worst_source[i] != source) {
        const Eigen::Matrix2cd pk = stewart::AngleResponse(
            stewart::PerturbedPlant(r.plant, *r.perturbation, serial.worst_source[i]), w);
        EXPECT_NEAR(ModelError(p0, pk, form), worst, 1e-10 * worst);
      }
    }
    for (int threads : {2, 3, 7}) {
      r.options.threads = threads;
      const ErrorEnvelope parallel = ComputeErrorEnvelope(r).value();
      EXPECT_EQ(parallel.e, serial.e) << threads << " threads";
      EXPECT_EQ(parallel.worst_source, serial.worst_source) << threads << " threads";
    }
  }
}

// Only the amplifier gains perturbed: P_k = P0 D_k with D_k = diag(KV_k / KV0). Then
// P_k^-1 (P0 - P_k) = D_k^-1 - I and P0^-1 (P_k - P0) = D_k - I whatever the coupling, while
// the output form (P0 - P_k) P_k^-1 = P0 (D_k^-1 - I) P0^-1 has that closed form only when P0
// is diagonal (J12 = 0).
TEST(ErrorEnvelope, AmplifierGainErrorsHaveTheirClosedForms) {
  WeightingRequest r = PaperRequest();
  stewart::PerturbationSpec spec;
  spec.leg[7] = 0.08;  // KV
  spec.count = 30;
  spec.seed = 11;
  r.perturbation = spec;
  double max_delta = 0.0, max_inverse = 0.0;
  for (int k = 0; k < spec.count; ++k) {
    const stewart::DidoPlant m = stewart::PerturbedPlant(r.plant, spec, k);
    for (int leg = 0; leg < 2; ++leg) {
      const double ratio = m.legs[leg].KV / r.plant.legs[leg].KV;
      max_delta = std::max(max_delta, std::abs(ratio - 1.0));
      max_inverse = std::max(max_inverse, std::abs(1.0 / ratio - 1.0));
    }
  }
  auto envelope = [&](ErrorForm form) {
    r.options.error_form = form;
    return ComputeErrorEnvelope(r).value().e;
  };
  for (double e : envelope(ErrorForm::kInputMultiplicative)) EXPECT_NEAR(e, max_delta, 1e-12);
  for (double e : envelope(ErrorForm::kInputInverseMultiplicative)) {
    EXPECT_NEAR(e, max_inverse, 1e-12);
  }
  const std::vector<double> coupled = envelope(ErrorForm::kOutputInverseMultiplicative);
  EXPECT_GT(*std::max_element(coupled.begin(), coupled.end()), 1.5 * max_inverse);
  r.plant.J12 = 0.0;
  for (double e : envelope(ErrorForm::kOutputInverseMultiplicative)) {
    EXPECT_NEAR(e, max_inverse, 1e-12);
  }
}

// Three points solved by hand: x = (1, 2, 3), e = (1, 2, 2).
//  Plain least squares: c = S_xe / S_xx = 1 / 2, b = 5/3 - 2 c = 2/3, residuals (1/6, -1/3, 1/6),
//  objective 1/6, margin -1/3.
//  Constrained: the middle point is active, b = 2 - 2c, residuals (1 - c, 0, c), minimised at
//  c = 1/2, b = 1, objective 1/2 (KKT: lambda = 2 sum r = 2 >= 0 and 2 sum r x = 4 = lambda x_2).
TEST(CoverLeastSquares, MatchesTheHandSolvedThreePointCase) {
  const std::vector<double> x = {1.0, 2.0, 3.0};
  const std::vector<double> e = {1.0, 2.0, 2.0};
  const LinearFit plain = SolvePlainLeastSquares(x, e);
  EXPECT_NEAR(plain.c, 0.5, 1e-15);
  EXPECT_NEAR(plain.b, 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(plain.objective, 1.0 / 6.0, 1e-15);
  EXPECT_NEAR(plain.min_margin, -1.0 / 3.0, 1e-15);
  const LinearFit exact = SolveCoverLeastSquares(x, e);
  EXPECT_NEAR(exact.c, 0.5, 1e-15);
  EXPECT_NEAR(exact.b, 1.0, 1e-15);
  EXPECT_NEAR(exact.objective, 0.5, 1e-15);
  EXPECT_GE(exact.min_margin, 0.0);
}

// Constrained optima known in closed form, on nearly exact data (residuals 1e-6 .. 1e-10 of
// the bound) with x spanning 7 decades. With residuals r_i = d_i - e_i >= 0, (b, c) is the
// optimum (the problem is strictly convex) when the KKT condition 2 sum_i r_i (1, x_i) =
// sum_{active j} lambda_j (1, x_j), lambda_j >= 0, holds:
//  - two ends active (r_1 = r_n = 0): always solvable, since sum r_i x_i / sum r_i is in
//    [x_1, x_n]; the optimum sits on a breakpoint of the reduced function;
//  - one interior point j active: needs sum_i r_i (x_i - x_j) = 0 (the residuals below x_j are
//    scaled to make it so); the optimum is inside a piece, where raw moments cancel.
TEST(CoverLeastSquares, FindsKnownOptimaOnNearlyExactDataOverSevenDecades) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 60;
    const bool interior = trial % 2 == 1;
    const int active = 20 + trial % 25;
    const double level = std::pow(10.0, -6.0 - 4.0 * u(rng));
    const double b = 0.01 + 0.5 * u(rng), c = 1e-7 * (0.5 + u(rng));
    std::vector<double> x(n), e(n), r(n);
    for (int i = 0; i < n; ++i) {
      x[i] = std::pow(10.0, 7.0 * i / (n - 1));
      const bool zero = interior ? i == active : (i == 0 || i == n - 1);
      r[i] = zero ? 0.0 : level * (b + c * x[i]) * (0.1 + u(rng));
    }
    if (interior) {
      double above = 0.0, below = 0.0;
      for (int i = 0; i < n; ++i) (i > active ? above : below) += r[i] * (x[i] - x[active]);
      for (int i = 0; i < active; ++i) r[i] *= -above / below;
    }
    double optimum = 0.0;
    for (int i = 0; i < n; ++i) {
      e[i] = b + c * x[i] - r[i];
      optimum += r[i] * r[i];
    }
    const LinearFit fit = SolveCoverLeastSquares(x, e);
    const std::string label = "trial " + std::to_string(trial) + (interior ? " interior" : " ends");
    EXPECT_NEAR(fit.c, c, 1e-7 * c) << label;
    EXPECT_NEAR(fit.b, b, 1e-7 * b) << label;
    // e_i carries rounding of about 1e-16 (b + c x_i), which moves the optimum by that much.
    EXPECT_NEAR(fit.objective, optimum, 1e-3 * optimum) << label;
  }
}

// The paper's grid step goes through the same hand-solved numbers: with sigma chosen so that
// x_i(kp) = (1, 2, 3) at kp = 2, FitPaperGrid reports eq. (10)'s solution and its violation.
TEST(PaperGridBaseline, ReportsTheHandSolvedLeastSquaresAndItsViolation) {
  CoverProblem problem;
  problem.frequencies_rad_s = {1.0, 2.0, 4.0};
  problem.e = {1.0, 2.0, 2.0};
  const double kp = 2.0;
  for (int i = 0; i < 3; ++i) {
    const double w = problem.frequencies_rad_s[i];
    problem.sigma_g0.push_back((i + 1.0) / (w * std::hypot(w, kp)));
  }
  const CoverFit fit = FitPaperGrid(problem, {kp});
  ASSERT_TRUE(fit.is_success());
  EXPECT_NEAR(fit.b_prime, 2.0 / 3.0, 1e-14);
  EXPECT_NEAR(fit.c1, 0.5, 1e-14);
  EXPECT_NEAR(fit.c2, 1.0, 1e-14);
  EXPECT_NEAR(fit.objective, 1.0 / 6.0, 1e-14);
  EXPECT_NEAR(fit.min_margin, -1.0 / 3.0, 1e-14);
}

// An independent second method for the exact inner problem: enumerate every candidate
// active set (none; each single constraint, including b = 0 and c = 0; each pair), solve its
// equality-constrained least squares, keep the feasible ones, take the best.
LinearFit BruteForceCover(const std::vector<double>& x_in, const std::vector<double>& e) {
  const int n = static_cast<int>(x_in.size());
  // Work in x / x_max (c' = c x_max), so the normal equations stay well conditioned.
  const double x_max = *std::max_element(x_in.begin(), x_in.end());
  const double e_max = std::max(1e-300, *std::max_element(e.begin(), e.end()));
  std::vector<double> x(x_in);
  for (double& v : x) v /= x_max;
  // Constraint k: a_k . (b, c) >= r_k; rows 0..n-1 the covering ones, n: b >= 0, n+1: c >= 0.
  std::vector<Eigen::Vector2d> a;
  std::vector<double> rhs;
  for (int i = 0; i < n; ++i) {
    a.emplace_back(1.0, x[i]);
    rhs.push_back(e[i]);
  }
  a.emplace_back(1.0, 0.0);
  rhs.push_back(0.0);
  a.emplace_back(0.0, 1.0);
  rhs.push_back(0.0);
  Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    h += a[i] * a[i].transpose();
    g += a[i] * e[i];
  }
  auto objective = [&](const Eigen::Vector2d& z) {
    double sum = 0.0;
    for (int i = 0; i < n; ++i) sum += std::pow(z[0] + z[1] * x[i] - e[i], 2);
    return sum;
  };
  // Feasible to rounding, relative to the data's scale.
  auto feasible = [&](const Eigen::Vector2d& z) {
    for (size_t k = 0; k < a.size(); ++k) {
      if (a[k].dot(z) < rhs[k] - 1e-13 * e_max) return false;
    }
    return true;
  };
  LinearFit best;
  best.objective = std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector2d& z) {
    if (feasible(z) && objective(z) < best.objective) {
      best.b = z[0];
      best.c = z[1] / x_max;
      best.objective = objective(z);
    }
  };
  consider(h.ldlt().solve(g));
  for (size_t k = 0; k < a.size(); ++k) {
    // min (1/2) z'Hz - g'z s.t. a_k'z = r_k: KKT system.
    Eigen::Matrix3d kkt = Eigen::Matrix3d::Zero();
    kkt.topLeftCorner<2, 2>() = h;
    kkt.block<2, 1>(0, 2) = a[k];
    kkt.block<1, 2>(2, 0) = a[k].transpose();
    Eigen::Vector3d r(g[0], g[1], rhs[k]);
    consider(kkt.fullPivLu().solve(r).head<2>());
    for (size_t l = k + 1; l < a.size(); ++l) {
      Eigen::Matrix2d m;
      m.row(0) = a[k].transpose();
      m.row(1) = a[l].transpose();
      if (std::abs(m.determinant()) < 1e-14) continue;
      consider(m.inverse() * Eigen::Vector2d(rhs[k], rhs[l]));
    }
  }
  return best;
}

TEST(CoverLeastSquares, AgreesWithActiveSetEnumerationOnRandomProblems) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 3 + trial % 9;
    std::vector<double> x(n), e(n);
    for (int i = 0; i < n; ++i) {
      x[i] = std::pow(10.0, 3.0 * u(rng));
      e[i] = trial % 3 == 0 ? 0.2 + 0.3 * u(rng) : 0.1 + 1e-3 * x[i] * u(rng) + 0.2 * u(rng);
    }
    const LinearFit fast = SolveCoverLeastSquares(x, e);
    const LinearFit brute = BruteForceCover(x, e);
    EXPECT_GE(fast.min_margin, -1e-12) << "trial " << trial;
    EXPECT_NEAR(fast.objective, brute.objective, 1e-10 * std::max(1.0, brute.objective))
        << "trial " << trial;
  }
}

// A random Stewart problem: leg parameters within +-30 % of the paper's, coupling from 10 % to
// 90 % of its positive-definite limit, random spreads, models and band.
WeightingRequest RandomStewartRequest(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  WeightingRequest r;
  r.plant = stewart::PaperExamplePlant();
  for (auto& leg : r.plant.legs) {
    for (int p = 0; p < 10; ++p) stewart::LegParameter(leg, p) *= 0.7 + 0.6 * u(rng);
  }
  r.plant.J12 = -(0.1 + 0.8 * u(rng)) * std::sqrt(r.plant.legs[0].J * r.plant.legs[1].J);
  stewart::PerturbationSpec spec = PaperSpec(12 + static_cast<int>(20 * u(rng)), 1 + rng() % 1000);
  for (double& s : spec.leg) s *= 0.4 + 1.6 * u(rng);
  spec.J12 *= 0.4 + 1.6 * u(rng);
  r.perturbation = spec;
  r.frequencies_rad_s = MakeFrequencyGrid(0.3 + 3.0 * u(rng), 200.0 + 3000.0 * u(rng),
                                          30 + static_cast<int>(30 * u(rng)), GridSpacing::kLog);
  return r;
}

// A random synthetic problem: a smooth sigmoid-shaped e over a random band, with ripple, on
// the paper plant's sigma_max(G0).
CoverProblem RandomSyntheticProblem(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  CoverProblem p;
  const double lo = std::log(0.5 + 5.0 * u(rng)), hi = std::log(300.0 + 3000.0 * u(rng));
  const int n = 25 + static_cast<int>(40 * u(rng));
  const double level = 0.05 + 0.5 * u(rng), rise = 0.5 * u(rng) - 0.1;
  const double centre = lo + (hi - lo) * u(rng), ripple = 0.05 * u(rng);
  for (int i = 0; i < n; ++i) {
    const double lw = lo + (hi - lo) * i / (n - 1);
    const double w = std::exp(lw);
    p.frequencies_rad_s.push_back(w);
    p.e.push_back(level * (1.0 + rise * std::tanh(lw - centre)) *
                  (1.0 + ripple * std::sin(3.0 * lw + 7.0 * u(rng))));
    p.sigma_g0.push_back(SigmaMax2(stewart::SpeedResponse(stewart::PaperExamplePlant(), w)));
  }
  return p;
}

// The joint fit against two independent computations: the dense constrained grid (no worse
// than its best point), and at the fitted kp the active-set enumeration, which enforces
// d_i >= e_i, b' >= 0 and c1 >= 0 by its own checks (so the fit's (b', c1) is feasible and
// optimal for its kp by a method that shares no code with it).
void ExpectFeasibleAndNoWorseThanTheDenseGrid(const CoverProblem& problem, int label) {
  const CoverFit ceres = FitJointCeres(problem, JointFitOptions());
  ASSERT_TRUE(ceres.is_success()) << ceres.summary;
  const double w_min = problem.frequencies_rad_s.front();
  const double w_max = problem.frequencies_rad_s.back();
  const CoverFit grid = FitConstrainedGrid(problem, LogKpGrid(w_min / 100.0, w_max * 100.0, 2001));
  EXPECT_LE(ceres.objective, grid.objective * (1.0 + 1e-9) + 1e-18)
      << "problem " << label << ": Ceres kp " << ceres.kp << " (start " << ceres.start_kp
      << "), grid kp " << grid.kp;
  std::vector<double> x;
  for (size_t i = 0; i < problem.e.size(); ++i) {
    const double w = problem.frequencies_rad_s[i];
    x.push_back(w * std::sqrt(w * w + ceres.kp * ceres.kp) * problem.sigma_g0[i]);
  }
  const LinearFit brute = BruteForceCover(x, problem.e);
  const double e_max = *std::max_element(problem.e.begin(), problem.e.end());
  for (size_t i = 0; i < x.size(); ++i) {
    EXPECT_NEAR(ceres.b_prime + ceres.c1 * x[i], brute.b + brute.c * x[i], 1e-6 * e_max)
        << "problem " << label << " i " << i;
  }
  EXPECT_NEAR(ceres.objective, brute.objective, 1e-6 * brute.objective + 1e-18)
      << "problem " << label;
}

TEST(JointFit, OnTwentyRandomStewartProblemsIsFeasibleAndNoWorseThanTheDenseGrid) {
  std::mt19937 rng(2024);
  for (int k = 0; k < 20; ++k) {
    const WeightingRequest r = RandomStewartRequest(rng);
    ExpectFeasibleAndNoWorseThanTheDenseGrid(ProblemOf(r), k);
  }
}

TEST(JointFit, OnTwentyRandomSyntheticProblemsIsFeasibleAndNoWorseThanTheDenseGrid) {
  std::mt19937 rng(99);
  for (int k = 0; k < 20; ++k)
    ExpectFeasibleAndNoWorseThanTheDenseGrid(RandomSyntheticProblem(rng), k);
}

TEST(JointFit, ConvergesToTheSameOptimumFromSeveralStarts) {
  const CoverProblem problem = ProblemOf(PaperRequest());
  const CoverFit reference = FitJointCeres(problem, JointFitOptions());
  ASSERT_TRUE(reference.is_success());
  for (double start : {200.0, 1000.0, 3000.0, 30000.0, 100000.0}) {
    JointFitOptions options;
    options.kp_start = start;
    const CoverFit fit = FitJointCeres(problem, options);
    ASSERT_TRUE(fit.is_success());
    EXPECT_NEAR(fit.kp, reference.kp, 1e-3 * reference.kp) << "start " << start;
    EXPECT_NEAR(fit.objective, reference.objective, 1e-8 * reference.objective)
        << "start " << start;
  }
}

// Why the default is a multi-start: phi(kp) has a local maximum near kp = 40 on the paper
// example, and a single descent started below it ends on the low-kp plateau.
TEST(JointFit, ASingleStartOnTheLowPlateauStaysThereWhichTheDefaultAvoids) {
  const CoverProblem problem = ProblemOf(PaperRequest());
  JointFitOptions low;
  low.kp_start = 5.0;
  const CoverFit stuck = FitJointCeres(problem, low);
  const CoverFit best = FitJointCeres(problem, JointFitOptions());
  ASSERT_TRUE(stuck.is_success() && best.is_success());
  EXPECT_LT(stuck.kp, 40.0);
  EXPECT_GT(stuck.objective, 1000.0 * best.objective);
  EXPECT_GT(best.kp, 1000.0);
}

// The margins recomputed from scratch: e_i over the 100 models by Eigen's inverse and SVD of
// P_k^-1 (P0 - P_k), d_i from (b', c1, kp) with sigma_max(G0) by Eigen's SVD.
double IndependentMinMargin(const WeightingRequest& r, const CoverFit& fit) {
  double margin = std::numeric_limits<double>::infinity();
  for (double w : r.frequencies_rad_s) {
    const Eigen::Matrix2cd p0 = stewart::AngleResponse(r.plant, w);
    double e = 0.0;
    for (int k = 0; k < r.perturbation->count; ++k) {
      const Eigen::Matrix2cd pk =
          stewart::AngleResponse(stewart::PerturbedPlant(r.plant, *r.perturbation, k), w);
      e = std::max(e, Eigen::JacobiSVD<Eigen::Matrix2cd>(pk.inverse() * (p0 - pk))
                          .singularValues()[0]);
    }
    const double sigma =
        Eigen::JacobiSVD<Eigen::Matrix2cd>(stewart::SpeedResponse(r.plant, w)).singularValues()[0];
    const double d = fit.b_prime + fit.c1 * std::abs(std::complex<double>(-w * w, fit.kp * w)) * sigma;
    margin = std::min(margin, d - e);
  }
  return margin;
}

TEST(JointFit, PaperExampleCoversWhereThePaperGridViolates) {
  const WeightingResult& r = PaperResult();
  EXPECT_GE(IndependentMinMargin(PaperRequest(), r.ceres), -1e-12);
  // The eq. (10) step has no constraint: on this example its best grid point undercuts e_i.
  EXPECT_LT(IndependentMinMargin(PaperRequest(), r.baseline), -1e-3);
  // The constrained optimum over kp beats every constrained grid point.
  ASSERT_TRUE(r.reference.is_success());
  EXPECT_LE(r.ceres.objective, r.reference.objective);
}

// kp above the band on the paper example (issue: the c1 s^2 term is then nearly inert): the
// finding is reported with the best in-band fit, which the dense constrained grid restricted
// to the band confirms.
TEST(DesignWeighting, ReportsKpAboveTheBandWithTheBestInBandFit) {
  const WeightingResult& r = PaperResult();
  ASSERT_GT(r.ceres.kp, 1000.0);
  ASSERT_TRUE(r.in_band.is_success());
  const CoverFit grid = FitConstrainedGrid(r.problem, LogKpGrid(1.0, 1000.0, 2001));
  EXPECT_LE(r.in_band.objective, grid.objective * (1.0 + 1e-9));
  EXPECT_GE(r.in_band.objective, grid.objective * (1.0 - 1e-3));
  EXPECT_GT(r.in_band.objective, 10.0 * r.ceres.objective);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("above the band"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("times the optimum"), std::string::npos) << r.warnings[0];
}

// The one-line summary carries significant digits (c1 is about 1e-7).
TEST(DesignWeighting, SummaryShowsSignificantDigits) {
  const WeightingResult& r = PaperResult();
  char c1[32];
  std::snprintf(c1, sizeof(c1), "c1 = %.4g", r.ceres.c1);
  EXPECT_NE(r.summary.find(c1), std::string::npos) << r.summary;
  EXPECT_EQ(r.summary.find("0.000000"), std::string::npos) << r.summary;
}

}  // namespace
}  // namespace rdesign::weighting

namespace rdesign::weighting {
namespace {

TEST(DesignWeighting, StopsWithDeadlineExceededOrCancelled) {
  WeightingRequest r = PaperRequest();
  RunControl late;
  late.deadline = RunControl::Clock::now() - std::chrono::seconds(1);
  const auto a = DesignWeighting(r, late);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.status().code(), StatusCode::kDeadlineExceeded);
  std::atomic<bool> cancel{true};
  RunControl cancelled;
  cancelled.cancel_flag = &cancel;
  const auto b = DesignWeighting(r, cancelled);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), StatusCode::kCancelled);
}

// Concurrent requests share nothing mutable: two threads get bit-identical results.
TEST(DesignWeighting, ConcurrentDesignsAreIdentical) {
  WeightingRequest r = PaperRequest();
  r.perturbation->count = 30;
  r.options.reference_grid_count = 0;
  WeightingResult first, second;
  std::thread t1([&] { first = DesignWeighting(r).value(); });
  std::thread t2([&] { second = DesignWeighting(r).value(); });
  t1.join();
  t2.join();
  EXPECT_EQ(first.ceres.kp, second.ceres.kp);
  EXPECT_EQ(first.ceres.objective, second.ceres.objective);
  EXPECT_EQ(first.problem.e, second.problem.e);
  EXPECT_EQ(first.wc.wc.num().ToVector(), second.wc.wc.num().ToVector());
}

}  // namespace
}  // namespace rdesign::weighting
