// The JSON form of a flexible arm, shared by the placement and diagnosis requests:
//
//   "arm": {"EI": N m^2, "rho_a": kg/m, "length": m, "tip_mass": kg, "hub_inertia": kg m^2,
//           "g": m/s^2 (optional, default 9.80665), "damping_ratio": (optional, default 0)}
//
// Every error names the JSON path of the offending value (first error wins, see JsonCursor).
#pragma once

#include "rdesign/arm/flexible_arm.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::arm {

// Reads and validates the arm object at `cursor`. Unknown keys are rejected. The returned value
// must not be used before the cursor's status() is checked.
ArmParameters ReadFlexibleArm(const io::JsonCursor& cursor);

// Reads a closed interval [lo, hi] with lo <= hi, each checked with `rule`.
std::pair<double, double> ReadInterval(const io::JsonCursor& cursor, const io::NumberRule& rule);

// The arm as JSON (the inverse of ReadFlexibleArm).
nlohmann::json ArmToJson(const ArmParameters& arm);

}  // namespace rdesign::arm
