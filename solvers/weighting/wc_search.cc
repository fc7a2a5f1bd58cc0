// FitWc: the fit grid from the target's corners, the order search, the proof and the gain.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "rdesign/core/frequency.h"
#include "rdesign/weighting/design.h"

namespace rdesign::weighting {
namespace {

// Relative margin kept above the certified minimum of |W_c| / f: far above the rounding of the
// enclosures (a few tens of operations, ~1e-14), far below anything a user sees (1e-8 dB).
constexpr double kGainMargin = 1e-9;
// A zero/pole pair closer than this (relative to |Re p|) changes |W_c| by under 0.009 dB.
constexpr double kCancellation = 1e-3;

double Db(double ratio) { return 20.0 * std::log10(ratio); }

std::vector<double> FitGrid(const WcTarget& target, const std::vector<double>& band,
                            int points_per_decade) {
  std::vector<double> corners = target.CornerFrequencies();
  corners.push_back(band.front());
  corners.push_back(band.back());
  const double lo = *std::min_element(corners.begin(), corners.end()) / 100.0;
  const double hi = *std::max_element(corners.begin(), corners.end()) * 100.0;
  const int count =
      std::max(10, static_cast<int>(std::ceil(std::log10(hi / lo) * points_per_decade)) + 1);
  return MakeFrequencyGrid(lo, hi, count, GridSpacing::kLog);
}

struct Candidate {
  RationalWeight weight;
  WcProof proof;
  bool proven = false;
  int removed = 0;
  double sampled_spread_db = 0.0;  // on the fit grid and the asymptotes: <= the true spread
  double overbound_max_db = 0.0;   // certified once proven
  double Key() const { return proven ? overbound_max_db : sampled_spread_db; }
};

// max / min of |W|/f on the grid and at both asymptotes, in dB.
double SampledSpreadDb(const RationalWeight& w, const WcTarget& target,
                       const std::vector<double>& grid, const std::vector<double>& f) {
  const double at_zero = w.LowFrequencyLimit() / target.LowFrequencyLimit();
  const double at_inf = w.HighFrequencyLimit() / target.HighFrequencyLimit();
  double lo = std::min(at_zero, at_inf), hi = std::max(at_zero, at_inf);
  for (size_t k = 0; k < grid.size(); ++k) {
    const double r = w.Magnitude(grid[k]) / f[k];
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  return Db(hi / lo);
}

// The shape of one order: for the minimax fit the better of a fresh start and the previous
// order's optimum (either can end in a poorer local minimum).
StatusOr<Candidate> FitShape(const WcTarget& target, const std::vector<double>& grid,
                             const std::vector<double>& f, int order,
                             const RationalWeight* previous, const WcFitOptions& options) {
  std::vector<RationalWeight> shapes;
  Status last = Status::Ok();
  if (options.method == WcMethod::kMinimax) {
    std::vector<const RationalWeight*> starts = {nullptr};
    if (previous != nullptr) starts.push_back(previous);
    for (const RationalWeight* start : starts) {
      auto shape =
          FitMinimaxShape(grid, f, 1, target.LowFrequencyLimit(), target.HighFrequencyLimit(),
                          order, options.max_iterations, start);
      if (shape.ok()) {
        shapes.push_back(*shape);
      } else {
        last = shape.status();
      }
    }
  } else {
    auto shape = FitLogChebyshevLp(grid, f, 1, order);
    if (!shape.ok()) return shape.status();
    shapes.push_back(*shape);
  }
  std::optional<Candidate> best;
  for (RationalWeight& shape : shapes) {
    Candidate c;
    c.weight = shape;
    c.removed = RemoveCancellingPairs(kCancellation, &c.weight);
    c.sampled_spread_db = SampledSpreadDb(c.weight, target, grid, f);
    if (!std::isfinite(c.sampled_spread_db)) continue;
    if (!best || c.sampled_spread_db < best->sampled_spread_db) best = c;
  }
  if (!best) {
    return last.ok()
               ? InternalError("the order-" + std::to_string(order) + " fit vanishes on the grid")
               : last;
  }
  return *best;
}

// The proof, and the gain from its certified minimum: |W_c| >= (1 + margin) f on the whole axis.
Status Prove(const WcTarget& target, const std::vector<double>& grid, const WcFitOptions& options,
             Candidate* c) {
  c->proof = ProveRatio(c->weight, target, grid.front(), grid.back(), options.proof);
  if (!(c->proof.ratio_lower > 0.0) || !std::isfinite(c->proof.ratio_upper)) {
    return InternalError("the order-" + std::to_string(c->weight.order()) +
                         " W_c does not bound f anywhere near (certified |W_c|/f in [" +
                         std::to_string(c->proof.ratio_lower) + ", " +
                         std::to_string(c->proof.ratio_upper) + "])");
  }
  const double scale = (1.0 + kGainMargin) / c->proof.ratio_lower;
  c->weight.gain *= scale;
  for (double* r : {&c->proof.ratio_lower, &c->proof.ratio_upper, &c->proof.ratio_min_seen,
                    &c->proof.low_limit_wc, &c->proof.high_limit_wc}) {
    *r *= scale;
  }
  c->overbound_max_db = Db(c->proof.ratio_upper);
  c->proven = true;
  return Status::Ok();
}

void FillReport(const WcTarget& target, const std::vector<double>& band,
                const std::vector<double>& grid, const std::vector<double>& f, WcFit* fit) {
  fit->wc = fit->weight.ToTransferFunction();
  fit->overbound_min_db = Db(fit->proof.ratio_lower);
  fit->overbound_max_db = Db(fit->proof.ratio_upper);
  const std::vector<double> band_check = RefineGrid(band, 10);
  double sum = 0.0;
  fit->band_overbound_max_db = -1e300;
  fit->band_overbound_min_db = 1e300;
  for (double w : band_check) {
    const double db = Db(fit->weight.Magnitude(w) / target.At(w));
    fit->band_overbound_max_db = std::max(fit->band_overbound_max_db, db);
    fit->band_overbound_min_db = std::min(fit->band_overbound_min_db, db);
    sum += db;
  }
  fit->band_overbound_mean_db = sum / static_cast<double>(band_check.size());
  fit->check_frequencies_rad_s = grid;
  fit->f = f;
  fit->wc_magnitude.clear();
  for (double w : grid) fit->wc_magnitude.push_back(std::abs(fit->wc.AtFrequency(w)));
}

}  // namespace

std::vector<double> RefineGrid(const std::vector<double>& grid, int factor) {
  std::vector<double> out;
  if (grid.empty()) return out;
  out.reserve((grid.size() - 1) * static_cast<size_t>(factor) + 1);
  for (size_t i = 0; i + 1 < grid.size(); ++i) {
    const double ratio = grid[i + 1] / grid[i];
    for (int k = 0; k < factor; ++k) out.push_back(grid[i] * std::pow(ratio, double(k) / factor));
  }
  out.push_back(grid.back());
  return out;
}

Status WcFitOptions::Validate() const {
  if (!(max_overbound_db > 0.0) || !std::isfinite(max_overbound_db)) {
    return InvalidArgument("max_overbound_db", "must be a finite number > 0");
  }
  if (max_order < 1 || max_order > 8) return InvalidArgument("max_order", "must be in [1, 8]");
  if (order < 0 || order > 8) return InvalidArgument("order", "must be 0 (search) or in [1, 8]");
  if (points_per_decade < 5 || points_per_decade > 200) {
    return InvalidArgument("points_per_decade", "must be in [5, 200]");
  }
  if (max_iterations < 1) return InvalidArgument("max_iterations", "must be >= 1");
  RDESIGN_RETURN_IF_ERROR(proof.Validate());
  return Status::Ok();
}

WcFit FitWc(const WcTarget& target, const std::vector<double>& band, const WcFitOptions& options,
            const RunControl& control) {
  WcFit fit;
  fit.method = std::string(WcMethodName(options.method));
  if (Status s = options.Validate(); !s.ok()) {
    fit.summary = s.ToString();
    return fit;
  }
  const std::vector<double> grid = FitGrid(target, band, options.points_per_decade);
  std::vector<double> f(grid.size());
  for (size_t k = 0; k < grid.size(); ++k) f[k] = target.At(grid[k]);
  const int first = options.order > 0 ? options.order : 1;
  const int last = options.order > 0 ? options.order : options.max_order;
  // An order whose sampled spread already exceeds the tolerance fails without a proof (the
  // sampled spread is a lower bound of the certified one); the first that passes is proven.
  std::optional<Candidate> best;
  std::optional<RationalWeight> previous;
  std::string failures;
  for (int order = first; order <= last; ++order) {
    if (Status stop = control.Check("the W_c fit"); !stop.ok()) {
      fit.summary = stop.ToString();
      return fit;
    }
    StatusOr<Candidate> c =
        FitShape(target, grid, f, order, previous ? &*previous : nullptr, options);
    Status status = c.status();
    if (c.ok()) {
      previous = c->weight;
      if (c->sampled_spread_db <= options.max_overbound_db || order == last) {
        status = Prove(target, grid, options, &*c);
      }
    }
    if (!status.ok()) {
      failures += (failures.empty() ? "" : "; ") + status.message();
      continue;
    }
    fit.trials.push_back({order, c->Key(), c->proven});
    if (!best || c->Key() < best->Key()) best = *c;
    if (c->proven && c->overbound_max_db <= options.max_overbound_db) break;
  }
  if (best && !best->proven) {
    if (Status s = Prove(target, grid, options, &*best); !s.ok()) {
      failures += (failures.empty() ? "" : "; ") + s.message();
      best.reset();
    }
  }
  if (!best) {
    fit.summary = "no W_c fitted: " + failures;
    return fit;
  }
  fit.weight = best->weight;
  fit.proof = best->proof;
  fit.removed_pairs = best->removed;
  fit.meets_tolerance = best->overbound_max_db <= options.max_overbound_db;
  FillReport(target, band, grid, f, &fit);
  fit.success = true;
  char text[400];
  std::snprintf(text, sizeof(text),
                "order %d (%s, %zu order(s) tried), |W_c| >= f %s on (0, inf): over-bound "
                "%.3g..%.3g dB on the whole axis, max %.3g dB on the band; %s the %.3g dB "
                "tolerance",
                fit.weight.order(), fit.method.c_str(), fit.trials.size(),
                fit.proof.complete ? "proven" : "proven (bounds looser than the tolerance)",
                fit.overbound_min_db, fit.overbound_max_db, fit.band_overbound_max_db,
                fit.meets_tolerance ? "meets" : "does NOT meet", options.max_overbound_db);
  fit.summary = text;
  return fit;
}

}  // namespace rdesign::weighting
