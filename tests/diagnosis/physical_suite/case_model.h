// What a case is made of: a plant instance (the truth inside its stated set, the nominal and
// its uncertainty as the user writes them, the frequency grid), effects (each a physical
// change of the rig plus its label), and the rig they build together.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "plants.h"
#include "rig.h"
#include "rng.h"

namespace physical_suite {

enum class PlantKind { kMotorPosition, kMotorVelocity, kServoPosition, kStewart, kArm };
std::string PlantName(PlantKind kind);
bool IsSiso(PlantKind kind);

struct PlantInstance {
  PlantKind kind = PlantKind::kMotorPosition;
  std::vector<std::string> inputs, outputs;
  DcDrive drive_nominal, drive_truth;
  StewartPair stewart_nominal, stewart_truth;
  ArmParameters arm_nominal, arm_truth;
  Eigen::VectorXd arm_nominal_modes;  // elastic natural frequencies of the nominal arm (FE)
  nlohmann::json nominal, uncertainty;
  std::vector<double> w;            // rad/s, log-spaced
  double amplitude = 1.0;           // the (smaller) excitation amplitude, input units
  std::vector<double> amplitudes;   // every stated amplitude, ascending (amplitude first)
  double w_min() const { return w.front(); }
  double w_max() const { return w.back(); }
  double w_centre() const { return std::sqrt(w.front() * w.back()); }
  // Static shaft torque per unit input, per input (for friction levels in input units).
  std::vector<double> torque_per_input;
};

// The rig under construction, with the bookkeeping effects need.
struct RigBuilder {
  const PlantInstance* plant = nullptr;
  ArmParameters arm;              // the truth arm (a payload effect changes it first)
  Rig rig;
  std::vector<int> drive_dof;     // per input: the dof the drive's torque acts on
  std::vector<int> sensor_dof;    // per output (-1: a combination of dofs)
};

// Build order: plant parameters, structure (splits, joints), friction, input chain
// (crosstalk, gain, drive dynamics, delays), output chain (sensor dynamics, gain, crosstalk,
// delays), the digital measurement.
enum class Stage {
  kPlantParameters = 0, kStructure = 10, kTorqueCoupling = 15, kFriction = 20, kInputCrosstalk = 30, kInputGain = 31,
  kInputDynamics = 32, kInputDelay = 33, kOutputDynamics = 40, kOutputGain = 41,
  kOutputCrosstalk = 42, kOutputDelay = 43, kMeasurement = 50
};

struct LabelParameter {
  std::string name;
  double value = 0.0;
  bool exact = false;
};

struct Effect {
  std::string name;  // a library effect name, or "not_explainable"
  std::string where, variant, physics;
  std::vector<LabelParameter> parameters;
  Stage stage = Stage::kStructure;
  bool amplitude_dependent = false;  // needs two amplitudes (friction, backlash, slew, joint)
  bool time_domain = false;          // adds a nonlinear element or block
  bool digital = false;              // a digital measurement (linear rigs only)
  std::function<void(RigBuilder&)> apply;
  nlohmann::json Label() const;
};

// The truth rig of a plant with the given effects (applied in stage order).
Rig BuildRig(const PlantInstance& plant, const std::vector<Effect>& effects);
// The truth arm after the effects that change plant parameters (a payload).
ArmParameters TruthArm(const PlantInstance& plant, const std::vector<Effect>& effects);

}  // namespace physical_suite
