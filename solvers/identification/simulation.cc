#include "rdesign/identification/simulation.h"

#include <cmath>
#include <limits>
#include <string>

#include "identification/fft.h"

namespace rdesign::identification {

StatusOr<Eigen::MatrixXd> SimulateLinear(
    const std::function<Eigen::MatrixXcd(double omega)>& response, const Eigen::MatrixXd& u,
    double sample_time_s, LinearSimulation mode) {
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) {
    return InvalidArgument("sample_time_s", "must be a finite number > 0");
  }
  if (u.rows() < 1 || u.cols() < 1) return InvalidArgument("u", "needs samples and inputs");
  if (!u.allFinite()) return InvalidArgument("u", "must hold finite numbers");
  const Eigen::Index n = u.rows();
  const Eigen::Index length =
      mode == LinearSimulation::kPeriodicSteadyState ? n : internal::NextFastLength(2 * n);
  internal::Dft dft;
  Eigen::MatrixXcd uk(length, u.cols());
  for (Eigen::Index j = 0; j < u.cols(); ++j) uk.col(j) = dft.ForwardReal(u.col(j), length);
  Eigen::Index outputs = -1;
  Eigen::MatrixXcd yk;
  for (Eigen::Index k = 0; 2 * k <= length; ++k) {
    const double omega = 2.0 * M_PI * k / (length * sample_time_s);
    const Eigen::MatrixXcd h = response(omega);
    if (outputs < 0) {
      outputs = h.rows();
      if (outputs < 1 || h.cols() != u.cols()) {
        return InvalidArgument("response", "is " + std::to_string(h.rows()) + " x " +
                                               std::to_string(h.cols()) + " for " +
                                               std::to_string(u.cols()) + " input(s)");
      }
      yk = Eigen::MatrixXcd::Zero(length, outputs);
    }
    if (h.rows() != outputs || h.cols() != u.cols()) {
      return InvalidArgument("response", "changes size at " + std::to_string(omega) + " rad/s");
    }
    if (!h.allFinite()) {
      // A pole at 0 rad/s: a zero-mean periodic input leaves the output's mean undetermined,
      // taken as 0; from rest, or with a mean, the output grows without bound.
      const bool zero_mean = uk.row(0).norm() <= 1e-12 * std::sqrt(static_cast<double>(n)) * u.norm();
      if (k == 0 && mode == LinearSimulation::kPeriodicSteadyState && zero_mean) continue;
      return InvalidArgument("response", "is not finite at " + std::to_string(omega) +
                                             " rad/s" + (k == 0 ? " (a pole at 0: simulate a zero-mean "
                                                                  "periodic input in periodic steady state)"
                                                                : ""));
    }
    const Eigen::VectorXcd y = h * uk.row(k).transpose();
    yk.row(k) = y.transpose();
    if (k > 0 && 2 * k < length) yk.row(length - k) = y.conjugate().transpose();
  }
  Eigen::MatrixXd out(n, outputs);
  for (Eigen::Index i = 0; i < outputs; ++i) out.col(i) = dft.Inverse(yk.col(i)).real().head(n);
  return out;
}

double Nrmse(const Eigen::VectorXd& measured, const Eigen::VectorXd& simulated) {
  if (measured.size() != simulated.size() || measured.size() == 0) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double spread = (measured.array() - measured.mean()).matrix().norm();
  if (!(spread > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return 100.0 * (1.0 - (measured - simulated).norm() / spread);
}

Eigen::VectorXd NrmsePerColumn(const Eigen::MatrixXd& measured, const Eigen::MatrixXd& simulated) {
  Eigen::VectorXd out = Eigen::VectorXd::Constant(measured.cols(), std::numeric_limits<double>::quiet_NaN());
  if (measured.rows() != simulated.rows() || measured.cols() != simulated.cols()) return out;
  for (Eigen::Index c = 0; c < measured.cols(); ++c) out[c] = Nrmse(Eigen::VectorXd(measured.col(c)), Eigen::VectorXd(simulated.col(c)));
  return out;
}

}  // namespace rdesign::identification
