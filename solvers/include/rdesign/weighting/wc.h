// The unified weight W_c of Fu, Yao, Han (2009), eq. (11)-(13), read as docs/weighting.md:
// a stable, minimum-phase W_c with |W_c(jw)| >= f(w) at EVERY frequency w in (0, inf), where
//
//   f(w) = 1 + b' sigma_max(G_F0(jw)^-1) / |c1 (jw)^2 + c2 jw| = 1 + b' sigma_max(Q(jw)) / |p(jw)|,
//   Q = G0^-1 (a matrix polynomial of degree 2), p(s) = c1 s^2 + c2 s.
//
// f grows like a0 / w as w -> 0 (a0 = b' sigma_max(Q(0)) / c2) and tends to
// f_inf = 1 + b' sigma_max(Q2) / c1, so W_c has a pole at s = 0 (it cancels against the s of
// p(s) in W_tm = W_c p(s) G_F0, which stays stable and proper) and equal numerator and
// denominator degrees.
//
// The bound is proven, not sampled: a branch and bound over log-frequency intervals with
// closed-form enclosures of |W_c| (each factor's extremes on an interval) and of f (the
// variation of the degree-2 polynomial Q over an interval), plus the two tails (0, w_lo] and
// [w_hi, inf) bounded from the coefficients. It certifies the minimum and the maximum of
// |W_c| / f over the whole axis to a relative tolerance; the gain is set from the certified
// minimum, so |W_c| >= f holds everywhere (in floating point, with a margin far above its
// rounding).
//
// Two fits of the shape, both followed by that gain and proof, with the order chosen as the
// lowest whose whole-axis over-bound meets a tolerance:
//  - kMinimax (the project's): second-order sections s^2 + a s + b with a = exp(.), b = exp(.)
//    (exactly the Hurwitz quadratics, so stability and minimum phase hold for any parameters),
//    a log least-squares start (Ceres Levenberg-Marquardt), then the log-Chebyshev objective
//    max_k r_k - min_k r_k (r_k = log|W_c| - log f on the fit grid and at both asymptotes)
//    smoothed by log-sum-exp and minimised by Ceres (BFGS) under a continuation;
//  - kLogChebyshevLp (the baseline users know from MATLAB's fitmagfrd/ucover and dkpy):
//    |W_c|^2 = A(w^2) / B(w^2) with A, B polynomials, the constraints F B <= A <= gamma^2 F B
//    linear for a fixed gamma (an LP, GLPK), gamma bisected, then a spectral factorisation of A
//    and B into stable minimum-phase factors.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <string>
#include <vector>

#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/core/transfer_function.h"
#include "rdesign/stewart/dido_plant.h"

namespace rdesign::weighting {

// W(s) = gain prod_j (s - zeros_j) / (s^integrators prod_j (s - poles_j)), every zero and pole
// in the open left half plane, complex ones in conjugate pairs.
struct RationalWeight {
  double gain = 1.0;
  int integrators = 0;  // 0 or 1
  std::vector<std::complex<double>> zeros;
  std::vector<std::complex<double>> poles;

  // Number of poles, integrators included.
  int order() const { return static_cast<int>(poles.size()) + integrators; }
  double Magnitude(double omega) const;
  std::complex<double> At(double omega) const;
  TransferFunction ToTransferFunction() const;
  // The denominator without the integrators (what remains of it in W_tm).
  Polynomial DenominatorWithoutIntegrators() const;
  // lim w^integrators |W(jw)| as w -> 0, and lim |W(jw)| as w -> inf (0 when strictly proper).
  double LowFrequencyLimit() const;
  double HighFrequencyLimit() const;
};

// Removes zero/pole pairs that cancel: |z - p| <= tolerance |Re p|, so the pair changes |W|
// by a factor within [1 - tolerance, 1 + tolerance] at every frequency. Returns how many
// pairs were removed.
int RemoveCancellingPairs(double tolerance, RationalWeight* weight);

// f(w) of the unified weight, with the enclosures the proof needs.
class WcTarget {
 public:
  // b' > 0, c1 > 0, c2 > 0; q = G0^-1 of the nominal plant.
  WcTarget(double b_prime, double c1, double c2, const stewart::InverseSpeedPolynomial& q);

  double At(double omega) const;
  // Enclosure of f on [wa, wb], 0 < wa <= wb <= inf.
  std::pair<double, double> Enclose(double wa, double wb) const;
  // Enclosure of w f(w) on [wa, wb], 0 <= wa <= wb < inf (the tight form at low frequencies).
  std::pair<double, double> EncloseScaled(double wa, double wb) const;
  // lim w f(w) as w -> 0 and lim f as w -> inf.
  double LowFrequencyLimit() const;
  double HighFrequencyLimit() const;
  // Where f changes shape: the poles of G0 (roots of det Q), kp = c2 / c1, a0 and the band.
  std::vector<double> CornerFrequencies() const;

 private:
  // sigma_max(Q(jw)) enclosed on [wa, wb] (wb < inf), around the midpoint.
  std::pair<double, double> EncloseSigma(double wa, double wb) const;
  double b_prime_, c1_, c2_;
  stewart::InverseSpeedPolynomial q_;
  double sigma_q0_, sigma_q1_, sigma_q2_;  // spectral norms of the real coefficients
};

// An enclosure of |W(jw)| on [wa, wb] (0 < wa <= wb < inf) from the exact extremes of each
// factor on the interval (what the proof uses).
std::pair<double, double> EncloseMagnitude(const RationalWeight& weight, double wa, double wb);

struct WcProofOptions {
  // Relative tolerance to which the minimum of |W|/f is certified (the gain is set from it, so
  // W_c over-bounds by at most this much more than it must), default 1e-4 (0.0009 dB);
  // 1e-8 .. 1e-1.
  double tolerance = 1e-4;
  // The same for the maximum (the reported over-bound), default 1e-3 (0.009 dB); 1e-8 .. 1e-1.
  double max_tolerance = 1e-3;
  // Initial intervals per decade between the tails, default 20 (>= 1).
  int intervals_per_decade = 20;
  // Stop refining after this many intervals (the bounds found so far stay valid, only looser),
  // default 200000 (>= 1000).
  int max_intervals = 200000;
  Status Validate() const;
};

// The certified range of |W(jw)| / f(w) over the whole axis (0, inf).
struct WcProof {
  bool complete = false;        // every interval met the tolerance (else the bounds are looser)
  double ratio_lower = 0.0;     // min over w of |W|/f is >= this
  double ratio_upper = 0.0;     // max over w of |W|/f is <= this
  double ratio_min_seen = 0.0;  // the smallest ratio evaluated at a point (>= ratio_lower)
  double frequency_of_min = 0.0;
  double tail_low_rad_s = 0.0;                   // (0, tail_low] bounded from the coefficients
  double tail_high_rad_s = 0.0;                  // [tail_high, inf) bounded from the coefficients
  int intervals = 0;                             // leaves of the branch and bound between the tails
  int max_depth = 0;                             // most halvings of an initial interval
  double low_limit_wc = 0.0, low_limit_f = 0.0;  // lim w |W|, lim w f as w -> 0
  double high_limit_wc = 0.0, high_limit_f = 0.0;  // lim |W|, lim f as w -> inf
};
// `start_low`, `start_high`: the first tail frequencies tried (each tail moves out by decades
// until it meets the tolerance).
WcProof ProveRatio(const RationalWeight& weight, const WcTarget& target, double start_low,
                   double start_high, const WcProofOptions& options);

enum class WcMethod { kMinimax, kLogChebyshevLp };
std::string_view WcMethodName(WcMethod method);

struct WcFitOptions {
  WcMethod method = WcMethod::kMinimax;  // default the project's minimax fit
  // The order search stops at the lowest order whose certified whole-axis over-bound
  // (20 log10 max |W_c|/f) is at most this, default 1.0 dB (> 0).
  double max_overbound_db = 1.0;
  // Highest order tried, default 6 (1..8). The order counts the poles, the one at s = 0 included.
  int max_order = 6;
  // 0 (default): search; 1..8: this order only.
  int order = 0;
  // Fit grid: log-spaced over [lowest corner / 100, highest corner * 100] (corners: the poles of
  // G0, kp, a0 and the band), this many points per decade, default 10 (5..200).
  int points_per_decade = 10;
  // Ceres iterations per stage, default 200 (>= 1).
  int max_iterations = 200;
  WcProofOptions proof;
  Status Validate() const;
};

struct WcOrderTrial {
  int order = 0;
  // Certified whole-axis maximum after the gain when `proven`; else the spread on the fit grid
  // and the asymptotes, which the certified maximum can only exceed.
  double overbound_max_db = 0.0;
  bool proven = false;
};

// A fitted W_c, starting failed.
struct WcFit {
  bool success = false;
  std::string summary = "not run";
  std::string method;
  RationalWeight weight;
  TransferFunction wc;
  bool meets_tolerance = false;  // overbound_max_db <= options.max_overbound_db
  int removed_pairs = 0;         // cancelling zero/pole pairs removed
  std::vector<WcOrderTrial> trials;
  WcProof proof;
  // Whole axis (certified): 20 log10 of proof.ratio_lower and proof.ratio_upper after the gain.
  double overbound_min_db = 0.0;
  double overbound_max_db = 0.0;
  // On the band (the data grid refined 10 times): max, mean, min of 20 log10(|W_c| / f).
  double band_overbound_max_db = 0.0;
  double band_overbound_mean_db = 0.0;
  double band_overbound_min_db = 0.0;
  // |W_c| and f on the fit grid (for plots).
  std::vector<double> check_frequencies_rad_s;
  std::vector<double> f;
  std::vector<double> wc_magnitude;
  bool is_success() const { return success; }
};

// W_c for f with (b', c1, c2) > 0 and the nominal plant's Q, `band` the data frequencies.
// `control` is polled before each order (the LP baseline can take a while); when it stops the
// search the fit fails with its status as summary.
WcFit FitWc(const WcTarget& target, const std::vector<double>& band, const WcFitOptions& options,
            const RunControl& control = RunControl());

// The shape fits on their own (no proof), for any sampled magnitude target with `integrators`
// poles at s = 0 (0 or 1). `low_limit` (lim w^I f) and `high_limit` (lim f) are used as two
// more residuals when > 0. `start`, when given, is a fit of order - 1 to start from (a zero and
// a pole are added where its residual is worst); else the start is log-spaced over the grid and
// refined by least squares first. Returns the shape with the gain that makes the smallest ratio
// on the samples (and limits) 1.
StatusOr<RationalWeight> FitMinimaxShape(const std::vector<double>& frequencies,
                                         const std::vector<double>& target, int integrators,
                                         double low_limit, double high_limit, int order,
                                         int max_iterations, const RationalWeight* start = nullptr);
StatusOr<RationalWeight> FitLogChebyshevLp(const std::vector<double>& frequencies,
                                           const std::vector<double>& target, int integrators,
                                           int order);

// W_tm = W_c (c1 s^2 + c2 s) [[0, 1], [1, 0]] G0, the s of W_c's integrator cancelled exactly.
TransferMatrix MakeWtm(const RationalWeight& wc, double c1, double c2, const TransferMatrix& g0);

}  // namespace rdesign::weighting
