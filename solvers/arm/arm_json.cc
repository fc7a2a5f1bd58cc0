#include "rdesign/arm/arm_json.h"

namespace rdesign::arm {

using io::JsonCursor;
using io::NumberRule;

ArmParameters ReadFlexibleArm(const JsonCursor& cursor) {
  ArmParameters arm;
  if (!cursor.IsObject()) {
    if (cursor.ok())
      cursor.Fail("expected an object with EI, rho_a, length, tip_mass, hub_inertia");
    return arm;
  }
  cursor.ExpectOnlyKeys({"EI", "rho_a", "length", "tip_mass", "hub_inertia", "g", "damping_ratio"});
  arm.EI = cursor.Member("EI").AsNumber(NumberRule::Positive());
  arm.rho_a = cursor.Member("rho_a").AsNumber(NumberRule::Positive());
  arm.length = cursor.Member("length").AsNumber(NumberRule::Positive());
  arm.tip_mass = cursor.Member("tip_mass").AsNumber(NumberRule::NonNegative());
  arm.hub_inertia = cursor.Member("hub_inertia").AsNumber(NumberRule::NonNegative());
  if (auto g = cursor.OptionalMember("g")) arm.g = g->AsNumber(NumberRule::NonNegative());
  if (auto zeta = cursor.OptionalMember("damping_ratio")) {
    NumberRule rule;
    rule.at_least = 0.0;
    rule.less_than = 1.0;
    arm.damping_ratio = zeta->AsNumber(rule);
  }
  if (cursor.ok()) {
    const Status status = arm.Validate();
    if (!status.ok()) cursor.Member(status.field_path()).Fail(status.message());
  }
  return arm;
}

std::pair<double, double> ReadInterval(const JsonCursor& cursor, const NumberRule& rule) {
  const std::vector<double> values = cursor.AsNumberArray(rule, 2, 2);
  if (values.size() != 2) return {0.0, 0.0};
  if (!(values[0] <= values[1])) {
    cursor.Element(1).Fail("upper end must be >= lower end " + io::FormatNumber(values[0]));
    return {0.0, 0.0};
  }
  return {values[0], values[1]};
}

nlohmann::json ArmToJson(const ArmParameters& arm) {
  return nlohmann::json{{"EI", arm.EI},
                        {"rho_a", arm.rho_a},
                        {"length", arm.length},
                        {"tip_mass", arm.tip_mass},
                        {"hub_inertia", arm.hub_inertia},
                        {"g", arm.g},
                        {"damping_ratio", arm.damping_ratio}};
}

}  // namespace rdesign::arm
