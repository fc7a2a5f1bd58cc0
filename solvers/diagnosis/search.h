// Internal: the search for the combination of effects that explains a gap. Greedy forward
// selection with a bounded backward step: every term of the library is screened on top of
// the current model (its own parameters fitted on the training points, the rest held), the best
// few by training BIC are refitted jointly and cross-validated, and the one with the lowest
// cross-validation criterion is added if its drop pays; after an addition, dropping an earlier
// term is tried the same way. The training points are every frequency outside the test fold;
// the cross-validation folds partition them, so each validates once. Test points are never
// seen here.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "diagnosis/model.h"
#include "rdesign/core/run_control.h"

namespace rdesign::diagnosis::internal {

struct CrossValidationFold {
  std::vector<Point> fit;         // training points outside this fold
  std::vector<Point> validation;  // this fold's points
};

struct Folds {
  std::vector<Point> train;  // every point outside the test fold
  std::vector<CrossValidationFold> cv;
  std::vector<Point> test;
};

// A model with its fit on the training points and its scores.
struct FittedModel {
  std::vector<TermPtr> terms;
  FitOutcome fit;
  double bic = 0.0;  // training robust chi^2 + k ln n
  // Cross-validation: per fold the parameters refitted without the fold, and the sum over the
  // folds of Score::excess on the fold.
  std::vector<std::vector<double>> fold_theta;
  double cv = 0.0;
  bool ok() const { return fit.ok(); }
};

// One term screened at a step (for the ranking and for alternatives).
struct Screened {
  TermPtr term;
  FittedModel model;  // the current model plus this term; refitted and cross-validated when
                      // shortlisted
  bool refitted = false;
};

struct SearchSettings {
  int max_effects = 3;
  int shortlist = 4;                // terms refitted jointly and cross-validated per step
  double min_improvement_pct = 10;  // an addition must lower the cross-validation criterion
  double min_improvement_chi2 = 8;  // by this percent, and by this much at least
  double ambiguity_delta_bic = 6;
  // An addition must move the model by more than the model set plus this many noise sigmas at
  // `visible_points` training frequencies at least (an effect the stated uncertainty could
  // hide is no finding).
  double visible_sigma = 4;
  int visible_points = 2;
  // On top of friction or backlash, an addition must also pay with the model set widened by
  // this fraction of their effect (FirstHarmonicMargin); 0: no such check.
  double first_harmonic_tolerance = 0;
  int threads = 1;
  FitSettings fit;
};

// One step of the search as it went.
struct StepRecord {
  double cv_before = 0.0;
  double required_drop = 0.0;
  TermPtr chosen;  // null: the step added nothing
};

struct SearchTrace {
  std::vector<FittedModel> steps;               // steps[0]: the nominal; then after each step
  std::vector<std::vector<Screened>> screened;  // per step: every term tried, best BIC first
  std::vector<StepRecord> records;              // per step, as screened
  std::vector<std::string> notes;               // additions refused, terms dropped
  // Combinations that the cross-validation cannot tell from the chosen one.
  std::vector<FittedModel> alternatives;
  // How clearly the last addition paid and how far the best refused one was from paying
  // (cross-validation drop over the required drop; >= 1 pays).
  double last_accept_ratio = 0.0;
  double best_refused_ratio = 0.0;
  const FittedModel& final_model() const { return steps.back(); }
};

// The starts' view of the training data against the current model.
using StartContextFn = std::function<StartContext(const Model&, const std::vector<double>&)>;

StatusOr<SearchTrace> SearchEffects(const Dataset& data, const Library& library,
                                    const Folds& folds, const SearchSettings& settings,
                                    const StartContextFn& start_context,
                                    const RunControl& control);

// Fits every parameter of `terms` on the training points from `theta`, then cross-validates.
FittedModel FitJointly(const Dataset& data, const Folds& folds, std::vector<TermPtr> terms,
                       const std::vector<double>& theta, const SearchSettings& settings);

// The model at every (group, frequency): at training frequencies its value from the fold that
// did not fit them (out of fold), at test frequencies from the fit on all training points.
std::vector<std::vector<SmallMatrix>> OutOfFoldValues(const Dataset& data, const Folds& folds,
                                                      const FittedModel& model);

}  // namespace rdesign::diagnosis::internal
