#include "rdesign/weighting/design.h"

#include <chrono>
#include <cmath>

namespace rdesign::weighting {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

Status WeightingOptions::Validate() const {
  RDESIGN_RETURN_IF_ERROR(joint.Validate());
  RDESIGN_RETURN_IF_ERROR(wc.Validate());
  if (threads < 0) return InvalidArgument("threads", "must be >= 0 (0: the machine's cores)");
  for (size_t i = 0; i < baseline_kp_grid.size(); ++i) {
    if (!(baseline_kp_grid[i] > 0.0) || !std::isfinite(baseline_kp_grid[i])) {
      return InvalidArgument("baseline_kp_grid[" + std::to_string(i) + "]", "must be > 0");
    }
  }
  if (reference_grid_count < 0 || reference_grid_count == 1) {
    return InvalidArgument("reference_grid_count", "must be 0 (skip) or >= 2");
  }
  return Status::Ok();
}

Status WeightingRequest::Validate() const {
  RDESIGN_RETURN_IF_ERROR(plant.Validate());
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  if (!perturbation && !experiments) {
    return InvalidArgument("perturbation", "give \"perturbation\", \"experiments\" or both");
  }
  if (perturbation) RDESIGN_RETURN_IF_ERROR(perturbation->Validate());
  if (frequencies_rad_s.size() < 2) {
    return InvalidArgument("frequencies_rad_s", "at least 2 frequencies are needed");
  }
  if (experiments) {
    if (experiments->num_inputs() != 2 || experiments->num_outputs() != 2) {
      return InvalidArgument("experiments", "the DIDO plant has 2 inputs and 2 outputs");
    }
    if (experiments->frequencies_rad_s != frequencies_rad_s) {
      return InvalidArgument("experiments.frequencies_rad_s",
                             "must equal the request's frequencies_rad_s");
    }
  }
  return Status::Ok();
}

std::vector<double> RefineGrid(const std::vector<double>& grid, int factor) {
  std::vector<double> out;
  if (grid.empty()) return out;
  out.reserve((grid.size() - 1) * static_cast<size_t>(factor) + 1);
  for (size_t i = 0; i + 1 < grid.size(); ++i) {
    const double ratio = grid[i + 1] / grid[i];
    for (int k = 0; k < factor; ++k) out.push_back(grid[i] * std::pow(ratio, double(k) / factor));
  }
  out.push_back(grid.back());
  return out;
}

WcFit FitWcForBound(const stewart::DidoPlant& plant, const CoverFit& fit,
                    const std::vector<double>& frequencies, const WcFitOptions& options) {
  WcFit wc;
  if (!(fit.b_prime >= 0.0 && fit.c1 > 0.0 && fit.c2 > 0.0)) {
    wc.summary = "not fitted: the unified weight needs b' >= 0, c1 > 0, c2 > 0 (got b' = " +
                 std::to_string(fit.b_prime) + ", c1 = " + std::to_string(fit.c1) + ")";
    return wc;
  }
  if (fit.b_prime == 0.0) {
    // No delta' term: f(w) = 1 exactly, and so is W_c.
    wc.success = true;
    wc.summary = "b' = 0: f(w) = 1 and W_c = 1 exactly";
    wc.wc = TransferFunction(Polynomial::Constant(1.0), Polynomial::Constant(1.0));
    wc.gain = 1.0;
    wc.check_frequencies_rad_s = RefineGrid(frequencies, options.check_density);
    wc.f.assign(wc.check_frequencies_rad_s.size(), 1.0);
    wc.wc_magnitude = wc.f;
    return wc;
  }
  std::vector<double> fit_grid = RefineGrid(frequencies, options.fit_density);
  if (fit_grid.size() > static_cast<size_t>(options.max_fit_points)) {
    fit_grid = MakeFrequencyGrid(frequencies.front(), frequencies.back(), options.max_fit_points,
                                 GridSpacing::kLog);
  }
  const std::vector<double> check_grid = RefineGrid(frequencies, options.check_density);
  return FitWc(fit_grid, WcTargetOnGrid(plant, fit, fit_grid), check_grid,
               WcTargetOnGrid(plant, fit, check_grid), options);
}

std::vector<double> WcTargetOnGrid(const stewart::DidoPlant& plant, const CoverFit& fit,
                                   const std::vector<double>& frequencies) {
  std::vector<double> f(frequencies.size());
  for (size_t k = 0; k < frequencies.size(); ++k) {
    const double smin = SigmaMin2(stewart::SpeedResponse(plant, frequencies[k]));
    f[k] = WcTarget(frequencies[k], smin, fit.b_prime, fit.c1, fit.c2);
  }
  return f;
}

StatusOr<WeightingResult> DesignWeighting(const WeightingRequest& request,
                                          const RunControl& control) {
  RDESIGN_RETURN_IF_ERROR(request.Validate());
  const Clock::time_point start = Clock::now();
  WeightingResult result;
  const std::vector<double>& w = request.frequencies_rad_s;
  const WeightingOptions& options = request.options;
  result.num_models = request.perturbation ? request.perturbation->count : 0;
  result.num_experiments =
      request.experiments ? static_cast<int>(request.experiments->experiments.size()) : 0;

  Clock::time_point t0 = Clock::now();
  RDESIGN_ASSIGN_OR_RETURN(ErrorEnvelope envelope, ComputeErrorEnvelope(request, control));
  result.problem.frequencies_rad_s = w;
  result.problem.e = envelope.e;
  result.worst_source = envelope.worst_source;
  result.problem.sigma_g0.resize(w.size());
  for (size_t i = 0; i < w.size(); ++i) {
    result.problem.sigma_g0[i] = SigmaMax2(stewart::SpeedResponse(request.plant, w[i]));
  }
  RDESIGN_RETURN_IF_ERROR(result.problem.Validate());
  result.timing.errors_ms = MsSince(t0);

  t0 = Clock::now();
  const std::vector<double> baseline_grid = options.baseline_kp_grid.empty()
                                                ? LogKpGrid(w.front(), w.back(), 31)
                                                : options.baseline_kp_grid;
  result.baseline = FitPaperGrid(result.problem, baseline_grid);
  result.timing.baseline_ms = MsSince(t0);
  RDESIGN_RETURN_IF_ERROR(control.Check("the grid baseline"));

  t0 = Clock::now();
  result.ceres = FitJointCeres(result.problem, options.joint, control);
  result.timing.ceres_ms = MsSince(t0);
  RDESIGN_RETURN_IF_ERROR(control.Check("the joint Ceres fit"));
  if (!result.ceres.is_success()) {
    return InternalError("the joint fit failed: " + result.ceres.summary);
  }

  if (options.reference_grid_count > 0) {
    t0 = Clock::now();
    const double kp_min = options.joint.kp_min > 0.0 ? options.joint.kp_min : w.front() / 100.0;
    const double kp_max = options.joint.kp_max > 0.0 ? options.joint.kp_max : w.back() * 100.0;
    result.reference =
        FitConstrainedGrid(result.problem, LogKpGrid(kp_min, kp_max, options.reference_grid_count));
    result.timing.reference_ms = MsSince(t0);
    RDESIGN_RETURN_IF_ERROR(control.Check("the reference grid"));
  }

  t0 = Clock::now();
  result.g0 = stewart::SpeedTransferMatrix(request.plant);
  result.wc = FitWcForBound(request.plant, result.ceres, w, options.wc);
  const bool wc_possible = result.ceres.c1 > 0.0 && result.ceres.b_prime >= 0.0;
  if (wc_possible && !result.wc.is_success()) {
    return InternalError("the W_c fit failed: " + result.wc.summary);
  }
  if (result.wc.is_success()) {
    result.wtm = MakeWtm(result.wc.wc, result.ceres.c1, result.ceres.c2, result.g0);
  }
  result.baseline_wc = FitWcForBound(request.plant, result.baseline, w, options.wc);
  if (result.baseline_wc.is_success()) {
    result.baseline_wtm =
        MakeWtm(result.baseline_wc.wc, result.baseline.c1, result.baseline.c2, result.g0);
  }
  result.timing.wc_ms = MsSince(t0);
  result.timing.total_ms = MsSince(start);
  result.success = true;
  result.summary = "kp = " + std::to_string(result.ceres.kp) +
                   ", b' = " + std::to_string(result.ceres.b_prime) +
                   ", c1 = " + std::to_string(result.ceres.c1) +
                   ", min margin = " + std::to_string(result.ceres.min_margin);
  return result;
}

}  // namespace rdesign::weighting
