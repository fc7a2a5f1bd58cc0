#include "identification/estimation_internal.h"

namespace rdesign::identification::internal {

void RemoveMean(Eigen::Ref<Eigen::MatrixXd> x) {
  x.rowwise() -= x.colwise().mean();
}

void RemoveLine(Eigen::Ref<Eigen::MatrixXd> x) {
  const Eigen::Index n = x.rows();
  if (n < 2) return RemoveMean(x);
  // Centred abscissa: the slope and the mean separate.
  const Eigen::VectorXd t =
      Eigen::VectorXd::LinSpaced(n, 0.0, static_cast<double>(n - 1)).array() - 0.5 * (n - 1);
  const double tt = t.squaredNorm();
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    const double mean = x.col(c).mean();
    const double slope = t.dot(x.col(c)) / tt;
    x.col(c).array() -= mean + slope * t.array();
  }
}

void RemovePeriodicRamp(Eigen::Ref<Eigen::MatrixXd> x, int period) {
  const Eigen::Index periods = x.rows() / period;
  if (periods < 2) return;
  const Eigen::VectorXd t =
      Eigen::VectorXd::LinSpaced(x.rows(), 0.0, static_cast<double>(x.rows() - 1));
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    const double first = x.col(c).head(period).mean();
    const double last = x.col(c).segment((periods - 1) * period, period).mean();
    const double slope = (last - first) / static_cast<double>((periods - 1) * period);
    x.col(c) -= slope * t;
  }
}

}  // namespace rdesign::identification::internal
