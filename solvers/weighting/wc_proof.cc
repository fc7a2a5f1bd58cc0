// The certified range of |W(jw)| / f(w) over (0, inf): a branch and bound over log-frequency
// intervals between two tails that are bounded from the coefficients.
//
// An interval whose enclosure [lo, hi] of the ratio satisfies lo >= m (1 - tol) and
// hi <= M (1 + tol), with m and M the smallest and largest ratios evaluated at points so far, is
// a leaf; otherwise it is halved (in log w). m only falls and M only rises as points are
// added, so a leaf stays a leaf, and at the end min(lo) over the leaves and tails is a lower
// bound of the true minimum within a factor (1 - tol) of it (the same for the maximum).
#include <algorithm>
#include <cmath>
#include <limits>

#include "rdesign/weighting/wc.h"
#include "weighting/wc_internal.h"

namespace rdesign::weighting {
namespace {

constexpr int kMaxTailDecades = 12;

struct Interval {
  double a, b;
  int depth;
};

class RatioProver {
 public:
  RatioProver(const RationalWeight& weight, const WcTarget& target, const WcProofOptions& options)
      : rational_(weight),
        weight_(weight),
        target_(target),
        tol_(options.tolerance),
        options_(options) {}

  WcProof Run(double start_low, double start_high);

 private:
  void See(double ratio, double omega) {
    if (ratio < proof_.ratio_min_seen) {
      proof_.ratio_min_seen = ratio;
      proof_.frequency_of_min = omega;
    }
    max_seen_ = std::max(max_seen_, ratio);
  }
  void SeePoint(double omega) { See(rational_.Magnitude(omega) / target_.At(omega), omega); }
  bool Acceptable(double lo, double hi) const {
    return lo >= proof_.ratio_min_seen * (1.0 - tol_) &&
           hi <= max_seen_ * (1.0 + options_.max_tolerance);
  }
  void Record(double lo, double hi) {
    proof_.ratio_lower = std::min(proof_.ratio_lower, lo);
    proof_.ratio_upper = std::max(proof_.ratio_upper, hi);
  }
  // The enclosure of |W|/f on [a, b] (a = 0: the low tail, b = inf: the high tail): the
  // tightest of the plain, the w-scaled (low frequencies) and the reversed (high frequencies)
  // forms.
  std::pair<double, double> Ratio(double a, double b) const {
    double lo = 0.0, hi = std::numeric_limits<double>::infinity();
    auto meet = [&](std::pair<double, double> w, std::pair<double, double> f) {
      lo = std::max(lo, w.first / f.second);
      hi = std::min(hi, w.second / f.first);
    };
    if (a > 0.0) meet(weight_.Enclose(a, b), target_.Enclose(a, b));
    if (!std::isinf(b)) {
      // w |W| = w^(1 - I) (w^I |W|), against w f.
      auto [w_lo, w_hi] = weight_.EncloseScaled(a, b);
      if (weight_.integrators == 0) {
        w_lo *= a;
        w_hi *= b;
      }
      meet({w_lo, w_hi}, target_.EncloseScaled(a, b));
    }
    return {lo, hi};
  }
  void AddDecades(double from, double to, std::vector<Interval>* stack) const;
  void Refine(std::vector<Interval> stack);

  const RationalWeight& rational_;
  internal::FactoredWeight weight_;
  const WcTarget& target_;
  double tol_;
  WcProofOptions options_;
  WcProof proof_;
  double max_seen_ = 0.0;
};

void RatioProver::AddDecades(double from, double to, std::vector<Interval>* stack) const {
  const int count = std::max(
      1, static_cast<int>(std::ceil(std::log10(to / from) * options_.intervals_per_decade)));
  const double ratio = std::pow(to / from, 1.0 / count);
  double a = from;
  for (int k = 0; k < count; ++k) {
    const double b = k + 1 == count ? to : a * ratio;
    stack->push_back({a, b, 0});
    a = b;
  }
}

void RatioProver::Refine(std::vector<Interval> stack) {
  int evaluated = 0;
  while (!stack.empty()) {
    const Interval interval = stack.back();
    stack.pop_back();
    const auto [lo, hi] = Ratio(interval.a, interval.b);
    const double mid = std::sqrt(interval.a * interval.b);
    SeePoint(mid);
    ++evaluated;
    if (Acceptable(lo, hi) ||
        evaluated + static_cast<int>(stack.size()) >= options_.max_intervals ||
        !(mid > interval.a && mid < interval.b)) {
      if (!Acceptable(lo, hi)) proof_.complete = false;
      Record(lo, hi);
      ++proof_.intervals;
      proof_.max_depth = std::max(proof_.max_depth, interval.depth);
      continue;
    }
    stack.push_back({mid, interval.b, interval.depth + 1});
    stack.push_back({interval.a, mid, interval.depth + 1});
  }
}

WcProof RatioProver::Run(double start_low, double start_high) {
  proof_.complete = true;
  proof_.ratio_lower = std::numeric_limits<double>::infinity();
  proof_.ratio_upper = 0.0;
  proof_.ratio_min_seen = std::numeric_limits<double>::infinity();
  proof_.low_limit_wc = weight_.integrators > 0 ? rational_.LowFrequencyLimit() : 0.0;
  proof_.low_limit_f = target_.LowFrequencyLimit();
  proof_.high_limit_wc = rational_.HighFrequencyLimit();
  proof_.high_limit_f = target_.HighFrequencyLimit();
  const double low_ratio = weight_.integrators > 0 ? proof_.low_limit_wc / proof_.low_limit_f : 0.0;
  See(low_ratio, 0.0);
  See(proof_.high_limit_wc / proof_.high_limit_f, std::numeric_limits<double>::infinity());
  std::vector<Interval> stack;
  AddDecades(start_low, start_high, &stack);
  for (const Interval& interval : stack) SeePoint(interval.a);
  SeePoint(start_high);
  // Each tail moves out a decade at a time until its enclosure is within the tolerance.
  double low = start_low, high = start_high;
  std::pair<double, double> tail = Ratio(0.0, low);
  for (int k = 0; k < kMaxTailDecades && !Acceptable(tail.first, tail.second); ++k) {
    AddDecades(low / 10.0, low, &stack);
    low /= 10.0;
    SeePoint(low);
    tail = Ratio(0.0, low);
  }
  if (!Acceptable(tail.first, tail.second)) proof_.complete = false;
  Record(tail.first, tail.second);
  tail = Ratio(high, std::numeric_limits<double>::infinity());
  for (int k = 0; k < kMaxTailDecades && !Acceptable(tail.first, tail.second); ++k) {
    AddDecades(high, high * 10.0, &stack);
    high *= 10.0;
    SeePoint(high);
    tail = Ratio(high, std::numeric_limits<double>::infinity());
  }
  if (!Acceptable(tail.first, tail.second)) proof_.complete = false;
  Record(tail.first, tail.second);
  proof_.tail_low_rad_s = low;
  proof_.tail_high_rad_s = high;
  Refine(std::move(stack));
  return proof_;
}

}  // namespace

Status WcProofOptions::Validate() const {
  if (!(tolerance >= 1e-8 && tolerance <= 0.1)) {
    return InvalidArgument("tolerance", "must be in [1e-8, 0.1]");
  }
  if (!(max_tolerance >= 1e-8 && max_tolerance <= 0.1)) {
    return InvalidArgument("max_tolerance", "must be in [1e-8, 0.1]");
  }
  if (intervals_per_decade < 1) return InvalidArgument("intervals_per_decade", "must be >= 1");
  if (max_intervals < 1000) return InvalidArgument("max_intervals", "must be >= 1000");
  return Status::Ok();
}

WcProof ProveRatio(const RationalWeight& weight, const WcTarget& target, double start_low,
                   double start_high, const WcProofOptions& options) {
  return RatioProver(weight, target, options).Run(start_low, start_high);
}

}  // namespace rdesign::weighting
