// The two-input two-output (DIDO) subsystem of one leg pair of an electrical Stewart platform
// (Fu, Yao, Han 2009; math-notes A.1), and reproducible perturbed copies of it.
//
// Per leg i, with Kcs = Kc Ks and Rt = R + Kcs Kf:
//   g_i    = k_i / (s^2 + a_1i s + a_2i),  k_i = Kcs KT / (J_i L),
//   a_1i   = B / J_i + Rt / L,              a_2i = (Ke KT + B Rt) / (J_i L),
//   g_2i   = (J12 / Kcs) (L / KT s^2 + Rt / KT s)   (the coupling seen by leg i, its own
//                                                     electrical parameters),
//   speed  w = G0 KV u,  G0 = (I + G1 G2)^-1 G1,  G1 = diag(g_1, g_2),  G2 = [[0, g_21], [g_22,
//   0]], angle  theta = P u,  P = (1/s) G0 diag(KV_1, KV_2).
//
// Everything here is a pure function of const data: concurrent callers share nothing mutable.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "rdesign/core/status.h"
#include "rdesign/core/transfer_function.h"

namespace rdesign::stewart {

// SI units, at the motor shaft.
struct LegParameters {
  double KT = 0.0;  // torque constant [N m / A]
  double L = 0.0;   // armature inductance [H]
  double R = 0.0;   // armature resistance [ohm]
  double Ke = 0.0;  // back-EMF constant [V s / rad]
  double Kc = 0.0;  // current-regulator proportional gain
  double Ks = 0.0;  // inverter gain
  double Kf = 0.0;  // current feedback gain
  double KV = 0.0;  // power-amplifier gain
  double B = 0.0;   // viscous friction [N m s / rad]
  double J = 0.0;   // equivalent inertia of this leg [kg m^2]
};

// The names of the leg parameters, in the order of LegParameters (also the JSON keys).
const std::array<std::string_view, 10>& LegParameterNames();
// Access by index into LegParameterNames().
double& LegParameter(LegParameters& leg, int index);
double LegParameter(const LegParameters& leg, int index);

struct DidoPlant {
  std::array<LegParameters, 2> legs;
  // Inertial coupling between the two legs (may be negative; J12^2 < J_1 J_2 is required).
  double J12 = 0.0;

  // OK, or INVALID_ARGUMENT naming the parameter ("legs[1].J") when one is not finite, a
  // parameter that must be positive is not (all but B, which may be 0, and J12), or the inertia
  // matrix [[J_1, J12], [J12, J_2]] is not positive definite. Paths are relative to the plant.
  Status Validate() const;
};

// The paper's example (Sec. 5, read as math-notes A.1): KT=1.3, L=0.034, R=13.1, Ke=0.23,
// Kc=500, Ks=0.3, Kf=1, KV=1, B=0.004 on both legs; J_1=0.011, J12=-0.008, J_2=0.012.
DidoPlant PaperExamplePlant();

// The second-order speed response g_i of one leg (coupling excluded).
TransferFunction LegSpeedTransfer(const LegParameters& leg);
// The coupling polynomial g_2i (improper: a polynomial in s over 1) acting on the other leg.
TransferFunction LegCouplingTransfer(const LegParameters& leg, double J12);

// G0(jw): speed per unit amplifier input, 2x2, by complex arithmetic at s = jw.
Eigen::Matrix2cd SpeedResponse(const DidoPlant& plant, double omega_rad_s);

// G0(s)^-1 = G1^-1 + G2 has no denominator: it is the matrix polynomial Q0 + Q1 s + Q2 s^2 with
// real 2x2 coefficients,
//   Q = [[(s^2 + a_11 s + a_21) / k_1, g_21(s)], [g_22(s), (s^2 + a_12 s + a_22) / k_2]].
// So the inverse plant is evaluated without divisions, and its variation over a frequency
// interval is bounded in closed form (the proof that W_c covers its target uses this).
struct InverseSpeedPolynomial {
  Eigen::Matrix2d q0 = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d q1 = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d q2 = Eigen::Matrix2d::Zero();
  // Q(jw) = (Q0 - w^2 Q2) + j w Q1.
  Eigen::Matrix2cd At(double omega_rad_s) const {
    Eigen::Matrix2cd q;
    q.real() = q0 - (omega_rad_s * omega_rad_s) * q2;
    q.imag() = omega_rad_s * q1;
    return q;
  }
};
InverseSpeedPolynomial InverseSpeedResponse(const DidoPlant& plant);
// P(jw) = G0(jw) diag(KV) / (jw): shaft angle [rad] per input [V].
Eigen::Matrix2cd AngleResponse(const DidoPlant& plant, double omega_rad_s);
// AngleResponse at each frequency.
std::vector<Eigen::Matrix2cd> AngleResponse(const DidoPlant& plant,
                                            const std::vector<double>& frequencies_rad_s);

// G0 as rational entries over their common fourth-order denominator.
TransferMatrix SpeedTransferMatrix(const DidoPlant& plant);
// P = G0 diag(KV) / s as a transfer matrix.
TransferMatrix AngleTransferMatrix(const DidoPlant& plant);

enum class Distribution { kUniform, kNormal };
std::string_view DistributionName(Distribution distribution);

// Relative spreads of the perturbed parameters: X = X0 (1 + delta).
//  - kUniform: delta ~ U(-r, r)  (r in [0, 1)).
//  - kNormal:  delta ~ N(0, r^2) truncated to |delta| <= 3 r by redrawing (r in [0, 1/3)), so
//    that every perturbed parameter keeps its sign.
// Leg parameters are drawn independently per leg; `leg[index]` is the spread of
// LegParameterNames()[index] (the JSON key "J" is the inertia of each leg); J12 has its own.
struct PerturbationSpec {
  std::array<double, 10> leg{};                        // default 0: not perturbed
  double J12 = 0.0;                                    // default 0: not perturbed
  Distribution distribution = Distribution::kUniform;  // default: uniform
  // false (default): each leg draws its own deltas; true: both legs get leg 1's deltas (a
  // symmetric perturbation, one reading of the paper's "5 % random perturbation").
  bool common_legs = false;
  int count = 100;    // number of models, default 100 (>= 1)
  uint64_t seed = 1;  // default 1

  // OK or INVALID_ARGUMENT naming the field ("relative.Ke", "count").
  Status Validate() const;
};

// Model `index` (0-based) of the family: a pure function of (nominal, spec, index). Each model
// has its own random stream derived from (seed, index), so model k is the same whatever `count`
// is, and the numbers do not depend on the C++ library (own generator and transforms).
DidoPlant PerturbedPlant(const DidoPlant& nominal, const PerturbationSpec& spec, int index);
// Models 0 .. spec.count - 1.
std::vector<DidoPlant> SamplePerturbedPlants(const DidoPlant& nominal,
                                             const PerturbationSpec& spec);

}  // namespace rdesign::stewart
