// The lab-scale arm shared by the placement tests and benchmarks: a 1 m x 50 mm x 3 mm
// aluminium strip, 0.1 kg payload, 0.01 kg m^2 hub; its payload ranges and design problems.
#pragma once

#include "rdesign/arm/flexible_arm.h"
#include "rdesign/core/status.h"
#include "rdesign/placement/design.h"
#include "rdesign/placement/sliding_mode.h"

namespace rdesign::placement::testing {

inline arm::ArmParameters LabArm() {
  arm::ArmParameters a;
  a.EI = 7.875;
  a.rho_a = 0.405;
  a.length = 1.0;
  a.tip_mass = 0.1;
  a.hub_inertia = 0.01;
  a.g = 9.81;
  return a;
}

// The payload in [lo, hi], the stiffness exact.
inline arm::ArmUncertainty LabPayloadRange(double tip_mass_lo, double tip_mass_hi) {
  arm::ArmUncertainty u;
  u.tip_mass_lo = tip_mass_lo;
  u.tip_mass_hi = tip_mass_hi;
  u.EI_lo = u.EI_hi = LabArm().EI;
  return u;
}

// The pole placement problem of the lab arm's first r modes over that payload range.
inline StatusOr<DesignProblem> LabArmProblem(int r, double tip_mass_lo, double tip_mass_hi) {
  RDESIGN_ASSIGN_OR_RETURN(
      arm::ModalRange range,
      arm::ComputeModalRange(LabArm(), LabPayloadRange(tip_mass_lo, tip_mass_hi), r));
  DesignProblem problem;
  problem.nominal = range.nominal;
  problem.uncertainty = MeasureOf(range);
  return problem;
}

}  // namespace rdesign::placement::testing
