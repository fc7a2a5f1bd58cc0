#include "rdesign/stewart/stewart_json.h"

#include <string>
#include <vector>

namespace rdesign::stewart {
namespace {

using io::JsonCursor;
using io::NumberRule;

constexpr int kFrictionIndex = 8;

LegParameters ReadLeg(const JsonCursor& leg) {
  LegParameters out;
  if (!leg.valid()) return out;
  if (!leg.IsObject()) {
    leg.Fail("expected an object with keys KT, L, R, Ke, Kc, Ks, Kf, KV, B, J");
    return out;
  }
  std::vector<std::string> keys;
  for (auto name : LegParameterNames()) keys.emplace_back(name);
  leg.ExpectOnlyKeys(keys);
  for (int p = 0; p < 10; ++p) {
    const NumberRule rule =
        p == kFrictionIndex ? NumberRule::NonNegative() : NumberRule::Positive();
    LegParameter(out, p) = leg.Member(LegParameterNames()[p]).AsNumber(rule);
  }
  return out;
}

}  // namespace

DidoPlant ReadStewartPlant(const JsonCursor& cursor) {
  DidoPlant plant;
  if (!cursor.valid()) return plant;
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object {\"type\": \"stewart_dido\", \"legs\", \"J12\"}");
    return plant;
  }
  cursor.ExpectOnlyKeys({"type", "legs", "J12"});
  cursor.Member("type").AsEnum({"stewart_dido"});
  const JsonCursor legs = cursor.Member("legs");
  const size_t n = legs.ExpectArraySize(2, 2);
  for (size_t i = 0; i < n && cursor.ok(); ++i) plant.legs[i] = ReadLeg(legs.Element(i));
  const JsonCursor j12 = cursor.Member("J12");
  plant.J12 = j12.AsNumber(NumberRule::Any());
  if (!cursor.ok()) return plant;
  j12.Require(plant.J12 * plant.J12 < plant.legs[0].J * plant.legs[1].J,
              "the inertia matrix [[J_1, J12], [J12, J_2]] must be positive definite: J12^2 (" +
                  io::FormatNumber(plant.J12 * plant.J12) + ") must be < J_1 J_2 (" +
                  io::FormatNumber(plant.legs[0].J * plant.legs[1].J) + ")");
  return plant;
}

PerturbationSpec ReadPerturbationSpec(const JsonCursor& cursor) {
  PerturbationSpec spec;
  if (!cursor.valid()) return spec;
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object {\"relative\", \"distribution\", \"count\", \"seed\"}");
    return spec;
  }
  cursor.ExpectOnlyKeys({"relative", "distribution", "count", "seed", "legs"});
  if (auto legs = cursor.OptionalMember("legs")) {
    spec.common_legs = legs->AsEnum({"independent", "common"}) == "common";
  }
  const std::string distribution = cursor.Member("distribution").AsEnum({"uniform", "normal"});
  spec.distribution = distribution == "normal" ? Distribution::kNormal : Distribution::kUniform;
  // Uniform deltas must stay above -1 and normal ones (truncated at 3 sigma) too, so every
  // perturbed parameter keeps its sign.
  NumberRule spread_rule = NumberRule::NonNegative();
  spread_rule.less_than = spec.distribution == Distribution::kUniform ? 1.0 : 1.0 / 3.0;
  const JsonCursor relative = cursor.Member("relative");
  if (relative.valid() && !relative.IsObject()) {
    relative.Fail("expected an object of relative spreads, e.g. {\"Ke\": 0.05, \"J12\": 0.05}");
  }
  std::vector<std::string> keys;
  for (auto name : LegParameterNames()) keys.emplace_back(name);
  keys.emplace_back("J12");
  relative.ExpectOnlyKeys(keys);
  for (int p = 0; p < 10; ++p) {
    if (auto r = relative.OptionalMember(LegParameterNames()[p]))
      spec.leg[p] = r->AsNumber(spread_rule);
  }
  if (auto r = relative.OptionalMember("J12")) spec.J12 = r->AsNumber(spread_rule);
  spec.count = static_cast<int>(cursor.Member("count").AsInteger(1, 100000));
  spec.seed = static_cast<uint64_t>(cursor.Member("seed").AsInteger(0, int64_t{1} << 53));
  return spec;
}

nlohmann::json StewartPlantToJson(const DidoPlant& plant) {
  nlohmann::json out;
  out["type"] = "stewart_dido";
  out["legs"] = nlohmann::json::array();
  for (const auto& leg : plant.legs) {
    nlohmann::json l;
    for (int p = 0; p < 10; ++p) l[std::string(LegParameterNames()[p])] = LegParameter(leg, p);
    out["legs"].push_back(l);
  }
  out["J12"] = plant.J12;
  return out;
}

nlohmann::json PerturbationSpecToJson(const PerturbationSpec& spec) {
  nlohmann::json relative = nlohmann::json::object();
  for (int p = 0; p < 10; ++p) {
    if (spec.leg[p] != 0.0) relative[std::string(LegParameterNames()[p])] = spec.leg[p];
  }
  if (spec.J12 != 0.0) relative["J12"] = spec.J12;
  return {{"relative", relative},
          {"distribution", std::string(DistributionName(spec.distribution))},
          {"count", spec.count},
          {"seed", spec.seed},
          {"legs", spec.common_legs ? "common" : "independent"}};
}

}  // namespace rdesign::stewart
