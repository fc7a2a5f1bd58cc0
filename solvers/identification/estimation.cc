#include "rdesign/identification/estimation.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "identification/estimation_internal.h"

namespace rdesign::identification {
namespace {

using internal::NativeEstimate;

// Frequencies of different experiments are the same line when they agree to this (relative).
constexpr double kSameFrequency = 1e-9;

bool Finite(double v) { return std::isfinite(v); }

std::string Label(const TimeSeries& series, size_t i) {
  const std::string& id = series.experiments[i].id;
  return id.empty() ? ExperimentPath(series, i) : "\"" + id + "\"";
}

int AutoSegmentLength(const TimeSeries& series) {
  Eigen::Index shortest = series.experiments[0].u.rows();
  for (const auto& e : series.experiments) shortest = std::min(shortest, e.u.rows());
  return static_cast<int>(internal::LargestFastLengthAtMost(std::max<Eigen::Index>(1, 2 * shortest / 9)));
}

// The period of every experiment (0 where the input does not repeat), or an error when the
// method is periodic and an input is not periodic.
StatusOr<std::vector<internal::PeriodSearch>> FindPeriods(const TimeSeries& series,
                                                          const EstimationOptions& options,
                                                          internal::Dft& dft) {
  std::vector<internal::PeriodSearch> periods;
  const PeriodicOptions& p = options.periodic;
  for (size_t i = 0; i < series.experiments.size(); ++i) {
    const Eigen::MatrixXd& u = series.experiments[i].u;
    internal::PeriodSearch search;
    if (p.period_samples > 0 && 2 * static_cast<Eigen::Index>(p.period_samples) > u.rows()) {
      return InvalidArgument(ExperimentPath(series, i) + ".u",
                             std::to_string(u.rows()) + " samples hold fewer than two periods of " +
                                 std::to_string(p.period_samples) +
                                 " (the noise is measured from period to period)");
    }
    if (p.period_samples > 0) {
      search.mismatch = internal::PeriodMismatch(u, p.period_samples);
      if (search.mismatch <= p.period_tolerance) search.period = p.period_samples;
    } else {
      search = internal::DetectPeriod(u, p.period_tolerance, dft);
    }
    // A stated period asks for the periodic estimate whatever `method` says (auto).
    const bool required = options.method == EstimationMethod::kPeriodic || p.period_samples > 0;
    if (required && search.period == 0) {
      const std::string path = ExperimentPath(series, i) + ".u";
      std::ostringstream m;
      m << "the input is not periodic" << (p.period_samples > 0 ? " with " + std::to_string(p.period_samples) + " samples" : "")
        << " (mismatch " << search.mismatch << " > period_tolerance " << p.period_tolerance
        << "; a periodic estimate needs at least two whole periods)";
      return InvalidArgument(path, m.str());
    }
    periods.push_back(search);
  }
  return periods;
}

// Indices into each experiment's grid of the frequencies usable in all of them.
std::vector<std::vector<size_t>> CommonUsable(const std::vector<NativeEstimate>& estimates) {
  std::vector<std::vector<size_t>> picks(estimates.size());
  const ExperimentEstimate& first = estimates[0].report;
  for (size_t i = 0; i < first.frequencies_rad_s.size(); ++i) {
    if (!first.usable[i]) continue;
    const double w = first.frequencies_rad_s[i];
    std::vector<size_t> at(estimates.size());
    at[0] = i;
    bool everywhere = true;
    for (size_t e = 1; e < estimates.size() && everywhere; ++e) {
      const auto& f = estimates[e].report.frequencies_rad_s;
      const auto it = std::lower_bound(f.begin(), f.end(), w * (1.0 - kSameFrequency));
      everywhere = it != f.end() && std::abs(*it - w) <= kSameFrequency * w &&
                   estimates[e].report.usable[it - f.begin()];
      if (everywhere) at[e] = static_cast<size_t>(it - f.begin());
    }
    if (!everywhere) continue;
    for (size_t e = 0; e < estimates.size(); ++e) picks[e].push_back(at[e]);
  }
  return picks;
}

void SummariseBand(ExperimentEstimate* r) {
  r->usable_count = 0;
  for (size_t i = 0; i < r->usable.size(); ++i) {
    if (!r->usable[i]) continue;
    if (r->usable_count++ == 0) r->usable_min_rad_s = r->frequencies_rad_s[i];
    r->usable_max_rad_s = r->frequencies_rad_s[i];
  }
}

std::string Summary(const EstimatedResponse& result) {
  std::ostringstream s;
  s.precision(4);
  const ExperimentEstimate& first = result.experiments[0];
  s << EstimationMethodName(first.method) << " estimate of " << result.experiments.size()
    << " experiment(s): ";
  for (size_t i = 0; i < result.experiments.size(); ++i) {
    const ExperimentEstimate& r = result.experiments[i];
    if (i > 0) s << "; ";
    s << (r.id.empty() ? "#" + std::to_string(i + 1) : r.id) << " ";
    if (r.method == EstimationMethod::kPeriodic) {
      if (r.antiperiodic) {
        s << r.half_periods << " half periods (antiperiodic, odd lines) of a " << r.period_samples
          << "-sample period";
      } else {
        s << r.periods << " periods of " << r.period_samples << " samples";
      }
      if (r.transient_periods > 0) s << " (" << r.transient_periods << " more dropped: transient)";
      if (r.odd_multisine) s << " (odd multisine)";
    } else {
      s << r.segments << " segments of " << r.segment_samples << " samples";
    }
    s << ", " << r.usable_count << " usable";
    if (r.usable_count > 0) s << " in " << r.usable_min_rad_s << ".." << r.usable_max_rad_s << " rad/s";
  }
  const auto& f = result.data.frequencies_rad_s;
  s << "; " << f.size() << " frequencies common to all, " << f.front() << ".." << f.back() << " rad/s";
  return s.str();
}

}  // namespace

std::string_view EstimationMethodName(EstimationMethod method) {
  switch (method) {
    case EstimationMethod::kAuto: return "auto";
    case EstimationMethod::kWelch: return "welch";
    case EstimationMethod::kPeriodic: return "periodic";
  }
  return "?";
}

std::string_view DetrendName(Detrend detrend) {
  switch (detrend) {
    case Detrend::kNone: return "none";
    case Detrend::kMean: return "mean";
    case Detrend::kLinear: return "linear";
    case Detrend::kDrift: return "drift";
  }
  return "?";
}

Status EstimationOptions::Validate() const {
  if (welch.segment_samples != 0 && welch.segment_samples < 16) {
    return InvalidArgument("welch.segment_samples", "must be 0 (automatic) or >= 16");
  }
  if (!(welch.overlap >= 0.0 && welch.overlap <= 0.9)) {
    return InvalidArgument("welch.overlap", "must be in [0, 0.9]");
  }
  if (welch.bin_stride < 1 || welch.bin_stride > 8) {
    return InvalidArgument("welch.bin_stride", "must be in 1..8");
  }
  if (periodic.period_samples != 0 && periodic.period_samples < 3) {
    return InvalidArgument("periodic.period_samples", "must be 0 (detect) or >= 3");
  }
  if (!(periodic.period_tolerance > 0.0 && periodic.period_tolerance < 0.5)) {
    return InvalidArgument("periodic.period_tolerance", "must be in (0, 0.5)");
  }
  if (periodic.discard_periods < -1) {
    return InvalidArgument("periodic.discard_periods", "must be >= 0, or -1 (found from the output)");
  }
  if (!(excitation_floor > 0.0 && excitation_floor < 1.0)) {
    return InvalidArgument("excitation_floor", "must be in (0, 1)");
  }
  if (!(min_coherence >= 0.0 && min_coherence < 1.0)) {
    return InvalidArgument("min_coherence", "must be in [0, 1)");
  }
  if (!(min_snr >= 0.0) || !Finite(min_snr)) return InvalidArgument("min_snr", "must be >= 0");
  if (!(min_input_independence > 0.0 && min_input_independence < 1.0)) {
    return InvalidArgument("min_input_independence", "must be in (0, 1)");
  }
  if (!(min_frequency_rad_s >= 0.0) || !Finite(min_frequency_rad_s)) {
    return InvalidArgument("min_frequency_rad_s", "must be a finite number >= 0");
  }
  if (!(max_frequency_rad_s > min_frequency_rad_s)) {
    return InvalidArgument("max_frequency_rad_s", "must be above min_frequency_rad_s");
  }
  if (method == EstimationMethod::kWelch && periodic.period_samples != 0) {
    return InvalidArgument("periodic.period_samples", "applies to the periodic method, not welch");
  }
  if (distortion_bands < 1 || distortion_bands > 100) {
    return InvalidArgument("distortion_bands", "must be in 1..100");
  }
  return Status::Ok();
}

StatusOr<EstimatedResponse> EstimateFrequencyResponse(const TimeSeries& series,
                                                      const EstimationOptions& options,
                                                      const RunControl& control) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  RDESIGN_RETURN_IF_ERROR(ValidateTimeSeries(series));
  internal::Dft dft;
  std::vector<internal::PeriodSearch> periods(series.experiments.size());
  bool periodic = options.method == EstimationMethod::kPeriodic;
  if (options.method != EstimationMethod::kWelch && series.num_inputs() == 1) {
    RDESIGN_ASSIGN_OR_RETURN(periods, FindPeriods(series, options, dft));
    periodic = std::all_of(periods.begin(), periods.end(),
                           [](const internal::PeriodSearch& p) { return p.period > 0; });
  } else if (periodic) {
    return InvalidArgument(SeriesPath(series, "inputs"), "the periodic estimate takes one input (got " +
                                         std::to_string(series.num_inputs()) +
                                         "): several inputs need uncorrelated random signals and "
                                         "the welch method");
  }
  const int segment = options.welch.segment_samples > 0 ? options.welch.segment_samples
                                                        : AutoSegmentLength(series);
  std::vector<NativeEstimate> estimates;
  for (size_t i = 0; i < series.experiments.size(); ++i) {
    RDESIGN_RETURN_IF_ERROR(control.Check("the frequency-response estimate"));
    control.Report(static_cast<double>(i) / series.experiments.size(), "frequency-response estimate");
    const TimeSeriesExperiment& e = series.experiments[i];
    const std::string path = ExperimentPath(series, i);
    StatusOr<NativeEstimate> estimate =
        periodic ? internal::EstimatePeriodic(e, path, series.sample_time_s, periods[i], options, dft)
                 : internal::EstimateWelch(e, path, series, segment, options, dft);
    if (!estimate.ok()) return estimate.status();
    SummariseBand(&estimate->report);
    if (estimate->report.usable_count == 0) {
      return InvalidArgument(path, "no usable frequency in experiment " + Label(series, i) +
                                       " (none excited and above min_coherence / min_snr in the "
                                       "frequency range)");
    }
    estimates.push_back(std::move(estimate).value());
  }
  const std::vector<std::vector<size_t>> picks = CommonUsable(estimates);
  if (picks[0].empty()) {
    return InvalidArgument(SeriesPath(series, "experiments"),
                           "the experiments share no usable frequency: log them with the same "
                           "excitation grid (period or segment length), or estimate them apart");
  }
  EstimatedResponse result;
  result.data.inputs = series.inputs;
  result.data.outputs = series.outputs;
  for (size_t i : picks[0]) result.data.frequencies_rad_s.push_back(estimates[0].report.frequencies_rad_s[i]);
  for (size_t e = 0; e < estimates.size(); ++e) {
    FrdExperiment experiment;
    experiment.id = series.experiments[e].id;
    experiment.amplitude = series.experiments[e].amplitude;
    for (size_t i : picks[e]) {
      experiment.response.push_back(estimates[e].response[i]);
      experiment.standard_deviation.push_back(estimates[e].standard_deviation[i]);
    }
    result.data.experiments.push_back(std::move(experiment));
    result.experiments.push_back(std::move(estimates[e].report));
  }
  result.summary = Summary(result);
  return result;
}

}  // namespace rdesign::identification
