// Period detection: the mismatch e(P) = sum (x[k + P] - x[k])^2 / sum (x[k + P]^2 + x[k]^2)
// over k < N - P, summed over inputs, for every lag from one zero-padded transform (the
// autocorrelation) and prefix sums of x^2.
#include <algorithm>
#include <cmath>

#include "identification/estimation_internal.h"

namespace rdesign::identification::internal {
namespace {

// e(P) for P = 0 .. max_lag of the mean-removed columns of `u`.
std::vector<double> MismatchCurve(const Eigen::MatrixXd& centred, int max_lag, Dft& dft) {
  const Eigen::Index n = centred.rows();
  const Eigen::Index length = NextFastLength(2 * n);
  std::vector<double> numerator(max_lag + 1, 0.0);
  std::vector<double> denominator(max_lag + 1, 0.0);
  for (Eigen::Index c = 0; c < centred.cols(); ++c) {
    const Eigen::VectorXcd spectrum = dft.ForwardReal(centred.col(c), length);
    const Eigen::VectorXcd correlation = dft.Inverse(spectrum.cwiseAbs2().cast<std::complex<double>>());
    std::vector<double> prefix(n + 1, 0.0);  // prefix[k] = sum_{j < k} x[j]^2
    for (Eigen::Index k = 0; k < n; ++k) prefix[k + 1] = prefix[k] + centred(k, c) * centred(k, c);
    for (int lag = 0; lag <= max_lag; ++lag) {
      const double head = prefix[n - lag];               // sum_{k < N - P} x[k]^2
      const double tail = prefix[n] - prefix[lag];       // sum_{k >= P} x[k]^2
      numerator[lag] += head + tail - 2.0 * correlation[lag].real();
      denominator[lag] += head + tail;
    }
  }
  std::vector<double> e(max_lag + 1, 1.0);
  for (int lag = 0; lag <= max_lag; ++lag) {
    if (denominator[lag] > 0.0) e[lag] = std::max(0.0, numerator[lag]) / denominator[lag];
  }
  return e;
}

}  // namespace

double PeriodMismatch(const Eigen::MatrixXd& u, int period) {
  const Eigen::Index n = u.rows();
  if (period <= 0 || period >= n) return 1.0;
  Eigen::MatrixXd centred = u;
  RemoveMean(centred);
  const Eigen::Index overlap = n - period;
  const double numerator =
      (centred.bottomRows(overlap) - centred.topRows(overlap)).squaredNorm();
  const double denominator =
      centred.bottomRows(overlap).squaredNorm() + centred.topRows(overlap).squaredNorm();
  return denominator > 0.0 ? numerator / denominator : 1.0;
}

PeriodSearch DetectPeriod(const Eigen::MatrixXd& u, double tolerance, Dft& dft) {
  PeriodSearch search;
  const int max_lag = static_cast<int>(u.rows() / 2);
  if (max_lag < 2) return search;
  Eigen::MatrixXd centred = u;
  RemoveMean(centred);
  const std::vector<double> e = MismatchCurve(centred, std::min<int>(max_lag + 1, u.rows() - 1), dft);
  const auto last = [&](int lag) { return lag + 1 >= static_cast<int>(e.size()); };
  for (int lag = 2; lag <= max_lag; ++lag) {
    search.mismatch = std::min(search.mismatch, e[lag]);
    const bool local_minimum = e[lag] <= e[lag - 1] && (last(lag) || e[lag] <= e[lag + 1]);
    if (local_minimum && e[lag] <= tolerance) {
      // The curve is exact only to the transform's rounding: report the direct value.
      search.period = lag;
      search.mismatch = PeriodMismatch(u, lag);
      return search;
    }
  }
  // A signal with only odd harmonics of its period (an odd multisine, the DaISy sweep) changes
  // sign every half period: one period of it is two realisations of the odd lines.
  for (int lag = 2; lag <= max_lag; ++lag) {
    const bool local_maximum = e[lag] >= e[lag - 1] && (last(lag) || e[lag] >= e[lag + 1]);
    if (local_maximum && 2.0 - e[lag] <= tolerance) {
      search.period = 2 * lag;
      search.antiperiodic = true;
      search.mismatch = 2.0 - PeriodMismatch(u, lag);
      return search;
    }
  }
  return search;
}

}  // namespace rdesign::identification::internal

namespace rdesign::identification {

int DetectInputPeriod(const Eigen::MatrixXd& u, double tolerance) {
  internal::Dft dft;
  return internal::DetectPeriod(u, tolerance, dft).period;
}

}  // namespace rdesign::identification
