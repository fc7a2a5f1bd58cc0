#include "rdesign/placement/verification.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace rdesign::placement {

Status MonteCarloOptions::Validate() const {
  if (samples < 1 || samples > 1000000) return InvalidArgument("samples", "must be in [1, 1e6]");
  return Status::Ok();
}

namespace {

void Record(double abscissa, double tip_mass, double EI, MonteCarloResult* result, int* stable) {
  if (abscissa < 0.0) ++*stable;
  if (result->samples == 0 || !(abscissa <= result->worst_abscissa)) {
    result->worst_abscissa = abscissa;
    result->worst_tip_mass = tip_mass;
    result->worst_EI = EI;
  }
  ++result->samples;
}

// NaN (a failed eigen decomposition) counts as unstable.
double Finite(double abscissa) {
  return std::isnan(abscissa) ? std::numeric_limits<double>::infinity() : abscissa;
}

}  // namespace

StatusOr<PhysicalMonteCarlo> MonteCarloPhysical(const arm::ArmParameters& nominal,
                                                const arm::ArmUncertainty& uncertainty, int modes,
                                                const SwitchingCoefficients& coefficients,
                                                const MonteCarloOptions& options,
                                                const RunControl& control) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  RDESIGN_RETURN_IF_ERROR(uncertainty.Validate(nominal));
  RDESIGN_ASSIGN_OR_RETURN(const arm::ModalData nominal_data, arm::ComputeModalData(nominal, modes));
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  PhysicalMonteCarlo both;
  MonteCarloResult& result = both.exact;
  int stable = 0, stable_nominal = 0;
  for (int i = 0; i < options.samples; ++i) {
    if (i % 32 == 0) {
      RDESIGN_RETURN_IF_ERROR(control.Check("Monte Carlo verification"));
      control.Report(static_cast<double>(i) / options.samples, "monte_carlo");
    }
    arm::ArmParameters sample = nominal;
    // The first two samples are the payload range's ends (the likeliest worst cases).
    const double u = i == 0 ? 0.0 : (i == 1 ? 1.0 : unit(rng));
    const double v = i < 2 ? 0.5 : unit(rng);
    sample.tip_mass =
        uncertainty.tip_mass_lo + (uncertainty.tip_mass_hi - uncertainty.tip_mass_lo) * u;
    sample.EI = uncertainty.EI_lo + (uncertainty.EI_hi - uncertainty.EI_lo) * v;
    RDESIGN_ASSIGN_OR_RETURN(const arm::ModalData data, arm::ComputeModalData(sample, modes));
    Record(Finite(SpectralAbscissa(SlidingStateMatrix(data, coefficients))), sample.tip_mass,
           sample.EI, &result, &stable);
    RDESIGN_ASSIGN_OR_RETURN(const arm::NominalShapeModel seen,
                             arm::BuildNominalShapeModel(nominal_data, nominal, sample));
    Record(Finite(SpectralAbscissa(SlidingStateMatrix(seen, nominal_data, coefficients))),
           sample.tip_mass, sample.EI, &both.nominal_shapes, &stable_nominal);
  }
  control.Report(1.0, "monte_carlo");
  result.stable_fraction = static_cast<double>(stable) / result.samples;
  both.nominal_shapes.stable_fraction =
      static_cast<double>(stable_nominal) / both.nominal_shapes.samples;
  return both;
}

StatusOr<MonteCarloResult> MonteCarloModal(const arm::ModalData& nominal,
                                           const arm::ModalDataRanges& box,
                                           const SwitchingCoefficients& coefficients,
                                           const MonteCarloOptions& options,
                                           const RunControl& control) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  MonteCarloResult result;
  int stable = 0;
  const int r = nominal.modes();
  for (int i = 0; i < options.samples; ++i) {
    if (i % 32 == 0) {
      RDESIGN_RETURN_IF_ERROR(control.Check("Monte Carlo verification"));
      control.Report(static_cast<double>(i) / options.samples, "monte_carlo");
    }
    arm::ModalData sample = nominal;
    for (int j = 0; j < r; ++j) {
      sample.A[j] = box.A_lo[j] + (box.A_hi[j] - box.A_lo[j]) * unit(rng);
      sample.B[j] = box.B_lo[j] + (box.B_hi[j] - box.B_lo[j]) * unit(rng);
      sample.phi_e[j] = box.phi_e_lo[j] + (box.phi_e_hi[j] - box.phi_e_lo[j]) * unit(rng);
    }
    sample.UpdateDerived();
    const double abscissa = SpectralAbscissa(SlidingStateMatrix(sample, coefficients));
    Record(std::isnan(abscissa) ? std::numeric_limits<double>::infinity() : abscissa, 0.0, 0.0,
           &result, &stable);
  }
  control.Report(1.0, "monte_carlo");
  result.stable_fraction = static_cast<double>(stable) / result.samples;
  return result;
}

StatusOr<double> AbscissaAtPayload(const arm::ArmParameters& nominal, double tip_mass, int modes,
                                   const SwitchingCoefficients& coefficients, ModalFilter filter) {
  arm::ArmParameters sample = nominal;
  sample.tip_mass = tip_mass;
  if (filter == ModalFilter::kNominalShapes) {
    RDESIGN_ASSIGN_OR_RETURN(const arm::ModalData nominal_data,
                             arm::ComputeModalData(nominal, modes));
    RDESIGN_ASSIGN_OR_RETURN(const arm::NominalShapeModel seen,
                             arm::BuildNominalShapeModel(nominal_data, nominal, sample));
    return SpectralAbscissa(SlidingStateMatrix(seen, nominal_data, coefficients));
  }
  RDESIGN_ASSIGN_OR_RETURN(const arm::ModalData data, arm::ComputeModalData(sample, modes));
  return SpectralAbscissa(SlidingStateMatrix(data, coefficients));
}

namespace {

// Largest x in [from, to] (from -> to, either direction) with holds(y) for all y between
// `from` and x, by a scan of `steps` and bisection at the first failure.
template <typename Predicate>
StatusOr<std::pair<double, bool>> Extend(double from, double to, int steps, Predicate holds) {
  double good = from;
  for (int i = 1; i <= steps; ++i) {
    const double x = from + (to - from) * i / steps;
    RDESIGN_ASSIGN_OR_RETURN(const bool ok, holds(x));
    if (!ok) {
      double bad = x;
      for (int b = 0; b < 40 && std::abs(bad - good) > 1e-10 * std::max(1.0, std::abs(good)); ++b) {
        const double mid = 0.5 * (good + bad);
        RDESIGN_ASSIGN_OR_RETURN(const bool mid_ok, holds(mid));
        (mid_ok ? good : bad) = mid;
      }
      return std::make_pair(good, false);
    }
    good = x;
  }
  return std::make_pair(to, true);
}

}  // namespace

StatusOr<PayloadRange> StablePayloadRange(const arm::ArmParameters& nominal, int modes,
                                          const SwitchingCoefficients& coefficients,
                                          double search_max, const RunControl& control,
                                          ModalFilter filter) {
  auto stable = [&](double m) -> StatusOr<bool> {
    RDESIGN_RETURN_IF_ERROR(control.Check("payload range search"));
    RDESIGN_ASSIGN_OR_RETURN(const double abscissa,
                             AbscissaAtPayload(nominal, m, modes, coefficients, filter));
    return abscissa < 0.0;
  };
  RDESIGN_ASSIGN_OR_RETURN(const bool nominal_stable, stable(nominal.tip_mass));
  PayloadRange range;
  if (!nominal_stable) {
    range.lo = range.hi = nominal.tip_mass;
    return range;
  }
  RDESIGN_ASSIGN_OR_RETURN(const auto hi, Extend(nominal.tip_mass, search_max, 200, stable));
  RDESIGN_ASSIGN_OR_RETURN(const auto lo, Extend(nominal.tip_mass, 0.0, 50, stable));
  range.hi = hi.first;
  range.capped_hi = hi.second;
  range.lo = lo.first;
  range.capped_lo = lo.second;
  return range;
}

StatusOr<std::optional<PayloadRange>> Theorem2PayloadRange(const arm::ArmParameters& nominal,
                                                           int modes, const PoleSet& poles,
                                                           double search_max) {
  RDESIGN_ASSIGN_OR_RETURN(const arm::ModalData nominal_data,
                           arm::ComputeModalData(nominal, modes));
  auto holds_on = [&](double lo, double hi) -> StatusOr<bool> {
    arm::ArmUncertainty u;
    u.tip_mass_lo = lo;
    u.tip_mass_hi = hi;
    u.EI_lo = u.EI_hi = nominal.EI;
    u.grid_points = 9;
    RDESIGN_ASSIGN_OR_RETURN(const arm::ModalRange range,
                             arm::ComputeModalRange(nominal, u, modes));
    const Theorem2Report report = EvaluateTheorem2(nominal_data, poles, MeasureOf(range));
    for (const ConditionReport& c : report.conditions) {
      if ((c.name == "iv" || c.name == "v" || c.name == "vi" || c.name == "4.4") && !c.holds) {
        return false;
      }
    }
    return true;
  };
  const double m0 = nominal.tip_mass;
  RDESIGN_ASSIGN_OR_RETURN(const bool at_nominal, holds_on(m0, m0));
  if (!at_nominal) return std::optional<PayloadRange>();
  RDESIGN_ASSIGN_OR_RETURN(const auto hi,
                           Extend(m0, search_max, 100, [&](double m) { return holds_on(m0, m); }));
  RDESIGN_ASSIGN_OR_RETURN(const auto lo,
                           Extend(m0, 0.0, 50, [&](double m) { return holds_on(m, m0); }));
  PayloadRange range;
  range.lo = lo.first;
  range.hi = hi.first;
  range.capped_lo = lo.second;
  range.capped_hi = hi.second;
  return std::optional<PayloadRange>(range);
}

}  // namespace rdesign::placement
