#include "rdesign/identification/estimation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>

#include "identification/test_systems.h"
#include "rdesign/identification/excitation.h"

namespace rdesign::identification {
namespace {

using testing::cd;
using testing::ContinuousSystem;
using testing::DifferenceEquation;
using testing::Multisine;
using testing::OddLines;
using testing::WhiteNoise;

TimeSeries Siso(double sample_time_s, const Eigen::VectorXd& u, const Eigen::VectorXd& y) {
  TimeSeries s;
  s.sample_time_s = sample_time_s;
  s.inputs = {"u"};
  s.outputs = {"y"};
  TimeSeriesExperiment e;
  e.id = "run";
  e.u = u;
  e.y = y;
  s.experiments.push_back(std::move(e));
  return s;
}

// Real and imaginary errors over their stated standard deviation, at every estimated frequency.
struct Calibration {
  int values = 0;
  double mean_square = 0;
  double within_95 = 0;  // fraction with |z| <= 1.96
};

Calibration Standardise(const FrequencyResponseData& data, size_t experiment,
                        const std::function<cd(double omega, int output, int input)>& truth) {
  Calibration c;
  const FrdExperiment& e = data.experiments[experiment];
  for (size_t f = 0; f < data.frequencies_rad_s.size(); ++f) {
    for (int o = 0; o < data.num_outputs(); ++o) {
      for (int i = 0; i < data.num_inputs(); ++i) {
        const cd error = e.response[f](o, i) - truth(data.frequencies_rad_s[f], o, i);
        const double sd = e.standard_deviation[f](o, i);
        for (double z : {error.real() / sd, error.imag() / sd}) {
          ++c.values;
          c.mean_square += z * z;
          if (std::abs(z) <= 1.96) c.within_95 += 1.0;
        }
      }
    }
  }
  c.mean_square /= c.values;
  c.within_95 /= c.values;
  std::cout << "calibration over " << c.values << " values: mean z^2 " << c.mean_square
            << ", within 1.96: " << c.within_95 << "\n";
  return c;
}

double LargestRelativeError(const FrequencyResponseData& data, const std::function<cd(double)>& truth) {
  double worst = 0.0;
  for (size_t f = 0; f < data.frequencies_rad_s.size(); ++f) {
    const cd h = truth(data.frequencies_rad_s[f]);
    worst = std::max(worst, std::abs(data.experiments[0].response[f](0, 0) - h) / std::abs(h));
  }
  return worst;
}

// ---------------------------------------------------------------- periodic (exact DFT lines)

TEST(PeriodicEstimate, NoiseFreeMultisineInSteadyStateGivesTheExactResponseAtItsLines) {
  const double T = 0.01;
  const int P = 256;
  const Multisine ms = Multisine::Random(OddLines(1, 61), P * T, 7);
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd u = ms.Sample(T, 6 * P);
  const TimeSeries log = Siso(T, u, plant.Filter(u));
  EstimationOptions options;
  options.periodic.discard_periods = 2;  // the transient (poles at radius 0.85) is gone after
  auto estimate = EstimateFrequencyResponse(log, options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  const ExperimentEstimate& r = estimate->experiments[0];
  EXPECT_EQ(r.method, EstimationMethod::kPeriodic);
  EXPECT_EQ(r.period_samples, P);  // detected from the input
  EXPECT_EQ(r.periods, 4);
  EXPECT_TRUE(r.odd_multisine);
  // Exactly the excited lines, no other.
  ASSERT_EQ(estimate->data.frequencies_rad_s.size(), ms.lines.size());
  for (size_t i = 0; i < ms.lines.size(); ++i) {
    EXPECT_NEAR(estimate->data.frequencies_rad_s[i], 2.0 * M_PI * ms.lines[i] / (P * T), 1e-12);
  }
  EXPECT_LT(LargestRelativeError(estimate->data, [&](double w) { return plant.Response(w, T); }), 1e-10);
}

TEST(PeriodicEstimate, EveryOutputOfOneInputGetsItsOwnResponse) {
  const double T = 0.01;
  const int P = 240;
  const Multisine ms = Multisine::Random(OddLines(1, 71), P * T, 12);
  const DifferenceEquation first = testing::Resonance(0.85, 0.4);
  const DifferenceEquation second = {{0.0, 0.5}, {1.0, -0.5}};  // a lag with a sample of delay
  TimeSeries log;
  log.sample_time_s = T;
  log.inputs = {"u"};
  log.outputs = {"y1", "y2"};
  TimeSeriesExperiment e;
  e.u = ms.Sample(T, 5 * P);
  e.y.resize(e.u.rows(), 2);
  e.y.col(0) = first.Filter(e.u.col(0));
  e.y.col(1) = second.Filter(e.u.col(0));
  log.experiments.push_back(std::move(e));
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  auto estimate = EstimateFrequencyResponse(log, options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  ASSERT_EQ(estimate->data.num_frequencies(), 36);
  for (int f = 0; f < 36; ++f) {
    const double w = estimate->data.frequencies_rad_s[f];
    const Eigen::MatrixXcd& g = estimate->data.experiments[0].response[f];
    ASSERT_EQ(g.rows(), 2);
    EXPECT_LT(std::abs(g(0, 0) - first.Response(w, T)), 1e-10 * std::abs(first.Response(w, T)));
    EXPECT_LT(std::abs(g(1, 0) - second.Response(w, T)), 1e-10 * std::abs(second.Response(w, T)));
  }
}

// An odd multisine (odd lines only) changes sign every half period. Logged for 1.5 periods
// it holds no two periods, but three half periods, each a realisation of the odd lines.
TimeSeries OddSignalTail(const Multisine& ms, int period, int half_periods, double T,
                         const DifferenceEquation& plant) {
  const Eigen::VectorXd u = ms.Sample(T, 10 * period);  // the tail is in steady state
  const Eigen::Index n = static_cast<Eigen::Index>(half_periods) * period / 2;
  return Siso(T, u.tail(n), plant.Filter(u).tail(n));
}

TEST(PeriodicEstimate, AnOddSignalShorterThanTwoPeriodsIsEstimatedOverItsHalfPeriods) {
  const double T = 0.01;
  const int P = 256;
  const Multisine ms = Multisine::Random(OddLines(1, 61), P * T, 21);
  const DifferenceEquation plant = testing::Resonance();
  const TimeSeries log = OddSignalTail(ms, P, 3, T, plant);
  EXPECT_EQ(DetectInputPeriod(log.experiments[0].u), P);
  auto estimate = EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  const ExperimentEstimate& r = estimate->experiments[0];
  EXPECT_EQ(r.method, EstimationMethod::kPeriodic);
  EXPECT_EQ(r.period_samples, P);
  EXPECT_TRUE(r.antiperiodic);
  EXPECT_EQ(r.half_periods, 3);
  EXPECT_EQ(r.samples_used, 3 * P / 2);
  EXPECT_FALSE(r.odd_multisine);  // no even line is seen: no distortion report
  ASSERT_EQ(estimate->data.frequencies_rad_s.size(), ms.lines.size());
  for (size_t i = 0; i < ms.lines.size(); ++i) {
    EXPECT_NEAR(estimate->data.frequencies_rad_s[i], 2.0 * M_PI * ms.lines[i] / (P * T), 1e-12);
  }
  EXPECT_LT(LargestRelativeError(estimate->data, [&](double w) { return plant.Response(w, T); }), 1e-10);
}

TEST(PeriodicEstimate, AnOffsetDoesNotReachTheOddLinesOfHalfPeriods) {
  const double T = 0.01;
  const int P = 200;
  Multisine ms = Multisine::Random(OddLines(1, 41), P * T, 4);
  const DifferenceEquation plant = testing::Resonance(0.8, 0.7);
  TimeSeries log = OddSignalTail(ms, P, 2, T, plant);
  log.experiments[0].u.array() += 0.3;  // offsets of a sensor on either channel
  log.experiments[0].y.array() -= 2.0;
  auto estimate = EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  EXPECT_TRUE(estimate->experiments[0].antiperiodic);
  EXPECT_LT(LargestRelativeError(estimate->data, [&](double w) { return plant.Response(w, T); }), 1e-10);
}

TEST(PeriodicEstimate, TheStatedVarianceOfAHalfPeriodEstimateIsThatOverNoiseRealisations) {
  // Monte Carlo: over 300 noise realisations, the mean stated variance of every component at
  // every line against the variance of the estimates themselves.
  const double T = 0.01;
  const int P = 128;
  const Multisine ms = Multisine::Random(OddLines(1, 31), P * T, 9);
  const DifferenceEquation plant = testing::Resonance(0.85, 0.9);
  const TimeSeries clean = OddSignalTail(ms, P, 3, T, plant);
  const int runs = 300;
  const size_t lines = ms.lines.size();
  std::vector<std::vector<cd>> g(lines);
  std::vector<double> stated(lines, 0.0);
  for (int k = 0; k < runs; ++k) {
    TimeSeries log = clean;
    log.experiments[0].y += WhiteNoise(log.experiments[0].y.rows(), 0.05, 1000 + k);
    auto estimate = EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{});
    ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
    ASSERT_TRUE(estimate->experiments[0].antiperiodic);
    ASSERT_EQ(estimate->data.frequencies_rad_s.size(), lines);  // the noise is far below min_snr
    for (size_t f = 0; f < lines; ++f) {
      g[f].push_back(estimate->data.experiments[0].response[f](0, 0));
      stated[f] += std::pow(estimate->data.experiments[0].standard_deviation[f](0, 0), 2) / runs;
    }
  }
  double ratio = 0.0;  // mean over lines and both components of empirical / stated variance
  for (size_t f = 0; f < lines; ++f) {
    cd mean = 0.0;
    for (const cd& v : g[f]) mean += v / static_cast<double>(runs);
    double re = 0.0, im = 0.0;
    for (const cd& v : g[f]) {
      re += std::pow((v - mean).real(), 2) / (runs - 1);
      im += std::pow((v - mean).imag(), 2) / (runs - 1);
    }
    ratio += (re + im) / (2.0 * stated[f] * lines);
  }
  std::cout << "empirical / stated variance over " << lines << " lines: " << ratio << "\n";
  EXPECT_NEAR(ratio, 1.0, 0.06);  // 16 lines x 2 components x 300 runs: about 1.5 % sd
}

TEST(PeriodicEstimate, APrimePeriodLengthIsEstimatedExactlyToo) {
  // 251 samples: no fast factorisation, the transform goes through Bluestein's algorithm.
  const double T = 0.002;
  const int P = 251;
  const Multisine ms = Multisine::Random({1, 2, 3, 5, 8, 13, 21, 34, 55, 89, 124}, P * T, 3);
  const DifferenceEquation plant = testing::Resonance(0.8, 1.1);
  const Eigen::VectorXd u = ms.Sample(T, 5 * P);
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  auto estimate = EstimateFrequencyResponse(Siso(T, u, plant.Filter(u)), options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  EXPECT_EQ(estimate->experiments[0].period_samples, P);
  EXPECT_FALSE(estimate->experiments[0].odd_multisine);
  EXPECT_EQ(estimate->data.num_frequencies(), 11);
  EXPECT_LT(LargestRelativeError(estimate->data, [&](double w) { return plant.Response(w, T); }), 1e-10);
}

TEST(PeriodicEstimate, ContinuousPlantIntegratedInTimeGivesItsAnalyticResponse) {
  // A lightly damped mode (20 rad/s, damping 0.1) integrated by RK4 between the samples: the
  // sampled steady state of a band-limited input is that of the continuous system, so the
  // estimate is G(i omega) itself (to the integrator's error), not a discretised response.
  const double T = 0.005;
  const int P = 1000;
  const double wn = 20.0, zeta = 0.1;
  ContinuousSystem plant;
  plant.A = (Eigen::Matrix2d() << 0.0, 1.0, -wn * wn, -2.0 * zeta * wn).finished();
  plant.B = Eigen::Vector2d(0.0, wn * wn);
  plant.C = Eigen::RowVector2d(1.0, 0.0);
  const Multisine ms = Multisine::Random(OddLines(1, 79), P * T, 11);
  const Eigen::VectorXd y = plant.Simulate(ms, T, 6 * P, 10);
  EstimationOptions options;
  options.periodic.discard_periods = 3;  // e^{-zeta wn 15 s} = 1e-13
  auto estimate = EstimateFrequencyResponse(Siso(T, ms.Sample(T, 6 * P), y), options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  EXPECT_EQ(estimate->data.num_frequencies(), 40);
  EXPECT_LT(LargestRelativeError(estimate->data, [&](double w) { return plant.Response(w); }), 1e-6);
}

TEST(PeriodicEstimate, NoisyOutputGivesErrorsOfTheStatedStandardDeviation) {
  const double T = 0.01;
  const int P = 512;
  const Multisine ms = Multisine::Random(OddLines(1, 199), P * T, 5);
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd u = ms.Sample(T, 14 * P);
  const Eigen::VectorXd y = plant.Filter(u) + WhiteNoise(u.size(), 0.3, 99);
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  auto estimate = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  ASSERT_EQ(estimate->data.num_frequencies(), 100);
  const Calibration c =
      Standardise(estimate->data, 0, [&](double w, int, int) { return plant.Response(w, T); });
  // 200 values; the standard deviation estimated from 12 periods makes z a t variate with 22
  // degrees of freedom (E z^2 = 1.1). A standard deviation off by sqrt(2) gives 0.55 or 2.2.
  EXPECT_GT(c.mean_square, 0.75);
  EXPECT_LT(c.mean_square, 1.5);
  EXPECT_GT(c.within_95, 0.90);
  EXPECT_LT(c.within_95, 0.99);
}

TEST(PeriodicEstimate, TheTransientIsFoundAndDroppedWhenNoDiscardIsStated) {
  // A slow resonance (radius 0.97: the start-up transient lasts about one period of 256).
  const double T = 0.01;
  const int P = 256;
  const Multisine ms = Multisine::Random(OddLines(1, 101), P * T, 13);
  const DifferenceEquation plant = testing::Resonance(0.97, 0.3);
  const Eigen::VectorXd u = ms.Sample(T, 8 * P);
  const Eigen::VectorXd y = plant.Filter(u) + WhiteNoise(u.size(), 0.05, 14);
  const auto truth = [&](double w, int, int) { return plant.Response(w, T); };
  EstimationOptions options;  // discard_periods: found from the output
  auto found = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  EXPECT_EQ(found->experiments[0].transient_periods, 1);
  EXPECT_EQ(found->experiments[0].periods, 7);
  const Calibration c = Standardise(found->data, 0, truth);
  EXPECT_GT(c.mean_square, 0.7);
  EXPECT_LT(c.mean_square, 1.5);
  // Kept, the transient is counted as noise: larger standard deviations (and errors).
  options.periodic.discard_periods = 0;
  options.min_snr = 0.0;
  auto kept = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->experiments[0].transient_periods, 0);
  const Calibration k = Standardise(kept->data, 0, truth);
  double found_sd = 0, kept_sd = 0;
  for (int f = 0; f < found->data.num_frequencies(); ++f) found_sd += found->data.experiments[0].standard_deviation[f](0, 0);
  for (int f = 0; f < kept->data.num_frequencies(); ++f) kept_sd += kept->data.experiments[0].standard_deviation[f](0, 0);
  std::cout << "mean standard deviation: transient dropped " << found_sd / found->data.num_frequencies()
            << ", kept " << kept_sd / kept->data.num_frequencies() << " (mean z^2 " << k.mean_square << ")\n";
  EXPECT_GT(kept_sd / kept->data.num_frequencies(), 1.5 * found_sd / found->data.num_frequencies());
}

TEST(PeriodicEstimate, AStationaryLogLosesNoPeriodToTheTransientSearch) {
  // Steady state from the first sample (the log starts after the transient), white noise:
  // no period differs from the others.
  const double T = 0.01;
  const int P = 256;
  const Multisine ms = Multisine::Random(OddLines(1, 101), P * T, 15);
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd u = ms.Sample(T, 10 * P);
  const Eigen::VectorXd settled = plant.Filter(u).tail(6 * P);
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    const Eigen::VectorXd y = settled + WhiteNoise(settled.size(), 0.05, seed);
    auto estimate = EstimateFrequencyResponse(Siso(T, u.tail(6 * P), y), EstimationOptions{}, RunControl{});
    ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
    EXPECT_EQ(estimate->experiments[0].transient_periods, 0) << "seed " << seed;
    EXPECT_EQ(estimate->experiments[0].periods, 6) << "seed " << seed;
  }
}

TEST(PeriodicEstimate, DriftOfAnIntegratingPlantIsRemovedByDetrending) {
  // G(s) = K / (s (tau s + 1)) with an input offset: the output ramps by K offset per second.
  const double T = 0.01, K = 2.0, tau = 0.2;
  const int P = 400;
  ContinuousSystem plant;
  plant.A = (Eigen::Matrix2d() << 0.0, 1.0, 0.0, -1.0 / tau).finished();
  plant.B = Eigen::Vector2d(0.0, K / tau);
  plant.C = Eigen::RowVector2d(1.0, 0.0);
  Multisine ms = Multisine::Random(OddLines(1, 41), P * T, 2);
  ms.offset = 0.2;
  const Eigen::VectorXd y = plant.Simulate(ms, T, 8 * P, 10);
  const Eigen::VectorXd u = ms.Sample(T, 8 * P);
  const auto truth = [&](double w) { return plant.Response(w); };
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  options.detrend = Detrend::kDrift;
  auto detrended = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
  ASSERT_TRUE(detrended.ok()) << detrended.status().ToString();
  EXPECT_EQ(detrended->data.num_frequencies(), 21);
  EXPECT_LT(LargestRelativeError(detrended->data, truth), 1e-6);
  // Without it, the ramp leaks into every line (tens of percent at the lowest).
  options.detrend = Detrend::kNone;
  options.min_snr = 0.0;  // the ramp differs from period to period: keep every line to compare
  auto raw = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
  ASSERT_TRUE(raw.ok()) << raw.status().ToString();
  EXPECT_GT(LargestRelativeError(raw->data, truth), 0.05);
}

TEST(PeriodicEstimate, LinesWithoutExcitationAreLeftOut) {
  // Lines 1..40 excited except 10..19: the output there is noise only.
  const double T = 0.01;
  const int P = 200;
  std::vector<int> lines;
  for (int k = 1; k <= 40; ++k) {
    if (k < 10 || k > 19) lines.push_back(k);
  }
  const Multisine ms = Multisine::Random(lines, P * T, 4);
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd u = ms.Sample(T, 10 * P);
  const Eigen::VectorXd y = plant.Filter(u) + WhiteNoise(u.size(), 0.1, 8);
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  auto estimate = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  const ExperimentEstimate& r = estimate->experiments[0];
  const double omega0 = 2.0 * M_PI / (P * T);
  for (size_t i = 0; i < r.frequencies_rad_s.size(); ++i) {
    const int k = static_cast<int>(std::lround(r.frequencies_rad_s[i] / omega0));
    const bool excited = std::find(lines.begin(), lines.end(), k) != lines.end();
    EXPECT_EQ(r.excited[i], excited) << "line " << k;
    if (!excited) {
      EXPECT_FALSE(r.usable[i]) << "line " << k;
    }
  }
  EXPECT_EQ(estimate->data.num_frequencies(), static_cast<int>(lines.size()));
  for (double w : estimate->data.frequencies_rad_s) {
    const int k = static_cast<int>(std::lround(w / omega0));
    EXPECT_TRUE(k < 10 || k > 19) << "line " << k;
  }
}

TEST(PeriodicEstimate, ExperimentsAtTwoAmplitudesStaySeparateGroups) {
  // A cubic after the linear part: the best linear approximation grows with the amplitude.
  const double T = 0.01;
  const int P = 300;
  const DifferenceEquation plant = testing::Resonance();
  TimeSeries log;
  log.sample_time_s = T;
  log.inputs = {"u"};
  log.outputs = {"y"};
  for (double amplitude : {0.05, 0.2}) {
    Multisine ms = Multisine::Random(OddLines(1, 59), P * T, 6);
    ms.amplitude = amplitude;
    TimeSeriesExperiment e;
    e.id = "a" + std::to_string(amplitude);
    e.amplitude = amplitude;
    e.u = ms.Sample(T, 8 * P);
    const Eigen::VectorXd x = plant.Filter(e.u);
    e.y = x + 0.5 * x.array().cube().matrix();
    log.experiments.push_back(std::move(e));
  }
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  options.min_snr = 0.0;  // noise-free: keep every excited line
  auto estimate = EstimateFrequencyResponse(log, options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  ASSERT_EQ(estimate->data.experiments.size(), 2u);
  EXPECT_EQ(estimate->data.experiments[0].amplitude, 0.05);
  EXPECT_EQ(estimate->data.experiments[1].amplitude, 0.2);
  // Near the resonance (largest |x|) the larger amplitude's gain is visibly larger.
  double small_gain = 0, large_gain = 0, nominal = 0;
  for (size_t f = 0; f < estimate->data.frequencies_rad_s.size(); ++f) {
    small_gain += std::abs(estimate->data.experiments[0].response[f](0, 0));
    large_gain += std::abs(estimate->data.experiments[1].response[f](0, 0));
    nominal += std::abs(plant.Response(estimate->data.frequencies_rad_s[f], T));
  }
  EXPECT_GT(large_gain, 1.02 * small_gain);
  EXPECT_LT(std::abs(small_gain / nominal - 1.0), std::abs(large_gain / nominal - 1.0));
}

// Odd multisine from the excitation designer through a filter and a static nonlinearity.
EstimatedResponse DistortionRun(double quadratic, double cubic) {
  ExcitationOptions excitation;
  excitation.sample_time_s = 0.01;
  excitation.samples_per_period = 1024;
  excitation.periods = 10;
  excitation.min_frequency_rad_s = 0.5;
  excitation.max_frequency_rad_s = 60.0;
  excitation.amplitude = 1.0;
  auto signal = GenerateExcitation(excitation);
  EXPECT_TRUE(signal.ok()) << signal.status().ToString();
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd x = plant.Filter(signal->u);
  const Eigen::VectorXd y = x + quadratic * x.array().square().matrix() +
                            cubic * x.array().cube().matrix() + WhiteNoise(x.size(), 0.01, 17);
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  auto estimate = EstimateFrequencyResponse(Siso(0.01, signal->u, y), options, RunControl{});
  EXPECT_TRUE(estimate.ok()) << estimate.status().ToString();
  EXPECT_EQ(estimate->experiments[0].period_samples, 1024);
  EXPECT_TRUE(estimate->experiments[0].odd_multisine);
  return std::move(estimate).value();
}

TEST(PeriodicEstimate, OddMultisineSeparatesOddAndEvenDistortionFromNoise) {
  const EstimatedResponse linear = DistortionRun(0.0, 0.0);
  const EstimatedResponse even = DistortionRun(0.2, 0.0);
  const EstimatedResponse odd = DistortionRun(0.0, 0.2);
  ASSERT_EQ(linear.experiments[0].distortion.size(), 4u);
  for (size_t b = 0; b < 4; ++b) {
    const DistortionBand& l = linear.experiments[0].distortion[b];
    const DistortionBand& e = even.experiments[0].distortion[b];
    const DistortionBand& o = odd.experiments[0].distortion[b];
    ASSERT_GT(l.odd_detection_lines, 0) << "band " << b;
    ASSERT_GT(l.even_lines, 0) << "band " << b;
    // Linear: both detection sets at the noise level.
    EXPECT_LT(l.odd_level[0], 3.0 * l.noise_level[0]) << "band " << b;
    EXPECT_LT(l.even_level[0], 3.0 * l.noise_level[0]) << "band " << b;
    // A square shows at even lines only, a cube at odd detection lines only.
    EXPECT_GT(e.even_level[0], 10.0 * e.noise_level[0]) << "band " << b;
    EXPECT_LT(e.odd_level[0], 3.0 * e.noise_level[0]) << "band " << b;
    EXPECT_GT(o.odd_level[0], 10.0 * o.noise_level[0]) << "band " << b;
    EXPECT_LT(o.even_level[0], 3.0 * o.noise_level[0]) << "band " << b;
  }
}

TEST(PeriodicEstimate, ARepeatedChirpLoggedWithInputNoiseIsRecognisedAsPeriodic) {
  ExcitationOptions excitation;
  excitation.signal = ExcitationSignal::kChirp;
  excitation.sample_time_s = 0.002;
  excitation.samples_per_period = 2000;
  excitation.periods = 4;
  excitation.min_frequency_rad_s = 2.0;
  excitation.max_frequency_rad_s = 300.0;
  auto signal = GenerateExcitation(excitation);
  ASSERT_TRUE(signal.ok()) << signal.status().ToString();
  const DifferenceEquation plant = testing::Resonance(0.9, 0.3);
  // The logged input carries sensor noise 30 dB below the chirp.
  const Eigen::VectorXd measured_u = signal->u + WhiteNoise(signal->u.size(), 0.022, 3);
  const Eigen::VectorXd y = plant.Filter(signal->u) + WhiteNoise(signal->u.size(), 0.01, 4);
  EstimationOptions options;
  options.periodic.discard_periods = 1;
  auto estimate = EstimateFrequencyResponse(Siso(0.002, measured_u, y), options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  const ExperimentEstimate& r = estimate->experiments[0];
  EXPECT_EQ(r.method, EstimationMethod::kPeriodic);
  EXPECT_EQ(r.period_samples, 2000);
  EXPECT_LT(r.period_mismatch, 0.01);
  EXPECT_FALSE(r.odd_multisine);
  // The band the chirp swept and the skirt of its spectrum (the sweep's ends), not the rest of
  // the band up to Nyquist (1571 rad/s), where only noise is.
  EXPECT_LT(r.usable_min_rad_s, 3.0);
  EXPECT_GT(r.usable_max_rad_s, 250.0);
  EXPECT_LT(r.usable_max_rad_s, 600.0);
}

TEST(PeriodicEstimate, ACancelledRunStopsWithCancelled) {
  const Multisine ms = Multisine::Random(OddLines(1, 21), 1.0, 1);
  const Eigen::VectorXd u = ms.Sample(0.01, 400);
  std::atomic<bool> cancel{true};
  RunControl control;
  control.cancel_flag = &cancel;
  auto estimate = EstimateFrequencyResponse(Siso(0.01, u, u), EstimationOptions{}, control);
  ASSERT_FALSE(estimate.ok());
  EXPECT_EQ(estimate.status().code(), StatusCode::kCancelled);
}

// ---------------------------------------------------------------- Welch (H1)

TEST(WelchEstimate, EveryOtherBinGivesNearlyIndependentEstimatesWhereNeighboursCorrelate) {
  // White noise in, white noise out (no plant): the H1 errors at bins 1, 3, 5, ... against those
  // of all bins, over 200 runs. The Hann window correlates neighbouring DFT bins by -2/3 and
  // bins two apart by 1/6, so the errors of H1 (noise DFT over input DFT) by about 4/9 and 1/36.
  const int runs = 200, n = 2048;
  EstimationOptions all, every_other;
  all.welch.segment_samples = every_other.welch.segment_samples = 256;
  every_other.welch.bin_stride = 2;
  all.min_coherence = every_other.min_coherence = 0.0;
  double adjacent = 0.0, apart = 0.0, norm = 0.0;
  for (int k = 0; k < runs; ++k) {
    const Eigen::VectorXd u = WhiteNoise(n, 1.0, 500 + k);
    const TimeSeries log = Siso(0.01, u, WhiteNoise(n, 1.0, 900 + k));
    auto dense = EstimateFrequencyResponse(log, all, RunControl{});
    auto sparse = EstimateFrequencyResponse(log, every_other, RunControl{});
    ASSERT_TRUE(dense.ok() && sparse.ok());
    const auto& d = dense->data;
    const auto& s = sparse->data;
    ASSERT_EQ(s.num_frequencies(), (d.num_frequencies() + 1) / 2);
    for (int f = 0; f + 2 < d.num_frequencies(); f += 2) {
      ASSERT_DOUBLE_EQ(s.frequencies_rad_s[f / 2], d.frequencies_rad_s[f]);
      const cd a = d.experiments[0].response[f](0, 0), b = d.experiments[0].response[f + 1](0, 0),
               c = d.experiments[0].response[f + 2](0, 0);
      adjacent += (a * std::conj(b)).real();
      apart += (a * std::conj(c)).real();
      norm += std::norm(a);
    }
  }
  std::cout << "error correlation: adjacent bins " << adjacent / norm << ", two apart " << apart / norm << "\n";
  EXPECT_NEAR(adjacent / norm, 4.0 / 9.0, 0.08);  // strongly correlated
  EXPECT_LT(std::abs(apart / norm), 0.08);        // nearly independent
}

TEST(WelchEstimate, WhiteNoiseInputGivesErrorsOfTheStatedStandardDeviation) {
  const double T = 0.001;
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd u = WhiteNoise(65536, 1.0, 21);
  const Eigen::VectorXd y = plant.Filter(u) + WhiteNoise(u.size(), 0.2, 22);
  // At 75 % overlap the segments are far from independent (about half as many effective ones):
  // a variance that counted them as independent would be too small by a factor of about 2.
  for (const auto& [overlap, segments] : {std::pair{0.5, 255}, std::pair{0.75, 509}}) {
    SCOPED_TRACE("overlap " + std::to_string(overlap));
    EstimationOptions options;
    options.welch.segment_samples = 512;
    options.welch.overlap = overlap;
    auto estimate = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
    ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
    const ExperimentEstimate& r = estimate->experiments[0];
    EXPECT_EQ(r.method, EstimationMethod::kWelch);  // noise does not repeat
    EXPECT_EQ(r.segments, segments);
    // The zero at Nyquist leaves the top of the band to the noise (coherence below 0.5).
    EXPECT_GT(estimate->data.num_frequencies(), 150);
    const Calibration c =
        Standardise(estimate->data, 0, [&](double w, int, int) { return plant.Response(w, T); });
    EXPECT_GT(c.mean_square, 0.75);
    EXPECT_LT(c.mean_square, 1.35);
    EXPECT_GT(c.within_95, 0.90);
    EXPECT_LT(c.within_95, 0.99);
  }
}

TEST(WelchEstimate, ASingleChirpGivesErrorsOfTheStatedStandardDeviationInItsBand) {
  // One sweep (not repeated): no period to find, so Welch's method.
  ExcitationOptions excitation;
  excitation.signal = ExcitationSignal::kChirp;
  excitation.sample_time_s = 0.001;
  excitation.samples_per_period = 65536;
  excitation.periods = 1;
  excitation.min_frequency_rad_s = 20.0;
  excitation.max_frequency_rad_s = 2000.0;
  auto chirp = GenerateExcitation(excitation);
  ASSERT_TRUE(chirp.ok()) << chirp.status().ToString();
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd y = plant.Filter(chirp->u) + WhiteNoise(chirp->u.size(), 0.05, 51);
  EstimationOptions options;
  options.welch.segment_samples = 512;
  auto estimate = EstimateFrequencyResponse(Siso(0.001, chirp->u, y), options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  EXPECT_EQ(estimate->experiments[0].method, EstimationMethod::kWelch);
  EXPECT_GT(estimate->experiments[0].usable_min_rad_s, 10.0);
  EXPECT_LT(estimate->experiments[0].usable_max_rad_s, 2500.0);
  EXPECT_GT(estimate->data.num_frequencies(), 100);
  const Calibration c = Standardise(estimate->data, 0, [&](double w, int, int) {
    return plant.Response(w, 0.001);
  });
  EXPECT_GT(c.mean_square, 0.6);
  EXPECT_LT(c.mean_square, 1.6);
  EXPECT_GT(c.within_95, 0.88);
}

TEST(WelchEstimate, CoherenceMarksBinsWithoutExcitationUnusable) {
  // The input: 300 sinusoids at random frequencies below 0.3 of Nyquist; above, only noise
  // reaches the output. The excitation floor is set aside so that coherence alone decides.
  const double T = 0.001, nyquist = M_PI / T;
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> frequency(0.01 * nyquist, 0.3 * nyquist);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  std::vector<std::pair<double, double>> sines;
  for (int i = 0; i < 300; ++i) sines.emplace_back(frequency(rng), phase(rng));
  Eigen::VectorXd u(32768);
  for (Eigen::Index n = 0; n < u.size(); ++n) {
    u[n] = 0.0;
    for (const auto& [w, p] : sines) u[n] += std::cos(w * n * T + p);
  }
  const DifferenceEquation plant = testing::Resonance(0.85, 0.3);
  const Eigen::VectorXd y = plant.Filter(u) + WhiteNoise(u.size(), 0.2, 32);
  EstimationOptions options;
  options.welch.segment_samples = 512;
  options.excitation_floor = 1e-15;
  auto estimate = EstimateFrequencyResponse(Siso(T, u, y), options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  const ExperimentEstimate& r = estimate->experiments[0];
  int in_band = 0, usable_in_band = 0;
  for (size_t i = 0; i < r.frequencies_rad_s.size(); ++i) {
    const double w = r.frequencies_rad_s[i];
    if (w > 0.45 * nyquist) {
      EXPECT_TRUE(r.excited[i]);
      EXPECT_LT(r.coherence[i], options.min_coherence) << w << " rad/s";
      EXPECT_FALSE(r.usable[i]) << w << " rad/s";
    } else if (w > 0.05 * nyquist && w < 0.25 * nyquist) {
      ++in_band;
      if (r.usable[i]) ++usable_in_band;
    }
  }
  EXPECT_GT(usable_in_band, 0.9 * in_band);
  EXPECT_LT(estimate->data.frequencies_rad_s.back(), 0.45 * nyquist);
}

TEST(WelchEstimate, TwoUncorrelatedInputsGiveEveryChannelWithinItsStandardDeviation) {
  const double T = 0.001;
  const DifferenceEquation g[2][2] = {{testing::Resonance(0.85, 0.4), {{0.5}, {1.0, -0.5}}},
                                      {{{0.2, 0.1}, {1.0, -0.3}}, testing::Resonance(0.7, 1.2)}};
  TimeSeries log;
  log.sample_time_s = T;
  log.inputs = {"u1", "u2"};
  log.outputs = {"y1", "y2"};
  TimeSeriesExperiment e;
  e.u.resize(65536, 2);
  e.u.col(0) = WhiteNoise(65536, 1.0, 41);
  e.u.col(1) = WhiteNoise(65536, 1.0, 42);
  e.y.resize(65536, 2);
  for (int o = 0; o < 2; ++o) {
    e.y.col(o) = g[o][0].Filter(e.u.col(0)) + g[o][1].Filter(e.u.col(1)) +
                 WhiteNoise(65536, 0.3, 43 + o);
  }
  log.experiments.push_back(std::move(e));
  EstimationOptions options;
  options.welch.segment_samples = 512;
  auto estimate = EstimateFrequencyResponse(log, options, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  EXPECT_GT(estimate->data.num_frequencies(), 150);
  const Calibration c = Standardise(estimate->data, 0, [&](double w, int o, int i) {
    return g[o][i].Response(w, T);
  });
  EXPECT_GT(c.mean_square, 0.75);
  EXPECT_LT(c.mean_square, 1.35);
  EXPECT_GT(c.within_95, 0.90);
  EXPECT_LT(c.within_95, 0.99);
}

// ---------------------------------------------------------------- bad input

void ExpectInvalid(const StatusOr<EstimatedResponse>& estimate, const std::string& path,
                   const std::string& fragment) {
  ASSERT_FALSE(estimate.ok());
  EXPECT_EQ(estimate.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(estimate.status().field_path(), path);
  EXPECT_NE(estimate.status().message().find(fragment), std::string::npos)
      << estimate.status().message();
}

TEST(EstimateErrors, CoherentInputsAreRefusedNamingTheExperimentsInput) {
  TimeSeries log;
  log.sample_time_s = 0.01;
  log.inputs = {"u1", "u2"};
  log.outputs = {"y"};
  TimeSeriesExperiment e;
  const Eigen::VectorXd noise = WhiteNoise(4096, 1.0, 1);
  e.u.resize(4096, 2);
  e.u.col(0) = noise;
  e.u.col(1) = -2.0 * noise;
  e.y = noise + WhiteNoise(4096, 0.1, 2);
  log.experiments.push_back(std::move(e));
  ExpectInvalid(EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{}),
                "experiments[0].u", "coherent");
}

TEST(EstimateErrors, OutputWithOtherSampleCountNamesTheOutput) {
  TimeSeries log = Siso(0.01, WhiteNoise(100, 1.0, 1), WhiteNoise(99, 1.0, 2));
  ExpectInvalid(EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{}),
                "experiments[0].y", "99 samples, u has 100");
}

TEST(EstimateErrors, NanNamesTheSampleAndChannelUnderTheSeriesPath) {
  TimeSeries log = Siso(0.01, WhiteNoise(100, 1.0, 1), WhiteNoise(100, 1.0, 2));
  log.source = "$.measured";
  log.experiments[0].u(37, 0) = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{}),
                "$.measured.experiments[0].u[37][0]", "finite");
}

TEST(EstimateErrors, FewerThanTwoStatedPeriodsIsAnError) {
  const Multisine ms = Multisine::Random(OddLines(1, 21), 1.0, 1);
  const Eigen::VectorXd u = ms.Sample(0.01, 150);
  EstimationOptions options;
  options.periodic.period_samples = 100;
  ExpectInvalid(EstimateFrequencyResponse(Siso(0.01, u, u), options, RunControl{}),
                "experiments[0].u", "fewer than two periods");
}

TEST(EstimateErrors, OnePeriodLeftAfterTheDiscardedOnesIsAnError) {
  const Multisine ms = Multisine::Random(OddLines(1, 21), 1.0, 1);
  const Eigen::VectorXd u = ms.Sample(0.01, 300);
  EstimationOptions options;
  options.periodic.discard_periods = 2;
  ExpectInvalid(EstimateFrequencyResponse(Siso(0.01, u, u), options, RunControl{}),
                "experiments[0].u", "fewer than two periods");
}

TEST(EstimateErrors, PeriodicMethodOnANonPeriodicInputSaysSo) {
  const Eigen::VectorXd u = WhiteNoise(1000, 1.0, 5);
  EstimationOptions options;
  options.method = EstimationMethod::kPeriodic;
  ExpectInvalid(EstimateFrequencyResponse(Siso(0.01, u, u), options, RunControl{}),
                "experiments[0].u", "not periodic");
}

TEST(EstimateErrors, AnInputWithoutExcitationIsAnError) {
  const TimeSeries log = Siso(0.01, Eigen::VectorXd::Constant(1000, 2.0), WhiteNoise(1000, 1.0, 5));
  ExpectInvalid(EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{}),
                "experiments[0].u", "no excitation");
}

TEST(EstimateErrors, InvalidOptionsNameTheirField) {
  const TimeSeries log = Siso(0.01, WhiteNoise(1000, 1.0, 1), WhiteNoise(1000, 1.0, 2));
  EstimationOptions options;
  options.welch.overlap = 0.95;
  EXPECT_EQ(EstimateFrequencyResponse(log, options, RunControl{}).status().field_path(), "welch.overlap");
  options = EstimationOptions{};
  options.min_coherence = 1.0;
  EXPECT_EQ(EstimateFrequencyResponse(log, options, RunControl{}).status().field_path(), "min_coherence");
  options = EstimationOptions{};
  options.max_frequency_rad_s = 0.0;
  EXPECT_EQ(EstimateFrequencyResponse(log, options, RunControl{}).status().field_path(), "max_frequency_rad_s");
  TimeSeries bad = log;
  bad.sample_time_s = 0.0;
  EXPECT_EQ(EstimateFrequencyResponse(bad, EstimationOptions{}, RunControl{}).status().field_path(), "sample_time_s");
  bad = log;
  bad.outputs = {"u"};
  EXPECT_EQ(EstimateFrequencyResponse(bad, EstimationOptions{}, RunControl{}).status().field_path(), "outputs[0]");
}

}  // namespace
}  // namespace rdesign::identification
