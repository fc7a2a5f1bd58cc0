// Internal: stack-allocated complex matrices for the per-frequency model values, so that
// evaluating a model allocates nothing per point.
#pragma once

#include <Eigen/Core>
#include <complex>

#include "rdesign/diagnosis/diagnosis.h"

namespace rdesign::diagnosis::internal {

using cd = std::complex<double>;
using SmallMatrix = Eigen::Matrix<cd, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxChannels, kMaxChannels>;
using SmallVector = Eigen::Matrix<cd, Eigen::Dynamic, 1, 0, kMaxChannels, 1>;
using SmallReals = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxChannels, 1>;

// |z| without hypot's care for overflow (values here are far from it).
inline double Magnitude(cd z) { return std::sqrt(std::norm(z)); }

}  // namespace rdesign::diagnosis::internal
