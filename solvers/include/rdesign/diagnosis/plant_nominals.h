// Nominals for the project's own plants, built on their modules (no second plant model here):
// the Stewart DIDO leg pair (rdesign::stewart) and the flexible arm (rdesign::arm).
#pragma once

#include <optional>

#include "rdesign/arm/flexible_arm.h"
#include "rdesign/diagnosis/nominal.h"
#include "rdesign/stewart/dido_plant.h"

namespace rdesign::diagnosis {

// Inputs "u1", "u2" (amplifier inputs), outputs "theta1", "theta2" (shaft angles):
// stewart::AngleResponse. With `uncertainty`, the allowance is the largest |P_k - N| over the
// spec's sampled models (stewart::SamplePerturbedPlants).
NominalModel MakeStewartNominal(const stewart::DidoPlant& plant,
                                const std::optional<stewart::PerturbationSpec>& uncertainty);

// Input "torque" (hub torque), outputs "theta" (hub angle) and "tip_deflection", the linear
// model with `modes` modes (arm::LinearStateSpace, gravity left out). With `uncertainty`, the
// allowance is the largest deviation over the payload x EI grid. Provides the variations
// truncated_mode (mode modes+1 added: frequency factor and damping fitted) and
// payload_mismatch (tip mass fitted).
StatusOr<NominalModel> MakeArmNominal(const arm::ArmParameters& arm, int modes,
                                      const std::optional<arm::ArmUncertainty>& uncertainty);

}  // namespace rdesign::diagnosis
