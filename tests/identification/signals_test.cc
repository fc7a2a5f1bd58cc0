#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>

#include "identification/fft.h"
#include "identification/test_systems.h"
#include "rdesign/identification/excitation.h"
#include "rdesign/identification/simulation.h"
#include "rdesign/identification/timeseries.h"

namespace rdesign::identification {
namespace {

using testing::cd;
using testing::DifferenceEquation;
using testing::DirectDft;
using testing::WhiteNoise;

// ---------------------------------------------------------------- transforms

TEST(Dft, AgreesWithTheDirectSumForFastAndPrimeLengths) {
  // 97 and 1009 are primes above the direct butterflies' limit: Bluestein's algorithm.
  for (Eigen::Index n : {1, 2, 7, 64, 97, 360, 1009}) {
    Eigen::VectorXcd x(n);
    const Eigen::VectorXd re = WhiteNoise(n, 1.0, n), im = WhiteNoise(n, 1.0, n + 1);
    for (Eigen::Index k = 0; k < n; ++k) x[k] = cd(re[k], im[k]);
    internal::Dft dft;
    const Eigen::VectorXcd expected = DirectDft(x);
    EXPECT_LT((dft.Forward(x) - expected).norm(), 1e-10 * expected.norm()) << "N " << n;
    EXPECT_LT((dft.Inverse(dft.Forward(x)) - x).norm(), 1e-12 * x.norm()) << "N " << n;
  }
}

// ---------------------------------------------------------------- excitation

ExcitationOptions MultisineOptions() {
  ExcitationOptions o;
  o.sample_time_s = 0.01;
  o.samples_per_period = 1000;
  o.periods = 3;
  o.min_frequency_rad_s = 1.0;
  o.max_frequency_rad_s = 60.0;
  o.amplitude = 2.5;
  return o;
}

// |U_k| of one period, k = 0 .. P - 1.
Eigen::VectorXd LineMagnitudes(const Excitation& signal) {
  return DirectDft(signal.u.head(signal.samples_per_period).cast<cd>()).cwiseAbs();
}

void ExpectExactlyTheStatedLines(const Excitation& signal) {
  const int P = signal.samples_per_period;
  const Eigen::VectorXd magnitude = LineMagnitudes(signal);
  for (int k = 1; 2 * k < P; ++k) {
    const bool excited =
        std::find(signal.excited_lines.begin(), signal.excited_lines.end(), k) != signal.excited_lines.end();
    // A cosine of amplitude a has |U_k| = a P / 2.
    EXPECT_NEAR(magnitude[k], excited ? signal.line_amplitude * P / 2.0 : 0.0, 1e-9 * P) << "line " << k;
  }
  EXPECT_NEAR(magnitude[0], 0.0, 1e-9 * P);
}

TEST(OddMultisine, ExcitesOddLinesOfTheBandWithEqualAmplitudesAndNothingElse) {
  const ExcitationOptions o = MultisineOptions();
  auto signal = GenerateExcitation(o);
  ASSERT_TRUE(signal.ok()) << signal.status().ToString();
  const int P = 1000;
  ASSERT_EQ(signal->u.size(), 3 * P);
  EXPECT_EQ(signal->u.segment(P, P), signal->u.head(P));  // periodic
  ExpectExactlyTheStatedLines(*signal);
  const double omega0 = 2.0 * M_PI / (P * o.sample_time_s);
  std::vector<int> all = signal->excited_lines;
  all.insert(all.end(), signal->detection_lines.begin(), signal->detection_lines.end());
  std::sort(all.begin(), all.end());
  // Every odd line of the band, either excited or left out for detection.
  std::vector<int> odd_in_band;
  for (int k = 1; k * omega0 <= o.max_frequency_rad_s; k += 2) {
    if (k * omega0 >= o.min_frequency_rad_s) odd_in_band.push_back(k);
  }
  EXPECT_EQ(all, odd_in_band);
  // One detection line in each complete group of three consecutive odd lines.
  for (size_t g = 0; g + 3 <= odd_in_band.size(); g += 3) {
    int left_out = 0;
    for (size_t i = g; i < g + 3; ++i) {
      left_out += std::count(signal->detection_lines.begin(), signal->detection_lines.end(), odd_in_band[i]);
    }
    EXPECT_EQ(left_out, 1) << "group from line " << odd_in_band[g];
  }
  for (size_t i = 0; i < signal->excited_lines.size(); ++i) {
    EXPECT_NEAR(signal->excited_frequencies_rad_s[i], signal->excited_lines[i] * omega0, 1e-12);
  }
  // The peak is the amplitude asked for; the crest factor is peak / rms of what was generated.
  const double peak = signal->u.cwiseAbs().maxCoeff();
  const double rms = std::sqrt(signal->u.squaredNorm() / signal->u.size());
  EXPECT_NEAR(peak, o.amplitude, 1e-12);
  EXPECT_NEAR(signal->crest_factor, peak / rms, 1e-12);
  // Parseval: rms^2 = lines a^2 / 2.
  EXPECT_NEAR(rms, signal->line_amplitude * std::sqrt(signal->excited_lines.size() / 2.0), 1e-9);
}

TEST(OddMultisine, CrestFactorReductionKeepsTheLinesAndLowersThePeak) {
  ExcitationOptions o = MultisineOptions();
  o.detection_group = 0;
  auto random_phase = GenerateExcitation(o);
  o.crest_factor_iterations = 200;
  auto reduced = GenerateExcitation(o);
  ASSERT_TRUE(random_phase.ok() && reduced.ok());
  ExpectExactlyTheStatedLines(*reduced);
  EXPECT_EQ(reduced->excited_lines, random_phase->excited_lines);
  EXPECT_NEAR(reduced->u.cwiseAbs().maxCoeff(), o.amplitude, 1e-12);
  // A random-phase multisine of many lines has a crest factor near 3 to 4; clipping brings it
  // under 2 (a single sine: sqrt(2) = 1.41). More power per line at the same peak.
  std::cout << "crest factor: random phases " << random_phase->crest_factor << ", after 200 "
            << "clipping iterations " << reduced->crest_factor << "\n";
  EXPECT_GT(random_phase->crest_factor, 2.5);
  EXPECT_LT(reduced->crest_factor, 2.0);
  EXPECT_GT(reduced->line_amplitude, 1.25 * random_phase->line_amplitude);
}

TEST(OddMultisine, TheSameSeedGivesTheSameSignalAndAnotherSeedAnother) {
  ExcitationOptions o = MultisineOptions();
  auto a = GenerateExcitation(o);
  auto b = GenerateExcitation(o);
  o.seed = 2;
  auto c = GenerateExcitation(o);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->u, b->u);
  EXPECT_GT((a->u - c->u).norm(), 0.1 * a->u.norm());
}

TEST(Chirp, PutsItsPowerInTheBandAndRepeatsEveryPeriod) {
  ExcitationOptions o = MultisineOptions();
  o.signal = ExcitationSignal::kChirp;
  o.min_frequency_rad_s = 5.0;
  o.max_frequency_rad_s = 100.0;
  for (ChirpSweep sweep : {ChirpSweep::kLogarithmic, ChirpSweep::kLinear}) {
    o.sweep = sweep;
    auto signal = GenerateExcitation(o);
    ASSERT_TRUE(signal.ok()) << signal.status().ToString();
    const int P = signal->samples_per_period;
    EXPECT_EQ(signal->u.segment(2 * P, P), signal->u.head(P));
    EXPECT_LE(signal->u.cwiseAbs().maxCoeff(), o.amplitude + 1e-12);
    const Eigen::VectorXd magnitude = LineMagnitudes(*signal);
    const double omega0 = 2.0 * M_PI / (P * o.sample_time_s);
    double in_band = 0.0, total = 0.0;
    for (int k = 1; 2 * k < P; ++k) {
      total += magnitude[k] * magnitude[k];
      if (k * omega0 >= o.min_frequency_rad_s && k * omega0 <= o.max_frequency_rad_s) {
        in_band += magnitude[k] * magnitude[k];
      }
    }
    EXPECT_GT(in_band / total, 0.95) << "sweep " << static_cast<int>(sweep);
  }
}

TEST(ExcitationErrors, NameTheOffendingField) {
  ExcitationOptions o = MultisineOptions();
  o.max_frequency_rad_s = M_PI / o.sample_time_s;  // Nyquist itself
  EXPECT_EQ(GenerateExcitation(o).status().field_path(), "band_rad_s[1]");
  o = MultisineOptions();
  o.min_frequency_rad_s = 0.0;
  EXPECT_EQ(GenerateExcitation(o).status().field_path(), "band_rad_s[0]");
  o = MultisineOptions();
  o.samples_per_period = 10;  // lines 6.3 rad/s apart: none odd in [1, 2] rad/s
  o.max_frequency_rad_s = 2.0;
  EXPECT_EQ(GenerateExcitation(o).status().field_path(), "band_rad_s");
  o = MultisineOptions();
  o.duration_s = 10.0;  // with periods
  EXPECT_EQ(GenerateExcitation(o).status().field_path(), "duration_s");
  o = MultisineOptions();
  o.detection_group = 1;
  EXPECT_EQ(GenerateExcitation(o).status().field_path(), "detection_group");
  o = MultisineOptions();
  o.crest_factor_iterations = -1;
  EXPECT_EQ(GenerateExcitation(o).status().field_path(), "crest_factor_iterations");
  o = MultisineOptions();
  o.amplitude = std::numeric_limits<double>::infinity();
  EXPECT_EQ(GenerateExcitation(o).status().field_path(), "amplitude");
}

// ---------------------------------------------------------------- simulation on a log

TEST(SimulateLinear, PeriodicSteadyStateOfADifferenceEquationIsExact) {
  const double T = 0.01;
  const DifferenceEquation plant = testing::Resonance();
  const int P = 300;
  const Eigen::VectorXd one = WhiteNoise(P, 1.0, 3);
  // The difference equation run for 20 periods: its last period is the steady state.
  const Eigen::VectorXd settled = plant.Filter(one.replicate(20, 1)).tail(P);
  auto simulated = SimulateLinear(
      [&](double w) { return Eigen::MatrixXcd::Constant(1, 1, plant.Response(w, T)); }, one, T,
      LinearSimulation::kPeriodicSteadyState);
  ASSERT_TRUE(simulated.ok()) << simulated.status().ToString();
  EXPECT_LT((simulated->col(0) - settled).norm(), 1e-10 * settled.norm());
}

TEST(SimulateLinear, FromRestMatchesTheDifferenceEquationStartedAtRest) {
  const double T = 0.01;
  const DifferenceEquation plant = testing::Resonance(0.8, 0.7);
  const Eigen::VectorXd u = WhiteNoise(777, 1.0, 4);
  const Eigen::VectorXd expected = plant.Filter(u);
  auto simulated = SimulateLinear(
      [&](double w) { return Eigen::MatrixXcd::Constant(1, 1, plant.Response(w, T)); }, u, T);
  ASSERT_TRUE(simulated.ok()) << simulated.status().ToString();
  // The impulse response (radius 0.8) is 1e-70 after the 777 samples of padding.
  EXPECT_LT((simulated->col(0) - expected).norm(), 1e-10 * expected.norm());
}

TEST(SimulateLinear, APoleAtZeroNeedsAZeroMeanPeriodicInput) {
  const double T = 0.01;
  const auto integrator = [T](double w) {
    // Discrete integrator T z^-1 / (1 - z^-1): infinite at 0.
    const cd z_inv = std::polar(1.0, -w * T);
    return Eigen::MatrixXcd::Constant(1, 1, T * z_inv / (1.0 - z_inv));
  };
  const Eigen::VectorXd u = WhiteNoise(200, 1.0, 6);
  auto from_rest = SimulateLinear(integrator, u, T);
  ASSERT_FALSE(from_rest.ok());
  EXPECT_EQ(from_rest.status().field_path(), "response");
  const Eigen::VectorXd zero_mean = u.array() - u.mean();
  auto periodic = SimulateLinear(integrator, zero_mean, T, LinearSimulation::kPeriodicSteadyState);
  ASSERT_TRUE(periodic.ok()) << periodic.status().ToString();
  // Steady state: y[n] - y[n - 1] = T u[n - 1] (circularly), zero mean.
  const Eigen::VectorXd& y = periodic->col(0);
  for (int n = 0; n < 200; ++n) {
    EXPECT_NEAR(y[n] - y[(n + 199) % 200], T * zero_mean[(n + 199) % 200], 1e-12) << n;
  }
  EXPECT_NEAR(y.mean(), 0.0, 1e-12);
}

TEST(Nrmse, IsOneHundredTimesOneMinusTheRelativeErrorNorm) {
  const Eigen::VectorXd measured = Eigen::Vector3d(1.0, 2.0, 3.0);
  EXPECT_DOUBLE_EQ(Nrmse(measured, measured), 100.0);
  EXPECT_DOUBLE_EQ(Nrmse(measured, Eigen::VectorXd(Eigen::Vector3d(1.0, 2.0, 4.0))), 100.0 * (1.0 - 1.0 / std::sqrt(2.0)));
  EXPECT_DOUBLE_EQ(Nrmse(measured, Eigen::VectorXd::Constant(3, 2.0)), 0.0);
  EXPECT_TRUE(std::isnan(Nrmse(Eigen::VectorXd::Constant(3, 1.0), measured)));
  Eigen::MatrixXd two(3, 2);
  two << 1.0, 1.0, 2.0, 2.0, 3.0, 3.0;
  Eigen::MatrixXd fit = two;
  fit(2, 1) = 4.0;
  const Eigen::VectorXd per_column = NrmsePerColumn(two, fit);
  EXPECT_DOUBLE_EQ(per_column[0], 100.0);
  EXPECT_DOUBLE_EQ(per_column[1], 100.0 * (1.0 - 1.0 / std::sqrt(2.0)));
}

// ---------------------------------------------------------------- time column

std::string Line(size_t i) { return "line " + std::to_string(i + 2); }  // a header line first

TEST(UniformSampleTime, GivesTheStepOfAJitteredButUniformClock) {
  std::vector<double> t;
  for (int i = 0; i < 1000; ++i) t.push_back(0.5 + 0.002 * i + (i % 3 == 0 ? 1e-6 : -1e-6));
  auto step = UniformSampleTime(t, Line);
  ASSERT_TRUE(step.ok()) << step.status().ToString();
  EXPECT_NEAR(*step, 0.002, 1e-8);
}

TEST(UniformSampleTime, ADroppedSampleIsAnErrorNamingItsLine) {
  std::vector<double> t;
  for (int i = 0; i < 5000; ++i) {
    if (i != 3000) t.push_back(0.001 * i);
  }
  auto step = UniformSampleTime(t, Line);
  ASSERT_FALSE(step.ok());
  EXPECT_EQ(step.status().field_path(), "line 3002");  // t[3000], the first sample after the gap
  EXPECT_NE(step.status().message().find("not uniform"), std::string::npos) << step.status().message();
}

TEST(UniformSampleTime, ATimeThatDoesNotIncreaseIsAnErrorNamingItsLine) {
  std::vector<double> t = {0.0, 0.1, 0.2, 0.2, 0.4};
  auto step = UniformSampleTime(t, Line);
  ASSERT_FALSE(step.ok());
  EXPECT_EQ(step.status().field_path(), "line 5");
  EXPECT_NE(step.status().message().find("does not increase"), std::string::npos);
  t = {0.0, 0.1, std::numeric_limits<double>::quiet_NaN(), 0.3};
  EXPECT_EQ(UniformSampleTime(t, Line).status().field_path(), "line 4");
}

TEST(ValidateTimeSeries, NamesTheExperimentAndChannelOfABadValue) {
  TimeSeries s;
  s.sample_time_s = 0.01;
  s.inputs = {"u"};
  s.outputs = {"y1", "y2"};
  TimeSeriesExperiment e;
  e.u = Eigen::MatrixXd::Ones(10, 1);
  e.y = Eigen::MatrixXd::Ones(10, 2);
  s.experiments = {e, e};
  s.experiments[1].y(4, 1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ValidateTimeSeries(s).field_path(), "experiments[1].y[4][1]");
  s.experiments[1].y = Eigen::MatrixXd::Ones(10, 1);
  EXPECT_EQ(ValidateTimeSeries(s).field_path(), "experiments[1].y");
  s.experiments[1] = e;
  s.experiments[0].id = s.experiments[1].id = "same";
  EXPECT_EQ(ValidateTimeSeries(s).field_path(), "experiments[1].id");
}

}  // namespace
}  // namespace rdesign::identification
