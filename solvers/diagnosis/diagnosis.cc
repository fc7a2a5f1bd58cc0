#include "rdesign/diagnosis/diagnosis.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <thread>

#include "diagnosis/gap.h"
#include "diagnosis/search.h"
#include "diagnosis/verdict.h"

namespace rdesign::diagnosis {
namespace {

using internal::Dataset;
using internal::Folds;
using internal::Point;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

DiagnosisResult Failed(Status status) {
  DiagnosisResult result;
  result.status = std::move(status);
  return result;
}

// The model set of the plant seen through the loop, to first order: dT = S dP C S with
// S = (I + P C)^-1, so |dT| <= |S| |dP| |C S| entry by entry.
Eigen::MatrixXd ClosedLoopAllowance(const Eigen::MatrixXcd& plant, const Eigen::MatrixXcd& controller,
                                    const Eigen::MatrixXd& plant_allowance) {
  const Eigen::MatrixXcd identity = Eigen::MatrixXcd::Identity(plant.rows(), plant.rows());
  const Eigen::MatrixXcd sensitivity = (identity + plant * controller).partialPivLu().inverse();
  return sensitivity.cwiseAbs() * plant_allowance * (controller * sensitivity).cwiseAbs();
}

// The nominal and the model set at every measured frequency, through the loop for closed-loop
// data; INVALID_ARGUMENT at "nominal" where the nominal is not finite (a pole on a measured
// frequency), at "loop.controller" where the controller is not or I + P C is singular.
Status EvaluateNominal(const NominalModel& nominal, Dataset* data) {
  for (double w : data->omega) {
    Eigen::MatrixXcd plant = nominal.response(w);
    if (plant.rows() != data->rows || plant.cols() != data->cols || !plant.allFinite()) {
      return InvalidArgument(
          "nominal", "the nominal response is not finite at " + std::to_string(w) + " rad/s");
    }
    Eigen::MatrixXd allowance = nominal.allowance ? nominal.allowance(w)
                                                  : Eigen::MatrixXd::Zero(data->rows, data->cols);
    Eigen::MatrixXcd seen = plant;
    if (nominal.loop) {
      Eigen::MatrixXcd controller = nominal.loop->controller(w);
      const bool shaped = controller.rows() == data->cols && controller.cols() == data->rows;
      if (shaped) seen = internal::ClosedLoop(plant, controller);
      if (!shaped || !controller.allFinite() || !seen.allFinite()) {
        return InvalidArgument("loop.controller", "the closed loop is not finite at " +
                                                      std::to_string(w) + " rad/s");
      }
      allowance = ClosedLoopAllowance(plant, controller, allowance);
      data->controller.push_back(std::move(controller));
    }
    data->plant_response.push_back(std::move(plant));
    data->nominal_response.push_back(std::move(seen));
    data->allowance.push_back(std::move(allowance));
  }
  if (!data->omega.empty()) {
    const auto positions = [data, &nominal](double omega) {
      Eigen::MatrixXcd p = nominal.response(omega);
      for (int i = 0; i < p.rows(); ++i) p.row(i) *= internal::ToPosition(*data, i, omega);
      return p;
    };
    data->drives_at_rest = internal::DrivesAtRestOf(
        positions, data->cols, *std::min_element(data->omega.begin(), data->omega.end()));
  }
  return Status::Ok();
}

// The points of the frequencies for which `pick(fold)` holds, every amplitude group.
template <typename Pick>
std::vector<Point> PointsWhere(const Dataset& data, const std::vector<int>& fold, Pick pick) {
  std::vector<Point> points;
  for (size_t g = 0; g < data.measured.size(); ++g) {
    for (size_t i = 0; i < fold.size(); ++i) {
      if (pick(fold[i])) points.push_back({static_cast<int>(i), static_cast<int>(g)});
    }
  }
  return points;
}

Folds MakePoints(const Dataset& data, const std::vector<int>& fold, int cv_folds) {
  Folds folds;
  folds.test = PointsWhere(data, fold, [](int f) { return f == internal::kTestFold; });
  folds.train = PointsWhere(data, fold, [](int f) { return f != internal::kTestFold; });
  for (int k = 0; k < cv_folds; ++k) {
    folds.cv.push_back(
        {PointsWhere(data, fold, [k](int f) { return f != internal::kTestFold && f != k; }),
         PointsWhere(data, fold, [k](int f) { return f == k; })});
  }
  return folds;
}

int ThreadCount(const DiagnosisOptions& options) {
  if (options.threads > 0) return options.threads;
  const unsigned cores = std::thread::hardware_concurrency();
  return static_cast<int>(std::clamp(cores == 0 ? 1u : cores, 1u, 4u));
}

internal::SearchSettings SearchSettingsFor(const DiagnosisOptions& options) {
  internal::SearchSettings s;
  s.max_effects = options.max_effects;
  s.min_improvement_pct = options.min_shrink_pct;
  s.ambiguity_delta_bic = options.ambiguity_delta_bic;
  s.visible_sigma = options.gap_threshold_sigma;
  s.visible_points = options.min_band_points;
  s.first_harmonic_tolerance = options.first_harmonic_tolerance;
  s.threads = ThreadCount(options);
  s.fit.max_iterations = options.max_iterations;
  return s;
}

void AddInterpretation(const NominalModel& nominal, const Dataset& data,
                       const DiagnosisOptions& options, DiagnosisResult* result) {
  for (const auto& note : nominal.notes) result->interpretation.push_back(note);
  if (nominal.loop) {
    result->interpretation.push_back(
        "closed loop: the data are reference -> output of T = P C (I + P C)^-1 (unity "
        "feedback); the effects are inserted in the plant P and the closed loop they produce is "
        "compared with the data; the model set is carried through the loop to first order, "
        "|S| allowance |C S| with S = (I + P C)^-1");
  }
  result->interpretation.push_back(
      "folds: terms are fitted on the training frequencies; the combination (effects, variants, "
      "locations, when to stop) is chosen by " + std::to_string(options.cv_folds) +
      "-fold cross-validation over them (each training frequency validates once, from a fit "
      "without it); shrink is reported on the test frequencies only, which nothing else sees; "
      "noise is pooled within test and within training frequencies");
  result->interpretation.push_back(
      "search: greedy forward selection of up to " + std::to_string(options.max_effects) +
      " effects; an effect is added when it lowers the cross-validation criterion (out-of-fold "
      "gap beyond the model set, Cauchy loss) by >= " +
      std::to_string(static_cast<int>(options.min_shrink_pct)) +
      " % (and >= 8); after each addition an earlier effect that no longer pays is dropped");
  result->interpretation.push_back(
      "locations: linear effects on each input, each output and every channel alike (one "
      "scalar factor on every input equals one on every output); friction and backlash at each "
      "input or every input; coupling between inputs or between outputs");
  result->interpretation.push_back(
      "resonance: a lightly damped mode (damping ratios < 0.5) within [w_min/2, 2 w_max], or "
      "a two-mass drive (motor and load on a compliant shaft, its mode within the band); "
      "actuator_lag second_order: a well damped drive (damping 0.5-2)");
  if (data.rows * data.cols > 1) {
    result->interpretation.push_back(
        "MIMO data are taken as assembled from single-input excitations at the stated "
        "amplitude; friction at input c acts on the velocity of output c");
  }
  if (data.measured.size() < 2) {
    result->interpretation.push_back(
        "one excitation amplitude: amplitude dependence (friction, backlash) cannot be assessed");
  }
  result->interpretation.push_back(
      "held-out shrink = 100 (1 - RMS|H - M| / RMS|H - N|) over the test fold, in units of the "
      "noise widened by the model set, sqrt(sigma^2 + (allowance/2)^2): not clipped by the "
      "allowance nor capped (noise keeps it below 100)");
}

}  // namespace

std::string_view VerdictStatusName(VerdictStatus status) {
  switch (status) {
    case VerdictStatus::kNone:
      return "none";
    case VerdictStatus::kExplained:
      return "explained";
    case VerdictStatus::kPartial:
      return "partial";
    case VerdictStatus::kUnexplained:
      return "unexplained";
    case VerdictStatus::kAmbiguous:
      return "ambiguous";
  }
  return "unexplained";
}

Status DiagnosisOptions::Validate() const {
  if (!(holdout_fraction >= 0.1 && holdout_fraction <= 0.5)) {
    return InvalidArgument("holdout_fraction", "must be in [0.1, 0.5]");
  }
  if (cv_folds < 2 || cv_folds > 10) return InvalidArgument("cv_folds", "must be in 2..10");
  if (!(gap_threshold_sigma > 0.0) || !std::isfinite(gap_threshold_sigma)) {
    return InvalidArgument("gap_threshold_sigma", "must be > 0");
  }
  if (min_band_points < 1) return InvalidArgument("min_band_points", "must be >= 1");
  if (!(first_harmonic_tolerance >= 0.0 && first_harmonic_tolerance < 1.0)) {
    return InvalidArgument("first_harmonic_tolerance", "must be in [0, 1)");
  }
  if (!(assumed_noise_relative > 0.0 && assumed_noise_relative < 1.0)) {
    return InvalidArgument("assumed_noise_relative", "must be in (0, 1)");
  }
  if (!(noise_floor_fraction >= 0.0 && noise_floor_fraction < 1.0)) {
    return InvalidArgument("noise_floor_fraction", "must be in [0, 1)");
  }
  if (!(huber_scale_sigma > 0.0) || !std::isfinite(huber_scale_sigma)) {
    return InvalidArgument("huber_scale_sigma", "must be > 0");
  }
  if (!(min_shrink_pct > 0.0 && min_shrink_pct < 100.0)) {
    return InvalidArgument("min_shrink_pct", "must be in (0, 100)");
  }
  if (!(ambiguity_delta_bic >= 0.0) || !std::isfinite(ambiguity_delta_bic)) {
    return InvalidArgument("ambiguity_delta_bic", "must be >= 0");
  }
  if (!(min_snr >= 0.0) || !std::isfinite(min_snr)) {
    return InvalidArgument("min_snr", "must be >= 0");
  }
  if (max_effects < 1 || max_effects > 3) return InvalidArgument("max_effects", "must be in 1..3");
  if (max_iterations < 1) return InvalidArgument("max_iterations", "must be >= 1");
  if (threads < 0) return InvalidArgument("threads", "must be >= 0");
  return Status::Ok();
}

Status CheckMeasuredData(const NominalModel& nominal, const FrequencyResponseData& measured) {
  if (measured.num_outputs() > kMaxChannels || measured.num_inputs() > kMaxChannels) {
    return InvalidArgument(measured.num_outputs() > kMaxChannels ? "outputs" : "inputs",
                           "the diagnosis takes at most " + std::to_string(kMaxChannels) +
                               " outputs and " + std::to_string(kMaxChannels) + " inputs");
  }
  if (measured.num_outputs() != nominal.num_outputs()) {
    return InvalidArgument("outputs", "the data have " + std::to_string(measured.num_outputs()) +
                                          " outputs, the nominal " +
                                          std::to_string(nominal.num_outputs()));
  }
  if (measured.num_inputs() != nominal.num_inputs()) {
    return InvalidArgument("inputs", "the data have " + std::to_string(measured.num_inputs()) +
                                         " inputs, the nominal " +
                                         std::to_string(nominal.num_inputs()));
  }
  const auto& w = measured.frequencies_rad_s;
  if (w.size() < 6) return InvalidArgument("frequencies_rad_s", "needs at least 6 frequencies");
  for (size_t i = 0; i < w.size(); ++i) {
    if (!std::isfinite(w[i]) || w[i] <= 0.0) {
      return InvalidArgument("frequencies_rad_s[" + std::to_string(i) + "]",
                             "must be a finite number > 0");
    }
    if (i > 0 && !(w[i] > w[i - 1])) {
      return InvalidArgument("frequencies_rad_s[" + std::to_string(i) + "]",
                             "frequencies must increase strictly");
    }
  }
  if (measured.experiments.empty()) return InvalidArgument("experiments", "needs an experiment");
  for (size_t k = 0; k < measured.experiments.size(); ++k) {
    const auto& e = measured.experiments[k];
    const std::string path = "experiments[" + std::to_string(k) + "]";
    if (e.response.size() != w.size()) {
      return InvalidArgument(path + ".re", "has " + std::to_string(e.response.size()) +
                                               " frequencies, expected " +
                                               std::to_string(w.size()));
    }
    for (size_t i = 0; i < w.size(); ++i) {
      if (e.response[i].rows() != measured.num_outputs() ||
          e.response[i].cols() != measured.num_inputs()) {
        return InvalidArgument(path + ".re[" + std::to_string(i) + "]", "wrong matrix shape");
      }
      if (!e.response[i].allFinite()) {
        return InvalidArgument(path + ".re[" + std::to_string(i) + "]", "must be finite");
      }
    }
  }
  return Status::Ok();
}

DiagnosisResult Diagnose(const NominalModel& nominal, const FrequencyResponseData& measured,
                         const DiagnosisOptions& options, const RunControl& control) {
  if (Status s = options.Validate(); !s.ok()) return Failed(s);
  if (Status s = CheckMeasuredData(nominal, measured); !s.ok()) return Failed(s);
  DiagnosisResult result;
  Dataset data;
  data.nominal = &nominal;
  data.rows = nominal.num_outputs();
  data.cols = nominal.num_inputs();
  data.omega = measured.frequencies_rad_s;
  data.min_snr = options.min_snr;
  data.huber_scale_sigma = options.huber_scale_sigma;
  data.excess_scale = 4.0 * options.gap_threshold_sigma * options.gap_threshold_sigma;
  if (Status s = EvaluateNominal(nominal, &data); !s.ok()) return Failed(s);
  const int n = static_cast<int>(data.omega.size());
  const std::vector<int> fold = internal::MakeFolds(n, options.split, options.holdout_fraction,
                                                    options.seed, options.cv_folds);
  internal::GroupRepeats(measured, fold, options, &data, &result);
  internal::LocateGap(data, options, &result);
  const Folds folds = MakePoints(data, fold, options.cv_folds);
  result.fold = fold;

  const internal::Library library = internal::MakeLibrary(
      nominal, internal::LibraryScope{options.effects, static_cast<int>(data.measured.size()),
                                      internal::SmallestAmplitude(data),
                                      internal::LargestMotion(data, folds.train), data.omega.front(),
                                      data.omega.back(), nominal.loop.has_value()});
  const internal::SearchSettings settings = SearchSettingsFor(options);
  internal::SearchTrace trace;
  const bool gap = internal::TrainingShowsGap(data, fold, options);
  if (gap) {
    auto searched = internal::SearchEffects(data, library, folds, settings,
                                            internal::StartContextFor(data, folds), control);
    if (!searched.ok()) return Failed(searched.status());
    trace = std::move(*searched);
  }
  // The extrapolation check: the chosen combination refitted with whole blocks held out.
  const auto block_fold = internal::MakeFolds(n, SplitMethod::kBlock, options.holdout_fraction,
                                              options.seed, options.cv_folds);
  internal::BuildVerdict(data, folds, MakePoints(data, block_fold, 0), library, trace, gap,
                         settings, options, &result);
  AddInterpretation(nominal, data, options, &result);
  result.status = Status::Ok();
  return result;
}

}  // namespace rdesign::diagnosis
