// Verification of a designed switching function independent of Theorem 2: sample the
// uncertainty, rebuild the exact modal data of each sample (frequency equation, mode shapes,
// integrals), and look at the eigenvalues of the sliding-motion state matrix.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "rdesign/arm/flexible_arm.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/placement/sliding_mode.h"

namespace rdesign::placement {

struct MonteCarloOptions {
  int samples = 400;  // uncertainty samples; default 400
  uint64_t seed = 1;  // PRNG seed (std::mt19937_64); default 1
  Status Validate() const;
};

// What the controller's modal coordinates are. kExact: the modes of the actual arm (a modal
// filter that knows the payload, as the paper's analysis assumes); kNominalShapes: the
// projection on the nominal arm's shapes (a real filter), arm::NominalShapeModel.
enum class ModalFilter { kExact, kNominalShapes };

struct MonteCarloResult {
  int samples = 0;
  double stable_fraction = 0.0;
  double worst_abscissa = 0.0;  // max over samples of max Re(eig)
  double worst_tip_mass = 0.0;  // the sample that gave worst_abscissa
  double worst_EI = 0.0;
};

// Physical arm: payload uniform in [tip_mass_lo, tip_mass_hi], EI uniform in [EI_lo, EI_hi];
// per sample the sliding motion with exact modal data (`exact`) and in the nominal shapes'
// coordinates (`nominal_shapes`), on the same samples. Polls control.Check, reports progress.
struct PhysicalMonteCarlo {
  MonteCarloResult exact, nominal_shapes;
};
StatusOr<PhysicalMonteCarlo> MonteCarloPhysical(const arm::ArmParameters& nominal,
                                                const arm::ArmUncertainty& uncertainty, int modes,
                                                const SwitchingCoefficients& coefficients,
                                                const MonteCarloOptions& options,
                                                const RunControl& control);

// Modal data given directly: every A_j, B_j, phi_je uniform in its box.
StatusOr<MonteCarloResult> MonteCarloModal(const arm::ModalData& nominal,
                                           const arm::ModalDataRanges& box,
                                           const SwitchingCoefficients& coefficients,
                                           const MonteCarloOptions& options,
                                           const RunControl& control);

// Spectral abscissa of the sliding motion for the arm with payload `tip_mass` (EI nominal).
StatusOr<double> AbscissaAtPayload(const arm::ArmParameters& nominal, double tip_mass, int modes,
                                   const SwitchingCoefficients& coefficients,
                                   ModalFilter filter = ModalFilter::kExact);

// The largest payload interval around the nominal payload on which the sliding motion stays
// stable (EI nominal), searched on [0, search_max] by a scan and bisection of the abscissa's
// sign change; `capped_*` when stability held up to the search limit.
struct PayloadRange {
  double lo = 0.0, hi = 0.0;
  bool capped_lo = false, capped_hi = false;
};
StatusOr<PayloadRange> StablePayloadRange(const arm::ArmParameters& nominal, int modes,
                                          const SwitchingCoefficients& coefficients,
                                          double search_max, const RunControl& control,
                                          ModalFilter filter = ModalFilter::kExact);

// The largest payload interval around nominal for which Theorem 2 iv-vi (and 4.4) hold with
// the designed sigma (EI nominal); the sign assumption 2.5 is reported separately and not
// part of this range. nullopt when they fail already at the nominal payload.
StatusOr<std::optional<PayloadRange>> Theorem2PayloadRange(const arm::ArmParameters& nominal,
                                                           int modes, const PoleSet& poles,
                                                           double search_max);

}  // namespace rdesign::placement
