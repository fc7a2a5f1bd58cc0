#include "scorer.h"

#include "label_classes.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace physical_suite {

using nlohmann::json;

namespace {


std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  const auto b = s.find_first_not_of(' '), e = s.find_last_not_of(' ');
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

bool AmplitudeDependent(const std::string& e) { return e == "coulomb_friction" || e == "backlash"; }

struct Claimed {
  std::string effect, where;
  json parameters;
};

struct Verdict {
  bool failed = false;
  std::string status, failure;
  std::vector<Claimed> effects;
  bool has_confidence = false;
  double confidence = 0.0;
};

Verdict ReadVerdict(const json* result, const std::string& failure) {
  Verdict v;
  if (!result) {
    v.failed = true;
    v.status = "failed";
    v.failure = failure.empty() ? "no result file" : failure;
    return v;
  }
  const json verdict = result->value("verdict", json::object());
  v.status = verdict.contains("status") && verdict["status"].is_string() ? verdict["status"].get<std::string>()
                                                                           : "(no status)";
  if (verdict.contains("effects") && verdict["effects"].is_array())
    for (const json& e : verdict["effects"])
      v.effects.push_back({e.value("effect", ""), e.value("where", ""), e.value("parameters", json::array())});
  if (verdict.contains("confidence") && verdict["confidence"].is_number()) {
    v.has_confidence = true;
    v.confidence = verdict["confidence"].get<double>();
  }
  return v;
}

std::multiset<std::string> Names(const json& truth) {
  std::multiset<std::string> s;
  for (const json& e : truth) s.insert(e["effect"].get<std::string>());
  return s;
}

std::multiset<std::string> Names(const std::vector<Claimed>& claimed) {
  std::multiset<std::string> s;
  for (const Claimed& c : claimed) s.insert(c.effect);
  return s;
}

// Matches every truth effect to a claimed effect of the same name, preferring one whose
// location is in the same class; returns index pairs (claimed index, or -1 if none).
std::vector<int> Match(const json& truth, const std::vector<Claimed>& claimed, int in, int out) {
  std::vector<int> match(truth.size(), -1);
  std::vector<bool> used(claimed.size(), false);
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t t = 0; t < truth.size(); ++t) {
      if (match[t] >= 0) continue;
      const std::string name = truth[t]["effect"], where = truth[t]["where"];
      for (size_t c = 0; c < claimed.size(); ++c) {
        if (used[c] || claimed[c].effect != name) continue;
        if (pass == 0 && LocationClass(name, where, in, out) != LocationClass(name, claimed[c].where, in, out)) continue;
        match[t] = static_cast<int>(c);
        used[c] = true;
        break;
      }
    }
  }
  return match;
}

json Wilson(int right, int n) {
  if (n == 0) return {{"right", 0}, {"n", 0}, {"rate", nullptr}, {"lo", nullptr}, {"hi", nullptr}};
  const double z = 1.959964, p = static_cast<double>(right) / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4.0 * n * n)) / (1 + z2 / n);
  return {{"right", right}, {"n", n}, {"rate", p}, {"lo", std::max(0.0, centre - half)}, {"hi", std::min(1.0, centre + half)}};
}

std::string VerdictClass(const Verdict& v) {
  if (v.failed) return "failed";
  if (v.status == "explained") {
    if (v.effects.size() == 1) return v.effects[0].effect;
    if (v.effects.size() == 2) return "pair";
    if (v.effects.size() == 3) return "triple";
    return "explained(" + std::to_string(v.effects.size()) + ")";
  }
  return v.status;
}

bool Right(const std::string& label, const json& truth, const Verdict& v) {
  if (v.failed) return false;
  if (label == "none") return v.status == "none" && v.effects.empty();
  if (label == "not_explainable") return v.status == "partial" || v.status == "unexplained";
  return v.status == "explained" && Names(truth) == Names(v.effects);
}

std::string ParameterKey(const std::string& name) {
  return name.rfind("coupling[", 0) == 0 ? "coupling[*]" : name;
}

double Median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const size_t n = x.size();
  return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

std::string Describe(const json& truth) {
  std::string s;
  for (const json& e : truth) s += (s.empty() ? "" : " + ") + e["effect"].get<std::string>() + " @ " + e["where"].get<std::string>();
  return s.empty() ? "-" : s;
}

std::string Describe(const std::vector<Claimed>& claimed) {
  std::string s;
  for (const Claimed& c : claimed) s += (s.empty() ? "" : " + ") + c.effect + " @ " + c.where;
  return s.empty() ? "-" : s;
}

struct ParameterTally {
  std::map<std::string, std::vector<double>> errors;  // "effect/parameter/exact" -> relative errors
  int exact_total = 0, exact_covered = 0;
};

void TallyParameters(const json& truth, const std::vector<Claimed>& claimed, const std::vector<int>& match,
                     ParameterTally& tally) {
  for (size_t t = 0; t < truth.size(); ++t) {
    if (match[t] < 0) continue;
    for (const json& tp : truth[t]["parameters"]) {
      const std::string name = tp["name"];
      for (const json& cp : claimed[match[t]].parameters) {
        if (cp.value("name", "") != name || !cp.contains("value") || !cp["value"].is_number()) continue;
        const double truth_value = tp["value"], estimate = cp["value"];
        const bool exact = tp["exact"];
        const std::string key = truth[t]["effect"].get<std::string>() + "/" + ParameterKey(name) + (exact ? "/exact" : "/equivalent");
        tally.errors[key].push_back(std::abs(estimate - truth_value) / std::abs(truth_value));
        if (exact) {
          ++tally.exact_total;
          if (cp.contains("std_error") && cp["std_error"].is_number() &&
              std::abs(estimate - truth_value) <= 1.96 * cp["std_error"].get<double>())
            ++tally.exact_covered;
        }
      }
    }
  }
}

json Reliability(const std::vector<std::pair<double, bool>>& scored, double* ece) {
  json bins = json::array();
  *ece = 0.0;
  for (int b = 0; b < 10; ++b) {
    double sum = 0.0;
    int n = 0, right = 0;
    for (const auto& [c, r] : scored) {
      const int bin = std::min(9, std::max(0, static_cast<int>(c * 10)));
      if (bin != b) continue;
      sum += c;
      ++n;
      right += r;
    }
    if (n == 0) continue;
    const double predicted = sum / n, observed = static_cast<double>(right) / n;
    *ece += static_cast<double>(n) / scored.size() * std::abs(predicted - observed);
    bins.push_back({{"bin", {b / 10.0, (b + 1) / 10.0}}, {"n", n}, {"predicted", predicted}, {"observed", observed}});
  }
  return bins;
}

}  // namespace

std::string LocationClass(const std::string& effect, const std::string& where, int inputs, int outputs) {
  const std::string w = Lower(where);
  if (effect == "truncated_mode" || effect == "payload_mismatch") return w;
  if (AmplitudeDependent(effect)) {
    if (inputs == 1 && (w == "every input" || w.rfind("input ", 0) == 0)) return "the input";
    return w;
  }
  if (inputs == 1 && outputs == 1) return "siso";
  if (w == "every input" || w == "every output") return "every channel";
  if (inputs == 1 && w.rfind("input ", 0) == 0) return "every channel";
  if (outputs == 1 && w.rfind("output ", 0) == 0) return "every channel";
  return w;
}

namespace {

// Running totals over the cases.
struct Totals {
  std::map<std::string, std::pair<int, int>> per_label;  // right, n
  std::map<std::string, std::map<std::string, int>> confusion;
  int right = 0, n = 0, located = 0, location_right = 0, claimed_on_none = 0, none_n = 0;
  int ne_n = 0, ne_partial = 0, names_right_partial = 0, failed = 0;
  ParameterTally parameters;
  std::vector<std::pair<double, bool>> scored;  // confidence, right
  json failures = json::array();

  void Add(const json& c, const Verdict& v);
  json Report() const;
};

void Totals::Add(const json& c, const Verdict& v) {
  const std::string label = c["label"];
  const json& truth = c["effects"];
  const int in = static_cast<int>(c["inputs"].size()), out = static_cast<int>(c["outputs"].size());
  const bool is_right = Right(label, truth, v);
  ++n;
  right += is_right;
  per_label[label].first += is_right;
  ++per_label[label].second;
  ++confusion[label][VerdictClass(v)];
  failed += v.failed;
  if (v.has_confidence) scored.push_back({v.confidence, is_right});
  if (label == "none") {
    ++none_n;
    claimed_on_none += !v.effects.empty();
  }
  if (label == "not_explainable") {
    ++ne_n;
    ne_partial += is_right;
  }
  const bool library = label != "none" && label != "not_explainable";
  if (library && v.status == "partial" && Names(truth) == Names(v.effects)) ++names_right_partial;
  const std::vector<int> match = Match(truth, v.effects, in, out);
  bool where_right = true;
  if (library && is_right) {
    ++located;
    for (size_t t = 0; t < truth.size(); ++t)
      where_right = where_right && match[t] >= 0 &&
                    LocationClass(truth[t]["effect"], truth[t]["where"], in, out) ==
                        LocationClass(truth[t]["effect"], v.effects[match[t]].where, in, out);
    location_right += where_right;
  }
  TallyParameters(truth, v.effects, match, parameters);
  if (is_right && where_right) return;
  json entry = {{"id", c["id"]}, {"plant", c["plant"]}, {"label", label}, {"truth", Describe(truth)},
                {"status", v.status}, {"claimed", Describe(v.effects)},
                {"problem", !is_right ? "wrong verdict" : "wrong location"}};
  if (v.has_confidence) entry["confidence"] = v.confidence;
  if (v.failed) entry["failure"] = v.failure;
  if (c.contains("description")) entry["description"] = c["description"];
  failures.push_back(entry);
}

json Totals::Report() const {
  json report;
  report["cases"] = n;
  report["failed_diagnoses"] = failed;
  report["right"] = Wilson(right, n);
  for (const auto& label : LabelClasses())
    if (per_label.count(label)) report["per_label"][label] = Wilson(per_label.at(label).first, per_label.at(label).second);
  report["confusion"] = confusion;
  report["location_right"] = Wilson(location_right, located);
  report["effects_claimed_on_none"] = claimed_on_none;
  report["none_cases"] = none_n;
  report["not_explainable_partial_or_unexplained"] = Wilson(ne_partial, ne_n);
  report["names_right_but_partial"] = names_right_partial;
  json params = json::object();
  for (const auto& [key, errs] : parameters.errors)
    params[key] = {{"n", errs.size()}, {"median_relative_error", Median(errs)},
                   {"max_relative_error", *std::max_element(errs.begin(), errs.end())}};
  report["parameter_errors"] = params;
  report["interval_coverage_exact"] = Wilson(parameters.exact_covered, parameters.exact_total);
  double ece = 0.0;
  report["reliability"] = Reliability(scored, &ece);
  report["expected_calibration_error"] = scored.empty() ? json(nullptr) : json(ece);
  report["cases_with_confidence"] = scored.size();
  auto rate = [&](const char* key) { return report[key]["rate"].is_null() ? -1.0 : report[key]["rate"].get<double>(); };
  const json targets = {
      {"right_overall >= 0.90", rate("right") >= 0.90},
      {"effects_claimed_on_none == 0", claimed_on_none == 0},
      {"not_explainable_partial_or_unexplained >= 0.80", rate("not_explainable_partial_or_unexplained") >= 0.80},
      {"location_right >= 0.90", rate("location_right") >= 0.90},
      {"expected_calibration_error <= 0.05", !scored.empty() && ece <= 0.05},
      {"interval_coverage_exact >= 0.85", rate("interval_coverage_exact") >= 0.85}};
  bool all = true;
  for (const auto& [k, ok] : targets.items()) all = all && ok.get<bool>();
  report["targets"] = targets;
  report["targets_met"] = all;
  report["failures"] = failures;
  return report;
}

}  // namespace

json ScoreCases(const json& labels, const std::map<int, json>& results, const std::map<int, std::string>& failures) {
  Totals totals;
  for (const json& c : labels["cases"]) {
    const int id = c["id"];
    const auto r = results.find(id);
    const auto f = failures.find(id);
    totals.Add(c, ReadVerdict(r == results.end() ? nullptr : &r->second, f == failures.end() ? "" : f->second));
  }
  return totals.Report();
}

std::string ReportMarkdown(const json& r) {
  std::ostringstream md;
  auto pct = [](const json& w) {
    if (w["rate"].is_null()) return std::string("n/a (0 cases)");
    char b[128];
    std::snprintf(b, sizeof b, "%.1f %% (%d/%d; Wilson 95 %%: %.1f-%.1f %%)", 100 * w["rate"].get<double>(),
                  w["right"].get<int>(), w["n"].get<int>(), 100 * w["lo"].get<double>(), 100 * w["hi"].get<double>());
    return std::string(b);
  };
  md << "# Physical blind suite: report\n\n";
  md << "- right overall: " << pct(r["right"]) << "\n";
  md << "- failed diagnoses (no result): " << r["failed_diagnoses"] << "\n";
  md << "- where right (among right verdicts with effects): " << pct(r["location_right"]) << "\n";
  md << "- effects claimed on `none` cases: " << r["effects_claimed_on_none"] << " of " << r["none_cases"] << "\n";
  md << "- not_explainable -> partial/unexplained: " << pct(r["not_explainable_partial_or_unexplained"]) << "\n";
  md << "- names right but status partial: " << r["names_right_but_partial"] << "\n";
  md << "- 95 % interval coverage of exact parameters: " << pct(r["interval_coverage_exact"]) << "\n";
  md << "- expected calibration error: " << (r["expected_calibration_error"].is_null() ? std::string("n/a") : r["expected_calibration_error"].dump())
     << " (" << r["cases_with_confidence"] << " cases with a confidence)\n\n";
  md << "## Targets\n\n| target | met |\n|---|---|\n";
  for (const auto& [k, v] : r["targets"].items()) md << "| " << k << " | " << (v.get<bool>() ? "yes" : "**no**") << " |\n";
  md << "\n## Per label\n\n| label | right |\n|---|---|\n";
  for (const auto& [k, v] : r["per_label"].items()) md << "| " << k << " | " << pct(v) << " |\n";
  std::set<std::string> columns;
  for (const auto& [row, cols] : r["confusion"].items())
    for (const auto& [col, n] : cols.items()) columns.insert(col);
  md << "\n## Confusion (truth label x verdict)\n\n| truth \\ verdict |";
  for (const auto& col : columns) md << " " << col << " |";
  md << "\n|---|";
  for (size_t i = 0; i < columns.size(); ++i) md << "---|";
  md << "\n";
  for (const auto& [row, cols] : r["confusion"].items()) {
    md << "| " << row << " |";
    for (const auto& col : columns) md << " " << (cols.contains(col) ? cols[col].dump() : "") << " |";
    md << "\n";
  }
  md << "\n## Parameter relative errors (truth effects the verdict named)\n\n| effect/parameter/kind | n | median | max |\n|---|---|---|---|\n";
  for (const auto& [k, v] : r["parameter_errors"].items()) {
    char b[160];
    std::snprintf(b, sizeof b, "| %s | %d | %.3g | %.3g |\n", k.c_str(), v["n"].get<int>(),
                  v["median_relative_error"].get<double>(), v["max_relative_error"].get<double>());
    md << b;
  }
  md << "\n## Reliability of `confidence`\n\n| bin | n | predicted | observed |\n|---|---|---|---|\n";
  for (const json& b : r["reliability"]) {
    char s[160];
    std::snprintf(s, sizeof s, "| %.1f-%.1f | %d | %.3f | %.3f |\n", b["bin"][0].get<double>(), b["bin"][1].get<double>(),
                  b["n"].get<int>(), b["predicted"].get<double>(), b["observed"].get<double>());
    md << s;
  }
  md << "\n## Failures\n\n| id | plant | label | truth | status | claimed | problem |\n|---|---|---|---|---|---|---|\n";
  for (const json& f : r["failures"])
    md << "| " << f["id"] << " | " << f["plant"].get<std::string>() << " | " << f["label"].get<std::string>() << " | "
       << f["truth"].get<std::string>() << " | " << f["status"].get<std::string>() << " | "
       << f["claimed"].get<std::string>() << " | " << f["problem"].get<std::string>()
       << (f.contains("failure") ? ": " + f["failure"].get<std::string>() : "") << " |\n";
  return md.str();
}

int Score(const ScoreOptions& options) {
  namespace fs = std::filesystem;
  const fs::path dir(options.dir);
  std::ifstream in(dir / "labels.json");
  if (!in) {
    std::fprintf(stderr, "score: cannot read %s\n", (dir / "labels.json").c_str());
    return 2;
  }
  json labels;
  try {
    labels = json::parse(in);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "score: %s: %s\n", (dir / "labels.json").c_str(), e.what());
    return 2;
  }
  std::map<int, json> results;
  std::map<int, std::string> failures;
  for (const json& c : labels["cases"]) {
    const int id = c["id"];
    char stem[32];
    std::snprintf(stem, sizeof stem, "case%03d", id);
    const fs::path result = dir / "results" / (std::string(stem) + ".result.json");
    const fs::path failed = dir / "results" / (std::string(stem) + ".failed");
    std::ifstream rf(result);
    if (rf) {
      try {
        results[id] = json::parse(rf);
        continue;
      } catch (const std::exception& e) {
        failures[id] = std::string("unreadable result: ") + e.what();
        continue;
      }
    }
    std::ifstream ff(failed);
    std::string message((std::istreambuf_iterator<char>(ff)), std::istreambuf_iterator<char>());
    if (message.size() > 300) message = message.substr(0, 300) + "...";
    std::replace(message.begin(), message.end(), '\n', ' ');
    std::replace(message.begin(), message.end(), '|', '/');
    failures[id] = message.empty() ? "no result file" : "diagnosis failed: " + message;
  }
  const json report = ScoreCases(labels, results, failures);
  std::ofstream(dir / "report.json") << report.dump(1);
  std::ofstream(dir / "report.md") << ReportMarkdown(report);
  std::printf("right %.1f %% of %d; targets %s (report: %s)\n",
              report["right"]["rate"].is_null() ? 0.0 : 100 * report["right"]["rate"].get<double>(),
              report["cases"].get<int>(), report["targets_met"].get<bool>() ? "met" : "NOT met",
              (dir / "report.md").c_str());
  return options.report_only || report["targets_met"].get<bool>() ? 0 : 1;
}

}  // namespace physical_suite
