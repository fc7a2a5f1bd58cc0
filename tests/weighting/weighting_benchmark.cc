// The whole weighting design (e_i over the models, the (b', c1, kp) fit, W_c) for 100 / 1,000 /
// 10,000 perturbed models and 60 / 600 frequencies, with the project's Ceres fit against the
// grids: the dense constrained grid (2001 kp values, the feasible alternative) and the paper's
// eq. (10) grid (31 kp values, infeasible on the paper example). The fit stage alone is timed
// too, since it does not depend on the number of models.
//
//   build-weighting/bench/weighting_benchmark --benchmark_repetitions=3
//       --benchmark_report_aggregates_only=true   (one command line)
#include <benchmark/benchmark.h>

#include "rdesign/core/frequency.h"
#include "rdesign/weighting/design.h"

namespace rdesign::weighting {
namespace {

enum class Method { kCeres, kConstrainedGrid, kPaperGrid };

WeightingRequest Request(int models, int frequencies) {
  WeightingRequest r;
  r.plant = stewart::PaperExamplePlant();
  stewart::PerturbationSpec spec;
  for (int p : {3, 4, 5, 6, 7, 9}) spec.leg[p] = 0.05;  // Ke, Kc, Ks, Kf, KV, J
  spec.J12 = 0.05;
  spec.count = models;
  r.perturbation = spec;
  r.frequencies_rad_s = MakeFrequencyGrid(1.0, 1000.0, frequencies, GridSpacing::kLog);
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

CoverFit Fit(const CoverProblem& p, Method method) {
  const double w_min = p.frequencies_rad_s.front(), w_max = p.frequencies_rad_s.back();
  switch (method) {
    case Method::kCeres:
      return FitJointCeres(p, JointFitOptions());
    case Method::kConstrainedGrid:
      return FitConstrainedGrid(p, LogKpGrid(w_min / 100.0, w_max * 100.0, 2001));
    case Method::kPaperGrid:
      return FitPaperGrid(p, LogKpGrid(w_min, w_max, 31));
  }
  return CoverFit();
}

void WholeDesign(benchmark::State& state, Method method) {
  const WeightingRequest r =
      Request(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const WcFitOptions wc_options;
  double objective = 0.0, margin = 0.0;
  for (auto _ : state) {
    const CoverProblem p = Problem(r);
    const CoverFit fit = Fit(p, method);
    objective = fit.objective;
    margin = fit.min_margin;
    WcFit wc = FitWcForBound(r.plant, fit, r.frequencies_rad_s, wc_options);
    benchmark::DoNotOptimize(wc);
  }
  state.counters["objective"] = objective;
  state.counters["min_margin"] = margin;
}

void FitOnly(benchmark::State& state, Method method) {
  const CoverProblem p = Problem(Request(100, static_cast<int>(state.range(0))));
  for (auto _ : state) {
    CoverFit fit = Fit(p, method);
    benchmark::DoNotOptimize(fit);
  }
}

void BM_Design_Ceres(benchmark::State& s) { WholeDesign(s, Method::kCeres); }
void BM_Design_ConstrainedGrid2001(benchmark::State& s) {
  WholeDesign(s, Method::kConstrainedGrid);
}
void BM_Design_PaperGrid31(benchmark::State& s) { WholeDesign(s, Method::kPaperGrid); }
void BM_Fit_Ceres(benchmark::State& s) { FitOnly(s, Method::kCeres); }
void BM_Fit_ConstrainedGrid2001(benchmark::State& s) { FitOnly(s, Method::kConstrainedGrid); }
void BM_Fit_PaperGrid31(benchmark::State& s) { FitOnly(s, Method::kPaperGrid); }

void DesignArgs(benchmark::internal::Benchmark* b) {
  for (int models : {100, 1000, 10000}) {
    for (int frequencies : {60, 600}) b->Args({models, frequencies});
  }
  b->ArgNames({"models", "freqs"})->Unit(benchmark::kMillisecond)->MinTime(0.5);
}

BENCHMARK(BM_Design_Ceres)->Apply(DesignArgs);
BENCHMARK(BM_Design_ConstrainedGrid2001)->Apply(DesignArgs);
BENCHMARK(BM_Design_PaperGrid31)->Apply(DesignArgs);
BENCHMARK(BM_Fit_Ceres)->Arg(60)->Arg(600)->ArgName("freqs")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fit_ConstrainedGrid2001)
    ->Arg(60)
    ->Arg(600)
    ->ArgName("freqs")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fit_PaperGrid31)->Arg(60)->Arg(600)->ArgName("freqs")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rdesign::weighting

BENCHMARK_MAIN();
