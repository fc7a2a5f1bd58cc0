// f(w) = 1 + b' sigma_max(Q(jw)) / |p(jw)|, p(s) = c1 s^2 + c2 s, and its enclosures.
//
// On an interval around w_m, Q(jw) - Q(jw_m) = -(w^2 - w_m^2) Q2 + j (w - w_m) Q1, so
// sigma_max(Q(jw)) is within |w^2 - w_m^2| |Q2| + |w - w_m| |Q1| of sigma_max(Q(jw_m))
// (spectral norms), and |p(jw)| = w sqrt(c1^2 w^2 + c2^2) is increasing. In t = 1/w the same
// holds for Q(jw) / w^2 = -Q2 + j t Q1 + t^2 Q0 and p(jw) / w^2 = -c1 + j c2 t, which is the
// tight form at high frequencies (where both grow like w^2 and their ratio is nearly constant);
// in between, Q(jw) / (jw) over |p(jw)| / w is the tight form; each enclosure takes the
// tightest.
#include <algorithm>
#include <cmath>

#include "rdesign/weighting/wc.h"
#include "rdesign/weighting/weighting.h"

namespace rdesign::weighting {
namespace {

double SpectralNorm(const Eigen::Matrix2d& a) { return SigmaMax2(a.cast<std::complex<double>>()); }

// sigma_max of re + j im.
double SigmaOf(const Eigen::Matrix2d& re, const Eigen::Matrix2d& im) {
  Eigen::Matrix2cd m;
  m.real() = re;
  m.imag() = im;
  return SigmaMax2(m);
}

Polynomial Entry(const stewart::InverseSpeedPolynomial& q, int r, int c) {
  return Polynomial(std::vector<double>{q.q2(r, c), q.q1(r, c), q.q0(r, c)});
}

}  // namespace

WcTarget::WcTarget(double b_prime, double c1, double c2, const stewart::InverseSpeedPolynomial& q)
    : b_prime_(b_prime),
      c1_(c1),
      c2_(c2),
      q_(q),
      sigma_q0_(SpectralNorm(q.q0)),
      sigma_q1_(SpectralNorm(q.q1)),
      sigma_q2_(SpectralNorm(q.q2)) {}

double WcTarget::At(double omega) const {
  return 1.0 + b_prime_ * SigmaMax2(q_.At(omega)) /
                   (omega * std::sqrt(c1_ * c1_ * omega * omega + c2_ * c2_));
}

std::pair<double, double> WcTarget::EncloseSigma(double wa, double wb) const {
  const double wm = 0.5 * (wa + wb);
  const double sm = SigmaMax2(q_.At(wm));
  const double d =
      std::max(wb * wb - wm * wm, wm * wm - wa * wa) * sigma_q2_ + 0.5 * (wb - wa) * sigma_q1_;
  return {std::max(0.0, sm - d), sm + d};
}

std::pair<double, double> WcTarget::Enclose(double wa, double wb) const {
  // g = sigma_max(Q(jw)) / |p(jw)| in the t-form, t in [1/wb, 1/wa] ...
  const double ta = std::isinf(wb) ? 0.0 : 1.0 / wb, tb = 1.0 / wa, tm = 0.5 * (ta + tb);
  const double st = SigmaOf(tm * tm * q_.q0 - q_.q2, tm * q_.q1);
  const double dt =
      0.5 * (tb - ta) * sigma_q1_ + std::max(tb * tb - tm * tm, tm * tm - ta * ta) * sigma_q0_;
  auto pt = [&](double t) { return std::sqrt(c1_ * c1_ + c2_ * c2_ * t * t); };
  double lo = std::max(0.0, st - dt) / pt(tb);
  double hi = (st + dt) / pt(ta);
  if (!std::isinf(wb)) {
    // ... in the s-form ...
    const auto [s_lo, s_hi] = EncloseSigma(wa, wb);
    auto p = [&](double w) { return w * std::sqrt(c1_ * c1_ * w * w + c2_ * c2_); };
    lo = std::max(lo, s_lo / p(wb));
    hi = std::min(hi, s_hi / p(wa));
    // ... and divided by jw, Q(jw) / (jw) = Q1 + j (w Q2 - Q0 / w) over |p(jw)| / w: the tight
    // form in the band, where the s terms dominate both.
    const double wm = std::sqrt(wa * wb);
    const double sm = SigmaOf(q_.q1, wm * q_.q2 - q_.q0 / wm);
    const double d = std::max(wb - wm, wm - wa) * sigma_q2_ +
                     std::max(1.0 / wa - 1.0 / wm, 1.0 / wm - 1.0 / wb) * sigma_q0_;
    auto pw = [&](double w) { return std::hypot(c1_ * w, c2_); };
    lo = std::max(lo, std::max(0.0, sm - d) / pw(wb));
    hi = std::min(hi, (sm + d) / pw(wa));
  }
  return {1.0 + b_prime_ * lo, 1.0 + b_prime_ * hi};
}

std::pair<double, double> WcTarget::EncloseScaled(double wa, double wb) const {
  // w f(w) = w + b' sigma_max(Q(jw)) / |c2 + j c1 w|.
  const auto [s_lo, s_hi] = EncloseSigma(wa, wb);
  return {wa + b_prime_ * s_lo / std::hypot(c2_, c1_ * wb),
          wb + b_prime_ * s_hi / std::hypot(c2_, c1_ * wa)};
}

double WcTarget::LowFrequencyLimit() const { return b_prime_ * sigma_q0_ / c2_; }

double WcTarget::HighFrequencyLimit() const { return 1.0 + b_prime_ * sigma_q2_ / c1_; }

std::vector<double> WcTarget::CornerFrequencies() const {
  std::vector<double> corners = {c2_ / c1_, LowFrequencyLimit()};
  const Polynomial det = Entry(q_, 0, 0) * Entry(q_, 1, 1) - Entry(q_, 0, 1) * Entry(q_, 1, 0);
  for (const std::complex<double>& root : det.Roots()) {
    if (std::abs(root) > 0.0 && std::isfinite(std::abs(root))) corners.push_back(std::abs(root));
  }
  return corners;
}

}  // namespace rdesign::weighting
