#include "rdesign/diagnosis/diagnosis.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "diagnosis/effect_models.h"

namespace rdesign::diagnosis {
namespace {

using internal::EffectModel;
using internal::FitContext;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Median of |H_k - medoid| over the non-medoid repeats, divided by this, estimates the
// per-component noise standard deviation of one measurement (calibrated by simulation of
// complex Gaussian noise; for two repeats the distance is to their mean).
double SpreadToSigma(int repeats) {
  if (repeats == 2) return 0.8246;
  if (repeats == 3) return 1.3575;
  return 1.30;
}

double Median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + mid));
  }
  return m;
}

struct Group {
  double amplitude = kNaN;
  std::vector<int> experiments;
  std::vector<Eigen::MatrixXcd> medoid;  // per frequency
  std::vector<Eigen::MatrixXd> noise;    // per frequency, per-component sigma of one measurement
};

// Our own generator (splitmix64): the split must not depend on the C++ library.
uint64_t SplitMix(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::vector<bool> MakeSplit(int n, const DiagnosisOptions& options) {
  std::vector<bool> held(n, false);
  if (options.split == SplitMethod::kInterleaved) {
    const int k = std::max(2, static_cast<int>(std::lround(1.0 / options.holdout_fraction)));
    for (int i = 0; i < n; ++i) held[i] = (i % k) == (k / 2);
  } else {
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    uint64_t state = options.seed;
    for (int i = n - 1; i > 0; --i) {
      const int j = static_cast<int>(SplitMix(state) % static_cast<uint64_t>(i + 1));
      std::swap(order[i], order[j]);
    }
    const int count = std::max(1, static_cast<int>(std::lround(options.holdout_fraction * n)));
    for (int k = 0; k < count; ++k) held[order[k]] = true;
  }
  return held;
}

struct PointResidual {
  const EffectModel* model;
  double omega;
  const Eigen::MatrixXcd* nominal;
  double amplitude;
  const Eigen::MatrixXcd* measured;
  const Eigen::MatrixXd* noise;

  bool operator()(double const* const* parameters, double* residuals) const {
    const Eigen::MatrixXcd m = model->Evaluate(parameters[0], omega, *nominal, amplitude);
    int k = 0;
    for (int r = 0; r < m.rows(); ++r) {
      for (int c = 0; c < m.cols(); ++c) {
        const std::complex<double> d = ((*measured)(r, c) - m(r, c)) / (*noise)(r, c);
        residuals[k++] = d.real();
        residuals[k++] = d.imag();
        if (!std::isfinite(d.real()) || !std::isfinite(d.imag())) return false;
      }
    }
    return true;
  }
};

// Distance of the model from a measurement beyond the model set, honouring the noise floor:
// at a measurement indistinguishable from noise only a model above it can be wrong.
double ExcessDistance(std::complex<double> measured, std::complex<double> model, double allowance,
                      double noise, double min_snr) {
  const double magnitude = std::abs(measured);
  const double dist = magnitude < min_snr * noise ? std::max(0.0, std::abs(model) - magnitude)
                                                  : std::abs(measured - model);
  return std::max(0.0, dist - allowance);
}

struct Data {
  const NominalModel* nominal;
  std::vector<double> omega;
  std::vector<Group> groups;
  std::vector<Eigen::MatrixXcd> nominal_response;
  std::vector<Eigen::MatrixXd> allowance;
  std::vector<bool> held;
  int rows = 0;
  int cols = 0;
  double min_snr = 3.0;
};

// RMS over held-out points of the excess beyond the model set, in noise units (clipped at 30
// so that a single wild point cannot decide).
template <typename ResponseFn>
double HeldOutError(const Data& data, ResponseFn response) {
  double sum = 0.0;
  int count = 0;
  for (size_t g = 0; g < data.groups.size(); ++g) {
    for (size_t i = 0; i < data.omega.size(); ++i) {
      if (!data.held[i]) continue;
      const Eigen::MatrixXcd m = response(g, i);
      for (int r = 0; r < data.rows; ++r) {
        for (int c = 0; c < data.cols; ++c) {
          const double dist = std::abs(data.groups[g].medoid[i](r, c) - m(r, c));
          double chi =
              std::max(0.0, dist - data.allowance[i](r, c)) / data.groups[g].noise[i](r, c);
          if (!std::isfinite(chi)) chi = 30.0;
          chi = std::min(chi, 30.0);
          sum += chi * chi;
          ++count;
        }
      }
    }
  }
  return count > 0 ? std::sqrt(sum / count) : 0.0;
}

struct VariantFit {
  std::vector<double> p;
  double cost = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool converged = false;
  Eigen::MatrixXd covariance;
  int residuals = 0;
};

VariantFit FitVariant(const EffectModel& model, const Data& data, const FitContext& context,
                      const DiagnosisOptions& options) {
  VariantFit best;
  const int k = model.num_parameters();
  const double huber =
      options.huber_scale_sigma * std::sqrt(static_cast<double>(data.rows * data.cols));
  for (const auto& start : model.Starts(context)) {
    std::vector<double> p = start;
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    int residual_count = 0;
    for (size_t g = 0; g < data.groups.size(); ++g) {
      for (size_t i = 0; i < data.omega.size(); ++i) {
        if (data.held[i]) continue;
        auto* cost = new ceres::DynamicNumericDiffCostFunction<PointResidual, ceres::CENTRAL>(
            new PointResidual{&model, data.omega[i], &data.nominal_response[i],
                              data.groups[g].amplitude, &data.groups[g].medoid[i],
                              &data.groups[g].noise[i]});
        cost->AddParameterBlock(k);
        cost->SetNumResiduals(2 * data.rows * data.cols);
        residual_count += 2 * data.rows * data.cols;
        problem.AddResidualBlock(cost, new ceres::HuberLoss(huber), p.data());
      }
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_QR;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.logging_type = ceres::SILENT;
    solver_options.minimizer_progress_to_stdout = false;
    solver_options.num_threads = 1;
    solver_options.function_tolerance = 1e-10;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    if (!std::isfinite(summary.final_cost) || summary.final_cost >= best.cost) continue;
    best.p = p;
    best.cost = summary.final_cost;
    best.iterations = static_cast<int>(summary.iterations.size());
    best.converged = summary.termination_type == ceres::CONVERGENCE;
    best.residuals = residual_count;
    // Gauss-Newton covariance from the robustified Jacobian, scaled by the reduced chi^2 (the
    // noise estimate may be off by a factor; the scatter of the fit is what it is).
    ceres::CRSMatrix jacobian;
    double cost_value = 0.0;
    ceres::Problem::EvaluateOptions evaluate_options;
    problem.Evaluate(evaluate_options, &cost_value, nullptr, nullptr, &jacobian);
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(jacobian.num_rows, jacobian.num_cols);
    for (int row = 0; row < jacobian.num_rows; ++row) {
      for (int idx = jacobian.rows[row]; idx < jacobian.rows[row + 1]; ++idx) {
        j(row, jacobian.cols[idx]) = jacobian.values[idx];
      }
    }
    const Eigen::MatrixXd jtj = j.transpose() * j;
    const double dof = std::max(1, residual_count - k);
    const double reduced = std::max(1.0, 2.0 * summary.final_cost / dof);
    Eigen::FullPivLU<Eigen::MatrixXd> lu(jtj);
    best.covariance = lu.isInvertible() ? Eigen::MatrixXd(lu.inverse() * reduced)
                                        : Eigen::MatrixXd::Constant(k, k, kNaN);
  }
  return best;
}

// Runs of more than `min_points` consecutive frequencies with excess above `threshold`.
std::vector<GapBand> FindBands(const std::vector<double>& excess, const std::vector<double>& rel,
                               const std::vector<double>& omega, double threshold, int min_points) {
  std::vector<GapBand> bands;
  const int n = static_cast<int>(excess.size());
  for (int i = 0; i < n;) {
    if (excess[i] <= threshold) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < n && excess[j + 1] > threshold) ++j;
    if (j - i + 1 >= min_points) {
      GapBand band;
      band.omega_lo_rad_s = omega[i];
      band.omega_hi_rad_s = omega[j];
      band.points = j - i + 1;
      for (int q = i; q <= j; ++q) {
        if (excess[q] > band.peak_excess_sigma) {
          band.peak_excess_sigma = excess[q];
          band.peak_relative_excess = rel[q];
          band.omega_peak_rad_s = omega[q];
        }
      }
      bands.push_back(band);
    }
    i = j + 1;
  }
  return bands;
}

std::string FormatBand(double lo, double hi) {
  char buffer[96];
  std::snprintf(buffer, sizeof(buffer), "%.3g-%.3g rad/s", lo, hi);
  return buffer;
}

}  // namespace

Status DiagnosisOptions::Validate() const {
  if (!(holdout_fraction >= 0.1 && holdout_fraction <= 0.5)) {
    return InvalidArgument("holdout_fraction", "must be in [0.1, 0.5]");
  }
  if (!(gap_threshold_sigma > 0.0) || !std::isfinite(gap_threshold_sigma)) {
    return InvalidArgument("gap_threshold_sigma", "must be > 0");
  }
  if (min_band_points < 1) return InvalidArgument("min_band_points", "must be >= 1");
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
  if (!(min_snr >= 0.0) || !std::isfinite(min_snr))
    return InvalidArgument("min_snr", "must be >= 0");
  if (max_iterations < 1) return InvalidArgument("max_iterations", "must be >= 1");
  return Status::Ok();
}

Status CheckMeasuredData(const NominalModel& nominal, const FrequencyResponseData& measured) {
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
  if (w.size() < 4) return InvalidArgument("frequencies_rad_s", "needs at least 4 frequencies");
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

Eigen::MatrixXcd AugmentedResponse(const NominalModel& nominal, const EffectFit& fit,
                                   double omega_rad_s, double amplitude) {
  auto model = internal::MakeEffectModelVariant(fit.effect, fit.variant, nominal, fit.target_output,
                                                fit.reference_amplitude, fit.band_lo_rad_s,
                                                fit.band_hi_rad_s);
  const Eigen::MatrixXcd n = nominal.response(omega_rad_s);
  if (model == nullptr || fit.internal.size() != static_cast<size_t>(model->num_parameters())) {
    return n;
  }
  return model->Evaluate(fit.internal.data(), omega_rad_s, n, amplitude);
}

DiagnosisResult Diagnose(const NominalModel& nominal, const FrequencyResponseData& measured,
                         const DiagnosisOptions& options, const RunControl& control) {
  DiagnosisResult result;
  if (Status s = options.Validate(); !s.ok()) {
    result.status = s;
    return result;
  }
  if (Status s = CheckMeasuredData(nominal, measured); !s.ok()) {
    result.status = s;
    return result;
  }
  Data data;
  data.nominal = &nominal;
  data.omega = measured.frequencies_rad_s;
  data.rows = nominal.num_outputs();
  data.cols = nominal.num_inputs();
  data.min_snr = options.min_snr;
  const int n = static_cast<int>(data.omega.size());
  for (double w : data.omega) {
    Eigen::MatrixXcd value = nominal.response(w);
    if (value.rows() != data.rows || value.cols() != data.cols || !value.allFinite()) {
      result.status = InvalidArgument(
          "nominal", "the nominal response is not finite at " + std::to_string(w) + " rad/s");
      return result;
    }
    data.nominal_response.push_back(value);
    data.allowance.push_back(nominal.allowance ? nominal.allowance(w)
                                               : Eigen::MatrixXd::Zero(data.rows, data.cols));
  }

  // Groups of repeats, by stated amplitude.
  for (size_t k = 0; k < measured.experiments.size(); ++k) {
    const double a = measured.experiments[k].amplitude.value_or(kNaN);
    bool placed = false;
    for (auto& g : data.groups) {
      const bool same = (std::isnan(a) && std::isnan(g.amplitude)) ||
                        (std::abs(a - g.amplitude) <= 1e-9 * std::max(std::abs(a), 1.0));
      if (same) {
        g.experiments.push_back(static_cast<int>(k));
        placed = true;
        break;
      }
    }
    if (!placed) {
      Group g;
      g.amplitude = a;
      g.experiments.push_back(static_cast<int>(k));
      data.groups.push_back(g);
    }
  }
  std::sort(data.groups.begin(), data.groups.end(),
            [](const Group& a, const Group& b) { return a.amplitude < b.amplitude; });
  bool any_repeats = false;
  for (auto& g : data.groups) {
    const int repeats = static_cast<int>(g.experiments.size());
    any_repeats = any_repeats || repeats >= 2;
    g.medoid.assign(n, Eigen::MatrixXcd::Zero(data.rows, data.cols));
    g.noise.assign(n, Eigen::MatrixXd::Zero(data.rows, data.cols));
    // spread[i](r, c): distances of the repeats from the medoid at frequency i.
    std::vector<std::vector<std::vector<double>>> spread(
        n, std::vector<std::vector<double>>(data.rows * data.cols));
    for (int i = 0; i < n; ++i) {
      for (int r = 0; r < data.rows; ++r) {
        for (int c = 0; c < data.cols; ++c) {
          std::vector<std::complex<double>> values;
          for (int e : g.experiments) values.push_back(measured.experiments[e].response[i](r, c));
          std::complex<double> centre = values[0];
          if (repeats == 2) {
            centre = 0.5 * (values[0] + values[1]);
          } else if (repeats > 2) {
            double best = std::numeric_limits<double>::infinity();
            for (const auto& v : values) {
              double total = 0.0;
              for (const auto& u : values) total += std::abs(v - u);
              if (total < best) {
                best = total;
                centre = v;
              }
            }
          }
          g.medoid[i](r, c) = centre;
          if (repeats >= 2) {
            bool skipped_self = false;
            for (const auto& v : values) {
              if (repeats > 2 && !skipped_self && v == centre) {
                skipped_self = true;
                continue;
              }
              spread[i][r * data.cols + c].push_back(std::abs(v - centre));
            }
          }
        }
      }
    }
    for (int r = 0; r < data.rows; ++r) {
      for (int c = 0; c < data.cols; ++c) {
        double peak = 0.0;
        for (int i = 0; i < n; ++i) peak = std::max(peak, std::abs(g.medoid[i](r, c)));
        const double floor = std::max(options.noise_floor_fraction * peak, 1e-300);
        for (int i = 0; i < n; ++i) {
          double sigma;
          if (repeats >= 2) {
            std::vector<double> pooled;
            for (int j = std::max(0, i - 2); j <= std::min(n - 1, i + 2); ++j) {
              const auto& d = spread[j][r * data.cols + c];
              pooled.insert(pooled.end(), d.begin(), d.end());
            }
            sigma = Median(pooled) / SpreadToSigma(repeats);
          } else {
            sigma = options.assumed_noise_relative * std::abs(g.medoid[i](r, c));
          }
          g.noise[i](r, c) = std::max(sigma, floor);
        }
      }
    }
  }
  if (!any_repeats) {
    result.interpretation.push_back(
        "no repeated experiments: the noise floor is the assumed relative noise " +
        std::to_string(options.assumed_noise_relative) + " (option assumed_noise_relative)");
  } else {
    result.interpretation.push_back(
        "noise floor per channel and frequency from the spread of repeated experiments about "
        "their medoid, pooled over 5 neighbouring frequencies (median, robust to outliers)");
  }
  result.gap.noise_from_repeats = any_repeats;
  result.gap.amplitude_groups = static_cast<int>(data.groups.size());

  // Gap localisation.
  double err_num = 0.0;
  double err_den = 0.0;
  std::vector<double> row_excess(data.rows, 0.0);
  std::vector<std::pair<double, double>> all_bands;
  std::vector<double> band_centres;
  std::vector<bool> any_gap(n, false);
  for (int r = 0; r < data.rows; ++r) {
    for (int c = 0; c < data.cols; ++c) {
      ChannelGap channel;
      channel.output = r;
      channel.input = c;
      std::vector<double> rel_excess(n, 0.0);
      for (int i = 0; i < n; ++i) {
        const Eigen::MatrixXcd& nom = data.nominal_response[i];
        const double scale =
            std::max({std::abs(nom(r, c)), 0.01 * nom.cwiseAbs().maxCoeff(), 1e-300});
        double rel = 0.0;
        double excess = 0.0;
        double noise_rel = 0.0;
        bool floor_everywhere = true;
        for (const auto& g : data.groups) {
          floor_everywhere =
              floor_everywhere && std::abs(g.medoid[i](r, c)) < options.min_snr * g.noise[i](r, c);
          const double dist = std::abs(g.medoid[i](r, c) - nom(r, c));
          err_num += dist * dist;
          err_den += std::norm(nom(r, c));
          rel = std::max(rel, dist / scale);
          const double beyond =
              ExcessDistance(g.medoid[i](r, c), nom(r, c), data.allowance[i](r, c),
                             g.noise[i](r, c), options.min_snr);
          if (beyond / g.noise[i](r, c) > excess) {
            excess = beyond / g.noise[i](r, c);
            rel_excess[i] = beyond / scale;
          }
          noise_rel =
              std::max(noise_rel, g.noise[i](r, c) / std::max(std::abs(g.medoid[i](r, c)), 1e-300));
        }
        channel.relative_error.push_back(rel);
        channel.excess_sigma.push_back(excess);
        channel.noise_relative.push_back(noise_rel);
        channel.at_noise_floor.push_back(floor_everywhere);
        row_excess[r] += std::min(excess, 30.0) * std::min(excess, 30.0);
      }
      for (int i = 0; i < n;) {
        if (channel.excess_sigma[i] <= options.gap_threshold_sigma) {
          ++i;
          continue;
        }
        int j = i;
        while (j + 1 < n && channel.excess_sigma[j + 1] > options.gap_threshold_sigma) ++j;
        if (j - i + 1 >= options.min_band_points) {
          GapBand band;
          band.omega_lo_rad_s = data.omega[i];
          band.omega_hi_rad_s = data.omega[j];
          band.points = j - i + 1;
          for (int q = i; q <= j; ++q) {
            any_gap[q] = true;
            if (channel.excess_sigma[q] > band.peak_excess_sigma) {
              band.peak_excess_sigma = channel.excess_sigma[q];
              band.peak_relative_excess = rel_excess[q];
              band.omega_peak_rad_s = data.omega[q];
            }
          }
          channel.bands.push_back(band);
          all_bands.push_back({band.omega_lo_rad_s, band.omega_hi_rad_s});
          band_centres.push_back(band.omega_peak_rad_s);
        }
        i = j + 1;
      }
      result.gap.channels.push_back(std::move(channel));
    }
  }
  result.gap.overall_relative_error = err_den > 0.0 ? std::sqrt(err_num / err_den) : 0.0;
  result.gap.frequencies_in_gap =
      static_cast<int>(std::count(any_gap.begin(), any_gap.end(), true));

  // Amplitude dependence between consecutive amplitude groups.
  if (data.groups.size() >= 2) {
    int flagged = 0;
    int total = 0;
    for (size_t g = 0; g + 1 < data.groups.size(); ++g) {
      const Group& a = data.groups[g];
      const Group& b = data.groups[g + 1];
      for (int i = 0; i < n; ++i) {
        for (int r = 0; r < data.rows; ++r) {
          for (int c = 0; c < data.cols; ++c) {
            const double z = std::abs(a.medoid[i](r, c) - b.medoid[i](r, c)) /
                             std::hypot(a.noise[i](r, c), b.noise[i](r, c));
            flagged += z > options.gap_threshold_sigma ? 1 : 0;
            ++total;
          }
        }
      }
    }
    result.gap.amplitude_dependent_fraction =
        total > 0 ? static_cast<double>(flagged) / total : 0.0;
    result.gap.amplitude_dependent = result.gap.amplitude_dependent_fraction >= 0.2;
  }

  // Fits.
  data.held = MakeSplit(n, options);
  FitContext context;
  context.omega_min = data.omega.front();
  context.omega_max = data.omega.back();
  context.band_centres = band_centres;
  if (!all_bands.empty()) {
    context.band_lo = all_bands.front().first;
    context.band_hi = all_bands.front().second;
    for (const auto& b : all_bands) {
      context.band_lo = std::min(context.band_lo, b.first);
      context.band_hi = std::max(context.band_hi, b.second);
    }
  } else {
    context.band_lo = context.omega_min;
    context.band_hi = context.omega_max;
  }
  double min_amplitude = kNaN;
  for (const auto& g : data.groups) {
    if (std::isfinite(g.amplitude) && !(g.amplitude >= min_amplitude)) min_amplitude = g.amplitude;
  }
  context.min_amplitude = std::isfinite(min_amplitude) ? min_amplitude : 1.0;
  const int target_output =
      static_cast<int>(std::max_element(row_excess.begin(), row_excess.end()) - row_excess.begin());

  const double before =
      HeldOutError(data, [&](size_t, size_t i) { return data.nominal_response[i]; });
  const std::vector<Effect> candidates = options.effects.empty() ? AllEffects() : options.effects;
  std::vector<EffectFit> skipped;
  int done = 0;
  for (Effect effect : candidates) {
    control.Report(static_cast<double>(done++) / candidates.size(), "fitting effects");
    if (Status s = control.Check("diagnosis fits"); !s.ok()) {
      result.status = s;
      return result;
    }
    std::string reason;
    auto models = internal::MakeEffectModels(
        effect, nominal, target_output, std::isfinite(min_amplitude) ? min_amplitude : 0.0,
        static_cast<int>(data.groups.size()), data.omega.front(), data.omega.back(), &reason);
    EffectFit fit;
    fit.effect = effect;
    if (models.empty()) {
      fit.applicable = false;
      fit.skipped_reason = reason;
      skipped.push_back(fit);
      continue;
    }
    fit.applicable = true;
    bool have = false;
    for (const auto& model : models) {
      const VariantFit v = FitVariant(*model, data, context, options);
      if (v.p.empty()) continue;
      const int k = model->num_parameters();
      const double chi2 = 2.0 * v.cost;
      const double bic = chi2 + k * std::log(static_cast<double>(std::max(v.residuals, 1)));
      if (have && bic >= fit.bic) continue;
      have = true;
      fit.variant = model->variant();
      fit.where = model->where();
      fit.num_parameters = k;
      fit.training_cost = chi2;
      fit.bic = bic;
      fit.aic = chi2 + 2.0 * k;
      fit.ceres_iterations = v.iterations;
      fit.converged = v.converged;
      fit.internal = v.p;
      fit.target_output = model->target_output();
      fit.reference_amplitude = model->reference_amplitude();
      fit.band_lo_rad_s = data.omega.front();
      fit.band_hi_rad_s = data.omega.back();
      fit.parameters.clear();
      std::vector<double> slope;
      model->Describe(v.p.data(), &fit.parameters, &slope);
      for (int q = 0; q < k; ++q) {
        fit.parameters[q].std_error =
            std::abs(slope[q]) * std::sqrt(std::max(0.0, v.covariance(q, q)));
      }
      fit.heldout_before = before;
      fit.heldout_after = HeldOutError(data, [&](size_t g, size_t i) {
        return model->Evaluate(v.p.data(), data.omega[i], data.nominal_response[i],
                               data.groups[g].amplitude);
      });
      fit.shrink_pct = before > 0.0 ? 100.0 * (1.0 - fit.heldout_after / before) : 0.0;
    }
    if (!have) {
      fit.applicable = false;
      fit.skipped_reason = "the fit failed from every start";
      skipped.push_back(fit);
      continue;
    }
    result.ranking.push_back(fit);
  }
  std::sort(result.ranking.begin(), result.ranking.end(),
            [](const EffectFit& a, const EffectFit& b) { return a.bic < b.bic; });

  // Verdict.
  std::string bands_text;
  for (const auto& ch : result.gap.channels) {
    for (const auto& b : ch.bands) {
      if (!bands_text.empty()) bands_text += "; ";
      bands_text += nominal.outputs[ch.output] + "/" + nominal.inputs[ch.input] + " " +
                    FormatBand(b.omega_lo_rad_s, b.omega_hi_rad_s);
    }
  }
  Verdict& verdict = result.verdict;
  const bool gap = !all_bands.empty() || result.gap.amplitude_dependent;
  if (!gap) {
    verdict.effect = "none";
    verdict.where = "";
    verdict.confidence = 1.0;
    verdict.reason = "the data lie within the model set and the noise floor at every frequency";
  } else {
    std::vector<const EffectFit*> explaining;
    for (const auto& f : result.ranking) {
      if (f.shrink_pct >= options.min_shrink_pct) explaining.push_back(&f);
    }
    if (explaining.empty()) {
      verdict.effect = "unexplained";
      verdict.where = bands_text;
      verdict.shrink_pct = result.ranking.empty()
                               ? 0.0
                               : std::max_element(result.ranking.begin(), result.ranking.end(),
                                                  [](const EffectFit& a, const EffectFit& b) {
                                                    return a.shrink_pct < b.shrink_pct;
                                                  })
                                     ->shrink_pct;
      verdict.reason = "no candidate effect shrinks the held-out gap by " +
                       std::to_string(static_cast<int>(options.min_shrink_pct)) + " %";
    } else {
      const double best_bic = explaining.front()->bic;
      double weight_sum = 0.0;
      for (const auto* f : explaining) weight_sum += std::exp(-0.5 * (f->bic - best_bic));
      const EffectFit& winner = *explaining.front();
      for (const auto* f : explaining) {
        if (f->bic - best_bic < options.ambiguity_delta_bic) {
          verdict.contenders.push_back(std::string(EffectName(f->effect)));
        }
      }
      verdict.confidence = 1.0 / weight_sum;
      verdict.shrink_pct = winner.shrink_pct;
      verdict.where = winner.where + (bands_text.empty() ? "" : "; gap: " + bands_text);
      if (verdict.contenders.size() > 1) {
        verdict.effect = "ambiguous";
        verdict.reason = "effects within " + std::to_string(options.ambiguity_delta_bic) +
                         " of the best BIC explain the gap equally well";
      } else {
        verdict.effect = std::string(EffectName(winner.effect));
        verdict.contenders.clear();
        verdict.reason = "lowest BIC among the effects that shrink the held-out gap by at least " +
                         std::to_string(static_cast<int>(options.min_shrink_pct)) + " %";
      }
    }
  }
  for (auto& s : skipped) result.ranking.push_back(s);

  // Plot data.
  result.frequencies_rad_s = data.omega;
  result.heldout = data.held;
  result.nominal = data.nominal_response;
  for (const auto& g : data.groups) {
    result.group_amplitudes.push_back(g.amplitude);
    result.measured.push_back(g.medoid);
  }
  const EffectFit* shown = nullptr;
  if (verdict.effect != "none" && verdict.effect != "unexplained") {
    const std::string name =
        verdict.effect == "ambiguous" ? verdict.contenders.front() : verdict.effect;
    for (const auto& f : result.ranking) {
      if (f.applicable && EffectName(f.effect) == name) shown = &f;
    }
  }
  if (shown != nullptr) {
    for (const auto& g : data.groups) {
      std::vector<Eigen::MatrixXcd> curve;
      for (double w : data.omega)
        curve.push_back(AugmentedResponse(nominal, *shown, w, g.amplitude));
      result.augmented.push_back(curve);
    }
    // What the effect leaves: the same gap test against the augmented model.
    for (auto& channel : result.gap.channels) {
      const int r = channel.output;
      const int c = channel.input;
      std::vector<double> excess(n, 0.0);
      std::vector<double> rel(n, 0.0);
      for (int i = 0; i < n; ++i) {
        const Eigen::MatrixXcd& nom = data.nominal_response[i];
        const double scale =
            std::max({std::abs(nom(r, c)), 0.01 * nom.cwiseAbs().maxCoeff(), 1e-300});
        for (size_t g = 0; g < data.groups.size(); ++g) {
          const double beyond = ExcessDistance(
              data.groups[g].medoid[i](r, c), result.augmented[g][i](r, c), data.allowance[i](r, c),
              data.groups[g].noise[i](r, c), options.min_snr);
          const double z = beyond / data.groups[g].noise[i](r, c);
          if (z > excess[i]) {
            excess[i] = z;
            rel[i] = beyond / scale;
          }
        }
      }
      channel.residual_bands =
          FindBands(excess, rel, data.omega, options.gap_threshold_sigma, options.min_band_points);
    }
  }
  for (const auto& note : nominal.notes) result.interpretation.push_back(note);
  result.interpretation.push_back(
      "resonance: a lightly damped mode (damping ratios < 0.5) with frequencies within [w_min/2, "
      "2 w_max] of the data, on the output with the largest gap");
  if (data.rows * data.cols > 1) {
    result.interpretation.push_back(
        "MIMO data are taken as assembled from single-input excitations at the stated amplitude; "
        "friction at input c acts on the velocity of output c, one common friction level and "
        "one backlash half-width for every input");
  }
  if (result.gap.amplitude_groups < 2) {
    result.interpretation.push_back(
        "one excitation amplitude: amplitude dependence (friction, backlash) cannot be assessed");
  }
  result.interpretation.push_back(
      "held-out error: RMS over held-out frequencies of max(0, |H - M| - allowance) / noise; "
      "shrink = 100 (1 - after / before)");
  result.summary =
      "verdict " + verdict.effect +
      (verdict.effect == "none"
           ? std::string()
           : ", held-out shrink " +
                 std::to_string(static_cast<int>(std::lround(verdict.shrink_pct))) + " %");
  result.status = Status::Ok();
  return result;
}

}  // namespace rdesign::diagnosis
