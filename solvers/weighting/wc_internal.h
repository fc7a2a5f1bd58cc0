// Internals of the W_c fits and proof shared between their files (not part of the API).
#pragma once

#include <complex>
#include <utility>
#include <vector>

#include "rdesign/weighting/wc.h"

namespace rdesign::weighting::internal {

// A real root r (|jw - r|^2 = u + m2, m2 = r^2) or a conjugate pair (|jw - r|^2 |jw - conj r|^2
// = (m2 - u)^2 + d2 u, m2 = |r|^2, d2 = 4 Re(r)^2), u = w^2. "Reversed": divided by u^degree,
// as a function of v = 1/u (1 + m2 v, or (m2 v - 1)^2 + d2 v).
struct Factor {
  bool pair = false;
  double m2 = 0.0;
  double d2 = 0.0;
  double At(double u) const;
  double AtReversed(double v) const;
  // Exact minimum and maximum on [lo, hi].
  std::pair<double, double> Enclose(double u_lo, double u_hi) const;
  std::pair<double, double> EncloseReversed(double v_lo, double v_hi) const;
};

bool IsReal(const std::complex<double>& r);
// One factor per real root and per conjugate pair (through its member with Im > 0).
std::vector<Factor> Factors(const std::vector<std::complex<double>>& roots);

// A RationalWeight as its factors, built once for the many enclosures of a proof. Real zeros
// are paired with real poles (and the poles at s = 0) in order of magnitude: each pair
// (u + z^2) / (u + p^2) is monotone in u, so its enclosure is exact and, where the pair is flat,
// tight (enclosing zeros and poles apart would add up their separate variations). Complex
// sections are paired with complex sections; what is left is enclosed factor by factor.
struct FactoredWeight {
  explicit FactoredWeight(const RationalWeight& weight);
  double gain;
  int integrators;
  std::vector<std::pair<double, double>> real_pairs;  // (z^2, p^2), p^2 = 0 for a pole at 0
  std::vector<std::pair<Factor, Factor>> section_pairs;
  std::vector<Factor> zeros, poles;  // unpaired
  int free_integrators = 0;          // unpaired poles at s = 0
  int excess = 0;  // degree of the unpaired zeros - that of the unpaired poles (s = 0 included)
  // |W| on [wa, wb], 0 < wa <= wb <= inf.
  std::pair<double, double> Enclose(double wa, double wb) const;
  // w^I |W| on [wa, wb], 0 <= wa <= wb < inf.
  std::pair<double, double> EncloseScaled(double wa, double wb) const;
};
}  // namespace rdesign::weighting::internal
