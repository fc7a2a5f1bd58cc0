#include "rdesign/weighting/weighting_json.h"

#include <cmath>

#include "rdesign/stewart/stewart_json.h"

namespace rdesign::weighting {
namespace {

using io::JsonCursor;
using io::NumberRule;
using nlohmann::json;

void ReadOptions(const JsonCursor& cursor, WeightingOptions* options) {
  if (!cursor.valid()) return;
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object of options");
    return;
  }
  cursor.ExpectOnlyKeys({"error_form", "wc_order", "wc_check_density", "wc_fit_density", "kp_range",
                         "kp_start", "baseline_kp_grid", "reference_grid_count", "max_iterations"});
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
  if (auto c = cursor.OptionalMember("wc_order"))
    options->wc.order = static_cast<int>(c->AsInteger(1, 8));
  if (auto c = cursor.OptionalMember("wc_check_density")) {
    options->wc.check_density = static_cast<int>(c->AsInteger(10, 200));
  }
  if (auto c = cursor.OptionalMember("wc_fit_density")) {
    options->wc.fit_density = static_cast<int>(c->AsInteger(10, 400));
  }
  if (cursor.ok() && options->wc.fit_density < options->wc.check_density) {
    // The covering scale must see at least the check grid's density.
    options->wc.fit_density = options->wc.check_density;
  }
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

json WcJson(const WcFit& wc) {
  json out = TfJson(wc.wc);
  out["gain"] = wc.gain;
  out["zeros"] = wc.zeros;
  out["poles"] = wc.poles;
  out["form"] = "gain * prod(s + zeros) / prod(s + poles)";
  out["summary"] = wc.summary;
  return out;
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
    out["Wc_overbound_db"] = {{"max", result.wc.overbound_max_db},
                              {"mean", result.wc.overbound_mean_db},
                              {"min", result.wc.overbound_min_db}};
    out["Wc_check"] = {{"frequencies_rad_s", result.wc.check_frequencies_rad_s},
                       {"f", result.wc.f},
                       {"Wc_magnitude", result.wc.wc_magnitude}};
    out["Wtm"] = TmJson(result.wtm, kWtmDefinition);
  } else {
    // c1 = 0: the bound is the constant b', (c1 s^2 + c2 s) vanishes and there is no unified
    // weight to form; said so rather than invented.
    out["Wc"] = nullptr;
    out["Wc_overbound_db"] = nullptr;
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
    baseline["Wc_overbound_db"] = {{"max", result.baseline_wc.overbound_max_db},
                                   {"mean", result.baseline_wc.overbound_mean_db},
                                   {"min", result.baseline_wc.overbound_min_db}};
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
  out["models"] = {{"perturbed", result.num_models}, {"experiments", result.num_experiments}};
  out["timing_ms"] = {
      {"errors", result.timing.errors_ms}, {"baseline", result.timing.baseline_ms},
      {"ceres", result.timing.ceres_ms},   {"reference_grid", result.timing.reference_ms},
      {"wc", result.timing.wc_ms},         {"total", result.timing.total_ms}};
  json interpretation;
  interpretation["error_form"] = std::string(ErrorFormName(request.options.error_form));
  interpretation["e"] =
      "e_i = max over models and experiments k of sigma_max(E_k(j w_i)) (worst input direction); "
      "output_inverse_multiplicative: E_k = (P0 - P_k) P_k^-1 (the paper's e = v - y = Delta y)";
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
      "real poles and zeros in the open left half plane; gain scaled to "
      "cover f on the fit and check grids";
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
  kind.write_artifacts = WriteWeightingArtifacts;
  return kind;
}

}  // namespace rdesign::weighting
