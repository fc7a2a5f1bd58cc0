#include "rdesign/placement/placement_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "rdesign/io/design_registry.h"

namespace rdesign::placement {
namespace {

using nlohmann::json;

json LabRequest() {
  return json::parse(R"({
    "version": 1,
    "arm": {"EI": 7.875, "rho_a": 0.405, "length": 1.0, "tip_mass": 0.1, "hub_inertia": 0.01,
            "g": 9.81},
    "tip_mass_range": [0.099, 0.101],
    "modes": 2,
    "verification": {"samples": 50},
    "simulation": {"enabled": false}
  })");
}

json ModalRequest() {
  return json::parse(R"({
    "modal": {"A": [100.0], "B": [0.3], "phi_e": [1.5], "length": 1.0, "g": 9.81,
              "A_range": [[99.9, 100.1]]},
    "poles": [[-1.5, 1.0], [-1.5, -1.0], [-4.0, 12.0], [-4.0, -12.0], [-40.0, 0.0]],
    "verification": {"samples": 50}
  })");
}

struct BadCase {
  std::string json_pointer;  // the value to replace
  json value;
  std::string expected_path;
};

TEST(PlacementJson, EveryBadFieldIsNamedByItsJsonPath) {
  const std::vector<BadCase> cases = {
      {"/arm/EI", -1.0, "$.arm.EI"},
      {"/arm/hub_inertia", "heavy", "$.arm.hub_inertia"},
      {"/tip_mass_range", json::array({0.2, 0.1}), "$.tip_mass_range[1]"},
      {"/tip_mass_range", json::array({0.2, 0.3}), "$.tip_mass_range"},
      {"/modes", 0, "$.modes"},
      {"/modes", 11, "$.modes"},
      {"/typo", 1, "$.typo"},
      {"/design/objective", "fastest", "$.design.objective"},
      {"/design/min_pole_separation", 1.5, "$.design.min_pole_separation"},
      {"/verification/samples", 0, "$.verification.samples"},
      {"/simulation/theta_initial", 1.0, "$.simulation.theta_initial"},
      {"/poles", json::array({json::array({-1.0, 0.0})}), "$.poles"},
      {"/EI_range", json::array({8.0, 9.0}), "$.EI_range"},
  };
  for (const BadCase& c : cases) {
    json request = LabRequest();
    request[json::json_pointer(c.json_pointer)] = c.value;
    const auto parsed = ParsePlacementRequest(request);
    ASSERT_FALSE(parsed.ok()) << c.json_pointer;
    EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument) << c.json_pointer;
    EXPECT_EQ(parsed.status().field_path(), c.expected_path)
        << c.json_pointer << ": " << parsed.status().ToString();
  }
}

TEST(PlacementJson, ModalInputErrorsNameTheModalField) {
  const std::vector<BadCase> cases = {
      {"/modal/B/0", 0.0, "$.modal.B[0]"},
      {"/modal/A_range/0", json::array({100.5, 101.0}), "$.modal.A_range[0]"},
      {"/poles/1", json::array({-1.5, -2.0}), "$.poles"},  // not conjugate
      {"/arm", json::object(), "$"},                       // both inputs
  };
  for (const BadCase& c : cases) {
    json request = ModalRequest();
    request[json::json_pointer(c.json_pointer)] = c.value;
    const auto parsed = ParsePlacementRequest(request);
    ASSERT_FALSE(parsed.ok()) << c.json_pointer;
    EXPECT_EQ(parsed.status().field_path(), c.expected_path)
        << c.json_pointer << ": " << parsed.status().ToString();
  }
  json on_h = ModalRequest();  // A_j0 = h: +-j sqrt(h) is a fixed root
  on_h["modal"]["A"][0] = 2.0 * 9.81 / M_PI;
  on_h["modal"].erase("A_range");
  const auto on_h_status = ParsePlacementRequest(on_h).status();
  EXPECT_EQ(on_h_status.field_path(), "$.modal.A[0]");
  EXPECT_NE(on_h_status.message().find("A_j0 = h"), std::string::npos);
  json two_modes = ModalRequest();
  two_modes["modal"]["A"] = {100.0, 90.0};
  two_modes["modal"]["B"] = {0.3, 0.2};
  two_modes["modal"]["phi_e"] = {1.5, 1.0};
  two_modes["modal"].erase("A_range");
  two_modes.erase("poles");
  EXPECT_EQ(ParsePlacementRequest(two_modes).status().field_path(), "$.modal.A[1]");
}

TEST(PlacementJson, GivenPolesAreAssignedAndVerified) {
  auto result = RunPlacementJson(ModalRequest(), RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& r = *result;
  EXPECT_EQ(r["schema"], "rdesign/placement-result/1");
  EXPECT_EQ(r["poles"].size(), 5u);
  EXPECT_LT(r["verification"]["max_pole_error"].get<double>(), 1e-9);
  EXPECT_LT(r["verification"]["coefficient_agreement"].get<double>(), 1e-9);
  EXPECT_EQ(r["verification"]["monte_carlo"]["samples"], 50);
  for (const char* name : {"i", "ii", "iii", "iv", "v", "vi", "2.5", "4.4"}) {
    ASSERT_TRUE(r["theorem2"]["conditions"].contains(name)) << name;
    EXPECT_TRUE(r["theorem2"]["conditions"][name].contains("value"));
    EXPECT_TRUE(r["theorem2"]["conditions"][name].contains("verdict"));
  }
  EXPECT_TRUE(r["simulation"].contains("skipped"));
  // p0 - B_1 p_1 = -(sum of poles) (the lambda^{2r+2} coefficient of eq. 3.10).
  const double p0 = r["coefficients"]["p0"], p1 = r["coefficients"]["p"][0];
  EXPECT_NEAR(p0 - 0.3 * p1, 1.5 + 1.5 + 4.0 + 4.0 + 40.0, 1e-9);
}

TEST(PlacementJson, DesignedLabArmIsStableInMonteCarloAndReportsBothPayloadRanges) {
  auto result = RunPlacementJson(LabRequest(), RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& v = (*result)["verification"];
  EXPECT_EQ(v["monte_carlo"]["stable_fraction"].get<double>(), 1.0);
  EXPECT_LT(v["monte_carlo"]["worst_abscissa"].get<double>(), 0.0);
  const double stable_hi = v["stable_payload_range"]["hi"];
  const double theorem_hi = v["theorem2_payload_range"]["hi"];
  EXPECT_GE(stable_hi, theorem_hi);  // the theorem is sufficient, never more generous
  // The sliding matrix is far from normal: the printed v (Lemma 3) holds, Bauer-Fike's fails,
  // and with (2.5) failing too the range is reported as no certificate.
  const json& t2 = (*result)["theorem2"];
  EXPECT_TRUE(t2["v_as_printed_holds"].get<bool>());
  EXPECT_FALSE(t2["conditions"]["v"]["holds"].get<bool>());
  EXPECT_GT(t2["kappa_V"].get<double>(), 1e3);
  EXPECT_FALSE(t2["certifies"].get<bool>());
  EXPECT_FALSE(v["theorem2_payload_range"]["certificate"].get<bool>());
}

TEST(PlacementJson, OneModeDesignIsCertifiedOnlyOnTheBauerFikeRangeAndMonteCarloCoversMore) {
  // With r = 1 the sign assumption (2.5) holds (B_1 phi_1e > 0): the Theorem 2 payload range
  // is a certificate, but kappa(V) ~ 1e5..1e6 makes it tiny, and +-5 % payload is not covered
  // (v fails); the independent Monte Carlo over that range is stable everywhere.
  json request = LabRequest();
  request["modes"] = 1;
  request["tip_mass_range"] = {0.095, 0.105};
  auto result = RunPlacementJson(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& t2 = (*result)["theorem2"];
  EXPECT_TRUE(t2["conditions"]["2.5"]["holds"].get<bool>());
  EXPECT_EQ(t2["first_failure"], "v") << t2.dump();
  const json& range = (*result)["verification"]["theorem2_payload_range"];
  EXPECT_TRUE(range["certificate"].get<bool>());
  EXPECT_LE(range["lo"].get<double>(), 0.1);
  EXPECT_GE(range["hi"].get<double>(), 0.1);
  EXPECT_LT(range["hi"].get<double>() - range["lo"].get<double>(), 1e-3);
  EXPECT_EQ((*result)["verification"]["monte_carlo"]["stable_fraction"].get<double>(), 1.0);
}

TEST(PlacementJson, OverflowingArmDataAreRefusedAtTheArm) {
  json request = LabRequest();
  request["arm"] = {
      {"EI", 1e-300}, {"rho_a", 1e300}, {"length", 1e-100}, {"tip_mass", 0}, {"hub_inertia", 0}};
  request["tip_mass_range"] = {0, 0};
  const auto parsed = ParsePlacementRequest(request);
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().field_path(), "$.arm") << parsed.status().ToString();
}

TEST(PlacementJson, SecantGravityDesignOfALongArmFailsForTheLocalSlopeAndTheSimulationSaysSo) {
  // A 3 m arm: sqrt(A_1) is close to sqrt(h), the best sigma is tiny, and the design relies on
  // the secant slope h = 2g/(pi l). Near the horizontal the true slope of (g/l) cos(theta) is 0:
  // there the sliding motion is unstable, and the simulation (trigonometric gravity) diverges.
  json request = LabRequest();
  request["arm"]["length"] = 3.0;
  request["arm"]["hub_inertia"] = 0.05;
  request["tip_mass_range"] = {0.0999, 0.1001};
  request["design"] = {{"max_pole_modulus", 60}};
  request["simulation"] = {{"duration", 2}, {"theta_initial", -0.05}, {"extra_modes", 0}};
  request["verification"]["gravity_slope_scan"] = true;
  auto result = RunPlacementJson(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& scan = (*result)["verification"]["gravity_slope_scan"];
  EXPECT_LT(scan["abscissa"][std::lround(20 * (2.0 / M_PI))].get<double>(), 0.5);
  EXPECT_GT(scan["abscissa"][0].get<double>(), 0.0);  // local slope 0: unstable
  EXPECT_FALSE(scan["stable_for_every_local_slope"].get<bool>());
  ASSERT_TRUE((*result)["simulation"].contains("error"));
  EXPECT_NE((*result)["simulation"]["error"].get<std::string>().find("diverged"),
            std::string::npos);
  // The lab arm (1 m) does not lean on the secant.
  json lab_request = LabRequest();
  lab_request["verification"]["gravity_slope_scan"] = true;
  auto lab = RunPlacementJson(lab_request, RunControl{});
  ASSERT_TRUE(lab.ok());
  EXPECT_TRUE(
      (*lab)["verification"]["gravity_slope_scan"]["stable_for_every_local_slope"].get<bool>());
}

TEST(PlacementJson, TooWideAPayloadRangeIsInfeasibleNamingConditionV) {
  json request = LabRequest();
  request["tip_mass_range"] = {0.05, 0.2};
  auto result = RunPlacementJson(request, RunControl{});
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInfeasible);
  EXPECT_NE(result.status().message().find("Theorem 2 v"), std::string::npos);
}

TEST(PlacementJson, ReportsProgressOfDesignMonteCarloAndSimulation) {
  json request = LabRequest();
  request["simulation"] = {{"duration", 0.5}};
  std::set<std::string> stages;
  RunControl control;
  control.progress = [&stages](double fraction, std::string_view stage) {
    EXPECT_GE(fraction, 0.0);
    EXPECT_LE(fraction, 1.0);
    stages.insert(std::string(stage));
  };
  ASSERT_TRUE(RunPlacementJson(request, control).ok());
  EXPECT_TRUE(stages.count("pole design"));
  EXPECT_TRUE(stages.count("monte_carlo"));
  EXPECT_TRUE(stages.count("simulation"));
}

TEST(PlacementJson, CancelledRunStopsWithCancelled) {
  std::atomic<bool> cancel{true};
  RunControl control;
  control.cancel_flag = &cancel;
  auto result = RunPlacementJson(LabRequest(), control);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kCancelled);
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

TEST(PlacementCli, BadRequestExitsNonZeroWithOneMessageNamingThePath) {
  const std::string dir = std::string(RDESIGN_BINARY_DIR) + "/test-out/placement_cli";
  std::system(("mkdir -p " + dir).c_str());
  json request = LabRequest();
  request["arm"]["rho_a"] = -0.4;
  std::ofstream(dir + "/bad.json") << request.dump();
  const std::string command = std::string(RDESIGN_BINARY_DIR) + "/bin/rdesign placement " + dir +
                              "/bad.json --local --output " + dir + "/bad.result.json 2> " + dir +
                              "/bad.stderr";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);  // INVALID_ARGUMENT
  const std::string stderr_text = ReadAll(dir + "/bad.stderr");
  EXPECT_NE(stderr_text.find("$.arm.rho_a"), std::string::npos) << stderr_text;
  EXPECT_EQ(std::count(stderr_text.begin(), stderr_text.end(), '\n'), 1) << stderr_text;
}

TEST(PlacementCli, GoodRequestWritesTheResult) {
  const std::string dir = std::string(RDESIGN_BINARY_DIR) + "/test-out/placement_cli";
  std::system(("mkdir -p " + dir).c_str());
  std::ofstream(dir + "/good.json") << LabRequest().dump();
  const std::string command = std::string(RDESIGN_BINARY_DIR) + "/bin/rdesign placement " + dir +
                              "/good.json --local --no-artifacts --output " + dir +
                              "/good.result.json > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const json result = json::parse(ReadAll(dir + "/good.result.json"));
  EXPECT_EQ(result["schema"], "rdesign/placement-result/1");
  EXPECT_EQ(result["coefficients"]["p"].size(), 2u);
}

TEST(PlacementJson, EveryExampleRequestParses) {
  for (const char* name :
       {"placement_lab_arm", "placement_lab_arm_wide_payload", "placement_modal_min_gain"}) {
    const std::string path =
        std::string(RDESIGN_SOURCE_DIR) + "/examples/" + name + ".request.json";
    const json request = json::parse(ReadAll(path));
    EXPECT_TRUE(ParsePlacementRequest(request).ok()) << name;
  }
}

TEST(PlacementRegistry, KindIsRegisteredAndValidatesWithTheSameParser) {
  const io::DesignKind* kind = io::FindDesignKind("placement");
  ASSERT_NE(kind, nullptr);
  json request = LabRequest();
  request["modes"] = "two";
  EXPECT_EQ(kind->validate(request).field_path(), "$.modes");
  EXPECT_TRUE(kind->validate(LabRequest()).ok());
}

}  // namespace
}  // namespace rdesign::placement

namespace rdesign::placement {
namespace {

nlohmann::json ExampleResult(const std::string& name) {
  std::ifstream file(std::string(RDESIGN_SOURCE_DIR) + "/examples/" + name + ".request.json");
  auto result = RunPlacementJson(nlohmann::json::parse(file), RunControl{});
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  return result.ok() ? *result : nlohmann::json::object();
}

TEST(PlacementReadmeFigures, LabArmExampleKeepsItsSigmaRangesConditioningAndConservatism) {
  // The figures the README prints for examples/placement_lab_arm.request.json, re-measured;
  // tolerances are those of the printed digits (ranges: the 40-step bisection's scan grid).
  const nlohmann::json r = ExampleResult("placement_lab_arm");
  EXPECT_NEAR(r["design"]["sigma"].get<double>(), 15.066, 0.005);
  EXPECT_EQ(r["design"]["ipopt_status"].get<std::string>().rfind("Solve_Succeeded", 0), 0u);
  EXPECT_NEAR(r["theorem3_start"]["sigma"].get<double>(), 0.672, 0.001);
  const nlohmann::json& v = r["verification"];
  EXPECT_EQ(v["stable_payload_range"]["lo"].get<double>(), 0.0);
  EXPECT_NEAR(v["stable_payload_range"]["hi"].get<double>(), 0.832, 0.005);
  EXPECT_NEAR(v["stable_payload_range_nominal_shapes"]["hi"].get<double>(), 0.634, 0.005);
  EXPECT_EQ(v["monte_carlo"]["stable_fraction"].get<double>(), 1.0);
  EXPECT_NEAR(v["monte_carlo"]["worst_abscissa"].get<double>(), -9.02, 0.05);
  EXPECT_NEAR(v["monte_carlo_nominal_shapes"]["worst_abscissa"].get<double>(), -9.77, 0.05);
  // kappa(V) ~ 1.2e6 and the Bauer-Fike Theorem 2 range +-1.1e-9 kg around 0.1 kg: the
  // conservatism ratio is ~4e8 (within a factor 3), and the range is no certificate.
  const double kappa = r["kappa_V"];
  EXPECT_GT(kappa, 4e5);
  EXPECT_LT(kappa, 4e6);
  const double ratio = v["conservatism_ratio"];
  EXPECT_GT(ratio, 1.2e8);
  EXPECT_LT(ratio, 1.2e9);
  EXPECT_FALSE(v["theorem2_payload_range"]["certificate"].get<bool>());
  EXPECT_LT(v["max_pole_error"].get<double>(), 1e-8);
  EXPECT_TRUE(r["simulation"]["settled"].get<bool>());
  EXPECT_NEAR(r["simulation"]["settling_time_s"].get<double>(), 0.88, 0.03);
}

TEST(PlacementReadmeFigures, WidePayloadExampleKeepsItsMonteCarloAndSimulationFigures) {
  // The README's second column (examples/placement_lab_arm_wide_payload.request.json): the same
  // poles over 0.05-0.2 kg and EI +-5 %; Monte Carlo and simulation do not use the solver's
  // constraints (closed-loop eigenvalues of the rebuilt modes, an RK4 run of the plant).
  const nlohmann::json r = ExampleResult("placement_lab_arm_wide_payload");
  EXPECT_NEAR(r["design"]["sigma"].get<double>(), 15.066, 0.005);
  EXPECT_NEAR(r["modal_range"]["sup_abs_dA"].get<double>(), 1152.0, 1.0);
  EXPECT_FALSE(r["theorem2"]["conditions"]["v"]["holds"].get<bool>());
  EXPECT_FALSE(r["theorem2"]["v_as_printed_holds"].get<bool>());
  EXPECT_FALSE(r["theorem2"]["certifies"].get<bool>());
  const nlohmann::json& v = r["verification"];
  EXPECT_EQ(v["monte_carlo"]["stable_fraction"].get<double>(), 1.0);
  EXPECT_NEAR(v["monte_carlo"]["worst_abscissa"].get<double>(), -2.64, 0.01);
  EXPECT_NEAR(v["monte_carlo_nominal_shapes"]["worst_abscissa"].get<double>(), -2.93, 0.01);
  EXPECT_NEAR(v["monte_carlo"]["worst_tip_mass"].get<double>(), 0.197, 0.001);
  EXPECT_TRUE(r["simulation"]["settled"].get<bool>());
  EXPECT_NEAR(r["simulation"]["settling_time_s"].get<double>(), 1.32, 0.03);
  EXPECT_NEAR(r["simulation"]["overshoot_percent"].get<double>(), 34.0, 1.0);
}

TEST(PlacementReadmeFigures, ModalMinGainExampleKeepsItsNormConditioningAndMonteCarlo) {
  // README: min_gain for sigma >= 2 gives coefficient norm 5165 against 84111 at the Theorem 3
  // start, kappa(V) = 101, Monte Carlo over the modal box 100 % stable. The norm is recomputed
  // from the reported coefficients; the pole error is the closed loop's (Eigen).
  const nlohmann::json r = ExampleResult("placement_modal_min_gain");
  const nlohmann::json& c = r["coefficients"];
  double norm2 = 0.0;
  for (const char* key : {"k", "p0", "pb0"}) norm2 += std::pow(c[key].get<double>(), 2);
  for (const char* key : {"p", "pb"}) {
    for (const auto& value : c[key]) norm2 += std::pow(value.get<double>(), 2);
  }
  EXPECT_NEAR(std::sqrt(norm2), 5165.0, 1.0);
  EXPECT_NEAR(r["design"]["objective_value"].get<double>(), std::sqrt(norm2), 1e-6 * 5165.0);
  EXPECT_NEAR(r["design"]["start_objective_value"].get<double>(), 84111.0, 1.0);
  EXPECT_GE(r["design"]["sigma"].get<double>(), 2.0 * (1.0 - 1e-7));
  EXPECT_NEAR(r["kappa_V"].get<double>(), 101.0, 1.0);
  EXPECT_LT(r["verification"]["max_pole_error"].get<double>(), 1e-10);
  EXPECT_EQ(r["verification"]["monte_carlo"]["stable_fraction"].get<double>(), 1.0);
}

}  // namespace
}  // namespace rdesign::placement
