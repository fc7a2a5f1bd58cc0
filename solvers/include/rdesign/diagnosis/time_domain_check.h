// The time-domain check of a diagnosis: the nominal and the augmented model (the verdict's
// combination) simulated on logged runs that the estimate did not use, and their fit (NRMSE %).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "rdesign/core/status.h"
#include "rdesign/diagnosis/diagnosis.h"
#include "rdesign/identification/timeseries.h"

namespace rdesign::diagnosis {

struct TimeDomainExperiment {
  std::string id;
  double amplitude = 0;  // NaN: not stated (the models are evaluated linearly)
  // Whole periods of a periodic input: the periodic steady state, means removed (a frequency
  // response says nothing about offsets); otherwise from rest at the first sample, as logged.
  bool periodic = false;
  int period_samples = 0;
  Eigen::MatrixXd measured;   // N x outputs (means removed when periodic)
  Eigen::MatrixXd nominal;    // the nominal's simulated output
  Eigen::MatrixXd augmented;  // the augmented model's; empty when no effect is claimed
  Eigen::VectorXd nrmse_nominal_pct;    // per output, identification::Nrmse
  Eigen::VectorXd nrmse_augmented_pct;  // per output; empty when no effect is claimed
};

struct TimeDomainCheck {
  double sample_time_s = 0;
  std::vector<TimeDomainExperiment> experiments;
};

// `validation` has the data's channels in the data's order (inputs: the references for
// closed-loop data). Errors: a model that cannot be simulated on an input (INVALID_ARGUMENT
// at the experiment's path, e.g. an integrator under a non-periodic input).
StatusOr<TimeDomainCheck> CheckInTimeDomain(const DiagnosisResult& result,
                                            const identification::TimeSeries& validation);

}  // namespace rdesign::diagnosis
