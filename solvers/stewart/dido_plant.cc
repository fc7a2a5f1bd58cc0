#include "rdesign/stewart/dido_plant.h"

#include <cmath>
#include <complex>

namespace rdesign::stewart {
namespace {

using Complex = std::complex<double>;

constexpr int kNumLegParameters = 10;
constexpr int kFrictionIndex = 8;

// The coefficients of one leg's model (math-notes A.1).
struct LegCoefficients {
  double k;   // gain of g_i
  double a1;  // s coefficient of g_i's denominator
  double a2;  // constant of g_i's denominator
  double c2;  // s^2 coefficient of the coupling polynomial g_2i
  double c1;  // s coefficient of the coupling polynomial g_2i
};

LegCoefficients Coefficients(const LegParameters& leg, double J12) {
  const double kcs = leg.Kc * leg.Ks;
  const double rt = leg.R + kcs * leg.Kf;
  LegCoefficients c;
  c.k = kcs * leg.KT / (leg.J * leg.L);
  c.a1 = leg.B / leg.J + rt / leg.L;
  c.a2 = (leg.Ke * leg.KT + leg.B * rt) / (leg.J * leg.L);
  c.c2 = J12 / kcs * leg.L / leg.KT;
  c.c1 = J12 / kcs * rt / leg.KT;
  return c;
}

// SplitMix64 (Steele, Lea, Flood 2014): a tiny generator whose output is fully specified, so
// the perturbed models are the same on every platform and standard library.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t state) : state_(state) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in (0, 1): 53 random bits, offset by half a step so 0 never occurs.
  double NextOpenUnit() { return (static_cast<double>(Next() >> 11) + 0.5) * 0x1.0p-53; }

 private:
  uint64_t state_;
};

double DrawDelta(SplitMix64& rng, double spread, Distribution distribution) {
  if (distribution == Distribution::kUniform) {
    const double u = rng.NextOpenUnit();
    return spread * (2.0 * u - 1.0);
  }
  // Box-Muller (one value per pair), redrawn beyond 3 sigma.
  for (;;) {
    const double u1 = rng.NextOpenUnit();
    const double u2 = rng.NextOpenUnit();
    const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
    if (std::abs(z) <= 3.0) return spread * z;
  }
}

}  // namespace

const std::array<std::string_view, 10>& LegParameterNames() {
  static const std::array<std::string_view, 10> names = {"KT", "L",  "R",  "Ke", "Kc",
                                                         "Ks", "Kf", "KV", "B",  "J"};
  return names;
}

double& LegParameter(LegParameters& leg, int index) {
  double* fields[kNumLegParameters] = {&leg.KT, &leg.L,  &leg.R,  &leg.Ke, &leg.Kc,
                                       &leg.Ks, &leg.Kf, &leg.KV, &leg.B,  &leg.J};
  return *fields[index];
}

double LegParameter(const LegParameters& leg, int index) {
  return LegParameter(const_cast<LegParameters&>(leg), index);
}

Status DidoPlant::Validate() const {
  for (int i = 0; i < 2; ++i) {
    for (int p = 0; p < kNumLegParameters; ++p) {
      const double value = LegParameter(legs[i], p);
      const std::string path =
          "legs[" + std::to_string(i) + "]." + std::string(LegParameterNames()[p]);
      if (!std::isfinite(value)) return InvalidArgument(path, "must be a finite number");
      if (p == kFrictionIndex ? value < 0.0 : value <= 0.0) {
        return InvalidArgument(path, p == kFrictionIndex ? "must be >= 0" : "must be > 0");
      }
    }
  }
  if (!std::isfinite(J12)) return InvalidArgument("J12", "must be a finite number");
  if (J12 * J12 >= legs[0].J * legs[1].J) {
    return InvalidArgument("J12",
                           "the inertia matrix [[J_1, J12], [J12, J_2]] must be positive "
                           "definite (J12^2 < J_1 J_2)");
  }
  return Status::Ok();
}

DidoPlant PaperExamplePlant() {
  DidoPlant plant;
  for (auto& leg : plant.legs) {
    leg.KT = 1.3;
    leg.L = 0.034;
    leg.R = 13.1;
    leg.Ke = 0.23;
    leg.Kc = 500.0;
    leg.Ks = 0.3;
    leg.Kf = 1.0;
    leg.KV = 1.0;
    leg.B = 0.004;
  }
  plant.legs[0].J = 0.011;
  plant.legs[1].J = 0.012;
  plant.J12 = -0.008;
  return plant;
}

TransferFunction LegSpeedTransfer(const LegParameters& leg) {
  const LegCoefficients c = Coefficients(leg, 0.0);
  return TransferFunction(Polynomial::Constant(c.k),
                          Polynomial(std::vector<double>{1.0, c.a1, c.a2}));
}

TransferFunction LegCouplingTransfer(const LegParameters& leg, double J12) {
  const LegCoefficients c = Coefficients(leg, J12);
  return TransferFunction(Polynomial(std::vector<double>{c.c2, c.c1, 0.0}),
                          Polynomial::Constant(1.0));
}

Eigen::Matrix2cd SpeedResponse(const DidoPlant& plant, double omega_rad_s) {
  const Complex s(0.0, omega_rad_s);
  const LegCoefficients c1 = Coefficients(plant.legs[0], plant.J12);
  const LegCoefficients c2 = Coefficients(plant.legs[1], plant.J12);
  const Complex g1 = c1.k / (s * s + c1.a1 * s + c1.a2);
  const Complex g3 = c2.k / (s * s + c2.a1 * s + c2.a2);
  const Complex g21 = (c1.c2 * s + c1.c1) * s;
  const Complex g22 = (c2.c2 * s + c2.c1) * s;
  // (I + G1 G2)^-1 G1 with G1 G2 = [[0, g1 g21], [g3 g22, 0]].
  const Complex det = 1.0 - g1 * g21 * g3 * g22;
  Eigen::Matrix2cd g0;
  g0(0, 0) = g1 / det;
  g0(0, 1) = -g1 * g21 * g3 / det;
  g0(1, 0) = -g3 * g22 * g1 / det;
  g0(1, 1) = g3 / det;
  return g0;
}

InverseSpeedPolynomial InverseSpeedResponse(const DidoPlant& plant) {
  const LegCoefficients c1 = Coefficients(plant.legs[0], plant.J12);
  const LegCoefficients c2 = Coefficients(plant.legs[1], plant.J12);
  InverseSpeedPolynomial q;
  q.q0 << c1.a2 / c1.k, 0.0, 0.0, c2.a2 / c2.k;
  q.q1 << c1.a1 / c1.k, c1.c1, c2.c1, c2.a1 / c2.k;
  q.q2 << 1.0 / c1.k, c1.c2, c2.c2, 1.0 / c2.k;
  return q;
}

Eigen::Matrix2cd AngleResponse(const DidoPlant& plant, double omega_rad_s) {
  const Complex inv_s = 1.0 / Complex(0.0, omega_rad_s);
  Eigen::Matrix2cd p = SpeedResponse(plant, omega_rad_s) * inv_s;
  p.col(0) *= plant.legs[0].KV;
  p.col(1) *= plant.legs[1].KV;
  return p;
}

std::vector<Eigen::Matrix2cd> AngleResponse(const DidoPlant& plant,
                                            const std::vector<double>& frequencies_rad_s) {
  std::vector<Eigen::Matrix2cd> out;
  out.reserve(frequencies_rad_s.size());
  for (double w : frequencies_rad_s) out.push_back(AngleResponse(plant, w));
  return out;
}

TransferMatrix SpeedTransferMatrix(const DidoPlant& plant) {
  const LegCoefficients c1 = Coefficients(plant.legs[0], plant.J12);
  const LegCoefficients c2 = Coefficients(plant.legs[1], plant.J12);
  const Polynomial d1(std::vector<double>{1.0, c1.a1, c1.a2});
  const Polynomial d3(std::vector<double>{1.0, c2.a1, c2.a2});
  const Polynomial n21(std::vector<double>{c1.c2, c1.c1, 0.0});
  const Polynomial n22(std::vector<double>{c2.c2, c2.c1, 0.0});
  const double k13 = c1.k * c2.k;
  // G0 = 1/(D1 D3 - k1 k3 N21 N22) [[k1 D3, -k1 k3 N21], [-k1 k3 N22, k3 D1]].
  const Polynomial den = d1 * d3 - n21 * n22 * k13;
  TransferMatrix g0(2, 2);
  g0.at(0, 0) = TransferFunction(d3 * c1.k, den);
  g0.at(0, 1) = TransferFunction(n21 * (-k13), den);
  g0.at(1, 0) = TransferFunction(n22 * (-k13), den);
  g0.at(1, 1) = TransferFunction(d1 * c2.k, den);
  return g0;
}

TransferMatrix AngleTransferMatrix(const DidoPlant& plant) {
  TransferMatrix p = SpeedTransferMatrix(plant);
  for (int r = 0; r < 2; ++r) {
    for (int col = 0; col < 2; ++col) {
      const TransferFunction& g = p.at(r, col);
      p.at(r, col) = TransferFunction(g.num() * plant.legs[col].KV,
                                      g.den() * Polynomial(std::vector<double>{1.0, 0.0}));
    }
  }
  return p;
}

std::string_view DistributionName(Distribution distribution) {
  return distribution == Distribution::kUniform ? "uniform" : "normal";
}

Status PerturbationSpec::Validate() const {
  const double limit = distribution == Distribution::kUniform ? 1.0 : 1.0 / 3.0;
  const std::string rule = distribution == Distribution::kUniform
                               ? "must be in [0, 1) for a uniform distribution"
                               : "must be in [0, 1/3) for a normal distribution (truncated at "
                                 "3 sigma, parameters keep their sign)";
  for (int p = 0; p < kNumLegParameters; ++p) {
    const double r = leg[p];
    if (!std::isfinite(r) || r < 0.0 || r >= limit) {
      return InvalidArgument("relative." + std::string(LegParameterNames()[p]), rule);
    }
  }
  if (!std::isfinite(J12) || J12 < 0.0 || J12 >= limit) {
    return InvalidArgument("relative.J12", rule);
  }
  if (count < 1) return InvalidArgument("count", "must be >= 1");
  return Status::Ok();
}

DidoPlant PerturbedPlant(const DidoPlant& nominal, const PerturbationSpec& spec, int index) {
  // One stream per model: seed and index mixed through SplitMix64's own finaliser.
  SplitMix64 mixer(spec.seed ^ (0xd1b54a32d192ed03ULL * (static_cast<uint64_t>(index) + 1)));
  SplitMix64 rng(mixer.Next());
  DidoPlant model = nominal;
  std::array<double, kNumLegParameters> first_leg{};
  for (int i = 0; i < 2; ++i) {
    for (int p = 0; p < kNumLegParameters; ++p) {
      // Every parameter consumes its draw, perturbed or not, so enabling one spread (or
      // common_legs) does not change the draws of the others.
      double delta = DrawDelta(rng, spec.leg[p], spec.distribution);
      if (i == 0) first_leg[p] = delta;
      if (i == 1 && spec.common_legs) delta = first_leg[p];
      LegParameter(model.legs[i], p) *= 1.0 + delta;
    }
  }
  model.J12 *= 1.0 + DrawDelta(rng, spec.J12, spec.distribution);
  return model;
}

std::vector<DidoPlant> SamplePerturbedPlants(const DidoPlant& nominal,
                                             const PerturbationSpec& spec) {
  std::vector<DidoPlant> models;
  models.reserve(static_cast<size_t>(spec.count));
  for (int k = 0; k < spec.count; ++k) models.push_back(PerturbedPlant(nominal, spec, k));
  return models;
}

}  // namespace rdesign::stewart
