#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include "lab_arm.h"
#include "rdesign/arm/flexible_arm.h"
#include "rdesign/placement/design.h"
#include "rdesign/placement/simulation.h"
#include "rdesign/placement/sliding_mode.h"
#include "rdesign/placement/verification.h"

namespace rdesign::placement {
namespace {

using testing::LabArm;
using testing::LabPayloadRange;

arm::ModalData LabModal(int r) {
  auto data = arm::ComputeModalData(LabArm(), r);
  EXPECT_TRUE(data.ok());
  return *data;
}

// Theorem 2 i-ii in their coefficient form (math-notes B.3, for J = 0: every A_j above h):
// k - p0 h > 0, pb0 - h > 0, B_j p_j - k phi_j B_j / (A_j l) > 0, -B_j pb_j > 0, with the
// coefficients from the generic LU solve. Shares no code with the sign form of the report or
// the phase windows of the design. Returns the smallest of the 2r+2 values, each relative.
double CoefficientFormMargin(const arm::ModalData& m, const PoleSet& poles) {
  EXPECT_LT(m.h, m.A[0]) << "the coefficient form below is the J = 0 one";
  auto c = GenericCoefficients(m, poles);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  if (!c.ok()) return -1.0;
  double margin =
      std::min((c->k - c->p0 * m.h) / std::abs(c->k), (c->pb0 - m.h) / std::abs(c->pb0));
  for (int j = 0; j < m.modes(); ++j) {
    const double tip = c->k * m.phi_e[j] * m.B[j] / (m.A[j] * m.length);
    const double bp = m.B[j] * c->p[j];
    margin = std::min(margin, (bp - tip) / (std::abs(bp) + std::abs(tip)));
    margin = std::min(margin, -m.B[j] * c->pb[j] / std::abs(m.B[j] * c->pb[j]));
  }
  return margin;
}

TEST(SlidingStateMatrix, CharacteristicPolynomialEqualsEq32AtRandomComplexPoints) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int r = 1; r <= 4; ++r) {
    std::vector<double> A, B, phi;
    for (int j = 0; j < r; ++j) {
      A.push_back((j + 1) * (j + 1) * 3.0 + 0.5 * u(rng));
      B.push_back(0.3 * u(rng) + (j % 2 ? -0.5 : 0.5));
      phi.push_back(1.0 + 0.5 * u(rng));
    }
    auto modal = arm::MakeModalData(A, B, phi, 0.8, 9.81);
    ASSERT_TRUE(modal.ok());
    SwitchingCoefficients c;
    c.k = 2.0 * u(rng);
    c.p0 = 3.0 * u(rng);
    c.pb0 = 4.0 * u(rng);
    for (int j = 0; j < r; ++j) {
      c.p.push_back(u(rng));
      c.pb.push_back(u(rng));
    }
    const Eigen::MatrixXd m = SlidingStateMatrix(*modal, c);
    ASSERT_EQ(m.rows(), 2 * r + 3);
    for (int trial = 0; trial < 5; ++trial) {
      const Complex z(3.0 * u(rng), 3.0 * u(rng));
      const Eigen::MatrixXcd shifted =
          z * Eigen::MatrixXcd::Identity(2 * r + 3, 2 * r + 3) - m.cast<Complex>();
      const Complex det = shifted.partialPivLu().determinant();
      const Complex g = CharacteristicPolynomial(*modal, c, z);
      EXPECT_LT(std::abs(det - g), 1e-10 * std::max(1.0, std::abs(g))) << "r = " << r;
    }
  }
}

// Well separated poles around the interlacing frequencies of the lab arm.
PoleSet TestPoles(const arm::ModalData& modal) {
  DesignProblem problem;
  problem.nominal = modal;
  auto start = Theorem3Start(problem);
  EXPECT_TRUE(start.ok()) << start.status().ToString();
  return start->poles;
}

TEST(Theorem1, ExplicitAndGenericCoefficientsAgreeAndPlaceThePoles) {
  for (int r = 1; r <= 4; ++r) {
    const arm::ModalData modal = LabModal(r);
    const PoleSet poles = TestPoles(modal);
    auto explicit_c = ExplicitCoefficients(modal, poles);
    auto generic_c = GenericCoefficients(modal, poles);
    ASSERT_TRUE(explicit_c.ok() && generic_c.ok()) << explicit_c.status().ToString();
    const Eigen::VectorXd a = explicit_c->AsVector(), b = generic_c->AsVector();
    for (int i = 0; i < a.size(); ++i) {
      EXPECT_NEAR(a[i], b[i], 1e-9 * std::abs(a[i]) + 1e-12 * a.norm())
          << "r = " << r << " coefficient " << i;
    }
    // Independent check: the eigenvalues of the state matrix.
    const std::vector<Complex> wanted = poles.All();
    EXPECT_LT(WorstRelativePoleError(wanted, Eigenvalues(SlidingStateMatrix(modal, *explicit_c))),
              1e-9)
        << "r = " << r;
    EXPECT_LT(WorstRelativePoleError(wanted, Eigenvalues(SlidingStateMatrix(modal, *generic_c))),
              1e-9)
        << "r = " << r;
  }
}

TEST(Theorem1, ExplicitCoefficientsMatchHandPolesForOneMode) {
  // r = 1 with hand-picked poles; checks sum of poles = -(p0 - B pb1 ... ) via eq. (3.12):
  // the lambda^{2r+2} coefficient gives p0 - B_1 p_1 = -(sum of poles).
  auto modal = arm::MakeModalData({25.0}, {0.4}, {1.2}, 1.0, 9.81);
  ASSERT_TRUE(modal.ok());
  auto poles =
      PoleSet::FromList({{-1.0, 2.0}, {-1.0, -2.0}, {-3.0, 6.0}, {-3.0, -6.0}, {-8.0, 0.0}});
  ASSERT_TRUE(poles.ok());
  auto c = ExplicitCoefficients(*modal, *poles);
  ASSERT_TRUE(c.ok());
  EXPECT_NEAR(c->p0 - modal->B[0] * c->p[0], 1.0 + 1.0 + 3.0 + 3.0 + 8.0, 1e-10);
}

TEST(Theorem1, RejectsTheDegenerateCasesWithClearErrors) {
  const double h = 2.0 * 9.81 / (M_PI * 1.0);
  auto poles =
      PoleSet::FromList({{-1.0, 2.0}, {-1.0, -2.0}, {-3.0, 6.0}, {-3.0, -6.0}, {-8.0, 0.0}});
  ASSERT_TRUE(poles.ok());
  // A_j0 = h.
  auto on_h = arm::MakeModalData({h}, {0.4}, {1.2}, 1.0, 9.81);
  ASSERT_TRUE(on_h.ok());
  auto s = ExplicitCoefficients(*on_h, *poles).status();
  EXPECT_EQ(s.field_path(), "modal.A[0]");
  EXPECT_NE(s.message().find("A_j0 = h"), std::string::npos);
  // beta = 1: B phi h / (A l) = 1.
  auto beta_one = arm::MakeModalData({25.0}, {25.0 / h}, {1.0}, 1.0, 9.81);
  ASSERT_TRUE(beta_one.ok());
  EXPECT_NEAR(beta_one->beta, 1.0, 1e-15);
  EXPECT_NE(ExplicitCoefficients(*beta_one, *poles).status().message().find("beta"),
            std::string::npos);
  // B_j0 = 0 is refused when the modal data are built.
  EXPECT_EQ(arm::MakeModalData({25.0}, {0.0}, {1.0}, 1.0, 9.81).status().field_path(), "B[0]");
  // Repeated A_j0.
  arm::ModalData repeated = *arm::MakeModalData({25.0, 36.0}, {0.4, 0.3}, {1.0, 1.0}, 1.0, 9.81);
  repeated.A[1] = 25.0;
  repeated.UpdateDerived();
  auto poles2 = PoleSet::FromList({{-1.0, 2.0},
                                   {-1.0, -2.0},
                                   {-3.0, 6.0},
                                   {-3.0, -6.0},
                                   {-4.0, 9.0},
                                   {-4.0, -9.0},
                                   {-8.0, 0.0}});
  ASSERT_TRUE(poles2.ok());
  EXPECT_NE(ExplicitCoefficients(repeated, *poles2).status().message().find("repeated A_j0"),
            std::string::npos);
  // Repeated and non-conjugate poles.
  EXPECT_NE(PoleSet::FromList({{-1.0, 0.0}, {-1.0, 0.0}, {-2.0, 0.0}})
                .status()
                .message()
                .find("repeated"),
            std::string::npos);
  EXPECT_NE(PoleSet::FromList({{-1.0, 2.0}, {-1.0, -2.5}, {-2.0, 0.0}})
                .status()
                .message()
                .find("conjugate"),
            std::string::npos);
}

TEST(Theorem2, HandBuiltCaseWithSmallUncertaintyPasses) {
  // One mode with B phi > 0, poles from the Theorem 3 start, a tiny uncertainty.
  auto modal = arm::MakeModalData({100.0}, {0.3}, {1.5}, 1.0, 9.81);
  ASSERT_TRUE(modal.ok());
  const PoleSet poles = TestPoles(*modal);
  UncertaintyMeasure small;
  small.sup_abs_dA = 0.01;
  small.max_rel_dB = 0.01;
  small.max_rel_d_phiB_over_A = 0.02;
  const Theorem2Report report = EvaluateTheorem2(*modal, poles, small);
  EXPECT_TRUE(report.holds) << report.first_failure;
  for (const ConditionReport& c : report.conditions) EXPECT_TRUE(c.holds) << c.name;
  EXPECT_GT(report.sigma, small.sup_abs_dA);
}

TEST(Theorem2, FastPolesBreakInterlacingAndLargeUncertaintyBreaksV) {
  auto modal = arm::MakeModalData({100.0}, {0.3}, {1.5}, 1.0, 9.81);
  ASSERT_TRUE(modal.ok());
  // All poles far beyond sqrt(A_1) = 10: the phase of Lambda(j 10) stays below pi, so
  // -Re L_1 > 0 fails (condition i), while ii (at sqrt(h) ~ 2.5) still holds.
  auto fast = PoleSet::FromList(
      {{-50.0, 10.0}, {-50.0, -10.0}, {-60.0, 20.0}, {-60.0, -20.0}, {-80.0, 0.0}});
  ASSERT_TRUE(fast.ok());
  UncertaintyMeasure big;
  big.sup_abs_dA = 100.0;  // > sigma = 50
  const Theorem2Report report = EvaluateTheorem2(*modal, *fast, big);
  EXPECT_FALSE(report.holds);
  EXPECT_EQ(report.first_failure, "i");
  EXPECT_TRUE(report.conditions[1].holds);   // ii
  EXPECT_TRUE(report.conditions[2].holds);   // iii
  EXPECT_FALSE(report.conditions[4].holds);  // v
  EXPECT_NEAR(report.sigma, 50.0, 1e-12);
  // The sign-based verdicts agree with the coefficient form of i-ii.
  EXPECT_LT(CoefficientFormMargin(*modal, *fast), 0.0);
}

TEST(Lemma3, TheIssuesNonNormalCounterexampleIsUnstableAndBauerFikeDoesNotCertifyIt) {
  // A = [[-1, 1e6], [0, -2]]: eigenvalues -1, -2 (sigma = 1); dA[1][0] = 1e-5, ||dA|| = 1e-5.
  Eigen::MatrixXd a(2, 2);
  a << -1.0, 1e6, 0.0, -2.0;
  Eigen::MatrixXd perturbed = a;
  perturbed(1, 0) = 1e-5;
  // Closed form: trace -3, det 2 - 10 = -8, so lambda = (-3 + sqrt(41)) / 2 = +1.7016.
  EXPECT_NEAR(SpectralAbscissa(perturbed), (-3.0 + std::sqrt(41.0)) / 2.0, 1e-9);
  const double sigma = 1.0, norm_dA = 1e-5;
  EXPECT_LT(norm_dA, sigma);  // Lemma 3 as printed would call this stable
  // Unit eigenvectors [1, 0] and [1e6, -1] / |.|: at angle t, kappa = cot(t / 2).
  const double cos_t = 1e6 / std::sqrt(1e12 + 1.0), sin_t = 1.0 / std::sqrt(1e12 + 1.0);
  const double kappa = (1.0 + cos_t) / sin_t;  // cot(t / 2) = 2e6 - 5e-7
  EXPECT_NEAR(EigenvectorConditionNumber(a) / kappa, 1.0, 1e-6);
  EXPECT_GT(EigenvectorConditionNumber(a) * norm_dA, sigma);  // Bauer-Fike: no certificate
}

TEST(Lemma3, SlidingMatrixKappaBoundsEveryEigenvalueShiftUnderRandomDeltaA) {
  // Bauer-Fike with SlidingEigenvectorCondition: each eigenvalue of the state matrix with the
  // A_j perturbed by at most rho lies within kappa rho of a nominal eigenvalue.
  const DesignProblem problem = *testing::LabArmProblem(2, 0.0999, 0.1001);
  const PoleSet poles = Theorem3Start(problem)->poles;
  const auto c = ExplicitCoefficients(problem.nominal, poles);
  ASSERT_TRUE(c.ok());
  const double kappa = SlidingEigenvectorCondition(problem.nominal, *c);
  ASSERT_TRUE(std::isfinite(kappa));
  EXPECT_GE(kappa, 1.0);
  const std::vector<Complex> nominal = Eigenvalues(SlidingStateMatrix(problem.nominal, *c));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double rho = 1e-3;
  double worst_ratio = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    arm::ModalData perturbed = problem.nominal;
    double largest = 0.0;
    for (double& a : perturbed.A) {
      const double d = rho * unit(rng);
      a += d;
      largest = std::max(largest, std::abs(d));
    }
    for (const Complex& e : Eigenvalues(SlidingStateMatrix(perturbed, *c))) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const Complex& n : nominal) nearest = std::min(nearest, std::abs(e - n));
      worst_ratio = std::max(worst_ratio, nearest / (kappa * largest));
    }
  }
  std::cout << "kappa " << kappa << " worst shift / (kappa |dA|) " << worst_ratio << "\n";
  EXPECT_LE(worst_ratio, 1.0);
  EXPECT_GT(worst_ratio, 0.0);
}

TEST(Theorem2, ReportsWhichCertificateItGivesAndWhetherItIsOne) {
  // Lab arm r = 2: (2.5) fails (B_2 phi_2 < 0), so nothing is certified, and the report says
  // what the design rests on instead.
  const DesignProblem two = *testing::LabArmProblem(2, 0.0999, 0.1001);
  const Theorem2Report fails =
      EvaluateTheorem2(two.nominal, Theorem3Start(two)->poles, two.uncertainty);
  EXPECT_FALSE(fails.certifies);
  EXPECT_EQ(fails.certificate.rfind("none", 0), 0u) << fails.certificate;
  // Hand-built one mode with a tiny uncertainty: every condition holds, Bauer-Fike's included.
  auto modal = arm::MakeModalData({100.0}, {0.3}, {1.5}, 1.0, 9.81);
  ASSERT_TRUE(modal.ok());
  const PoleSet poles = TestPoles(*modal);
  UncertaintyMeasure small;
  small.sup_abs_dA = 1e-6;
  const Theorem2Report holds = EvaluateTheorem2(*modal, poles, small);
  EXPECT_TRUE(holds.certifies) << holds.first_failure;
  EXPECT_NE(holds.certificate.find("Bauer-Fike"), std::string::npos);
  EXPECT_LT(holds.kappa_V * small.sup_abs_dA, holds.sigma);
  // The same poles with sup|dA_j| between sigma / kappa and sigma: the printed condition holds,
  // the Bauer-Fike one does not, and v is reported failing.
  UncertaintyMeasure between;
  between.sup_abs_dA = 0.5 * (holds.sigma / holds.kappa_V + holds.sigma);
  ASSERT_GT(holds.kappa_V, 1.0);
  const Theorem2Report gap = EvaluateTheorem2(*modal, poles, between);
  EXPECT_TRUE(gap.v_as_printed_holds);
  EXPECT_FALSE(gap.conditions[4].holds);
  EXPECT_FALSE(gap.certifies);
}

TEST(Theorem3, StartSatisfiesInterlacingForTheLabArm) {
  for (int r = 1; r <= 6; ++r) {
    DesignProblem problem;
    problem.nominal = LabModal(r);
    auto start = Theorem3Start(problem);
    ASSERT_TRUE(start.ok()) << start.status().ToString();
    const Theorem2Report report = EvaluateTheorem2(problem.nominal, start->poles, {});
    EXPECT_TRUE(report.conditions[0].holds) << "r = " << r;
    EXPECT_TRUE(report.conditions[1].holds) << "r = " << r;
    EXPECT_TRUE(report.conditions[2].holds) << "r = " << r;
    EXPECT_GT(start->phase_margin, 0.0);
    EXPECT_GT(CoefficientFormMargin(problem.nominal, start->poles), 0.0) << "r = " << r;
  }
}

DesignProblem LabProblem(int r, double payload_spread) {
  auto problem = testing::LabArmProblem(r, 0.1 - payload_spread, 0.1 + payload_spread);
  EXPECT_TRUE(problem.ok()) << problem.status().ToString();
  return problem.ok() ? *problem : DesignProblem{};
}

TEST(IpoptDesign, MaxMarginSatisfiesEveryConstraintAndBeatsTheStart) {
  for (int r = 1; r <= 3; ++r) {
    const DesignProblem problem = LabProblem(r, 1e-4);
    const DesignResult result = DesignPoles(problem, RunControl{});
    ASSERT_TRUE(result.is_success()) << result.status.ToString();
    std::cout << "r=" << r << " " << result.summary << " iterations " << result.iterations << "\n";
    for (auto p : result.poles.All()) std::cout << "  " << p << "\n";
    const ConstraintCheck check =
        CheckConstraints(problem, result.poles, result.max_pole_modulus, 0.0);
    EXPECT_TRUE(check.all_hold(1e-7));
    EXPECT_GT(result.sigma, result.start.sigma * 1.01);
    EXPECT_GE(result.sigma, result.required_sigma);
    const Theorem2Report report =
        EvaluateTheorem2(problem.nominal, result.poles, problem.uncertainty);
    EXPECT_TRUE(report.conditions[0].holds && report.conditions[1].holds &&
                report.conditions[2].holds);
    // Independent of the constraints: the coefficients place the designed poles, and the
    // closed loop's spectral abscissa (Eigen) is the reported -sigma.
    const Eigen::MatrixXd closed_loop = SlidingStateMatrix(problem.nominal, result.coefficients);
    EXPECT_LT(WorstRelativePoleError(result.poles.All(), Eigenvalues(closed_loop)), 1e-8);
    EXPECT_NEAR(-SpectralAbscissa(closed_loop), result.sigma, 1e-8 * result.sigma);
    EXPECT_GT(CoefficientFormMargin(problem.nominal, result.poles), 0.0) << "r = " << r;
  }
}

TEST(IpoptDesign, MaxMarginIsNoWorseThanTheReferenceSigmaForEveryModeCount) {
  // The lab arm, payload 0.1 +- 1e-4 kg, default modulus: sigma measured on main before the
  // logarithmic reformulation (limited by the 10 % pole separation, not by the solver). A
  // design that stalls or drifts to a worse local optimum falls below it. The abscissa of the
  // closed loop (Eigen) is checked, not the solver's own sigma.
  const double reference[] = {14.3543, 13.2647, 13.2490, 13.2492, 13.2505};
  for (int r = 1; r <= 5; ++r) {
    DesignProblem problem = LabProblem(r, 1e-4);
    problem.options.enforce_sigma_condition = false;
    const DesignResult result = DesignPoles(problem, RunControl{});
    ASSERT_TRUE(result.is_success()) << result.status.ToString();
    EXPECT_EQ(result.ipopt_status.rfind("Solve_Succeeded", 0), 0u) << result.ipopt_status;
    const double abscissa =
        SpectralAbscissa(SlidingStateMatrix(problem.nominal, result.coefficients));
    EXPECT_GE(-abscissa, reference[r - 1] * (1.0 - 1e-4)) << "r = " << r;
  }
}

TEST(IpoptDesign, AnIpoptOptionsFileInTheWorkingDirectoryIsIgnored) {
  // Ipopt's Initialize() reads ./ipopt.opt; the design must not depend on the working directory.
  const DesignProblem problem = LabProblem(2, 1e-4);
  const DesignResult before = DesignPoles(problem, RunControl{});
  const std::string directory = ::testing::TempDir() + "/ipopt_opt_test";
  ASSERT_EQ(std::system(("mkdir -p '" + directory + "'").c_str()), 0);
  std::ofstream(directory + "/ipopt.opt") << "max_iter 1\nbound_push 0.5\n";
  char previous[4096];
  ASSERT_NE(getcwd(previous, sizeof(previous)), nullptr);
  ASSERT_EQ(chdir(directory.c_str()), 0);
  const DesignResult after = DesignPoles(problem, RunControl{});
  ASSERT_EQ(chdir(previous), 0);
  ASSERT_TRUE(before.is_success() && after.is_success());
  EXPECT_EQ(after.iterations, before.iterations);
  EXPECT_EQ(after.sigma, before.sigma);
}

TEST(IpoptDesign, MinGainReachesTheRequiredSigmaWithASmallerNormThanTheStart) {
  DesignProblem problem = LabProblem(2, 0.001);
  problem.options.objective = DesignOptions::Objective::kMinGain;
  auto start = Theorem3Start(problem);
  ASSERT_TRUE(start.ok());
  problem.options.required_sigma = 0.9 * start->sigma;  // the start is feasible
  const DesignResult result = DesignPoles(problem, RunControl{});
  ASSERT_TRUE(result.is_success()) << result.status.ToString();
  std::cout << result.summary << " norm " << result.objective << " start " << result.start_objective
            << "\n";
  EXPECT_TRUE(CheckConstraints(problem, result.poles, result.max_pole_modulus,
                               problem.options.required_sigma)
                  .all_hold(1e-7));
  EXPECT_LT(result.objective, result.start_objective);
}

TEST(IpoptDesign, LargeUncertaintyIsInfeasibleAndNamesConditionV) {
  const DesignProblem problem = LabProblem(2, 0.09);
  const DesignResult result = DesignPoles(problem, RunControl{});
  ASSERT_FALSE(result.is_success());
  EXPECT_EQ(result.status.code(), StatusCode::kInfeasible);
  EXPECT_NE(result.status.message().find("Theorem 2 v"), std::string::npos)
      << result.status.message();
}

TEST(Verification, MonteCarloOnTheDesignedPolesIsStable) {
  const DesignProblem problem = LabProblem(2, 0.001);
  const DesignResult result = DesignPoles(problem, RunControl{});
  ASSERT_TRUE(result.is_success());
  const arm::ArmUncertainty u = LabPayloadRange(0.099, 0.101);
  MonteCarloOptions options;
  options.samples = 100;
  auto both = MonteCarloPhysical(LabArm(), u, 2, result.coefficients, options, RunControl{});
  ASSERT_TRUE(both.ok());
  const MonteCarloResult* mc = &both->exact;
  EXPECT_EQ(mc->stable_fraction, 1.0);
  EXPECT_LT(mc->worst_abscissa, 0.0);
  // A payload far outside every range: the search finds where stability ends, and there the
  // abscissa changes sign.
  auto range = StablePayloadRange(LabArm(), 2, result.coefficients, 5.0, RunControl{});
  ASSERT_TRUE(range.ok());
  std::cout << "stable payload [" << range->lo << ", " << range->hi << "]\n";
  EXPECT_LE(range->lo, 0.099);
  EXPECT_GE(range->hi, 0.101);
  if (!range->capped_hi) {
    EXPECT_LT(*AbscissaAtPayload(LabArm(), range->hi * 0.999, 2, result.coefficients), 0.0);
    EXPECT_GE(*AbscissaAtPayload(LabArm(), range->hi * 1.001 + 1e-9, 2, result.coefficients), 0.0);
  }
  // The real (nominal-shape) modal filter: same abscissa at the nominal payload, and its own
  // stable range ends where its abscissa changes sign.
  EXPECT_NEAR(*AbscissaAtPayload(LabArm(), 0.1, 2, result.coefficients, ModalFilter::kExact),
              *AbscissaAtPayload(LabArm(), 0.1, 2, result.coefficients,
                                 ModalFilter::kNominalShapes),
              1e-8);
  auto seen = StablePayloadRange(LabArm(), 2, result.coefficients, 5.0, RunControl{},
                                 ModalFilter::kNominalShapes);
  ASSERT_TRUE(seen.ok());
  std::cout << "stable payload, nominal-shape filter [" << seen->lo << ", " << seen->hi << "]\n";
  ASSERT_FALSE(seen->capped_hi);
  EXPECT_LT(*AbscissaAtPayload(LabArm(), seen->hi * 0.999, 2, result.coefficients,
                               ModalFilter::kNominalShapes),
            0.0);
  EXPECT_GE(*AbscissaAtPayload(LabArm(), seen->hi * 1.001, 2, result.coefficients,
                               ModalFilter::kNominalShapes),
            0.0);
  EXPECT_EQ(both->nominal_shapes.samples, 100);
  EXPECT_EQ(both->nominal_shapes.stable_fraction, 1.0);
  auto t2 = Theorem2PayloadRange(LabArm(), 2, result.poles, 5.0);
  ASSERT_TRUE(t2.ok());
  if (t2->has_value()) std::cout << "theorem2 payload [" << (*t2)->lo << ", " << (*t2)->hi << "]\n";
}

TEST(Simulation, SlidingModeLawSettlesTheTipOnTheTargetWithSpillover) {
  const DesignProblem problem = LabProblem(2, 0.001);
  const DesignResult design = DesignPoles(problem, RunControl{});
  ASSERT_TRUE(design.is_success());
  const arm::ArmUncertainty u = LabPayloadRange(0.099, 0.101);
  SimulationOptions options;
  options.duration = 4.0;
  options.plant_tip_mass = 0.1005;
  double largest = 0.0;
  for (auto p : design.poles.All()) largest = std::max(largest, std::abs(p));
  const SimulationResult sim = SimulateClosedLoop(LabArm(), u, problem.nominal, design.coefficients,
                                                  largest, options, RunControl{});
  ASSERT_TRUE(sim.is_success()) << sim.status.ToString();
  std::cout << "settle " << sim.settling_time << " overshoot " << sim.overshoot_percent
            << " residual " << sim.residual_tip_vibration << " tip err "
            << sim.final_tip_angle_error << " maxT " << sim.max_abs_torque << " rmsT "
            << sim.rms_torque << " max|s| " << sim.max_abs_s << " phi " << sim.boundary_layer
            << " dt " << sim.time_step << "\n";
  EXPECT_TRUE(sim.settled);
  EXPECT_LT(std::abs(sim.final_tip_angle_error), 1e-3);
  EXPECT_EQ(sim.plant_modes, 4);
}

TEST(Simulation, ThePapersModalGravityInTheControllerCostsTheSlidingModeOnTheRealBeam) {
  // Same design and plant payload; the plant's modes feel the Euler-Bernoulli gravity
  // g (rho_a int phi_j + m phi_j(l)) cos(theta) or the paper's M_j B_j (g/l) cos(theta); the
  // controller's equivalent control uses the paper's. With the beam's own gravity the model
  // error is a bias that K (sized for the payload box) does not cover: s leaves the boundary
  // layer for good (s ramps, the switching term saturated), while with the paper's gravity it
  // ends within a few layers (after the spillover transient).
  const DesignProblem problem = LabProblem(2, 0.001);
  const DesignResult design = DesignPoles(problem, RunControl{});
  ASSERT_TRUE(design.is_success());
  const arm::ArmUncertainty u = LabPayloadRange(0.099, 0.101);
  double largest = 0.0;
  for (auto p : design.poles.All()) largest = std::max(largest, std::abs(p));
  SimulationOptions options;
  options.duration = 4.0;
  options.plant_tip_mass = 0.1008;
  options.theta_initial = -0.1;
  options.distributed_gravity = false;
  const SimulationResult paper = SimulateClosedLoop(LabArm(), u, problem.nominal,
                                                    design.coefficients, largest, options, {});
  options.distributed_gravity = true;
  const SimulationResult beam = SimulateClosedLoop(LabArm(), u, problem.nominal,
                                                   design.coefficients, largest, options, {});
  ASSERT_TRUE(paper.is_success() && beam.is_success());
  std::cout << "max|s| paper " << paper.max_abs_s << " beam " << beam.max_abs_s << ", final s "
            << paper.s.back() << " / " << beam.s.back() << ", layer " << paper.boundary_layer
            << "\n";
  EXPECT_LT(std::abs(paper.s.back()), 10.0 * paper.boundary_layer);
  EXPECT_GT(std::abs(beam.s.back()), 1e4 * std::abs(paper.s.back()));
  EXPECT_TRUE(beam.settled);  // the tip still settles: the cost is the lost sliding mode
}

TEST(Simulation, NominalShapeFilterMeasuresTheExactModesAtTheNominalPayload) {
  // At the nominal payload the plant's first r shapes are the nominal ones, so the projection
  // is the identity (to quadrature accuracy) and both filters give the same closed loop.
  const DesignProblem problem = LabProblem(2, 0.001);
  const DesignResult design = DesignPoles(problem, RunControl{});
  ASSERT_TRUE(design.is_success());
  const arm::ArmUncertainty u = LabPayloadRange(0.099, 0.101);
  SimulationOptions options;
  options.duration = 1.0;
  options.theta_initial = -0.1;
  options.plant_tip_mass = 0.1;
  options.nominal_shape_filter = true;
  const SimulationResult real = SimulateClosedLoop(LabArm(), u, problem.nominal,
                                                   design.coefficients, 200.0, options, {});
  options.nominal_shape_filter = false;
  const SimulationResult ideal = SimulateClosedLoop(LabArm(), u, problem.nominal,
                                                    design.coefficients, 200.0, options, {});
  ASSERT_TRUE(real.is_success() && ideal.is_success());
  ASSERT_EQ(real.theta.size(), ideal.theta.size());
  for (size_t i = 0; i < real.theta.size(); ++i) EXPECT_NEAR(real.theta[i], ideal.theta[i], 1e-8);
  // A heavier payload: the filters see different coordinates, and the loops differ.
  options.plant_tip_mass = 0.3;
  const SimulationResult heavy_ideal = SimulateClosedLoop(LabArm(), u, problem.nominal,
                                                          design.coefficients, 200.0, options, {});
  options.nominal_shape_filter = true;
  const SimulationResult heavy_real = SimulateClosedLoop(LabArm(), u, problem.nominal,
                                                         design.coefficients, 200.0, options, {});
  ASSERT_TRUE(heavy_real.is_success() && heavy_ideal.is_success());
  EXPECT_GT(std::abs(heavy_real.theta.back() - heavy_ideal.theta.back()) +
                std::abs(heavy_real.s.back() - heavy_ideal.s.back()),
            1e-6);
}

TEST(IpoptDesign, ConcurrentDesignsAreSerialisedAndAgree) {
  // MUMPS in Debian's Ipopt 3.11 is not thread-safe; DesignPoles takes a process-wide lock.
  const DesignProblem problem = LabProblem(2, 1e-4);
  DesignResult a, b;
  std::thread first([&] { a = DesignPoles(problem, RunControl{}); });
  std::thread second([&] { b = DesignPoles(problem, RunControl{}); });
  first.join();
  second.join();
  ASSERT_TRUE(a.is_success() && b.is_success());
  EXPECT_EQ(a.sigma, b.sigma);
  for (size_t i = 0; i < a.poles.All().size(); ++i) EXPECT_EQ(a.poles.All()[i], b.poles.All()[i]);
}

}  // namespace
}  // namespace rdesign::placement
