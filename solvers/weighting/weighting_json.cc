#include "rdesign/weighting/weighting_json.h"

#include <cmath>
#include <complex>

#include "rdesign/stewart/stewart_json.h"

namespace rdesign::weighting {
namespace {

using io::JsonCursor;
using io::NumberRule;
using nlohmann::json;

void ReadWcOptions(const JsonCursor& cursor, WcFitOptions* options) {
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object {\"method\", \"max_overbound_db\", \"max_order\", "
                "\"order\", \"points_per_decade\"}");
    return;
  }
  cursor.ExpectOnlyKeys({"method", "max_overbound_db", "max_order", "order", "points_per_decade"});
  if (auto c = cursor.OptionalMember("method")) {
    const std::string method = c->AsEnum({"minimax_sections", "log_chebyshev_lp"});
    options->method =
        method == "log_chebyshev_lp" ? WcMethod::kLogChebyshevLp : WcMethod::kMinimax;
  }
  if (auto c = cursor.OptionalMember("max_overbound_db")) {
    options->max_overbound_db = c->AsNumber(NumberRule::Positive());
  }
  if (auto c = cursor.OptionalMember("max_order")) {
    options->max_order = static_cast<int>(c->AsInteger(1, 8));
  }
  if (auto c = cursor.OptionalMember("order")) options->order = static_cast<int>(c->AsInteger(1, 8));
  if (auto c = cursor.OptionalMember("points_per_decade")) {
    options->points_per_decade = static_cast<int>(c->AsInteger(5, 200));
  }
}

void ReadOptions(const JsonCursor& cursor, WeightingOptions* options) {
  if (!cursor.valid()) return;
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object of options");
    return;
  }
  for (const char* replaced : {"wc_order", "wc_check_density", "wc_fit_density"}) {
    if (auto c = cursor.OptionalMember(replaced)) {
      c->Fail("replaced by options.wc (order, max_order, max_overbound_db, points_per_decade): "
              "W_c's order is searched and its bound proven on the whole axis "
              "(docs/weighting.md)");
    }
  }
  cursor.ExpectOnlyKeys({"error_form", "wc", "kp_range", "kp_start", "baseline_kp_grid",
                         "reference_grid_count", "max_iterations"});
  if (auto c = cursor.OptionalMember("error_form")) {
    const std::string form = c->AsEnum({"input_inverse_multiplicative",
                                        "output_inverse_multiplicative", "input_multiplicative",
                                        "additive"});
    for (ErrorForm candidate :
         {ErrorForm::kInputInverseMultiplicative, ErrorForm::kOutputInverseMultiplicative,
          ErrorForm::kInputMultiplicative, ErrorForm::kAdditive}) {
      if (ErrorFormName(candidate) == form) options->error_form = candidate;
    }
  }
  if (auto c = cursor.OptionalMember("wc")) ReadWcOptions(*c, &options->wc);
  if (auto c = cursor.OptionalMember("kp_range")) {
    if (c->valid() && !c->IsObject()) c->Fail("expected {\"min\", \"max\"}");
    c->ExpectOnlyKeys({"min", "max"});
    options->joint.kp_min = c->Member("min").AsNumber(NumberRule::Positive());
    const JsonCursor max = c->Member("max");
    options->joint.kp_max = max.AsNumber(NumberRule::Positive());
    if (cursor.ok()) {
      max.Require(options->joint.kp_max > options->joint.kp_min,
                  "must be greater than min (" + io::FormatNumber(options->joint.kp_min) + ")");
    }
  }
  if (auto c = cursor.OptionalMember("kp_start"))
    options->joint.kp_start = c->AsNumber(NumberRule::Positive());
  if (auto c = cursor.OptionalMember("baseline_kp_grid")) {
    options->baseline_kp_grid = io::ReadFrequencyGrid(*c, 1);
  }
  if (auto c = cursor.OptionalMember("reference_grid_count")) {
    options->reference_grid_count = static_cast<int>(c->AsInteger(0, 100000));
    c->Require(options->reference_grid_count != 1, "must be 0 (skip) or >= 2");
  }
  if (auto c = cursor.OptionalMember("max_iterations")) {
    options->joint.max_iterations = static_cast<int>(c->AsInteger(1, 10000));
  }
}

json Poly(const Polynomial& p) { return p.ToVector(); }

json TfJson(const TransferFunction& tf) {
  return {{"num", Poly(tf.num())}, {"den", Poly(tf.den())}};
}

json TmJson(const TransferMatrix& tm, const std::string& definition) {
  json entries = json::array();
  for (int r = 0; r < tm.rows(); ++r) {
    json row = json::array();
    for (int c = 0; c < tm.cols(); ++c) row.push_back(TfJson(tm.at(r, c)));
    entries.push_back(row);
  }
  return {
      {"rows", tm.rows()}, {"cols", tm.cols()}, {"entries", entries}, {"definition", definition}};
}

json Roots(const std::vector<std::complex<double>>& roots) {
  json out = json::array();
  for (const std::complex<double>& r : roots) out.push_back({r.real(), r.imag()});
  return out;
}

json Db(const WcFit& wc) {
  return {{"max", wc.band_overbound_max_db},
          {"mean", wc.band_overbound_mean_db},
          {"min", wc.band_overbound_min_db}};
}

json WcJson(const WcFit& wc) {
  json out = TfJson(wc.wc);
  out["gain"] = wc.weight.gain;
  out["integrators"] = wc.weight.integrators;
  out["zeros"] = Roots(wc.weight.zeros);
  out["poles"] = Roots(wc.weight.poles);
  out["order"] = wc.weight.order();
  out["form"] = "gain * prod(s - zeros) / (s^integrators * prod(s - poles)), roots as [re, im]";
  out["summary"] = wc.summary;
  return out;
}

// Where and how |W_c| >= f was proven, and the order search.
json WcBoundJson(const WcFit& wc) {
  const WcProof& p = wc.proof;
  json trials = json::array();
  for (const WcOrderTrial& t : wc.trials) {
    trials.push_back(
        {{"order", t.order}, {"overbound_max_db", t.overbound_max_db}, {"proven", t.proven}});
  }
  return {{"method", wc.method},
          {"proven", p.ratio_lower >= 1.0},
          {"complete", p.complete},
          {"overbound_min_db", wc.overbound_min_db},
          {"overbound_max_db", wc.overbound_max_db},
          {"meets_tolerance", wc.meets_tolerance},
          {"min_at_rad_s", std::isfinite(p.frequency_of_min) ? json(p.frequency_of_min)
                                                              : json(nullptr)},
          {"intervals_from_rad_s", p.tail_low_rad_s},
          {"intervals_to_rad_s", p.tail_high_rad_s},
          {"intervals", p.intervals},
          {"max_depth", p.max_depth},
          {"low_asymptote", {{"w_Wc", p.low_limit_wc}, {"w_f", p.low_limit_f}}},
          {"high_asymptote", {{"Wc", p.high_limit_wc}, {"f", p.high_limit_f}}},
          {"orders_tried", trials},
          {"removed_pairs", wc.removed_pairs}};
}

json FitJson(const CoverFit& fit) {
  return {{"method", fit.method},
          {"kp", fit.kp},
          {"b_prime", fit.b_prime},
          {"c1", fit.c1},
          {"c2", fit.c2},
          {"objective", fit.objective},
          {"min_margin", fit.min_margin},
          {"d", fit.d},
          {"summary", fit.summary}};
}

std::string ErrorFormDefinition(ErrorForm form) {
  switch (form) {
    case ErrorForm::kInputInverseMultiplicative:
      return "input_inverse_multiplicative: X_k = P_k^-1 (P0 - P_k), the model "
             "P = P0 (I + X)^-1 of eq. (7) and (13), where the weight is used";
    case ErrorForm::kOutputInverseMultiplicative:
      return "output_inverse_multiplicative: X_k = (P0 - P_k) P_k^-1, the model "
             "P = (I + X)^-1 P0 (eq. (8)'s e = v - y = X y; not the model of eq. (13))";
    case ErrorForm::kInputMultiplicative:
      return "input_multiplicative: X_k = P0^-1 (P_k - P0), the model P = P0 (I + X)";
    case ErrorForm::kAdditive:
      return "additive: X_k = P_k - P0 (rad/V, not normalised), the model P = P0 + X";
  }
  return "";
}

constexpr const char* kWtmDefinition = "W_c(s) (c1 s^2 + c2 s) [[0, 1], [1, 0]] G0(s)";

}  // namespace

StatusOr<WeightingRequest> ParseWeightingRequest(const json& request) {
  const JsonCursor root = JsonCursor::Root(request);
  WeightingRequest out;
  if (!root.IsObject()) {
    return InvalidArgument("$", "a weighting request must be a JSON object");
  }
  root.ExpectOnlyKeys(
      {"version", "plant", "perturbation", "experiments", "frequencies_rad_s", "options"});
  if (auto v = root.OptionalMember("version")) {
    if (v->IsNumber()) {
      const double version = v->AsNumber();
      v->Require(version == 1.0,
                 "only version 1 is supported (got " + io::FormatNumber(version) + ")");
    } else {
      v->Fail("expected the number 1");
    }
  }
  out.plant = stewart::ReadStewartPlant(root.Member("plant"));
  if (auto p = root.OptionalMember("perturbation")) {
    out.perturbation = stewart::ReadPerturbationSpec(*p);
  }
  std::optional<JsonCursor> experiments = root.OptionalMember("experiments");
  if (experiments) {
    out.experiments = io::ReadFrd(*experiments);
    if (root.ok()) {
      experiments->Member("inputs").Require(out.experiments->num_inputs() == 2,
                                            "the DIDO plant has 2 inputs (u_1, u_2)");
      experiments->Member("outputs").Require(out.experiments->num_outputs() == 2,
                                             "the DIDO plant has 2 outputs (theta_1, theta_2)");
      experiments->Member("frequencies_rad_s")
          .Require(out.experiments->num_frequencies() >= 2, "at least 2 frequencies are needed");
    }
  }
  if (root.ok() && !out.perturbation && !out.experiments) {
    root.Fail("give \"perturbation\" (perturbed models), \"experiments\" (frd/1) or both");
  }
  std::optional<JsonCursor> grid = root.OptionalMember("frequencies_rad_s");
  if (grid) {
    out.frequencies_rad_s = io::ReadFrequencyGrid(*grid, 2);
  } else if (root.ok()) {
    if (out.experiments) {
      out.frequencies_rad_s = out.experiments->frequencies_rad_s;
    } else {
      root.Member("frequencies_rad_s");  // records "missing required key"
    }
  }
  if (root.ok() && grid && out.experiments &&
      out.experiments->frequencies_rad_s != out.frequencies_rad_s) {
    grid->Fail("must equal $.experiments.frequencies_rad_s when both are given (or leave it out)");
  }
  if (auto o = root.OptionalMember("options")) ReadOptions(*o, &out.options);
  RDESIGN_RETURN_IF_ERROR(root.status());
  // Cross-checks the cursor cannot express; paths are made absolute.
  if (Status s = out.Validate(); !s.ok()) {
    return InvalidArgument("$." + s.field_path(), s.message());
  }
  return out;
}

json WeightingResultToJson(const WeightingRequest& request, const WeightingResult& result) {
  json out;
  out["schema"] = kWeightingResultSchema;
  out["summary"] = result.summary;
  const CoverFit& fit = result.ceres;
  out["kp"] = fit.kp;
  out["b_prime"] = fit.b_prime;
  out["c1"] = fit.c1;
  out["c2"] = fit.c2;
  out["objective"] = fit.objective;
  out["min_margin"] = fit.min_margin;
  out["frequencies_rad_s"] = result.problem.frequencies_rad_s;
  out["e"] = result.problem.e;
  out["d"] = fit.d;
  out["sigma_max_G0"] = result.problem.sigma_g0;
  out["worst_source"] = result.worst_source;
  if (result.wc.is_success()) {
    out["Wc"] = WcJson(result.wc);
    out["Wc_overbound_db"] = Db(result.wc);
    out["Wc_bound"] = WcBoundJson(result.wc);
    out["Wc_check"] = {{"frequencies_rad_s", result.wc.check_frequencies_rad_s},
                       {"f", result.wc.f},
                       {"Wc_magnitude", result.wc.wc_magnitude}};
    out["Wtm"] = TmJson(result.wtm, kWtmDefinition);
  } else {
    // c1 = 0: the bound is the constant b', (c1 s^2 + c2 s) vanishes and there is no unified
    // weight to form; said so rather than invented.
    out["Wc"] = nullptr;
    out["Wc_overbound_db"] = nullptr;
    out["Wc_bound"] = nullptr;
    out["Wtm"] = nullptr;
    out["Wc_summary"] = result.wc.summary;
  }
  out["G0"] = TmJson(result.g0, "nominal speed response (I + G1 G2)^-1 G1");
  out["solver"] = {{"method", fit.method},
                   {"start_kp", fit.start_kp},
                   {"starts", fit.grid_size},
                   {"iterations", fit.iterations},
                   {"cost_evaluations", fit.evaluations},
                   {"summary", fit.summary}};
  json baseline = FitJson(result.baseline);
  baseline["kp_grid_size"] = result.baseline.grid_size;
  if (result.baseline_wc.is_success()) {
    baseline["Wc"] = WcJson(result.baseline_wc);
    baseline["Wc_overbound_db"] = Db(result.baseline_wc);
    baseline["Wc_bound"] = WcBoundJson(result.baseline_wc);
    baseline["Wtm"] = TmJson(result.baseline_wtm, kWtmDefinition);
  } else {
    baseline["Wc"] = nullptr;
    baseline["Wc_summary"] = result.baseline_wc.summary;
  }
  out["baseline"] = baseline;
  if (result.reference.is_success()) {
    json reference = FitJson(result.reference);
    reference.erase("d");
    reference["kp_grid_size"] = result.reference.grid_size;
    out["reference_grid"] = reference;
  }
  if (result.in_band.is_success()) {
    json in_band = FitJson(result.in_band);
    in_band.erase("d");
    in_band["objective_ratio"] = result.in_band.objective / fit.objective;
    out["kp_in_band"] = in_band;
  } else {
    out["kp_in_band"] = nullptr;
  }
  out["warnings"] = result.warnings;
  out["models"] = {{"perturbed", result.num_models}, {"experiments", result.num_experiments}};
  out["timing_ms"] = {{"errors", result.timing.errors_ms},
                      {"baseline", result.timing.baseline_ms},
                      {"ceres", result.timing.ceres_ms},
                      {"in_band", result.timing.in_band_ms},
                      {"reference_grid", result.timing.reference_ms},
                      {"wc", result.timing.wc_ms},
                      {"baseline_wc", result.timing.baseline_wc_ms},
                      {"total", result.timing.total_ms}};
  json interpretation;
  interpretation["error_form"] = std::string(ErrorFormName(request.options.error_form));
  interpretation["e"] =
      "e_i = max over models and experiments k of sigma_max(X_k(j w_i)) (worst input "
      "direction), " + ErrorFormDefinition(request.options.error_form);
  interpretation["plant"] =
      "math-notes A.1: P = (1/s) (I + G1 G2)^-1 G1 diag(KV); the paper's loads J1, J2, J3 read "
      "as J_1, J12, J_2";
  if (request.perturbation) {
    interpretation["perturbation"] =
        std::string(stewart::DistributionName(request.perturbation->distribution)) +
        (request.perturbation->distribution == stewart::Distribution::kUniform
             ? ": delta ~ U(-r, r)"
             : ": delta ~ N(0, r^2) truncated at 3 sigma") +
        "; X = X0 (1 + delta); " +
        (request.perturbation->common_legs
             ? std::string("both legs get the same deltas (legs: common)")
             : std::string("leg parameters drawn independently per leg")) +
        " ('J' = each leg's inertia); J12 drawn once per model";
  }
  interpretation["bound"] =
      "d_i = b' + c1 |-w_i^2 + j kp w_i| sigma_max(G_F0(j w_i)), c2 = kp c1; "
      "sigma_max(G_F0) = sigma_max(G0)";
  interpretation["constraint"] =
      "d_i >= e_i kept exact: (b', c1) is the exact constrained least-squares solution for each "
      "kp (variable projection); Ceres (BFGS) minimises over log kp from a deterministic "
      "multi-start: the convex relaxation's kp, both ends of the kp interval, one per decade";
  interpretation["sign_constraints"] = "b' >= 0 and c1 >= 0 (closure of the paper's > 0)";
  interpretation["baseline"] =
      "paper eq. (10): plain least squares per kp on a grid, no covering constraint; its "
      "min_margin is reported as is";
  interpretation["Wc_target"] =
      "f(w) = sigma_max(b' / (-c1 w^2 + j c2 w) G_F0(jw)^-1) + 1 (eq. 11 with the b' the OCR "
      "dropped)";
  interpretation["Wc_form"] =
      "a pole at s = 0 (f grows like 1/w below the band; it cancels the s of c1 s^2 + c2 s in "
      "W_tm) and equal numerator and denominator degrees (f tends to a constant); every other "
      "pole and zero in the open left half plane; the order is the lowest whose certified "
      "over-bound meets options.wc.max_overbound_db";
  interpretation["Wc_bound"] =
      "|W_c(jw)| >= f(w) proven for every w in (0, inf): branch and bound over log-frequency "
      "intervals with closed-form enclosures of |W_c| and f, the tails below and above them "
      "bounded from the coefficients; the gain is set from the certified minimum of |W_c|/f";
  out["interpretation"] = interpretation;
  return out;
}

StatusOr<json> RunWeighting(const json& request, const RunControl& control) {
  RDESIGN_ASSIGN_OR_RETURN(WeightingRequest parsed, ParseWeightingRequest(request));
  auto result = DesignWeighting(parsed, control);
  if (!result.ok()) {
    // The engine names fields relative to the request root; make them JSON paths.
    const Status& status = result.status();
    if (!status.field_path().empty() && status.field_path()[0] != '$') {
      return Status(status.code(), status.message(), "$." + status.field_path());
    }
    return status;
  }
  return WeightingResultToJson(parsed, *result);
}

io::DesignKind WeightingDesignKind() {
  io::DesignKind kind;
  kind.name = "weighting";
  kind.summary =
      "uncertainty weighting functions of a Stewart-platform DIDO subsystem (Fu, Yao, Han 2009)";
  kind.validate = [](const json& request) { return ParseWeightingRequest(request).status(); };
  kind.run = RunWeighting;
  kind.result_schema = "rdesign/weighting-result/1";
  kind.key_figures = {"/Wc/order", "/Wc/gain", "/Wc_bound/overbound_max_db", "/Wc_bound/proven",
                      "/b_prime"};
  kind.write_artifacts = WriteWeightingArtifacts;
  return kind;
}

}  // namespace rdesign::weighting
