// Estimate time for the benchmark log (12,000 samples, one input and one output; and
// two outputs): periodic (an odd multisine, period detected) and Welch (noise), and how the cost
// grows with the log's length. The rest of the "log to diagnosis <= 1 s" is the
// diagnosis of the estimate (tests/diagnosis/diagnosis_benchmark.cc).
#include <benchmark/benchmark.h>

#include "identification/test_systems.h"
#include "rdesign/identification/estimation.h"

namespace {

using namespace rdesign;
using namespace rdesign::identification;

TimeSeries Log(int samples, int outputs, bool periodic) {
  const testing::DifferenceEquation plant = testing::Resonance();
  TimeSeries log;
  log.sample_time_s = 0.001;
  log.inputs = {"u"};
  for (int o = 0; o < outputs; ++o) log.outputs.push_back("y" + std::to_string(o + 1));
  TimeSeriesExperiment e;
  e.id = "run";
  const int period = 1000;
  e.u = periodic ? testing::Multisine::Random(testing::OddLines(1, 299), period * 0.001, 1).Sample(0.001, samples)
                 : testing::WhiteNoise(samples, 1.0, 1);
  e.y.resize(samples, outputs);
  for (int o = 0; o < outputs; ++o) {
    e.y.col(o) = plant.Filter(e.u.col(0)) + testing::WhiteNoise(samples, 0.05, 2 + o);
  }
  log.experiments.push_back(std::move(e));
  return log;
}

void BM_Estimate(benchmark::State& state, bool periodic) {
  const TimeSeries log = Log(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), periodic);
  for (auto _ : state) {
    auto estimate = EstimateFrequencyResponse(log, EstimationOptions{}, RunControl{});
    if (!estimate.ok()) state.SkipWithError(estimate.status().ToString().c_str());
    benchmark::DoNotOptimize(estimate);
  }
}

void BM_EstimatePeriodic(benchmark::State& state) { BM_Estimate(state, true); }
void BM_EstimateWelch(benchmark::State& state) { BM_Estimate(state, false); }

BENCHMARK(BM_EstimatePeriodic)
    ->Args({12000, 1})->Args({12000, 2})->Args({48000, 1})->Args({192000, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimateWelch)
    ->Args({12000, 1})->Args({12000, 2})->Args({48000, 1})->Args({192000, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
