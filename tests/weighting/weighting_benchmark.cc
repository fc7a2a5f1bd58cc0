// Weighting benchmarks (README "Weighting functions"; docs/weighting.md "Speed"):
//  - BM_Design: the paper example's pipeline, e_i over the models + the joint Ceres fit + W_c
//    (order search and proof), for 100 / 1,000 / 10,000 models x 60 / 600 frequencies, with the
//    share of each stage as counters (errors_ms, fit_ms, wc_ms: means over the iterations);
//    threads 0 = every core, 1 = serial;
//  - BM_Errors: the e_i sweep alone, serial and on every core;
//  - BM_Wc: W_c for the two examples' bounds, the project's minimax fit against the
//    log-Chebyshev LP baseline (fitmagfrd / ucover / dkpy's method), both followed by the same
//    proof: order, certified whole-axis over-bound and the band's mean over-bound;
//  - BM_WcShape: both shape fits of each order 1..6 on a harder measured target, the relative
//    error |P_meas / P_nom - 1| of the Quanser flexible-link FRD (examples/data, a resonance and
//    a noise floor) against its rigid model 28.98 / (s^2 + 17.93 s + 48.3) (the target ucover
//    would cover), over-bound on the 100 measured frequencies.
//
//   build-w/bench/weighting_benchmark --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line; quote `uptime`)
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include "rdesign/core/frequency.h"
#include "rdesign/io/json_cursor.h"
#include "rdesign/weighting/design.h"
#include "rdesign/weighting/weighting_json.h"

namespace rdesign::weighting {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

WeightingRequest Request(int models, int frequencies, int threads) {
  WeightingRequest r;
  r.plant = stewart::PaperExamplePlant();
  stewart::PerturbationSpec spec;
  for (int p : {3, 4, 5, 6, 7, 9}) spec.leg[p] = 0.05;  // Ke, Kc, Ks, Kf, KV, J
  spec.J12 = 0.05;
  spec.count = models;
  r.perturbation = spec;
  r.frequencies_rad_s = MakeFrequencyGrid(1.0, 1000.0, frequencies, GridSpacing::kLog);
  r.options.threads = threads;
  return r;
}

CoverProblem Problem(const WeightingRequest& r) {
  CoverProblem p;
  p.frequencies_rad_s = r.frequencies_rad_s;
  p.e = ComputeErrorEnvelope(r).value().e;
  for (double w : r.frequencies_rad_s) {
    p.sigma_g0.push_back(SigmaMax2(stewart::SpeedResponse(r.plant, w)));
  }
  return p;
}

void BM_Design(benchmark::State& state) {
  const WeightingRequest r =
      Request(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
              static_cast<int>(state.range(2)));
  double errors_ms = 0.0, fit_ms = 0.0, wc_ms = 0.0, order = 0.0, overbound = 0.0;
  for (auto _ : state) {
    Clock::time_point t = Clock::now();
    const CoverProblem p = Problem(r);
    errors_ms += MsSince(t);
    t = Clock::now();
    const CoverFit fit = FitJointCeres(p, JointFitOptions());
    fit_ms += MsSince(t);
    t = Clock::now();
    const WcFit wc = FitWcForBound(r.plant, fit, r.frequencies_rad_s, WcFitOptions());
    wc_ms += MsSince(t);
    order = wc.weight.order();
    overbound = wc.overbound_max_db;
    benchmark::DoNotOptimize(wc);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["errors_ms"] = errors_ms / n;
  state.counters["fit_ms"] = fit_ms / n;
  state.counters["wc_ms"] = wc_ms / n;
  state.counters["wc_order"] = order;
  state.counters["wc_overbound_db"] = overbound;
}
BENCHMARK(BM_Design)
    ->ArgNames({"models", "freqs", "threads"})
    ->Args({100, 60, 0})
    ->Args({100, 600, 0})
    ->Args({1000, 60, 0})
    ->Args({1000, 600, 0})
    ->Args({10000, 60, 0})
    ->Args({10000, 600, 0})
    ->Args({10000, 600, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Errors(benchmark::State& state) {
  const WeightingRequest r =
      Request(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
              static_cast<int>(state.range(2)));
  for (auto _ : state) benchmark::DoNotOptimize(ComputeErrorEnvelope(r));
  state.counters["ns_per_pair"] = benchmark::Counter(
      static_cast<double>(state.range(0) * state.range(1)),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Errors)
    ->ArgNames({"models", "freqs", "threads"})
    ->Args({100, 60, 1})
    ->Args({10000, 600, 1})
    ->Args({10000, 600, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// An example request as the CLI reads it, and its design.
struct Example {
  WeightingRequest request;
  WeightingResult result;
};
const Example& LoadExample(bool experiments) {
  static const auto load = [](const char* name) {
    const auto json = io::ReadJsonFile(std::string(RDESIGN_SOURCE_DIR) + "/examples/" + name);
    Example example;
    example.request = ParseWeightingRequest(json.value()).value();
    example.result = DesignWeighting(example.request).value();
    return example;
  };
  static const Example paper = load("weighting_paper.request.json");
  static const Example measured = load("weighting_experiments.request.json");
  return experiments ? measured : paper;
}

void BM_Wc(benchmark::State& state) {
  const bool experiments = state.range(0) == 1;
  WcFitOptions options;
  options.method = state.range(1) == 0 ? WcMethod::kMinimax : WcMethod::kLogChebyshevLp;
  const Example& example = LoadExample(experiments);
  WcFit wc;
  for (auto _ : state) {
    wc = FitWcForBound(example.request.plant, example.result.ceres,
                       example.request.frequencies_rad_s, options);
    benchmark::DoNotOptimize(wc);
  }
  state.SetLabel(std::string(experiments ? "experiments " : "paper ") +
                 std::string(WcMethodName(options.method)));
  state.counters["order"] = wc.weight.order();
  state.counters["overbound_max_db"] = wc.overbound_max_db;
  state.counters["band_mean_db"] = wc.band_overbound_mean_db;
  state.counters["proven"] = wc.proof.ratio_lower >= 1.0 ? 1 : 0;
}
BENCHMARK(BM_Wc)
    ->ArgNames({"example", "lp"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// max over the repeats of |P_meas / P_nom - 1| at each measured frequency.
struct MeasuredTarget {
  std::vector<double> w, f;
};
const MeasuredTarget& Quanser() {
  static const MeasuredTarget target = [] {
    std::ifstream in(std::string(RDESIGN_SOURCE_DIR) +
                     "/examples/data/quanser_flexlink_frd_2025-04-11.csv");
    std::vector<std::vector<double>> rows;
    for (std::string line; std::getline(in, line);) {
      std::vector<double> row;
      std::stringstream cells(line);
      for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
      rows.push_back(row);
    }
    MeasuredTarget t;
    for (size_t k = 0; k < rows.at(0).size(); ++k) {
      const double w = rows[0][k];
      const std::complex<double> s(0.0, w);
      const std::complex<double> nominal = 28.98 / (s * s + 17.93 * s + 48.3);
      const double error = std::abs(std::polar(rows[1][k], rows[2][k]) / nominal - 1.0);
      if (t.w.empty() || w > t.w.back()) {
        t.w.push_back(w);
        t.f.push_back(error);
      } else {
        t.f.back() = std::max(t.f.back(), error);
      }
    }
    return t;
  }();
  return target;
}

void BM_WcShape(benchmark::State& state) {
  const MeasuredTarget& t = Quanser();
  const bool lp = state.range(0) == 1;
  const int order = static_cast<int>(state.range(1));
  RationalWeight w;
  bool ok = true;
  for (auto _ : state) {
    auto fit = lp ? FitLogChebyshevLp(t.w, t.f, 0, order)
                  : FitMinimaxShape(t.w, t.f, 0, 0.0, 0.0, order, 200);
    ok = fit.ok();
    if (ok) w = *fit;
    benchmark::DoNotOptimize(w);
  }
  state.SetLabel(lp ? "quanser log_chebyshev_lp" : "quanser minimax_sections");
  if (!ok) {
    state.counters["failed"] = 1;
    return;
  }
  double lo = 1e300, hi = 0.0, sum = 0.0;
  for (size_t k = 0; k < t.w.size(); ++k) {
    const double db = 20.0 * std::log10(w.Magnitude(t.w[k]) / t.f[k]);
    lo = std::min(lo, db);
    hi = std::max(hi, db);
    sum += db;
  }
  state.counters["overbound_max_db"] = hi - lo;
  state.counters["overbound_mean_db"] = sum / static_cast<double>(t.w.size()) - lo;
}
BENCHMARK(BM_WcShape)
    ->ArgNames({"lp", "order"})
    ->ArgsProduct({{0, 1}, {1, 2, 3, 4, 5, 6}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace rdesign::weighting

BENCHMARK_MAIN();
