// `diagnose` with closed-loop data (`loop`): the rig is a plant with an effect inside a
// proportional loop, integrated here by RK4 (the delay from the loop's own history), not by
// the diagnoser's models. The diagnosis must return the open-loop parameters of the effect.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <iostream>

#include "diagnosis/diagnose_test_helpers.h"
#include "identification/test_systems.h"
#include "rdesign/diagnosis/diagnosis_json.h"
#include "rdesign/io/json_cursor.h"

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
constexpr int kSubsteps = 4;
constexpr double kGain = 5.0;  // the proportional controller

// The open-loop link 28.98 / (s^2 + 17.93 s + 19.32) as a state-space model.
ContinuousSystem LinkPlant() {
  ContinuousSystem plant;
  plant.A = (Eigen::Matrix2d() << 0.0, 1.0, -19.32, -17.93).finished();
  plant.B = Eigen::Vector2d(0.0, 28.98);
  plant.C = Eigen::RowVector2d(1.0, 0.0);
  return plant;
}

// A mode w^2 / (s^2 + 2 zeta w s + w^2) after the link.
ContinuousSystem LinkWithMode(double w, double zeta) {
  const ContinuousSystem link = LinkPlant();
  ContinuousSystem out;
  out.A = Eigen::MatrixXd::Zero(4, 4);
  out.A.topLeftCorner(2, 2) = link.A;
  out.A(2, 3) = 1.0;
  out.A(3, 2) = -w * w;
  out.A(3, 3) = -2.0 * zeta * w;
  out.A.bottomLeftCorner(2, 2).row(1) = w * w * link.C;
  out.B = Eigen::VectorXd::Zero(4);
  out.B.head(2) = link.B;
  out.C = Eigen::RowVectorXd::Zero(4);
  out.C(2) = 1.0;
  return out;
}

// The rig's loop: x' = A x + B kp e(t - delay), e = r - C x, by RK4 with kSubsteps steps per
// sample. The delayed error comes from the history on the step grid (halfway between steps:
// their mean), so the delay must be a whole number (>= 1) of steps, or 0.
Eigen::VectorXd SimulateLoop(const ContinuousSystem& plant, double kp, double delay,
                             const std::function<double(double)>& r, Eigen::Index samples) {
  const double h = kT / kSubsteps;
  const int lag = static_cast<int>(std::lround(delay / h));
  EXPECT_NEAR(lag * h, delay, 1e-12);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(plant.A.rows());
  Eigen::VectorXd y(samples);
  std::vector<double> error;  // e at every step
  auto past = [&](long i) { return i < 0 ? 0.0 : error[i]; };
  auto f = [&](double t, const Eigen::VectorXd& s, double delayed) -> Eigen::VectorXd {
    const double e = lag == 0 ? r(t) - plant.C.dot(s) : delayed;
    return plant.A * s + plant.B * (kp * e);
  };
  for (Eigen::Index n = 0; n < samples; ++n) {
    y[n] = plant.C.dot(x);
    for (int j = 0; j < kSubsteps; ++j) {
      const double t = n * kT + j * h;
      error.push_back(r(t) - plant.C.dot(x));
      const long i = static_cast<long>(error.size()) - 1;
      const double now = past(i - lag);
      const double next = past(i - lag + 1);
      const Eigen::VectorXd k1 = f(t, x, now);
      const Eigen::VectorXd k2 = f(t + 0.5 * h, x + 0.5 * h * k1, 0.5 * (now + next));
      const Eigen::VectorXd k3 = f(t + 0.5 * h, x + 0.5 * h * k2, 0.5 * (now + next));
      const Eigen::VectorXd k4 = f(t + h, x + h * k3, next);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
  }
  return y;
}

struct Log {
  Eigen::VectorXd r, y;
};

// Five periods of an odd multisine reference up to 250 rad/s through the loop, output noise
// 0.1 % of the output's rms.
Log LoopLog(const ContinuousSystem& plant, double kp, double delay, uint64_t seed) {
  const Multisine ms = Multisine::Random(OddLines(1, 159), kPeriod * kT, seed);
  Log log;
  log.r = ms.Sample(kT, 5 * kPeriod);
  log.y = SimulateLoop(plant, kp, delay, ms, 5 * kPeriod);
  const double rms = std::sqrt(log.y.squaredNorm() / log.y.size());
  log.y += WhiteNoise(log.y.size(), 1e-3 * rms, seed + 100);
  return log;
}

json Series(const Log& log) {
  json u = json::array(), y = json::array();
  for (Eigen::Index n = 0; n < log.r.size(); ++n) {
    u.push_back({log.r[n]});
    y.push_back({log.y[n]});
  }
  return {{"format", "timeseries/1"},
          {"sample_time_s", kT},
          {"inputs", {"r"}},
          {"outputs", {"y"}},
          {"start_s", 2 * kPeriod * kT},
          {"experiments", {{{"id", "run"}, {"u", u}, {"y", y}}}}};
}

json Link() {
  return {{"type", "transfer_function"},
          {"num", {28.98}},
          {"den", {1.0, 17.93, 19.32}},
          {"inputs", {"u"}},
          {"outputs", {"y"}}};
}

json Loop(double kp) {
  return {{"controller", {{"num", {kp}}, {"den", {1.0}}}}, {"measured", "closed_loop"}};
}

json Verdict(const json& request) {
  auto result = RunDiagnoseRequest(request, RunControl{});
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  if (!result.ok()) return json::object();
  std::cout << "verdict: " << result->at("verdict").at("status") << ", effects "
            << result->at("verdict").at("effects").dump() << "; reason: "
            << result->at("verdict").at("reason") << "\n";
  return result->at("verdict");
}

TEST(DiagnoseLoop, TheNominalLoopShowsNoEffect) {
  const json verdict = Verdict(
      {{"nominal", Link()}, {"loop", Loop(kGain)}, {"measured", Series(LoopLog(LinkPlant(), kGain, 0.0, 2))}});
  EXPECT_EQ(verdict.at("status"), "none") << verdict.dump(1);
}

TEST(DiagnoseLoop, ADelayInsideTheLoopIsFoundWithItsOpenLoopValue) {
  constexpr double kDelay = 0.008;
  const json verdict = Verdict({{"nominal", Link()},
                                {"loop", Loop(kGain)},
                                {"measured", Series(LoopLog(LinkPlant(), kGain, kDelay, 3))}});
  EXPECT_EQ(verdict.at("status"), "explained") << verdict.dump(1);
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  EXPECT_EQ(verdict.at("effects")[0].at("effect"), "delay");
  ExpectParameter(verdict.at("effects")[0], "delay", kDelay);
}

// A mode near the loop's crossover, where T differs from the loop gain: only a model that
// closes the loop around the mode returns the mode's own frequency and damping.
TEST(DiagnoseLoop, AModeInsideTheLoopIsFoundWithItsOpenLoopParameters) {
  constexpr double kW = 40.0;
  constexpr double kZeta = 0.1;
  const Log log = LoopLog(LinkWithMode(kW, kZeta), kGain, 0.0, 4);
  const json verdict =
      Verdict({{"nominal", Link()}, {"loop", Loop(kGain)}, {"measured", Series(log)}});
  EXPECT_EQ(verdict.at("status"), "explained") << verdict.dump(1);
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  EXPECT_EQ(verdict.at("effects")[0].at("effect"), "resonance");
  EXPECT_EQ(verdict.at("effects")[0].at("where"), "output y");
  const double w = ExpectParameter(verdict.at("effects")[0], "natural_frequency", kW);
  ExpectParameter(verdict.at("effects")[0], "damping_ratio", kZeta);

  // The same data taken as an open-loop measurement of the nominal closed loop
  // 5 x 28.98 / (s^2 + 17.93 s + 164.22): the mode fitted on T itself is not the plant's.
  const json closed = {{"type", "transfer_function"},
                       {"num", {kGain * 28.98}},
                       {"den", {1.0, 17.93, 19.32 + kGain * 28.98}},
                       {"inputs", {"r"}},
                       {"outputs", {"y"}}};
  const json open = Verdict({{"nominal", closed}, {"measured", Series(log)}});
  ASSERT_FALSE(open.at("effects").empty()) << open.dump(1);
  for (const json& p : open.at("effects")[0].at("parameters")) {
    if (p.at("name") != "natural_frequency") continue;
    std::cout << "open-loop reading: " << p.dump() << " (closed-loop reading " << w << ")\n";
    EXPECT_GT(std::abs(p.at("value").get<double>() - kW), 3.0 * p.at("std_error").get<double>());
  }
}

TEST(DiagnoseLoop, ClosedLoopPolesAreTheCharacteristicPolynomialsRoots) {
  // SISO: den_P den_C + num_P num_C, its roots by the companion matrix (a second method).
  TransferMatrix plant(1, 1);
  plant.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{2.0, 3.0}),
                                    Polynomial(std::vector<double>{1.0, -1.0, 4.0, 0.5}));
  TransferMatrix controller(1, 1);
  controller.at(0, 0) = TransferFunction(Polynomial(std::vector<double>{6.0, 1.5}),
                                         Polynomial(std::vector<double>{1.0, 8.0}));
  auto poles = ClosedLoopPoles(plant, controller);
  ASSERT_TRUE(poles.ok()) << poles.status().ToString();
  const Polynomial characteristic =
      plant.at(0, 0).den() * controller.at(0, 0).den() + plant.at(0, 0).num() * controller.at(0, 0).num();
  const auto roots = characteristic.Roots();
  ASSERT_EQ(poles->size(), roots.size());
  for (const auto& root : roots) {
    double nearest = INFINITY;
    for (const auto& p : *poles) nearest = std::min(nearest, std::abs(p - root));
    EXPECT_LT(nearest, 1e-8 * (1.0 + std::abs(root))) << root;
  }
  EXPECT_EQ(AllPolesStable(*poles), AllPolesStable(roots));

  // A diagonal 2 x 2 loop is two SISO loops: 1/(s+1) under 3 -> -4; 1/(s - 2) under 5 -> -3.
  TransferMatrix p2(2, 2), c2(2, 2);
  p2.at(0, 0) = TransferFunction(Polynomial::Constant(1.0), Polynomial(std::vector<double>{1.0, 1.0}));
  p2.at(1, 1) = TransferFunction(Polynomial::Constant(1.0), Polynomial(std::vector<double>{1.0, -2.0}));
  c2.at(0, 0) = TransferFunction(Polynomial::Constant(3.0), Polynomial::Constant(1.0));
  c2.at(1, 1) = TransferFunction(Polynomial::Constant(5.0), Polynomial::Constant(1.0));
  auto diagonal = ClosedLoopPoles(p2, c2);
  ASSERT_TRUE(diagonal.ok());
  ASSERT_EQ(diagonal->size(), 2u);
  std::vector<double> re = {(*diagonal)[0].real(), (*diagonal)[1].real()};
  std::sort(re.begin(), re.end());
  EXPECT_NEAR(re[0], -4.0, 1e-12);
  EXPECT_NEAR(re[1], -3.0, 1e-12);
  // A pole on the imaginary axis is not stable: 1/s under a zero controller.
  TransferMatrix integrator(1, 1), zero(1, 1);
  integrator.at(0, 0) = TransferFunction(Polynomial::Constant(1.0), Polynomial(std::vector<double>{1.0, 0.0}));
  zero.at(0, 0) = TransferFunction(Polynomial::Constant(0.0), Polynomial::Constant(1.0));
  auto marginal = ClosedLoopPoles(integrator, zero);
  ASSERT_TRUE(marginal.ok());
  EXPECT_FALSE(AllPolesStable(*marginal));
}

TEST(DiagnoseLoop, AControllerThatDoesNotStabiliseTheLoopIsRefused) {
  const json measured = Series(LoopLog(LinkPlant(), kGain, 0.0, 2));
  // -1: characteristic polynomial s^2 + 17.93 s - 9.66, a root at +0.52.
  ExpectInvalid({{"nominal", Link()}, {"loop", Loop(-1.0)}, {"measured", measured}},
                "$.loop.controller", "does not stabilise the nominal loop");
  // An integrator under a lagged high gain: 1/(s (s+1)) with 50 / (0.1 s + 1), unstable.
  const json integrating = {{"type", "transfer_function"},
                            {"num", {1.0}},
                            {"den", {1.0, 1.0, 0.0}},
                            {"inputs", {"u"}},
                            {"outputs", {"y"}}};
  ExpectInvalid({{"nominal", integrating},
                 {"loop", {{"controller", {{"num", {50.0}}, {"den", {0.1, 1.0}}}}, {"measured", "closed_loop"}}},
                 {"measured", measured}},
                "$.loop.controller", "does not stabilise");
}

TEST(DiagnoseLoop, BadLoopFieldsAreNamedByTheirJsonPath) {
  const json measured = Series(LoopLog(LinkPlant(), kGain, 0.0, 2));
  auto with_loop = [&](const json& loop) {
    return json{{"nominal", Link()}, {"loop", loop}, {"measured", measured}};
  };
  ExpectInvalid(with_loop({{"controller", {{"num", {1.0}}, {"den", {1.0}}}}, {"measured", "open"}}),
                "$.loop.measured", "closed_loop");
  ExpectInvalid(with_loop({{"measured", "closed_loop"}}), "$.loop.controller", "");
  ExpectInvalid(with_loop({{"controller", {{"num", {1.0, 0.0}}, {"den", {1.0}}}}, {"measured", "closed_loop"}}),
                "$.loop.controller.num", "proper");
  ExpectInvalid(with_loop({{"controller", {{"num", {1.0}}, {"den", {0.0}}}}, {"measured", "closed_loop"}}),
                "$.loop.controller.den", "zero");
  ExpectInvalid(with_loop({{"controller", {{"matrix", {{{{"num", {1.0}}, {"den", {1.0}}}, {{"num", {1.0}}, {"den", {1.0}}}}}}}},
                           {"measured", "closed_loop"}}),
                "$.loop.controller", "1 x 1");
  ExpectInvalid(with_loop({{"controller", {{"num", {1.0}}, {"den", {1.0}}}}, {"measured", "closed_loop"}, {"gain", 2}}),
                "$.loop.gain", "");
  ExpectInvalid(with_loop({{"controller", {{"num", {1.0}}, {"den", {1.0}}}}, {"measured", "plant"},
                           {"references", {"r"}}}),
                "$.loop.references", "closed_loop");
  // A controller whose realisation overflows.
  ExpectInvalid(with_loop({{"controller", {{"num", {1e308}}, {"den", {1e-308}}}}, {"measured", "closed_loop"}}),
                "$.loop.controller", "not finite");
  // A MIMO loop's references are distinct.
  const json two_by_two = {{"type", "transfer_function"},
                           {"matrix", {{{{"num", {1.0}}, {"den", {1.0, 1.0}}}, {{"num", {0.0}}, {"den", {1.0}}}},
                                       {{{"num", {0.0}}, {"den", {1.0}}}, {{"num", {1.0}}, {"den", {1.0, 1.0}}}}}}};
  const json diagonal = {{"matrix", {{{{"num", {1.0}}, {"den", {1.0}}}, {{"num", {0.0}}, {"den", {1.0}}}},
                                     {{{"num", {0.0}}, {"den", {1.0}}}, {{"num", {1.0}}, {"den", {1.0}}}}}}};
  ExpectInvalid({{"nominal", two_by_two},
                 {"loop", {{"controller", diagonal}, {"measured", "closed_loop"}, {"references", {"r", "r"}}}},
                 {"measured", measured}},
                "$.loop.references[1]", "repeats references[0]");
  // The data's input must be the loop's reference.
  json plant_named = measured;
  plant_named["inputs"] = {"u"};
  ExpectInvalid({{"nominal", Link()}, {"loop", Loop(kGain)}, {"measured", plant_named}},
                "$.measured.inputs[0]", "references");
  // A nominal known by its frequency response only: no closed-loop poles to decide with.
  const json stewart = json::parse(R"({"type": "stewart_dido", "J12": -0.008, "legs": [
      {"B": 0.004, "J": 0.011, "KT": 1.3, "KV": 1.0, "Kc": 500.0, "Ke": 0.23, "Kf": 1.0,
       "Ks": 0.3, "L": 0.034, "R": 13.1},
      {"B": 0.004, "J": 0.012, "KT": 1.3, "KV": 1.0, "Kc": 500.0, "Ke": 0.23, "Kf": 1.0,
       "Ks": 0.3, "L": 0.034, "R": 13.1}]})");
  ExpectInvalid({{"nominal", stewart}, {"loop", Loop(1.0)}, {"measured", measured}}, "$.loop",
                "needs a transfer_function nominal");
}

TEST(DiagnoseLoop, PlantDataUnderAStabilisingControllerAreDiagnosedAsThePlants) {
  // measured = "plant": the data are u -> y of the plant itself (here logged open loop, with a
  // 6 ms input delay); the controller is checked and reported, the model is not closed.
  constexpr double kDelay = 0.006;
  const Multisine ms = Multisine::Random(OddLines(1, 159), kPeriod * kT, 6);
  Log log;
  log.r = ms.Sample(kT, 5 * kPeriod);
  log.y = LinkPlant().Simulate([&](double t) { return t < kDelay ? 0.0 : ms(t - kDelay); }, kT,
                               5 * kPeriod, kSubsteps);
  log.y += WhiteNoise(log.y.size(), 1e-3 * std::sqrt(log.y.squaredNorm() / log.y.size()), 106);
  json request = {{"nominal", Link()},
                  {"loop", {{"controller", {{"num", {kGain}}, {"den", {1.0}}}}, {"measured", "plant"}}},
                  {"measured", Series(log)}};
  request["measured"]["inputs"] = {"u"};
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->at("loop").at("measured"), "plant");
  EXPECT_EQ(result->at("inputs"), json({"u"}));
  const json& verdict = result->at("verdict");
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  EXPECT_EQ(verdict.at("effects")[0].at("effect"), "delay");
  ExpectParameter(verdict.at("effects")[0], "delay", kDelay);
}

// The time-domain check simulates the closed loops (nominal and with the fitted mode) on a
// reference the estimate never saw; the test's own RK4 of the two loops is the second method.
TEST(DiagnoseLoop, TheTimeDomainCheckSimulatesTheClosedLoops) {
  constexpr double kW = 40.0;
  constexpr double kZeta = 0.1;
  const Log validation = LoopLog(LinkWithMode(kW, kZeta), kGain, 0.0, 9);
  json request = {{"nominal", Link()},
                  {"loop", Loop(kGain)},
                  {"measured", Series(LoopLog(LinkWithMode(kW, kZeta), kGain, 0.0, 4))},
                  {"validation", Series(validation)}};
  auto result = RunDiagnoseRequest(request, RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const json& mode = result->at("verdict").at("effects")[0];
  ASSERT_EQ(mode.at("effect"), "resonance");
  const double w = mode.at("parameters")[0].at("value");
  const double zeta = mode.at("parameters")[1].at("value");
  const json& y = result->at("time_domain_check").at("experiments")[0].at("outputs")[0];
  const Multisine ms = Multisine::Random(OddLines(1, 159), kPeriod * kT, 9);
  const double before = TailFit(validation.y, SimulateLoop(LinkPlant(), kGain, 0.0, ms, 5 * kPeriod), 3 * kPeriod);
  const double after =
      TailFit(validation.y, SimulateLoop(LinkWithMode(w, zeta), kGain, 0.0, ms, 5 * kPeriod), 3 * kPeriod);
  std::cout << "NRMSE nominal " << y.at("nrmse_nominal_pct") << " (RK4 " << before
            << "), augmented " << y.at("nrmse_augmented_pct") << " (RK4 " << after << ")\n";
  EXPECT_NEAR(y.at("nrmse_nominal_pct").get<double>(), before, 0.05);
  EXPECT_NEAR(y.at("nrmse_augmented_pct").get<double>(), after, 0.05);
  EXPECT_GT(after, 99.0);
  EXPECT_LT(before, after - 5.0);
}

// Closed-loop frequency responses in closed form: T = L (I + L)^-1, L = P C, at 40 frequencies,
// 3 repeats with complex Gaussian noise of `noise` relative to |T| per entry.
json ClosedLoopFrd(const std::function<Eigen::MatrixXcd(double)>& plant, const Eigen::MatrixXcd& controller,
                   const std::vector<std::string>& references, const std::vector<std::string>& outputs,
                   double noise, uint64_t seed) {
  FrequencyResponseData data;
  data.inputs = references;
  data.outputs = outputs;
  for (int i = 0; i < 40; ++i) data.frequencies_rad_s.push_back(0.5 * std::pow(400.0, i / 39.0));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int k = 0; k < 3; ++k) {
    FrdExperiment e;
    e.id = "repeat" + std::to_string(k);
    for (double w : data.frequencies_rad_s) {
      const Eigen::MatrixXcd l = plant(w) * controller;
      const Eigen::MatrixXcd identity = Eigen::MatrixXcd::Identity(l.rows(), l.cols());
      Eigen::MatrixXcd t = (identity + l).partialPivLu().solve(l);
      for (Eigen::Index r = 0; r < t.rows(); ++r) {
        for (Eigen::Index c = 0; c < t.cols(); ++c) {
          t(r, c) += noise * std::abs(t(r, c)) * std::complex<double>(normal(rng), normal(rng));
        }
      }
      e.response.push_back(t);
    }
    data.experiments.push_back(e);
  }
  return io::WriteFrd(data);
}

TEST(DiagnoseLoop, AMimoLoopFindsTheDelayOfOneDrive) {
  // P = [2/(s+1) 0.5/(s+2); 0.3/(s+3) 1/(s+1)] under C = diag(3, 2); a 20 ms delay in drive u1.
  auto plant = [](double w, double delay) {
    const std::complex<double> s(0.0, w);
    Eigen::MatrixXcd p(2, 2);
    p << 2.0 / (s + 1.0), 0.5 / (s + 2.0), 0.3 / (s + 3.0), 1.0 / (s + 1.0);
    p.col(0) *= std::exp(-s * delay);
    return p;
  };
  Eigen::MatrixXcd controller = Eigen::MatrixXcd::Zero(2, 2);
  controller(0, 0) = 3.0;
  controller(1, 1) = 2.0;
  auto tf = [](std::vector<double> num, std::vector<double> den) {
    return json{{"num", num}, {"den", den}};
  };
  const json nominal = {{"type", "transfer_function"},
                        {"matrix", {{tf({2.0}, {1.0, 1.0}), tf({0.5}, {1.0, 2.0})},
                                    {tf({0.3}, {1.0, 3.0}), tf({1.0}, {1.0, 1.0})}}}};
  const json loop = {{"controller", {{"matrix", {{tf({3.0}, {1.0}), tf({0.0}, {1.0})},
                                                 {tf({0.0}, {1.0}), tf({2.0}, {1.0})}}}}},
                     {"measured", "closed_loop"}};
  const json measured = ClosedLoopFrd([&](double w) { return plant(w, 0.02); }, controller,
                                      {"r_y1", "r_y2"}, {"y1", "y2"}, 0.005, 11);
  auto result = RunDiagnoseRequest({{"nominal", nominal}, {"loop", loop}, {"measured", measured}},
                                   RunControl{});
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->at("inputs"), json({"r_y1", "r_y2"}));
  EXPECT_EQ(result->at("loop").at("plant_inputs"), json({"u1", "u2"}));
  const json& verdict = result->at("verdict");
  std::cout << "verdict: " << verdict.at("status") << " " << verdict.at("effects").dump() << "\n";
  EXPECT_EQ(verdict.at("status"), "explained") << verdict.dump(1);
  ASSERT_EQ(verdict.at("effects").size(), 1u) << verdict.dump(1);
  EXPECT_EQ(verdict.at("effects")[0].at("effect"), "delay");
  EXPECT_EQ(verdict.at("effects")[0].at("where"), "input u1");
  ExpectParameter(verdict.at("effects")[0], "delay", 0.02);
}

// The model set is carried through the loop: a plant 3 % above the nominal lies inside a
// stated 5 % (no gap) but not inside 2 %, and without a set the gain is found with its
// open-loop value.
TEST(DiagnoseLoop, TheModelSetIsCarriedThroughTheLoop) {
  auto link = [](double w) {
    const std::complex<double> s(0.0, w);
    return Eigen::MatrixXcd::Constant(1, 1, 1.03 * 28.98 / (s * s + 17.93 * s + 19.32));
  };
  const json measured =
      ClosedLoopFrd(link, Eigen::MatrixXcd::Constant(1, 1, kGain), {"r"}, {"y"}, 0.002, 12);
  json request = {{"nominal", Link()}, {"loop", Loop(kGain)}, {"measured", measured}};
  const json without = Verdict(request);
  ASSERT_EQ(without.at("effects").size(), 1u) << without.dump(1);
  EXPECT_EQ(without.at("effects")[0].at("effect"), "gain_error");
  ExpectParameter(without.at("effects")[0], "gain_factor", 1.03);
  request["uncertainty"] = {{"relative", 0.05}};
  EXPECT_EQ(Verdict(request).at("status"), "none");
  // A 2 % set does not hold a 3 % plant: above crossover T ~ P C, the excess is 1 % of |T|,
  // 5 noise sigmas.
  request["uncertainty"] = {{"relative", 0.02}};
  EXPECT_NE(Verdict(request).at("status"), "none");
}

// Closed-loop data fix P C only: the Quanser example with kp = 2 and P halved gives the same
// effects and parameters as with kp = 1 (the assumed gain decides nothing the README reports).
TEST(DiagnoseLoop, TheQuanserDiagnosisDoesNotDependOnTheAssumedGain) {
  const std::string root = RDESIGN_SOURCE_DIR;
  auto request = io::ReadJsonFile(root + "/examples/diagnose_quanser_flexlink.request.json");
  ASSERT_TRUE(request.ok());
  (*request)["measured"]["file"] = root + "/examples/data/quanser_flexlink_frd_2025-04-11.csv";
  ASSERT_EQ((*request)["loop"]["controller"]["num"], json({1.0}));
  json doubled = *request;
  doubled["loop"]["controller"]["num"] = {2.0};
  doubled["nominal"]["num"] = {(*request)["nominal"]["num"][0].get<double>() / 2.0};
  auto one = RunDiagnoseRequest(*request, RunControl{});
  auto two = RunDiagnoseRequest(doubled, RunControl{});
  ASSERT_TRUE(one.ok() && two.ok());
  const json& a = one->at("verdict");
  const json& b = two->at("verdict");
  EXPECT_EQ(a.at("status"), b.at("status"));
  ASSERT_FALSE(a.at("effects").empty());
  ASSERT_EQ(a.at("effects").size(), b.at("effects").size());
  for (size_t e = 0; e < a.at("effects").size(); ++e) {
    EXPECT_EQ(a["effects"][e]["effect"], b["effects"][e]["effect"]);
    for (size_t k = 0; k < a["effects"][e]["parameters"].size(); ++k) {
      const double x = a["effects"][e]["parameters"][k]["value"];
      const double y = b["effects"][e]["parameters"][k]["value"];
      EXPECT_NEAR(x, y, 1e-6 * std::abs(x)) << a["effects"][e]["parameters"][k].dump();
    }
  }
  EXPECT_NEAR(a.at("shrink_pct").get<double>(), b.at("shrink_pct").get<double>(), 1e-6);
}

}  // namespace
}  // namespace rdesign::diagnosis
