// Diagnosis time: the two reference configurations (SISO, 100 frequencies, 2 x 3
// experiments; the 2x2 Stewart pair, 70 frequencies, 6 experiments; both with the whole
// library and the compound search) and how the cost grows with frequencies, experiments and
// library size. The data come from the rig simulator: a mode plus a delay, so the search takes
// two steps and tries a third.
//
// BM_DiagnoseLog: issue 12's log to a diagnosis, a 12,000-sample log (one input; one or two
// outputs) as CSV text through the whole request (parse, estimate, diagnose, encode). The rig
// is the test's RK4 integration of 28.98 / (s^2 + 17.93 s + 48.3) with an 8 ms input delay
// (tests/identification/test_systems.h), output noise 0.1 % of its rms; the input an odd
// multisine (6 periods of 2000 samples, lines to 250 rad/s: the periodic estimate) or white
// noise (Welch).
#include <benchmark/benchmark.h>

#include <complex>
#include <sstream>

#include "identification/test_systems.h"
#include "rdesign/diagnosis/diagnosis_json.h"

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

// The rig's log as CSV: t, u, y1 (, y2 = the same plant without the delay).
std::string RigCsv(int samples, int outputs, bool periodic) {
  namespace t = rdesign::identification::testing;
  constexpr double kT = 0.002, kDelay = 0.008;
  t::ContinuousSystem plant;
  plant.A = (Eigen::Matrix2d() << 0.0, 1.0, -48.3, -17.93).finished();
  plant.B = Eigen::Vector2d(0.0, 28.98);
  plant.C = Eigen::RowVector2d(1.0, 0.0);
  const t::Multisine ms = t::Multisine::Random(t::OddLines(1, 159), 2000 * kT, 1);
  const Eigen::VectorXd noise = t::WhiteNoise(samples + 1, 1.0, 7);
  // White noise held over each sample (a zero-order hold, as a DAC would).
  const auto input = [&](double time) {
    if (periodic) return ms(time);
    const auto k = static_cast<Eigen::Index>(std::floor(time / kT + 1e-9));
    return noise[std::min<Eigen::Index>(std::max<Eigen::Index>(k, 0), samples)];
  };
  const auto delayed = [&](double time) { return time < kDelay ? 0.0 : input(time - kDelay); };
  Eigen::MatrixXd y(samples, outputs);
  y.col(0) = plant.Simulate(delayed, kT, samples, 2);
  if (outputs > 1) y.col(1) = plant.Simulate(input, kT, samples, 2);
  for (int o = 0; o < outputs; ++o) {
    const double rms = std::sqrt(y.col(o).squaredNorm() / samples);
    y.col(o) += t::WhiteNoise(samples, 1e-3 * rms, 100 + o);
  }
  std::ostringstream csv;
  csv.precision(17);
  csv << "t,u" << (outputs > 1 ? ",y1,y2\n" : ",y1\n");
  for (int n = 0; n < samples; ++n) {
    csv << n * kT << "," << input(n * kT);
    for (int o = 0; o < outputs; ++o) csv << "," << y(n, o);
    csv << "\n";
  }
  return csv.str();
}

nlohmann::json LogRequest(int samples, int outputs, bool periodic, int bin_stride) {
  nlohmann::json entry = {{"num", {28.98}}, {"den", {1.0, 17.93, 48.3}}};
  nlohmann::json nominal = {{"type", "transfer_function"}, {"inputs", {"u"}}};
  if (outputs > 1) {
    nominal["matrix"] = {{entry}, {entry}};
    nominal["outputs"] = {"y1", "y2"};
  } else {
    nominal["num"] = entry["num"];
    nominal["den"] = entry["den"];
    nominal["outputs"] = {"y1"};
  }
  nlohmann::json measured = {{"format", "timeseries/1"}, {"text", RigCsv(samples, outputs, periodic)},
                             {"inputs", {"u"}}, {"outputs", nominal["outputs"]}, {"id", "run"}};
  // The periodic log's first two periods hold the transient.
  if (periodic) measured["start_s"] = 2 * 2000 * 0.002;
  nlohmann::json request = {{"nominal", nominal}, {"measured", measured}};
  if (bin_stride > 0) request["options"]["estimation"]["welch"]["bin_stride"] = bin_stride;
  return request;
}

void BM_DiagnoseLog(benchmark::State& state) {
  const nlohmann::json request = LogRequest(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
                                            state.range(2) == 1, static_cast<int>(state.range(3)));
  std::string verdict;
  int frequencies = 0;
  for (auto _ : state) {
    auto result = diagnosis::RunDiagnoseRequest(request, RunControl{});
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      break;
    }
    verdict = result->at("summary").get<std::string>();
    frequencies = static_cast<int>(result->at("plot_data").at("frequencies_rad_s").size());
    benchmark::DoNotOptimize(verdict);
  }
  state.counters["frequencies"] = frequencies;  // the estimate's, handed to the diagnosis
  state.SetLabel(verdict);
}

BENCHMARK(BM_DiagnoseLog)
    ->ArgNames({"samples", "outputs", "periodic", "bin_stride"})  // bin_stride 0: the default
    ->Args({12000, 1, 1, 0})  // the two channels: one input, one output
    ->Args({12000, 2, 1, 0})
    ->Args({12000, 1, 0, 0})
    ->Args({12000, 2, 0, 0})
    ->Args({12000, 1, 0, 2})  // every other Welch bin: half the frequencies
    ->Args({12000, 2, 0, 2})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
