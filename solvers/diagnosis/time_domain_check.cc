#include "rdesign/diagnosis/time_domain_check.h"

#include <cmath>
#include <limits>

#include "rdesign/identification/estimation.h"
#include "rdesign/identification/simulation.h"

namespace rdesign::diagnosis {
namespace {

Eigen::MatrixXd WithoutMean(Eigen::MatrixXd x) {
  x.rowwise() -= x.colwise().mean();
  return x;
}

StatusOr<Eigen::MatrixXd> Simulate(const ModelResponse& model, const TimeDomainExperiment& e,
                                   const Eigen::MatrixXd& u, double sample_time_s,
                                   const std::string& path) {
  const double amplitude = e.amplitude;
  auto y = identification::SimulateLinear(
      [&model, amplitude](double omega) { return model(omega, amplitude); }, u, sample_time_s,
      e.periodic ? identification::LinearSimulation::kPeriodicSteadyState
                 : identification::LinearSimulation::kFromRest);
  if (!y.ok()) return InvalidArgument(path, "cannot be simulated: " + y.status().message());
  return e.periodic ? WithoutMean(*y) : *y;
}

}  // namespace

StatusOr<TimeDomainCheck> CheckInTimeDomain(const DiagnosisResult& result,
                                            const identification::TimeSeries& validation) {
  if (!result.nominal_at) return InvalidArgument("", "the diagnosis has no model to simulate");
  TimeDomainCheck check;
  check.sample_time_s = validation.sample_time_s;
  for (size_t k = 0; k < validation.experiments.size(); ++k) {
    const auto& logged = validation.experiments[k];
    const std::string path = identification::ExperimentPath(validation, k);
    TimeDomainExperiment e;
    e.id = logged.id;
    e.amplitude = logged.amplitude.value_or(std::numeric_limits<double>::quiet_NaN());
    e.period_samples = identification::DetectInputPeriod(logged.u);
    e.periodic = e.period_samples > 0 && logged.u.rows() % e.period_samples == 0;
    e.measured = e.periodic ? WithoutMean(logged.y) : logged.y;
    RDESIGN_ASSIGN_OR_RETURN(e.nominal, Simulate(result.nominal_at, e, logged.u,
                                                 validation.sample_time_s, path));
    e.nrmse_nominal_pct = identification::NrmsePerColumn(e.measured, e.nominal);
    if (result.augmented_at) {
      RDESIGN_ASSIGN_OR_RETURN(e.augmented, Simulate(result.augmented_at, e, logged.u,
                                                     validation.sample_time_s, path));
      e.nrmse_augmented_pct = identification::NrmsePerColumn(e.measured, e.augmented);
    }
    check.experiments.push_back(std::move(e));
  }
  return check;
}

}  // namespace rdesign::diagnosis
