#include "rdesign/rig/rig.h"

#include <gtest/gtest.h>

#include <cmath>

#include "rdesign/stewart/dido_plant.h"

namespace rdesign::rig {
namespace {

TEST(Realize, StateSpaceReproducesTheTransferMatrix) {
  // The Stewart DIDO plant spans poles from 0 to ~4800 rad/s: the scaled realisation keeps it.
  const TransferMatrix tm = stewart::AngleTransferMatrix(stewart::PaperExamplePlant());
  auto ss = Realize(tm);
  ASSERT_TRUE(ss.ok()) << ss.status().ToString();
  for (double w : {0.3, 3.0, 30.0, 300.0, 3000.0}) {
    const Eigen::MatrixXcd expected = tm.AtFrequency(w);
    const Eigen::MatrixXcd got = StateSpaceResponse(*ss, w);
    EXPECT_LT((got - expected).norm() / expected.norm(), 1e-8) << "w " << w;
  }
}

TEST(Realize, AnImproperEntryIsAnError) {
  TransferMatrix tm(1, 2);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{1.0}),
                                 Polynomial(std::vector<double>{1.0, 1.0}));
  tm.at(0, 1) = TransferFunction(Polynomial(std::vector<double>{1.0, 0.0, 0.0}),
                                 Polynomial(std::vector<double>{1.0, 1.0}));
  auto ss = Realize(tm);
  ASSERT_FALSE(ss.ok());
  EXPECT_EQ(ss.status().field_path(), "(0,1)");
}

TEST(SineDwell, LinearPlantGivesItsFrequencyResponse) {
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{5.0, 50.0}),
                                 Polynomial(std::vector<double>{1.0, 0.4, 25.0, 0.0}));
  auto ss = Realize(tm);
  ASSERT_TRUE(ss.ok());
  RigOptions options;
  for (double w : {0.7, 5.0, 40.0}) {
    const std::complex<double> dwell = SineDwell(*ss, 0, w, 2.0, DwellNonlinearity{}, options)(0);
    const std::complex<double> exact = tm.at(0, 0).AtFrequency(w);
    EXPECT_LT(std::abs(dwell - exact) / std::abs(exact), 1e-3) << "w " << w;
  }
}

TEST(RunExperiments, RepeatsCarryNoiseAroundTheTruthAndAmplitudes) {
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{1.0}),
                                 Polynomial(std::vector<double>{1.0, 1.0}));
  RigPlant plant{{"u"}, {"y"}, [tm](double w) { return tm.AtFrequency(w); }, std::nullopt};
  RigOptions options;
  options.frequencies_rad_s = {1.0, 2.0, 4.0};
  options.amplitudes = {1.0, 2.0};
  options.repeats = 400;
  options.outlier_probability = 0.0;
  options.noise_relative = 0.01;
  auto data = RunExperiments(plant, HiddenEffect{"delay", {{"delay_s", 0.1}}}, options);
  ASSERT_TRUE(data.ok());
  ASSERT_EQ(data->experiments.size(), 800u);
  EXPECT_EQ(*data->experiments[400].amplitude, 2.0);
  std::complex<double> mean = 0.0;
  double var = 0.0;
  for (int k = 0; k < 400; ++k) mean += data->experiments[k].response[1](0, 0);
  mean /= 400.0;
  for (int k = 0; k < 400; ++k) var += std::norm(data->experiments[k].response[1](0, 0) - mean);
  const std::complex<double> truth =
      tm.at(0, 0).AtFrequency(2.0) * std::exp(std::complex<double>(0, -0.2));
  EXPECT_LT(std::abs(mean - truth), 0.003);
  // Per-component sigma = 1 % of |H|: E|noise|^2 = 2 sigma^2.
  EXPECT_NEAR(std::sqrt(var / 400.0 / 2.0) / std::abs(truth), 0.01, 0.0015);
  // An amplitude-dependent effect needs the state space.
  EXPECT_FALSE(
      RunExperiments(plant, HiddenEffect{"backlash", {{"half_width", 0.1}}}, options).ok());
}

}  // namespace
}  // namespace rdesign::rig
