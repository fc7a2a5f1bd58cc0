#include "case_model.h"

#include <algorithm>

#include "plant_catalogue.h"

namespace physical_suite {

nlohmann::json Effect::Label() const {
  nlohmann::json params = nlohmann::json::array();
  for (const auto& p : parameters) params.push_back({{"name", p.name}, {"value", p.value}, {"exact", p.exact}});
  nlohmann::json j = {{"effect", name}, {"where", where}, {"physics", physics}, {"parameters", params}};
  if (!variant.empty()) j["variant"] = variant;
  return j;
}

Rig BuildRig(const PlantInstance& plant, const std::vector<Effect>& effects) {
  std::vector<const Effect*> ordered;
  for (const auto& e : effects) ordered.push_back(&e);
  std::stable_sort(ordered.begin(), ordered.end(),
                   [](const Effect* a, const Effect* b) { return a->stage < b->stage; });
  RigBuilder b;
  b.plant = &plant;
  b.arm = plant.arm_truth;
  auto e = ordered.begin();
  for (; e != ordered.end() && (*e)->stage == Stage::kPlantParameters; ++e) (*e)->apply(b);
  switch (plant.kind) {
    case PlantKind::kStewart:
      b.rig.core = BuildStewartPair(plant.stewart_truth);
      b.drive_dof = {0, 1};
      b.sensor_dof = {0, 1};
      break;
    case PlantKind::kArm: {
      // Time-domain simulation runs on the hub with six clamped modes (within 2e-3 of the
      // full model up to past the third mode, physics_test); frequency responses use it all.
      const bool time_domain = std::any_of(effects.begin(), effects.end(), [](const Effect& x) { return x.time_domain; });
      if (time_domain) {
        b.rig.core = ReducedArm(b.arm, 6);
        b.drive_dof = {0};
        b.sensor_dof = {0, -1};
        break;
      }
      const ArmFe arm = BuildArmFe(b.arm);
      b.rig.core = arm.rig;
      b.drive_dof = {arm.hub_dof};
      b.sensor_dof = {arm.hub_dof, arm.tip_dof};
      break;
    }
    default:
      b.rig.core = BuildDcDrive(plant.drive_truth);
      b.drive_dof = {0};
      b.sensor_dof = {0};
  }
  for (; e != ordered.end(); ++e) (*e)->apply(b);
  return b.rig;
}

ArmParameters TruthArm(const PlantInstance& plant, const std::vector<Effect>& effects) {
  RigBuilder b;
  b.plant = &plant;
  b.arm = plant.arm_truth;
  for (const auto& e : effects)
    if (e.stage == Stage::kPlantParameters) e.apply(b);
  return b.arm;
}

}  // namespace physical_suite
