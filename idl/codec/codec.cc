// The field tables below are the whole JSON <-> IDL mapping: one line per documented key, in
// `Visit` functions that the encoder and the decoder both walk.
#include "codec/codec.h"

#include <type_traits>

#include "codec/array3.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::idl_codec {
namespace {

using nlohmann::json;

std::string EscapeToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

// A JSON pointer array index: digits only, no leading zero, fits in size_t.
bool ParseIndex(const std::string& token, std::size_t* index) {
  if (token.empty() || token.size() > 18 || (token.size() > 1 && token[0] == '0')) return false;
  std::size_t value = 0;
  for (char c : token) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + static_cast<std::size_t>(c - '0');
  }
  *index = value;
  return true;
}

// ---- field tables ------------------------------------------------------------------------

template <typename V>
void Visit(V& v, idl::FrequencyGridSpec& x) {
  v("min", x.min());
  v("max", x.max());
  v("count", x.count());
  v("spacing", x.spacing());
}
template <typename V>
void Visit(V& v, idl::FrdExperiment& x) {
  v("id", x.id());
  v("amplitude", x.amplitude());
  v("re", x.re());
  v("im", x.im());
}
template <typename V>
void Visit(V& v, idl::Frd& x) {
  v("format", x.format());
  v("inputs", x.inputs());
  v("outputs", x.outputs());
  v("frequencies_rad_s", x.frequencies_rad_s());
  v("experiments", x.experiments());
}
template <typename V>
void Visit(V& v, idl::TransferFunction& x) {
  v("num", x.num());
  v("den", x.den());
}
// shared
template <typename V>
void Visit(V& v, idl::Range& x) {
  v("min", x.min());
  v("max", x.max());
}
template <typename V>
void Visit(V& v, idl::TransferMatrix& x) {
  v("rows", x.rows());
  v("cols", x.cols());
  v("definition", x.definition());
  v("entries", x.entries());
}
// weighting
template <typename V>
void Visit(V& v, idl::StewartLeg& x) {
  v("KT", x.KT());
  v("L", x.L());
  v("R", x.R());
  v("Ke", x.Ke());
  v("Kc", x.Kc());
  v("Ks", x.Ks());
  v("Kf", x.Kf());
  v("KV", x.KV());
  v("B", x.B());
  v("J", x.J());
}
template <typename V>
void Visit(V& v, idl::StewartDidoPlant& x) {
  v("type", x.type());
  v("legs", x.legs());
  v("J12", x.J12());
}
template <typename V>
void Visit(V& v, idl::RelativeSpread& x) {
  v("Ke", x.Ke());
  v("KV", x.KV());
  v("Ks", x.Ks());
  v("Kc", x.Kc());
  v("Kf", x.Kf());
  v("J", x.J());
  v("J12", x.J12());
  v("KT", x.KT());
  v("L", x.L());
  v("R", x.R());
  v("B", x.B());
}
template <typename V>
void Visit(V& v, idl::Perturbation& x) {
  v("relative", x.relative());
  v("distribution", x.distribution());
  v("count", x.count());
  v("seed", x.seed());
  v("legs", x.legs());
}
template <typename V>
void Visit(V& v, idl::WcOptions& x) {
  v("method", x.method());
  v("max_overbound_db", x.max_overbound_db());
  v("max_order", x.max_order());
  v("order", x.order());
  v("points_per_decade", x.points_per_decade());
}
template <typename V>
void Visit(V& v, idl::WeightingOptions& x) {
  v("error_form", x.error_form());
  v("wc", x.wc());
  v("kp_range", x.kp_range());
  v("kp_start", x.kp_start());
  v("baseline_kp_grid", x.baseline_kp_grid());
  v("reference_grid_count", x.reference_grid_count());
  v("max_iterations", x.max_iterations());
}
template <typename V>
void Visit(V& v, idl::WeightingRequestBody& x) {
  v("version", x.version());
  v("plant", x.plant());
  v("perturbation", x.perturbation());
  v("experiments", x.experiments());
  v("frequencies_rad_s", x.frequencies_rad_s());
  v("options", x.options());
}
template <typename V>
void Visit(V& v, idl::OverboundDb& x) {
  v("max", x.max());
  v("mean", x.mean());
  v("min", x.min());
}
template <typename V>
void Visit(V& v, idl::WeightingWc& x) {
  v("num", x.num());
  v("den", x.den());
  v("form", x.form());
  v("gain", x.gain());
  v("integrators", x.integrators());
  v("order", x.order());
  v("poles", x.poles());
  v("zeros", x.zeros());
  v("summary", x.summary());
}
template <typename V>
void Visit(V& v, idl::WcOrderTrial& x) {
  v("order", x.order());
  v("overbound_max_db", x.overbound_max_db());
  v("proven", x.proven());
}
template <typename V>
void Visit(V& v, idl::WcLowAsymptote& x) {
  v("w_Wc", x.w_Wc());
  v("w_f", x.w_f());
}
template <typename V>
void Visit(V& v, idl::WcHighAsymptote& x) {
  v("Wc", x.Wc());
  v("f", x.f());
}
template <typename V>
void Visit(V& v, idl::WcBound& x) {
  v("method", x.method());
  v("proven", x.proven());
  v("complete", x.complete());
  v("overbound_min_db", x.overbound_min_db());
  v("overbound_max_db", x.overbound_max_db());
  v("meets_tolerance", x.meets_tolerance());
  v("min_at_rad_s", x.min_at_rad_s());
  v("intervals_from_rad_s", x.intervals_from_rad_s());
  v("intervals_to_rad_s", x.intervals_to_rad_s());
  v("intervals", x.intervals());
  v("max_depth", x.max_depth());
  v("low_asymptote", x.low_asymptote());
  v("high_asymptote", x.high_asymptote());
  v("orders_tried", x.orders_tried());
  v("removed_pairs", x.removed_pairs());
}
template <typename V>
void Visit(V& v, idl::WeightingInBand& x) {
  v("method", x.method());
  v("kp", x.kp());
  v("b_prime", x.b_prime());
  v("c1", x.c1());
  v("c2", x.c2());
  v("objective", x.objective());
  v("min_margin", x.min_margin());
  v("objective_ratio", x.objective_ratio());
  v("summary", x.summary());
}
template <typename V>
void Visit(V& v, idl::WcCheck& x) {
  v("Wc_magnitude", x.Wc_magnitude());
  v("f", x.f());
  v("frequencies_rad_s", x.frequencies_rad_s());
}
template <typename V>
void Visit(V& v, idl::WeightingBaseline& x) {
  v("kp", x.kp());
  v("b_prime", x.b_prime());
  v("c1", x.c1());
  v("c2", x.c2());
  v("objective", x.objective());
  v("min_margin", x.min_margin());
  v("d", x.d());
  v("Wc", x.Wc());
  v("Wc_overbound_db", x.Wc_overbound_db());
  v("Wc_bound", x.Wc_bound());
  v("Wtm", x.Wtm());
  v("Wc_summary", x.Wc_summary());
  v("kp_grid_size", x.kp_grid_size());
  v("method", x.method());
  v("summary", x.summary());
}
template <typename V>
void Visit(V& v, idl::WeightingModels& x) {
  v("experiments", x.experiments());
  v("perturbed", x.perturbed());
}
template <typename V>
void Visit(V& v, idl::WeightingSolver& x) {
  v("cost_evaluations", x.cost_evaluations());
  v("iterations", x.iterations());
  v("method", x.method());
  v("start_kp", x.start_kp());
  v("starts", x.starts());
  v("summary", x.summary());
}
template <typename V>
void Visit(V& v, idl::WeightingTimings& x) {
  v("baseline", x.baseline());
  v("baseline_wc", x.baseline_wc());
  v("ceres", x.ceres());
  v("errors", x.errors());
  v("in_band", x.in_band());
  v("reference_grid", x.reference_grid());
  v("total", x.total());
  v("wc", x.wc());
}
// placement
template <typename V>
void Visit(V& v, idl::WeightingResultBody& x) {
  v("schema", x.schema());
  v("summary", x.summary());
  v("kp", x.kp());
  v("b_prime", x.b_prime());
  v("c1", x.c1());
  v("c2", x.c2());
  v("objective", x.objective());
  v("min_margin", x.min_margin());
  v("frequencies_rad_s", x.frequencies_rad_s());
  v("e", x.e());
  v("d", x.d());
  v("sigma_max_G0", x.sigma_max_G0());
  v("worst_source", x.worst_source());
  v("Wc", x.Wc());
  v("Wc_overbound_db", x.Wc_overbound_db());
  v("Wc_bound", x.Wc_bound());
  v("Wc_check", x.Wc_check());
  v("Wtm", x.Wtm());
  v("Wc_summary", x.Wc_summary());
  v("G0", x.G0());
  v("baseline", x.baseline());
  v("reference_grid", x.reference_grid());
  v("kp_in_band", x.kp_in_band());
  v("warnings", x.warnings());
  v("models", x.models());
  v("solver", x.solver());
  v("timing_ms", x.timing_ms());
  v("interpretation", x.interpretation());
}
template <typename V>
void Visit(V& v, idl::ArmPhysical& x) {
  v("EI", x.EI());
  v("rho_a", x.rho_a());
  v("length", x.length());
  v("tip_mass", x.tip_mass());
  v("hub_inertia", x.hub_inertia());
  v("g", x.g());
  v("damping_ratio", x.damping_ratio());
}
template <typename V>
void Visit(V& v, idl::ModalData& x) {
  v("A", x.A());
  v("B", x.B());
  v("phi_e", x.phi_e());
  v("length", x.length());
  v("g", x.g());
  v("A_range", x.A_range());
  v("B_range", x.B_range());
  v("phi_e_range", x.phi_e_range());
}
template <typename V>
void Visit(V& v, idl::PlacementDesignOptions& x) {
  v("objective", x.objective());
  v("phase_margin", x.phase_margin());
  v("sigma_margin", x.sigma_margin());
  v("required_sigma", x.required_sigma());
  v("min_pole_separation", x.min_pole_separation());
  v("max_pole_modulus", x.max_pole_modulus());
  v("enforce_sigma_condition", x.enforce_sigma_condition());
  v("tolerance", x.tolerance());
  v("max_iterations", x.max_iterations());
}
template <typename V>
void Visit(V& v, idl::PlacementVerificationOptions& x) {
  v("samples", x.samples());
  v("seed", x.seed());
  v("payload_search_max", x.payload_search_max());
  v("gravity_slope_scan", x.gravity_slope_scan());
}
template <typename V>
void Visit(V& v, idl::PlacementSimulationOptions& x) {
  v("enabled", x.enabled());
  v("duration", x.duration());
  v("time_step", x.time_step());
  v("extra_modes", x.extra_modes());
  v("theta_initial", x.theta_initial());
  v("theta_target", x.theta_target());
  v("plant_tip_mass", x.plant_tip_mass());
  v("reaching_rate", x.reaching_rate());
  v("boundary_layer_bandwidth", x.boundary_layer_bandwidth());
  v("output_points", x.output_points());
  v("settling_band", x.settling_band());
}
template <typename V>
void Visit(V& v, idl::PlacementRequestBody& x) {
  v("version", x.version());
  v("arm", x.arm());
  v("modal", x.modal());
  v("tip_mass_range", x.tip_mass_range());
  v("EI_range", x.EI_range());
  v("modes", x.modes());
  v("poles", x.poles());
  v("design", x.design());
  v("verification", x.verification());
  v("simulation", x.simulation());
}
template <typename V>
void Visit(V& v, idl::SwitchingCoefficients& x) {
  v("k", x.k());
  v("p0", x.p0());
  v("pb0", x.pb0());
  v("p", x.p());
  v("pb", x.pb());
}
template <typename V>
void Visit(V& v, idl::NominalModal& x) {
  v("A", x.A());
  v("B", x.B());
  v("phi_e", x.phi_e());
  v("h", x.h());
  v("beta", x.beta());
  v("length", x.length());
  v("J", x.J());
  v("M", x.M());
  v("beta_l", x.beta_l());
  v("g", x.g());
  v("omega_rad_s", x.omega_rad_s());
}
template <typename V>
void Visit(V& v, idl::ModalRange& x) {
  v("A", x.A());
  v("B", x.B());
  v("phi_e", x.phi_e());
  v("max_rel_dB", x.max_rel_dB());
  v("max_rel_d_phiB_over_A", x.max_rel_d_phiB_over_A());
  v("models_evaluated", x.models_evaluated());
  v("order_preserved", x.order_preserved());
  v("sup_abs_dA", x.sup_abs_dA());
}
template <typename V>
void Visit(V& v, idl::PlacementDesignSummary& x) {
  v("ipopt_status", x.ipopt_status());
  v("iterations", x.iterations());
  v("max_constraint_violation", x.max_constraint_violation());
  v("max_pole_modulus", x.max_pole_modulus());
  v("min_pole_separation", x.min_pole_separation());
  v("objective", x.objective());
  v("objective_value", x.objective_value());
  v("phase_margin", x.phase_margin());
  v("required_sigma", x.required_sigma());
  v("sigma", x.sigma());
  v("source", x.source());
  v("start_objective_value", x.start_objective_value());
  v("summary", x.summary());
}
template <typename V>
void Visit(V& v, idl::Theorem2Condition& x) {
  v("detail", x.detail());
  v("holds", x.holds());
  v("statement", x.statement());
  v("value", x.value());
  v("verdict", x.verdict());
}
template <typename V>
void Visit(V& v, idl::Theorem2Check& x) {
  v("J", x.J());
  v("conditions", x.conditions());
  v("eta", x.eta());
  v("first_failure", x.first_failure());
  v("holds", x.holds());
  v("mu", x.mu());
  v("sigma", x.sigma());
  v("kappa_V", x.kappa_V());
  v("v_as_printed_holds", x.v_as_printed_holds());
  v("certifies", x.certifies());
  v("certificate", x.certificate());
}
template <typename V>
void Visit(V& v, idl::Theorem3Start& x) {
  v("eps", x.eps());
  v("phase_margin", x.phase_margin());
  v("poles", x.poles());
  v("sigma", x.sigma());
  v("t", x.t());
  v("zeta", x.zeta());
}
template <typename V>
void Visit(V& v, idl::MonteCarloCheck& x) {
  v("samples", x.samples());
  v("seed", x.seed());
  v("stable_fraction", x.stable_fraction());
  v("worst_EI", x.worst_EI());
  v("worst_abscissa", x.worst_abscissa());
  v("worst_tip_mass", x.worst_tip_mass());
  v("modal_filter", x.modal_filter());
}
template <typename V>
void Visit(V& v, idl::PayloadRange& x) {
  v("capped_hi", x.capped_hi());
  v("capped_lo", x.capped_lo());
  v("hi", x.hi());
  v("lo", x.lo());
  v("certificate", x.certificate());
  v("note", x.note());
}
template <typename V>
void Visit(V& v, idl::GravitySlopeScan& x) {
  v("h_local", x.h_local());
  v("abscissa", x.abscissa());
  v("worst_abscissa", x.worst_abscissa());
  v("stable_for_every_local_slope", x.stable_for_every_local_slope());
}
template <typename V>
void Visit(V& v, idl::PlacementVerification& x) {
  v("coefficient_agreement", x.coefficient_agreement());
  v("conservatism_ratio", x.conservatism_ratio());
  v("max_pole_error", x.max_pole_error());
  v("max_pole_error_generic", x.max_pole_error_generic());
  v("monte_carlo", x.monte_carlo());
  v("monte_carlo_nominal_shapes", x.monte_carlo_nominal_shapes());
  v("payload_search_max", x.payload_search_max());
  v("stable_payload_range", x.stable_payload_range());
  v("stable_payload_range_nominal_shapes", x.stable_payload_range_nominal_shapes());
  v("theorem2_payload_range", x.theorem2_payload_range());
  v("gravity_slope_scan", x.gravity_slope_scan());
}
template <typename V>
void Visit(V& v, idl::SimulationTraces& x) {
  v("s", x.s());
  v("t", x.t());
  v("theta", x.theta());
  v("tip_deflection", x.tip_deflection());
  v("torque", x.torque());
}
template <typename V>
void Visit(V& v, idl::PlacementSimulation& x) {
  v("skipped", x.skipped());
  v("error", x.error());
  v("boundary_layer", x.boundary_layer());
  v("control_energy_N2m2s", x.control_energy_N2m2s());
  v("design_modes", x.design_modes());
  v("final_tip_angle_error_rad", x.final_tip_angle_error_rad());
  v("max_abs_s", x.max_abs_s());
  v("max_abs_torque_Nm", x.max_abs_torque_Nm());
  v("overshoot_percent", x.overshoot_percent());
  v("plant_modes", x.plant_modes());
  v("plant_tip_mass", x.plant_tip_mass());
  v("residual_tip_vibration_m", x.residual_tip_vibration_m());
  v("rms_torque_Nm", x.rms_torque_Nm());
  v("settled", x.settled());
  v("settling_time_s", x.settling_time_s());
  v("theta_initial", x.theta_initial());
  v("theta_target", x.theta_target());
  v("time_step_s", x.time_step_s());
  v("plant_gravity", x.plant_gravity());
  v("modal_filter", x.modal_filter());
  v("traces", x.traces());
}
template <typename V>
void Visit(V& v, idl::PlacementTimings& x) {
  v("coefficients", x.coefficients());
  v("design", x.design());
  v("simulation", x.simulation());
  v("theorem2", x.theorem2());
  v("total", x.total());
  v("verification", x.verification());
}
template <typename V>
void Visit(V& v, idl::PlacementResultBody& x) {
  v("schema", x.schema());
  v("version", x.version());
  v("poles", x.poles());
  v("kappa_V", x.kappa_V());
  v("coefficients", x.coefficients());
  v("coefficients_generic", x.coefficients_generic());
  v("modal", x.modal());
  v("modal_range", x.modal_range());
  v("design", x.design());
  v("theorem2", x.theorem2());
  v("theorem3_start", x.theorem3_start());
  v("verification", x.verification());
  v("simulation", x.simulation());
  v("timing_ms", x.timing_ms());
  v("interpretation", x.interpretation());
}
// diagnose. DiagnoseNominal, DiagnoseUncertainty, MeasuredSource and DiagnoseMeasured are
// oneOf's: their encoders and decoders below pick the variant, no table.
template <typename V>
void Visit(V& v, idl::TransferFunctionNominal& x) {
  v("type", x.type());
  v("num", x.num());
  v("den", x.den());
  v("matrix", x.matrix());
  v("inputs", x.inputs());
  v("outputs", x.outputs());
  v("outputs_measure", x.outputs_measure());
}
template <typename V>
void Visit(V& v, idl::FlexibleArmNominal& x) {
  v("type", x.type());
  v("arm", x.arm());
  v("modes", x.modes());
}
template <typename V>
void Visit(V& v, idl::RelativeUncertainty& x) {
  v("relative", x.relative());
}
template <typename V>
void Visit(V& v, idl::ArmUncertaintyRange& x) {
  v("tip_mass", x.tip_mass());
  v("EI", x.EI());
  v("grid_points", x.grid_points());
}
template <typename V>
void Visit(V& v, idl::DataSource& x) {
  v("format", x.format());
  v("file", x.file());
  v("content", x.content());
  v("text", x.text());
  v("layout", x.layout());
  v("frequency_unit", x.frequency_unit());
  v("gain_unit", x.gain_unit());
  v("phase_unit", x.phase_unit());
  v("input", x.input());
  v("output", x.output());
  v("amplitude", x.amplitude());
}
template <typename V>
void Visit(V& v, idl::DiagnoseSplit& x) {
  v("method", x.method());
  v("holdout_fraction", x.holdout_fraction());
  v("seed", x.seed());
}
template <typename V>
void Visit(V& v, idl::DiagnoseOptions& x) {
  v("effects", x.effects());
  v("split", x.split());
  v("gap_threshold_sigma", x.gap_threshold_sigma());
  v("min_band_points", x.min_band_points());
  v("assumed_noise_relative", x.assumed_noise_relative());
  v("noise_floor_fraction", x.noise_floor_fraction());
  v("huber_scale_sigma", x.huber_scale_sigma());
  v("min_shrink_pct", x.min_shrink_pct());
  v("ambiguity_delta_bic", x.ambiguity_delta_bic());
  v("max_iterations", x.max_iterations());
  v("min_snr", x.min_snr());
}
template <typename V>
void Visit(V& v, idl::DiagnoseRequestBody& x) {
  v("version", x.version());
  v("nominal", x.nominal());  // before "uncertainty": its type picks the uncertainty's form
  v("uncertainty", x.uncertainty());
  v("measured", x.measured());
  v("options", x.options());
}
template <typename V>
void Visit(V& v, idl::GapBand& x) {
  v("omega_lo_rad_s", x.omega_lo_rad_s());
  v("omega_hi_rad_s", x.omega_hi_rad_s());
  v("omega_peak_rad_s", x.omega_peak_rad_s());
  v("peak_relative_excess", x.peak_relative_excess());
  v("peak_excess_sigma", x.peak_excess_sigma());
  v("points", x.points());
}
template <typename V>
void Visit(V& v, idl::ResidualBand& x) {
  v("omega_lo_rad_s", x.omega_lo_rad_s());
  v("omega_hi_rad_s", x.omega_hi_rad_s());
  v("peak_relative_excess", x.peak_relative_excess());
  v("peak_excess_sigma", x.peak_excess_sigma());
  v("points", x.points());
}
template <typename V>
void Visit(V& v, idl::NoiseFloorBand& x) {
  v("omega_lo_rad_s", x.omega_lo_rad_s());
  v("omega_hi_rad_s", x.omega_hi_rad_s());
  v("points", x.points());
}
template <typename V>
void Visit(V& v, idl::GapChannel& x) {
  v("output", x.output());
  v("input", x.input());
  v("bands", x.bands());
  v("residual_bands_after_verdict", x.residual_bands_after_verdict());
  v("max_relative_error", x.max_relative_error());
  v("noise_floor_bands", x.noise_floor_bands());
}
template <typename V>
void Visit(V& v, idl::DiagnosisGap& x) {
  v("channels", x.channels());
  v("noise_from_repeats", x.noise_from_repeats());
  v("amplitude_groups", x.amplitude_groups());
  v("amplitude_dependent", x.amplitude_dependent());
  v("amplitude_dependent_fraction", x.amplitude_dependent_fraction());
  v("overall_relative_error_before", x.overall_relative_error_before());
  v("frequencies_in_gap", x.frequencies_in_gap());
}
template <typename V>
void Visit(V& v, idl::FittedParameter& x) {
  v("name", x.name());
  v("unit", x.unit());
  v("value", x.value());
  v("std_error", x.std_error());
}
template <typename V>
void Visit(V& v, idl::RankedEffect& x) {
  v("effect", x.effect());
  v("applicable", x.applicable());
  v("skipped_reason", x.skipped_reason());
  v("variant", x.variant());
  v("where", x.where());
  v("parameters", x.parameters());
  v("num_parameters", x.num_parameters());
  v("heldout_error_before", x.heldout_error_before());
  v("heldout_error_after", x.heldout_error_after());
  v("shrink_pct", x.shrink_pct());
  v("bic", x.bic());
  v("aic", x.aic());
  v("training_chi2", x.training_chi2());
  v("validation_chi2", x.validation_chi2());
  v("converged", x.converged());
}
template <typename V>
void Visit(V& v, idl::EquivalentLocation& x) {
  v("where", x.where());
  v("parameters", x.parameters());
}
template <typename V>
void Visit(V& v, idl::VerdictEffect& x) {
  v("effect", x.effect());
  v("variant", x.variant());
  v("where", x.where());
  v("parameters", x.parameters());
  v("shrink_pct", x.shrink_pct());
  v("equivalents", x.equivalents());
}
template <typename V>
void Visit(V& v, idl::VerdictEvidence& x) {
  v("gap_peak_sigma", x.gap_peak_sigma());
  v("accept_ratio", x.accept_ratio());
  v("refused_ratio", x.refused_ratio());
  v("residual_peak_sigma", x.residual_peak_sigma());
}
template <typename V>
void Visit(V& v, idl::DiagnosisVerdict& x) {
  v("status", x.status());
  v("effect", x.effect());
  v("where", x.where());
  v("effects", x.effects());
  v("alternatives", x.alternatives());
  v("shrink_pct", x.shrink_pct());
  v("block_split_shrink_pct", x.block_split_shrink_pct());
  v("confidence", x.confidence());
  v("evidence", x.evidence());
  v("contenders", x.contenders());
  v("reason", x.reason());
  v("search_notes", x.search_notes());
}
template <typename V>
void Visit(V& v, idl::SearchCandidate& x) {
  v("effect", x.effect());
  v("variant", x.variant());
  v("where", x.where());
  v("bic", x.bic());
  v("cv", x.cv());
  v("chosen", x.chosen());
}
template <typename V>
void Visit(V& v, idl::SearchStep& x) {
  v("cv_before", x.cv_before());
  v("required_drop", x.required_drop());
  v("candidates", x.candidates());
}
template <typename V>
void Visit(V& v, idl::ComplexSeries& x) {
  v("re", x.re());
  v("im", x.im());
}
template <typename V>
void Visit(V& v, idl::PlotGroup& x) {
  v("amplitude", x.amplitude());
  v("measured", x.measured());
  v("augmented", x.augmented());
  v("steps", x.steps());
}
template <typename V>
void Visit(V& v, idl::PlotChannel& x) {
  v("output", x.output());
  v("input", x.input());
  v("nominal", x.nominal());
  v("excess_sigma", x.excess_sigma());
  v("groups", x.groups());
}
template <typename V>
void Visit(V& v, idl::DiagnosisPlotData& x) {
  v("frequencies_rad_s", x.frequencies_rad_s());
  v("heldout", x.heldout());
  v("fold", x.fold());
  v("step_labels", x.step_labels());
  v("channels", x.channels());
  v("gap_threshold_sigma", x.gap_threshold_sigma());
}
template <typename V>
void Visit(V& v, idl::DiagnoseResultBody& x) {
  v("schema", x.schema());
  v("summary", x.summary());
  v("nominal_type", x.nominal_type());
  v("inputs", x.inputs());
  v("outputs", x.outputs());
  v("measured_source", x.measured_source());
  v("gap", x.gap());
  v("ranking", x.ranking());
  v("verdict", x.verdict());
  v("search", x.search());
  v("interpretation", x.interpretation());
  v("plot_data", x.plot_data());
}
template <typename V>
void Visit(V&, NoBody&) {}

// Nullable<T> structs: exactly {is_null, value}.
template <typename T, typename = void>
struct IsNullable : std::false_type {};
template <typename T>
struct IsNullable<T, std::void_t<decltype(std::declval<T&>().is_null(true)),
                                 decltype(std::declval<T&>().value())>> : std::true_type {};

// Structs that have a field table.
template <typename T, typename = void>
struct HasTable : std::false_type {};
struct Probe {
  template <typename F>
  void operator()(const char*, F&) {}
};
template <typename T>
struct HasTable<T, std::void_t<decltype(Visit(std::declval<Probe&>(), std::declval<T&>()))>>
    : std::true_type {};

// ---- encode: JSON -> IDL (true: typed; false: the caller stores the value as an extension) ---

struct EncodeContext {
  idl::Envelope* envelope;
  // The diagnose request's nominal.type once its nominal is typed (the uncertainty's form
  // follows it; DiagnoseRequestBody's table visits the nominal first).
  std::string diagnose_nominal_type;
  void Extend(const std::string& pointer, const json& value) {
    idl::Extension extension;
    extension.pointer(pointer);
    extension.value(ToTree(value));
    envelope->extensions().push_back(std::move(extension));
  }
};

bool EncodeValue(const json& j, const std::string&, double& out, EncodeContext&) {
  if (!j.is_number_float()) return false;
  out = j.get<double>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::int64_t& out, EncodeContext&) {
  if (j.is_number_integer() && !j.is_number_unsigned()) {
    out = j.get<std::int64_t>();
    return true;
  }
  if (j.is_number_unsigned()) {
    // Decode gives back an unsigned for non-negative values (as the parser does).
    const std::uint64_t u = j.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(INT64_MAX)) return false;
    out = static_cast<std::int64_t>(u);
    return true;
  }
  return false;
}
bool EncodeValue(const json& j, const std::string&, std::string& out, EncodeContext&) {
  if (!j.is_string()) return false;
  out = j.get<std::string>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, bool& out, EncodeContext&) {
  if (!j.is_boolean()) return false;
  out = j.get<bool>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::vector<std::int64_t>& out,
                 EncodeContext&) {
  if (!j.is_array()) return false;
  for (const auto& element : j) {
    // Exactly representable and given back with the same JSON number type.
    if (!element.is_number_integer()) return false;
    if (element.is_number_unsigned() &&
        element.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)) {
      return false;
    }
  }
  out.clear();
  for (const auto& element : j) out.push_back(element.get<std::int64_t>());
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::vector<double>& out, EncodeContext&) {
  if (!j.is_array()) return false;
  for (const auto& element : j) {
    if (!element.is_number_float()) return false;
  }
  out = j.get<std::vector<double>>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::vector<bool>& out, EncodeContext&) {
  if (!j.is_array()) return false;
  for (const auto& element : j) {
    if (!element.is_boolean()) return false;
  }
  out.clear();
  for (const auto& element : j) out.push_back(element.get<bool>());
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::vector<std::string>& out, EncodeContext&) {
  if (!j.is_array()) return false;
  for (const auto& element : j) {
    if (!element.is_string()) return false;
  }
  out = j.get<std::vector<std::string>>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, idl::Complex& out, EncodeContext&) {
  if (!j.is_array() || j.size() != 2 || !j[0].is_number_float() || !j[1].is_number_float()) {
    return false;
  }
  out.re(j[0].get<double>());
  out.im(j[1].get<double>());
  return true;
}
bool EncodeValue(const json& j, const std::string&, idl::Array3& out, EncodeContext&) {
  if (!j.is_array()) return false;
  const std::size_t n0 = j.size();
  const std::size_t n1 = n0 > 0 && j[0].is_array() ? j[0].size() : 0;
  const std::size_t n2 = n1 > 0 && j[0][0].is_array() ? j[0][0].size() : 0;
  if (n0 == 0 || n1 == 0 || n2 == 0) return false;  // keeps "[]" and ragged data exact
  std::vector<double> values;
  values.reserve(n0 * n1 * n2);
  for (const auto& a : j) {
    if (!a.is_array() || a.size() != n1) return false;
    for (const auto& b : a) {
      if (!b.is_array() || b.size() != n2) return false;
      for (const auto& c : b) {
        if (!c.is_number_float()) return false;
        values.push_back(c.get<double>());
      }
    }
  }
  out.n0(static_cast<std::uint32_t>(n0));
  out.n1(static_cast<std::uint32_t>(n1));
  out.n2(static_cast<std::uint32_t>(n2));
  out.values(std::move(values));
  return true;
}
template <typename S, std::enable_if_t<HasTable<S>::value, int> = 0>
bool EncodeValue(const json& j, const std::string& pointer, S& out, EncodeContext& context);
template <typename N, std::enable_if_t<IsNullable<N>::value, int> = 0>
bool EncodeValue(const json& j, const std::string& pointer, N& out, EncodeContext& context);
template <typename S>
bool EncodeValue(const json& j, const std::string& pointer, std::vector<S>& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::Frequencies& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::StringMap& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::Theorem2Conditions& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::DiagnoseNominal& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::DiagnoseUncertainty& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::MeasuredSource& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::DiagnoseMeasured& out,
                 EncodeContext& context);

// Walks one JSON object against a field table.
class ObjectEncoder {
 public:
  ObjectEncoder(const json& object, std::string pointer, EncodeContext& context)
      : object_(object), pointer_(std::move(pointer)), context_(context) {}

  template <typename F>
  void operator()(const char* key, F& field) {
    known_.push_back(key);
    const std::string pointer = pointer_ + "/" + EscapeToken(key);
    const auto it = object_.find(key);
    if (it == object_.end()) {
      context_.envelope->absent().push_back(pointer);
      return;
    }
    if (!EncodeValue(*it, pointer, field, context_)) context_.Extend(pointer, *it);
  }

  // Keys the table does not know travel as extensions.
  void Finish() {
    for (const auto& [key, value] : object_.items()) {
      bool known = false;
      for (const auto& k : known_) known = known || k == key;
      if (!known) context_.Extend(pointer_ + "/" + EscapeToken(key), value);
    }
  }

 private:
  const json& object_;
  std::string pointer_;
  EncodeContext& context_;
  std::vector<std::string> known_;
};

template <typename S, std::enable_if_t<HasTable<S>::value, int>>
bool EncodeValue(const json& j, const std::string& pointer, S& out, EncodeContext& context) {
  if (!j.is_object()) return false;
  ObjectEncoder encoder(j, pointer, context);
  Visit(encoder, out);
  encoder.Finish();
  return true;
}
template <typename N, std::enable_if_t<IsNullable<N>::value, int>>
bool EncodeValue(const json& j, const std::string& pointer, N& out, EncodeContext& context) {
  if (j.is_null()) {
    out.is_null(true);
    return true;
  }
  out.is_null(false);
  return EncodeValue(j, pointer, out.value(), context);
}
template <typename S>
bool EncodeValue(const json& j, const std::string& pointer, std::vector<S>& out,
                 EncodeContext& context) {
  if (!j.is_array()) return false;
  out.resize(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string element_pointer = pointer + "/" + std::to_string(i);
    if (!EncodeValue(j[i], element_pointer, out[i], context)) context.Extend(element_pointer, j[i]);
  }
  return true;
}
bool EncodeValue(const json& j, const std::string& pointer, idl::Frequencies& out,
                 EncodeContext& context) {
  if (j.is_object()) {
    out.is_grid(true);
    return EncodeValue(j, pointer, out.grid(), context);
  }
  out.is_grid(false);
  return EncodeValue(j, pointer, out.values(), context);
}

// Objects with free keys: one entry per member, in key order.
template <typename Entry>
bool EncodeMap(const json& j, const std::string& pointer, std::vector<Entry>& entries,
               EncodeContext& context) {
  if (!j.is_object()) return false;
  for (const auto& [key, value] : j.items()) {
    Entry entry;
    entry.key(key);
    const std::string member_pointer = pointer + "/" + EscapeToken(key);
    if (!EncodeValue(value, member_pointer, entry.value(), context)) {
      context.Extend(member_pointer, value);
    }
    entries.push_back(std::move(entry));
  }
  return true;
}
bool EncodeValue(const json& j, const std::string& pointer, idl::StringMap& out,
                 EncodeContext& context) {
  return EncodeMap(j, pointer, out.entries(), context);
}
bool EncodeValue(const json& j, const std::string& pointer, idl::Theorem2Conditions& out,
                 EncodeContext& context) {
  return EncodeMap(j, pointer, out.entries(), context);
}

// The diagnose oneOf's. A variant is chosen before anything is recorded, so a `false` (the
// whole value travels as an extension) never leaves absent or extension entries behind.
bool EncodeValue(const json& j, const std::string& pointer, idl::DiagnoseNominal& out,
                 EncodeContext& context) {
  if (!j.is_object()) return false;
  const auto type = j.find("type");
  if (type == j.end() || !type->is_string()) return false;
  const std::string name = type->get<std::string>();
  if (name == "transfer_function") {
    EncodeValue(j, pointer, out.transfer_function(), context);
  } else if (name == "stewart_dido") {
    EncodeValue(j, pointer, out.stewart_dido(), context);
  } else if (name == "flexible_arm") {
    EncodeValue(j, pointer, out.flexible_arm(), context);
  } else {
    return false;  // the parser names the bad type; the value travels unchanged
  }
  out.type(name);
  context.diagnose_nominal_type = name;
  return true;
}
bool EncodeValue(const json& j, const std::string& pointer, idl::DiagnoseUncertainty& out,
                 EncodeContext& context) {
  if (!j.is_object()) return false;
  const std::string& form = context.diagnose_nominal_type;
  if (form == "transfer_function") {
    EncodeValue(j, pointer, out.transfer_function(), context);
  } else if (form == "stewart_dido") {
    EncodeValue(j, pointer, out.stewart_dido(), context);
  } else if (form == "flexible_arm") {
    EncodeValue(j, pointer, out.flexible_arm(), context);
  } else {
    return false;  // no typed nominal: nothing says which form this is
  }
  out.nominal_type(form);
  return true;
}
// A source naming a file (or a CSV source) versus inline frd/1 data, as the parser tells them.
bool IsDataSource(const json& j) {
  if (j.contains("file")) return true;
  const auto format = j.find("format");
  return format != j.end() && format->is_string() && format->get<std::string>() == "csv";
}
bool EncodeValue(const json& j, const std::string& pointer, idl::MeasuredSource& out,
                 EncodeContext& context) {
  if (!j.is_object()) return false;
  out.is_frd(!IsDataSource(j));
  return out.is_frd() ? EncodeValue(j, pointer, out.frd(), context)
                      : EncodeValue(j, pointer, out.data(), context);
}
bool EncodeValue(const json& j, const std::string& pointer, idl::DiagnoseMeasured& out,
                 EncodeContext& context) {
  if (j.is_object()) {
    out.is_array(false);
    out.sources().resize(1);
    return EncodeValue(j, pointer, out.sources()[0], context);
  }
  out.is_array(true);
  return EncodeValue(j, pointer, out.sources(), context);
}

// ---- decode: IDL -> JSON ------------------------------------------------------------------
// A received sample is hostile until proven otherwise: every size in it is checked against the
// data actually present before anything is allocated, and the JSON built from one sample is
// bounded by DecodeLimits::max_nodes.

struct DecodeError {
  std::string pointer;
  std::string message;
};

struct DecodeState {
  std::size_t max_nodes;
  std::size_t nodes = 0;
  // Accounts for `count` more JSON values; refuses the sample past the budget.
  void Charge(std::size_t count, const std::string& pointer) {
    if (count > max_nodes - nodes) {
      throw DecodeError{pointer, "sample decodes to more than " + std::to_string(max_nodes) +
                                     " JSON values (DecodeLimits::max_nodes)"};
    }
    nodes += count;
  }
};

json DecodeValue(const double& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  return x;
}
json DecodeValue(const std::int64_t& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  return x >= 0 ? json(static_cast<std::uint64_t>(x)) : json(x);
}
json DecodeValue(const std::string& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  return x;
}
json DecodeValue(const bool& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  return x;
}
json DecodeValue(const std::vector<double>& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1 + x.size(), pointer);
  return x;
}
json DecodeValue(const std::vector<std::int64_t>& x, const std::string& pointer,
                 DecodeState& state) {
  state.Charge(1 + x.size(), pointer);
  json out = json::array();
  for (std::int64_t v : x) out.push_back(v >= 0 ? json(static_cast<std::uint64_t>(v)) : json(v));
  return out;
}
json DecodeValue(const std::vector<std::string>& x, const std::string& pointer,
                 DecodeState& state) {
  state.Charge(1 + x.size(), pointer);
  return x;
}
json DecodeValue(const std::vector<bool>& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1 + x.size(), pointer);
  json out = json::array();
  for (bool b : x) out.push_back(b);
  return out;
}

json DecodeValue(const idl::Complex& x, const std::string& pointer, DecodeState& state) {
  state.Charge(3, pointer);
  return json::array({x.re(), x.im()});
}
// Sizes checked against the values present first (codec/array3.h).
json DecodeValue(const idl::Array3& x, const std::string& pointer, DecodeState& state) {
  const std::size_t n0 = x.n0(), n1 = x.n1(), n2 = x.n2();
  const std::size_t count = x.values().size();
  if (auto why = Array3SizeError(n0, n1, n2, count)) throw DecodeError{pointer, *why};
  state.Charge(count == 0 ? 1 : 1 + n0 + n0 * n1 + count, pointer);
  return Array3ToJson(n0, n1, n2, x.values().data());
}
template <typename S, std::enable_if_t<HasTable<S>::value, int> = 0>
json DecodeValue(const S& x, const std::string& pointer, DecodeState& state);
template <typename N, std::enable_if_t<IsNullable<N>::value, int> = 0>
json DecodeValue(const N& x, const std::string& pointer, DecodeState& state);
template <typename S>
json DecodeValue(const std::vector<S>& x, const std::string& pointer, DecodeState& state);
json DecodeValue(const idl::Frequencies& x, const std::string& pointer, DecodeState& state);
json DecodeValue(const idl::StringMap& x, const std::string& pointer, DecodeState& state);
json DecodeValue(const idl::Theorem2Conditions& x, const std::string& pointer, DecodeState& state);
json DecodeValue(const idl::DiagnoseNominal& x, const std::string& pointer, DecodeState& state);
json DecodeValue(const idl::DiagnoseUncertainty& x, const std::string& pointer, DecodeState& state);
json DecodeValue(const idl::MeasuredSource& x, const std::string& pointer, DecodeState& state);
json DecodeValue(const idl::DiagnoseMeasured& x, const std::string& pointer, DecodeState& state);

class ObjectDecoder {
 public:
  ObjectDecoder(std::string pointer, DecodeState& state)
      : pointer_(std::move(pointer)), state_(state) {}
  template <typename F>
  void operator()(const char* key, F& field) {
    object_[key] = DecodeValue(field, pointer_ + "/" + EscapeToken(key), state_);
  }
  json Take() { return std::move(object_); }

 private:
  std::string pointer_;
  DecodeState& state_;
  json object_ = json::object();
};

template <typename S, std::enable_if_t<HasTable<S>::value, int>>
json DecodeValue(const S& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  ObjectDecoder decoder(pointer, state);
  Visit(decoder, const_cast<S&>(x));  // the table is shared with the encoder; read only here
  return decoder.Take();
}
template <typename N, std::enable_if_t<IsNullable<N>::value, int>>
json DecodeValue(const N& x, const std::string& pointer, DecodeState& state) {
  if (!x.is_null()) return DecodeValue(x.value(), pointer, state);
  state.Charge(1, pointer);
  return nullptr;
}
template <typename S>
json DecodeValue(const std::vector<S>& x, const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  json out = json::array();
  for (std::size_t i = 0; i < x.size(); ++i) {
    out.push_back(DecodeValue(x[i], pointer + "/" + std::to_string(i), state));
  }
  return out;
}
json DecodeValue(const idl::Frequencies& x, const std::string& pointer, DecodeState& state) {
  return x.is_grid() ? DecodeValue(x.grid(), pointer, state)
                     : DecodeValue(x.values(), pointer, state);
}

template <typename Entry>
json DecodeMap(const std::vector<Entry>& entries, const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  json out = json::object();
  for (const auto& entry : entries) {
    out[entry.key()] = DecodeValue(entry.value(), pointer + "/" + EscapeToken(entry.key()), state);
  }
  return out;
}
json DecodeValue(const idl::StringMap& x, const std::string& pointer, DecodeState& state) {
  return DecodeMap(x.entries(), pointer, state);
}
json DecodeValue(const idl::Theorem2Conditions& x, const std::string& pointer, DecodeState& state) {
  return DecodeMap(x.entries(), pointer, state);
}

// The diagnose oneOf's: only the member the discriminator names is decoded. An empty
// discriminator is what the encoder leaves when the JSON had no such value (the absent list or
// an extension then removes or replaces the placeholder); any other unknown one is a malformed
// sample.
json EmptyPlaceholder(const std::string& pointer, DecodeState& state) {
  state.Charge(1, pointer);
  return json::object();
}
json DecodeValue(const idl::DiagnoseNominal& x, const std::string& pointer, DecodeState& state) {
  if (x.type() == "transfer_function") return DecodeValue(x.transfer_function(), pointer, state);
  if (x.type() == "stewart_dido") return DecodeValue(x.stewart_dido(), pointer, state);
  if (x.type() == "flexible_arm") return DecodeValue(x.flexible_arm(), pointer, state);
  if (x.type().empty()) return EmptyPlaceholder(pointer, state);
  throw DecodeError{pointer + "/type", "DiagnoseNominal.type names no variant of the IDL"};
}
json DecodeValue(const idl::DiagnoseUncertainty& x, const std::string& pointer,
                 DecodeState& state) {
  const std::string& form = x.nominal_type();
  if (form == "transfer_function") return DecodeValue(x.transfer_function(), pointer, state);
  if (form == "stewart_dido") return DecodeValue(x.stewart_dido(), pointer, state);
  if (form == "flexible_arm") return DecodeValue(x.flexible_arm(), pointer, state);
  if (form.empty()) return EmptyPlaceholder(pointer, state);
  throw DecodeError{pointer, "DiagnoseUncertainty.nominal_type names no variant of the IDL"};
}
json DecodeValue(const idl::MeasuredSource& x, const std::string& pointer, DecodeState& state) {
  return x.is_frd() ? DecodeValue(x.frd(), pointer, state) : DecodeValue(x.data(), pointer, state);
}
json DecodeValue(const idl::DiagnoseMeasured& x, const std::string& pointer, DecodeState& state) {
  if (x.is_array()) return DecodeValue(x.sources(), pointer, state);
  if (x.sources().empty()) return EmptyPlaceholder(pointer, state);
  if (x.sources().size() != 1) {
    throw DecodeError{pointer, "DiagnoseMeasured is one source (is_array false) but holds " +
                                   std::to_string(x.sources().size())};
  }
  return DecodeValue(x.sources()[0], pointer, state);
}

// The value at `pointer` in `document`, never creating anything: json_pointer's operator[]
// would resize an array to any index a sample names ("/legs/4000000000/R"). Throws
// DecodeError for a pointer that leads nowhere.
json& ExistingValue(json& document, const json::json_pointer& pointer,
                    const std::string& pointer_text) {
  std::vector<std::string> tokens;
  for (json::json_pointer rest = pointer; !rest.empty(); rest.pop_back()) {
    tokens.push_back(rest.back());
  }
  json* at = &document;
  for (auto it = tokens.rbegin(); it != tokens.rend(); ++it) {
    if (at->is_object()) {
      const auto member = at->find(*it);
      if (member == at->end()) throw DecodeError{pointer_text, "pointer into a missing member"};
      at = &*member;
    } else if (at->is_array()) {
      std::size_t index = 0;
      if (!ParseIndex(*it, &index) || index >= at->size()) {
        throw DecodeError{pointer_text, "pointer past the end of an array"};
      }
      at = &(*at)[index];
    } else {
      throw DecodeError{pointer_text, "pointer into a scalar"};
    }
  }
  return *at;
}

}  // namespace

template <typename Body>
void Encode(const nlohmann::json& document, Body& body, idl::Envelope& envelope) {
  EncodeContext context{&envelope, {}};
  if (!EncodeValue(document, "", body, context)) context.Extend("", document);
}

template <typename Body>
StatusOr<nlohmann::json> Decode(const Body& body, const idl::Envelope& envelope,
                                const DecodeLimits& limits) {
  try {
    DecodeState state{limits.max_nodes};
    json document = DecodeValue(body, "", state);
    for (const auto& pointer : envelope.absent()) {
      const json::json_pointer p(pointer);
      if (p.empty()) continue;
      json& parent = ExistingValue(document, p.parent_pointer(), pointer);
      if (!parent.is_object()) {
        return InvalidArgument(io::JsonPointerToPath(pointer),
                               "absent-field pointer into a non-object");
      }
      parent.erase(p.back());
    }
    for (const auto& extension : envelope.extensions()) {
      // FromTree builds one JSON value per node (and checks the counts against the nodes).
      state.Charge(extension.value().size(), extension.pointer());
      RDESIGN_ASSIGN_OR_RETURN(json value, FromTree(extension.value()));
      if (extension.pointer().empty()) {
        document = std::move(value);
        continue;
      }
      const json::json_pointer p(extension.pointer());
      json& parent = ExistingValue(document, p.parent_pointer(), extension.pointer());
      if (parent.is_array()) {
        std::size_t index = 0;
        if (!ParseIndex(p.back(), &index) || index >= parent.size()) {
          return InvalidArgument(io::JsonPointerToPath(extension.pointer()),
                                 "index past the array");
        }
        parent[index] = std::move(value);
      } else if (parent.is_object() || parent.is_null()) {
        parent[p.back()] = std::move(value);
      } else {
        return InvalidArgument(io::JsonPointerToPath(extension.pointer()),
                               "extension under a scalar");
      }
    }
    return document;
  } catch (const DecodeError& error) {
    return InvalidArgument(io::JsonPointerToPath(error.pointer), error.message);
  } catch (const std::exception& error) {
    return InvalidArgument("$", std::string("malformed request envelope: ") + error.what());
  }
}

template <typename Body>
StatusOr<nlohmann::json> Decode(const Body& body, const idl::Envelope& envelope) {
  return Decode(body, envelope, DecodeLimits());
}

#define RDESIGN_CODEC_INSTANTIATE(Body)                                              \
  template void Encode<Body>(const nlohmann::json&, Body&, idl::Envelope&);          \
  template StatusOr<nlohmann::json> Decode<Body>(const Body&, const idl::Envelope&); \
  template StatusOr<nlohmann::json> Decode<Body>(const Body&, const idl::Envelope&,  \
                                                 const DecodeLimits&);
RDESIGN_CODEC_INSTANTIATE(idl::WeightingRequestBody)
RDESIGN_CODEC_INSTANTIATE(idl::WeightingResultBody)
RDESIGN_CODEC_INSTANTIATE(idl::PlacementRequestBody)
RDESIGN_CODEC_INSTANTIATE(idl::PlacementResultBody)
RDESIGN_CODEC_INSTANTIATE(idl::DiagnoseRequestBody)
RDESIGN_CODEC_INSTANTIATE(idl::DiagnoseResultBody)
RDESIGN_CODEC_INSTANTIATE(NoBody)
#undef RDESIGN_CODEC_INSTANTIATE

}  // namespace rdesign::idl_codec
