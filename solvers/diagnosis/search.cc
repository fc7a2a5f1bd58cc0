#include "diagnosis/search.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <optional>
#include <thread>

namespace rdesign::diagnosis::internal {
namespace {

// Starts of a screened term that are fitted (the best by their cost as they stand).
constexpr size_t kFittedStarts = 3;

double Bic(double chi2, int parameters, int residuals) {
  return chi2 + parameters * std::log(static_cast<double>(std::max(residuals, 1)));
}

// Runs task(i) for i in [0, count) on `threads` threads (the fits share nothing mutable).
template <typename Task>
void ParallelFor(int count, int threads, const Task& task) {
  threads = std::max(1, std::min(threads, count));
  if (threads == 1) {
    for (int i = 0; i < count; ++i) task(i);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      for (int i = next++; i < count; i = next++) task(i);
    });
  }
  for (auto& thread : pool) thread.join();
}

// A fitted structure with its training fit only (no cross-validation yet).
FittedModel Trained(const Dataset& data, std::vector<TermPtr> terms, FitOutcome fit) {
  FittedModel out;
  out.terms = std::move(terms);
  out.fit = std::move(fit);
  if (out.fit.ok()) {
    out.bic = Bic(out.fit.chi2, static_cast<int>(out.fit.theta.size()), out.fit.residuals);
  }
  return out;
}

// Fold k's refit (from the full fit) and its validation score.
void CrossValidateFold(const Dataset& data, const Folds& folds, const FitSettings& settings,
                       size_t k, FittedModel* m, std::vector<double>* score) {
  const Model model(&data, m->terms);
  std::vector<double> theta = m->fit.theta;
  if (!theta.empty()) {
    FitOutcome refit = Fit(model, data, folds.cv[k].fit, theta,
                           std::vector<bool>(theta.size(), true), settings);
    if (refit.ok()) theta = refit.theta;
  }
  (*score)[k] = Evaluate(model, data, folds.cv[k].validation, theta).excess;
  m->fold_theta[k] = std::move(theta);
}

// Cross-validates every model of `models` (all folds of all models in parallel).
void CrossValidate(const Dataset& data, const Folds& folds, const SearchSettings& settings,
                   std::vector<FittedModel*> models) {
  const size_t k_folds = folds.cv.size();
  std::vector<std::vector<double>> scores(models.size(), std::vector<double>(k_folds, 0.0));
  for (auto* m : models) m->fold_theta.assign(k_folds, {});
  ParallelFor(static_cast<int>(models.size() * k_folds), settings.threads, [&](int task) {
    const size_t i = task / k_folds;
    const size_t k = task % k_folds;
    if (models[i]->ok()) CrossValidateFold(data, folds, settings.fit, k, models[i], &scores[i]);
  });
  for (size_t i = 0; i < models.size(); ++i) {
    double sum = 0.0;
    for (double s : scores[i]) sum += s;
    models[i]->cv = std::isfinite(sum) ? sum : std::numeric_limits<double>::infinity();
  }
}

FittedModel NominalOnly(const Dataset& data, const Folds& folds,
                        const SearchSettings& settings) {
  const Model model(&data, {});
  const Score train = Evaluate(model, data, folds.train, {});
  FitOutcome fit;
  fit.success = true;
  fit.chi2 = train.robust;
  fit.residuals = train.residuals;
  fit.converged = true;
  FittedModel out = Trained(data, {}, fit);
  out.bic = fit.chi2;
  CrossValidate(data, folds, settings, {&out});
  return out;
}

// The current model plus `term`: only the term's parameters fitted, from its best starts.
FittedModel Screen(const Dataset& data, const Folds& folds, const FittedModel& current,
                   const TermPtr& term, const StartContext& context, const FitSettings& fit) {
  std::vector<TermPtr> terms = current.terms;
  terms.push_back(term);
  const Model model(&data, terms);
  std::vector<bool> free(model.num_parameters(), false);
  std::fill(free.begin() + current.fit.theta.size(), free.end(), true);
  // Every start is scored as it stands; only the most promising ones are fitted.
  std::vector<std::pair<double, std::vector<double>>> starts;
  for (const auto& start : term->Starts(context)) {
    std::vector<double> theta = current.fit.theta;
    theta.insert(theta.end(), start.begin(), start.end());
    const double cost = Evaluate(model, data, folds.train, theta).robust;
    if (std::isfinite(cost)) starts.push_back({cost, std::move(theta)});
  }
  std::sort(starts.begin(), starts.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  FitOutcome best;
  for (size_t k = 0; k < starts.size() && k < kFittedStarts; ++k) {
    FitOutcome outcome = Fit(model, data, folds.train, starts[k].second, free, fit);
    if (outcome.ok() && outcome.chi2 < best.chi2) best = std::move(outcome);
  }
  return Trained(data, std::move(terms), std::move(best));
}

FittedModel TrainJointly(const Dataset& data, const Folds& folds, std::vector<TermPtr> terms,
                         const std::vector<double>& theta, const FitSettings& settings) {
  const Model model(&data, terms);
  FitOutcome fit = Fit(model, data, folds.train, theta,
                       std::vector<bool>(model.num_parameters(), true), settings);
  return Trained(data, std::move(terms), std::move(fit));
}

// The cross-validation drop an addition must bring over the smaller model's criterion.
double RequiredDrop(double smaller_cv, const SearchSettings& s) {
  return std::max(s.min_improvement_chi2, 0.01 * s.min_improvement_pct * smaller_cv);
}

// On top of friction or backlash, what the current combination leaves within the tolerance of
// their describing functions is not evidence for another effect: the addition must also pay
// with the model set widened by that margin (the largest over the amplitude groups), both
// models cross-validated again on it. The verdict's residual check uses the same margin.
bool PaysBeyondFirstHarmonics(const Dataset& data, const Folds& folds,
                              const FittedModel& current, const FittedModel& grown,
                              const SearchSettings& settings) {
  const auto margin = FirstHarmonicMargin(data, current.terms, current.fit.theta,
                                          settings.first_harmonic_tolerance);
  if (margin.empty()) return true;
  Dataset widened = data;
  for (size_t i = 0; i < widened.allowance.size(); ++i) {
    Eigen::MatrixXd largest = margin.front()[i];
    for (const auto& group : margin) largest = largest.cwiseMax(group[i]);
    widened.allowance[i] += largest;
  }
  FittedModel smaller = current, larger = grown;
  CrossValidate(widened, folds, settings, {&smaller, &larger});
  return smaller.cv - larger.cv >= RequiredDrop(smaller.cv, settings);
}

std::vector<double> WithoutTerm(const FittedModel& m, size_t drop) {
  const Model model(nullptr, m.terms);
  std::vector<double> theta;
  for (size_t k = 0; k < m.terms.size(); ++k) {
    if (k == drop) continue;
    const int begin = model.offset(k);
    theta.insert(theta.end(), m.fit.theta.begin() + begin,
                 m.fit.theta.begin() + begin + m.terms[k]->num_parameters());
  }
  return theta;
}

// After an addition: the earlier term that no longer pays (dropping it raises the
// cross-validation criterion by less than an addition must lower it), if any.
std::optional<FittedModel> DropStep(const Dataset& data, const Folds& folds,
                                    const FittedModel& grown, const SearchSettings& settings,
                                    std::string* note) {
  if (grown.terms.size() < 2) return std::nullopt;
  std::vector<FittedModel> reduced(grown.terms.size() - 1);
  ParallelFor(static_cast<int>(reduced.size()), settings.threads, [&](int k) {
    std::vector<TermPtr> terms = grown.terms;
    terms.erase(terms.begin() + k);
    reduced[k] = TrainJointly(data, folds, terms, WithoutTerm(grown, k), settings.fit);
  });
  std::vector<FittedModel*> pointers;
  for (auto& r : reduced) pointers.push_back(&r);
  CrossValidate(data, folds, settings, pointers);
  int best = -1;
  for (size_t k = 0; k < reduced.size(); ++k) {
    if (!reduced[k].ok()) continue;
    if (reduced[k].cv - grown.cv >= RequiredDrop(reduced[k].cv, settings)) continue;
    if (best < 0 || reduced[k].cv < reduced[best].cv) best = static_cast<int>(k);
  }
  if (best < 0) return std::nullopt;
  *note = "dropped " + std::string(EffectName(grown.terms[best]->effect())) + " at " +
          grown.terms[best]->where() + ": it no longer pays once " +
          std::string(EffectName(grown.terms.back()->effect())) + " is in";
  return reduced[best];
}

// The alternative to `chosen` in which its term `k` is replaced by `runner`'s last term.
std::optional<FittedModel> Replaced(const Dataset& data, const Folds& folds,
                                    const FittedModel& chosen, size_t k,
                                    const FittedModel& runner, const SearchSettings& settings) {
  const TermPtr& term = runner.terms.back();
  for (size_t q = 0; q < chosen.terms.size(); ++q) {
    if (q != k && Conflicts(*chosen.terms[q], *term)) return std::nullopt;
  }
  std::vector<TermPtr> terms = chosen.terms;
  terms[k] = term;
  std::vector<double> theta = WithoutTerm(chosen, k);
  const int own = Model(nullptr, runner.terms).offset(runner.terms.size() - 1);
  theta.insert(theta.begin() + Model(nullptr, terms).offset(k), runner.fit.theta.begin() + own,
               runner.fit.theta.end());
  FittedModel alternative = FitJointly(data, folds, terms, theta, settings);
  if (!alternative.ok()) return std::nullopt;
  return alternative;
}

// Combinations the cross-validation cannot tell from the chosen one: the chosen model with one
// step's winner replaced by that step's best cross-validated runner-up of another effect.
void FindAlternatives(const Dataset& data, const Folds& folds, const SearchSettings& settings,
                      SearchTrace* trace) {
  const FittedModel chosen = trace->final_model();
  for (size_t step = 0; step + 1 < trace->steps.size(); ++step) {
    const TermPtr winner = trace->steps[step + 1].terms.back();
    const Screened* runner = nullptr;
    for (const auto& s : trace->screened[step]) {
      if (!s.refitted || !s.model.ok() || s.term->effect() == winner->effect()) continue;
      if (runner == nullptr || s.model.cv < runner->model.cv) runner = &s;
    }
    auto at = std::find(chosen.terms.begin(), chosen.terms.end(), winner);
    if (runner == nullptr || at == chosen.terms.end()) continue;
    auto alternative = Replaced(data, folds, chosen, at - chosen.terms.begin(), runner->model,
                                settings);
    if (!alternative) continue;
    const double required = RequiredDrop(std::max(alternative->cv, chosen.cv), settings);
    // A rival with more parameters must buy a better training fit with them, at least the chi^2
    // a useless parameter brings (1 each); otherwise the smaller combination suffices (e.g. a
    // gear play wide enough to stay disengaged fits a gain change as well, with one more).
    const int extra = Model(nullptr, alternative->terms).num_parameters() -
                      Model(nullptr, chosen.terms).num_parameters();
    const bool pays_for_itself = extra <= 0 || alternative->fit.chi2 <= chosen.fit.chi2 - extra;
    if (pays_for_itself && std::abs(alternative->bic - chosen.bic) < settings.ambiguity_delta_bic &&
        std::abs(alternative->cv - chosen.cv) < required) {
      trace->alternatives.push_back(std::move(*alternative));
    }
  }
}

// Frequencies where `grown` departs from `current` by more than the model set plus
// `visible_sigma` noise sigmas (in some channel and amplitude group).
int VisibleFrequencies(const Dataset& data, const Folds& folds, const FittedModel& current,
                       const FittedModel& grown, double visible_sigma) {
  std::vector<SmallMatrix> before;
  std::vector<SmallMatrix> after;
  if (!Model(&data, current.terms).Evaluate(current.fit.theta.data(), folds.train, &before) ||
      !Model(&data, grown.terms).Evaluate(grown.fit.theta.data(), folds.train, &after)) {
    return 0;
  }
  std::vector<bool> visible(data.omega.size(), false);
  for (size_t k = 0; k < folds.train.size(); ++k) {
    const Point& p = folds.train[k];
    for (int r = 0; r < data.rows; ++r) {
      for (int c = 0; c < data.cols; ++c) {
        const double limit = data.allowance[p.frequency](r, c) +
                             visible_sigma * data.noise[p.group][p.frequency](r, c);
        if (Magnitude(after[k](r, c) - before[k](r, c)) > limit) visible[p.frequency] = true;
      }
    }
  }
  return static_cast<int>(std::count(visible.begin(), visible.end(), true));
}

// A term of `m` whose fitted value sits at an end of its search range (Describe's slope is NaN
// there): the fit pushed it as far as it may go, so the data do not show that effect, only
// that bending the model this way helps (a gear of no play on a motor of 2 % of the inertia
// taking up what a friction's sticking leaves). A damping ratio at zero is not such an end:
// no damping is a physical limit, and a real mode can be lighter than the data resolve.
bool PinnedAtRangeEnd(const FittedModel& m, const TermPtr& term) {
  const Model model(nullptr, m.terms);
  for (size_t k = 0; k < m.terms.size(); ++k) {
    if (m.terms[k] != term) continue;
    std::vector<FittedParameter> values;
    std::vector<double> slopes;
    term->Describe(m.fit.theta.data() + model.offset(k), &values, &slopes);
    for (size_t q = 0; q < slopes.size() && q < values.size(); ++q) {
      const bool undamped = values[q].name.find("damping_ratio") != std::string::npos &&
                            values[q].value < 1e-3;
      if (std::isnan(slopes[q]) && !undamped) return true;
    }
    return false;
  }
  return false;
}

bool SameTerms(const std::vector<TermPtr>& a, const std::vector<TermPtr>& b) {
  if (a.size() != b.size()) return false;
  for (const auto& t : a) {
    if (std::find(b.begin(), b.end(), t) == b.end()) return false;
  }
  return true;
}

// One forward step: every allowed term screened, the best few refitted and cross-validated.
std::vector<Screened> ScreenStep(const Dataset& data, const Library& library, const Folds& folds,
                                 const FittedModel& current, const std::vector<TermPtr>& dropped,
                                 const StartContext& context, const SearchSettings& settings) {
  std::vector<Screened> screened;
  for (const auto& term : library.terms) {
    bool allowed = std::find(dropped.begin(), dropped.end(), term) == dropped.end();
    for (const auto& t : current.terms) allowed = allowed && !Conflicts(*t, *term);
    if (allowed) screened.push_back(Screened{term, {}, false});
  }
  ParallelFor(static_cast<int>(screened.size()), settings.threads, [&](int i) {
    screened[i].model = Screen(data, folds, current, screened[i].term, context, settings.fit);
  });
  std::stable_sort(screened.begin(), screened.end(), [](const Screened& a, const Screened& b) {
    if (a.model.ok() != b.model.ok()) return a.model.ok();
    return a.model.bic < b.model.bic;
  });
  const int refits = std::min<int>(settings.shortlist, static_cast<int>(screened.size()));
  ParallelFor(refits, settings.threads, [&](int i) {
    if (!screened[i].model.ok()) return;
    FittedModel joint = TrainJointly(data, folds, screened[i].model.terms,
                                     screened[i].model.fit.theta, settings.fit);
    if (joint.ok() && joint.fit.chi2 <= screened[i].model.fit.chi2) screened[i].model = joint;
    screened[i].refitted = true;
  });
  std::vector<FittedModel*> shortlisted;
  for (int i = 0; i < refits; ++i) {
    if (screened[i].refitted) shortlisted.push_back(&screened[i].model);
  }
  CrossValidate(data, folds, settings, shortlisted);
  return screened;
}

}  // namespace

FittedModel FitJointly(const Dataset& data, const Folds& folds, std::vector<TermPtr> terms,
                       const std::vector<double>& theta, const SearchSettings& settings) {
  if (terms.empty()) return NominalOnly(data, folds, settings);
  FittedModel out = TrainJointly(data, folds, std::move(terms), theta, settings.fit);
  if (out.ok()) CrossValidate(data, folds, settings, {&out});
  return out;
}

std::vector<std::vector<SmallMatrix>> OutOfFoldValues(const Dataset& data, const Folds& folds,
                                                      const FittedModel& m) {
  const Model model(&data, m.terms);
  std::vector<std::vector<SmallMatrix>> out(
      data.measured.size(), std::vector<SmallMatrix>(data.omega.size()));
  auto fill = [&](const std::vector<Point>& points, const std::vector<double>& theta) {
    std::vector<SmallMatrix> values;
    if (!model.Evaluate(theta.data(), points, &values)) return;
    for (size_t k = 0; k < points.size(); ++k) {
      out[points[k].group][points[k].frequency] = values[k];
    }
  };
  fill(folds.test, m.fit.theta);
  for (size_t k = 0; k < folds.cv.size(); ++k) {
    fill(folds.cv[k].validation, k < m.fold_theta.size() ? m.fold_theta[k] : m.fit.theta);
  }
  return out;
}

StatusOr<SearchTrace> SearchEffects(const Dataset& data, const Library& library,
                                    const Folds& folds, const SearchSettings& settings,
                                    const StartContextFn& start_context,
                                    const RunControl& control) {
  SearchTrace trace;
  trace.steps.push_back(NominalOnly(data, folds, settings));
  std::vector<TermPtr> dropped;
  const int max_steps = settings.max_effects + 2;
  for (int step = 0; step < max_steps; ++step) {
    const FittedModel current = trace.steps.back();
    if (static_cast<int>(current.terms.size()) >= settings.max_effects) break;
    control.Report(static_cast<double>(step) / max_steps, "searching effect combinations");
    RDESIGN_RETURN_IF_ERROR(control.Check("diagnosis search"));
    const StartContext context = start_context(Model(&data, current.terms), current.fit.theta);
    std::vector<Screened> screened =
        ScreenStep(data, library, folds, current, dropped, context, settings);
    const Screened* best = nullptr;
    const Screened* pinned = nullptr;
    for (const auto& s : screened) {
      if (!s.refitted || !s.model.ok() || !(s.model.bic < current.bic)) continue;
      if (best != nullptr && !(s.model.cv < best->model.cv)) continue;
      if (PinnedAtRangeEnd(s.model, s.term)) {
        if (pinned == nullptr || s.model.cv < pinned->model.cv) pinned = &s;
        continue;
      }
      if (VisibleFrequencies(data, folds, current, s.model, settings.visible_sigma) <
          settings.visible_points) {
        continue;
      }
      best = &s;
    }
    if (pinned != nullptr && (best == nullptr || pinned->model.cv < best->model.cv)) {
      trace.notes.push_back("not added: " + std::string(EffectName(pinned->term->effect())) +
                            " at " + pinned->term->where() +
                            ", whose fit sits at the end of a parameter's range");
    }
    const double required = RequiredDrop(current.cv, settings);
    trace.records.push_back({current.cv, required, nullptr});
    const double drop = best == nullptr ? 0.0 : current.cv - best->model.cv;
    if (best != nullptr && drop >= required &&
        !PaysBeyondFirstHarmonics(data, folds, current, best->model, settings)) {
      trace.notes.push_back("stopped: the best further effect, " +
                            std::string(EffectName(best->term->effect())) + " at " +
                            best->term->where() +
                            ", does not pay beyond the first-harmonic tolerance of the "
                            "friction or backlash already in");
      trace.screened.push_back(std::move(screened));
      break;
    }
    if (best == nullptr || drop < required) {
      trace.best_refused_ratio = std::max(0.0, drop / required);
      trace.notes.push_back(
          best == nullptr
              ? "no further effect lowers the training BIC and moves the model visibly beyond the "
                "model set"
              : "stopped: the best further effect, " +
                    std::string(EffectName(best->term->effect())) + " at " + best->term->where() +
                    ", lowers the cross-validation criterion by " + std::to_string(drop) +
                    " (needs " + std::to_string(required) + ")");
      trace.screened.push_back(std::move(screened));
      break;
    }
    trace.last_accept_ratio = drop / required;
    trace.records.back().chosen = best->term;
    FittedModel next = best->model;
    trace.screened.push_back(std::move(screened));
    std::string note;
    if (auto reduced = DropStep(data, folds, next, settings, &note)) {
      for (const auto& t : next.terms) {
        if (std::find(reduced->terms.begin(), reduced->terms.end(), t) == reduced->terms.end()) {
          dropped.push_back(t);
        }
      }
      trace.notes.push_back(note);
      next = std::move(*reduced);
    }
    if (SameTerms(next.terms, current.terms)) break;
    trace.steps.push_back(std::move(next));
  }
  FindAlternatives(data, folds, settings, &trace);
  return trace;
}

}  // namespace rdesign::diagnosis::internal
