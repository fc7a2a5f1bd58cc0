// The blind suite: generate cases (requests and, in a separate file, their labels), diagnose
// every request file (this phase never opens the labels), then score verdicts against labels.
//
//   diagnosis_blind_suite all --cases 72 --seed 1 --dir DIR
//   diagnosis_blind_suite generate|diagnose|score --dir DIR [...]
//   --hard: the stress tier (2 % noise, effects from below the suite's ranges);
//   --report-only: exit 0 even when the targets are missed.
//
// Exit code 0 when the targets hold (>= 90 % right, no effect claimed on a none case), 1 when
// they do not, 2 on errors.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "diagnosis/blind_cases.h"
#include "rdesign/core/run_control.h"
#include "rdesign/diagnosis/diagnosis_json.h"
#include "rdesign/io/json_cursor.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

bool WriteJson(const fs::path& path, const json& value) {
  std::ofstream out(path);
  out << value.dump(1) << "\n";
  return static_cast<bool>(out);
}

int Generate(const fs::path& dir, int cases, uint64_t seed, bool hard) {
  fs::create_directories(dir / "cases");
  json labels = json::array();
  for (int k = 0; k < cases; ++k) {
    auto generated = rdesign::blind::GenerateSuiteCase(k, seed, hard);
    if (!generated.ok()) {
      std::cerr << "case " << k << ": " << generated.status().ToString() << "\n";
      return 2;
    }
    WriteJson(dir / "cases" / (generated->label.id + ".request.json"), generated->request);
    labels.push_back({{"id", generated->label.id},
                      {"plant", generated->label.plant},
                      {"effect", generated->label.effect},
                      {"truth", generated->label.truth}});
  }
  WriteJson(dir / "labels.json", labels);  // read by the scorer only
  std::cout << "generated " << cases << " cases in " << (dir / "cases").string() << "\n";
  return 0;
}

// Sees only the request files.
int DiagnoseAll(const fs::path& dir) {
  fs::create_directories(dir / "results");
  std::vector<fs::path> requests;
  for (const auto& entry : fs::directory_iterator(dir / "cases")) requests.push_back(entry.path());
  std::sort(requests.begin(), requests.end());
  const auto start = std::chrono::steady_clock::now();
  for (const auto& path : requests) {
    auto request = rdesign::io::ReadJsonFile(path.string());
    if (!request.ok()) {
      std::cerr << request.status().ToString() << "\n";
      return 2;
    }
    rdesign::RunControl control;
    auto result = rdesign::diagnosis::RunDiagnoseRequest(*request, control);
    if (!result.ok()) {
      std::cerr << path.string() << ": " << result.status().ToString() << "\n";
      return 2;
    }
    (*result).erase("plot_data");
    std::string name = path.filename().string();
    name = name.substr(0, name.find('.'));
    WriteJson(dir / "results" / (name + ".result.json"), *result);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "diagnosed " << requests.size() << " cases in " << seconds << " s\n";
  return 0;
}

// Fitted parameter that corresponds to a label's true parameter.
std::map<std::string, std::string> TruthToFit(const std::string& effect) {
  if (effect == "delay") return {{"delay_s", "delay"}};
  if (effect == "actuator_lag") return {{"time_constant_s", "time_constant"}};
  if (effect == "resonance") return {{"natural_frequency", "natural_frequency"}};
  if (effect == "gain_error") return {{"gain", "gain_factor"}};
  if (effect == "cross_coupling")
    return {{"coupling", "coupling["}, {"coupling_21", "coupling[theta2"}};
  if (effect == "coulomb_friction") return {{"friction", "friction_level"}};
  if (effect == "backlash") return {{"half_width", "half_width"}};
  if (effect == "payload_mismatch") return {{"tip_mass", "tip_mass"}};
  return {};
}

int Score(const fs::path& dir) {
  auto labels = rdesign::io::ReadJsonFile((dir / "labels.json").string());
  if (!labels.ok()) {
    std::cerr << labels.status().ToString() << "\n";
    return 2;
  }
  std::map<std::string, std::map<std::string, int>> confusion;  // truth -> verdict -> count
  std::set<std::string> verdict_names;
  std::map<std::string, std::vector<double>> param_errors;  // effect -> relative errors
  std::map<std::string, std::vector<double>> shrinks;
  int right = 0;
  int total = 0;
  int none_claimed = 0;
  int right_low_shrink = 0;
  json failures = json::array();
  for (const auto& label : *labels) {
    const std::string id = label.at("id");
    const std::string truth = label.at("effect");
    auto result = rdesign::io::ReadJsonFile((dir / "results" / (id + ".result.json")).string());
    if (!result.ok()) {
      std::cerr << result.status().ToString() << "\n";
      return 2;
    }
    // The verdict as one word: the status, and for an explained one its effects (each label
    // here is one effect, so a right verdict is that effect alone).
    const json& v = (*result)["verdict"];
    const std::string status = v["status"];
    std::string effects;
    for (const auto& e : v["effects"]) {
      effects += (effects.empty() ? "" : "+") + e["effect"].get<std::string>();
    }
    const std::string verdict =
        status == "explained" ? effects : effects.empty() ? status : status + ":" + effects;
    const double shrink = v["shrink_pct"];
    confusion[truth][verdict] += 1;
    verdict_names.insert(verdict);
    ++total;
    const bool ok = verdict == truth;
    if (ok) ++right;
    if (truth == "none" && !v["effects"].empty()) ++none_claimed;
    if (!ok) {
      failures.push_back({{"id", id},
                          {"plant", label.at("plant")},
                          {"truth", truth},
                          {"verdict", verdict},
                          {"contenders", (*result)["verdict"]["contenders"]}});
    }
    if (ok && truth != "none") {
      shrinks[truth].push_back(shrink);
      if (shrink < 50.0) ++right_low_shrink;
      for (const auto& [true_name, fit_name] : TruthToFit(truth)) {
        if (!label.at("truth").contains(true_name)) continue;
        const double true_value = label.at("truth").at(true_name);
        for (const auto& f : v["effects"]) {
          if (f["effect"] != truth) continue;
          for (const auto& p : f["parameters"]) {
            const std::string name = p["name"];
            if (name.rfind(fit_name, 0) != 0 || p["value"].is_null()) continue;
            const double value = p["value"];
            param_errors[truth].push_back(std::abs(value - true_value) / std::abs(true_value));
            break;
          }
        }
      }
    }
  }
  std::ostringstream md;
  md << "| truth \\ verdict |";
  for (const auto& v : verdict_names) md << " " << v << " |";
  md << "\n|---|";
  for (size_t k = 0; k < verdict_names.size(); ++k) md << "---|";
  md << "\n";
  for (const auto& [truth, row] : confusion) {
    md << "| " << truth << " |";
    for (const auto& v : verdict_names) {
      auto it = row.find(v);
      md << " " << (it == row.end() ? 0 : it->second) << " |";
    }
    md << "\n";
  }
  md << "\n| effect | right verdicts | median held-out shrink % | min shrink % | fitted-parameter "
        "relative error (median / max) |\n|---|---|---|---|---|\n";
  for (const auto& [effect, values] : shrinks) {
    std::vector<double> s = values;
    std::sort(s.begin(), s.end());
    std::vector<double> e = param_errors[effect];
    std::sort(e.begin(), e.end());
    char line[256];
    if (e.empty()) {
      std::snprintf(line, sizeof(line), "| %s | %zu | %.1f | %.1f | n/a |\n", effect.c_str(),
                    s.size(), s[s.size() / 2], s.front());
    } else {
      std::snprintf(line, sizeof(line), "| %s | %zu | %.1f | %.1f | %.3f / %.3f |\n",
                    effect.c_str(), s.size(), s[s.size() / 2], s.front(), e[e.size() / 2],
                    e.back());
    }
    md << line;
  }
  const double accuracy = total > 0 ? 100.0 * right / total : 0.0;
  char summary[256];
  std::snprintf(
      summary, sizeof(summary),
      "\nright verdicts: %d / %d (%.1f %%); effects claimed on none cases: %d; right effect "
      "verdicts with held-out shrink < 50 %%: %d\n",
      right, total, accuracy, none_claimed, right_low_shrink);
  md << summary;
  std::cout << md.str();
  {
    std::ofstream out(dir / "report.md");
    out << md.str();
  }
  WriteJson(dir / "failures.json", failures);
  // The held-out shrink is reported, not a target: an effect confined to a few frequencies (a
  // truncated mode) shrinks the RMS over the whole test fold little, rightly.
  const bool targets = accuracy >= 90.0 && none_claimed == 0;
  std::cout << (targets ? "TARGETS MET" : "TARGETS MISSED") << "\n";
  return targets ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: diagnosis_blind_suite all|generate|diagnose|score --dir DIR [--cases N] "
                 "[--seed S]\n";
    return 2;
  }
  const std::string phase = argv[1];
  fs::path dir = "blind-suite";
  int cases = 72;
  uint64_t seed = 1;
  bool hard = false;
  bool report_only = false;
  for (int k = 2; k < argc; ++k) {
    const std::string key = argv[k];
    if (key == "--hard") {
      hard = true;
      continue;
    }
    if (key == "--report-only") {
      report_only = true;
      continue;
    }
    if (k + 1 >= argc) break;
    if (key == "--dir")
      dir = argv[k + 1];
    else if (key == "--cases")
      cases = std::stoi(argv[k + 1]);
    else if (key == "--seed")
      seed = std::stoull(argv[k + 1]);
  }
  if (phase == "generate" || phase == "all") {
    if (int rc = Generate(dir, cases, seed, hard); rc != 0) return rc;
  }
  if (phase == "diagnose" || phase == "all") {
    if (int rc = DiagnoseAll(dir); rc != 0) return rc;
  }
  if (phase == "score" || phase == "all") {
    const int rc = Score(dir);
    return report_only && rc == 1 ? 0 : rc;
  }
  return 0;
}
