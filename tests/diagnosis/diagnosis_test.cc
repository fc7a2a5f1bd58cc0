#include "rdesign/diagnosis/diagnosis.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "diagnosis/blind_cases.h"
#include "rdesign/diagnosis/diagnosis_json.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "rdesign/rig/rig.h"

namespace rdesign::diagnosis {
namespace {

using nlohmann::json;

// A small valid SISO request: 20 / (s (0.05 s + 1)), noise-free data equal to the nominal.
json ValidRequest() {
  json request;
  request["nominal"] = {{"type", "transfer_function"}, {"num", {20.0}}, {"den", {0.05, 1.0, 0.0}}};
  FrequencyResponseData data;
  data.inputs = {"u"};
  data.outputs = {"y"};
  data.frequencies_rad_s = {1, 2, 4, 8, 16, 32};
  for (int k = 0; k < 2; ++k) {
    FrdExperiment e;
    e.id = "run" + std::to_string(k);
    for (double w : data.frequencies_rad_s) {
      const std::complex<double> s(0, w);
      Eigen::MatrixXcd m(1, 1);
      m(0, 0) = 20.0 / (s * (0.05 * s + 1.0)) * (1.0 + 0.01 * k);
      e.response.push_back(m);
    }
    data.experiments.push_back(e);
  }
  request["measured"] = io::WriteFrd(data);
  return request;
}

Status ParseStatus(const json& request) { return ReadDiagnoseRequest(request).status(); }

TEST(DiagnoseRequest, AcceptsTheValidRequest) {
  EXPECT_TRUE(ParseStatus(ValidRequest()).ok()) << ParseStatus(ValidRequest()).ToString();
}

TEST(DiagnoseRequest, MismatchedSizesNameTheArray) {
  json request = ValidRequest();
  request["measured"]["experiments"][1]["re"].erase(5);
  const Status s = ParseStatus(request);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.field_path(), "$.measured.experiments[1].re");
}

TEST(DiagnoseRequest, NaNIsRejectedAtItsElement) {
  json request = ValidRequest();
  request["measured"]["experiments"][0]["im"][2][0][0] = std::nan("");
  const Status s = ParseStatus(request);
  EXPECT_EQ(s.field_path(), "$.measured.experiments[0].im[2][0][0]");
  EXPECT_NE(s.message().find("finite"), std::string::npos) << s.message();
}

TEST(DiagnoseRequest, UnknownEffectNameListsTheKnownOnes) {
  json request = ValidRequest();
  request["options"] = {{"effects", {"delay", "friction"}}};
  const Status s = ParseStatus(request);
  EXPECT_EQ(s.field_path(), "$.options.effects[1]");
  EXPECT_NE(s.message().find("coulomb_friction"), std::string::npos) << s.message();
}

TEST(DiagnoseRequest, NonIncreasingFrequenciesNameTheElement) {
  json request = ValidRequest();
  request["measured"]["frequencies_rad_s"][3] = 4.0;
  const Status s = ParseStatus(request);
  EXPECT_EQ(s.field_path(), "$.measured.frequencies_rad_s[3]");
}

TEST(DiagnoseRequest, ANominalWithoutTheDataChannelsIsRejected) {
  json request = ValidRequest();
  request["measured"]["outputs"] = {"tip"};
  const Status s = ParseStatus(request);
  EXPECT_EQ(s.field_path(), "$.measured.outputs[0]");
  EXPECT_NE(s.message().find("no output \"tip\""), std::string::npos) << s.message();
}

TEST(DiagnoseRequest, AnOutOfRangeOptionNamesItsPath) {
  json request = ValidRequest();
  request["options"] = {{"split", {{"holdout_fraction", 0.9}}}};
  EXPECT_EQ(ParseStatus(request).field_path(), "$.options.split.holdout_fraction");
  request["options"] = {{"gap_threshold", 3}};
  EXPECT_EQ(ParseStatus(request).field_path(), "$.options.gap_threshold");
}

TEST(DiagnoseRequest, ANominalPoleOnAMeasuredFrequencyIsAnErrorNotACrash) {
  json request = ValidRequest();
  request["nominal"]["den"] = {1.0, 0.0, 4.0};  // poles at +-2j, and 2 rad/s is measured
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().field_path(), "$.nominal");
}

TEST(DiagnoseRequest, DataFilesMustBeRegularFiles) {
  json request = ValidRequest();
  request["measured"] = {{"file", "/dev/zero"}};
  EXPECT_EQ(ParseStatus(request).field_path(), "$.measured.file");
  request["measured"] = {{"format", "csv"}, {"file", "/no/such/file.csv"}};
  const Status s = ParseStatus(request);
  EXPECT_EQ(s.field_path(), "$.measured.file");
  EXPECT_NE(s.message().find("working directory"), std::string::npos) << s.message();
}

TEST(DiagnoseRequest, TheRegistryRunsTheSameParse) {
  json request = ValidRequest();
  request["options"] = {{"effects", {"dealy"}}};
  const Status s = io::ValidateDesign("diagnose", request);
  EXPECT_EQ(s.field_path(), "$.options.effects[0]");
}

TEST(DiagnoseCli, TheRealBinaryExitsWithTheJsonPath) {
  json request = ValidRequest();
  request["measured"]["frequencies_rad_s"][2] = 1.5;
  const std::string path = std::string(RDESIGN_BINARY_DIR) + "/tests/diagnose_bad.request.json";
  std::ofstream(path) << request.dump();
  const std::string command = std::string(RDESIGN_BINARY_DIR) + "/bin/rdesign diagnose " + path +
                              " --local --output /dev/null 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[512];
  while (fgets(buffer, sizeof(buffer), pipe) != nullptr) output += buffer;
  const int rc = pclose(pipe);
  EXPECT_EQ(WEXITSTATUS(rc), 2) << output;
  EXPECT_NE(output.find("$.measured.frequencies_rad_s[2]"), std::string::npos) << output;
  EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), 1) << output;
}

TEST(GainPhaseCsv, RowsAndColumnsAndSweepsGiveTheSameData) {
  const std::string rows =
      "1,1,2,2,4,4\n0.5,0.52,0.4,0.41,0.2,0.21\n-0.1,-0.12,-0.5,-0.52,-1,-1.1\n";
  const std::string columns =
      "omega,gain,phase\n1 0.5 -0.1\n1 0.52 -0.12\n2 0.4 -0.5\n2 0.41 -0.52\n4 0.2 -1\n4 0.21 "
      "-1.1\n";
  const std::string sweeps =
      "1,0.5,-0.1\n2,0.4,-0.5\n4,0.2,-1\n1,0.52,-0.12\n2,0.41,-0.52\n4,0.21,-1.1\n";
  auto a = ParseGainPhaseCsv(rows, {}, "$.measured.text");
  auto b = ParseGainPhaseCsv(columns, {}, "$.measured.text");
  auto c = ParseGainPhaseCsv(sweeps, {}, "$.measured.text");
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  for (const auto* d : {&*a, &*b, &*c}) {
    ASSERT_EQ(d->frequencies_rad_s, (std::vector<double>{1, 2, 4}));
    ASSERT_EQ(d->experiments.size(), 2u);
    EXPECT_NEAR(std::abs(d->experiments[1].response[1](0, 0)), 0.41, 1e-12);
    EXPECT_NEAR(std::arg(d->experiments[1].response[1](0, 0)), -0.52, 1e-12);
  }
}

TEST(GainPhaseCsv, RejectsNaNDecreasingFrequenciesAndRaggedRows) {
  auto nan = ParseGainPhaseCsv("1,2,3\n0.5,nan,0.2\n0,0,0\n", {}, "$.measured.file");
  EXPECT_EQ(nan.status().field_path(), "$.measured.file");
  EXPECT_NE(nan.status().message().find("line 2, entry 2"), std::string::npos)
      << nan.status().message();
  auto decreasing = ParseGainPhaseCsv("1,3,2,4\n1,1,1,1\n0,0,0,0\n", {}, "$.measured.file");
  EXPECT_NE(decreasing.status().message().find("must increase"), std::string::npos);
  auto ragged = ParseGainPhaseCsv("1,2,3,4\n1,1,1\n0,0,0,0\n", {}, "$.measured.file");
  EXPECT_NE(ragged.status().message().find("different lengths"), std::string::npos);
}

TEST(DiagnoseRequest, CsvSourcesAtTwoAmplitudesAreMergedIntoTwoGroups) {
  json request = ValidRequest();
  const std::string text =
      "1,2,4,8,16,32\n20,5,1.2,0.3,0.07,0.015\n-1.6,-1.7,-1.8,-1.9,-2.2,-2.5\n";
  request["measured"] = json::array({{{"format", "csv"}, {"text", text}, {"amplitude", 1.0}},
                                     {{"format", "csv"}, {"text", text}, {"amplitude", 2.0}}});
  auto parsed = ReadDiagnoseRequest(request);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  ASSERT_EQ(parsed->measured.experiments.size(), 2u);
  EXPECT_EQ(*parsed->measured.experiments[1].amplitude, 2.0);
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ((*result)["gap"]["amplitude_groups"], 2);

  request["measured"][1]["text"] = "1,2,4,8,16,64\n20,5,1.2,0.3,0.07,0.015\n0,0,0,0,0,0\n";
  EXPECT_EQ(ParseStatus(request).field_path(), "$.measured[1]");
}

// gain / (s (tau s + 1)): an inertia with viscous damping, as a 1x1 transfer matrix.
TransferMatrix DampedInertia(double gain, double tau) {
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{gain}),
                                 Polynomial(std::vector<double>{tau, 1.0, 0.0}));
  return tm;
}

TEST(DescribingFunctions, FrictionMatchesTheTimeDomainSineDwell) {
  // Inertia with viscous damping, 1 / (s (0.5 s + 1)): the describing function of Coulomb
  // friction against an independent time-domain simulation with the first harmonic extracted.
  // The describing function is an approximation (it neglects the higher harmonics): measured
  // here within 5 % for friction up to a quarter of the drive amplitude (about 18 % at half).
  const TransferMatrix tm = DampedInertia(1.0, 0.5);
  auto ss = rig::Realize(tm);
  ASSERT_TRUE(ss.ok());
  rig::RigOptions options;
  options.steps_per_period = 400;
  options.settle_periods = 6;
  for (double w : {0.5, 2.0, 8.0}) {
    for (double friction : {0.1, 0.25}) {
      rig::DwellNonlinearity nl;
      nl.friction = friction;
      const std::complex<double> dwell = rig::SineDwell(*ss, 0, w, 1.0, nl, options)(0);
      const std::complex<double> df =
          FrictionColumnResponse(tm.AtFrequency(w), 0, 1.0, friction)(0);
      EXPECT_LT(std::abs(dwell - df) / std::abs(df), 0.05) << "w " << w << " F " << friction;
    }
  }
}

// A motor read by a tachometer, J v' = u - b v - F(v), y = v, with Coulomb friction (sticking
// at rest while |u| <= Fc), simulated sine by sine; the first harmonic of v per unit input.
std::complex<double> TachometerHarmonic(double J, double b, double Fc, double amplitude,
                                        double w) {
  const double pi = std::acos(-1.0), period = 2.0 * pi / w;
  const int steps = 4000, settle = 8, measured = 4;
  const double h = period / steps;
  double v = 0.0;
  std::complex<double> sum = 0.0;
  for (int i = 0; i < (settle + measured) * steps; ++i) {
    const double t = i * h, u = amplitude * std::sin(w * (t + 0.5 * h));
    if (v == 0.0 && std::abs(u) <= Fc) {
      // stuck
    } else {
      const double direction = v != 0.0 ? (v > 0.0 ? 1.0 : -1.0) : (u > 0.0 ? 1.0 : -1.0);
      const double next = v + h * (u - b * v - Fc * direction) / J;
      v = (next > 0.0) != (direction > 0.0) && v != 0.0 ? 0.0 : next;  // stops, then may stick
    }
    if (i >= settle * steps) sum += v * std::exp(std::complex<double>(0.0, -w * (t + h)));
  }
  return std::complex<double>(0.0, 2.0) * sum / static_cast<double>(measured * steps) / amplitude;
}

TEST(Diagnose, FrictionOnAVelocityOutputIsFoundWhereTheNominalSaysTheOutputIsAVelocity) {
  // 1 / (J s + b) from torque to speed, Coulomb friction 0.1 N m, three amplitudes and three
  // repeats with 0.3 % noise; `outputs_measure: velocity` makes friction act on y itself.
  const double J = 0.01, b = 0.02, Fc = 0.1;
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{1.0}),
                                 Polynomial(std::vector<double>{J, b}));
  NominalModel nominal = MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.02);
  nominal.velocity_outputs = {true};
  FrequencyResponseData data;
  data.inputs = {"u"};
  data.outputs = {"y"};
  data.frequencies_rad_s = MakeFrequencyGrid(0.5, 100.0, 24, GridSpacing::kLog);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.003);
  for (double amplitude : {0.5, 1.0, 2.0}) {
    std::vector<std::complex<double>> clean;
    for (double w : data.frequencies_rad_s) clean.push_back(TachometerHarmonic(J, b, Fc, amplitude, w));
    for (int repeat = 0; repeat < 3; ++repeat) {
      FrdExperiment e;
      e.id = "a" + std::to_string(amplitude) + "-" + std::to_string(repeat);
      e.amplitude = amplitude;
      for (const auto& c : clean) {
        e.response.push_back(Eigen::MatrixXcd::Constant(
            1, 1, c * std::complex<double>(1.0 + noise(rng), noise(rng))));
      }
      data.experiments.push_back(std::move(e));
    }
  }
  const DiagnosisResult result = Diagnose(nominal, data, DiagnosisOptions{}, RunControl{});
  ASSERT_TRUE(result.is_success()) << result.status.ToString();
  ASSERT_EQ(result.verdict.effects.size(), 1u) << result.verdict.reason;
  EXPECT_EQ(result.verdict.effects[0].effect, "coulomb_friction") << result.verdict.reason;
  EXPECT_EQ(result.verdict.status, VerdictStatus::kExplained) << result.verdict.reason;
  const FittedParameter& level = result.verdict.effects[0].parameters.front();
  EXPECT_EQ(level.name, "friction_level");
  EXPECT_NEAR(level.value, Fc, 0.15 * Fc);
}

TEST(DiagnoseRequest, OutputsMeasureNamesEachOutputsQuantity) {
  json request = ValidRequest();
  request["nominal"]["outputs_measure"] = {"speed"};
  EXPECT_EQ(ParseStatus(request).field_path(), "$.nominal.outputs_measure[0]");
  request["nominal"]["outputs_measure"] = {"velocity", "position"};
  EXPECT_EQ(ParseStatus(request).field_path(), "$.nominal.outputs_measure");
  request["nominal"]["outputs_measure"] = {"velocity"};
  EXPECT_TRUE(ParseStatus(request).ok()) << ParseStatus(request).ToString();
}

TEST(DescribingFunctions, BacklashMatchesTheTimeDomainSineDwell) {
  const TransferMatrix tm = DampedInertia(10.0, 0.1);
  auto ss = rig::Realize(tm);
  ASSERT_TRUE(ss.ok());
  rig::RigOptions options;
  options.steps_per_period = 800;
  for (double b : {0.1, 0.3, 0.6}) {
    rig::DwellNonlinearity nl;
    nl.half_width = b;
    const std::complex<double> dwell = rig::SineDwell(*ss, 0, 3.0, 1.0, nl, options)(0);
    const std::complex<double> df =
        tm.at(0, 0).AtFrequency(3.0) * BacklashDescribingFunction(1.0, b);
    EXPECT_LT(std::abs(dwell - df) / std::abs(df), 0.01) << "b " << b;
  }
  EXPECT_EQ(BacklashDescribingFunction(1.0, 1.0), std::complex<double>(0.0, 0.0));
  EXPECT_EQ(BacklashDescribingFunction(1.0, 0.0), std::complex<double>(1.0, 0.0));
}

TEST(Diagnose, FitsAKnownDelayAndReportsItsUncertainty) {
  const double delay = 0.004;
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{20.0}),
                                 Polynomial(std::vector<double>{0.05, 1.0, 0.0}));
  const NominalModel nominal = MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.0);
  rig::RigPlant plant{{"u"}, {"y"}, [tm](double w) { return tm.AtFrequency(w); }, std::nullopt};
  rig::RigOptions options;
  options.frequencies_rad_s = MakeFrequencyGrid(1.0, 300.0, 30, GridSpacing::kLog);
  options.outlier_probability = 0.0;
  options.noise_relative = 0.002;
  rig::HiddenEffect effect{"delay", {{"delay_s", delay}}};
  auto data = rig::RunExperiments(plant, effect, options);
  ASSERT_TRUE(data.ok());
  DiagnosisOptions diag;
  diag.effects = {Effect::kDelay, Effect::kActuatorLag, Effect::kGainError};
  const DiagnosisResult result = Diagnose(nominal, *data, diag, RunControl{});
  ASSERT_TRUE(result.is_success()) << result.status.ToString();
  EXPECT_EQ(result.verdict.effect, "delay");
  const EffectFit& best = result.ranking.front();
  ASSERT_EQ(best.parameters.size(), 1u);
  EXPECT_NEAR(best.parameters[0].value, delay, 1e-4);
  EXPECT_GT(best.parameters[0].std_error, 0.0);
  EXPECT_LT(best.parameters[0].std_error, 1e-4);
  EXPECT_GT(best.shrink_pct, 90.0);
}

// The plant is off within its stated 6 % set (gain and lag each drawn within +-3 %, a fixed
// seed per case) on top of an amplifier gain 1.3: the fit cannot tell the in-set part from the
// gain error, and the 95 % interval must say so. Weighting the set as noise drawn afresh at
// every frequency (as the fit does) gave intervals that covered the truth in 11 of 40 cases.
TEST(Diagnose, TheGainIntervalCoversTheTruthWhenTheNominalIsOffWithinItsStatedSet) {
  const double gain = 20.0, lag = 0.05, relative_set = 0.06, amplifier = 1.3;
  TransferMatrix nominal_tm(1, 1);
  nominal_tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{gain}),
                                         Polynomial(std::vector<double>{lag, 1.0, 0.0}));
  const NominalModel nominal = MakeTransferFunctionNominal(nominal_tm, {"y"}, {"u"}, relative_set);
  DiagnosisOptions diag;
  diag.effects = {Effect::kGainError, Effect::kDelay, Effect::kActuatorLag};
  int covered = 0, cases = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    std::mt19937_64 random(seed);
    std::uniform_real_distribution<double> within(-0.03, 0.03);
    const double truth_gain = amplifier * gain * (1.0 + within(random));
    const double truth_lag = lag * (1.0 + within(random));
    rig::RigPlant plant{{"u"},
                        {"y"},
                        [=](double w) {
                          const std::complex<double> s(0.0, w);
                          return Eigen::MatrixXcd::Constant(
                              1, 1, truth_gain / (s * (truth_lag * s + 1.0)));
                        },
                        std::nullopt};
    rig::RigOptions options;
    options.frequencies_rad_s = MakeFrequencyGrid(1.0, 300.0, 40, GridSpacing::kLog);
    options.noise_relative = 0.005;
    options.seed = seed;
    auto data = rig::RunExperiments(plant, rig::HiddenEffect{}, options);
    ASSERT_TRUE(data.ok());
    const DiagnosisResult result = Diagnose(nominal, *data, diag, RunControl{});
    ASSERT_TRUE(result.is_success()) << result.status.ToString();
    ASSERT_EQ(result.verdict.effect, "gain_error") << "seed " << seed;
    const FittedParameter& factor = result.verdict.effects.front().parameters.front();
    ++cases;
    if (std::abs(factor.value - amplifier) <= 1.96 * factor.std_error) ++covered;
    // No wider than the stated set itself allows.
    EXPECT_LT(factor.std_error, amplifier * relative_set) << "seed " << seed;
  }
  EXPECT_GE(covered, 34) << covered << " of " << cases << " intervals cover the truth";
}

// A mode of damping 0.9 with only `resonance` in the library: a lightly damped mode's fit sits
// at the damping range's end (0.5), so it is not named, the search says why, and nothing the
// library holds explains the data.
TEST(Diagnose, AnEffectFittedAtTheEndOfAParameterRangeIsNotNamed) {
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{20.0}),
                                 Polynomial(std::vector<double>{0.05, 1.0, 0.0}));
  const double wn = 40.0, zeta = 0.9;
  rig::RigPlant plant{{"u"},
                      {"y"},
                      [=](double w) {
                        const std::complex<double> s(0.0, w);
                        const std::complex<double> mode =
                            wn * wn / (s * s + 2.0 * zeta * wn * s + wn * wn);
                        return Eigen::MatrixXcd(tm.AtFrequency(w) * mode);
                      },
                      std::nullopt};
  rig::RigOptions options;
  options.frequencies_rad_s = MakeFrequencyGrid(1.0, 300.0, 40, GridSpacing::kLog);
  options.noise_relative = 0.003;
  auto data = rig::RunExperiments(plant, rig::HiddenEffect{}, options);
  ASSERT_TRUE(data.ok());
  DiagnosisOptions diag;
  diag.effects = {Effect::kResonance};
  const DiagnosisResult result =
      Diagnose(MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.0), *data, diag, RunControl{});
  ASSERT_TRUE(result.is_success()) << result.status.ToString();
  EXPECT_NE(result.verdict.status, VerdictStatus::kExplained) << result.verdict.reason;
  for (const VerdictEffect& e : result.verdict.effects) EXPECT_NE(e.variant, "mode");
  bool said = false;
  for (const std::string& note : result.verdict.search_notes)
    said = said || note.find("end of a parameter's range") != std::string::npos;
  EXPECT_TRUE(said);
  // With the second-order actuator in the library, the same data are that.
  diag.effects = {Effect::kResonance, Effect::kActuatorLag};
  const DiagnosisResult lag =
      Diagnose(MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.0), *data, diag, RunControl{});
  ASSERT_TRUE(lag.is_success()) << lag.status.ToString();
  ASSERT_EQ(lag.verdict.effects.size(), 1u) << lag.verdict.reason;
  EXPECT_EQ(lag.verdict.effects[0].effect, "actuator_lag");
  EXPECT_EQ(lag.verdict.effects[0].variant, "second_order");
}

// A gain 4 % off with 0.5 % noise: outside a 1 % model set it is a gain error, inside a 6 %
// model set it is no unmodelled effect at all.
TEST(Diagnose, AGapInsideTheModelSetIsNoEffect) {
  TransferMatrix tm(1, 1);
  tm.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{20.0}),
                                 Polynomial(std::vector<double>{0.05, 1.0, 0.0}));
  rig::RigPlant plant{{"u"}, {"y"}, [tm](double w) { return tm.AtFrequency(w); }, std::nullopt};
  rig::RigOptions options;
  options.frequencies_rad_s = MakeFrequencyGrid(1.0, 300.0, 24, GridSpacing::kLog);
  options.noise_relative = 0.005;
  auto data =
      rig::RunExperiments(plant, rig::HiddenEffect{"gain_error", {{"gain", 1.04}}}, options);
  ASSERT_TRUE(data.ok());
  const DiagnosisResult tight =
      Diagnose(MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.01), *data, {}, RunControl{});
  const DiagnosisResult loose =
      Diagnose(MakeTransferFunctionNominal(tm, {"y"}, {"u"}, 0.06), *data, {}, RunControl{});
  ASSERT_TRUE(tight.is_success() && loose.is_success());
  EXPECT_EQ(tight.verdict.effect, "gain_error");
  EXPECT_EQ(loose.verdict.effect, "none");
  EXPECT_TRUE(loose.gap.channels[0].bands.empty());
}

TEST(Diagnose, AGapNoCandidateRemovesIsUnexplained) {
  // A delay, but only a static gain error is offered as the explanation.
  auto generated = blind::GenerateCase(blind::Plant::kTransferFunction, "delay", 11, "unexplained");
  ASSERT_TRUE(generated.ok());
  json request = generated->request;
  request["options"] = {{"effects", {"gain_error"}}};
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ((*result)["verdict"]["effect"], "unexplained") << (*result)["verdict"].dump();
  EXPECT_LT((*result)["verdict"]["shrink_pct"].get<double>(), 50.0);
  EXPECT_FALSE((*result)["gap"]["channels"][0]["bands"].empty());
}

TEST(Diagnose, ACancelledRunStopsWithCancelled) {
  auto generated = blind::GenerateCase(blind::Plant::kTransferFunction, "delay", 5, "cancel");
  ASSERT_TRUE(generated.ok());
  std::atomic<bool> cancel{true};
  RunControl control;
  control.cancel_flag = &cancel;
  auto result = RunDiagnoseRequest(generated->request, control);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kCancelled);
}

struct EffectCase {
  blind::Plant plant;
  std::string effect;
};

class GeneratedEffect : public ::testing::TestWithParam<EffectCase> {};

TEST_P(GeneratedEffect, IsDiagnosedAsSuch) {
  const EffectCase c = GetParam();
  // Seeds apart from the blind suite's.
  auto generated = blind::GenerateCase(c.plant, c.effect, 424242, "unit");
  ASSERT_TRUE(generated.ok()) << generated.status().ToString();
  auto result = RunDiagnoseRequest(generated->request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& verdict = (*result)["verdict"];
  if (c.effect == "none") {
    EXPECT_EQ(verdict["status"], "none") << verdict.dump();
    return;
  }
  EXPECT_EQ(verdict["status"], "explained") << verdict.dump();
  ASSERT_EQ(verdict["effects"].size(), 1u) << verdict.dump();
  EXPECT_EQ(verdict["effects"][0]["effect"], c.effect) << verdict.dump();
  EXPECT_GT(verdict["shrink_pct"].get<double>(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(
    PerEffect, GeneratedEffect,
    ::testing::Values(EffectCase{blind::Plant::kTransferFunction, "none"},
                      EffectCase{blind::Plant::kTransferFunction, "delay"},
                      EffectCase{blind::Plant::kTransferFunction, "actuator_lag"},
                      EffectCase{blind::Plant::kTransferFunction, "resonance"},
                      EffectCase{blind::Plant::kTransferFunction, "gain_error"},
                      EffectCase{blind::Plant::kTransferFunction, "coulomb_friction"},
                      EffectCase{blind::Plant::kTransferFunction, "backlash"},
                      EffectCase{blind::Plant::kStewart, "none"},
                      EffectCase{blind::Plant::kStewart, "cross_coupling"},
                      EffectCase{blind::Plant::kArm, "none"},
                      EffectCase{blind::Plant::kArm, "truncated_mode"},
                      EffectCase{blind::Plant::kArm, "payload_mismatch"}),
    [](const ::testing::TestParamInfo<EffectCase>& info) {
      return blind::PlantName(info.param.plant) + "_" + info.param.effect;
    });

TEST(QuanserFlexLink, TheLinkModeIsFoundFirstAndNoGapIsClaimedInTheNoise) {
  const std::string root = RDESIGN_SOURCE_DIR;
  auto request = io::ReadJsonFile(root + "/examples/diagnose_quanser_flexlink.request.json");
  ASSERT_TRUE(request.ok());
  // The example's path is relative to the repository root; here it is made absolute.
  (*request)["measured"]["file"] = root + "/examples/data/quanser_flexlink_frd_2025-04-11.csv";
  auto result = RunDiagnoseRequest(*request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& verdict = (*result)["verdict"];
  ASSERT_FALSE(verdict["effects"].empty()) << verdict.dump();
  const json& mode = verdict["effects"][0];
  EXPECT_EQ(mode["effect"], "resonance") << verdict.dump();
  EXPECT_EQ(mode["variant"], "mode_with_antiresonance");
  // The link's first mode: the measured notch near 24-26 rad/s, the peak near 30-45 rad/s.
  for (const auto& p : mode["parameters"]) {
    if (p["name"] == "antiresonance_frequency") {
      EXPECT_GT(p["value"].get<double>(), 20.0);
      EXPECT_LT(p["value"].get<double>(), 30.0);
    }
    if (p["name"] == "natural_frequency") {
      EXPECT_GT(p["value"].get<double>(), 30.0);
      EXPECT_LT(p["value"].get<double>(), 60.0);
    }
    EXPECT_GT(p["std_error"].get<double>(), 0.0);
  }
  EXPECT_GT(verdict["shrink_pct"].get<double>(), 0.0);
  // The mode's band is in the gap; above ~550 rad/s the data are at their noise floor and no
  // band is claimed there.
  bool covers_peak = false;
  for (const auto& band : (*result)["gap"]["channels"][0]["bands"]) {
    EXPECT_GE(band["points"].get<int>(), 2);
    EXPECT_LT(band["omega_lo_rad_s"].get<double>(), 550.0);
    covers_peak = covers_peak || (band["omega_lo_rad_s"].get<double>() <= 32.0 &&
                                  band["omega_hi_rad_s"].get<double>() >= 45.0);
  }
  EXPECT_TRUE(covers_peak);
  EXPECT_FALSE((*result)["gap"]["channels"][0]["noise_floor_bands"].empty());
}

// Who may make the engine read which data file (docs/security.md): the caller's DataFileAccess.
class DataFileAccessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::temp_directory_path() /
            ("rdesign-diagnosis-data-" + std::to_string(getpid()));
    std::filesystem::remove_all(root_);
    std::filesystem::create_directories(root_ / "data");
    std::filesystem::create_directories(root_ / "outside");
    const std::string frd = ValidRequest()["measured"].dump();
    std::ofstream(root_ / "data" / "sweep.frd.json") << frd;
    std::ofstream(root_ / "outside" / "secret.frd.json") << frd;
    std::filesystem::create_symlink(root_ / "outside" / "secret.frd.json",
                                    root_ / "data" / "link.frd.json");
    std::ofstream(root_ / "data" / "sweep.csv") << kCsv;
  }
  void TearDown() override { std::filesystem::remove_all(root_); }
  static json WithFile(const std::string& file) {
    json request = ValidRequest();
    request["measured"] = {{"file", file}};
    return request;
  }
  static StatusOr<json> Run(const json& request, const DataFileAccess& access) {
    RunControl control;
    control.data_files = access;
    return RunDiagnoseRequest(request, control);
  }
  std::string Data() const { return (root_ / "data").string(); }
  static constexpr const char* kCsv =
      "1,2,4,8,16,32\n20,5,1.2,0.3,0.07,0.015\n-1.6,-1.7,-1.8,-1.9,-2.2,-2.5\n";
  std::filesystem::path root_;
};

TEST_F(DataFileAccessTest, ARefusingCallerAnswersInvalidArgumentAtTheFileField) {
  const Status s = ReadDiagnoseRequest(WithFile("/etc/passwd"), DataFileAccess::Refuse()).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.field_path(), "$.measured.file");
  EXPECT_NE(s.message().find("--data-dir"), std::string::npos) << s.message();
  json request = ValidRequest();
  request["measured"] = json::array({request["measured"], {{"file", "/etc/passwd"}}});
  const Status in_array = ReadDiagnoseRequest(request, DataFileAccess::Refuse()).status();
  EXPECT_EQ(in_array.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(in_array.field_path(), "$.measured[1].file");
}

TEST_F(DataFileAccessTest, AFileInsideTheDataDirectoryGivesTheInlineResult) {
  auto inline_result = RunDiagnoseRequest(ValidRequest(), RunControl{});
  ASSERT_TRUE(inline_result.ok()) << inline_result.status().ToString();
  for (const std::string& name : {std::string("sweep.frd.json"), Data() + "/sweep.frd.json",
                                  std::string("./sub/../sweep.frd.json")}) {
    SCOPED_TRACE(name);
    std::filesystem::create_directories(root_ / "data" / "sub");
    auto result = Run(WithFile(name), DataFileAccess::InsideDirectory(Data()));
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    EXPECT_EQ((*result)["measured_source"], name);
    json a = *result, b = *inline_result;
    a.erase("measured_source");
    b.erase("measured_source");
    EXPECT_EQ(a.dump(), b.dump());
  }
}

TEST_F(DataFileAccessTest, EscapesFromTheDataDirectoryAreRefusedLikeMissingFiles) {
  const std::string suffix =
      "\" is not a readable regular file inside the service's data directory (relative paths "
      "are resolved against it)";
  const std::string escapes[] = {"../outside/secret.frd.json",
                                 "link.frd.json",
                                 (root_ / "outside" / "secret.frd.json").string(),
                                 "/etc/passwd",
                                 "missing.frd.json",
                                 ".."};
  for (const std::string& name : escapes) {
    SCOPED_TRACE(name);
    const Status s =
        ReadDiagnoseRequest(WithFile(name), DataFileAccess::InsideDirectory(Data())).status();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(s.field_path(), "$.measured.file");
    // The same words whether the file exists outside or nowhere: no probing of the host.
    EXPECT_EQ(s.message(), "\"" + name + suffix);
  }
  // The same files are read by a caller that allows any path (the CLI).
  EXPECT_TRUE(ReadDiagnoseRequest(WithFile(Data() + "/link.frd.json")).ok());
}

TEST_F(DataFileAccessTest, EmbeddedDataGiveTheFileResultWithoutReadingAFile) {
  json csv_request = ValidRequest();
  csv_request["measured"] = {{"format", "csv"}, {"file", Data() + "/sweep.csv"}};
  for (const json& request : {WithFile(Data() + "/sweep.frd.json"), csv_request}) {
    auto from_file = Run(request, DataFileAccess::AnyPath());
    ASSERT_TRUE(from_file.ok()) << from_file.status().ToString();
    auto embedded = EmbedDataFiles(request);
    ASSERT_TRUE(embedded.ok()) << embedded.status().ToString();
    ASSERT_TRUE((*embedded)["measured"].contains("content"));
    auto from_content = Run(*embedded, DataFileAccess::Refuse());
    ASSERT_TRUE(from_content.ok()) << from_content.status().ToString();
    EXPECT_EQ(from_content->dump(), from_file->dump());
  }
  // Content without the file's name is an error at `content`.
  json nameless = ValidRequest();
  nameless["measured"] = {{"format", "csv"}, {"content", kCsv}};
  EXPECT_EQ(ParseStatus(nameless).field_path(), "$.measured.content");
}

TEST_F(DataFileAccessTest, EmbeddingFailsAsTheLocalRunFails) {
  json request = ValidRequest();
  request["measured"] = json::array({{{"format", "csv"}, {"file", Data() + "/sweep.csv"}},
                                     {{"format", "csv"}, {"file", Data() + "/missing.csv"}}});
  const Status local = ReadDiagnoseRequest(request).status();
  const Status embed = EmbedDataFiles(request).status();
  EXPECT_EQ(local.field_path(), "$.measured[1].file");
  EXPECT_EQ(embed.ToString(), local.ToString());
}

TEST_F(DataFileAccessTest, TheServicePolicyWinsOverWhatTheCallerPasses) {
  const json request = WithFile(Data() + "/sweep.frd.json");
  const io::DesignKind open = DiagnoseDesignKind();
  ASSERT_TRUE(open.validate(request).ok());
  const io::DesignKind refusing = io::WithDataFileAccess(open, DataFileAccess::Refuse());
  EXPECT_EQ(refusing.validate(request).field_path(), "$.measured.file");
  EXPECT_EQ(io::ValidateDesign(refusing, request, DataFileAccess::AnyPath()).field_path(),
            "$.measured.file");
  RunControl any_path;
  auto run = refusing.run(request, any_path);
  ASSERT_FALSE(run.ok());
  EXPECT_EQ(run.status().field_path(), "$.measured.file");
  const io::DesignKind inside =
      io::WithDataFileAccess(open, DataFileAccess::InsideDirectory(Data()));
  EXPECT_TRUE(inside.validate(WithFile("sweep.frd.json")).ok());
  EXPECT_EQ(inside.validate(WithFile("link.frd.json")).field_path(), "$.measured.file");
}

}  // namespace
}  // namespace rdesign::diagnosis
