// `diagnose` fed with logged runs (timeseries/1): the request layer estimates the frequency
// response (solvers/identification) and the engine diagnoses it. The rig is simulated here, by
// RK4 integration of the plant with its input delayed, not by the diagnoser's models.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include "diagnosis/diagnose_test_helpers.h"
#include "identification/test_systems.h"
#include "rdesign/diagnosis/diagnosis_json.h"

namespace rdesign::diagnosis {
namespace {

using identification::testing::ContinuousSystem;
using identification::testing::Multisine;
using identification::testing::OddLines;
using identification::testing::WhiteNoise;
using nlohmann::json;
using test_helpers::ExpectInvalid;
using test_helpers::ExpectParameter;
using test_helpers::TailFit;

constexpr double kT = 0.002;   // s
constexpr int kPeriod = 2000;  // samples: lines 1.57 rad/s apart
constexpr double kDelay = 0.008;

// The nominal 28.98 / (s^2 + 17.93 s + 48.3) as a state-space model.
ContinuousSystem NominalPlant() {
  ContinuousSystem plant;
  plant.A = (Eigen::Matrix2d() << 0.0, 1.0, -48.3, -17.93).finished();
  plant.B = Eigen::Vector2d(0.0, 28.98);
  plant.C = Eigen::RowVector2d(1.0, 0.0);
  return plant;
}

json Nominal() {
  return {{"type", "transfer_function"},
          {"num", {28.98}},
          {"den", {1.0, 17.93, 48.3}},
          {"inputs", {"u"}},
          {"outputs", {"y"}}};
}

struct Log {
  Eigen::VectorXd u, y;
};

// Five periods of an odd multisine up to 250 rad/s through the nominal with a delay, with
// output noise 0.1 % of the output's rms.
Log RigLog(double amplitude, uint64_t seed) {
  Multisine ms = Multisine::Random(OddLines(1, 159), kPeriod * kT, seed);
  ms.amplitude = amplitude;
  const auto delayed = [&](double t) { return t < kDelay ? 0.0 : ms(t - kDelay); };
  Log log;
  log.u = ms.Sample(kT, 5 * kPeriod);
  log.y = NominalPlant().Simulate(delayed, kT, 5 * kPeriod, 4);
  const double rms = std::sqrt(log.y.squaredNorm() / log.y.size());
  log.y += WhiteNoise(log.y.size(), 1e-3 * rms, seed + 100);
  return log;
}

// `first` then `second` (SISO state-space models in series).
ContinuousSystem Series(const ContinuousSystem& first, const ContinuousSystem& second) {
  const Eigen::Index n1 = first.A.rows(), n2 = second.A.rows();
  ContinuousSystem out;
  out.A = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2);
  out.A.topLeftCorner(n1, n1) = first.A;
  out.A.bottomRightCorner(n2, n2) = second.A;
  out.A.bottomLeftCorner(n2, n1) = second.B * first.C;
  out.B = Eigen::VectorXd::Zero(n1 + n2);
  out.B.head(n1) = first.B;
  out.C = Eigen::RowVectorXd::Zero(n1 + n2);
  out.C.tail(n2) = second.C;
  return out;
}

// Five periods of the same multisine through `rig`, output noise 0.1 % of its rms.
Log RigLogOf(const ContinuousSystem& rig, uint64_t seed) {
  const Multisine ms = Multisine::Random(OddLines(1, 159), kPeriod * kT, seed);
  Log log;
  log.u = ms.Sample(kT, 5 * kPeriod);
  log.y = rig.Simulate(ms, kT, 5 * kPeriod, 4);
  const double rms = std::sqrt(log.y.squaredNorm() / log.y.size());
  log.y += WhiteNoise(log.y.size(), 1e-3 * rms, seed + 100);
  return log;
}

json InlineSeries(const Log& log, double amplitude) {
  json u = json::array(), y = json::array();
  for (Eigen::Index n = 0; n < log.u.size(); ++n) {
    u.push_back({log.u[n]});
    y.push_back({log.y[n]});
  }
  return {{"format", "timeseries/1"},
          {"sample_time_s", kT},
          {"inputs", {"u"}},
          {"outputs", {"y"}},
          {"start_s", 2 * kPeriod * kT},
          {"experiments", {{{"id", "run"}, {"amplitude", amplitude}, {"u", u}, {"y", y}}}}};
}

std::string Csv(const Log& log) {
  std::ostringstream s;
  s.precision(17);
  s << "t,u,y\n";
  for (Eigen::Index n = 0; n < log.u.size(); ++n) s << n * kT << "," << log.u[n] << "," << log.y[n] << "\n";
  return s.str();
}

json CsvSource(const Log& log, double amplitude) {
  return {{"format", "timeseries/1"}, {"text", Csv(log)},    {"inputs", {"u"}},
          {"outputs", {"y"}},         {"id", "a" + std::to_string(amplitude)},
          {"amplitude", amplitude},   {"start_s", 2 * kPeriod * kT}};
}

// A frequency response of two points: a source that is not a log.
json TinyFrd() {
  return {{"format", "frd/1"},
          {"inputs", {"u"}},
          {"outputs", {"y"}},
          {"frequencies_rad_s", {1.0, 2.0}},
          {"experiments", {{{"id", "a"}, {"re", {{{1.0}}, {{1.0}}}}, {"im", {{{0.0}}, {{0.0}}}}}}}};
}

TEST(DiagnoseTimeSeries, AnInlineLogIsEstimatedWithItsStandardDeviations) {
  const json request = {{"nominal", Nominal()}, {"measured", InlineSeries(RigLog(1.0, 1), 1.0)}};
  auto read = ReadDiagnoseRequest(request);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_TRUE(read->estimate.has_value());
  EXPECT_EQ(read->estimate->experiments[0].periods, 3);
  EXPECT_EQ(read->measured.num_frequencies(), 80);
  ASSERT_EQ(read->measured.experiments.size(), 1u);
  EXPECT_EQ(read->measured.experiments[0].standard_deviation.size(), 80u);
  EXPECT_EQ(read->measured.experiments[0].amplitude, 1.0);
  // The estimate is the delayed nominal, within a few of its standard deviations.
  const ContinuousSystem plant = NominalPlant();
  for (int f = 0; f < 80; f += 7) {
    const double w = read->measured.frequencies_rad_s[f];
    const std::complex<double> truth = plant.Response(w) * std::polar(1.0, -w * kDelay);
    const std::complex<double> got = read->measured.experiments[0].response[f](0, 0);
    const double sd = read->measured.experiments[0].standard_deviation[f](0, 0);
    EXPECT_LT(std::abs(got - truth), 5.0 * sd + 1e-6 * std::abs(truth)) << w << " rad/s";
  }
}

TEST(DiagnoseTimeSeries, TheDelayOfTheRigIsFoundFromItsLog) {
  const json request = {{"nominal", Nominal()}, {"measured", InlineSeries(RigLog(1.0, 1), 1.0)}};
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& verdict = result->at("verdict");
  std::cout << "verdict: " << verdict.at("status") << ", effects " << verdict.at("effects").dump()
            << "\n";
  EXPECT_EQ(verdict.at("status"), "explained") << verdict.dump(1);
  EXPECT_EQ(verdict.at("effect"), "delay") << verdict.dump(1);
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  ExpectParameter(verdict.at("effects")[0], "delay", kDelay);
  // The result says how the response was obtained.
  const json& estimate = result->at("measured_estimate");
  EXPECT_EQ(estimate.at("experiments")[0].at("method"), "periodic");
  EXPECT_EQ(estimate.at("experiments")[0].at("period_samples"), kPeriod);
}

json Verdict(const Log& log) {
  auto result = RunDiagnoseRequest({{"nominal", Nominal()}, {"measured", InlineSeries(log, 1.0)}},
                                   RunControl{});
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  if (!result.ok()) return json::object();
  std::cout << "verdict: " << result->at("verdict").at("status") << ", effects "
            << result->at("verdict").at("effects").dump() << "; reason: "
            << result->at("verdict").at("reason") << "\n";
  return result->at("verdict");
}

TEST(DiagnoseTimeSeries, TheNominalRigsLogShowsNoEffect) {
  const json verdict = Verdict(RigLogOf(NominalPlant(), 2));
  EXPECT_EQ(verdict.at("status"), "none") << verdict.dump(1);
  EXPECT_TRUE(verdict.at("effects").empty()) << verdict.dump(1);
}

TEST(DiagnoseTimeSeries, AnActuatorLagOfTheRigIsFoundFromItsLog) {
  ContinuousSystem lag;  // 1 / (tau s + 1), tau = 12.5 ms, before the plant
  lag.A = Eigen::MatrixXd::Constant(1, 1, -80.0);
  lag.B = Eigen::VectorXd::Constant(1, 80.0);
  lag.C = Eigen::RowVectorXd::Constant(1, 1.0);
  const json verdict = Verdict(RigLogOf(Series(lag, NominalPlant()), 3));
  EXPECT_EQ(verdict.at("status"), "explained") << verdict.dump(1);
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  EXPECT_EQ(verdict.at("effects")[0].at("effect"), "actuator_lag");
  EXPECT_EQ(verdict.at("effects")[0].at("variant"), "first_order");
  ExpectParameter(verdict.at("effects")[0], "time_constant", 0.0125);
}

TEST(DiagnoseTimeSeries, AResonanceOfTheRigIsFoundFromItsLog) {
  ContinuousSystem mode;  // w^2 / (s^2 + 2 zeta w s + w^2), w = 60 rad/s, zeta = 0.05, after it
  mode.A = (Eigen::Matrix2d() << 0.0, 1.0, -3600.0, -6.0).finished();
  mode.B = Eigen::Vector2d(0.0, 3600.0);
  mode.C = Eigen::RowVector2d(1.0, 0.0);
  const json verdict = Verdict(RigLogOf(Series(NominalPlant(), mode), 4));
  EXPECT_EQ(verdict.at("status"), "explained") << verdict.dump(1);
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  EXPECT_EQ(verdict.at("effects")[0].at("effect"), "resonance");
  EXPECT_EQ(verdict.at("effects")[0].at("where"), "output y");
  ExpectParameter(verdict.at("effects")[0], "natural_frequency", 60.0);
  ExpectParameter(verdict.at("effects")[0], "damping_ratio", 0.05);
}

TEST(DiagnoseTimeSeries, CsvLogsAtTwoAmplitudesStayTwoGroupsOnOneGrid) {
  const json request = {{"nominal", Nominal()},
                        {"measured", {CsvSource(RigLog(1.0, 1), 1.0), CsvSource(RigLog(2.0, 1), 2.0)}}};
  auto read = ReadDiagnoseRequest(request);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->measured.experiments.size(), 2u);
  EXPECT_EQ(read->measured.experiments[0].amplitude, 1.0);
  EXPECT_EQ(read->measured.experiments[1].amplitude, 2.0);
  EXPECT_EQ(read->measured.num_frequencies(), 80);
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

TEST(DiagnoseTimeSeries, JsonAndCsvFilesGiveTheInlineDataAndEmbedForTheService) {
  const Log log = RigLog(1.0, 1);
  const std::string dir = std::string(RDESIGN_BINARY_DIR) + "/tests";
  const std::string json_file = dir + "/diagnose_timeseries_log.json";
  const std::string csv_file = dir + "/diagnose_timeseries_log.csv";
  WriteFile(json_file, InlineSeries(log, 1.0).dump());
  WriteFile(csv_file, Csv(log));
  auto inline_read = ReadDiagnoseRequest({{"nominal", Nominal()}, {"measured", InlineSeries(log, 1.0)}});
  ASSERT_TRUE(inline_read.ok()) << inline_read.status().ToString();
  json csv_source = CsvSource(log, 1.0);
  csv_source.erase("text");
  csv_source["file"] = csv_file;
  for (const json& measured : {json{{"file", json_file}}, csv_source}) {
    const json request = {{"nominal", Nominal()}, {"measured", measured}};
    auto read = ReadDiagnoseRequest(request);
    ASSERT_TRUE(read.ok()) << read.status().ToString();
    ASSERT_EQ(read->measured.num_frequencies(), inline_read->measured.num_frequencies());
    // The CSV's printed samples round at 17 digits: the same estimate to rounding.
    for (int f = 0; f < read->measured.num_frequencies(); ++f) {
      EXPECT_NEAR(std::abs(read->measured.experiments[0].response[f](0, 0) -
                           inline_read->measured.experiments[0].response[f](0, 0)),
                  0.0, 1e-12);
    }
    // A service is sent the bytes and reads no file.
    auto embedded = EmbedDataFiles(request);
    ASSERT_TRUE(embedded.ok()) << embedded.status().ToString();
    auto remote = ReadDiagnoseRequest(*embedded, DataFileAccess::Refuse());
    ASSERT_TRUE(remote.ok()) << remote.status().ToString();
    EXPECT_EQ(remote->measured.num_frequencies(), read->measured.num_frequencies());
  }
  // A log inside a JSON file names the file reference and the path inside it.
  json bad = InlineSeries(log, 1.0);
  bad["experiments"][0]["y"].erase(3);
  WriteFile(json_file, bad.dump());
  ExpectInvalid({{"nominal", Nominal()}, {"measured", {{"file", json_file}}}}, "$.measured.file",
                "at $.experiments[0].y");
}

TEST(DiagnoseTimeSeries, BadLogsAreNamedByTheirJsonPath) {
  const Log log = RigLog(1.0, 1);
  json ragged = InlineSeries(log, 1.0);
  ragged["experiments"][0]["u"][17] = {1.0, 2.0};
  ExpectInvalid({{"nominal", Nominal()}, {"measured", ragged}}, "$.measured.experiments[0].u[17]", "1");

  std::string text = Csv(log);
  const size_t line_5 = [&] {
    size_t at = 0;
    for (int k = 0; k < 4; ++k) at = text.find('\n', at) + 1;
    return at;
  }();
  text.erase(line_5, text.find('\n', line_5) + 1 - line_5);  // drop the sample of line 5
  json gap = CsvSource(log, 1.0);
  gap["text"] = text;
  ExpectInvalid({{"nominal", Nominal()}, {"measured", {CsvSource(log, 1.0), gap}}},
                "$.measured[1].text", "line 5: the sampling is not uniform");

  const json frd = TinyFrd();
  ExpectInvalid({{"nominal", Nominal()}, {"measured", {CsvSource(log, 1.0), frd}}}, "$.measured[1]",
                "mixes a logged run");

  json short_log = InlineSeries(log, 1.0);
  short_log.erase("start_s");
  json options = {{"estimation", {{"periodic", {{"period_samples", 6000}}}}}};
  ExpectInvalid({{"nominal", Nominal()}, {"measured", short_log}, {"options", options}},
                "$.measured.experiments[0].u", "fewer than two periods");

  options = {{"estimation", {{"welch", {{"overlap", 0.99}}}}}};
  ExpectInvalid({{"nominal", Nominal()}, {"measured", InlineSeries(log, 1.0)}, {"options", options}},
                "$.options.estimation.welch.overlap", "[0, 0.9]");
}

TEST(DiagnoseTimeSeries, TheTimeDomainCheckSimulatesBothModelsOnAnotherLog) {
  // Estimate from one multisine, check on another (other phases) that the estimate never saw.
  const Log validation = RigLog(1.0, 7);
  json request = {{"nominal", Nominal()},
                  {"measured", InlineSeries(RigLog(1.0, 1), 1.0)},
                  {"validation", InlineSeries(validation, 1.0)}};
  request["validation"]["experiments"][0]["id"] = "check";
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& effect = result->at("verdict").at("effects")[0];
  ASSERT_EQ(effect.at("effect"), "delay");
  const double fitted = effect.at("parameters")[0].at("value");
  const json& e = result->at("time_domain_check").at("experiments")[0];
  EXPECT_EQ(e.at("id"), "check");
  EXPECT_EQ(e.at("simulation"), "periodic_steady_state");
  EXPECT_EQ(e.at("period_samples"), kPeriod);
  EXPECT_EQ(e.at("samples"), 3 * kPeriod);
  const json& y = e.at("outputs")[0];
  // A second method: the test's RK4 of the nominal and of the nominal with the fitted delay,
  // on the continuous multisine whose samples the log holds.
  Multisine ms = Multisine::Random(OddLines(1, 159), kPeriod * kT, 7);
  const Eigen::VectorXd nominal = NominalPlant().Simulate(ms, kT, 5 * kPeriod, 4);
  const Eigen::VectorXd augmented = NominalPlant().Simulate(
      [&](double t) { return t < fitted ? 0.0 : ms(t - fitted); }, kT, 5 * kPeriod, 4);
  const double before = TailFit(validation.y, nominal, 3 * kPeriod);
  const double after = TailFit(validation.y, augmented, 3 * kPeriod);
  std::cout << "NRMSE nominal " << y.at("nrmse_nominal_pct") << " (RK4 " << before
            << "), augmented " << y.at("nrmse_augmented_pct") << " (RK4 " << after << ")\n";
  EXPECT_NEAR(y.at("nrmse_nominal_pct").get<double>(), before, 0.05);
  EXPECT_NEAR(y.at("nrmse_augmented_pct").get<double>(), after, 0.05);
  EXPECT_GT(after, 99.0);  // the noise is 0.1 % of the output's rms
  EXPECT_LT(before, after - 5.0);
  // 6000 samples plotted every second one (at most 4000 points).
  EXPECT_EQ(y.at("plot").at("measured").size(), 3000u);
  EXPECT_EQ(y.at("plot").at("augmented").size(), 3000u);
  EXPECT_DOUBLE_EQ(y.at("plot").at("t_s")[1].get<double>(), 2 * kT);
}

TEST(DiagnoseTimeSeries, AValidationFileIsEmbeddedForTheService) {
  const std::string csv_file = std::string(RDESIGN_BINARY_DIR) + "/tests/diagnose_validation_log.csv";
  WriteFile(csv_file, Csv(RigLog(1.0, 7)));
  json validation = CsvSource(RigLog(1.0, 7), 1.0);
  validation.erase("text");
  validation["file"] = csv_file;
  const json request = {{"nominal", Nominal()},
                        {"measured", InlineSeries(RigLog(1.0, 1), 1.0)},
                        {"validation", validation}};
  // A service reads no file: refused at the validation source's file, accepted once embedded.
  const auto refused = ReadDiagnoseRequest(request, DataFileAccess::Refuse());
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().field_path(), "$.validation.file") << refused.status().ToString();
  auto embedded = EmbedDataFiles(request);
  ASSERT_TRUE(embedded.ok()) << embedded.status().ToString();
  EXPECT_TRUE(embedded->at("validation").contains("content"));
  auto local = ReadDiagnoseRequest(request);
  auto remote = ReadDiagnoseRequest(*embedded, DataFileAccess::Refuse());
  ASSERT_TRUE(local.ok() && remote.ok()) << remote.status().ToString();
  ASSERT_TRUE(remote->validation.has_value());
  EXPECT_EQ(remote->validation->experiments[0].y, local->validation->experiments[0].y);
  EXPECT_EQ(remote->validation->experiments[0].u.rows(), 3 * kPeriod);
}

TEST(DiagnoseTimeSeries, AValidationSourceMustBeALogOnTheDataChannels) {
  const json measured = InlineSeries(RigLog(1.0, 1), 1.0);
  const json frd = TinyFrd();
  ExpectInvalid({{"nominal", Nominal()}, {"measured", measured}, {"validation", frd}}, "$.validation",
                "logged runs");
  json renamed = measured;
  renamed["outputs"] = {"angle"};
  ExpectInvalid({{"nominal", Nominal()}, {"measured", measured}, {"validation", renamed}},
                "$.validation.outputs", "data's outputs");
  json ragged = measured;
  ragged["experiments"][0]["y"][5] = {1.0, 2.0};
  ExpectInvalid({{"nominal", Nominal()}, {"measured", measured}, {"validation", ragged}},
                "$.validation.experiments[0].y[5]", "");
}

}  // namespace
}  // namespace rdesign::diagnosis
