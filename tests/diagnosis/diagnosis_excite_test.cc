// `rdesign excite` (the real binary): the signal it writes is checked against its report by the
// test's own DFT, then played through a rig the test simulates (RK4 of a plant with an input
// delay, driven by the signal's band-limited interpolation), logged back and diagnosed: the
// periods are found and the delay recovered.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <sstream>

#include "identification/test_systems.h"
#include "rdesign/diagnosis/diagnosis_json.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::diagnosis {
namespace {

using identification::testing::ContinuousSystem;
using identification::testing::WhiteNoise;
using nlohmann::json;

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

CliRun Excite(const json& request, const std::string& name, const std::string& extra = "") {
  const std::string dir = std::string(RDESIGN_BINARY_DIR) + "/tests";
  const std::string path = dir + "/" + name + ".request.json";
  std::ofstream(path) << request.dump();
  const std::string command = std::string(RDESIGN_BINARY_DIR) + "/bin/rdesign excite " + path +
                              " --output " + dir + "/" + name + ".csv " + extra + " 2>&1";
  CliRun run;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return run;
  char buffer[512];
  while (fgets(buffer, sizeof(buffer), pipe) != nullptr) run.output += buffer;
  run.exit_code = WEXITSTATUS(pclose(pipe));
  return run;
}

// The CSV's two columns, read here (not by the project's reader).
struct Signal {
  std::vector<double> t, u;
};
Signal ReadSignal(const std::string& name) {
  std::ifstream in(std::string(RDESIGN_BINARY_DIR) + "/tests/" + name + ".csv");
  Signal s;
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,u");
  while (std::getline(in, line)) {
    const size_t comma = line.find(',');
    s.t.push_back(std::stod(line.substr(0, comma)));
    s.u.push_back(std::stod(line.substr(comma + 1)));
  }
  return s;
}

// The DFT of the first period, U[k] = sum_n u[n] e^{-2 pi i k n / P}, by its definition.
std::vector<std::complex<double>> PeriodDft(const std::vector<double>& u, int period) {
  std::vector<std::complex<double>> spectrum(period / 2 + 1);
  for (int k = 0; k <= period / 2; ++k) {
    for (int n = 0; n < period; ++n) spectrum[k] += u[n] * std::polar(1.0, -2.0 * M_PI * k * n / period);
  }
  return spectrum;
}

constexpr double kT = 0.002;
constexpr int kPeriod = 2000;
constexpr int kPeriods = 5;
constexpr double kDelay = 0.008;

json MultisineRequest() {
  return {{"signal", "odd_multisine"}, {"band_rad_s", {1.0, 250.0}}, {"sample_time_s", kT},
          {"samples_per_period", kPeriod}, {"periods", kPeriods},   {"amplitude", 2.0},
          {"seed", 7}};
}

TEST(Excite, TheSignalIsWhatItsReportSays) {
  const std::string report_path = std::string(RDESIGN_BINARY_DIR) + "/tests/excite_ms.report.json";
  const CliRun run = Excite(MultisineRequest(), "excite_ms", "--report " + report_path);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  auto report = io::ReadJsonFile(report_path);
  ASSERT_TRUE(report.ok());
  const Signal s = ReadSignal("excite_ms");
  ASSERT_EQ(s.u.size(), static_cast<size_t>(kPeriod * kPeriods));
  EXPECT_EQ(report->at("samples"), kPeriod * kPeriods);
  EXPECT_EQ(report->at("periods"), kPeriods);
  EXPECT_EQ(report->at("samples_per_period"), kPeriod);
  for (size_t n = 0; n < s.u.size(); ++n) {
    ASSERT_NEAR(s.t[n], n * kT, 1e-12);
    if (n >= kPeriod) {
      ASSERT_NEAR(s.u[n], s.u[n - kPeriod], 1e-12) << n;  // periodic
    }
  }
  double peak = 0.0, energy = 0.0;
  for (double v : s.u) {
    peak = std::max(peak, std::abs(v));
    energy += v * v;
  }
  const double rms = std::sqrt(energy / s.u.size());
  EXPECT_NEAR(peak, 2.0, 1e-12);
  EXPECT_NEAR(report->at("crest_factor").get<double>(), peak / rms, 1e-9);
  // The excited lines are those with energy; all odd, in the band; the odd lines of the band
  // left out are the detection lines.
  const auto spectrum = PeriodDft(s.u, kPeriod);
  double strongest = 0.0;
  for (const auto& x : spectrum) strongest = std::max(strongest, std::abs(x));
  std::vector<int> excited, detection;
  const double spacing = 2.0 * M_PI / (kPeriod * kT);
  for (int k = 1; k <= kPeriod / 2; ++k) {
    const bool in_band = k * spacing >= 1.0 && k * spacing <= 250.0;
    if (std::abs(spectrum[k]) > 1e-9 * strongest) {
      excited.push_back(k);
      EXPECT_TRUE(in_band && k % 2 == 1) << k;
    } else if (in_band && k % 2 == 1) {
      detection.push_back(k);
    }
  }
  EXPECT_EQ(report->at("excited_lines").get<std::vector<int>>(), excited);
  EXPECT_EQ(report->at("detection_lines").get<std::vector<int>>(), detection);
  EXPECT_FALSE(detection.empty());
  const auto frequencies = report->at("excited_frequencies_rad_s").get<std::vector<double>>();
  ASSERT_EQ(frequencies.size(), excited.size());
  for (size_t i = 0; i < excited.size(); ++i) EXPECT_NEAR(frequencies[i], excited[i] * spacing, 1e-9);
  EXPECT_NEAR(report->at("line_spacing_rad_s").get<double>(), spacing, 1e-12);
}

TEST(Excite, ItsSignalLoggedThroughARigIsRecognisedAndTheDelayFound) {
  const CliRun run = Excite(MultisineRequest(), "excite_rig");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const Signal s = ReadSignal("excite_rig");
  // The rig sees the band-limited signal whose samples these are: its lines from the DFT.
  const auto spectrum = PeriodDft(s.u, kPeriod);
  std::vector<std::pair<int, std::complex<double>>> lines;
  for (int k = 1; k < kPeriod / 2; ++k) {
    if (std::abs(spectrum[k]) > 1e-9 * kPeriod) lines.push_back({k, spectrum[k]});
  }
  auto u = [&](double t) {
    if (t < kDelay) return 0.0;
    double sum = 0.0;
    for (const auto& [k, x] : lines) {
      sum += 2.0 / kPeriod * std::abs(x) * std::cos(2.0 * M_PI * k * (t - kDelay) / (kPeriod * kT) + std::arg(x));
    }
    return sum;
  };
  ContinuousSystem plant;  // 28.98 / (s^2 + 17.93 s + 48.3)
  plant.A = (Eigen::Matrix2d() << 0.0, 1.0, -48.3, -17.93).finished();
  plant.B = Eigen::Vector2d(0.0, 28.98);
  plant.C = Eigen::RowVector2d(1.0, 0.0);
  Eigen::VectorXd y = plant.Simulate(u, kT, static_cast<Eigen::Index>(s.u.size()), 4);
  y += WhiteNoise(y.size(), 1e-3 * std::sqrt(y.squaredNorm() / y.size()), 17);
  std::ostringstream log;
  log.precision(17);
  log << "t,u,y\n";
  for (size_t n = 0; n < s.u.size(); ++n) log << s.t[n] << "," << s.u[n] << "," << y[n] << "\n";
  const json request = {
      {"nominal", {{"type", "transfer_function"}, {"num", {28.98}}, {"den", {1.0, 17.93, 48.3}}}},
      {"measured",
       {{"format", "timeseries/1"}, {"text", log.str()}, {"inputs", {"u"}}, {"outputs", {"y"}},
        {"start_s", 2 * kPeriod * kT}}}};
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& estimate = result->at("measured_estimate").at("experiments")[0];
  EXPECT_EQ(estimate.at("method"), "periodic");
  EXPECT_EQ(estimate.at("period_samples"), kPeriod);
  EXPECT_EQ(estimate.at("periods"), kPeriods - 2);
  EXPECT_EQ(estimate.at("odd_multisine"), true);
  const json& verdict = result->at("verdict");
  EXPECT_EQ(verdict.at("status"), "explained") << verdict.dump(1);
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  EXPECT_EQ(verdict.at("effects")[0].at("effect"), "delay");
  const json& p = verdict.at("effects")[0].at("parameters")[0];
  std::cout << "delay " << p.dump() << "\n";
  EXPECT_LE(std::abs(p.at("value").get<double>() - kDelay), 3.0 * p.at("std_error").get<double>());
  EXPECT_GT(p.at("std_error").get<double>(), 0.0);
}

TEST(Excite, AChirpIsPeriodicAndItsCrestFactorIsSqrtTwo) {
  const json request = {{"signal", "chirp"},      {"band_rad_s", {2.0, 200.0}},
                        {"sample_time_s", kT},    {"samples_per_period", kPeriod},
                        {"periods", 3},           {"sweep", "linear"}};
  const CliRun run = Excite(request, "excite_chirp");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const json report = json::parse(run.output.substr(run.output.find('{')));
  const Signal s = ReadSignal("excite_chirp");
  ASSERT_EQ(s.u.size(), 3u * kPeriod);
  double peak = 0.0, energy = 0.0;
  for (size_t n = 0; n < s.u.size(); ++n) {
    peak = std::max(peak, std::abs(s.u[n]));
    energy += s.u[n] * s.u[n];
    if (n >= kPeriod) {
      ASSERT_NEAR(s.u[n], s.u[n - kPeriod], 1e-12) << n;
    }
  }
  // A unit sine sweep: rms 1/sqrt(2) up to the sweep's end effects.
  EXPECT_NEAR(peak / std::sqrt(energy / s.u.size()), std::sqrt(2.0), 0.02);
  EXPECT_NEAR(report.at("crest_factor").get<double>(), peak / std::sqrt(energy / s.u.size()), 1e-9);
  EXPECT_EQ(report.at("signal"), "chirp");
}

TEST(Excite, BadRequestsExitWithTheJsonPath) {
  struct Case {
    json request;
    std::string path;
  };
  json above_nyquist = MultisineRequest();
  above_nyquist["band_rad_s"] = {1.0, 2000.0};
  json no_sample_time = MultisineRequest();
  no_sample_time.erase("sample_time_s");
  json unknown = MultisineRequest();
  unknown["bandwidth"] = 3;
  json sweep = MultisineRequest();
  sweep["sweep"] = "linear";
  json both = MultisineRequest();
  both["duration_s"] = 20.0;
  json signal = MultisineRequest();
  signal["signal"] = "prbs";
  json narrow = MultisineRequest();
  narrow["band_rad_s"] = {1.0, 1.1};
  json amplitude = MultisineRequest();
  amplitude["amplitude"] = -1.0;
  json column = MultisineRequest();
  column["input"] = "a,b";
  for (const Case& c : {Case{above_nyquist, "$.band_rad_s[1]"}, Case{no_sample_time, "$.sample_time_s"},
                        Case{unknown, "$.bandwidth"}, Case{sweep, "$.sweep"},
                        Case{both, "$.duration_s"}, Case{signal, "$.signal"},
                        Case{narrow, "$.band_rad_s"}, Case{amplitude, "$.amplitude"},
                        Case{column, "$.input"}}) {
    const CliRun run = Excite(c.request, "excite_bad");
    EXPECT_EQ(run.exit_code, 2) << c.path << ": " << run.output;
    EXPECT_NE(run.output.find(c.path + ":"), std::string::npos) << run.output;
  }
}

}  // namespace
}  // namespace rdesign::diagnosis
