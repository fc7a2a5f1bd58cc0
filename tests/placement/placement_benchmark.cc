// Benchmarks of the placement engine for r = 1..10 modes: Theorem 1 (explicit and generic),
// the Ipopt design, the Monte Carlo verification, and the pole accuracy as r grows (reported
// as counters: the worst relative error of the state matrix's eigenvalues).
//
//   build/bench/placement_benchmark --benchmark_repetitions=3
//       --benchmark_report_aggregates_only=true --benchmark_min_time=0.05   (one command line)
// BM_IpoptDesign's counters: sigma, iterations, solve_succeeded (1: Ipopt's Solve_Succeeded),
// pole_error, kappa_V (the closed loop's eigenvector condition number) and pole_floor (the
// largest relative move of the closed loop's eigenvalues when every coefficient is rounded one
// unit in the last place up or down, 16 random choices: the pole error double-precision
// coefficients cannot beat for these poles).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "lab_arm.h"
#include "rdesign/arm/flexible_arm.h"
#include "rdesign/placement/design.h"
#include "rdesign/placement/sliding_mode.h"
#include "rdesign/placement/verification.h"

namespace rdesign::placement {
namespace {

using testing::LabArm;

DesignProblem Problem(int r) {
  DesignProblem problem = *testing::LabArmProblem(r, 0.0999, 0.1001);
  problem.options.enforce_sigma_condition = false;
  return problem;
}

void BM_ExplicitCoefficients(benchmark::State& state) {
  const DesignProblem problem = Problem(static_cast<int>(state.range(0)));
  const PoleSet poles = Theorem3Start(problem)->poles;
  for (auto _ : state) benchmark::DoNotOptimize(ExplicitCoefficients(problem.nominal, poles));
  const auto c = ExplicitCoefficients(problem.nominal, poles);
  state.counters["pole_error"] =
      WorstRelativePoleError(poles.All(), Eigenvalues(SlidingStateMatrix(problem.nominal, *c)));
}
BENCHMARK(BM_ExplicitCoefficients)->DenseRange(1, 10);

void BM_GenericCoefficients(benchmark::State& state) {
  const DesignProblem problem = Problem(static_cast<int>(state.range(0)));
  const PoleSet poles = Theorem3Start(problem)->poles;
  for (auto _ : state) benchmark::DoNotOptimize(GenericCoefficients(problem.nominal, poles));
  const auto c = GenericCoefficients(problem.nominal, poles);
  state.counters["pole_error"] =
      WorstRelativePoleError(poles.All(), Eigenvalues(SlidingStateMatrix(problem.nominal, *c)));
  const auto e = ExplicitCoefficients(problem.nominal, poles);
  state.counters["vs_explicit"] =
      (c->AsVector() - e->AsVector()).cwiseAbs().cwiseQuotient(e->AsVector().cwiseAbs()).maxCoeff();
}
BENCHMARK(BM_GenericCoefficients)->DenseRange(1, 10);

// The largest relative eigenvalue move over `trials` random one-ulp roundings of `c`.
double PoleFloor(const arm::ModalData& modal, const SwitchingCoefficients& c, int trials) {
  const std::vector<Complex> exact = Eigenvalues(SlidingStateMatrix(modal, c));
  const Eigen::VectorXd v = c.AsVector();
  std::mt19937 generator(1);
  double worst = 0.0;
  for (int t = 0; t < trials; ++t) {
    Eigen::VectorXd rounded = v;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      const double direction = (generator() & 1u) ? HUGE_VAL : -HUGE_VAL;
      rounded[i] = std::nextafter(v[i], direction);
    }
    const auto moved =
        Eigenvalues(SlidingStateMatrix(modal, SwitchingCoefficients::FromVector(rounded)));
    worst = std::max(worst, WorstRelativePoleError(exact, moved));
  }
  return worst;
}

void BM_IpoptDesign(benchmark::State& state) {
  const DesignProblem problem = Problem(static_cast<int>(state.range(0)));
  DesignResult result;
  for (auto _ : state) {
    result = DesignPoles(problem, RunControl{});
    benchmark::DoNotOptimize(result);
  }
  if (!result.is_success()) {
    state.SkipWithError(result.status.ToString().c_str());
    return;
  }
  state.counters["sigma"] = result.sigma;
  state.counters["start_sigma"] = result.start.sigma;
  state.counters["iterations"] = result.iterations;
  state.counters["solve_succeeded"] = result.ipopt_status.rfind("Solve_Succeeded", 0) == 0;
  state.counters["kappa_V"] = SlidingEigenvectorCondition(problem.nominal, result.coefficients);
  state.counters["pole_error"] = WorstRelativePoleError(
      result.poles.All(), Eigenvalues(SlidingStateMatrix(problem.nominal, result.coefficients)));
  state.counters["pole_floor"] = PoleFloor(problem.nominal, result.coefficients, 16);
}
BENCHMARK(BM_IpoptDesign)->DenseRange(1, 10)->Unit(benchmark::kMillisecond);

void BM_MonteCarlo100(benchmark::State& state) {
  const int r = static_cast<int>(state.range(0));
  const DesignProblem problem = Problem(r);
  const PoleSet poles = Theorem3Start(problem)->poles;
  const auto c = ExplicitCoefficients(problem.nominal, poles);
  const arm::ArmUncertainty u = testing::LabPayloadRange(0.09, 0.11);
  MonteCarloOptions options;
  options.samples = 100;
  for (auto _ : state) {
    benchmark::DoNotOptimize(MonteCarloPhysical(LabArm(), u, r, *c, options, RunControl{}));
  }
}
BENCHMARK(BM_MonteCarlo100)->DenseRange(1, 10)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rdesign::placement

BENCHMARK_MAIN();
