#include "rdesign/arm/flexible_arm.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "rdesign/arm/arm_json.h"

namespace rdesign::arm {
namespace {

constexpr double kPi = 3.14159265358979323846;

ArmParameters LabArm(double tip_mass = 0.5) {
  ArmParameters arm;
  arm.EI = 10.0;
  arm.rho_a = 1.0;
  arm.length = 1.0;
  arm.tip_mass = tip_mass;
  arm.hub_inertia = 0.05;
  arm.g = 9.81;
  return arm;
}

TEST(FrequencyEquation, ClampedFreeRootsMatchThomson) {
  auto roots = FrequencyEquationRoots(0.0, 3);
  ASSERT_TRUE(roots.ok()) << roots.status().ToString();
  EXPECT_NEAR((*roots)[0], 1.8751, 5e-5);
  EXPECT_NEAR((*roots)[1], 4.6941, 5e-5);
  EXPECT_NEAR((*roots)[2], 7.8548, 5e-5);
}

TEST(FrequencyEquation, UnitMassRatioRootsMatchPublishedSquares) {
  auto roots = FrequencyEquationRoots(1.0, 4);
  ASSERT_TRUE(roots.ok());
  const double published[] = {1.557298, 16.25009, 50.89584, 105.1983};
  for (int j = 0; j < 4; ++j) {
    const double square = (*roots)[j] * (*roots)[j];
    EXPECT_NEAR(square, published[j], 6e-7 * published[j]) << "root " << j + 1;
  }
}

TEST(FrequencyEquation, HighRootsApproachTheAsymptoticValues) {
  // mu = 0: x_j -> (2j - 1) pi / 2; mu -> large: x_j -> clamped-pinned roots ~ (4j - 3) pi / 4.
  auto free_roots = FrequencyEquationRoots(0.0, 30);
  ASSERT_TRUE(free_roots.ok());
  EXPECT_NEAR((*free_roots)[29], 29.5 * kPi, 1e-9);
  auto heavy = FrequencyEquationRoots(1e6, 10);
  ASSERT_TRUE(heavy.ok());
  EXPECT_NEAR((*heavy)[9], (4.0 * 9 + 1) * kPi / 4.0, 1e-5);
  for (double root : *heavy) EXPECT_NEAR(FrequencyEquationScaled(root, 1e6) / 1e6, 0.0, 1e-12);
}

TEST(FrequencyEquation, RejectsNegativeMassRatioAndZeroModes) {
  EXPECT_EQ(FrequencyEquationRoots(-0.1, 3).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(FrequencyEquationRoots(0.5, 0).status().code(), StatusCode::kInvalidArgument);
}

TEST(ModeShape, SatisfiesTheBoundaryConditionsWithTipMass) {
  const ArmParameters arm = LabArm(0.7);
  auto shapes = ArmModeShapes(arm, 8);
  ASSERT_TRUE(shapes.ok());
  const double l = arm.length, mu = arm.MassRatio();
  for (const ModeShape& phi : *shapes) {
    const double scale = std::abs(phi.Value(l));
    const double b4 = std::pow(phi.beta(), 4);
    EXPECT_NEAR(phi.Value(0.0), 0.0, 1e-12 * scale);
    EXPECT_NEAR(phi.Derivative(1, 0.0), 0.0, 1e-12 * scale * phi.beta());
    EXPECT_NEAR(phi.Derivative(2, l), 0.0, 1e-10 * scale * phi.beta() * phi.beta());
    // Shear balances the tip mass's inertia: phi'''(l) = -mu l beta^4 phi(l).
    EXPECT_NEAR(phi.Derivative(3, l), -mu * l * b4 * phi.Value(l), 1e-9 * scale * b4);
  }
}

TEST(ModeShape, HighModesDoNotCancelCatastrophically) {
  // The naive form cosh - cos - sigma (sinh - sin) loses ~ e^L / 1e16; ours stays O(1).
  auto shapes = ArmModeShapes(LabArm(0.0), 25);
  ASSERT_TRUE(shapes.ok());
  const ModeShape& phi = (*shapes)[24];
  double max_abs = 0.0;
  for (int i = 0; i <= 1000; ++i) max_abs = std::max(max_abs, std::abs(phi.Value(i / 1000.0)));
  EXPECT_LT(max_abs, 3.0);
  EXPECT_GT(max_abs, 0.5);
  EXPECT_NEAR(phi.Value(0.0), 0.0, 1e-12);
}

TEST(ModalData, ModesAreOrthogonalInTheMassInnerProduct) {
  const ArmParameters arm = LabArm(0.8);
  auto shapes = ArmModeShapes(arm, 6);
  ASSERT_TRUE(shapes.ok());
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      const ModeShape &a = (*shapes)[i], &b = (*shapes)[j];
      const double inner =
          arm.rho_a * IntegrateGaussLegendre([&](double x) { return a.Value(x) * b.Value(x); }, 0.0,
                                             arm.length, 20, 16) +
          arm.tip_mass * a.Value(arm.length) * b.Value(arm.length);
      EXPECT_NEAR(inner, i == j ? arm.rho_a * arm.length + arm.tip_mass : 0.0, 1e-11)
          << i << "," << j;
    }
  }
}

TEST(ModalData, QuadratureAgreesWithClosedForms) {
  for (double m : {0.0, 0.3, 2.0}) {
    const ArmParameters arm = LabArm(m);
    auto quad = ComputeModalData(arm, 10);
    auto closed = ComputeModalDataClosedForm(arm, 10);
    ASSERT_TRUE(quad.ok() && closed.ok());
    for (int j = 0; j < 10; ++j) {
      EXPECT_NEAR(quad->A[j], closed->A[j], 1e-10 * closed->A[j]) << "m " << m << " mode " << j;
      EXPECT_NEAR(quad->B[j], closed->B[j], 1e-10 * std::abs(closed->B[j]));
      EXPECT_NEAR(quad->M[j], closed->M[j], 1e-12 * closed->M[j]);
    }
    EXPECT_NEAR(quad->beta, closed->beta, 1e-10 * std::abs(closed->beta));
    EXPECT_NEAR(quad->h, 2.0 * 9.81 / kPi, 1e-14);
  }
}

TEST(ModalData, ClampedFreeUnitBeamHasTheTextbookFirstFrequency) {
  // omega_1 = 1.8751^2 sqrt(EI / (rho_a l^4)).
  ArmParameters arm = LabArm(0.0);
  auto data = ComputeModalData(arm, 1);
  ASSERT_TRUE(data.ok());
  const double omega = 1.87510407 * 1.87510407 * std::sqrt(arm.EI / arm.rho_a);
  EXPECT_NEAR(std::sqrt(data->A[0]), omega, 1e-7 * omega);
  EXPECT_GT(data->phi_e[0], 0.0);
  // Full modal sum of M_j B_j^2 approaches the beam's rigid inertia rho_a l^3 / 3 (+ m l^2).
  auto many = ComputeModalData(arm, 40);
  ASSERT_TRUE(many.ok());
  double sum = 0.0;
  for (int j = 0; j < 40; ++j) sum += many->M[j] * many->B[j] * many->B[j];
  EXPECT_NEAR(sum, arm.rho_a / 3.0, 1e-4);
}

TEST(ModalRange, CoversEverySampledPayloadAndScalesWithEI) {
  const ArmParameters arm = LabArm(0.5);
  ArmUncertainty uncertainty;
  uncertainty.tip_mass_lo = 0.3;
  uncertainty.tip_mass_hi = 0.9;
  uncertainty.EI_lo = 9.0;
  uncertainty.EI_hi = 11.0;
  auto range = ComputeModalRange(arm, uncertainty, 3);
  ASSERT_TRUE(range.ok()) << range.status().ToString();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> mass(0.3, 0.9), ei(9.0, 11.0);
  for (int trial = 0; trial < 20; ++trial) {
    ArmParameters sample = arm;
    sample.tip_mass = mass(rng);
    sample.EI = ei(rng);
    auto data = ComputeModalData(sample, 3);
    ASSERT_TRUE(data.ok());
    for (int j = 0; j < 3; ++j) {
      EXPECT_LE(data->A[j], range->A_hi[j] * (1 + 1e-12));
      EXPECT_GE(data->A[j], range->A_lo[j] * (1 - 1e-12));
      EXPECT_LE(std::abs(data->A[j] - range->nominal.A[j]), range->sup_abs_dA * (1 + 1e-12));
    }
  }
  // Lightest payload and stiffest beam give the highest first frequency.
  ArmParameters light = arm;
  light.tip_mass = 0.3;
  light.EI = 11.0;
  auto top = ComputeModalData(light, 1);
  EXPECT_NEAR(range->A_hi[0], top->A[0], 1e-12 * top->A[0]);
}

TEST(ArmModel, LinearModelHasTheModalFrequenciesAsPinnedHubZeros) {
  // Hub angle / torque vanishes at the clamped-beam frequencies (the hub is held still there).
  ArmParameters arm = LabArm(0.4);
  auto model = BuildArmModel(arm, 4);
  ASSERT_TRUE(model.ok());
  const ArmStateSpace system = LinearStateSpace(*model);
  const double w1 = std::sqrt(model->modal.A[0]);
  const Eigen::MatrixXcd response = FrequencyResponse(system, {w1, 0.5 * w1});
  EXPECT_LT(std::abs(response(0, 0)), 1e-9 * std::abs(response(1, 0)));
  // Far below the first mode the arm is a rigid inertia: theta / T ~ -1 / (J omega^2).
  const Eigen::MatrixXcd low = FrequencyResponse(system, {1e-3});
  const double rigid = model->rigid_inertia;
  EXPECT_NEAR(low(0, 0).real(), -1.0 / (rigid * 1e-6), 1e-4 / (rigid * 1e-6));
}

TEST(ArmModel, FreeMotionConservesEnergyWithGravity) {
  ArmParameters arm = LabArm(0.4);
  auto model = BuildArmModel(arm, 3);
  ASSERT_TRUE(model.ok());
  const int n = 4;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(n), v = Eigen::VectorXd::Zero(n);
  q[0] = -0.3;
  q[1] = 0.01;
  auto energy = [&](const Eigen::VectorXd& pos, const Eigen::VectorXd& vel) {
    double potential = model->gravity_moment * std::sin(pos[0]);
    for (int j = 0; j < 3; ++j) {
      potential += 0.5 * model->stiffness[1 + j] * pos[1 + j] * pos[1 + j] +
                   model->modal.M[j] * model->modal.B[j] * pos[1 + j] * arm.g / arm.length *
                       std::cos(pos[0]);
    }
    return 0.5 * vel.dot(model->mass * vel) + potential;
  };
  const double e0 = energy(q, v);
  const double dt = 1e-4;
  for (int step = 0; step < 5000; ++step) {  // RK4
    auto f = [&](const Eigen::VectorXd& p, const Eigen::VectorXd& u) {
      return model->Accelerations(0.0, p, u);
    };
    const Eigen::VectorXd k1v = f(q, v), k1q = v;
    const Eigen::VectorXd k2v = f(q + 0.5 * dt * k1q, v + 0.5 * dt * k1v), k2q = v + 0.5 * dt * k1v;
    const Eigen::VectorXd k3v = f(q + 0.5 * dt * k2q, v + 0.5 * dt * k2v), k3q = v + 0.5 * dt * k2v;
    const Eigen::VectorXd k4v = f(q + dt * k3q, v + dt * k3v), k4q = v + dt * k3v;
    q += dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q);
    v += dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
  }
  EXPECT_NEAR(energy(q, v), e0, 1e-7 * std::abs(e0) + 1e-9);
  EXPECT_GT(v.norm(), 0.1);  // it did move
}

TEST(ArmJson, NamesThePathOfABadField) {
  const auto doc = nlohmann::json::parse(
      R"({"arm": {"EI": 10, "rho_a": -1, "length": 1, "tip_mass": 0.5, "hub_inertia": 0.1}})");
  const io::JsonCursor root = io::JsonCursor::Root(doc);
  ReadFlexibleArm(root.Member("arm"));
  ASSERT_FALSE(root.ok());
  EXPECT_EQ(root.status().field_path(), "$.arm.rho_a");
}

TEST(ArmJson, RejectsUnknownKeysAndReadsDefaults) {
  const auto typo = nlohmann::json::parse(
      R"({"EI": 10, "rho_a": 1, "length": 1, "tip_mass": 0.5, "hub_inertia": 0.1, "tipmass": 2})");
  const io::JsonCursor root = io::JsonCursor::Root(typo);
  ReadFlexibleArm(root);
  EXPECT_EQ(root.status().field_path(), "$.tipmass");
  const auto good = nlohmann::json::parse(
      R"({"EI": 10, "rho_a": 1, "length": 1, "tip_mass": 0.5, "hub_inertia": 0.1})");
  const io::JsonCursor ok_root = io::JsonCursor::Root(good);
  const ArmParameters arm = ReadFlexibleArm(ok_root);
  ASSERT_TRUE(ok_root.ok());
  EXPECT_EQ(arm.g, 9.80665);
  EXPECT_EQ(arm.tip_mass, 0.5);
}

}  // namespace
}  // namespace rdesign::arm

namespace rdesign::arm {
namespace {

// The lab arm of the placement examples (1 m aluminium strip, 0.1 kg payload).
ArmParameters LabStrip() {
  ArmParameters arm;
  arm.EI = 7.875;
  arm.rho_a = 0.405;
  arm.length = 1.0;
  arm.tip_mass = 0.1;
  arm.hub_inertia = 0.01;
  arm.g = 9.81;
  return arm;
}

TEST(ArmModel, ModalGravityOfTheBeamDiffersFromThePapersAsTheIssueMeasured) {
  // The lab arm (1 m aluminium strip, 0.1 kg payload): the paper's G_j = M_j B_j g / l against
  // the Euler-Bernoulli G_j = g (rho_a int phi_j + m phi_j(l)); issue 14 quotes G_j / g.
  const ArmParameters arm = LabStrip();
  auto model = BuildArmModel(arm, 3);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  const double paper[] = {0.340, -0.050, 0.017}, beam[] = {0.407, -0.212, 0.123};
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(model->gravity_paper[j] / arm.g, paper[j], 1e-3) << j;  // issue: 3 decimals
    EXPECT_NEAR(model->gravity_distributed[j] / arm.g, beam[j], 1e-3) << j;
  }
  EXPECT_EQ(model->modal_gravity, model->gravity_paper);  // the default keeps the paper's
}

}  // namespace
}  // namespace rdesign::arm

namespace rdesign::arm {
namespace {

TEST(NominalShapeModel, MatricesEqualDirectQuadratureWithTheNominalShapes) {
  // The closed forms rest on the nominal shapes' orthogonality; integrate instead.
  const ArmParameters nominal = LabStrip();
  ArmParameters actual = nominal;
  actual.tip_mass = 0.35;
  actual.EI = 8.2;
  const int r = 3;
  auto model = BuildArmModel(nominal, r);
  auto data = ComputeModalData(nominal, r);
  ASSERT_TRUE(model.ok() && data.ok());
  auto seen = BuildNominalShapeModel(*data, nominal, actual);
  ASSERT_TRUE(seen.ok()) << seen.status().ToString();
  const double l = nominal.length, m = actual.tip_mass;
  for (int j = 0; j < r; ++j) {
    const ModeShape& pj = model->shapes[j];
    const double coupling =
        nominal.rho_a * IntegrateGaussLegendre([&](double x) { return x * pj.Value(x); }, 0, l,
                                               12, 16) +
        m * l * pj.Value(l);
    EXPECT_NEAR(seen->coupling[j], coupling, 1e-9 * std::abs(coupling)) << j;
    for (int k = 0; k < r; ++k) {
      const ModeShape& pk = model->shapes[k];
      const double mass =
          nominal.rho_a * IntegrateGaussLegendre(
                              [&](double x) { return pj.Value(x) * pk.Value(x); }, 0, l, 12, 16) +
          m * pj.Value(l) * pk.Value(l);
      const double stiffness =
          actual.EI * IntegrateGaussLegendre(
                          [&](double x) { return pj.Derivative(2, x) * pk.Derivative(2, x); }, 0,
                          l, 12, 16);
      const double scale_m = std::sqrt(seen->mass_qq(j, j) * seen->mass_qq(k, k));
      const double scale_k = std::sqrt(seen->stiffness(j, j) * seen->stiffness(k, k));
      EXPECT_NEAR(seen->mass_qq(j, k), mass, 1e-9 * scale_m) << j << k;
      EXPECT_NEAR(seen->stiffness(j, k), stiffness, 1e-8 * scale_k) << j << k;
    }
  }
}

TEST(NominalShapeModel, RitzFrequenciesBoundTheExactOnesFromAbove) {
  // Rayleigh-Ritz with r nominal shapes: the k-th eigenvalue of (K, M) is >= the exact A_k of
  // the actual arm (frequency equation), and close for the low modes.
  const ArmParameters nominal = LabStrip();
  auto data = ComputeModalData(nominal, 4);
  ASSERT_TRUE(data.ok());
  for (double payload : {0.0, 0.05, 0.3, 1.0}) {
    ArmParameters actual = nominal;
    actual.tip_mass = payload;
    auto seen = BuildNominalShapeModel(*data, nominal, actual);
    auto exact = ComputeModalData(actual, 4);
    ASSERT_TRUE(seen.ok() && exact.ok());
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ritz(seen->stiffness,
                                                                   seen->mass_qq);
    for (int k = 0; k < 4; ++k) {
      EXPECT_GE(ritz.eigenvalues()[k], exact->A[k] * (1.0 - 1e-10)) << payload << " " << k;
    }
    EXPECT_LT(ritz.eigenvalues()[0], exact->A[0] * 1.05) << payload;
  }
}

}  // namespace
}  // namespace rdesign::arm
