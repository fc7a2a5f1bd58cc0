#include "generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "case_model.h"
#include "label_classes.h"
#include "effect_catalogue.h"
#include "plant_catalogue.h"
#include "rng.h"

namespace physical_suite {

using nlohmann::json;

namespace {


const PlantKind kPlantCycle[9] = {PlantKind::kMotorPosition, PlantKind::kStewart, PlantKind::kArm,
                                  PlantKind::kMotorVelocity, PlantKind::kStewart, PlantKind::kArm,
                                  PlantKind::kServoPosition, PlantKind::kStewart, PlantKind::kArm};

struct Planned {
  std::string label;
  PlantKind kind;
  std::vector<std::pair<std::string, Placement>> effects;  // library effects, or one "not_explainable"
};

std::string Group(PlantKind kind) { return IsSiso(kind) ? "siso" : PlantName(kind); }

PlantKind PlantFor(const std::string& label, int m) {
  if (label == "cross_coupling") return PlantKind::kStewart;
  if (label == "truncated_mode" || label == "payload_mismatch") return PlantKind::kArm;
  return kPlantCycle[m % 9];
}

bool Nonlinear(const std::string& name) { return name == "coulomb_friction" || name == "backlash"; }

// A random set of `count` different library effects for a compound case, each at a placement
// that can coexist with the others (one amplitude-dependent effect at most; with it, delays
// are transport delays and no motor is split twice).
std::vector<std::pair<std::string, Placement>> DrawCompound(PlantKind kind, int count, Rng& rng) {
  std::vector<std::string> names = LibraryEffects(kind), chosen;
  while (static_cast<int>(chosen.size()) < count) {
    const std::string n = names[rng.Index(static_cast<int>(names.size()))];
    if (std::find(chosen.begin(), chosen.end(), n) != chosen.end()) continue;
    if (Nonlinear(n) && std::any_of(chosen.begin(), chosen.end(), Nonlinear)) continue;
    chosen.push_back(n);
  }
  const bool nonlinear = std::any_of(chosen.begin(), chosen.end(), Nonlinear);
  const bool backlash = std::find(chosen.begin(), chosen.end(), "backlash") != chosen.end();
  std::vector<std::pair<std::string, Placement>> out;
  for (const auto& n : chosen) {
    std::vector<Placement> options;
    for (const Placement& p : Placements(n, kind)) {
      if (p.variant == "rate_limited") continue;
      if (nonlinear && (p.variant == "digital_loop" || p.variant == "digital_drive")) continue;
      if (backlash && p.variant == "two_mass") continue;
      options.push_back(p);
    }
    out.push_back({n, options[rng.Index(static_cast<int>(options.size()))]});
  }
  return out;
}

std::vector<Planned> Plan(int cases, Rng& rng) {
  std::vector<Planned> plan;
  std::map<std::string, int> counter;
  for (int k = 0; k < cases; ++k) {
    const std::string& label = LabelClasses()[k % LabelClasses().size()];
    const int m = k / static_cast<int>(LabelClasses().size());
    Planned p{label, PlantFor(label, m), {}};
    const std::string key = label + "/" + Group(p.kind);
    const int c = counter[key]++;
    if (label == "pair" || label == "triple") {
      p.effects = DrawCompound(p.kind, label == "pair" ? 2 : 3, rng);
    } else if (label == "not_explainable") {
      const auto options = NotExplainablePlacements(p.kind);
      p.effects = {{"not_explainable", options[c % options.size()]}};
    } else if (label != "none") {
      const auto options = Placements(label, p.kind);
      p.effects = {{label, options[c % options.size()]}};
    }
    plan.push_back(p);
  }
  return plan;
}

struct Noise {
  double relative, growth, floor_fraction, wild_probability;
  int dof, repeats = 3;
};

Noise DrawNoise(Rng& rng) {
  Noise n;
  n.relative = rng.Uniform(0.005, 0.015);
  n.growth = rng.Uniform(1.5, 3.0);
  n.floor_fraction = rng.Uniform(0.005, 0.02);
  n.wild_probability = rng.Uniform(0.01, 0.04);
  n.dof = 3 + rng.Index(3);
  return n;
}

// Per-component standard deviation at frequency k of a response H: relative, growing with
// log frequency, plus an absolute floor (a fraction of the nominal's magnitude at the top of
// the band, rising with frequency).
Eigen::MatrixXd Sigma(const Noise& n, const PlantInstance& p, const ModelSet& set, int k,
                      const Eigen::MatrixXcd& H) {
  const double x = std::log(p.w[k] / p.w_min()) / std::log(p.w_max() / p.w_min());
  const double rel = n.relative * (1.0 + (n.growth - 1.0) * x);
  const Eigen::MatrixXd floor = n.floor_fraction * set.nominal.back().cwiseAbs() * std::sqrt(p.w[k] / p.w_max());
  return (rel * H.cwiseAbs() + floor) / std::sqrt(2.0);
}

using Responses = std::vector<std::vector<Eigen::MatrixXcd>>;  // [amplitude][frequency]

Responses Measure(const PlantInstance& p, const std::vector<Effect>& effects) {
  const Rig rig = BuildRig(p, effects);
  Responses r;
  const bool amplitude_free = rig.linear_core() &&
      std::none_of(effects.begin(), effects.end(), [](const Effect& e) { return e.time_domain; });
  for (size_t a = 0; a < p.amplitudes.size(); ++a)
    r.push_back(a > 0 && amplitude_free ? r.front() : rig.Measure(p.w, p.amplitudes[a]));
  return r;
}

// Frequencies at which a and b differ by more than `sigmas` noise sigmas on some channel, for
// the amplitude where that count is largest.
int VisibleFrequencies(const Responses& a, const Responses& b, const Noise& n, const PlantInstance& p,
                       const ModelSet& set, double sigmas) {
  int best = 0;
  for (size_t amp = 0; amp < a.size(); ++amp) {
    int count = 0;
    for (size_t k = 0; k < p.w.size(); ++k) {
      const Eigen::MatrixXd s = Sigma(n, p, set, static_cast<int>(k), a[amp][k]);
      if (((a[amp][k] - b[std::min(amp, b.size() - 1)][k]).cwiseAbs().array() > sigmas * s.array()).any()) ++count;
    }
    best = std::max(best, count);
  }
  return best;
}

// Frequencies at which the truth leaves the model set by more than `sigmas`.
int GapFrequencies(const Responses& r, const Noise& n, const PlantInstance& p, const ModelSet& set, double sigmas) {
  int best = 0;
  for (const auto& amp : r) {
    int count = 0;
    for (size_t k = 0; k < p.w.size(); ++k) {
      const Eigen::MatrixXd s = Sigma(n, p, set, static_cast<int>(k), amp[k]);
      const Eigen::MatrixXd excess = (amp[k] - set.nominal[k]).cwiseAbs() - set.allowance[k];
      if ((excess.array() > sigmas * s.array()).any()) ++count;
    }
    best = std::max(best, count);
  }
  return best;
}

std::vector<Effect> Without(const std::vector<Effect>& effects, size_t skip, bool keep_nonlinear) {
  std::vector<Effect> out;
  for (size_t i = 0; i < effects.size(); ++i)
    if (i != skip && (keep_nonlinear || !effects[i].time_domain)) out.push_back(effects[i]);
  return out;
}

struct Visibility {
  bool ok = true;
  bool finite = true;  // every simulated response is finite
  json report = json::object();
};

// The rules of README "Visibility": every effect changes the response by > 5 sigma at >= 4
// frequencies (>= 6 for an effect outside the library), an amplitude-dependent one also
// differs between the amplitudes there, and a library case's truth leaves the stated set by
// > 4 sigma at >= 3 frequencies.
Visibility CheckVisibility(const PlantInstance& p, const std::vector<Effect>& effects, const Responses& full,
                           const Noise& n, const ModelSet& set) {
  Visibility v;
  // A simulation that blew up (a stiff contact) is drawn again, never written out.
  for (const auto& amplitude : full)
    for (const auto& m : amplitude) v.finite = v.finite && m.allFinite();
  v.ok = v.finite;
  v.report["finite"] = v.finite;
  const int gap = GapFrequencies(full, n, p, set, 4.0);
  v.report["gap_frequencies"] = gap;
  json per = json::array();
  for (size_t i = 0; i < effects.size(); ++i) {
    const Effect& e = effects[i];
    if (e.name == "truncated_mode") continue;  // the truth always has the mode; the gap shows it
    const bool ne = e.name == "not_explainable";
    int seen;
    if (e.time_domain) {
      seen = VisibleFrequencies(full, Measure(p, Without(effects, i, true)), n, p, set, 5.0);
      Responses high(1, full.back());
      const int amp = VisibleFrequencies(full, high, n, p, set, 5.0 * std::sqrt(2.0));
      v.report["amplitude_dependent_frequencies"] = amp;
      if (amp < 3) v.ok = false;
    } else {
      seen = VisibleFrequencies(Measure(p, Without(effects, effects.size(), false)),
                                Measure(p, Without(effects, i, false)), n, p, set, 5.0);
    }
    per.push_back({{"effect", e.name}, {"visible_frequencies", seen}});
    if (seen < (ne ? 6 : 4)) v.ok = false;
  }
  v.report["effects"] = per;
  const bool library = !effects.empty() && effects.front().name != "not_explainable";
  if (library && gap < 3) v.ok = false;
  return v;
}

json Measured(const PlantInstance& p, const Responses& r, const Noise& n, const ModelSet& set, Rng& rng) {
  json experiments = json::array();
  for (size_t a = 0; a < p.amplitudes.size(); ++a) {
    for (int rep = 0; rep < n.repeats; ++rep) {
      json re = json::array(), im = json::array();
      for (size_t k = 0; k < p.w.size(); ++k) {
        const Eigen::MatrixXcd& H = r[a][k];
        const Eigen::MatrixXd s = Sigma(n, p, set, static_cast<int>(k), H);
        json rk = json::array(), ik = json::array();
        for (int o = 0; o < H.rows(); ++o) {
          json ro = json::array(), io = json::array();
          for (int i = 0; i < H.cols(); ++i) {
            Complex h = H(o, i) + Complex(s(o, i) * rng.StudentT(n.dof), s(o, i) * rng.StudentT(n.dof));
            if (rng.Bernoulli(n.wild_probability))
              h += std::abs(H(o, i)) * rng.Uniform(0.3, 1.0) * std::exp(Complex(0.0, rng.Uniform(0.0, 2 * M_PI)));
            ro.push_back(h.real());
            io.push_back(h.imag());
          }
          rk.push_back(ro);
          ik.push_back(io);
        }
        re.push_back(rk);
        im.push_back(ik);
      }
      experiments.push_back({{"id", "a" + std::to_string(a) + "-run" + std::to_string(rep)},
                             {"amplitude", p.amplitudes[a]}, {"re", re}, {"im", im}});
    }
  }
  return {{"format", "frd/1"}, {"inputs", p.inputs}, {"outputs", p.outputs},
          {"frequencies_rad_s", p.w}, {"experiments", experiments}};
}

struct Built {
  json request, label;
  bool visible = true;
};

void DrawAmplitudes(PlantInstance& p, const Planned& plan, Rng& rng) {
  bool two = rng.Bernoulli(0.5);
  for (const auto& [name, at] : plan.effects) two = two || IsAmplitudeDependent(name, at);
  p.amplitudes = {p.amplitude};
  const double ratios[3] = {2.5, 3.0, 4.0};
  if (two) p.amplitudes.push_back(p.amplitude * ratios[rng.Index(3)]);
}

std::vector<Effect> DrawEffects(const PlantInstance& p, const Planned& plan, Rng& rng) {
  std::vector<Effect> effects;
  for (const auto& [name, at] : plan.effects)
    effects.push_back(name == "not_explainable" ? DrawNotExplainable(at, p, rng) : DrawEffect(name, at, p, rng));
  // A payload moves the third mode the truncated-mode label names.
  for (Effect& e : effects)
    if (e.name == "truncated_mode")
      e.parameters[0].value = BuildArmFe(TruthArm(p, effects)).natural_frequencies(2);
  return effects;
}

Built BuildCase(const Planned& plan, Rng rng) {
  const bool mode3 = std::any_of(plan.effects.begin(), plan.effects.end(),
                                 [](const auto& e) { return e.first == "truncated_mode"; });
  PlantInstance p;
  Noise noise;
  ModelSet set;
  std::vector<Effect> effects;
  Responses full;
  Visibility v;
  int attempt = 0;
  for (; attempt < 25; ++attempt) {
    // The plant (band, noise) is redrawn too when its band decides what is visible (the
    // third mode), and every fifth attempt otherwise.
    if (attempt == 0 || mode3 || attempt % 5 == 0) {
      Rng plant_rng = attempt == 0 ? rng.Fork(3) : rng.Fork(200 + attempt);
      p = DrawPlant(plan.kind, mode3, plant_rng);
      DrawAmplitudes(p, plan, plant_rng);
      noise = DrawNoise(plant_rng);
      Rng set_rng = plant_rng.Fork(1);
      set = NominalModelSet(p, set_rng);
    }
    Rng effect_rng = rng.Fork(100 + attempt);
    effects = DrawEffects(p, plan, effect_rng);
    full = Measure(p, effects);
    v = CheckVisibility(p, effects, full, noise, set);
    if (v.ok || (plan.effects.empty() && v.finite)) break;
  }
  Rng noise_rng = rng.Fork(2);
  Built b;
  b.visible = v.ok || (plan.effects.empty() && v.finite);
  b.request = {{"version", 1}, {"nominal", p.nominal}, {"uncertainty", p.uncertainty},
               {"measured", Measured(p, full, noise, set, noise_rng)}};
  json labels = json::array();
  std::string description;
  for (const Effect& e : effects) {
    if (e.name == "not_explainable") description = e.physics;
    else labels.push_back(e.Label());
  }
  b.label = {{"plant", PlantName(p.kind)}, {"label", plan.label}, {"effects", labels},
             {"inputs", p.inputs}, {"outputs", p.outputs}};
  if (!description.empty()) b.label["description"] = description;
  v.report["attempts"] = attempt + 1;
  v.report["visible"] = b.visible;
  b.label["generator"] = {
      {"amplitudes", p.amplitudes}, {"band_rad_s", {p.w_min(), p.w_max()}}, {"frequencies", p.w.size()},
      {"noise", {{"relative", noise.relative}, {"relative_growth", noise.growth},
                 {"floor_fraction", noise.floor_fraction}, {"student_t_dof", noise.dof},
                 {"wild_probability", noise.wild_probability}, {"repeats", noise.repeats}}},
      {"visibility", v.report}};
  if (!description.empty()) b.label["generator"]["not_explainable_variant"] = effects.front().variant;
  return b;
}

}  // namespace

int Generate(const GenerateOptions& options) {
  namespace fs = std::filesystem;
  const auto start = std::chrono::steady_clock::now();
  Rng master(options.seed);
  Rng plan_rng = master.Fork(0);
  const std::vector<Planned> plan = Plan(options.cases, plan_rng);
  // Case ids are a seeded permutation of the plan, so an id says nothing about the class.
  std::vector<int> ids(plan.size());
  for (size_t k = 0; k < ids.size(); ++k) ids[k] = static_cast<int>(k);
  Rng shuffle = master.Fork(1);
  for (size_t k = ids.size(); k > 1; --k) std::swap(ids[k - 1], ids[shuffle.Index(static_cast<int>(k))]);
  fs::create_directories(fs::path(options.dir) / "cases");
  std::vector<json> labels(plan.size());
  int invisible = 0;
  for (size_t k = 0; k < plan.size(); ++k) {
    Built b = BuildCase(plan[k], master.Fork(1000 + k));
    char name[32];
    std::snprintf(name, sizeof name, "case%03d", ids[k]);
    std::ofstream(fs::path(options.dir) / "cases" / (std::string(name) + ".request.json")) << b.request.dump();
    b.label["id"] = ids[k];
    b.label["file"] = std::string("cases/") + name + ".request.json";
    labels[ids[k]] = b.label;
    if (!b.visible) {
      ++invisible;
      std::fprintf(stderr, "warning: %s (%s) failed the visibility rules after every redraw\n", name,
                   plan[k].label.c_str());
    }
  }
  const json out = {{"suite", "physical_suite"}, {"seed", options.seed}, {"cases", labels}};
  std::ofstream(fs::path(options.dir) / "labels.json") << out.dump(1);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("generated %zu cases (seed %llu) in %.1f s into %s; %d failed the visibility rules\n",
              plan.size(), static_cast<unsigned long long>(options.seed), seconds, options.dir.c_str(), invisible);
  return 0;
}

}  // namespace physical_suite
