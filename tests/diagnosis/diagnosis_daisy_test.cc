// The DaISy robot-arm example (examples/diagnose_daisy_robot_arm.request.json): the log read
// through the request's headerless-columns source and estimated, checked against the file read
// here with a plain stream and transformed by a plain O(N^2) DFT sum (not the module's FFT).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <iterator>
#include <optional>
#include <utility>
#include <vector>

#include "rdesign/diagnosis/diagnosis_json.h"
#include "rdesign/identification/estimation.h"
#include "rdesign/identification/timeseries_json.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::diagnosis {
namespace {

using cd = std::complex<double>;
using nlohmann::json;

const std::string kRoot = RDESIGN_SOURCE_DIR;
const std::string kData = kRoot + "/examples/data/daisy_96-009_robot_arm.dat";

struct Record {
  std::vector<double> u, y;
};

Record ReadDat() {
  Record r;
  std::ifstream in(kData);
  double a = 0, b = 0;
  while (in >> a >> b) {
    r.u.push_back(a);
    r.y.push_back(b);
  }
  return r;
}

// sum_{n < count} (x[first + n] - mean) exp(-2 pi i k n / period)
cd DftSum(const std::vector<double>& x, double mean, size_t first, size_t count, int k, int period) {
  cd sum = 0.0;
  for (size_t n = 0; n < count; ++n) {
    sum += (x[first + n] - mean) * std::polar(1.0, -2.0 * M_PI * k * static_cast<double>(n) / period);
  }
  return sum;
}

double Mean(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v;
  return s / static_cast<double>(x.size());
}

json ExampleRequest() {
  auto request = io::ReadJsonFile(kRoot + "/examples/diagnose_daisy_robot_arm.request.json");
  EXPECT_TRUE(request.ok());
  (*request)["measured"]["file"] = kData;
  return *request;
}

TEST(DaisyRobotArm, TheLogIsOnePeriodOfASweepThatChangesSignEveryHalfPeriod) {
  const Record r = ReadDat();
  ASSERT_EQ(r.u.size(), 1024u);  // examples/data/README.md
  const double mu = Mean(r.u);
  double plus = 0.0, both = 0.0;
  for (size_t k = 0; k < 512; ++k) {
    plus += std::pow((r.u[k + 512] - mu) + (r.u[k] - mu), 2);
    both += std::pow(r.u[k + 512] - mu, 2) + std::pow(r.u[k] - mu, 2);
  }
  auto result = RunDiagnoseRequest(ExampleRequest(), RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& e = result->at("measured_estimate").at("experiments")[0];
  EXPECT_EQ(e.at("method"), "periodic");
  EXPECT_EQ(e.at("period_samples"), 1024);
  EXPECT_EQ(e.at("antiperiodic"), true);
  EXPECT_EQ(e.at("half_periods"), 2);
  EXPECT_EQ(e.at("samples_used"), 1024);
  EXPECT_NEAR(e.at("period_mismatch").get<double>(), plus / both, 1e-9);
  EXPECT_LT(plus / both, 0.01);  // within the default period_tolerance: the sign change is real
}

TEST(DaisyRobotArm, TheEstimateAtEveryLineIsTheRecordsDftRatioWithItsHalfPeriodSpread) {
  const json request = ExampleRequest();
  const auto read_file = [](const io::JsonCursor&, const std::string& file) -> std::optional<std::string> {
    std::ifstream in(file);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  auto series = identification::ReadTimeSeriesCsvSource(io::JsonCursor::Root(request).Member("measured"),
                                                         read_file);
  ASSERT_TRUE(series.ok()) << series.status().ToString();
  auto estimate = identification::EstimateFrequencyResponse(*series, {}, RunControl{});
  ASSERT_TRUE(estimate.ok()) << estimate.status().ToString();
  const Record r = ReadDat();
  const double mu = Mean(r.u), my = Mean(r.y);
  const auto& data = estimate->data;
  ASSERT_GE(data.num_frequencies(), 50);
  for (int f = 0; f < data.num_frequencies(); ++f) {
    const double lines = data.frequencies_rad_s[f] * 1024 / (2.0 * M_PI);  // T = 1: per sample
    const int k = static_cast<int>(std::lround(lines));
    ASSERT_NEAR(lines, k, 1e-9);
    ASSERT_EQ(k % 2, 1) << "an odd line";
    const cd g = DftSum(r.y, my, 0, 1024, k, 1024) / DftSum(r.u, mu, 0, 1024, k, 1024);
    const cd got = data.experiments[0].response[f](0, 0);
    EXPECT_LT(std::abs(got - g), 1e-9 * std::abs(g)) << "line " << k;
    // Each half period, with its sign, is a realisation: var = sum_m |Y_m - G U_m|^2 / (2 |mean U|^2).
    const cd u0 = DftSum(r.u, mu, 0, 512, k, 1024), u1 = -DftSum(r.u, mu, 512, 512, k, 1024);
    const cd y0 = DftSum(r.y, my, 0, 512, k, 1024), y1 = -DftSum(r.y, my, 512, 512, k, 1024);
    const double variance =
        (std::norm(y0 - g * u0) + std::norm(y1 - g * u1)) / (2.0 * std::norm(0.5 * (u0 + u1)));
    EXPECT_NEAR(data.experiments[0].standard_deviation[f](0, 0), std::sqrt(variance / 2.0),
                1e-6 * std::sqrt(variance / 2.0))
        << "line " << k;
  }
}

// The arm's two in-band modes, where the record's own DFT ratio Y / U peaks over the odd lines
// (59 and 129 of 1024, 0.362 and 0.792 rad/sample; the peak lies between lines), are both
// named, though the fit puts one of them at zero damping: no damping is a limit of physics,
// not of the search.
TEST(DaisyRobotArm, TheDiagnosisNamesBothModesWhereTheRecordsSpectrumPeaks) {
  const Record r = ReadDat();
  const double mu = Mean(r.u), my = Mean(r.y);
  auto gain = [&](int k) {
    return std::abs(DftSum(r.y, my, 0, 1024, k, 1024) / DftSum(r.u, mu, 0, 1024, k, 1024));
  };
  std::vector<double> peaks;
  for (const auto& [lo, hi] : {std::pair{41, 91}, std::pair{101, 161}}) {  // one peak each
    int best = lo;
    for (int k = lo; k <= hi; k += 2) best = gain(k) > gain(best) ? k : best;
    peaks.push_back(2.0 * M_PI * best / 1024.0);
  }
  auto result = RunDiagnoseRequest(ExampleRequest(), RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  for (double peak : peaks) {
    bool named = false;
    for (const auto& e : (*result)["verdict"]["effects"]) {
      if (e["effect"] != "resonance") continue;
      for (const auto& p : e["parameters"]) {
        if (p["name"] == "natural_frequency" && std::abs(p["value"].get<double>() - peak) < 2.0 * M_PI / 1024.0)
          named = true;
      }
    }
    EXPECT_TRUE(named) << "no resonance within a line of " << peak << " rad/sample: "
                       << (*result)["verdict"]["reason"];
  }
}

}  // namespace
}  // namespace rdesign::diagnosis
