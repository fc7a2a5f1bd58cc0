#include "diagnosis/verdict.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace rdesign::diagnosis::internal {
namespace {

std::string FormatBand(double lo, double hi) {
  char buffer[96];
  std::snprintf(buffer, sizeof(buffer), "%.3g-%.3g rad/s", lo, hi);
  return buffer;
}

std::string Number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.4g", value);
  return buffer;
}

std::string Percent(double value) { return std::to_string(static_cast<int>(std::lround(value))); }

// RMS over `points` of |H - M| per channel in units of the noise widened by the model set,
// sqrt(sigma^2 + (allowance / 2)^2): the reported held-out measure. Not clipped by the
// allowance (a model inside the set still scores its distance) nor capped.
double RmsDistance(const Dataset& data, const std::vector<Point>& points, const Model& model,
                   const std::vector<double>& theta) {
  std::vector<SmallMatrix> values;
  if (points.empty() || !model.Evaluate(theta.data(), points, &values)) return 0.0;
  double sum = 0.0;
  for (size_t k = 0; k < points.size(); ++k) {
    const Point& p = points[k];
    for (int r = 0; r < data.rows; ++r) {
      for (int c = 0; c < data.cols; ++c) {
        const double sigma = data.noise[p.group][p.frequency](r, c);
        const double allowance = data.allowance[p.frequency](r, c);
        sum += std::norm(data.measured[p.group][p.frequency](r, c) - values[k](r, c)) /
               (sigma * sigma + 0.25 * allowance * allowance);
      }
    }
  }
  return std::sqrt(sum / (points.size() * data.rows * data.cols));
}

double Shrink(double before, double after) {
  return before > 0.0 ? 100.0 * (1.0 - after / before) : 0.0;
}

std::vector<Point> AllPoints(const Dataset& data) {
  std::vector<Point> points;
  for (size_t g = 0; g < data.measured.size(); ++g) {
    for (size_t i = 0; i < data.omega.size(); ++i) {
      points.push_back({static_cast<int>(i), static_cast<int>(g)});
    }
  }
  return points;
}

// The model's value at every (group, frequency).
std::vector<std::vector<Eigen::MatrixXcd>> Curves(const Dataset& data, const FittedModel& m) {
  const Model model(&data, m.terms);
  std::vector<SmallMatrix> flat;
  std::vector<std::vector<Eigen::MatrixXcd>> out(data.measured.size());
  if (!model.Evaluate(m.fit.theta.data(), AllPoints(data), &flat)) return out;
  const size_t n = data.omega.size();
  for (size_t g = 0; g < out.size(); ++g) {
    out[g].assign(flat.begin() + g * n, flat.begin() + (g + 1) * n);
  }
  return out;
}

// Standard errors: the larger of the fit's one (the sandwich covariance of the training fit, when
// it covers every parameter) and the grouped jackknife over the cross-validation folds,
// (K - 1) / K sum_k (v_k - mean v)^2 of the physical value refitted without fold k, which also
// sees what a misspecified model's curvature does not (a fit that leans on a few frequencies).
std::vector<FittedParameter> PhysicalParameters(const FittedModel& m, size_t term) {
  const Model model(nullptr, m.terms);
  const int begin = model.offset(term);
  std::vector<FittedParameter> out;
  std::vector<double> slope;
  m.terms[term]->Describe(m.fit.theta.data() + begin, &out, &slope);
  const bool full_covariance =
      m.fit.covariance.rows() == static_cast<Eigen::Index>(m.fit.theta.size());
  std::vector<std::vector<FittedParameter>> folds;
  for (const auto& theta : m.fold_theta) {
    if (theta.size() != m.fit.theta.size()) continue;
    std::vector<double> unused;
    folds.emplace_back();
    m.terms[term]->Describe(theta.data() + begin, &folds.back(), &unused);
  }
  for (size_t q = 0; q < out.size(); ++q) {
    const int i = begin + static_cast<int>(q);
    double se = std::numeric_limits<double>::quiet_NaN();  // reported as null: not determined
    if (full_covariance && m.fit.covariance(i, i) >= 0.0) {
      se = std::abs(slope[q]) * std::sqrt(m.fit.covariance(i, i));
    }
    if (!std::isfinite(slope[q])) {
      out[q].std_error = se;  // at a bound of its range: not determined
      continue;
    }
    if (folds.size() >= 2) {
      double mean = 0.0;
      for (const auto& f : folds) mean += f[q].value;
      mean /= static_cast<double>(folds.size());
      double sum = 0.0;
      for (const auto& f : folds) sum += (f[q].value - mean) * (f[q].value - mean);
      const double k = static_cast<double>(folds.size());
      const double jackknife = std::sqrt((k - 1.0) / k * sum);
      if (std::isfinite(jackknife) && !(se >= jackknife)) se = jackknife;
    }
    out[q].std_error = se;
  }
  return out;
}

VerdictEffect Describe(const Dataset& data, const FittedModel& m, size_t term) {
  VerdictEffect e;
  e.effect = std::string(EffectName(m.terms[term]->effect()));
  e.variant = m.terms[term]->variant();
  e.where = m.terms[term]->where();
  e.parameters = PhysicalParameters(m, term);
  const double* p = m.fit.theta.data() + Model(nullptr, m.terms).offset(term);
  if (const auto twin = m.terms[term]->TwinOf(p, data.drives_at_rest)) {
    EquivalentLocation at{"input " + data.nominal->data_inputs()[twin->input], e.parameters};
    for (size_t k = 0; k < at.parameters.size() && k < twin->values.size(); ++k) {
      at.parameters[k].value = twin->values[k];
      at.parameters[k].std_error = std::numeric_limits<double>::quiet_NaN();
    }
    e.equivalents.push_back(std::move(at));
  }
  return e;
}

// The chosen terms' prefixes, each refitted on the training points (the last is the chosen
// model itself).
std::vector<FittedModel> Prefixes(const Dataset& data, const Folds& folds, const FittedModel& m,
                                  const SearchSettings& settings) {
  Folds train_only = folds;
  train_only.cv.clear();
  std::vector<FittedModel> out;
  const Model model(nullptr, m.terms);
  for (size_t k = 1; k < m.terms.size(); ++k) {
    std::vector<TermPtr> terms(m.terms.begin(), m.terms.begin() + k);
    const std::vector<double> theta(m.fit.theta.begin(), m.fit.theta.begin() + model.offset(k));
    out.push_back(FitJointly(data, train_only, terms, theta, settings));
  }
  out.push_back(m);
  return out;
}

// The ranking: each effect alone on the nominal, at its best location and variant by BIC.
void Rank(const Dataset& data, const Folds& folds, const Library& library, const SearchTrace& trace,
          DiagnosisResult* result) {
  const double before = RmsDistance(data, folds.test, Model(&data, {}), {});
  std::vector<Effect> seen;
  if (!trace.screened.empty()) {
    for (const auto& s : trace.screened.front()) {
      const Effect effect = s.term->effect();
      if (!s.model.ok() || std::find(seen.begin(), seen.end(), effect) != seen.end()) continue;
      seen.push_back(effect);
      EffectFit fit;
      fit.effect = effect;
      fit.applicable = true;
      fit.variant = s.term->variant();
      fit.where = s.term->where();
      fit.parameters = PhysicalParameters(s.model, 0);
      fit.num_parameters = s.term->num_parameters();
      fit.training_cost = s.model.fit.chi2;
      fit.validation_cost = s.refitted ? s.model.cv : std::numeric_limits<double>::quiet_NaN();
      fit.bic = s.model.bic;
      fit.aic = s.model.fit.chi2 + 2.0 * fit.num_parameters;
      fit.ceres_iterations = s.model.fit.iterations;
      fit.converged = s.model.fit.converged;
      fit.heldout_before = before;
      fit.heldout_after =
          RmsDistance(data, folds.test, Model(&data, s.model.terms), s.model.fit.theta);
      fit.shrink_pct = Shrink(before, fit.heldout_after);
      result->ranking.push_back(std::move(fit));
    }
  }
  for (const auto& [effect, reason] : library.skipped) {
    EffectFit fit;
    fit.effect = effect;
    fit.skipped_reason = reason;
    result->ranking.push_back(std::move(fit));
  }
  for (const auto& term : library.terms) {
    const Effect effect = term->effect();
    const bool listed = std::any_of(result->ranking.begin(), result->ranking.end(),
                                    [effect](const EffectFit& f) { return f.effect == effect; });
    if (listed) continue;
    EffectFit fit;
    fit.effect = effect;
    fit.skipped_reason = trace.screened.empty() ? "not fitted: the data show no gap"
                                                : "the fit failed from every start";
    result->ranking.push_back(std::move(fit));
  }
}

// Points next to a lightly damped mode (or notch) of the combination that the grid does not
// resolve (fewer than 3 frequencies within 2 zeta w_n of it) are left out of ResidualGap's
// structure test: their out-of-fold value comes from a fit that lost one of the few points fixing the
// mode, however well the mode fits them all.
std::vector<bool> NextToUnresolvedModes(const std::vector<double>& omega,
                                        const std::vector<VerdictEffect>& effects) {
  std::vector<bool> skip(omega.size(), false);
  auto mark = [&](double wn, double zeta) {
    if (!(wn > 0.0 && zeta >= 0.0)) return;
    const double half = 2.0 * zeta * wn;
    const auto within = std::count_if(omega.begin(), omega.end(),
                                      [&](double w) { return std::abs(w - wn) <= half; });
    if (within >= 3) return;
    const auto above = std::lower_bound(omega.begin(), omega.end(), wn);
    if (above == omega.begin() || above == omega.end()) return;
    const double spacing = *above - *(above - 1);
    for (size_t i = 0; i < omega.size(); ++i) {
      if (std::abs(omega[i] - wn) <= half + spacing) skip[i] = true;
    }
  };
  for (const VerdictEffect& e : effects) {
    double values[4] = {0.0, -1.0, 0.0, -1.0};
    for (const FittedParameter& p : e.parameters) {
      if (p.name == "natural_frequency") values[0] = p.value;
      if (p.name == "damping_ratio") values[1] = p.value;
      if (p.name == "antiresonance_frequency") values[2] = p.value;
      if (p.name == "antiresonance_damping_ratio") values[3] = p.value;
    }
    mark(values[0], values[1]);
    mark(values[2], values[3]);
  }
  return skip;
}

// What the combination leaves: per channel, the gap bands against it (all frequencies, for the
// report), and, for the status, the out-of-fold excess at the training frequencies: the
// largest, and whether consecutive training frequencies exceed the threshold (structure, not
// noise). Out of fold, a term cannot hide what it fitted.
struct Leftover {
  double peak_sigma = 0.0;
  bool structured = false;
};
Leftover ResidualGap(const Dataset& data, const std::vector<int>& fold,
                     const std::vector<std::vector<Eigen::MatrixXcd>>& curves,
                     const std::vector<std::vector<Eigen::MatrixXcd>>& out_of_fold,
                     const std::vector<std::vector<Eigen::MatrixXd>>& margin,
                     const std::vector<bool>& unresolved, const DiagnosisOptions& options,
                     DiagnosisResult* result) {
  const ChannelExcess excess = ExcessOf(data, curves);
  for (auto& channel : result->gap.channels) {
    const int k = channel.output * data.cols + channel.input;
    channel.residual_bands = FindBands(excess.sigma[k], excess.relative[k], data.omega,
                                       options.gap_threshold_sigma, options.min_band_points);
  }
  const ChannelExcess held = ExcessOf(data, out_of_fold, margin.empty() ? nullptr : &margin);
  Leftover leftover;
  for (const auto& channel : held.sigma) {
    int run = 0;
    for (size_t i = 0; i < data.omega.size(); ++i) {
      if (fold[i] == kTestFold) continue;
      leftover.peak_sigma = std::max(leftover.peak_sigma, channel[i]);
      if (unresolved[i]) continue;
      run = channel[i] > options.gap_threshold_sigma ? run + 1 : 0;
      leftover.structured = leftover.structured || run >= std::max(2, options.min_band_points);
    }
  }
  return leftover;
}

void RecordSearch(const SearchTrace& trace, DiagnosisResult* result) {
  for (size_t step = 0; step < trace.screened.size() && step < trace.records.size(); ++step) {
    SearchStep out;
    out.cv_before = trace.records[step].cv_before;
    out.required_drop = trace.records[step].required_drop;
    for (const auto& s : trace.screened[step]) {
      if (!s.model.ok()) continue;
      out.candidates.push_back({std::string(EffectName(s.term->effect())), s.term->variant(),
                                s.term->where(), s.model.bic,
                                s.refitted ? s.model.cv : std::numeric_limits<double>::quiet_NaN(),
                                s.term == trace.records[step].chosen});
    }
    result->search.push_back(std::move(out));
  }
}

std::string GapBandsText(const NominalModel& nominal, const GapReport& gap, bool residual) {
  std::string text;
  for (const auto& ch : gap.channels) {
    for (const auto& b : residual ? ch.residual_bands : ch.bands) {
      if (!text.empty()) text += "; ";
      text += nominal.outputs[ch.output] + "/" + nominal.data_inputs()[ch.input] + " " +
              FormatBand(b.omega_lo_rad_s, b.omega_hi_rad_s);
    }
  }
  return text;
}

double NominalPeakSigma(const GapReport& gap) {
  double peak = 0.0;
  for (const auto& ch : gap.channels) {
    for (double z : ch.excess_sigma) peak = std::max(peak, z);
  }
  return peak;
}

void PlotSteps(const Dataset& data, const std::vector<FittedModel>& prefixes,
               DiagnosisResult* result) {
  std::string label;
  for (const auto& prefix : prefixes) {
    const TermPtr& last = prefix.terms.back();
    label += (label.empty() ? "+ " : " + ") + std::string(EffectName(last->effect())) + " at " +
             last->where();
    result->step_labels.push_back(label);
    result->steps.push_back(Curves(data, prefix));
  }
}

std::string CombinationText(const std::vector<VerdictEffect>& effects) {
  std::string text;
  for (const auto& e : effects) text += (text.empty() ? "" : " + ") + e.effect + " at " + e.where;
  return text;
}

void Summarise(DiagnosisResult* result) {
  const Verdict& v = result->verdict;
  std::string s = "verdict " + std::string(VerdictStatusName(v.status));
  if (!v.effects.empty()) s += ": " + CombinationText(v.effects);
  if (v.status != VerdictStatus::kNone) s += ", held-out shrink " + Percent(v.shrink_pct) + " %";
  result->summary = s;
}

}  // namespace

// P(the verdict is right): a logistic regression per status on the evidence, fitted by
// tests/diagnosis/physical_suite/calibrate_confidence.py on the physical suite's tuning seed
// (seed 1, 312 cases; "right" as its scorer counts it: a partial or unexplained verdict is
// right when the truth lies outside the library). The README reports how it carries over to
// the frozen seed.
double Confidence(VerdictStatus status, int effects, const VerdictEvidence& f) {
  auto logistic = [](double x) { return 1.0 / (1.0 + std::exp(-x)); };
  switch (status) {
    case VerdictStatus::kNone:
      return logistic(4.3645 - 0.3698 * std::log1p(f.gap_peak_sigma));
    case VerdictStatus::kExplained:
      return logistic(-0.6796 + 3.2500 * std::log(std::max(f.accept_ratio, 1e-3)) +
                      0.0043 * std::log1p(f.refused_ratio) - 2.0962 * effects -
                      0.1199 * std::log1p(f.residual_peak_sigma));
    case VerdictStatus::kPartial:
    case VerdictStatus::kUnexplained:
      return logistic(-1.3269 + 0.6594 * std::log1p(f.residual_peak_sigma) -
                      0.3299 * std::log1p(f.gap_peak_sigma) +
                      0.3368 * (status == VerdictStatus::kUnexplained ? 1.0 : 0.0));
    case VerdictStatus::kAmbiguous:
      return logistic(-2.6470);
  }
  return 0.5;
}

void BuildVerdict(const Dataset& data, const Folds& folds, const Folds& block_folds,
                  const Library& library, const SearchTrace& trace, bool gap,
                  const SearchSettings& settings, const DiagnosisOptions& options,
                  DiagnosisResult* result) {
  Verdict& verdict = result->verdict;
  result->frequencies_rad_s = data.omega;
  result->nominal = data.nominal_response;
  result->group_amplitudes = data.group_amplitude;
  result->measured = data.measured;
  result->nominal_at = MakeModelResponse(data, {}, {});
  Rank(data, folds, library, trace, result);
  VerdictEvidence& evidence = verdict.evidence;
  evidence.gap_peak_sigma = NominalPeakSigma(result->gap);
  const NominalModel& nominal = *data.nominal;
  if (!gap) {
    verdict.status = VerdictStatus::kNone;
    verdict.effect = "none";
    verdict.reason = "the training frequencies lie within the model set and the noise (no " +
                     std::to_string(options.min_band_points) + " in a row beyond " +
                     Number(options.gap_threshold_sigma) + " sigma, no amplitude dependence)";
    verdict.confidence = Confidence(verdict.status, 0, evidence);
    Summarise(result);
    return;
  }
  verdict.search_notes = trace.notes;
  RecordSearch(trace, result);
  const FittedModel& chosen = trace.final_model();
  const double before = RmsDistance(data, folds.test, Model(&data, {}), {});
  if (chosen.terms.empty()) {
    verdict.status = VerdictStatus::kUnexplained;
    verdict.where = GapBandsText(nominal, result->gap, false);
    verdict.reason = "no effect of the library lowers the cross-validation criterion enough to pay";
    evidence.residual_peak_sigma = evidence.gap_peak_sigma;
    verdict.confidence = Confidence(verdict.status, 0, evidence);
    Summarise(result);
    return;
  }
  const std::vector<FittedModel> prefixes = Prefixes(data, folds, chosen, settings);
  double previous = 0.0;
  for (size_t k = 0; k < chosen.terms.size(); ++k) {
    VerdictEffect e = Describe(data, chosen, k);
    const FittedModel& prefix = prefixes[k];
    const double total =
        Shrink(before, RmsDistance(data, folds.test, Model(&data, prefix.terms), prefix.fit.theta));
    e.shrink_pct = total - previous;
    previous = total;
    for (const auto& at : e.equivalents) {
      result->interpretation.push_back(
          e.effect + " at " + e.where + " gives exactly the response of the same effect at " +
          at.where + " with the parameters listed there (a motor-side shaft or gear in one drive "
          "of a pair coupled through its inertias): the data cannot say which drive holds it");
    }
    verdict.effects.push_back(std::move(e));
  }
  verdict.shrink_pct = previous;
  result->augmented_at = MakeModelResponse(data, chosen.terms, chosen.fit.theta);
  const FittedModel block = FitJointly(data, block_folds, chosen.terms, chosen.fit.theta, settings);
  if (block.ok()) {
    verdict.block_shrink_pct =
        Shrink(RmsDistance(data, block_folds.test, Model(&data, {}), {}),
               RmsDistance(data, block_folds.test, Model(&data, block.terms), block.fit.theta));
  }
  for (const auto& alternative : trace.alternatives) {
    std::vector<VerdictEffect> effects;
    for (size_t k = 0; k < alternative.terms.size(); ++k)
      effects.push_back(Describe(data, alternative, k));
    for (const auto& e : effects) {
      const bool in_chosen =
          std::any_of(verdict.effects.begin(), verdict.effects.end(),
                      [&](const VerdictEffect& c) { return c.effect == e.effect; });
      if (!in_chosen) verdict.contenders.push_back(e.effect);
    }
    verdict.alternatives.push_back(std::move(effects));
  }
  PlotSteps(data, prefixes, result);
  std::vector<std::vector<Eigen::MatrixXcd>> out_of_fold;
  for (const auto& group : OutOfFoldValues(data, folds, chosen)) {
    out_of_fold.emplace_back(group.begin(), group.end());
  }
  const Leftover leftover = ResidualGap(
      data, result->fold, result->steps.back(), out_of_fold,
      FirstHarmonicMargin(data, chosen.terms, chosen.fit.theta, options.first_harmonic_tolerance),
      NextToUnresolvedModes(data.omega, verdict.effects), options, result);
  evidence.accept_ratio = trace.last_accept_ratio;
  evidence.refused_ratio = trace.best_refused_ratio;
  evidence.residual_peak_sigma = leftover.peak_sigma;
  verdict.effect = verdict.effects.front().effect;
  const std::string left = GapBandsText(nominal, result->gap, true);
  if (!verdict.alternatives.empty()) {
    verdict.status = VerdictStatus::kAmbiguous;
    verdict.reason = "another combination explains the data as well: " +
                     CombinationText(verdict.alternatives.front());
  } else if (leftover.structured) {
    verdict.status = VerdictStatus::kPartial;
    verdict.reason = "a structured gap remains after " + CombinationText(verdict.effects) +
                     (left.empty() ? std::string() : ": " + left);
  } else {
    verdict.status = VerdictStatus::kExplained;
    verdict.reason = CombinationText(verdict.effects) + " leaves no structured gap out of fold";
  }
  verdict.where = verdict.effects.front().where;
  if (verdict.status == VerdictStatus::kPartial && !left.empty())
    verdict.where += "; left: " + left;
  verdict.confidence = Confidence(verdict.status, static_cast<int>(chosen.terms.size()), evidence);
  Summarise(result);
}

}  // namespace rdesign::diagnosis::internal
