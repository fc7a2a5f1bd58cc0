// Draws the suite's plant instances: the nominal a user writes with its stated uncertainty,
// a truth slightly off the nominal inside that set, the frequency grid and the amplitudes.
#pragma once

#include <vector>

#include <Eigen/Dense>

#include "case_model.h"
#include "rng.h"

namespace physical_suite {

// band_with_mode3: for the arm, whether the grid reaches past its third mode (a truncated-mode
// case); otherwise the grid ends well below it.
PlantInstance DrawPlant(PlantKind kind, bool band_with_mode3, Rng& rng);

// The nominal response and the largest deviation of the stated model set from it (the
// suite's own reading of the set, for the visibility rules): transfer_function r |N|; Stewart:
// 24 draws of the perturbation spec; arm: the payload grid x {EI_lo, EI_hi}. The arm nominal
// is the hub with `modes` clamped-beam modes (the FE beam projected on them), as a user's
// modes = 2 model has.
struct ModelSet {
  std::vector<Eigen::MatrixXcd> nominal;
  std::vector<Eigen::MatrixXd> allowance;
};
ModelSet NominalModelSet(const PlantInstance& plant, Rng& rng);

// The arm reduced to the hub and its first `modes` clamped (fixed-hub) beam modes, with the
// stated damping ratio on each of the reduced system's elastic modes.
ElectroMechanical ReducedArm(const ArmParameters& p, int modes);

// Amplitude of the drive angle (at the dof the input drives) for input j alone at amplitude
// a and frequency w, from the truth rigid plant.
double DriveAngleAmplitude(const PlantInstance& plant, int input, double a, double w);

// Log-spaced grid.
std::vector<double> LogGrid(double lo, double hi, int count);

}  // namespace physical_suite
