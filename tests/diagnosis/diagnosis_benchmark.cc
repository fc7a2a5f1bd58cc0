// Diagnosis time: the two reference configurations (SISO, 100 frequencies, 2 x 3
// experiments; the 2x2 Stewart pair, 70 frequencies, 6 experiments; both with the whole
// library and the compound search) and how the cost grows with frequencies, experiments and
// library size. The data come from the rig simulator: a mode plus a delay, so the search takes
// two steps and tries a third.
#include <benchmark/benchmark.h>

#include <complex>

#include "rdesign/diagnosis/diagnosis.h"
#include "rdesign/diagnosis/plant_nominals.h"
#include "rdesign/rig/rig.h"
#include "rdesign/stewart/dido_plant.h"

namespace {

using namespace rdesign;
using cd = std::complex<double>;

cd Mode(double w, double wn, double zeta) {
  const cd s(0.0, w);
  return wn * wn / (s * s + 2.0 * zeta * wn * s + wn * wn);
}

FrequencyResponseData MotorData(int frequencies, int repeats, const TransferMatrix& tm) {
  rig::RigPlant plant{{"u"}, {"y"},
                      [tm](double w) -> Eigen::MatrixXcd { return tm.AtFrequency(w) * Mode(w, 40.0, 0.05); },
                      std::nullopt};
  rig::RigOptions options;
  options.frequencies_rad_s = MakeFrequencyGrid(1.0, 300.0, frequencies, GridSpacing::kLog);
  options.amplitudes = {1.0, 3.0};
  options.repeats = repeats;
  return *rig::RunExperiments(plant, rig::HiddenEffect{"delay", {{"delay_s", 0.003}}}, options);
}

std::vector<diagnosis::Effect> FirstEffects(int count) {
  const auto& all = diagnosis::AllEffects();
  return std::vector<diagnosis::Effect>(all.begin(), all.begin() + std::min<size_t>(count, all.size()));
}

void RunDiagnosis(benchmark::State& state, const diagnosis::NominalModel& nominal,
                  const FrequencyResponseData& data, const diagnosis::DiagnosisOptions& options) {
  int effects = 0;
  for (auto _ : state) {
    auto result = diagnosis::Diagnose(nominal, data, options, RunControl{});
    effects = static_cast<int>(result.verdict.effects.size());
    benchmark::DoNotOptimize(result.verdict.confidence);
  }
  state.counters["effects_found"] = effects;
  state.counters["experiments"] = static_cast<double>(data.experiments.size());
}

// SISO motor: frequencies x repeats per amplitude x library size (effects in enum order).
void BM_DiagnoseSiso(benchmark::State& state) {
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{20.0}),
                                 Polynomial(std::vector<double>{0.05, 1.0, 0.0}));
  const auto nominal = diagnosis::MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.03);
  const auto data = MotorData(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), tm);
  diagnosis::DiagnosisOptions options;
  options.effects = FirstEffects(static_cast<int>(state.range(2)));
  options.threads = static_cast<int>(state.range(3));
  RunDiagnosis(state, nominal, data, options);
}

// The paper's Stewart leg pair with a mode common to both legs and a delay on drive 1.
void BM_DiagnoseStewart(benchmark::State& state) {
  const stewart::DidoPlant plant = stewart::PaperExamplePlant();
  const auto nominal = diagnosis::MakeStewartNominal(plant, std::nullopt);
  rig::RigPlant truth{{"u1", "u2"}, {"theta1", "theta2"},
                      [plant](double w) -> Eigen::MatrixXcd {
                        Eigen::MatrixXcd m = stewart::AngleResponse(plant, w) * Mode(w, 60.0, 0.05);
                        m.col(0) *= std::exp(cd(0.0, -0.0008 * w));
                        return m;
                      },
                      std::nullopt};
  rig::RigOptions rig_options;
  rig_options.frequencies_rad_s =
      MakeFrequencyGrid(1.0, 1000.0, static_cast<int>(state.range(0)), GridSpacing::kLog);
  rig_options.amplitudes = {1.0, 3.0};
  rig_options.repeats = static_cast<int>(state.range(1));
  const auto data = *rig::RunExperiments(truth, rig::HiddenEffect{}, rig_options);
  diagnosis::DiagnosisOptions options;
  options.threads = static_cast<int>(state.range(2));
  RunDiagnosis(state, nominal, data, options);
}

BENCHMARK(BM_DiagnoseSiso)
    ->ArgNames({"frequencies", "repeats_per_amplitude", "effects", "threads"})
    ->Args({100, 3, 9, 2})  // the reference configuration
    ->Args({100, 3, 9, 1})
    ->Args({25, 3, 9, 2})
    ->Args({50, 3, 9, 2})
    ->Args({200, 3, 9, 2})
    ->Args({100, 2, 9, 2})
    ->Args({100, 6, 9, 2})
    ->Args({100, 3, 1, 2})
    ->Args({100, 3, 3, 2})
    ->Args({100, 3, 5, 2})
    ->Args({100, 3, 7, 2})
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_DiagnoseStewart)
    ->ArgNames({"frequencies", "repeats_per_amplitude", "threads"})
    ->Args({70, 3, 2})  // the reference configuration: 70 frequencies, 6 experiments
    ->Args({70, 3, 1})
    ->Args({35, 3, 2})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
