// Time-domain simulation of the closed loop: the arm with more modes than the design uses
// (spillover), the trigonometric gravity term of arm::ArmModel, the designed switching function
// (2.2) and a sliding-mode law T = T_eq - m_eff0 K(x) sat(s / Phi).
//
//   T_eq   from the nominal r-mode model: the torque that makes s' = 0 if the plant were nominal;
//   K(x)   = 1.2 (max_corners |N_c(x) - N_0(x)| + max_corners |m_eff,c - m_eff,0| |v1'|)/m_eff0
//            + reaching_rate, over the corners of the payload/EI box (the parameter bounds);
//   Phi    = K(x0) / boundary_layer_bandwidth: the layer is thicker when the bounds are wider.
//
// The controller measures theta, theta' and r modal coordinates: by default the deflection
// projected on the nominal mode shapes (the extra modes leak into them: spillover), or the
// plant's own first r coordinates (SimulationOptions::nominal_shape_filter).
#pragma once

#include <limits>
#include <vector>

#include "rdesign/arm/flexible_arm.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/placement/sliding_mode.h"

namespace rdesign::placement {

struct SimulationOptions {
  double duration = 6.0;                       // [s], default 6
  double time_step = 0.0;                      // [s]; 0: automatic (see simulation.cc), default 0
  int extra_modes = 2;                         // plant modes beyond the design's r, default 2
  double theta_initial = -0.7853981633974483;  // [rad], default -pi/4
  double theta_target = 0.0;                   // [rad], default 0 (horizontal)
  // The plant's payload; NaN: the nominal tip mass. Default NaN.
  double plant_tip_mass = std::numeric_limits<double>::quiet_NaN();
  double reaching_rate = 1.0;  // eta in K(x) [rad/s^2], default 1
  // Bandwidth of s inside the boundary layer [rad/s]; 0: 2 x the largest designed-pole
  // modulus. Default 0.
  double boundary_layer_bandwidth = 0.0;
  // Gravity on the plant's modes: true (default) the Euler-Bernoulli beam's own,
  // g (rho_a int phi_j + m phi_j(l)) cos(theta); false the paper's M_j B_j (g/l) cos(theta).
  // The controller always uses the paper's (its design model).
  bool distributed_gravity = true;
  // The controller's modal coordinates: true (default) the deflection projected on the nominal
  // payload's mode shapes (a real modal filter); false the plant's own first r modal
  // coordinates (a filter that knows the payload, as the paper assumes).
  bool nominal_shape_filter = true;
  int output_points = 600;      // samples in the returned traces, default 600
  double settling_band = 0.02;  // fraction of |target - initial|, default 2 %
  Status Validate() const;
};

struct SimulationResult {
  Status status = InternalError("simulation not run");
  std::vector<double> time, theta, tip_deflection, s, torque;
  // Settling and overshoot refer to the tip angle theta + w(l)/l (what v2 integrates).
  double settling_time = 0.0;  // [s]; last exit from the settling band
  bool settled = false;
  double overshoot_percent = 0.0;       // tip angle beyond the target, % of the step
  double residual_tip_vibration = 0.0;  // [m] max |w - mean(w)| over the last 20 % of time
  double final_tip_angle_error = 0.0;   // [rad] theta + w(l)/l - target at the end
  double max_abs_torque = 0.0;          // [N m]
  double rms_torque = 0.0;              // [N m]
  double control_energy = 0.0;          // int T^2 dt [N^2 m^2 s]
  double max_abs_s = 0.0;
  double boundary_layer = 0.0;  // Phi
  double time_step = 0.0;       // used
  int plant_modes = 0;
  double plant_tip_mass = 0.0;
  bool is_success() const { return status.ok(); }
};

// `design_modal` is the nominal modal data the coefficients were designed for (r modes);
// `nominal` the physical arm, `uncertainty` its parameter box (used to size K).
SimulationResult SimulateClosedLoop(const arm::ArmParameters& nominal,
                                    const arm::ArmUncertainty& uncertainty,
                                    const arm::ModalData& design_modal,
                                    const SwitchingCoefficients& coefficients,
                                    double largest_pole_modulus, const SimulationOptions& options,
                                    const RunControl& control);

}  // namespace rdesign::placement
