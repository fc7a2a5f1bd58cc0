// Diagnosis time against the number of frequencies, experiments and candidate effects.
#include <benchmark/benchmark.h>

#include "rdesign/diagnosis/diagnosis.h"
#include "rdesign/rig/rig.h"

namespace {

using namespace rdesign;

void BM_Diagnose(benchmark::State& state) {
  const int frequencies = static_cast<int>(state.range(0));
  const int repeats = static_cast<int>(state.range(1));
  const int effects = static_cast<int>(state.range(2));
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{20.0}),
                                 Polynomial(std::vector<double>{0.05, 1.0, 0.0}));
  const diagnosis::NominalModel nominal =
      diagnosis::MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.03);
  auto ss = rig::Realize(tm);
  rig::RigPlant plant{{"u"}, {"y"}, [tm](double w) { return tm.AtFrequency(w); }, *ss};
  rig::RigOptions options;
  options.frequencies_rad_s = MakeFrequencyGrid(1.0, 300.0, frequencies, GridSpacing::kLog);
  options.amplitudes = {1.0, 3.0};
  options.repeats = repeats;
  auto data = rig::RunExperiments(plant, rig::HiddenEffect{"delay", {{"delay_s", 0.003}}}, options);
  diagnosis::DiagnosisOptions diag;
  const std::vector<diagnosis::Effect> order = {
      diagnosis::Effect::kDelay,           diagnosis::Effect::kActuatorLag,
      diagnosis::Effect::kGainError,       diagnosis::Effect::kResonance,
      diagnosis::Effect::kCoulombFriction, diagnosis::Effect::kBacklash,
      diagnosis::Effect::kCrossCoupling};
  diag.effects.assign(order.begin(), order.begin() + effects);
  for (auto _ : state) {
    auto result = diagnosis::Diagnose(nominal, *data, diag, RunControl{});
    benchmark::DoNotOptimize(result.verdict.confidence);
  }
  state.counters["experiments"] = 2.0 * repeats;
}

BENCHMARK(BM_Diagnose)
    ->ArgNames({"frequencies", "repeats_per_amplitude", "effects"})
    ->Args({16, 3, 3})
    ->Args({32, 3, 3})
    ->Args({64, 3, 3})
    ->Args({128, 3, 3})
    ->Args({32, 1, 3})
    ->Args({32, 6, 3})
    ->Args({32, 12, 3})
    ->Args({32, 3, 1})
    ->Args({32, 3, 5})
    ->Args({32, 3, 7})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
