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

// a / b without the C99 rules' scaling and infinity cases (__divdc3; values here are far from
// overflow, and a zero b gives a non-finite result as it should).
inline cd Quotient(cd a, cd b) { return a * std::conj(b) / std::norm(b); }

}  // namespace rdesign::diagnosis::internal
