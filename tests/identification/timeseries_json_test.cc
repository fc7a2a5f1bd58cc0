#include "rdesign/identification/timeseries_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "identification/test_systems.h"

namespace rdesign::identification {
namespace {

using nlohmann::json;
using testing::DifferenceEquation;
using testing::Multisine;
using testing::OddLines;

// A two-input, one-output log of `n` samples: u = (k, -k), y = 0.5 k.
json TwoInputLog(int n) {
  json u = json::array(), y = json::array();
  for (int k = 0; k < n; ++k) {
    u.push_back({k, -k});
    y.push_back({0.5 * k});
  }
  return {{"format", "timeseries/1"},
          {"sample_time_s", 0.01},
          {"inputs", {"u1", "u2"}},
          {"outputs", {"y"}},
          {"experiments", {{{"id", "run1"}, {"amplitude", 2.0}, {"u", u}, {"y", y}}}}};
}

StatusOr<TimeSeries> Read(const json& request) {
  return ReadTimeSeries(io::JsonCursor::Root(request).Member("measured"));
}

void ExpectInvalid(const Status& status, const std::string& path, const std::string& fragment) {
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << status.ToString();
  EXPECT_EQ(status.field_path(), path) << status.ToString();
  EXPECT_NE(status.message().find(fragment), std::string::npos) << status.ToString();
}

TEST(ReadTimeSeries, ReadsTheSamplesChannelsAndUnits) {
  json measured = TwoInputLog(10);
  measured["units"] = {{"u1", "V"}, {"y", "rad"}};
  auto series = Read({{"measured", measured}});
  ASSERT_TRUE(series.ok()) << series.status().ToString();
  EXPECT_EQ(series->source, "$.measured");
  EXPECT_DOUBLE_EQ(series->sample_time_s, 0.01);
  EXPECT_EQ(series->inputs, (std::vector<std::string>{"u1", "u2"}));
  EXPECT_EQ(series->units.at("u1"), "V");
  EXPECT_EQ(series->units.at("y"), "rad");
  ASSERT_EQ(series->experiments.size(), 1u);
  const TimeSeriesExperiment& e = series->experiments[0];
  EXPECT_EQ(e.id, "run1");
  EXPECT_EQ(e.amplitude, 2.0);
  ASSERT_EQ(e.u.rows(), 10);
  EXPECT_EQ(e.u(7, 0), 7.0);
  EXPECT_EQ(e.u(7, 1), -7.0);
  EXPECT_EQ(e.y(9, 0), 4.5);
}

TEST(ReadTimeSeries, StartDropsTheSamplesBeforeIt) {
  json measured = TwoInputLog(10);
  measured["start_s"] = 0.02;  // the series' default
  measured["experiments"].push_back(measured["experiments"][0]);
  measured["experiments"][1]["id"] = "run2";
  measured["experiments"][1]["start_s"] = 0.05;  // its own
  auto series = Read({{"measured", measured}});
  ASSERT_TRUE(series.ok()) << series.status().ToString();
  EXPECT_EQ(series->experiments[0].u.rows(), 8);
  EXPECT_EQ(series->experiments[0].u(0, 0), 2.0);
  EXPECT_NEAR(series->experiments[0].start_s, 0.02, 1e-15);
  EXPECT_EQ(series->experiments[1].y.rows(), 5);
  EXPECT_EQ(series->experiments[1].y(0, 0), 2.5);
}

TEST(ReadTimeSeries, ARaggedRowIsNamed) {
  json measured = TwoInputLog(20);
  measured["experiments"][0]["u"][17] = {1.0};
  ExpectInvalid(Read({{"measured", measured}}).status(), "$.measured.experiments[0].u[17]", "2");
}

TEST(ReadTimeSeries, ANonNumericSampleIsNamed) {
  json measured = TwoInputLog(20);
  measured["experiments"][0]["y"][3][0] = "nan";
  EXPECT_EQ(Read({{"measured", measured}}).status().field_path(), "$.measured.experiments[0].y[3][0]");
}

TEST(ReadTimeSeries, OutputsOfAnotherLengthAreNamed) {
  json measured = TwoInputLog(20);
  measured["experiments"][0]["y"].erase(5);
  ExpectInvalid(Read({{"measured", measured}}).status(), "$.measured.experiments[0].y",
                "19 samples, u has 20");
}

TEST(ReadTimeSeries, AStartBetweenSamplesOrPastTheEndIsAnError) {
  json measured = TwoInputLog(20);
  measured["experiments"][0]["start_s"] = 0.025;
  ExpectInvalid(Read({{"measured", measured}}).status(), "$.measured.experiments[0].start_s",
                "whole number of sample times");
  measured = TwoInputLog(20);
  measured["start_s"] = 0.19;
  ExpectInvalid(Read({{"measured", measured}}).status(), "$.measured.start_s", "fewer than 2");
}

TEST(ReadTimeSeries, BadHeaderFieldsAreNamed) {
  json measured = TwoInputLog(20);
  measured["outputs"] = {"u1"};
  ExpectInvalid(Read({{"measured", measured}}).status(), "$.measured.outputs[0]", "named twice");
  measured = TwoInputLog(20);
  measured["sample_time_s"] = -0.01;
  EXPECT_EQ(Read({{"measured", measured}}).status().field_path(), "$.measured.sample_time_s");
  measured = TwoInputLog(20);
  measured["format"] = "frd/1";
  EXPECT_EQ(Read({{"measured", measured}}).status().field_path(), "$.measured.format");
  measured = TwoInputLog(20);
  measured["units"] = {{"z", "m"}};
  ExpectInvalid(Read({{"measured", measured}}).status(), "$.measured.units.z", "not a channel");
  measured = TwoInputLog(20);
  measured["experiments"][0]["uu"] = 1;
  EXPECT_NE(Read({{"measured", measured}}).status().ToString().find("uu"), std::string::npos);
}

TEST(ReadTimeSeries, AMultisineLogEstimatesToThePlantsResponse) {
  // The whole path: JSON log -> series -> periodic estimate (the plant simulated here).
  const double T = 0.01;
  const int P = 200;
  const Multisine ms = Multisine::Random(OddLines(1, 41), P * T, 9);
  const DifferenceEquation plant = testing::Resonance();
  const Eigen::VectorXd u = ms.Sample(T, 5 * P);
  const Eigen::VectorXd y = plant.Filter(u);
  json us = json::array(), ys = json::array();
  for (Eigen::Index n = 0; n < u.size(); ++n) {
    us.push_back({u[n]});
    ys.push_back({y[n]});
  }
  const json request = {{"measured",
                         {{"format", "timeseries/1"},
                          {"sample_time_s", T},
                          {"inputs", {"u"}},
                          {"outputs", {"y"}},
                          {"start_s", 2 * P * T},  // the transient
                          {"experiments", {{{"id", "a"}, {"u", us}, {"y", ys}}}}}}};
  auto series = Read(request);
  ASSERT_TRUE(series.ok()) << series.status().ToString();
  auto estimate = EstimateFrequencyResponse(*series, EstimationOptions{}, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  EXPECT_EQ(estimate->experiments[0].periods, 3);
  ASSERT_EQ(estimate->data.num_frequencies(), 21);
  for (int f = 0; f < 21; ++f) {
    const double w = estimate->data.frequencies_rad_s[f];
    const auto h = plant.Response(w, T);
    EXPECT_LT(std::abs(estimate->data.experiments[0].response[f](0, 0) - h), 1e-10 * std::abs(h)) << w;
  }
}

// ---------------------------------------------------------------- CSV

TEST(ParseTimeSeriesCsv, ReadsNamedColumnsInAnyOrderAndIgnoresOthers) {
  const std::string text =
      "# rig log\n"
      "y, temperature, t, u\n"
      "0.5, 20, 1.000, 1\n"
      "0.6, 20, 1.002, 2\n"
      "\n"
      "0.7, 21, 1.004, 3\n"
      "0.8, 21, 1.006, 4\n";
  auto log = ParseTimeSeriesCsv(text, {"u"}, {"y"}, "$.measured.file");
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  EXPECT_NEAR(log->sample_time_s, 0.002, 1e-12);
  EXPECT_DOUBLE_EQ(log->start_time_s, 1.0);
  ASSERT_EQ(log->u.rows(), 4);
  EXPECT_EQ(log->u(2, 0), 3.0);
  EXPECT_EQ(log->y(3, 0), 0.8);
}

TEST(ParseTimeSeriesCsv, SpaceSeparatedColumnsAreRead) {
  auto log = ParseTimeSeriesCsv("t u y\n0 1 2\n0.1 3 4\n0.2 5 6\n", {"u"}, {"y"}, "log.csv");
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  EXPECT_EQ(log->y(2, 0), 6.0);
}

std::string CsvWithTimes(const std::vector<double>& t) {
  std::ostringstream s;
  s << "t,u,y\n";
  for (double v : t) s << v << ",1,2\n";
  return s.str();
}

TEST(ParseTimeSeriesCsv, AGapOrATimeThatDoesNotIncreaseNamesItsLine) {
  // Line 1 is the header: sample i is on line i + 2.
  auto gap = ParseTimeSeriesCsv(CsvWithTimes({0.0, 0.1, 0.2, 0.4, 0.5, 0.6}), {"u"}, {"y"}, "log.csv");
  ExpectInvalid(gap.status(), "log.csv", "line 5: the sampling is not uniform");
  auto back = ParseTimeSeriesCsv(CsvWithTimes({0.0, 0.1, 0.2, 0.15, 0.3}), {"u"}, {"y"}, "log.csv");
  ExpectInvalid(back.status(), "log.csv", "line 5: the time does not increase");
}

TEST(ParseTimeSeriesCsv, RaggedAndNonNumericLinesAreNamed) {
  ExpectInvalid(ParseTimeSeriesCsv("t,u,y\n0,1,2\n0.1,1\n", {"u"}, {"y"}, "log.csv").status(),
                "log.csv", "line 3: 2 fields, the header has 3");
  ExpectInvalid(ParseTimeSeriesCsv("t,u,y\n0,1,2\n0.1,1,nan\n", {"u"}, {"y"}, "log.csv").status(),
                "log.csv", "line 3, column 3: not a finite number");
  ExpectInvalid(ParseTimeSeriesCsv("t,u,y\n0,1,2\n0.1,1,x\n", {"u"}, {"y"}, "log.csv").status(),
                "log.csv", "line 3, column 3");
}

TEST(ParseTimeSeriesCsv, AHeaderWithoutAChannelOrTimeIsAnError) {
  ExpectInvalid(ParseTimeSeriesCsv("t,u\n0,1\n0.1,2\n", {"u"}, {"y"}, "log.csv").status(), "log.csv",
                "line 1: the header names no column \"y\"");
  ExpectInvalid(ParseTimeSeriesCsv("time,u,y\n0,1,2\n0.1,2,3\n", {"u"}, {"y"}, "log.csv").status(),
                "log.csv", "no column \"t\"");
  ExpectInvalid(ParseTimeSeriesCsv("", {"u"}, {"y"}, "log.csv").status(), "log.csv", "no header");
}

// A DaISy-style file: no header, whitespace-padded columns that end with a tab.
constexpr const char* kHeaderless =
    "   2.2183165e-01\t  -1.7703630e-01\t\r\n"
    "   3.9027807e-02\t  -1.1470789e-01\t\r\n"
    "  -5.0295887e-02\t  -1.7257803e-02\t\r\n";

TEST(ParseTimeSeriesCsv, AHeaderlessFileIsReadWithItsStatedColumnsAndSampleTime) {
  auto log = ParseTimeSeriesCsv(kHeaderless, {"torque"}, {"acc"}, "arm.dat", {{"torque", "acc"}, 0.5});
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  EXPECT_EQ(log->sample_time_s, 0.5);
  EXPECT_EQ(log->start_time_s, 0.0);
  ASSERT_EQ(log->u.rows(), 3);
  EXPECT_EQ(log->u(2, 0), -5.0295887e-02);
  EXPECT_EQ(log->y(0, 0), -1.7703630e-01);
  // A stated time column is used, and checked, like a header's.
  auto timed = ParseTimeSeriesCsv("0 1 2\n0.1 3 4\n0.2 5 6\n", {"u"}, {"y"}, "log.dat", {{"t", "u", "y"}, 0.0});
  ASSERT_TRUE(timed.ok()) << timed.status().ToString();
  EXPECT_NEAR(timed->sample_time_s, 0.1, 1e-12);
  ExpectInvalid(ParseTimeSeriesCsv("0 1 2\n0.1 3 4\n0.2 5 6\n0.4 7 8\n0.5 9 0\n", {"u"}, {"y"}, "log.dat",
                                 {{"t", "u", "y"}, 0.0})
                    .status(),
                "log.dat", "line 4: the sampling is not uniform");
}

TEST(ParseTimeSeriesCsv, AHeaderlessFilesBadLinesAreNamed) {
  const CsvColumns columns{{"u", "y"}, 1.0};
  ExpectInvalid(ParseTimeSeriesCsv("1 2\n3\n", {"u"}, {"y"}, "arm.dat", columns).status(), "arm.dat",
                "line 2: 1 fields, columns names 2");
  ExpectInvalid(ParseTimeSeriesCsv("u y\n1 2\n", {"u"}, {"y"}, "arm.dat", columns).status(), "arm.dat",
                "line 1, column 1: not a finite number (\"u\")");
  ExpectInvalid(ParseTimeSeriesCsv("1 2\n3 nan\n", {"u"}, {"y"}, "arm.dat", columns).status(), "arm.dat",
                "line 2, column 2");
  ExpectInvalid(ParseTimeSeriesCsv("1 2\n", {"u"}, {"y"}, "arm.dat", columns).status(), "arm.dat",
                "fewer than 2 samples");
  ExpectInvalid(ParseTimeSeriesCsv("1 2\n3 4\n", {"u"}, {"y"}, "arm.dat", {{"u", "v"}, 1.0}).status(),
                "arm.dat", "no column \"y\"");
  ExpectInvalid(ParseTimeSeriesCsv("1 2\n3 4\n", {"u"}, {"y"}, "arm.dat", {{"u", "y"}, 0.0}).status(),
                "arm.dat", "need sample_time_s");
}

TEST(ReadTimeSeriesCsvSource, StatedColumnsNeedASampleTimeNamedAtItsPath) {
  const auto read = [](const json& source) {
    const json request = {{"measured", source}};
    return ReadTimeSeriesCsvSource(io::JsonCursor::Root(request).Member("measured"),
                                   [](const io::JsonCursor&, const std::string&) { return std::nullopt; });
  };
  json source = {{"format", "timeseries/1"}, {"text", kHeaderless}, {"columns", {"torque", "acc"}},
                 {"inputs", {"torque"}}, {"outputs", {"acc"}}};
  ExpectInvalid(read(source).status(), "$.measured.sample_time_s", "");
  source["sample_time_s"] = 0.01;
  auto series = read(source);
  ASSERT_TRUE(series.ok()) << series.status().ToString();
  EXPECT_EQ(series->sample_time_s, 0.01);
  EXPECT_EQ(series->experiments[0].y.rows(), 3);
  source["text"] = "1 2\n3 x\n";
  ExpectInvalid(read(source).status(), "$.measured.text", "line 2, column 2");
  source["columns"] = json::array();
  EXPECT_EQ(read(source).status().field_path(), "$.measured.columns");
}

// ---------------------------------------------------------------- options

StatusOr<EstimationOptions> Options(const json& options) {
  const json request = {{"estimation", options}};
  return ReadEstimationOptions(io::JsonCursor::Root(request).Member("estimation"));
}

TEST(ReadEstimationOptions, ReadsEveryOptionAndKeepsDefaultsForTheRest) {
  auto o = Options({{"method", "welch"},
                    {"detrend", "drift"},
                    {"welch", {{"segment_samples", 1024}, {"overlap", 0.75}}},
                    {"band_rad_s", {1.0, 100.0}},
                    {"min_coherence", 0.8}});
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  EXPECT_EQ(o->method, EstimationMethod::kWelch);
  EXPECT_EQ(o->detrend, Detrend::kDrift);
  EXPECT_EQ(o->welch.segment_samples, 1024);
  EXPECT_EQ(o->welch.overlap, 0.75);
  EXPECT_EQ(o->min_frequency_rad_s, 1.0);
  EXPECT_EQ(o->max_frequency_rad_s, 100.0);
  EXPECT_EQ(o->min_coherence, 0.8);
  EXPECT_EQ(o->min_snr, EstimationOptions{}.min_snr);
  EXPECT_EQ(o->periodic.period_tolerance, EstimationOptions{}.periodic.period_tolerance);
  EXPECT_EQ(o->periodic.discard_periods, -1);  // found from the output
  EXPECT_EQ(Options({{"periodic", {{"discard_periods", 2}}}})->periodic.discard_periods, 2);
  EXPECT_EQ(Options({{"periodic", {{"discard_periods", "auto"}}}})->periodic.discard_periods, -1);
  EXPECT_EQ(Options({{"periodic", {{"discard_periods", "all"}}}}).status().field_path(),
            "$.estimation.periodic.discard_periods");
  EXPECT_EQ(Options({{"periodic", {{"discard_periods", -1}}}}).status().field_path(),
            "$.estimation.periodic.discard_periods");
}

TEST(ReadEstimationOptions, ValuesOutOfRangeAreNamedByTheirJsonPath) {
  ExpectInvalid(Options({{"welch", {{"overlap", 0.95}}}}).status(), "$.estimation.welch.overlap",
                "[0, 0.9]");
  ExpectInvalid(Options({{"band_rad_s", {10.0, 5.0}}}).status(), "$.estimation.band_rad_s[1]",
                "above");
  EXPECT_EQ(Options({{"method", "lpm"}}).status().field_path(), "$.estimation.method");
  EXPECT_EQ(Options({{"welch", {{"bin_stride", 2}}}})->welch.bin_stride, 2);
  EXPECT_EQ(Options({{"welch", {{"bin_stride", 9}}}}).status().field_path(), "$.estimation.welch.bin_stride");
  EXPECT_NE(Options({{"min_coherance", 0.5}}).status().ToString().find("min_coherance"),
            std::string::npos);
}

}  // namespace
}  // namespace rdesign::identification
