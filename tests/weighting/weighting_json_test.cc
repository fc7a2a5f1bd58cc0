#include "rdesign/weighting/weighting_json.h"

#include <gtest/gtest.h>
#include <matio.h>
#include <sys/wait.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "rdesign/stewart/stewart_json.h"

namespace rdesign::weighting {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

json PaperRequestJson() {
  return io::ReadJsonFile(std::string(RDESIGN_SOURCE_DIR) +
                          "/examples/weighting_paper.request.json")
      .value();
}

// "$.path: message" of the parse, or "" when it is accepted.
std::string ParseError(const json& request) {
  const auto parsed = ParseWeightingRequest(request);
  if (parsed.ok()) return "";
  EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument);
  return parsed.status().field_path() + ": " + parsed.status().message();
}

bool StartsWith(const std::string& text, const std::string& prefix) {
  return text.rfind(prefix, 0) == 0;
}

TEST(WeightingRequest, ThePaperExampleParsesWithNegativeCoupling) {
  const auto parsed = ParseWeightingRequest(PaperRequestJson());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->plant.J12, -0.008);
  EXPECT_EQ(parsed->perturbation->count, 100);
  EXPECT_EQ(parsed->frequencies_rad_s.size(), 60u);
  EXPECT_EQ(parsed->frequencies_rad_s.front(), 1.0);
  EXPECT_EQ(parsed->frequencies_rad_s.back(), 1000.0);
}

TEST(WeightingRequest, EveryBadInputNamesItsJsonPath) {
  const json good = PaperRequestJson();
  json r = good;
  r.erase("plant");
  EXPECT_EQ(ParseError(r), "$.plant: missing required key \"plant\"");
  r = good;
  r["frequencies"] = 1;
  EXPECT_TRUE(StartsWith(ParseError(r), "$.frequencies: unknown key")) << ParseError(r);
  r = good;
  r["plant"]["legs"][0]["KT"] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ParseError(r), "$.plant.legs[0].KT: must be a finite number, got NaN");
  r = good;
  r["plant"]["legs"][1]["L"] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ParseError(r), "$.plant.legs[1].L: must be a finite number, got inf");
  r = good;
  r["plant"]["legs"][1]["J"] = -0.012;
  EXPECT_EQ(ParseError(r), "$.plant.legs[1].J: must be > 0 (got -0.012)");
  r = good;
  r["plant"]["legs"][0]["R"] = 0;
  EXPECT_EQ(ParseError(r), "$.plant.legs[0].R: must be > 0 (got 0)");
  r = good;
  r["plant"]["legs"].push_back(r["plant"]["legs"][0]);
  EXPECT_TRUE(StartsWith(ParseError(r), "$.plant.legs: ")) << ParseError(r);
  r = good;
  r["frequencies_rad_s"] = json::array();
  EXPECT_TRUE(StartsWith(ParseError(r), "$.frequencies_rad_s: ")) << ParseError(r);
  r = good;
  r["frequencies_rad_s"] = {1.0, 2.0, 2.0, 5.0};
  EXPECT_TRUE(StartsWith(ParseError(r), "$.frequencies_rad_s[2]: frequencies must be strictly"))
      << ParseError(r);
  r = good;
  r["frequencies_rad_s"]["count"] = 0;
  EXPECT_TRUE(StartsWith(ParseError(r), "$.frequencies_rad_s.count: ")) << ParseError(r);
  r = good;
  r["perturbation"]["count"] = 0;
  EXPECT_EQ(ParseError(r), "$.perturbation.count: must be an integer in [1, 100000] (got 0)");
  r = good;
  r["perturbation"]["relative"]["Kc"] = -0.05;
  EXPECT_TRUE(StartsWith(ParseError(r), "$.perturbation.relative.Kc: ")) << ParseError(r);
  r = good;
  r["version"] = 2;
  EXPECT_EQ(ParseError(r), "$.version: only version 1 is supported (got 2)");
  r = good;
  r["options"]["error_form"] = "multiplicative";
  EXPECT_TRUE(StartsWith(ParseError(r), "$.options.error_form: ")) << ParseError(r);
  r = good;
  r["options"]["wc_order"] = 3;
  EXPECT_TRUE(StartsWith(ParseError(r), "$.options.wc_order: replaced by options.wc"))
      << ParseError(r);
  r = good;
  r["options"]["wc"]["max_order"] = 0;
  EXPECT_TRUE(StartsWith(ParseError(r), "$.options.wc.max_order: ")) << ParseError(r);
  r = good;
  r["options"]["wc"]["max_overbound_db"] = -1;
  EXPECT_EQ(ParseError(r), "$.options.wc.max_overbound_db: must be > 0 (got -1)");
  r = good;
  r["options"]["wc"]["method"] = "vector_fitting";
  EXPECT_TRUE(StartsWith(ParseError(r), "$.options.wc.method: ")) << ParseError(r);
  r = good;
  r["options"]["wc"]["points"] = 3;
  EXPECT_TRUE(StartsWith(ParseError(r), "$.options.wc.points: unknown key")) << ParseError(r);
  r = good;
  r["options"]["kp_range"] = {{"min", 10}, {"max", 1}};
  EXPECT_TRUE(StartsWith(ParseError(r), "$.options.kp_range.max: ")) << ParseError(r);
  r = good;
  r.erase("perturbation");
  EXPECT_TRUE(StartsWith(ParseError(r), "$: give \"perturbation\"")) << ParseError(r);
  r = good;
  r["plant"]["J12"] = -0.0115;  // J12^2 > J_1 J_2
  EXPECT_TRUE(StartsWith(ParseError(r), "$.plant.J12: the inertia matrix")) << ParseError(r);
}

// "Measured" experiments: frd/1 responses of perturbed models, as an instrument would give.
json ExperimentsFrom(const stewart::DidoPlant& nominal, const stewart::PerturbationSpec& spec,
                     const std::vector<double>& w) {
  FrequencyResponseData frd;
  frd.inputs = {"u1", "u2"};
  frd.outputs = {"theta1", "theta2"};
  frd.frequencies_rad_s = w;
  for (int k = 0; k < spec.count; ++k) {
    FrdExperiment experiment;
    experiment.id = "run" + std::to_string(k);
    const stewart::DidoPlant model = stewart::PerturbedPlant(nominal, spec, k);
    for (double omega : w) experiment.response.push_back(stewart::AngleResponse(model, omega));
    frd.experiments.push_back(experiment);
  }
  return io::WriteFrd(frd);
}

TEST(WeightingRequest, ExperimentShapesAreChecked) {
  json r = PaperRequestJson();
  const std::vector<double> w = {1.0, 10.0, 100.0};
  stewart::PerturbationSpec spec;
  spec.count = 1;
  r["experiments"] = ExperimentsFrom(stewart::PaperExamplePlant(), spec, w);
  EXPECT_TRUE(StartsWith(ParseError(r), "$.frequencies_rad_s: must equal")) << ParseError(r);
  r["frequencies_rad_s"] = w;
  EXPECT_EQ(ParseError(r), "");
  json bad = r;
  bad["experiments"]["experiments"][0]["re"].erase(1);
  EXPECT_TRUE(StartsWith(ParseError(bad), "$.experiments.experiments[0].re: ")) << ParseError(bad);
  bad = r;
  bad["experiments"]["inputs"] = {"u1"};
  EXPECT_TRUE(StartsWith(ParseError(bad), "$.experiments.experiments[0].re[0][0]: ") ||
              StartsWith(ParseError(bad), "$.experiments.inputs: "))
      << ParseError(bad);
}

TEST(WeightingRun, MeasuredExperimentsGiveTheirOwnWorstCaseError) {
  json r = PaperRequestJson();
  r.erase("perturbation");
  const std::vector<double> w = MakeFrequencyGrid(1.0, 1000.0, 25, GridSpacing::kLog);
  r.erase("frequencies_rad_s");  // taken from the experiments
  stewart::PerturbationSpec spec;
  spec.leg[3] = spec.leg[9] = 0.08;  // Ke, J
  spec.J12 = 0.1;
  spec.count = 4;
  spec.seed = 77;
  r["experiments"] = ExperimentsFrom(stewart::PaperExamplePlant(), spec, w);
  const auto result = RunWeighting(r, RunControl());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const auto e = (*result)["e"].get<std::vector<double>>();
  ASSERT_EQ(e.size(), w.size());
  for (size_t i = 0; i < w.size(); ++i) {
    // Direct: P_k^-1 (P0 - P_k) by Eigen's inverse and SVD.
    double worst = 0.0;
    const Eigen::Matrix2cd p0 = stewart::AngleResponse(stewart::PaperExamplePlant(), w[i]);
    for (int k = 0; k < spec.count; ++k) {
      const Eigen::Matrix2cd pk = stewart::AngleResponse(
          stewart::PerturbedPlant(stewart::PaperExamplePlant(), spec, k), w[i]);
      worst = std::max(worst, SigmaMax(pk.inverse() * (p0 - pk)));
    }
    EXPECT_NEAR(e[i], worst, 1e-10 * worst);
    // d_i from the result's (b', c1, kp) with Eigen's SVD of G0 covers the worst error.
    const double kp = (*result)["kp"].get<double>();
    const double d = (*result)["b_prime"].get<double>() +
                     (*result)["c1"].get<double>() * std::hypot(w[i] * w[i], kp * w[i]) *
                         Eigen::JacobiSVD<Eigen::Matrix2cd>(
                             stewart::SpeedResponse(stewart::PaperExamplePlant(), w[i]))
                             .singularValues()[0];
    EXPECT_GE(d - worst, -1e-12) << "w " << w[i];
  }
  EXPECT_EQ((*result)["models"]["experiments"], 4);
}

TEST(WeightingRun, ResultCarriesTheDocumentedKeysConsistently) {
  json r = PaperRequestJson();
  r["perturbation"]["count"] = 30;
  const auto result = RunWeighting(r, RunControl());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& out = *result;
  for (const char* key :
       {"kp", "b_prime", "c1", "c2", "objective", "min_margin", "frequencies_rad_s", "e", "d", "Wc",
        "Wc_overbound_db", "Wc_bound", "Wc_check", "Wtm", "baseline", "kp_in_band", "warnings",
        "timing_ms", "interpretation"}) {
    EXPECT_TRUE(out.contains(key)) << key;
  }
  EXPECT_EQ(out["schema"], "rdesign/weighting-result/1");
  // num/den agree with gain, zeros and poles ([re, im]) and the integrator.
  const json& wc = out["Wc"];
  std::vector<std::complex<double>> zeros, poles;
  for (const json& z : wc["zeros"]) zeros.emplace_back(z[0].get<double>(), z[1].get<double>());
  for (const json& p : wc["poles"]) poles.emplace_back(p[0].get<double>(), p[1].get<double>());
  for (int k = 0; k < wc["integrators"].get<int>(); ++k) poles.emplace_back(0.0, 0.0);
  const TransferFunction tf(Polynomial(wc["num"].get<std::vector<double>>()),
                            Polynomial(wc["den"].get<std::vector<double>>()));
  for (double w : {0.01, 3.0, 500.0, 1e5}) {
    std::complex<double> value = wc["gain"].get<double>();
    for (const auto& z : zeros) value *= std::complex<double>(0.0, w) - z;
    for (const auto& p : poles) value /= std::complex<double>(0.0, w) - p;
    EXPECT_LT(std::abs(tf.AtFrequency(w) - value), 1e-9 * std::abs(value)) << w;
  }
  EXPECT_EQ(wc["order"].get<int>(), static_cast<int>(poles.size()));
  EXPECT_NEAR(out["c2"].get<double>(), out["kp"].get<double>() * out["c1"].get<double>(),
              1e-12 * out["c2"].get<double>());
  const auto e = out["e"].get<std::vector<double>>();
  const auto d = out["d"].get<std::vector<double>>();
  double sum = 0.0;
  for (size_t i = 0; i < e.size(); ++i) sum += (d[i] - e[i]) * (d[i] - e[i]);
  EXPECT_NEAR(out["objective"].get<double>(), sum, 1e-9 * sum + 1e-18);
  EXPECT_TRUE(out["Wc_bound"]["proven"].get<bool>());
  EXPECT_LE(out["Wc_bound"]["intervals_from_rad_s"].get<double>(), 1e-2);
  EXPECT_GE(out["Wc_bound"]["intervals_to_rad_s"].get<double>(), 1e5);
  for (const char* key : {"kp", "b_prime", "c1", "c2", "objective", "min_margin", "d"}) {
    EXPECT_TRUE(out["baseline"].contains(key)) << key;
  }
  EXPECT_EQ(out["Wtm"]["entries"].size(), 2u);
  EXPECT_EQ(out["interpretation"]["error_form"], "input_inverse_multiplicative");
  // kp is above the band here: the finding and the in-band fit are both in the result.
  ASSERT_FALSE(out["kp_in_band"].is_null());
  EXPECT_LE(out["kp_in_band"]["kp"].get<double>(), 1000.0);
  EXPECT_NEAR(out["kp_in_band"]["objective_ratio"].get<double>(),
              out["kp_in_band"]["objective"].get<double>() / out["objective"].get<double>(),
              1e-12 * out["kp_in_band"]["objective_ratio"].get<double>());
  ASSERT_EQ(out["warnings"].size(), 1u);
}

// The service's result cache and rdesign-load --verify take a result as a function of its
// request: two runs must agree on everything but timing_ms (one thread and every core alike).
TEST(WeightingRun, ResultsDifferOnlyInTimingMs) {
  json r = PaperRequestJson();
  r["perturbation"]["count"] = 40;
  auto first = RunWeighting(r, RunControl());
  auto second = RunWeighting(r, RunControl());
  ASSERT_TRUE(first.ok() && second.ok());
  first->erase("timing_ms");
  second->erase("timing_ms");
  EXPECT_EQ(first->dump(), second->dump());
}

TEST(WeightingArtifacts, WritesPlotsAndExportsThatReadBack) {
  json r = PaperRequestJson();
  r["perturbation"]["count"] = 10;
  const auto result = RunWeighting(r, RunControl());
  ASSERT_TRUE(result.ok());
  const fs::path dir = fs::path(RDESIGN_BINARY_DIR) / "test-output" / "weighting_artifacts";
  fs::remove_all(dir);
  const auto files = WriteWeightingArtifacts(r, *result, dir, "paper");
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  for (const char* name : {"paper_weights.mat", "paper_weights.m", "paper_weights.py",
                           "paper_d_e.png", "paper_wc.png"}) {
    EXPECT_TRUE(fs::exists(dir / name)) << name;
    EXPECT_GT(fs::file_size(dir / name), 100u) << name;
  }
  mat_t* mat = Mat_Open((dir / "paper_weights.mat").string().c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(mat, nullptr);
  matvar_t* kp = Mat_VarRead(mat, "kp");
  ASSERT_NE(kp, nullptr);
  EXPECT_EQ(static_cast<const double*>(kp->data)[0], (*result)["kp"].get<double>());
  Mat_VarFree(kp);
  matvar_t* den = Mat_VarRead(mat, "Wc_den");
  ASSERT_NE(den, nullptr);
  EXPECT_EQ(den->dims[1], (*result)["Wc"]["den"].size());
  Mat_VarFree(den);
  Mat_Close(mat);
  std::ifstream py(dir / "paper_weights.py");
  const std::string text((std::istreambuf_iterator<char>(py)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Wc = ct.tf("), std::string::npos);
  EXPECT_NE(text.find("Wtm = ct.tf("), std::string::npos);
}

TEST(WeightingRegistry, TheKindValidatesWithTheSameParse) {
  const io::DesignKind* kind = io::FindDesignKind("weighting");
  ASSERT_NE(kind, nullptr);
  json r = PaperRequestJson();
  EXPECT_TRUE(kind->validate(r).ok());
  r["plant"]["legs"][0]["R"] = -1;
  EXPECT_EQ(kind->validate(r).field_path(), "$.plant.legs[0].R");
}

struct CliRun {
  int exit_code;
  std::string err;
};

CliRun RunCli(const std::string& args, const std::string& name) {
  const fs::path dir = fs::path(RDESIGN_BINARY_DIR) / "test-output";
  fs::create_directories(dir);
  // One stderr file per test: ctest runs tests in parallel.
  const fs::path err = dir / (name + ".stderr");
  const std::string command = std::string(RDESIGN_BINARY_DIR) + "/bin/rdesign " + args + " 2>" +
                              err.string() + " >/dev/null";
  const int status = std::system(command.c_str());
  std::ifstream in(err);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1,
          std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>())};
}

TEST(WeightingCli, BadRequestExitsNonZeroWithThePathOnStderr) {
  const fs::path dir = fs::path(RDESIGN_BINARY_DIR) / "test-output";
  fs::create_directories(dir);
  json r = PaperRequestJson();
  r["plant"]["legs"][0]["R"] = -1;
  std::ofstream(dir / "weighting_bad.request.json") << r.dump(2);
  const CliRun run = RunCli("weighting " + (dir / "weighting_bad.request.json").string() +
                                " --local --output " + (dir / "weighting_bad.result.json").string(),
                            "weighting_cli_bad");
  EXPECT_EQ(run.exit_code, 2);  // 1 + INVALID_ARGUMENT
  EXPECT_NE(run.err.find("INVALID_ARGUMENT: $.plant.legs[0].R: must be > 0 (got -1)"),
            std::string::npos)
      << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
}

TEST(WeightingCli, ThePaperExampleRunsAndItsResultCovers) {
  const fs::path dir = fs::path(RDESIGN_BINARY_DIR) / "test-output";
  const fs::path out = dir / "weighting_paper.result.json";
  fs::remove(out);
  const CliRun run = RunCli(
      "weighting " + std::string(RDESIGN_SOURCE_DIR) +
          "/examples/weighting_paper.request.json --local --no-artifacts --output " + out.string(),
      "weighting_cli_paper");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json result = io::ReadJsonFile(out.string()).value();
  EXPECT_LT(result["baseline"]["min_margin"].get<double>(), 0.0);
  EXPECT_TRUE(result["Wc_bound"]["proven"].get<bool>());
  EXPECT_LE(result["objective"].get<double>(), result["reference_grid"]["objective"].get<double>());
}

}  // namespace
}  // namespace rdesign::weighting

namespace rdesign::weighting {
namespace {
// math-notes A.2 (corrected) quotes, from an independent computation with 100 draws of the
// paper's +-5 % perturbation, e_i = 0.13..0.23 for X_k = P_k^-1 (P0 - P_k) and 0.22..0.42 for
// the output form (P0 - P_k) P_k^-1 (1.7..1.8x). Our draws differ (seed, per-leg reading), so
// the ranges are compared loosely, and the ratio of the two forms at its ends.
TEST(WeightingRun, DefaultErrorFormIsTheInputInverseOneWithTheMathNotesRange) {
  json r = PaperRequestJson();
  r["options"].erase("error_form");
  r["options"]["reference_grid_count"] = 0;
  const auto input = RunWeighting(r, RunControl());
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  EXPECT_EQ((*input)["interpretation"]["error_form"], "input_inverse_multiplicative");
  r["options"]["error_form"] = "output_inverse_multiplicative";
  const auto output = RunWeighting(r, RunControl());
  ASSERT_TRUE(output.ok()) << output.status().ToString();
  const auto e_in = (*input)["e"].get<std::vector<double>>();
  const auto e_out = (*output)["e"].get<std::vector<double>>();
  const double in_min = *std::min_element(e_in.begin(), e_in.end());
  const double in_max = *std::max_element(e_in.begin(), e_in.end());
  EXPECT_NEAR(in_min, 0.13, 0.03);
  EXPECT_NEAR(in_max, 0.23, 0.03);
  const double ratio_max = *std::max_element(e_out.begin(), e_out.end()) / in_max;
  const double ratio_min = *std::min_element(e_out.begin(), e_out.end()) / in_min;
  EXPECT_GT(ratio_max, 1.5);
  EXPECT_LT(ratio_max, 2.2);
  EXPECT_GT(ratio_min, 1.5);
  EXPECT_LT(ratio_min, 2.2);
}
}  // namespace
}  // namespace rdesign::weighting

namespace rdesign::weighting {
namespace {
TEST(WeightingRun, ASingularMeasuredResponseIsNamedByItsExperimentPath) {
  json r = PaperRequestJson();
  r.erase("perturbation");
  r.erase("frequencies_rad_s");
  stewart::PerturbationSpec spec;
  spec.count = 2;
  r["experiments"] = ExperimentsFrom(stewart::PaperExamplePlant(), spec, {1.0, 10.0, 100.0});
  // Experiment 1 measured nothing on input 2 at 10 rad/s: P_k is singular there.
  r["experiments"]["experiments"][1]["re"][1][0][1] = 0.0;
  r["experiments"]["experiments"][1]["re"][1][1][1] = 0.0;
  r["experiments"]["experiments"][1]["im"][1][0][1] = 0.0;
  r["experiments"]["experiments"][1]["im"][1][1][1] = 0.0;
  const auto result = RunWeighting(r, RunControl());
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(result.status().field_path(), "$.experiments.experiments[1]");
  EXPECT_NE(result.status().message().find("experiment \"run1\""), std::string::npos)
      << result.status().message();
}
}  // namespace
}  // namespace rdesign::weighting
