#include "diagnosis/gap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace rdesign::diagnosis::internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kGoldenFraction = 0.6180339887498949;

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

uint64_t SplitMix(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double GoldenPhase(int i) { return std::fmod((i + 1) * kGoldenFraction, 1.0); }

// The medoid (least summed distance to the others; the mean of two) and the distances of the
// other repeats from it.
cd Medoid(const std::vector<cd>& values, std::vector<double>* spread) {
  const size_t n = values.size();
  if (n == 1) return values[0];
  if (n == 2) {
    const cd mean = 0.5 * (values[0] + values[1]);
    spread->push_back(std::abs(values[0] - mean));
    spread->push_back(std::abs(values[1] - mean));
    return mean;
  }
  size_t best = 0;
  double best_total = std::numeric_limits<double>::infinity();
  for (size_t a = 0; a < n; ++a) {
    double total = 0.0;
    for (size_t b = 0; b < n; ++b) total += std::abs(values[a] - values[b]);
    if (total < best_total) {
      best_total = total;
      best = a;
    }
  }
  for (size_t a = 0; a < n; ++a) {
    if (a != best) spread->push_back(std::abs(values[a] - values[best]));
  }
  return values[best];
}

struct Group {
  double amplitude = kNaN;
  std::vector<int> experiments;
};

std::vector<Group> GroupsByAmplitude(const FrequencyResponseData& measured) {
  std::vector<Group> groups;
  for (size_t k = 0; k < measured.experiments.size(); ++k) {
    const double a = measured.experiments[k].amplitude.value_or(kNaN);
    auto same = [a](const Group& g) {
      return (std::isnan(a) && std::isnan(g.amplitude)) ||
             std::abs(a - g.amplitude) <= 1e-9 * std::max(std::abs(a), 1.0);
    };
    auto it = std::find_if(groups.begin(), groups.end(), same);
    if (it == groups.end()) {
      groups.push_back(Group{a, {}});
      it = groups.end() - 1;
    }
    it->experiments.push_back(static_cast<int>(k));
  }
  // Stated amplitudes ascending, the unstated group (NaN) last: a strict weak order.
  std::sort(groups.begin(), groups.end(), [](const Group& a, const Group& b) {
    if (std::isnan(a.amplitude) || std::isnan(b.amplitude)) {
      return std::isnan(b.amplitude) && !std::isnan(a.amplitude);
    }
    return a.amplitude < b.amplitude;
  });
  return groups;
}

// Noise of one group: the pooled median spread over the 5 nearest frequencies of the same
// fold, floored at a fraction of the channel's peak; the assumed relative noise without repeats.
void EstimateNoise(const std::vector<std::vector<std::vector<double>>>& spread,
                   const std::vector<int>& fold, int repeats, const DiagnosisOptions& options,
                   int g, Dataset* data) {
  const int n = static_cast<int>(fold.size());
  data->noise[g].assign(n, Eigen::MatrixXd::Zero(data->rows, data->cols));
  for (int r = 0; r < data->rows; ++r) {
    for (int c = 0; c < data->cols; ++c) {
      const int channel = r * data->cols + c;
      double peak = 0.0;
      for (int i = 0; i < n; ++i) peak = std::max(peak, std::abs(data->measured[g][i](r, c)));
      const double floor = std::max(options.noise_floor_fraction * peak, 1e-300);
      for (int i = 0; i < n; ++i) {
        double sigma = options.assumed_noise_relative * std::abs(data->measured[g][i](r, c));
        if (repeats >= 2) {
          std::vector<int> near;
          for (int j = 0; j < n; ++j) {
            if ((fold[j] == kTestFold) == (fold[i] == kTestFold)) near.push_back(j);
          }
          std::sort(near.begin(), near.end(),
                    [i](int a, int b) { return std::abs(a - i) < std::abs(b - i); });
          std::vector<double> pooled;
          for (size_t k = 0; k < near.size() && k < 5; ++k) {
            const auto& d = spread[near[k]][channel];
            pooled.insert(pooled.end(), d.begin(), d.end());
          }
          sigma = Median(pooled) / SpreadToSigma(repeats);
        }
        data->noise[g][i](r, c) = std::max(sigma, floor);
      }
    }
  }
}

// Where every experiment of a group states the standard deviation of its estimate (a response
// estimated from a logged time series), that is the noise: the median over the group's
// experiments, in place of the repeats' spread. Whether it did.
bool UseStatedNoise(const FrequencyResponseData& measured, const std::vector<int>& experiments,
                    int g, Dataset* data) {
  for (int e : experiments) {
    if (measured.experiments[e].standard_deviation.size() != data->omega.size()) return false;
  }
  for (size_t i = 0; i < data->omega.size(); ++i) {
    for (int r = 0; r < data->rows; ++r) {
      for (int c = 0; c < data->cols; ++c) {
        std::vector<double> stated;
        for (int e : experiments) stated.push_back(measured.experiments[e].standard_deviation[i](r, c));
        const double sigma = Median(stated);
        if (std::isfinite(sigma) && sigma > 0.0) data->noise[g][i](r, c) = sigma;
      }
    }
  }
  return true;
}

// The fraction of (frequency, channel) pairs among `frequencies` where consecutive amplitude
// groups differ beyond the gap threshold.
double AmplitudeDependentFraction(const Dataset& data, const std::vector<int>& frequencies,
                                  double threshold) {
  int flagged = 0;
  int total = 0;
  for (size_t g = 0; g + 1 < data.measured.size(); ++g) {
    for (int i : frequencies) {
      for (int r = 0; r < data.rows; ++r) {
        for (int c = 0; c < data.cols; ++c) {
          const double z = Magnitude(data.measured[g][i](r, c) - data.measured[g + 1][i](r, c)) /
                           std::hypot(data.noise[g][i](r, c), data.noise[g + 1][i](r, c));
          flagged += z > threshold ? 1 : 0;
          ++total;
        }
      }
    }
  }
  return total > 0 ? static_cast<double>(flagged) / total : 0.0;
}

std::vector<int> Frequencies(const std::vector<int>& fold, bool training_only) {
  std::vector<int> out;
  for (size_t i = 0; i < fold.size(); ++i) {
    if (!training_only || fold[i] != kTestFold) out.push_back(static_cast<int>(i));
  }
  return out;
}

constexpr double kAmplitudeDependentFraction = 0.2;

}  // namespace

std::vector<int> MakeFolds(int count, SplitMethod method, double holdout, uint64_t seed,
                           int cv_folds) {
  std::vector<bool> test(count, false);
  if (method == SplitMethod::kInterleaved) {
    for (int i = 0; i < count; ++i) test[i] = GoldenPhase(i) < holdout;
  } else if (method == SplitMethod::kBlock) {
    const int blocks = std::clamp(count / 6, 5, 10);
    for (int i = 0; i < count; ++i) test[i] = GoldenPhase(i * blocks / count) < holdout;
  } else {
    std::vector<int> order(count);
    std::iota(order.begin(), order.end(), 0);
    uint64_t state = seed;
    for (int i = count - 1; i > 0; --i) {
      std::swap(order[i], order[SplitMix(state) % static_cast<uint64_t>(i + 1)]);
    }
    const int held = std::max(1, static_cast<int>(std::lround(holdout * count)));
    for (int k = 0; k < held; ++k) test[order[k]] = true;
  }
  std::vector<int> fold(count, kTestFold);
  int trained = 0;
  for (int i = 0; i < count; ++i) {
    if (!test[i]) fold[i] = trained++ % cv_folds;
  }
  return fold;
}

void GroupRepeats(const FrequencyResponseData& measured, const std::vector<int>& fold,
                  const DiagnosisOptions& options, Dataset* data, DiagnosisResult* result) {
  const int n = static_cast<int>(data->omega.size());
  const std::vector<Group> groups = GroupsByAmplitude(measured);
  data->measured.assign(groups.size(), {});
  data->noise.assign(groups.size(), {});
  bool any_repeats = false;
  bool all_stated = true;
  for (size_t g = 0; g < groups.size(); ++g) {
    const int repeats = static_cast<int>(groups[g].experiments.size());
    any_repeats = any_repeats || repeats >= 2;
    data->group_amplitude.push_back(groups[g].amplitude);
    data->measured[g].assign(n, Eigen::MatrixXcd::Zero(data->rows, data->cols));
    std::vector<std::vector<std::vector<double>>> spread(
        n, std::vector<std::vector<double>>(data->rows * data->cols));
    for (int i = 0; i < n; ++i) {
      for (int r = 0; r < data->rows; ++r) {
        for (int c = 0; c < data->cols; ++c) {
          std::vector<cd> values;
          for (int e : groups[g].experiments) {
            values.push_back(measured.experiments[e].response[i](r, c));
          }
          data->measured[g][i](r, c) = Medoid(values, &spread[i][r * data->cols + c]);
        }
      }
    }
    EstimateNoise(spread, fold, repeats, options, static_cast<int>(g), data);
    all_stated = UseStatedNoise(measured, groups[g].experiments, static_cast<int>(g), data) && all_stated;
  }
  result->gap.noise_from_repeats = any_repeats;
  result->gap.amplitude_groups = static_cast<int>(groups.size());
  result->interpretation.push_back(
      all_stated ? "noise per channel and frequency: the standard deviation stated with each "
                   "estimate (a response estimated from a logged run), the median over an "
                   "amplitude group's experiments"
      : any_repeats ? "noise per channel and frequency from the spread of repeated experiments "
                    "about their medoid, pooled over the 5 nearest frequencies of the same fold "
                    "(median, robust to outliers)"
                  : "no repeated experiments: the noise is the assumed relative noise " +
                        std::to_string(options.assumed_noise_relative) +
                        " (option assumed_noise_relative)");
}

ChannelExcess ExcessOf(const Dataset& data,
                       const std::vector<std::vector<Eigen::MatrixXcd>>& values,
                       const std::vector<std::vector<Eigen::MatrixXd>>* margin) {
  const int n = static_cast<int>(data.omega.size());
  ChannelExcess out;
  out.sigma.assign(data.rows * data.cols, std::vector<double>(n, 0.0));
  out.relative.assign(data.rows * data.cols, std::vector<double>(n, 0.0));
  for (int i = 0; i < n; ++i) {
    const Eigen::MatrixXcd& nom = data.nominal_response[i];
    for (int r = 0; r < data.rows; ++r) {
      for (int c = 0; c < data.cols; ++c) {
        const double scale =
            std::max({std::abs(nom(r, c)), 0.01 * nom.cwiseAbs().maxCoeff(), 1e-300});
        const int channel = r * data.cols + c;
        for (size_t g = 0; g < data.measured.size(); ++g) {
          const double sigma = data.noise[g][i](r, c);
          double residual[2];
          const double widened = margin == nullptr ? 0.0 : (*margin)[g][i](r, c);
          ExcessResidual(data.measured[g][i](r, c), values[g][i](r, c),
                         data.allowance[i](r, c) + widened, sigma, data.min_snr, residual);
          const double z = std::hypot(residual[0], residual[1]);
          if (z > out.sigma[channel][i]) {
            out.sigma[channel][i] = z;
            out.relative[channel][i] = z * sigma / scale;
          }
        }
      }
    }
  }
  return out;
}

std::vector<GapBand> FindBands(const std::vector<double>& excess, const std::vector<double>& rel,
                               const std::vector<double>& omega, double threshold,
                               int min_points) {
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

void LocateGap(const Dataset& data, const DiagnosisOptions& options, DiagnosisResult* result) {
  const int n = static_cast<int>(data.omega.size());
  const std::vector<std::vector<Eigen::MatrixXcd>> nominal(data.measured.size(),
                                                           data.nominal_response);
  const ChannelExcess excess = ExcessOf(data, nominal);
  double err_num = 0.0;
  double err_den = 0.0;
  std::vector<bool> any_gap(n, false);
  for (int r = 0; r < data.rows; ++r) {
    for (int c = 0; c < data.cols; ++c) {
      const int channel = r * data.cols + c;
      ChannelGap gap;
      gap.output = r;
      gap.input = c;
      gap.excess_sigma = excess.sigma[channel];
      for (int i = 0; i < n; ++i) {
        const cd nom = data.nominal_response[i](r, c);
        const double scale = std::max(
            {std::abs(nom), 0.01 * data.nominal_response[i].cwiseAbs().maxCoeff(), 1e-300});
        double rel = 0.0;
        double noise_rel = 0.0;
        bool floor_everywhere = true;
        for (size_t g = 0; g < data.measured.size(); ++g) {
          const cd h = data.measured[g][i](r, c);
          const double sigma = data.noise[g][i](r, c);
          floor_everywhere = floor_everywhere && std::abs(h) < options.min_snr * sigma;
          err_num += std::norm(h - nom);
          err_den += std::norm(nom);
          rel = std::max(rel, std::abs(h - nom) / scale);
          noise_rel = std::max(noise_rel, sigma / std::max(std::abs(h), 1e-300));
        }
        gap.relative_error.push_back(rel);
        gap.noise_relative.push_back(noise_rel);
        gap.at_noise_floor.push_back(floor_everywhere);
      }
      gap.bands = FindBands(gap.excess_sigma, excess.relative[channel], data.omega,
                            options.gap_threshold_sigma, options.min_band_points);
      for (const auto& band : gap.bands) {
        for (int i = 0; i < n; ++i) {
          if (data.omega[i] >= band.omega_lo_rad_s && data.omega[i] <= band.omega_hi_rad_s) {
            any_gap[i] = true;
          }
        }
      }
      result->gap.channels.push_back(std::move(gap));
    }
  }
  result->gap.overall_relative_error = err_den > 0.0 ? std::sqrt(err_num / err_den) : 0.0;
  result->gap.frequencies_in_gap =
      static_cast<int>(std::count(any_gap.begin(), any_gap.end(), true));
  if (data.measured.size() >= 2) {
    result->gap.amplitude_dependent_fraction = AmplitudeDependentFraction(
        data, Frequencies(std::vector<int>(n, 0), false), options.gap_threshold_sigma);
    result->gap.amplitude_dependent =
        result->gap.amplitude_dependent_fraction >= kAmplitudeDependentFraction;
  }
}

bool TrainingShowsGap(const Dataset& data, const std::vector<int>& fold,
                      const DiagnosisOptions& options) {
  const std::vector<int> training = Frequencies(fold, true);
  if (data.measured.size() >= 2 &&
      AmplitudeDependentFraction(data, training, options.gap_threshold_sigma) >=
          kAmplitudeDependentFraction) {
    return true;
  }
  const std::vector<std::vector<Eigen::MatrixXcd>> nominal(data.measured.size(),
                                                           data.nominal_response);
  const ChannelExcess excess = ExcessOf(data, nominal);
  for (const auto& channel : excess.sigma) {
    int run = 0;
    for (int i : training) {
      run = channel[i] > options.gap_threshold_sigma ? run + 1 : 0;
      if (run >= options.min_band_points) return true;
    }
  }
  return false;
}

double SmallestAmplitude(const Dataset& data) {
  double smallest = 0.0;
  for (double a : data.group_amplitude) {
    if (std::isfinite(a) && a > 0.0 && (smallest == 0.0 || a < smallest)) smallest = a;
  }
  return smallest;
}

double LargestMotion(const Dataset& data, const std::vector<Point>& train) {
  double largest = 0.0;
  for (const Point& p : train) {
    const double a = data.group_amplitude[p.group];
    if (!(std::isfinite(a) && a > 0.0)) continue;
    const auto& h = data.measured[p.group][p.frequency];
    for (int c = 0; c < std::min(data.rows, data.cols); ++c) {
      const double position = Magnitude(ToPosition(data, c, data.omega[p.frequency]));
      largest = std::max(largest, a * Magnitude(h(c, c)) * position);
    }
  }
  return largest;
}

StartContextFn StartContextFor(const Dataset& data, const Folds& folds) {
  // What depends on the data alone, once; the closure adds what the current model leaves.
  StartContext fixed;
  fixed.omega_min = data.omega.front();
  fixed.omega_max = data.omega.back();
  fixed.min_amplitude = SmallestAmplitude(data) > 0.0 ? SmallestAmplitude(data) : 1.0;
  std::vector<double> sizes;
  std::vector<double> rates;
  for (const Point& p : folds.train) {
    if (p.group != 0) continue;
    for (int c = 0; c < std::min(data.rows, data.cols); ++c) {
      const double size = fixed.min_amplitude * Magnitude(data.measured[0][p.frequency](c, c)) *
                          Magnitude(ToPosition(data, c, data.omega[p.frequency]));
      sizes.push_back(size);
      rates.push_back(size * data.omega[p.frequency]);
    }
  }
  if (!sizes.empty()) {
    fixed.output_scale = std::max(Median(sizes), 1e-300);
    fixed.velocity_scale = std::max(Median(rates), 1e-300);
  }
  return [&data, &folds, fixed](const Model& model, const std::vector<double>& theta) {
    StartContext context = fixed;
    std::vector<SmallMatrix> values;
    if (!model.Evaluate(theta.data(), folds.train, &values)) return context;
    // Per training frequency: the excess (noise units) and the log-magnitude ratio of the
    // channel where the excess is largest.
    const int n = static_cast<int>(data.omega.size());
    std::vector<double> excess(n, -1.0);
    std::vector<double> log_ratio(n, 0.0);
    for (size_t k = 0; k < folds.train.size(); ++k) {
      const Point& p = folds.train[k];
      for (int r = 0; r < data.rows; ++r) {
        for (int c = 0; c < data.cols; ++c) {
          double residual[2];
          const cd h = data.measured[p.group][p.frequency](r, c);
          ExcessResidual(h, values[k](r, c), data.allowance[p.frequency](r, c),
                         data.noise[p.group][p.frequency](r, c), data.min_snr, residual);
          const double z = std::hypot(residual[0], residual[1]);
          if (z > excess[p.frequency]) {
            excess[p.frequency] = z;
            log_ratio[p.frequency] =
                std::log(std::max(std::abs(h), 1e-300) / std::max(std::abs(values[k](r, c)), 1e-300));
          }
        }
      }
    }
    // Local maxima of the excess, the largest first, then the peak and the dip of the ratio.
    std::vector<std::pair<double, double>> features;
    std::vector<int> trained;
    for (int i = 0; i < n; ++i) {
      if (excess[i] >= 0.0) trained.push_back(i);
    }
    for (size_t k = 0; k < trained.size(); ++k) {
      const double e = excess[trained[k]];
      const bool left = k == 0 || e >= excess[trained[k - 1]];
      const bool right = k + 1 == trained.size() || e >= excess[trained[k + 1]];
      if (left && right && e > 1.0) features.push_back({e, data.omega[trained[k]]});
    }
    std::sort(features.begin(), features.end(), std::greater<>());
    for (const auto& f : features) context.feature_frequencies.push_back(f.second);
    if (!trained.empty()) {
      auto peak = std::max_element(trained.begin(), trained.end(),
                                   [&](int a, int b) { return log_ratio[a] < log_ratio[b]; });
      auto dip = std::min_element(trained.begin(), trained.end(),
                                  [&](int a, int b) { return log_ratio[a] < log_ratio[b]; });
      context.feature_frequencies.insert(context.feature_frequencies.begin(),
                                         {data.omega[*peak], data.omega[*dip]});
    }
    return context;
  };
}

}  // namespace rdesign::diagnosis::internal
