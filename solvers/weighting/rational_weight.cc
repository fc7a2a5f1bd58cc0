// RationalWeight: evaluation, enclosures on frequency intervals, cancellation removal, W_tm.
//
// Each real root r contributes |jw - r|^2 = u + r^2 (u = w^2), each conjugate pair
// (m2 - u)^2 + d2 u with m2 = |r|^2, d2 = 4 Re(r)^2: monotone, or convex in u, so its extremes
// on an interval are exact (the end points, or the vertex of the parabola). For the tail at
// infinity the same factors divided by u^degree are functions of v = 1/u of the same kind.
#include <algorithm>
#include <cmath>
#include <limits>

#include "rdesign/weighting/wc.h"
#include "weighting/wc_internal.h"

namespace rdesign::weighting {
namespace internal {

std::vector<Factor> Factors(const std::vector<std::complex<double>>& roots) {
  std::vector<Factor> factors;
  for (const std::complex<double>& r : roots) {
    if (IsReal(r)) {
      factors.push_back({false, r.real() * r.real(), 0.0});
    } else if (r.imag() > 0.0) {
      factors.push_back({true, std::norm(r), 4.0 * r.real() * r.real()});
    }
  }
  return factors;
}

bool IsReal(const std::complex<double>& r) { return std::abs(r.imag()) <= 1e-12 * std::abs(r); }

double Factor::At(double u) const { return pair ? (m2 - u) * (m2 - u) + d2 * u : u + m2; }

double Factor::AtReversed(double v) const {
  return pair ? (m2 * v - 1.0) * (m2 * v - 1.0) + d2 * v : 1.0 + m2 * v;
}

std::pair<double, double> Factor::Enclose(double u_lo, double u_hi) const {
  const double a = At(u_lo), b = At(u_hi);
  if (!pair) return {a, b};
  const double vertex = std::clamp(m2 - 0.5 * d2, u_lo, u_hi);
  return {std::min({a, b, At(vertex)}), std::max(a, b)};
}

std::pair<double, double> Factor::EncloseReversed(double v_lo, double v_hi) const {
  const double a = AtReversed(v_lo), b = AtReversed(v_hi);
  if (!pair) return {a, b};
  const double vertex = std::clamp((2.0 * m2 - d2) / (2.0 * m2 * m2), v_lo, v_hi);
  return {std::min({a, b, AtReversed(vertex)}), std::max(a, b)};
}

}  // namespace internal

namespace {

using internal::Factor;
using internal::FactoredWeight;
using internal::Factors;

int Degree(const std::vector<std::complex<double>>& roots) {
  return static_cast<int>(roots.size());
}

int Degree(const std::vector<Factor>& factors) {
  int degree = 0;
  for (const Factor& f : factors) degree += f.pair ? 2 : 1;
  return degree;
}

// Multiplies [lo, hi] by the enclosure [a, b] of a positive factor (or divides by it).
void Times(std::pair<double, double> factor, double* lo, double* hi) {
  *lo *= factor.first;
  *hi *= factor.second;
}
void Over(std::pair<double, double> factor, double* lo, double* hi) {
  *lo /= factor.second;
  *hi /= factor.first;
}

// (u + z2) / (u + p2) at u (u = inf: 1).
double PairRatio(double z2, double p2, double u) {
  return std::isinf(u) ? 1.0 : (u + z2) / (u + p2);
}

}  // namespace

namespace internal {

FactoredWeight::FactoredWeight(const RationalWeight& weight)
    : gain(weight.gain), integrators(weight.integrators) {
  std::vector<double> real_zeros, real_poles(static_cast<size_t>(weight.integrators), 0.0);
  std::vector<Factor> zero_sections, pole_sections;
  for (const Factor& f : Factors(weight.zeros)) {
    if (f.pair)
      zero_sections.push_back(f);
    else
      real_zeros.push_back(f.m2);
  }
  for (const Factor& f : Factors(weight.poles)) {
    if (f.pair)
      pole_sections.push_back(f);
    else
      real_poles.push_back(f.m2);
  }
  std::sort(real_zeros.begin(), real_zeros.end());
  std::sort(real_poles.begin(), real_poles.end());
  const size_t reals = std::min(real_zeros.size(), real_poles.size());
  for (size_t k = 0; k < reals; ++k) real_pairs.emplace_back(real_zeros[k], real_poles[k]);
  for (size_t k = reals; k < real_zeros.size(); ++k) zeros.push_back({false, real_zeros[k], 0.0});
  for (size_t k = reals; k < real_poles.size(); ++k) {
    if (real_poles[k] == 0.0) {
      ++free_integrators;
    } else {
      poles.push_back({false, real_poles[k], 0.0});
    }
  }
  auto by_size = [](const Factor& a, const Factor& b) { return a.m2 < b.m2; };
  std::sort(zero_sections.begin(), zero_sections.end(), by_size);
  std::sort(pole_sections.begin(), pole_sections.end(), by_size);
  const size_t sections = std::min(zero_sections.size(), pole_sections.size());
  for (size_t k = 0; k < sections; ++k)
    section_pairs.emplace_back(zero_sections[k], pole_sections[k]);
  zeros.insert(zeros.end(), zero_sections.begin() + sections, zero_sections.end());
  poles.insert(poles.end(), pole_sections.begin() + sections, pole_sections.end());
  excess = Degree(zeros) - Degree(poles) - free_integrators;
}

std::pair<double, double> FactoredWeight::Enclose(double wa, double wb) const {
  const double ua = wa * wa, ub = wb * wb;
  const bool finite = !std::isinf(wb);
  const double va = finite ? 1.0 / ub : 0.0, vb = 1.0 / ua;
  double lo = gain * gain, hi = lo;
  for (const auto& [z2, p2] : real_pairs) {
    const double a = PairRatio(z2, p2, ua), b = PairRatio(z2, p2, ub);
    Times({std::min(a, b), std::max(a, b)}, &lo, &hi);
  }
  for (const auto& [z, p] : section_pairs) {
    // Both degree 2: the ratio is the same in u and in v = 1/u; take the tighter.
    const auto zv = z.EncloseReversed(va, vb), pv = p.EncloseReversed(va, vb);
    double r_lo = zv.first / pv.second, r_hi = zv.second / pv.first;
    if (finite) {
      const auto zu = z.Enclose(ua, ub), pu = p.Enclose(ua, ub);
      r_lo = std::max(r_lo, zu.first / pu.second);
      r_hi = std::min(r_hi, zu.second / pu.first);
    }
    Times({r_lo, r_hi}, &lo, &hi);
  }
  // The rest: in v (times u^excess), and in u where the interval is finite.
  double v_lo = 1.0, v_hi = 1.0;
  for (const Factor& f : zeros) Times(f.EncloseReversed(va, vb), &v_lo, &v_hi);
  for (const Factor& f : poles) Over(f.EncloseReversed(va, vb), &v_lo, &v_hi);
  if (excess != 0) {
    const double at_a = std::pow(ua, excess),
                 at_b = std::isinf(ub) ? (excess > 0 ? ub : 0.0) : std::pow(ub, excess);
    Times({std::min(at_a, at_b), std::max(at_a, at_b)}, &v_lo, &v_hi);
  }
  if (finite) {
    double u_lo = 1.0, u_hi = 1.0;
    for (const Factor& f : zeros) Times(f.Enclose(ua, ub), &u_lo, &u_hi);
    for (const Factor& f : poles) Over(f.Enclose(ua, ub), &u_lo, &u_hi);
    for (int k = 0; k < free_integrators; ++k) Over({ua, ub}, &u_lo, &u_hi);
    v_lo = std::max(v_lo, u_lo);
    v_hi = std::min(v_hi, u_hi);
  }
  Times({v_lo, v_hi}, &lo, &hi);
  return {std::sqrt(lo), std::sqrt(hi)};
}

std::pair<double, double> FactoredWeight::EncloseScaled(double wa, double wb) const {
  // w^I |W|: the poles at s = 0 drop out; a pair with one becomes its zero's factor u + z^2.
  const double ua = wa * wa, ub = wb * wb;
  double lo = gain * gain, hi = lo;
  for (const auto& [z2, p2] : real_pairs) {
    if (p2 == 0.0) {
      Times({ua + z2, ub + z2}, &lo, &hi);
    } else {
      const double a = PairRatio(z2, p2, ua), b = PairRatio(z2, p2, ub);
      Times({std::min(a, b), std::max(a, b)}, &lo, &hi);
    }
  }
  for (const auto& [z, p] : section_pairs) {
    const auto zu = z.Enclose(ua, ub), pu = p.Enclose(ua, ub);
    Times({zu.first / pu.second, zu.second / pu.first}, &lo, &hi);
  }
  for (const Factor& f : zeros) Times(f.Enclose(ua, ub), &lo, &hi);
  for (const Factor& f : poles) Over(f.Enclose(ua, ub), &lo, &hi);
  return {std::sqrt(lo), std::sqrt(hi)};
}

}  // namespace internal

std::complex<double> RationalWeight::At(double omega) const {
  const std::complex<double> s(0.0, omega);
  std::complex<double> value = gain;
  for (const auto& z : zeros) value *= s - z;
  for (const auto& p : poles) value /= s - p;
  for (int k = 0; k < integrators; ++k) value /= s;
  return value;
}

double RationalWeight::Magnitude(double omega) const {
  // |jw - r|^2 = Re(r)^2 + (w - Im r)^2, multiplied and divided in turn to stay in range.
  double squared = gain * gain;
  const size_t n = std::max(zeros.size(), poles.size());
  for (size_t k = 0; k < n; ++k) {
    if (k < zeros.size()) squared *= std::norm(std::complex<double>(0.0, omega) - zeros[k]);
    if (k < poles.size()) squared /= std::norm(std::complex<double>(0.0, omega) - poles[k]);
  }
  double magnitude = std::sqrt(squared);
  for (int k = 0; k < integrators; ++k) magnitude /= omega;
  return magnitude;
}

TransferFunction RationalWeight::ToTransferFunction() const {
  Polynomial den = DenominatorWithoutIntegrators();
  for (int k = 0; k < integrators; ++k) den = den * Polynomial(std::vector<double>{1.0, 0.0});
  return TransferFunction(Polynomial::FromRoots(zeros) * gain, den);
}

Polynomial RationalWeight::DenominatorWithoutIntegrators() const {
  return Polynomial::FromRoots(poles);
}

double RationalWeight::LowFrequencyLimit() const {
  double value = gain;
  for (const auto& z : zeros) value *= std::abs(z);
  for (const auto& p : poles) value /= std::abs(p);
  return value;
}

double RationalWeight::HighFrequencyLimit() const {
  const int excess = Degree(zeros) - Degree(poles) - integrators;
  if (excess < 0) return 0.0;
  return excess == 0 ? gain : std::numeric_limits<double>::infinity();
}

std::pair<double, double> EncloseMagnitude(const RationalWeight& weight, double wa, double wb) {
  return FactoredWeight(weight).Enclose(wa, wb);
}

int RemoveCancellingPairs(double tolerance, RationalWeight* weight) {
  int removed = 0;
  for (bool found = true; found;) {
    found = false;
    for (size_t i = 0; i < weight->zeros.size() && !found; ++i) {
      const std::complex<double> z = weight->zeros[i];
      if (z.imag() < 0.0) continue;  // a pair is handled through its upper member
      for (size_t j = 0; j < weight->poles.size() && !found; ++j) {
        const std::complex<double> p = weight->poles[j];
        if (p.imag() < 0.0 || internal::IsReal(z) != internal::IsReal(p)) continue;
        if (std::abs(z - p) > tolerance * std::abs(p.real())) continue;
        auto erase = [](std::vector<std::complex<double>>& roots, std::complex<double> r) {
          auto it = std::find(roots.begin(), roots.end(), r);
          if (it != roots.end()) roots.erase(it);
          if (!internal::IsReal(r)) {
            // The conjugate, nearest match (it need not be bit-equal).
            auto conj = std::min_element(roots.begin(), roots.end(), [&](auto a, auto b) {
              return std::abs(a - std::conj(r)) < std::abs(b - std::conj(r));
            });
            if (conj != roots.end()) roots.erase(conj);
          }
        };
        erase(weight->zeros, z);
        erase(weight->poles, p);
        ++removed;
        found = true;
      }
    }
  }
  return removed;
}

TransferMatrix MakeWtm(const RationalWeight& wc, double c1, double c2, const TransferMatrix& g0) {
  // p(s) = c1 s^2 + c2 s; W_c's pole at s = 0 takes its factor s away exactly.
  const Polynomial shaping = wc.integrators > 0 ? Polynomial(std::vector<double>{c1, c2})
                                                : Polynomial(std::vector<double>{c1, c2, 0.0});
  const Polynomial num = Polynomial::FromRoots(wc.zeros) * wc.gain;
  const Polynomial den = wc.DenominatorWithoutIntegrators();
  TransferMatrix wtm(2, 2);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      // Row r of G_F0 = [[0, 1], [1, 0]] G0 is row 1 - r of G0.
      const TransferFunction& g = g0.at(1 - r, c);
      wtm.at(r, c) = TransferFunction(num * shaping * g.num(), den * g.den());
    }
  }
  return wtm;
}

}  // namespace rdesign::weighting
