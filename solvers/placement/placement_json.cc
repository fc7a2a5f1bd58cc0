#include "rdesign/placement/placement_json.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "rdesign/arm/arm_json.h"
#include "rdesign/io/plot.h"

namespace rdesign::placement {
namespace {

using io::JsonCursor;
using io::NumberRule;
using nlohmann::json;

constexpr int kMaxRequestModes = 10;

// A Status from a module's Validate() (relative field) at a JSON path prefix.
Status AtPath(const Status& status, const std::string& prefix) {
  if (status.ok()) return status;
  std::string path = prefix;
  if (!status.field_path().empty()) {
    const std::string& field = status.field_path();
    path += (field[0] == '[' ? "" : ".") + field;
  }
  return Status(status.code(), status.message(), path);
}

void ReadDesignOptions(const JsonCursor& cursor, DesignOptions* options) {
  if (!cursor.valid()) return;
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object of design options");
    return;
  }
  cursor.ExpectOnlyKeys({"objective", "phase_margin", "sigma_margin", "required_sigma",
                         "min_pole_separation", "max_pole_modulus", "enforce_sigma_condition",
                         "spread_weight", "tolerance", "max_iterations"});
  if (auto c = cursor.OptionalMember("objective")) {
    options->objective = c->AsEnum({"max_margin", "min_gain"}) == "min_gain"
                             ? DesignOptions::Objective::kMinGain
                             : DesignOptions::Objective::kMaxMargin;
  }
  NumberRule below_07;
  below_07.at_least = 0.0;
  below_07.less_than = 0.7;
  if (auto c = cursor.OptionalMember("phase_margin")) options->phase_margin = c->AsNumber(below_07);
  if (auto c = cursor.OptionalMember("sigma_margin")) {
    options->sigma_margin = c->AsNumber(NumberRule::NonNegative());
  }
  if (auto c = cursor.OptionalMember("required_sigma")) {
    options->required_sigma = c->AsNumber(NumberRule::NonNegative());
  }
  NumberRule below_one;
  below_one.at_least = 0.0;
  below_one.less_than = 1.0;
  if (auto c = cursor.OptionalMember("min_pole_separation")) {
    options->min_pole_separation = c->AsNumber(below_one);
  }
  if (auto c = cursor.OptionalMember("max_pole_modulus")) {
    options->max_pole_modulus = c->AsNumber(NumberRule::NonNegative());
  }
  if (auto c = cursor.OptionalMember("enforce_sigma_condition")) {
    options->enforce_sigma_condition = c->AsBool();
  }
  if (auto c = cursor.OptionalMember("spread_weight")) {
    NumberRule unit_interval;
    unit_interval.at_least = 0.0;
    unit_interval.at_most = 1.0;
    options->spread_weight = c->AsNumber(unit_interval);
  }
  if (auto c = cursor.OptionalMember("tolerance")) {
    NumberRule rule;
    rule.greater_than = 0.0;
    rule.less_than = 1e-2;
    options->tolerance = c->AsNumber(rule);
  }
  if (auto c = cursor.OptionalMember("max_iterations")) {
    options->max_iterations = static_cast<int>(c->AsInteger(1, 100000));
  }
}

void ReadSimulationOptions(const JsonCursor& cursor, bool* enabled, SimulationOptions* options) {
  if (!cursor.valid()) return;
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object of simulation options");
    return;
  }
  cursor.ExpectOnlyKeys({"enabled", "duration", "time_step", "extra_modes", "theta_initial",
                         "theta_target", "plant_tip_mass", "reaching_rate",
                         "boundary_layer_bandwidth", "output_points", "settling_band",
                         "gravity", "modal_filter"});
  if (auto c = cursor.OptionalMember("enabled")) *enabled = c->AsBool();
  if (auto c = cursor.OptionalMember("duration")) {
    options->duration = c->AsNumber(NumberRule::Between(1e-3, 1000.0));
  }
  if (auto c = cursor.OptionalMember("time_step")) {
    options->time_step = c->AsNumber(NumberRule::Between(0.0, 1.0));
  }
  if (auto c = cursor.OptionalMember("extra_modes")) {
    options->extra_modes = static_cast<int>(c->AsInteger(0, 20));
  }
  const double half_pi = 1.5707963267948966;
  if (auto c = cursor.OptionalMember("theta_initial")) {
    options->theta_initial = c->AsNumber(NumberRule::Between(-half_pi, 0.0));
  }
  if (auto c = cursor.OptionalMember("theta_target")) {
    options->theta_target = c->AsNumber(NumberRule::Between(-half_pi, 0.0));
  }
  if (auto c = cursor.OptionalMember("plant_tip_mass")) {
    options->plant_tip_mass = c->AsNumber(NumberRule::NonNegative());
  }
  if (auto c = cursor.OptionalMember("reaching_rate")) {
    options->reaching_rate = c->AsNumber(NumberRule::Positive());
  }
  if (auto c = cursor.OptionalMember("boundary_layer_bandwidth")) {
    options->boundary_layer_bandwidth = c->AsNumber(NumberRule::NonNegative());
  }
  if (auto c = cursor.OptionalMember("output_points")) {
    options->output_points = static_cast<int>(c->AsInteger(10, 100000));
  }
  if (auto c = cursor.OptionalMember("modal_filter")) {
    options->nominal_shape_filter = c->AsEnum({"nominal_shapes", "exact"}) == "nominal_shapes";
  }
  if (auto c = cursor.OptionalMember("gravity")) {
    options->distributed_gravity = c->AsEnum({"distributed", "paper"}) == "distributed";
  }
  if (auto c = cursor.OptionalMember("settling_band")) {
    NumberRule rule;
    rule.greater_than = 0.0;
    rule.less_than = 1.0;
    options->settling_band = c->AsNumber(rule);
  }
  if (cursor.ok() && std::abs(options->theta_target - options->theta_initial) < 1e-6) {
    cursor.Member("theta_target").Fail("must differ from theta_initial (a regulation step)");
  }
  if (cursor.ok() && options->time_step >= options->duration) {
    cursor.Member("time_step").Fail("must be below the duration");
  }
}

// [[lo, hi], ...] with one interval per mode.
void ReadIntervals(const JsonCursor& cursor, int modes, std::vector<double>* lo,
                   std::vector<double>* hi) {
  const size_t n = cursor.ExpectArraySize(modes, modes);
  lo->assign(modes, 0.0);
  hi->assign(modes, 0.0);
  for (size_t j = 0; j < n && cursor.ok(); ++j) {
    const auto interval = arm::ReadInterval(cursor.Element(j), NumberRule::Any());
    (*lo)[j] = interval.first;
    (*hi)[j] = interval.second;
  }
}

void ReadModal(const JsonCursor& cursor, PlacementRequest* request) {
  if (!cursor.IsObject()) {
    if (cursor.ok()) cursor.Fail("expected an object {\"A\", \"B\", \"phi_e\", \"length\"}");
    return;
  }
  cursor.ExpectOnlyKeys({"A", "B", "phi_e", "length", "g", "A_range", "B_range", "phi_e_range"});
  const std::vector<double> A =
      cursor.Member("A").AsNumberArray(NumberRule::Positive(), 1, kMaxRequestModes);
  const int r = static_cast<int>(A.size());
  const std::vector<double> B = cursor.Member("B").AsNumberArray(NumberRule::NonZero(), r, r);
  const std::vector<double> phi = cursor.Member("phi_e").AsNumberArray(NumberRule::Any(), r, r);
  const double length = cursor.Member("length").AsNumber(NumberRule::Positive());
  double g = 9.80665;
  if (auto c = cursor.OptionalMember("g")) g = c->AsNumber(NumberRule::NonNegative());
  if (!cursor.ok()) return;
  auto modal = arm::MakeModalData(A, B, phi, length, g);
  if (!modal.ok()) {
    // Field "A[3]" -> $.modal.A[3].
    const Status error = modal.status();
    const std::string field = error.field_path();
    const size_t bracket = field.find('[');
    const JsonCursor member = cursor.Member(field.substr(0, bracket));
    if (bracket == std::string::npos) {
      member.Fail(error.message());
    } else {
      member.Size();
      member.Element(std::stoul(field.substr(bracket + 1))).Fail(error.message());
    }
    return;
  }
  request->modal = *modal;
  arm::ModalDataRanges& box = request->modal_box;
  box.A_lo = box.A_hi = A;
  box.B_lo = box.B_hi = B;
  box.phi_e_lo = box.phi_e_hi = phi;
  if (auto c = cursor.OptionalMember("A_range")) ReadIntervals(*c, r, &box.A_lo, &box.A_hi);
  if (auto c = cursor.OptionalMember("B_range")) ReadIntervals(*c, r, &box.B_lo, &box.B_hi);
  if (auto c = cursor.OptionalMember("phi_e_range")) {
    ReadIntervals(*c, r, &box.phi_e_lo, &box.phi_e_hi);
  }
}

json ComplexList(const std::vector<Complex>& values) {
  json list = json::array();
  for (const Complex& v : values) list.push_back({v.real(), v.imag()});
  return list;
}

json CoefficientsToJson(const SwitchingCoefficients& c) {
  return json{{"k", c.k}, {"p0", c.p0}, {"pb0", c.pb0}, {"p", c.p}, {"pb", c.pb}};
}

json ModalToJson(const arm::ModalData& m, int J) {
  json out{{"A", m.A},       {"B", m.B},           {"phi_e", m.phi_e}, {"h", m.h},
           {"beta", m.beta}, {"length", m.length}, {"g", m.g},         {"J", J}};
  if (!m.M.empty()) out["M"] = m.M;
  if (!m.beta_l.empty()) out["beta_l"] = m.beta_l;
  std::vector<double> omega;
  for (double a : m.A) omega.push_back(std::sqrt(a));
  out["omega_rad_s"] = omega;
  return out;
}

json IntervalList(const std::vector<double>& lo, const std::vector<double>& hi) {
  json list = json::array();
  for (size_t j = 0; j < lo.size(); ++j) list.push_back({lo[j], hi[j]});
  return list;
}

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

json PayloadRangeToJson(const PayloadRange& range) {
  return json{{"lo", range.lo},
              {"hi", range.hi},
              {"capped_lo", range.capped_lo},
              {"capped_hi", range.capped_hi}};
}

}  // namespace

StatusOr<PlacementRequest> ParsePlacementRequest(const json& document) {
  const JsonCursor root = JsonCursor::Root(document);
  PlacementRequest request;
  if (!root.IsObject()) {
    if (root.ok()) root.Fail("expected a placement request object");
    return root.status();
  }
  root.ExpectOnlyKeys({"version", "arm", "tip_mass_range", "EI_range", "modal", "modes", "poles",
                       "design", "verification", "simulation"});
  if (auto v = root.OptionalMember("version")) v->AsInteger(1, 1);
  const bool has_arm = root.Has("arm"), has_modal = root.Has("modal");
  if (root.ok() && has_arm == has_modal) {
    root.Fail(has_arm ? "give either \"arm\" or \"modal\", not both"
                      : "missing \"arm\" (physical data) or \"modal\" (modal data)");
  }
  RDESIGN_RETURN_IF_ERROR(root.status());
  request.physical = has_arm;
  if (has_arm) {
    request.arm = arm::ReadFlexibleArm(root.Member("arm"));
    request.modes = static_cast<int>(root.Member("modes").AsInteger(1, kMaxRequestModes));
    const auto mass = arm::ReadInterval(root.Member("tip_mass_range"), NumberRule::NonNegative());
    request.uncertainty.tip_mass_lo = mass.first;
    request.uncertainty.tip_mass_hi = mass.second;
    request.uncertainty.EI_lo = request.uncertainty.EI_hi = request.arm.EI;
    if (auto c = root.OptionalMember("EI_range")) {
      const auto ei = arm::ReadInterval(*c, NumberRule::Positive());
      request.uncertainty.EI_lo = ei.first;
      request.uncertainty.EI_hi = ei.second;
    }
  } else {
    if (root.Has("tip_mass_range") || root.Has("EI_range")) {
      root.Member(root.Has("tip_mass_range") ? "tip_mass_range" : "EI_range")
          .Fail("only with \"arm\"; give modal ranges as modal.A_range, B_range, phi_e_range");
    }
    ReadModal(root.Member("modal"), &request);
    if (auto c = root.OptionalMember("modes")) {
      const int modes = static_cast<int>(c->AsInteger(1, kMaxRequestModes));
      if (root.ok()) {
        c->Require(modes == request.modal.modes(), "must equal the number of modal entries (" +
                                                       std::to_string(request.modal.modes()) + ")");
      }
    }
    request.modes = request.modal.modes();
  }
  if (auto c = root.OptionalMember("poles")) {
    const size_t count = c->ExpectArraySize(2 * request.modes + 3, 2 * request.modes + 3);
    std::vector<Complex> poles;
    for (size_t i = 0; i < count && root.ok(); ++i) {
      const std::vector<double> pair = c->Element(i).AsNumberArray(NumberRule::Any(), 2, 2);
      if (pair.size() == 2) poles.emplace_back(pair[0], pair[1]);
    }
    if (root.ok()) {
      auto set = PoleSet::FromList(poles);
      if (!set.ok()) {
        c->Fail(set.status().message());
      } else {
        request.poles = poles;
      }
    }
  }
  if (auto c = root.OptionalMember("design")) ReadDesignOptions(*c, &request.design);
  if (auto c = root.OptionalMember("verification")) {
    if (c->valid() && !c->IsObject()) c->Fail("expected an object");
    c->ExpectOnlyKeys({"samples", "seed", "payload_search_max", "gravity_slope_scan"});
    if (auto s = c->OptionalMember("gravity_slope_scan")) request.gravity_slope_scan = s->AsBool();
    if (auto s = c->OptionalMember("samples")) {
      request.monte_carlo.samples = static_cast<int>(s->AsInteger(1, 1000000));
    }
    if (auto s = c->OptionalMember("seed")) {
      request.monte_carlo.seed = static_cast<uint64_t>(s->AsInteger(0, INT64_MAX));
    }
    if (auto s = c->OptionalMember("payload_search_max")) {
      request.payload_search_max = s->AsNumber(NumberRule::Positive());
      if (root.ok() && request.physical) {
        s->Require(request.payload_search_max > request.uncertainty.tip_mass_hi,
                   "must exceed tip_mass_range[1]");
      }
    }
  }
  if (auto c = root.OptionalMember("simulation")) {
    ReadSimulationOptions(*c, &request.simulate, &request.simulation);
    if (root.ok() && !request.physical && request.simulate && c->Has("enabled")) {
      c->Member("enabled").Fail("the simulation needs physical \"arm\" data");
    }
  }
  RDESIGN_RETURN_IF_ERROR(root.status());
  if (!request.physical) request.simulate = false;

  // Semantic checks with the modules' own validation, mapped onto JSON paths.
  if (request.physical) {
    RDESIGN_RETURN_IF_ERROR(AtPath(request.uncertainty.Validate(request.arm), "$"));
    if (request.payload_search_max <= 0.0) {
      request.payload_search_max =
          std::max(10.0 * request.uncertainty.tip_mass_hi, request.arm.rho_a * request.arm.length);
    }
    auto range = arm::ComputeModalRange(request.arm, request.uncertainty, request.modes);
    if (!range.ok()) return AtPath(range.status(), "$.arm");
    request.range = *range;
    auto model = arm::BuildArmModel(request.arm, request.modes + request.simulation.extra_modes);
    if (!model.ok()) return AtPath(model.status(), "$.arm");
  } else {
    auto range = arm::ModalRangeFromBox(request.modal, request.modal_box);
    if (!range.ok()) return AtPath(range.status(), "$.modal");
    request.range = *range;
  }
  {
    // Extreme (unphysical) parameters can overflow the modal data; refuse them by name.
    const arm::ModalData& m = request.range.nominal;
    bool finite = std::isfinite(m.h) && std::isfinite(m.beta) && request.range.sup_abs_dA >= 0.0 &&
                  std::isfinite(request.range.sup_abs_dA);
    for (int j = 0; j < m.modes(); ++j) {
      finite = finite && std::isfinite(m.A[j]) && m.A[j] > 0.0 && std::isfinite(m.B[j]) &&
               m.B[j] != 0.0 && std::isfinite(m.phi_e[j]) && (j == 0 || m.A[j] > m.A[j - 1]);
    }
    if (!finite) {
      return InvalidArgument(request.physical ? "$.arm" : "$.modal",
                             "the modal data are not finite, positive and ascending for these "
                             "parameters (overflow: values far outside any physical range)");
    }
  }
  if (Status s = CheckTheorem1Preconditions(request.range.nominal); !s.ok()) {
    return Status(s.code(), s.message(), request.physical ? "$.arm" : "$." + s.field_path());
  }
  RDESIGN_RETURN_IF_ERROR(AtPath(request.design.Validate(), "$.design"));
  RDESIGN_RETURN_IF_ERROR(AtPath(request.simulation.Validate(), "$.simulation"));
  return request;
}

StatusOr<json> RunPlacement(const PlacementRequest& request, const RunControl& control) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  const arm::ModalData& nominal = request.range.nominal;
  const int r = nominal.modes();
  DesignProblem problem;
  problem.nominal = nominal;
  problem.uncertainty = MeasureOf(request.range);
  problem.options = request.design;

  json result;
  result["schema"] = kPlacementResultSchema;
  result["version"] = 1;
  int J = 0;
  for (double a : nominal.A) J += a < nominal.h ? 1 : 0;
  result["modal"] = ModalToJson(nominal, J);
  result["modal_range"] =
      json{{"A", IntervalList(request.range.A_lo, request.range.A_hi)},
           {"B", IntervalList(request.range.B_lo, request.range.B_hi)},
           {"phi_e", IntervalList(request.range.phi_e_lo, request.range.phi_e_hi)},
           {"sup_abs_dA", request.range.sup_abs_dA},
           {"max_rel_dB", request.range.max_rel_dB},
           {"max_rel_d_phiB_over_A", request.range.max_rel_d_phiB_over_A},
           {"order_preserved", request.range.order_preserved},
           {"models_evaluated", request.range.samples}};
  RDESIGN_RETURN_IF_ERROR(control.Check("placement: modal data"));

  // Poles: given, or designed by Ipopt from the Theorem 3 start.
  const Clock::time_point t_design = Clock::now();
  PoleSet poles;
  auto start = Theorem3Start(problem);
  if (start.ok()) {
    result["theorem3_start"] = json{{"poles", ComplexList(start->poles.All())},
                                    {"phase_margin", start->phase_margin},
                                    {"sigma", start->sigma},
                                    {"t", start->rho},
                                    {"zeta", start->zeta},
                                    {"eps", start->eps}};
  } else {
    result["theorem3_start"] = json{{"error", start.status().message()}};
  }
  if (request.poles) {
    RDESIGN_ASSIGN_OR_RETURN(poles, PoleSet::FromList(*request.poles));
    result["design"] = json{{"source", "given poles"}};
  } else {
    const DesignResult design = DesignPoles(problem, control);
    if (!design.is_success()) return design.status;
    poles = design.poles;
    result["design"] = json{{"source", "ipopt"},
                            {"objective", ObjectiveName(request.design.objective)},
                            {"sigma", design.sigma},
                            {"objective_value", design.objective},
                            {"start_objective_value", design.start_objective},
                            {"iterations", design.iterations},
                            {"ipopt_status", design.ipopt_status},
                            {"max_constraint_violation", design.max_constraint_violation},
                            {"max_pole_modulus", design.max_pole_modulus},
                            {"required_sigma", design.required_sigma},
                            {"phase_margin", request.design.phase_margin},
                            {"min_pole_separation", request.design.min_pole_separation},
                            {"summary", design.summary}};
  }
  const Clock::time_point t_coefficients = Clock::now();
  RDESIGN_ASSIGN_OR_RETURN(const SwitchingCoefficients coefficients,
                           ExplicitCoefficients(nominal, poles));
  RDESIGN_ASSIGN_OR_RETURN(const SwitchingCoefficients generic,
                           GenericCoefficients(nominal, poles));
  const Eigen::VectorXd ce = coefficients.AsVector(), cg = generic.AsVector();
  double agreement = 0.0;
  for (int i = 0; i < ce.size(); ++i) {
    agreement = std::max(agreement, std::abs(ce[i] - cg[i]) / std::max(std::abs(ce[i]), 1e-300));
  }
  result["poles"] = ComplexList(poles.All());
  result["coefficients"] = CoefficientsToJson(coefficients);
  result["coefficients_generic"] = CoefficientsToJson(generic);
  const Clock::time_point t_theorem2 = Clock::now();

  const Theorem2Report t2 = EvaluateTheorem2(nominal, poles, problem.uncertainty);
  json conditions = json::object();
  for (const ConditionReport& c : t2.conditions) {
    conditions[c.name] = json{{"statement", c.statement},
                              {"value", c.value},
                              {"verdict", c.holds ? "holds" : "fails"},
                              {"holds", c.holds},
                              {"detail", c.detail}};
  }
  result["theorem2"] = json{{"holds", t2.holds},       {"first_failure", t2.first_failure},
                            {"sigma", t2.sigma},       {"mu", t2.mu},
                            {"eta", t2.eta},           {"J", t2.J},
                            {"kappa_V", t2.kappa_V},   {"v_as_printed_holds", t2.v_as_printed_holds},
                            {"certifies", t2.certifies}, {"certificate", t2.certificate},
                            {"conditions", conditions}};

  // Verification independent of the theorem.
  const Clock::time_point t_verification = Clock::now();
  // How well conditioned the placed eigenvalues are (Bauer-Fike constant, docs/placement.md).
  result["kappa_V"] = t2.kappa_V;
  const std::vector<Complex> wanted = poles.All();
  json verification;
  verification["max_pole_error"] =
      WorstRelativePoleError(wanted, Eigenvalues(SlidingStateMatrix(nominal, coefficients)));
  verification["max_pole_error_generic"] =
      WorstRelativePoleError(wanted, Eigenvalues(SlidingStateMatrix(nominal, generic)));
  verification["coefficient_agreement"] = agreement;
  if (request.gravity_slope_scan) {
    // The paper's secant h = 2g/(pi l) replaces the gravity term (g/l) cos(theta); its local
    // slope over the workspace theta in [-pi/2, 0] is -(g/l) sin(theta), anywhere in [0, g/l]
    // (0 at the horizontal). The sliding motion with the local slope in place of h shows how
    // much the design leans on the secant (Theorem 2 does not consider this error).
    json slopes = json::array(), abscissas = json::array();
    double worst = -std::numeric_limits<double>::infinity();
    const double g_over_l = nominal.g / nominal.length;
    for (int i = 0; i <= 20; ++i) {
      arm::ModalData local = nominal;
      local.h = g_over_l * i / 20.0;
      const double abscissa = SpectralAbscissa(SlidingStateMatrix(local, coefficients));
      slopes.push_back(local.h);
      abscissas.push_back(abscissa);
      worst = std::max(worst,
                       std::isnan(abscissa) ? std::numeric_limits<double>::infinity() : abscissa);
    }
    verification["gravity_slope_scan"] = json{{"h_local", slopes},
                                              {"abscissa", abscissas},
                                              {"worst_abscissa", worst},
                                              {"stable_for_every_local_slope", worst < 0.0}};
  }
  auto monte_carlo_json = [&](const MonteCarloResult& mc) {
    json block{{"samples", mc.samples},
               {"stable_fraction", mc.stable_fraction},
               {"worst_abscissa", mc.worst_abscissa},
               {"seed", request.monte_carlo.seed}};
    if (request.physical) {
      block["worst_tip_mass"] = mc.worst_tip_mass;
      block["worst_EI"] = mc.worst_EI;
    }
    return block;
  };
  if (request.physical) {
    RDESIGN_ASSIGN_OR_RETURN(const PhysicalMonteCarlo mc,
                             MonteCarloPhysical(request.arm, request.uncertainty, r, coefficients,
                                                request.monte_carlo, control));
    verification["monte_carlo"] = monte_carlo_json(mc.exact);
    verification["monte_carlo"]["modal_filter"] = "exact modes of each sample (knows the payload)";
    verification["monte_carlo_nominal_shapes"] = monte_carlo_json(mc.nominal_shapes);
    verification["monte_carlo_nominal_shapes"]["modal_filter"] =
        "nominal mode shapes (the real arm in their coordinates)";
    RDESIGN_ASSIGN_OR_RETURN(
        const PayloadRange stable,
        StablePayloadRange(request.arm, r, coefficients, request.payload_search_max, control));
    verification["stable_payload_range"] = PayloadRangeToJson(stable);
    RDESIGN_ASSIGN_OR_RETURN(
        const PayloadRange stable_nominal,
        StablePayloadRange(request.arm, r, coefficients, request.payload_search_max, control,
                           ModalFilter::kNominalShapes));
    verification["stable_payload_range_nominal_shapes"] = PayloadRangeToJson(stable_nominal);
    verification["payload_search_max"] = request.payload_search_max;
    RDESIGN_ASSIGN_OR_RETURN(const auto theorem, Theorem2PayloadRange(request.arm, r, poles,
                                                                      request.payload_search_max));
    if (theorem) {
      verification["theorem2_payload_range"] = PayloadRangeToJson(*theorem);
      // The range checks the uncertainty conditions (iv, v with Bauer-Fike, vi, 4.4); it is a
      // certificate only where the pole conditions and the premise (2.5) hold as well.
      bool premises = true;
      for (const ConditionReport& c : t2.conditions) {
        if (c.name == "i" || c.name == "ii" || c.name == "iii" || c.name == "2.5") {
          premises = premises && c.holds;
        }
      }
      verification["theorem2_payload_range"]["certificate"] = premises;
      verification["theorem2_payload_range"]["note"] =
          premises ? "Theorem 2 (v by Bauer-Fike) holds for every payload in the range"
                   : "not a certificate: Theorem 2's premises fail for this design (see "
                     "theorem2.certificate); the range shows where its uncertainty conditions "
                     "alone would hold";
      const double t_width = theorem->hi - theorem->lo;
      verification["conservatism_ratio"] = t_width > 0.0 ? (stable.hi - stable.lo) / t_width
                                                         : std::numeric_limits<double>::infinity();
    } else {
      verification["theorem2_payload_range"] = nullptr;
    }
  } else {
    RDESIGN_ASSIGN_OR_RETURN(const MonteCarloResult mc,
                             MonteCarloModal(nominal, request.modal_box, coefficients,
                                             request.monte_carlo, control));
    verification["monte_carlo"] = monte_carlo_json(mc);
  }
  result["verification"] = verification;
  const Clock::time_point t_simulation = Clock::now();

  if (request.simulate) {
    double largest = 0.0;
    for (const Complex& p : wanted) largest = std::max(largest, std::abs(p));
    const SimulationResult sim =
        SimulateClosedLoop(request.arm, request.uncertainty, nominal, coefficients, largest,
                           request.simulation, control);
    if (sim.status.code() == StatusCode::kCancelled ||
        sim.status.code() == StatusCode::kDeadlineExceeded) {
      return sim.status;
    }
    if (!sim.is_success()) {
      result["simulation"] = json{{"error", sim.status.message()}};
    } else {
      result["simulation"] = json{{"settling_time_s", sim.settling_time},
                                  {"settled", sim.settled},
                                  {"overshoot_percent", sim.overshoot_percent},
                                  {"residual_tip_vibration_m", sim.residual_tip_vibration},
                                  {"final_tip_angle_error_rad", sim.final_tip_angle_error},
                                  {"max_abs_torque_Nm", sim.max_abs_torque},
                                  {"rms_torque_Nm", sim.rms_torque},
                                  {"control_energy_N2m2s", sim.control_energy},
                                  {"max_abs_s", sim.max_abs_s},
                                  {"boundary_layer", sim.boundary_layer},
                                  {"time_step_s", sim.time_step},
                                  {"plant_modes", sim.plant_modes},
                                  {"design_modes", r},
                                  {"plant_gravity", request.simulation.distributed_gravity
                                                        ? "distributed (Euler-Bernoulli beam)"
                                                        : "paper (M_j B_j g / l)"},
                                  {"modal_filter", request.simulation.nominal_shape_filter
                                                       ? "nominal mode shapes"
                                                       : "exact modes of the plant"},
                                  {"plant_tip_mass", sim.plant_tip_mass},
                                  {"theta_initial", request.simulation.theta_initial},
                                  {"theta_target", request.simulation.theta_target},
                                  {"traces", json{{"t", sim.time},
                                                  {"theta", sim.theta},
                                                  {"tip_deflection", sim.tip_deflection},
                                                  {"s", sim.s},
                                                  {"torque", sim.torque}}}};
    }
  } else {
    result["simulation"] =
        json{{"skipped", request.physical ? "disabled by the request"
                                          : "modal input has no physical arm to simulate"}};
  }
  const Clock::time_point t_end = Clock::now();
  result["timing_ms"] = json{{"design", Ms(t_design, t_coefficients)},
                             {"coefficients", Ms(t_coefficients, t_theorem2)},
                             {"theorem2", Ms(t_theorem2, t_verification)},
                             {"verification", Ms(t_verification, t_simulation)},
                             {"simulation", Ms(t_simulation, t_end)},
                             {"total", Ms(t0, t_end)}};
  result["interpretation"] =
      json{{"stiffness_integral",
            "A_j = EI int (phi_j'')^2 / M_j (the OCR's phi_j^2 cannot be a "
            "stiffness); equals omega_j^2 of the clamped beam with tip mass"},
           {"signs_2_3",
            "theta'' = ... - k v2 and q_j'' = -B_j (theta'' + h theta) - A_j q_j "
            "(checked: the state matrix's characteristic polynomial equals eq. 3.2)"},
           {"condition_ii_sign", "(-1)^J, as the proof uses (the OCR prints (-1)^j)"},
           {"condition_vi",
            "read with |phi_j0 B_j0|; the sign assumption (2.5) B_j phi_je >= 0 is "
            "checked separately (a clamped beam's mode 2+ violates it)"},
           {"sigma",
            "sigma = -max Re(pole); v compares it with kappa(V) sup|dA_j| (Bauer-Fike): the "
            "paper's Lemma 3 form sup|dA_j| < sigma holds for normal matrices only"},
           {"mode_normalisation", "phi_j(l) > 0 and M_j = rho_a l + m_tip"},
           {"gravity_in_simulation",
            "the plant's modal force is the beam's own, g (rho_a int phi_j + m phi_j(l)) "
            "cos(theta) (simulation.gravity: paper for M_j B_j (g/l) cos(theta)); the "
            "controller uses the paper's, whose secant over [-pi/2, 0] is B_j (h theta + g/l)"},
           {"modal_filter",
            "monte_carlo and stable_payload_range use each payload's exact modes (a filter that "
            "knows the payload); the *_nominal_shapes results and the simulation (by default) "
            "measure in the nominal shapes' coordinates, as a real modal filter does"}};
  return result;
}

StatusOr<json> RunPlacementJson(const json& request, const RunControl& control) {
  RDESIGN_ASSIGN_OR_RETURN(const PlacementRequest parsed, ParsePlacementRequest(request));
  return RunPlacement(parsed, control);
}

StatusOr<std::vector<std::filesystem::path>> WritePlacementArtifacts(
    const json& request, const json& result, const std::filesystem::path& directory,
    const std::string& stem) {
  (void)request;
  std::vector<std::filesystem::path> files;
  try {
    io::Figure poles_figure;
    poles_figure.title =
        "Sliding-mode poles; dashed: -sigma (achieved) and -(1+margin) sup|dA_j| (required)";
    io::Panel panel;
    panel.title = "poles of the sliding motion";
    panel.x_label = "Re [1/s]";
    panel.y_label = "Im [rad/s]";
    io::Series designed;
    designed.label = "designed poles";
    designed.style = "points";
    for (const auto& p : result.at("poles")) {
      designed.x.push_back(p.at(0).get<double>());
      designed.y.push_back(p.at(1).get<double>());
    }
    panel.series.push_back(designed);
    if (result.contains("theorem3_start") && result["theorem3_start"].contains("poles")) {
      io::Series start;
      start.label = "Theorem 3 start";
      start.style = "points";
      for (const auto& p : result["theorem3_start"]["poles"]) {
        start.x.push_back(p.at(0).get<double>());
        start.y.push_back(p.at(1).get<double>());
      }
      panel.series.push_back(start);
    }
    io::Series interlacing;
    interlacing.label = "j sqrt(h), j sqrt(A_j)";
    interlacing.style = "points";
    const json& modal = result.at("modal");
    interlacing.x.push_back(0.0);
    interlacing.y.push_back(std::sqrt(modal.at("h").get<double>()));
    for (const auto& w : modal.at("omega_rad_s")) {
      interlacing.x.push_back(0.0);
      interlacing.y.push_back(w.get<double>());
    }
    panel.series.push_back(interlacing);
    panel.vertical_lines.push_back(-result.at("theorem2").at("sigma").get<double>());
    if (result.contains("design") && result["design"].contains("required_sigma") &&
        result["design"]["required_sigma"].get<double>() > 0.0) {
      // The sigma condition v needs (sup |dA_j| with margin): poles right of it do not cover
      // the stated uncertainty by Theorem 2.
      panel.vertical_lines.push_back(-result["design"]["required_sigma"].get<double>());
    }
    poles_figure.panels.push_back(panel);
    RDESIGN_ASSIGN_OR_RETURN(const auto poles_file,
                             io::RenderFigure(poles_figure, directory, stem + "_poles"));
    files.push_back(poles_file);

    const json& sim = result.at("simulation");
    if (sim.contains("traces")) {
      const json& traces = sim.at("traces");
      const std::vector<double> t = traces.at("t").get<std::vector<double>>();
      io::Figure figure;
      figure.title = "Closed loop: " + std::to_string(sim.at("plant_modes").get<int>()) +
                     "-mode arm, trigonometric gravity, sliding-mode law";
      auto add = [&](const std::string& key, const std::string& title, const std::string& unit) {
        io::Panel p;
        p.title = title;
        p.x_label = "t [s]";
        p.y_label = unit;
        io::Series series;
        series.label = title;  // gnuplot would read "_" in a key as a subscript
        series.x = t;
        series.y = traces.at(key).get<std::vector<double>>();
        p.series.push_back(series);
        figure.panels.push_back(p);
      };
      add("theta", "hub angle theta", "rad");
      add("tip_deflection", "tip deflection w(l)", "m");
      add("s", "switching function s", "rad/s");
      add("torque", "hub torque T", "N m");
      figure.panels[0].horizontal_lines.push_back(sim.at("theta_target").get<double>());
      figure.height_px_per_panel = 260;
      RDESIGN_ASSIGN_OR_RETURN(const auto sim_file,
                               io::RenderFigure(figure, directory, stem + "_simulation"));
      files.push_back(sim_file);
    }
  } catch (const json::exception& error) {
    return InvalidArgument("$", std::string("result is not a placement result: ") + error.what());
  }
  return files;
}

io::DesignKind PlacementDesignKind() {
  io::DesignKind kind;
  kind.name = "placement";
  kind.summary =
      "robust sliding-mode pole placement for a flexible arm under gravity (Hu, Xu, Zhou, Lee "
      "1996)";
  kind.validate = [](const json& request) { return ParsePlacementRequest(request).status(); };
  kind.run = RunPlacementJson;
  kind.result_schema = "rdesign/placement-result/1";
  kind.key_figures = {"/design/sigma", "/design/ipopt_status", "/design/objective_value",
                      "/kappa_V", "/verification/max_pole_error", "/theorem2/certifies"};
  kind.write_artifacts = WritePlacementArtifacts;
  return kind;
}

}  // namespace rdesign::placement
