// Tests of the case generator (plan coverage, the truth inside the stated set, blindness,
// determinism, visibility) and of the scorer (locations, rates, intervals, calibration).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "effect_catalogue.h"
#include "generator.h"
#include "plant_catalogue.h"
#include "scorer.h"

namespace physical_suite {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

class PhysicalSuiteGenerated : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("physical_suite_test_" + std::to_string(::getpid()));
    ASSERT_EQ(Generate({7, 312, dir_.string()}), 0);
    labels_ = ReadJson(dir_ / "labels.json");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
  static json labels_;
};
fs::path PhysicalSuiteGenerated::dir_;
json PhysicalSuiteGenerated::labels_;

TEST_F(PhysicalSuiteGenerated, EveryLabelClassHasAtLeastTwentyCases) {
  std::map<std::string, int> count;
  for (const json& c : labels_["cases"]) ++count[c["label"]];
  EXPECT_EQ(count.size(), 13u);
  for (const auto& [label, n] : count) EXPECT_GE(n, 20) << label;
  EXPECT_EQ(labels_["cases"].size(), 312u);
}

TEST_F(PhysicalSuiteGenerated, EverySingleEffectSitsAtEveryPlacementOfEachPlant) {
  std::map<std::string, std::set<std::string>> seen;  // effect/plant -> where|variant
  std::map<std::string, PlantKind> kinds = {{"dc_motor_position", PlantKind::kMotorPosition},
                                            {"stewart_leg_pair", PlantKind::kStewart}, {"flexible_arm", PlantKind::kArm}};
  for (const json& c : labels_["cases"])
    if (c["effects"].size() == 1 && c["label"] != "pair")
      seen[c["label"].get<std::string>() + "/" + c["plant"].get<std::string>()].insert(c["effects"][0]["where"]);
  for (const auto& [plant, kind] : kinds) {
    PlantInstance p = DrawPlant(kind, false, *std::make_unique<Rng>(1));
    for (const std::string& effect : LibraryEffects(kind)) {
      std::set<std::string> expected;
      for (const Placement& at : Placements(effect, kind)) expected.insert(detail::Where(p, at.side, at.channel));
      if (kind == PlantKind::kMotorPosition) continue;  // the three drive kinds share their cases
      EXPECT_EQ(seen[effect + "/" + plant], expected) << effect << " on " << plant;
    }
  }
}

TEST_F(PhysicalSuiteGenerated, RequestsSayNothingAboutTheCase) {
  for (const json& c : labels_["cases"]) {
    const json r = ReadJson(dir_ / c["file"].get<std::string>());
    std::set<std::string> keys;
    for (const auto& [k, v] : r.items()) keys.insert(k);
    EXPECT_EQ(keys, (std::set<std::string>{"version", "nominal", "uncertainty", "measured"})) << c["id"];
    const std::string text = r.dump();
    for (const char* word : {"delay", "friction", "backlash", "resonance", "coupling", "lag", "payload",
                             "truncated", "label", "effect", "explainable"})
      EXPECT_EQ(text.find(word), std::string::npos) << c["id"] << " mentions " << word;
    // Amplitude-dependent effects always come with two amplitudes.
    std::set<double> amplitudes;
    for (const json& e : r["measured"]["experiments"]) amplitudes.insert(e["amplitude"].get<double>());
    for (const json& e : c["effects"]) {
      if (e["effect"] == "coulomb_friction" || e["effect"] == "backlash") {
        EXPECT_EQ(amplitudes.size(), 2u) << c["id"];
      }
    }
    EXPECT_EQ(r["measured"]["experiments"].size(), 3 * amplitudes.size());
  }
}

TEST_F(PhysicalSuiteGenerated, EveryCasePassesTheVisibilityRules) {
  for (const json& c : labels_["cases"]) {
    EXPECT_TRUE(c["generator"]["visibility"]["visible"].get<bool>()) << c["id"];
    if (c["label"] != "none" && c["label"] != "not_explainable") {
      EXPECT_GE(c["generator"]["visibility"]["gap_frequencies"].get<int>(), 3) << c["id"];
    }
  }
}

TEST(PhysicalSuiteGenerator, TheSameSeedGivesTheSameFiles) {
  const fs::path a = fs::temp_directory_path() / "physical_suite_det_a", b = fs::temp_directory_path() / "physical_suite_det_b";
  ASSERT_EQ(Generate({11, 26, a.string()}), 0);
  ASSERT_EQ(Generate({11, 26, b.string()}), 0);
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream fa(entry.path()), fb(b / fs::relative(entry.path(), a));
    const std::string sa((std::istreambuf_iterator<char>(fa)), {}), sb((std::istreambuf_iterator<char>(fb)), {});
    EXPECT_EQ(sa, sb) << entry.path();
  }
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(PhysicalSuitePlants, TheTruthLiesInsideTheStatedSet) {
  Rng rng(3);
  for (int k = 0; k < 30; ++k) {
    for (PlantKind kind : {PlantKind::kMotorPosition, PlantKind::kMotorVelocity, PlantKind::kServoPosition}) {
      const PlantInstance p = DrawPlant(kind, false, rng);
      const double r = p.uncertainty["relative"];
      const TransferFunction n = DcDriveTransferFunction(p.drive_nominal), t = DcDriveTransferFunction(p.drive_truth);
      for (double w : p.w) EXPECT_LE(std::abs(t.Response(w) / n.Response(w) - 1.0), 0.5 * r + 1e-12);
    }
    const PlantInstance s = DrawPlant(PlantKind::kStewart, false, rng);
    const double r = s.uncertainty["relative"]["J"];
    for (int leg = 0; leg < 2; ++leg) {
      EXPECT_LE(std::abs(s.stewart_truth.legs[leg].J / s.stewart_nominal.legs[leg].J - 1), 0.3 * r);
      EXPECT_LE(std::abs(s.stewart_truth.legs[leg].Ke / s.stewart_nominal.legs[leg].Ke - 1), 0.3 * r);
    }
    const PlantInstance a = DrawPlant(PlantKind::kArm, false, rng);
    EXPECT_GT(a.arm_truth.tip_mass, a.uncertainty["tip_mass"][0].get<double>());
    EXPECT_LT(a.arm_truth.tip_mass, a.uncertainty["tip_mass"][1].get<double>());
    EXPECT_GT(a.arm_truth.EI, a.uncertainty["EI"][0].get<double>());
    EXPECT_LT(a.arm_truth.EI, a.uncertainty["EI"][1].get<double>());
    // Without a truncated-mode case the grid ends well below the third mode.
    EXPECT_LT(a.w_max(), 0.61 * a.arm_nominal_modes(2));
  }
}

TEST(PhysicalSuiteScorer, LocationsFollowTheContractsEquivalences) {
  EXPECT_EQ(LocationClass("delay", "input u", 1, 1), LocationClass("delay", "output y", 1, 1));
  EXPECT_EQ(LocationClass("gain_error", "every input", 2, 2), LocationClass("gain_error", "every output", 2, 2));
  EXPECT_NE(LocationClass("gain_error", "input u1", 2, 2), LocationClass("gain_error", "every input", 2, 2));
  EXPECT_NE(LocationClass("gain_error", "input u1", 2, 2), LocationClass("gain_error", "output theta1", 2, 2));
  EXPECT_EQ(LocationClass("delay", "input torque", 1, 2), LocationClass("delay", "every output", 1, 2));
  EXPECT_NE(LocationClass("delay", "output theta", 1, 2), LocationClass("delay", "every output", 1, 2));
  EXPECT_EQ(LocationClass("backlash", "input torque", 1, 2), LocationClass("backlash", "every input", 1, 2));
  EXPECT_NE(LocationClass("coulomb_friction", "input u1", 2, 2), LocationClass("coulomb_friction", "every input", 2, 2));
  EXPECT_NE(LocationClass("coulomb_friction", "input u", 1, 1), LocationClass("coulomb_friction", "output y", 1, 1));
  EXPECT_NE(LocationClass("cross_coupling", "between inputs", 2, 2), LocationClass("cross_coupling", "between outputs", 2, 2));
}

json Case(int id, const std::string& label, json effects) {
  return {{"id", id}, {"plant", "stewart_leg_pair"}, {"label", label}, {"effects", effects},
          {"inputs", {"u1", "u2"}}, {"outputs", {"theta1", "theta2"}}};
}

json Verdict(const std::string& status, json effects, double confidence) {
  return {{"verdict", {{"status", status}, {"effects", effects}, {"confidence", confidence}}}};
}

TEST(PhysicalSuiteScorer, ScoresRatesLocationsCoverageAndCalibration) {
  const json delay = {{"effect", "delay"}, {"where", "every input"},
                      {"parameters", {{{"name", "delay"}, {"value", 0.002}, {"exact", true}}}}};
  const json gain = {{"effect", "gain_error"}, {"where", "output theta1"},
                     {"parameters", {{{"name", "gain_factor"}, {"value", 1.3}, {"exact", true}}}}};
  const json labels = {{"cases", {Case(0, "none", json::array()), Case(1, "delay", {delay}),
                                  Case(2, "pair", {delay, gain}), Case(3, "not_explainable", json::array()),
                                  Case(4, "gain_error", {gain})}}};
  auto claimed = [](const std::string& name, const std::string& where, double value, double se) {
    return json{{"effect", name}, {"where", where},
                {"parameters", {{{"name", name == "delay" ? "delay" : "gain_factor"}, {"value", value}, {"std_error", se}}}}};
  };
  std::map<int, json> results = {
      {0, Verdict("none", json::array(), 0.9)},
      {1, Verdict("explained", {claimed("delay", "every output", 0.0021, 0.0001)}, 0.9)},  // right, covered
      {2, Verdict("partial", {claimed("delay", "every input", 0.0025, 0.0001), claimed("gain_error", "output theta1", 1.3, 0.01)}, 0.4)},
      {3, Verdict("unexplained", json::array(), 0.2)}};
  const json r = ScoreCases(labels, results, {{4, "diagnosis failed: boom"}});
  EXPECT_EQ(r["right"]["right"], 3);
  EXPECT_EQ(r["right"]["n"], 5);
  EXPECT_EQ(r["failed_diagnoses"], 1);
  EXPECT_EQ(r["names_right_but_partial"], 1);
  EXPECT_EQ(r["effects_claimed_on_none"], 0);
  EXPECT_EQ(r["location_right"]["right"], 1);  // "every output" is "every input" for a delay
  EXPECT_EQ(r["location_right"]["n"], 1);
  // Exact parameters: 0.0021 +- 0.000196 covers 0.002; 0.0025 does not; 1.3 +- 0.0196 covers 1.3.
  EXPECT_EQ(r["interval_coverage_exact"]["right"], 2);
  EXPECT_EQ(r["interval_coverage_exact"]["n"], 3);
  // Confidence bins: 0.9 (two right: observed 1), 0.4 (wrong), 0.2 (right).
  EXPECT_NEAR(r["expected_calibration_error"].get<double>(), (2 * 0.1 + 0.4 + 0.8) / 4.0, 1e-12);
  EXPECT_FALSE(r["targets_met"].get<bool>());
  EXPECT_EQ(r["failures"].size(), 2u);
  // Wilson 95 % for 3/5.
  EXPECT_NEAR(r["right"]["lo"].get<double>(), 0.2307, 1e-3);
  EXPECT_NEAR(r["right"]["hi"].get<double>(), 0.8824, 1e-3);
}

TEST(PhysicalSuiteScorer, ClaimingAnEffectOnANoneCaseIsCountedEvenWhenTheStatusSaysNone) {
  const json labels = {{"cases", {Case(0, "none", json::array())}}};
  const json bogus = {{"effect", "delay"}, {"where", "every input"}, {"parameters", json::array()}};
  const json r = ScoreCases(labels, {{0, Verdict("none", {bogus}, 0.99)}}, {});
  EXPECT_EQ(r["effects_claimed_on_none"], 1);
  EXPECT_EQ(r["right"]["right"], 0);
}

}  // namespace
}  // namespace physical_suite
