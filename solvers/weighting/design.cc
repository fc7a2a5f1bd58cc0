#include "rdesign/weighting/design.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

namespace rdesign::weighting {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// 4 significant digits: c1 is 1e-7 on the paper example, kp 1e4.
std::string Significant(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.4g", value);
  return text;
}

// The finding when kp lies outside the band: the c1 s^2 (or the c2 s) term of the bound is
// nearly inert there, which a reader of the paper (kp = 80 inside its band) does not expect.
// Compares with the best fit whose kp is inside the band.
std::string KpOutsideBandFinding(const CoverFit& fit, const CoverFit& in_band,
                                 const std::vector<double>& band) {
  const bool above = fit.kp > band.back();
  return "kp = " + Significant(fit.kp) + " rad/s lies " + (above ? "above" : "below") +
         " the band (" + Significant(band.front()) + " .. " + Significant(band.back()) +
         " rad/s): over the band |-w^2 + j kp w| is nearly " + (above ? "kp w" : "w^2") +
         ", so the " + (above ? "c1 s^2" : "c2 s") +
         " term of the bound is nearly inert. The best kp inside the band, " +
         Significant(in_band.kp) + " rad/s (b' = " + Significant(in_band.b_prime) +
         ", c1 = " + Significant(in_band.c1) + "), gives sum (d_i - e_i)^2 = " +
         Significant(in_band.objective) + ", " + Significant(in_band.objective / fit.objective) +
         " times the optimum " + Significant(fit.objective);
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

WcFit FitWcForBound(const stewart::DidoPlant& plant, const CoverFit& fit,
                    const std::vector<double>& band, const WcFitOptions& options,
                    const RunControl& control) {
  WcFit wc;
  wc.method = std::string(WcMethodName(options.method));
  if (!(fit.b_prime >= 0.0 && fit.c1 > 0.0 && fit.c2 > 0.0)) {
    wc.summary = "not fitted: the unified weight needs b' >= 0, c1 > 0, c2 > 0 (got b' = " +
                 Significant(fit.b_prime) + ", c1 = " + Significant(fit.c1) + ")";
    return wc;
  }
  if (fit.b_prime > 0.0) {
    return FitWc(WcTarget(fit.b_prime, fit.c1, fit.c2, stewart::InverseSpeedResponse(plant)), band,
                 options, control);
  }
  // No delta' term: f(w) = 1 exactly, and so is W_c.
  wc.success = true;
  wc.meets_tolerance = true;
  wc.summary = "b' = 0: f(w) = 1 and W_c = 1 exactly";
  wc.wc = wc.weight.ToTransferFunction();
  wc.proof.complete = true;
  wc.proof.ratio_lower = wc.proof.ratio_upper = wc.proof.ratio_min_seen = 1.0;
  wc.proof.high_limit_wc = wc.proof.high_limit_f = 1.0;
  wc.check_frequencies_rad_s = band;
  wc.f.assign(band.size(), 1.0);
  wc.wc_magnitude = wc.f;
  return wc;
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

  const bool outside = result.ceres.kp < w.front() || result.ceres.kp > w.back();
  if (outside && result.ceres.objective > 0.0) {
    t0 = Clock::now();
    JointFitOptions in_band = options.joint;
    in_band.kp_min = w.front();
    in_band.kp_max = w.back();
    in_band.kp_start = 0.0;
    result.in_band = FitJointCeres(result.problem, in_band, control);
    result.timing.in_band_ms = MsSince(t0);
    RDESIGN_RETURN_IF_ERROR(control.Check("the in-band fit"));
    if (result.in_band.is_success()) {
      result.warnings.push_back(KpOutsideBandFinding(result.ceres, result.in_band, w));
    }
  }

  t0 = Clock::now();
  result.g0 = stewart::SpeedTransferMatrix(request.plant);
  result.wc = FitWcForBound(request.plant, result.ceres, w, options.wc, control);
  RDESIGN_RETURN_IF_ERROR(control.Check("the W_c fit"));
  const bool wc_possible = result.ceres.c1 > 0.0 && result.ceres.b_prime >= 0.0;
  if (wc_possible && !result.wc.is_success()) {
    return InternalError("the W_c fit failed: " + result.wc.summary);
  }
  if (result.wc.is_success()) {
    result.wtm = MakeWtm(result.wc.weight, result.ceres.c1, result.ceres.c2, result.g0);
    if (!result.wc.meets_tolerance) {
      result.warnings.push_back("W_c of order " + std::to_string(result.wc.weight.order()) +
                                " over-bounds f by up to " +
                                Significant(result.wc.overbound_max_db) + " dB, more than the " +
                                Significant(options.wc.max_overbound_db) +
                                " dB asked for (options.wc.max_order " +
                                std::to_string(options.wc.max_order) + " reached)");
    }
  }
  result.timing.wc_ms = MsSince(t0);
  t0 = Clock::now();
  result.baseline_wc = FitWcForBound(request.plant, result.baseline, w, options.wc, control);
  RDESIGN_RETURN_IF_ERROR(control.Check("the baseline's W_c fit"));
  if (result.baseline_wc.is_success()) {
    result.baseline_wtm =
        MakeWtm(result.baseline_wc.weight, result.baseline.c1, result.baseline.c2, result.g0);
  }
  result.timing.baseline_wc_ms = MsSince(t0);
  result.timing.total_ms = MsSince(start);
  result.success = true;
  result.summary = "kp = " + Significant(result.ceres.kp) + " rad/s, b' = " +
                   Significant(result.ceres.b_prime) + ", c1 = " + Significant(result.ceres.c1) +
                   ", c2 = " + Significant(result.ceres.c2) +
                   ", min margin = " + Significant(result.ceres.min_margin);
  if (result.wc.is_success()) {
    result.summary += "; W_c of order " + std::to_string(result.wc.weight.order()) +
                      ", over-bound " + Significant(result.wc.overbound_max_db) +
                      " dB at most on (0, inf)";
  }
  return result;
}

}  // namespace rdesign::weighting
