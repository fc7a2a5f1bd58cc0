#include "suite.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include <nlohmann/json.hpp>

#include "log_rigs.h"
#include "rng.h"

namespace timeseries_suite {
namespace {

using nlohmann::json;
using physical_suite::Rng;

constexpr int kSubsteps = 16;  // linear interpolation of the input between substeps: 1.3e-4 gain droop at 625 rad/s
constexpr double kRelativeSet = 0.03;

Excitation DrawExcitation(Rng& rng) {
  Excitation x;
  for (int k = 1; k <= 199; k += 2) {  // pi .. 625 rad/s
    x.lines.push_back(k);
    x.phases.push_back(rng.Uniform(0.0, 2.0 * M_PI));
  }
  double peak = 0.0;  // of the unscaled sum (x.peak = 1), over the samples of one period
  for (int n = 0; n < x.period; ++n) peak = std::max(peak, std::abs(x.At(n * x.sample_time, 1.0)));
  x.peak = peak;
  return x;
}

// A drive inside the nominal's stated set: R, KT (= Ke) and J within 0.5 % of the nominal's.
LogRig DrawRig(const std::string& label, Rng& rng) {
  LogRig rig;
  rig.label = label;
  physical_suite::DcDrive& d = rig.nominal;
  d.velocity_output = true;
  d.R = rng.Uniform(0.5, 2.0);
  d.L = d.R * rng.Uniform(0.5, 2.0) * 1e-3;
  d.KT = d.Ke = rng.Uniform(0.03, 0.08);
  d.J = rng.LogUniform(5e-5, 3e-4);
  d.b = d.J * rng.Uniform(0.05, 0.5);
  rig.plant = d;
  rig.plant.R *= 1.0 + rng.Uniform(-0.005, 0.005);
  const double kt = 1.0 + rng.Uniform(-0.005, 0.005);
  rig.plant.KT *= kt;
  rig.plant.Ke *= kt;
  rig.plant.J *= 1.0 + rng.Uniform(-0.005, 0.005);
  rig.noise = rng.LogUniform(0.002, 0.01);
  if (label == "delay") {
    rig.delay = rng.Uniform(0.002, 0.008);
    rig.truth = {{"delay", rig.delay, true}};
  } else if (label == "actuator_lag") {
    rig.lag = 1.0 / rng.LogUniform(100.0, 600.0);
    rig.truth = {{"time_constant", rig.lag, true}};
  } else if (label == "resonance") {
    rig.motor_fraction = rng.Uniform(0.3, 0.7);
    rig.mode = rng.LogUniform(80.0, 400.0);
    rig.shaft_damping = rng.Uniform(0.02, 0.08);
    rig.sensor_on_motor = rng.Bernoulli(0.5);
    rig.truth = {{"natural_frequency", rig.mode, false}};
  }
  return rig;
}

// Stick-slip friction scaled to the small run: a Coulomb torque of 12-35 % of the torque the
// small run's peak voltage gives at standstill, stiction 1.2-1.6 times it.
void DrawFriction(double small_amplitude, Rng& rng, LogRig* rig) {
  const double ratio = rng.Uniform(0.12, 0.35);
  const double torque_per_volt = rig->plant.KT / rig->plant.R;
  rig->coulomb = ratio * small_amplitude * torque_per_volt;
  rig->stiction = rng.Uniform(1.2, 1.6) * rig->coulomb;
  // The small run's speed scale: peak voltage over the back-EMF constant.
  rig->stribeck_velocity = rng.Uniform(0.02, 0.1) * small_amplitude / rig->plant.Ke;
  rig->truth = {{"friction_level", ratio * small_amplitude, false}};
}

json Nominal(const physical_suite::DcDrive& d) {
  const physical_suite::TransferFunction tf = physical_suite::DcDriveTransferFunction(d);
  return {{"type", "transfer_function"}, {"num", tf.num}, {"den", tf.den},
          {"inputs", {"u"}}, {"outputs", {"y"}}};
}

json Series(const Excitation& x, const std::vector<Log>& logs, const std::vector<std::string>& ids) {
  json experiments = json::array();
  for (size_t k = 0; k < logs.size(); ++k) {
    json u = json::array(), y = json::array();
    for (Eigen::Index n = 0; n < logs[k].u.size(); ++n) {
      u.push_back({logs[k].u[n]});
      y.push_back({logs[k].y[n]});
    }
    experiments.push_back({{"id", ids[k]}, {"amplitude", logs[k].amplitude}, {"u", u}, {"y", y}});
  }
  return {{"format", "timeseries/1"}, {"sample_time_s", x.sample_time}, {"inputs", {"u"}},
          {"outputs", {"y"}}, {"experiments", experiments}};
}

std::string CaseName(int id) {
  char name[32];
  std::snprintf(name, sizeof name, "case%03d", id);
  return name;
}

}  // namespace

int Generate(const GenerateOptions& options) {
  namespace fs = std::filesystem;
  const fs::path dir(options.dir);
  fs::create_directories(dir / "cases");
  Rng master(options.seed);
  std::vector<std::string> plan;
  for (int i = 0; i < options.cases_per_label; ++i) {
    for (const std::string& label : Labels()) plan.push_back(label);
  }
  std::vector<int> ids(plan.size());  // a seeded permutation: an id says nothing of its label
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i) + 1;
  for (size_t i = ids.size(); i > 1; --i) std::swap(ids[i - 1], ids[master.Next() % i]);
  json labels = json::array();
  for (size_t c = 0; c < plan.size(); ++c) {
    Rng rng = master.Fork(c + 1);
    LogRig rig = DrawRig(plan[c], rng);
    const Excitation x = DrawExcitation(rng);
    const double small = rng.Uniform(0.5, 2.0);  // V, peak
    if (rig.label == "coulomb_friction") DrawFriction(small, rng, &rig);
    const uint64_t noise_seed = rng.Next();
    const std::vector<Log> logs = {SimulateLog(rig, x, small, kSubsteps, noise_seed),
                                   SimulateLog(rig, x, 3.0 * small, kSubsteps, noise_seed + 1)};
    const std::string name = CaseName(ids[c]);
    const json request = {{"version", 1},
                          {"nominal", Nominal(rig.nominal)},
                          {"uncertainty", {{"relative", kRelativeSet}}},
                          {"measured", Series(x, logs, {"run-a", "run-b"})}};
    std::ofstream out(dir / "cases" / (name + ".request.json"));
    out << request.dump();
    if (!out) {
      std::cerr << "cannot write " << (dir / "cases" / name).string() << "\n";
      return 2;
    }
    json truth = json::array();
    for (const auto& t : rig.truth) truth.push_back({{"name", t.name}, {"value", t.value}, {"exact", t.exact}});
    labels.push_back({{"id", ids[c]}, {"file", name}, {"label", rig.label}, {"parameters", truth},
                      {"generator", {{"noise_relative", rig.noise}, {"amplitudes", {small, 3.0 * small}},
                                     {"sensor_on_motor", rig.sensor_on_motor},
                                     {"shaft_damping", rig.shaft_damping},
                                     {"stiction", rig.stiction}, {"coulomb", rig.coulomb}}}});
  }
  std::sort(labels.begin(), labels.end(), [](const json& a, const json& b) { return a["id"] < b["id"]; });
  std::ofstream(dir / "labels.json") << labels.dump(1) << "\n";
  std::cout << "generated " << plan.size() << " cases (seed " << options.seed << ") in " << dir.string() << "\n";
  return 0;
}

namespace {

// Wilson score interval (95 %) of k successes in n.
std::pair<double, double> Wilson(int k, int n) {
  if (n == 0) return {0.0, 1.0};
  const double z = 1.959964, p = static_cast<double>(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2.0) / (1.0 + z2n);
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2n / (4.0 * n)) / (1.0 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

std::string Percent(int k, int n) {
  const auto [lo, hi] = Wilson(k, n);
  char text[96];
  std::snprintf(text, sizeof text, "%d/%d (%.1f %%; Wilson 95 %%: %.1f-%.1f)", k, n,
                n ? 100.0 * k / n : 0.0, 100.0 * lo, 100.0 * hi);
  return text;
}

struct Tally {
  int cases = 0, right = 0, failed = 0, covered = 0, checked = 0;
  std::map<std::string, int> outcomes;  // "status: effects"
};

}  // namespace

int Score(const std::string& dir_name) {
  namespace fs = std::filesystem;
  const fs::path dir(dir_name);
  std::ifstream in(dir / "labels.json");
  if (!in) {
    std::cerr << "no " << (dir / "labels.json").string() << "\n";
    return 2;
  }
  const json labels = json::parse(in);
  std::map<std::string, Tally> per_label;
  Tally all;
  int claimed_on_none = 0;
  json cases = json::array();
  for (const json& l : labels) {
    const std::string label = l["label"], file = l["file"];
    Tally& t = per_label[label];
    ++t.cases;
    ++all.cases;
    std::ifstream r(dir / "results" / (file + ".result.json"));
    if (!r) {
      ++t.failed;
      ++all.failed;
      t.outcomes["no result"]++;
      cases.push_back({{"file", file}, {"label", label}, {"outcome", "no result"}});
      continue;
    }
    const json result = json::parse(r);
    const json& verdict = result.at("verdict");
    const std::string status = verdict.at("status");
    std::vector<std::string> names;
    for (const json& e : verdict.at("effects")) names.push_back(e.at("effect"));
    std::sort(names.begin(), names.end());
    std::string outcome = status + ":";
    for (const std::string& n : names) outcome += " " + n;
    t.outcomes[outcome]++;
    const bool right = label == "none" ? status == "none" && names.empty()
                                       : status == "explained" && names == std::vector<std::string>{label};
    if (label == "none" && !names.empty()) ++claimed_on_none;
    t.right += right;
    all.right += right;
    // Coverage of the exact parameters by value +- 1.96 std_error, on right verdicts.
    for (const json& truth : l["parameters"]) {
      if (!right || !truth["exact"].get<bool>()) continue;
      for (const json& p : verdict["effects"][0]["parameters"]) {
        if (p["name"] != truth["name"] || !p["std_error"].is_number()) continue;
        ++t.checked;
        const double err = std::abs(p["value"].get<double>() - truth["value"].get<double>());
        t.covered += err <= 1.96 * p["std_error"].get<double>();
      }
    }
    cases.push_back({{"file", file}, {"label", label}, {"outcome", outcome}, {"right", right}});
  }
  std::cout << "right overall (exactly the true effect, explained; none: status none): "
            << Percent(all.right, all.cases) << "\n"
            << "effects claimed on none: " << claimed_on_none << " of " << per_label["none"].cases << "\n";
  json report = {{"right", all.right}, {"cases", all.cases}, {"claimed_on_none", claimed_on_none},
                 {"failed", all.failed}, {"cases_detail", cases}};
  for (const auto& [label, t] : per_label) {
    std::cout << "  " << label << ": " << Percent(t.right, t.cases);
    if (t.checked > 0) std::cout << "; 95 % interval covers the exact parameter " << t.covered << "/" << t.checked;
    std::cout << "\n";
    for (const auto& [outcome, n] : t.outcomes) std::cout << "      " << n << " x " << outcome << "\n";
    report["labels"][label] = {{"right", t.right}, {"cases", t.cases}, {"covered", t.covered},
                               {"checked", t.checked}, {"outcomes", t.outcomes}};
  }
  std::ofstream(dir / "score.json") << report.dump(1) << "\n";
  if (all.failed > 0) std::cout << all.failed << " case(s) without a result\n";
  return all.failed > 0 ? 1 : 0;
}

}  // namespace timeseries_suite
