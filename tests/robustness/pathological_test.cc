// Pathological but well-formed designs: each is answered, under a deadline, either with a clear
// error (a known code, a message, and a JSON path for INVALID_ARGUMENT) or with a result that is
// correct by an independent check (for weighting: the fitted bound d covers the worst-case
// error e at every frequency, and every number is finite). How long each took is printed, not
// asserted: the test's timeout catches an engine that ignores its deadline.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>

#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "service/process.h"

namespace {

using nlohmann::json;
using rdesign::StatusCode;
using Clock = std::chrono::steady_clock;

std::filesystem::path Examples() { return std::filesystem::path(RDESIGN_SOURCE_DIR) / "examples"; }

json LoadExample(const std::string& name) {
  auto document = rdesign::io::ReadJsonFile((Examples() / name).string());
  EXPECT_TRUE(document.ok()) << document.status().ToString();
  return document.ok() ? *document : json();
}

struct Outcome {
  rdesign::StatusOr<json> result = rdesign::Status(StatusCode::kInternal, "not run");
  double seconds = 0;
};

Outcome RunWithDeadline(const std::string& kind, const json& request, double deadline_s) {
  rdesign::RunControl control;
  control.deadline = Clock::now() + std::chrono::milliseconds(static_cast<int>(deadline_s * 1e3));
  Outcome outcome;
  const auto start = Clock::now();
  outcome.result = rdesign::io::RunDesign(kind, request, control);
  outcome.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return outcome;
}

// A failure must be one of the documented codes with a message (and a path for bad input).
void ExpectClearError(const rdesign::Status& status) {
  ASSERT_FALSE(status.ok());
  const StatusCode code = status.code();
  EXPECT_TRUE(code == StatusCode::kInvalidArgument || code == StatusCode::kInfeasible ||
              code == StatusCode::kDeadlineExceeded)
      << status.ToString();
  EXPECT_FALSE(status.message().empty());
  if (code == StatusCode::kInvalidArgument) {
    ASSERT_FALSE(status.field_path().empty()) << status.ToString();
    EXPECT_EQ(status.field_path()[0], '$') << status.ToString();
  }
}

// The JSON path of the first non-finite number in `value` (empty when all are finite).
std::string FirstNonFinite(const json& value, const std::string& path = "$") {
  if (value.is_number_float()) return std::isfinite(value.get<double>()) ? "" : path;
  if (value.is_array()) {
    for (size_t i = 0; i < value.size(); ++i) {
      std::string found = FirstNonFinite(value[i], path + "[" + std::to_string(i) + "]");
      if (!found.empty()) return found;
    }
  } else if (value.is_object()) {
    for (const auto& [key, element] : value.items()) {
      std::string found = FirstNonFinite(element, path + "." + key);
      if (!found.empty()) return found;
    }
  }
  return "";
}

// Independent check of a weighting result: d_k >= e_k at every frequency (the covering
// constraint the fit must keep exact), read from the result JSON alone.
void ExpectWeightingCovers(const json& result) {
  ASSERT_TRUE(result.contains("e") && result.contains("d")) << result.dump().substr(0, 300);
  const auto e = result["e"].get<std::vector<double>>();
  const auto d = result["d"].get<std::vector<double>>();
  ASSERT_EQ(e.size(), d.size());
  ASSERT_EQ(e.size(), result["frequencies_rad_s"].size());
  for (size_t k = 0; k < e.size(); ++k) {
    ASSERT_TRUE(std::isfinite(e[k]) && std::isfinite(d[k])) << "k=" << k;
    EXPECT_GE(d[k], e[k] * (1 - 1e-9) - 1e-300) << "bound below the error at k=" << k;
  }
  EXPECT_EQ(FirstNonFinite(result), "") << "non-finite number in the result";
}

// Answered under the deadline, with a clear error or a result that `check` accepts.
void ExpectAnswered(const std::string& kind, const json& request, double deadline_s,
                    const std::function<void(const json&)>& check) {
  const Outcome outcome = RunWithDeadline(kind, request, deadline_s);
  std::cout << "[ answered ] in " << outcome.seconds << " s (deadline " << deadline_s << " s): "
            << outcome.result.status().ToString() << "\n";
  if (outcome.result.ok()) {
    check(*outcome.result);
  } else {
    ExpectClearError(outcome.result.status());
  }
}

constexpr double kDeadlineS = 20;

json Weighting() { return LoadExample("weighting_paper.request.json"); }

void ForEachLeg(json& request, const std::function<void(json&)>& f) {
  for (auto& leg : request["plant"]["legs"]) f(leg);
}

TEST(PathologicalWeighting, TinyInductanceIsAnsweredAndCovered) {
  json request = Weighting();
  ForEachLeg(request, [](json& leg) { leg["L"] = leg["L"].get<double>() * 1e-7; });
  ExpectAnswered("weighting", request, kDeadlineS, ExpectWeightingCovers);
}

TEST(PathologicalWeighting, HugeInertiaIsAnsweredAndCovered) {
  json request = Weighting();
  ForEachLeg(request, [](json& leg) { leg["J"] = leg["J"].get<double>() * 1e7; });
  request["plant"]["J12"] = request["plant"]["J12"].get<double>() * 1e7;
  ExpectAnswered("weighting", request, kDeadlineS, ExpectWeightingCovers);
}

TEST(PathologicalWeighting, ElectricalAndMechanicalPolesAlmostCoincide) {
  // L/R = J/B (to 1e-9) puts the armature pole on the mechanical one.
  json request = Weighting();
  ForEachLeg(request, [](json& leg) {
    leg["L"] =
        leg["R"].get<double>() * leg["J"].get<double>() / leg["B"].get<double>() * (1 + 1e-9);
  });
  ExpectAnswered("weighting", request, kDeadlineS, ExpectWeightingCovers);
}

TEST(PathologicalWeighting, NearlyIdenticalLegsAreAnsweredAndCovered) {
  // Repeated modes: both legs equal to 1e-12, the coupling almost gone.
  json request = Weighting();
  request["plant"]["legs"][1] = request["plant"]["legs"][0];
  request["plant"]["legs"][1]["J"] = request["plant"]["legs"][0]["J"].get<double>() * (1 + 1e-12);
  request["plant"]["J12"] = 1e-12;
  ExpectAnswered("weighting", request, kDeadlineS, ExpectWeightingCovers);
}

TEST(PathologicalWeighting, NearlyZeroSpreadIsAnsweredAndCovered) {
  // A near-singular problem: every perturbed plant equals the nominal to 1e-12.
  json request = Weighting();
  for (auto& [name, spread] : request["perturbation"]["relative"].items()) spread = 1e-12;
  ExpectAnswered("weighting", request, kDeadlineS, ExpectWeightingCovers);
}

TEST(PathologicalWeighting, ExtremeFrequencyRangeIsAnsweredAndCovered) {
  json request = Weighting();
  request["frequencies_rad_s"] = {{"min", 1e-6}, {"max", 1e9}, {"count", 200}, {"spacing", "log"}};
  ExpectAnswered("weighting", request, kDeadlineS, ExpectWeightingCovers);
}

TEST(PathologicalWeighting, OversizedSamplingStopsAtTheDeadline) {
  // Far more work than any machine does before the test's timeout (4e9 plant evaluations):
  // refused up front or stopped by the deadline, which the message names; never a result.
  json request = Weighting();
  request["perturbation"]["count"] = 2000000;
  request["frequencies_rad_s"]["count"] = 2000;
  const double deadline_s = 3;
  const Outcome outcome = RunWithDeadline("weighting", request, deadline_s);
  std::cout << "[ answered ] in " << outcome.seconds << " s (deadline " << deadline_s << " s): "
            << outcome.result.status().ToString() << "\n";
  ASSERT_FALSE(outcome.result.ok()) << "the oversized design ran to the end";
  ExpectClearError(outcome.result.status());
  const StatusCode code = outcome.result.status().code();
  EXPECT_TRUE(code == StatusCode::kDeadlineExceeded || code == StatusCode::kInvalidArgument)
      << outcome.result.status().ToString();
  if (code == StatusCode::kDeadlineExceeded) {
    EXPECT_EQ(outcome.result.status().message().rfind("deadline passed during ", 0), 0u)
        << outcome.result.status().ToString();
  }
}

json Modal() { return LoadExample("placement_modal_min_gain.request.json"); }
void ExpectFiniteResult(const json& result) {
  EXPECT_EQ(FirstNonFinite(result), "") << "non-finite number in the result";
}

TEST(PathologicalPlacement, NearlyRepeatedModesAreAnsweredClearly) {
  json request = Modal();
  request["modal"]["A"][1] = 120.0 * (1 + 1e-9);
  request["modal"]["A_range"][1] = {120.0 * (1 - 1e-10), 120.0 * (1 + 2e-9)};
  request["modal"]["A_range"][0] = {120.0 * (1 - 1e-10), 120.0 * (1 + 1e-10)};
  ExpectAnswered("placement", request, kDeadlineS, ExpectFiniteResult);
}

TEST(PathologicalPlacement, NearlyUncontrollableModeIsAnsweredClearly) {
  // An input gain (the B that beta is built from) of 1e-12: a near-singular design.
  json request = Modal();
  request["modal"]["B"][1] = -1e-12;
  request["modal"]["B_range"][1] = {-1.1e-12, -0.9e-12};
  ExpectAnswered("placement", request, kDeadlineS, ExpectFiniteResult);
}

TEST(PathologicalPlacement, ModeAlmostOnTheRigidBodyPoleIsAnsweredClearly) {
  // A first modal frequency of 1e-5 rad/s: the flexible poles almost coincide with the
  // rigid-body pair at the origin.
  json request = Modal();
  request["modal"]["A"][0] = 1e-10;
  request["modal"]["A_range"][0] = {0.9e-10, 1.1e-10};
  ExpectAnswered("placement", request, kDeadlineS, ExpectFiniteResult);
}

// Every float in a document multiplied by `scale` (integers such as counts and seeds kept).
json ScaleFloats(json value, double scale) {
  if (value.is_number_float()) return value.get<double>() * scale;
  if (value.is_array() || value.is_object()) {
    for (auto& element : value) element = ScaleFloats(element, scale);
  }
  return value;
}

// Each paper example of every registered kind, with all its real parameters scaled by 1e-8 and
// by 1e8: answered with a clear error or a finite result within the deadline.
TEST(PathologicalScales, EveryExampleScaledHugeOrTinyIsAnsweredClearly) {
  // Examples name data files relative to the source tree.
  const rdesign::testing::CurrentDirectory at_source_root(RDESIGN_SOURCE_DIR);
  int examples = 0;
  for (const auto& entry : std::filesystem::directory_iterator(Examples())) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".json") continue;
    const std::string kind = name.substr(0, name.find('_'));
    if (rdesign::io::FindDesignKind(kind) == nullptr) continue;
    ++examples;
    const json request = LoadExample(name);
    for (double scale : {1e-8, 1e8}) {
      SCOPED_TRACE(name + " scaled by " + std::to_string(scale));
      ExpectAnswered(kind, ScaleFloats(request, scale), kDeadlineS, [](const json& result) {
        EXPECT_EQ(FirstNonFinite(result), "") << "non-finite number in the result";
      });
    }
  }
  EXPECT_GT(examples, 0) << "no example of a registered kind in examples/";
}

TEST(PathologicalJson, NestingDeeperThan256IsRefusedAtTheRoot) {
  const std::string ok_text = std::string(256, '[') + std::string(256, ']');
  EXPECT_TRUE(rdesign::io::ParseJsonText(ok_text, "t").ok());
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const auto refused = rdesign::io::ParseJsonText(deep, "t");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.status().field_path(), "$");
  // Brackets inside strings are text, not nesting.
  const std::string in_string = "[\"" + std::string(1000, '[') + "\"]";
  EXPECT_TRUE(rdesign::io::ParseJsonText(in_string, "t").ok());
}

}  // namespace
