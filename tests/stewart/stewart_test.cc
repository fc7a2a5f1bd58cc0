#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>

#include "rdesign/stewart/dido_plant.h"
#include "rdesign/stewart/stewart_json.h"

namespace rdesign::stewart {
namespace {

using Complex = std::complex<double>;
using nlohmann::json;

// The second-order leg response written out from its definition (math-notes A.1), not via
// the library's polynomials.
Complex HandLegSpeed(const LegParameters& p, double w) {
  const double kcs = p.Kc * p.Ks;
  const double rt = p.R + kcs * p.Kf;
  const double k = kcs * p.KT / (p.J * p.L);
  const double a1 = p.B / p.J + rt / p.L;
  const double a2 = (p.Ke * p.KT + p.B * rt) / (p.J * p.L);
  return k / Complex(a2 - w * w, a1 * w);
}

TEST(StewartPlant, WithoutCouplingIsTwoSisoLegsOverS) {
  DidoPlant plant = PaperExamplePlant();
  plant.J12 = 0.0;
  plant.legs[1].KV = 1.7;  // distinct legs, so a swapped index would show
  plant.legs[1].R = 9.0;
  for (double w : {0.3, 1.0, 17.0, 250.0, 4000.0}) {
    const Eigen::Matrix2cd p = AngleResponse(plant, w);
    const Complex s(0.0, w);
    EXPECT_LT(std::abs(p(0, 0) - plant.legs[0].KV * HandLegSpeed(plant.legs[0], w) / s),
              1e-12 * std::abs(p(0, 0)));
    EXPECT_LT(std::abs(p(1, 1) - plant.legs[1].KV * HandLegSpeed(plant.legs[1], w) / s),
              1e-12 * std::abs(p(1, 1)));
    EXPECT_EQ(p(0, 1), Complex(0.0, 0.0));
    EXPECT_EQ(p(1, 0), Complex(0.0, 0.0));
  }
}

// An independent derivation of the coupled plant: the four first-principles equations at
// s = jw, solved as one linear system in (w_1, w_2, i_1, i_2):
//   (J_i s + B_i) w_i + J12 s w_other = KT_i i_i          (mechanics with inertial coupling)
//   (L_i s + R_i + Kcs_i Kf_i) i_i + Ke_i w_i = Kcs_i KV_i u_i   (current loop and armature)
TEST(StewartPlant, CoupledResponseSolvesTheFirstPrinciplesEquations) {
  DidoPlant plant = PaperExamplePlant();
  plant.legs[1].Ke = 0.27;
  plant.legs[1].L = 0.03;
  for (double w : {0.5, 3.0, 80.0, 900.0}) {
    const Complex s(0.0, w);
    Eigen::Matrix4cd a = Eigen::Matrix4cd::Zero();
    Eigen::Matrix<Complex, 4, 2> b = Eigen::Matrix<Complex, 4, 2>::Zero();
    for (int i = 0; i < 2; ++i) {
      const LegParameters& p = plant.legs[i];
      const double kcs = p.Kc * p.Ks;
      a(i, i) = p.J * s + p.B;
      a(i, 1 - i) = plant.J12 * s;
      a(i, 2 + i) = -p.KT;
      a(2 + i, 2 + i) = p.L * s + p.R + kcs * p.Kf;
      a(2 + i, i) = p.Ke;
      b(2 + i, i) = kcs * p.KV;
    }
    const Eigen::Matrix<Complex, 4, 2> x = a.partialPivLu().solve(b);
    const Eigen::Matrix2cd speed_per_input = x.topRows<2>();
    const Eigen::Matrix2cd p = AngleResponse(plant, w);
    EXPECT_LT((p - speed_per_input / s).norm(), 1e-10 * p.norm()) << "w = " << w;
  }
}

// Q(jw) G0(jw) = I: the division-free inverse polynomial against the direct response (which
// inverts I + G1 G2 by complex arithmetic), on the paper plant and an asymmetric one.
TEST(StewartPlant, InverseSpeedPolynomialInvertsTheDirectResponse) {
  DidoPlant asymmetric = PaperExamplePlant();
  asymmetric.legs[1].Ke = 0.27;
  asymmetric.legs[1].L = 0.03;
  asymmetric.legs[1].B = 0.0;
  asymmetric.J12 = 0.009;
  for (const DidoPlant& plant : {PaperExamplePlant(), asymmetric}) {
    const InverseSpeedPolynomial q = InverseSpeedResponse(plant);
    for (double w : {1e-3, 0.5, 3.0, 80.0, 4797.0, 1e6}) {
      const Eigen::Matrix2cd product = q.At(w) * SpeedResponse(plant, w);
      EXPECT_LT((product - Eigen::Matrix2cd::Identity()).norm(), 1e-11) << "w = " << w;
    }
  }
}

TEST(StewartPlant, TransferMatrixMatchesTheDirectResponse) {
  const DidoPlant plant = PaperExamplePlant();
  const TransferMatrix g0 = SpeedTransferMatrix(plant);
  const TransferMatrix p = AngleTransferMatrix(plant);
  EXPECT_EQ(g0.at(0, 0).den().degree(), 4);
  for (double w : {0.7, 10.0, 123.0, 2000.0}) {
    EXPECT_LT((g0.AtFrequency(w) - SpeedResponse(plant, w)).norm(),
              1e-9 * SpeedResponse(plant, w).norm());
    EXPECT_LT((p.AtFrequency(w) - AngleResponse(plant, w)).norm(),
              1e-9 * AngleResponse(plant, w).norm());
  }
  // Positive-definite inertia and positive parameters: the coupled plant is stable.
  EXPECT_TRUE(g0.at(0, 0).IsStable());
}

TEST(StewartPlant, PaperLegPolesAreNearHalfAndFortyEightHundredRadPerSecond) {
  const auto poles = LegSpeedTransfer(PaperExamplePlant().legs[0]).Poles();
  ASSERT_EQ(poles.size(), 2u);
  double lo = std::min(std::abs(poles[0]), std::abs(poles[1]));
  double hi = std::max(std::abs(poles[0]), std::abs(poles[1]));
  EXPECT_NEAR(lo, 0.53, 0.01);
  EXPECT_NEAR(hi, 4797.0, 2.0);
}

TEST(StewartPlant, ValidateNamesNonPositiveInertiaAndIndefiniteCoupling) {
  DidoPlant plant = PaperExamplePlant();
  EXPECT_TRUE(plant.Validate().ok());
  plant.legs[1].J = 0.0;
  EXPECT_EQ(plant.Validate().field_path(), "legs[1].J");
  plant = PaperExamplePlant();
  plant.J12 = -0.02;  // J12^2 = 4e-4 > J_1 J_2 = 1.32e-4
  EXPECT_EQ(plant.Validate().field_path(), "J12");
}

PerturbationSpec FivePercentSpec(Distribution distribution, int count, uint64_t seed) {
  PerturbationSpec spec;
  for (const char* name : {"Ke", "KV", "Ks", "Kc", "Kf", "J"}) {
    for (int p = 0; p < 10; ++p) {
      if (LegParameterNames()[p] == name) spec.leg[p] = 0.05;
    }
  }
  spec.J12 = 0.05;
  spec.distribution = distribution;
  spec.count = count;
  spec.seed = seed;
  return spec;
}

TEST(PerturbationSampler, IsReproducibleAndIndependentOfCount) {
  const DidoPlant nominal = PaperExamplePlant();
  const auto a = SamplePerturbedPlants(nominal, FivePercentSpec(Distribution::kUniform, 50, 7));
  const auto b = SamplePerturbedPlants(nominal, FivePercentSpec(Distribution::kUniform, 10, 7));
  const auto c = SamplePerturbedPlants(nominal, FivePercentSpec(Distribution::kUniform, 10, 8));
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(a[k].legs[0].Ke, b[k].legs[0].Ke);
    EXPECT_EQ(a[k].J12, b[k].J12);
    EXPECT_NE(a[k].legs[0].Ke, c[k].legs[0].Ke);
  }
}

TEST(PerturbationSampler, UniformDeltasStayInRangeWithTheRightSpreadPerLeg) {
  const DidoPlant nominal = PaperExamplePlant();
  const auto models =
      SamplePerturbedPlants(nominal, FivePercentSpec(Distribution::kUniform, 4000, 1));
  double sum = 0.0, sum_sq = 0.0, cross = 0.0;
  for (const auto& m : models) {
    // Unperturbed parameters keep their nominal value exactly.
    EXPECT_EQ(m.legs[0].R, nominal.legs[0].R);
    EXPECT_EQ(m.legs[1].KT, nominal.legs[1].KT);
    const double d0 = m.legs[0].J / nominal.legs[0].J - 1.0;
    const double d1 = m.legs[1].J / nominal.legs[1].J - 1.0;
    const double d12 = m.J12 / nominal.J12 - 1.0;
    EXPECT_LE(std::abs(d0), 0.05);
    EXPECT_LE(std::abs(d12), 0.05);
    sum += d0;
    sum_sq += d0 * d0;
    cross += d0 * d1;
  }
  const double n = static_cast<double>(models.size());
  EXPECT_NEAR(sum / n, 0.0, 0.003);
  // Var U(-r, r) = r^2 / 3; legs drawn independently: their covariance is near 0.
  EXPECT_NEAR(sum_sq / n, 0.05 * 0.05 / 3.0, 0.0001);
  EXPECT_NEAR(cross / n, 0.0, 0.0001);
}

TEST(PerturbationSampler, CommonLegsShareTheirDeltasAndKeepJ12Independent) {
  const DidoPlant nominal = PaperExamplePlant();
  PerturbationSpec spec = FivePercentSpec(Distribution::kUniform, 20, 4);
  spec.common_legs = true;
  const auto common = SamplePerturbedPlants(nominal, spec);
  spec.common_legs = false;
  const auto independent = SamplePerturbedPlants(nominal, spec);
  for (int k = 0; k < 20; ++k) {
    EXPECT_DOUBLE_EQ(common[k].legs[1].J / nominal.legs[1].J,
                     common[k].legs[0].J / nominal.legs[0].J);
    EXPECT_DOUBLE_EQ(common[k].legs[1].Kc, common[k].legs[0].Kc);
    // Leg 1 and J12 draw the same numbers either way.
    EXPECT_EQ(common[k].legs[0].Ke, independent[k].legs[0].Ke);
    EXPECT_EQ(common[k].J12, independent[k].J12);
    EXPECT_NE(independent[k].legs[1].Kc, independent[k].legs[0].Kc);
  }
}

TEST(PerturbationSampler, NormalDeltasHaveTheGivenStandardDeviationAndAreTruncated) {
  const DidoPlant nominal = PaperExamplePlant();
  const auto models =
      SamplePerturbedPlants(nominal, FivePercentSpec(Distribution::kNormal, 4000, 3));
  double sum_sq = 0.0;
  for (const auto& m : models) {
    const double d = m.legs[1].Kc / nominal.legs[1].Kc - 1.0;
    EXPECT_LE(std::abs(d), 0.15 + 1e-12);
    sum_sq += d * d;
  }
  // Truncation at 3 sigma lowers the variance by about 2.7 %.
  EXPECT_NEAR(std::sqrt(sum_sq / models.size()), 0.05 * std::sqrt(0.973), 0.002);
}

json PaperPlantJson() { return StewartPlantToJson(PaperExamplePlant()); }

std::string ParsePlantError(const json& plant) {
  const json doc = {{"plant", plant}};
  const io::JsonCursor root = io::JsonCursor::Root(doc);
  ReadStewartPlant(root.Member("plant"));
  return root.ok() ? "" : root.status().field_path() + ": " + root.status().message();
}

TEST(StewartJson, RoundTripsThePaperPlantWithNegativeCoupling) {
  const json doc = {{"plant", PaperPlantJson()}};
  const io::JsonCursor root = io::JsonCursor::Root(doc);
  const DidoPlant plant = ReadStewartPlant(root.Member("plant"));
  ASSERT_TRUE(root.ok()) << root.status().ToString();
  EXPECT_EQ(plant.J12, -0.008);
  EXPECT_EQ(plant.legs[1].J, 0.012);
  EXPECT_EQ(StewartPlantToJson(plant), PaperPlantJson());
}

TEST(StewartJson, EachBadPlantValueIsNamedByItsPath) {
  json p = PaperPlantJson();
  p["legs"][0]["R"] = -1.0;
  EXPECT_EQ(ParsePlantError(p), "$.plant.legs[0].R: must be > 0 (got -1)");
  p = PaperPlantJson();
  p["legs"][1]["J"] = 0.0;
  EXPECT_EQ(ParsePlantError(p), "$.plant.legs[1].J: must be > 0 (got 0)");
  p = PaperPlantJson();
  p["legs"][1].erase("Kf");
  EXPECT_EQ(ParsePlantError(p), "$.plant.legs[1].Kf: missing required key \"Kf\"");
  p = PaperPlantJson();
  p["legs"][0]["Kff"] = 1.0;
  EXPECT_EQ(ParsePlantError(p).rfind("$.plant.legs[0].Kff:", 0), 0u);
  p = PaperPlantJson();
  p["legs"].erase(1);
  EXPECT_EQ(ParsePlantError(p).rfind("$.plant.legs:", 0), 0u);
  p = PaperPlantJson();
  p["J12"] = std::nan("");
  EXPECT_EQ(ParsePlantError(p), "$.plant.J12: must be a finite number, got NaN");
  p = PaperPlantJson();
  p["J12"] = 0.02;
  EXPECT_EQ(ParsePlantError(p).rfind("$.plant.J12: the inertia matrix", 0), 0u);
  p = PaperPlantJson();
  p["type"] = "stewart";
  EXPECT_EQ(ParsePlantError(p).rfind("$.plant.type:", 0), 0u);
}

TEST(StewartJson, PerturbationSpecChecksSpreadsCountAndSeed) {
  const json good = PerturbationSpecToJson(FivePercentSpec(Distribution::kUniform, 100, 1));
  auto error = [](const json& spec) {
    const json doc = {{"perturbation", spec}};
    const io::JsonCursor root = io::JsonCursor::Root(doc);
    ReadPerturbationSpec(root.Member("perturbation"));
    return root.ok() ? std::string() : root.status().field_path();
  };
  EXPECT_EQ(error(good), "");
  json s = good;
  s["count"] = 0;
  EXPECT_EQ(error(s), "$.perturbation.count");
  s = good;
  s["relative"]["Kx"] = 0.1;
  EXPECT_EQ(error(s), "$.perturbation.relative.Kx");
  s = good;
  s["relative"]["J"] = 1.0;
  EXPECT_EQ(error(s), "$.perturbation.relative.J");
  s = good;
  s["distribution"] = "normal";
  s["relative"]["J12"] = 0.4;
  EXPECT_EQ(error(s), "$.perturbation.relative.J12");
  s = good;
  s.erase("seed");
  EXPECT_EQ(error(s), "$.perturbation.seed");
  s = good;
  s["seed"] = 1.5;
  EXPECT_EQ(error(s), "$.perturbation.seed");
  s = good;
  s["legs"] = "shared";
  EXPECT_EQ(error(s), "$.perturbation.legs");
}

}  // namespace
}  // namespace rdesign::stewart
