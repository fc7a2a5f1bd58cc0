// The effects a case can carry, where each can sit on each plant, and how each is drawn: the
// physical model, its size inside the ranges fixed in README.md, and its label.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "case_model.h"
#include "chain_effects.h"
#include "rng.h"

namespace physical_suite {

enum class Side { kInput, kOutput, kBetweenInputs, kBetweenOutputs, kMode3, kTipMass };

struct Placement {
  std::string variant;
  Side side = Side::kInput;
  int channel = -1;  // -1: every channel on that side
};

// The library effects that have a physical meaning on a plant.
std::vector<std::string> LibraryEffects(PlantKind kind);
// Every physically meaningful placement (location and physical variant) of an effect.
std::vector<Placement> Placements(const std::string& effect, PlantKind kind);
// Effects outside the library, per plant.
std::vector<Placement> NotExplainablePlacements(PlantKind kind);
bool IsAmplitudeDependent(const std::string& effect, const Placement& at);

// Draws the physical parameters of a library effect at a placement and returns it with its
// label. The plant's amplitudes must already be set.
Effect DrawEffect(const std::string& effect, const Placement& at, const PlantInstance& plant, Rng& rng);
// The same for an effect outside the library (name "not_explainable", physics = description).
Effect DrawNotExplainable(const Placement& at, const PlantInstance& plant, Rng& rng);

namespace detail {  // shared by the effect files
std::string Format(const char* fmt, ...);
std::vector<int> Channels(size_t count, int channel);
std::string Where(const PlantInstance& p, Side side, int channel);
Eigen::VectorXd Unit(int n, int k);
// The side (input or output chain) and channels a chain effect acts on.
struct Target {
  bool input;
  std::vector<int> channels;
};
Target TargetOf(const Placement& at, const PlantInstance& p);
// Appends a block to the input or output chain.
std::function<void(RigBuilder&)> AppendBlock(bool input, std::shared_ptr<ChainBlock> block);
struct DriveSide {
  double inertia, motor_inertia, viscous;
  bool sensor_on_motor;
};
// The inertia input c's drive turns, a motor share to split off, the drive's own viscous
// damping and whether its angle sensor sits on the motor.
DriveSide SplitDriveSide(const PlantInstance& p, int c, Rng& rng);
}  // namespace detail

}  // namespace physical_suite
