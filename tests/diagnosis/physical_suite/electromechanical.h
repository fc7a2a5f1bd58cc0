// Lumped electromechanical rigs: n mechanical degrees of freedom q with mass, damping and
// stiffness matrices, driven by direct generalised forces and by armature currents whose
// circuits see a back-EMF. The state is x = [q; dq/dt; i].
#pragma once

#include <Eigen/Dense>

#include "linear_system.h"

namespace physical_suite {

struct ElectroMechanical {
  Eigen::MatrixXd M, C, K;          // n x n
  Eigen::MatrixXd force_input;      // n x m: generalised force per unit of each input
  // Armature circuits (ne of them): L di/dt = -R i - back_emf dq/dt + voltage_input u.
  Eigen::VectorXd inductance, resistance;  // ne
  Eigen::MatrixXd back_emf;                // ne x n
  Eigen::MatrixXd voltage_input;           // ne x m
  Eigen::MatrixXd torque_per_current;      // n x ne
  // Outputs y = position_output q + velocity_output dq/dt.
  Eigen::MatrixXd position_output, velocity_output;  // p x n

  int dofs() const { return static_cast<int>(M.rows()); }
  int circuits() const { return static_cast<int>(inductance.size()); }
  int inputs() const { return static_cast<int>(force_input.cols()); }
  int outputs() const { return static_cast<int>(position_output.rows()); }
  int states() const { return 2 * dofs() + circuits(); }

  // An empty rig with n dofs, ne circuits, m inputs and p outputs (all matrices zero).
  static ElectroMechanical Zero(int n, int ne, int m, int p);
  StateSpace ToStateSpace() const;
  // The same response as ToStateSpace().Response(w), solved in second-order form
  // (K - w^2 M + jw C + circuits) q = ... u, an n x n system instead of 2n + ne.
  Eigen::MatrixXcd Response(double w) const;
  // Adds a degree of freedom (its rows and columns zero); returns its index.
  int AddDof();
};

// A collocated port: a generalised force f along direction d (d f enters the equations of
// motion) and the coordinate d^T q it works on (for a friction on dof k, d = e_k; for a gear
// between dofs a and b, d = e_a - e_b).
struct Port {
  Eigen::VectorXd force_column;  // in state-derivative space
  Eigen::RowVectorXd position_row, velocity_row;  // on the state
  // x += projection * delta moves the coordinate by delta (positions only, mass-weighted, so
  // momentum is untouched).
  Eigen::VectorXd projection;
};
Port MakePort(const ElectroMechanical& rig, const Eigen::VectorXd& direction);

// Splits a motor of inertia motor_inertia off dof load_dof: the new dof takes the drive
// (direct force inputs, armature torque and back-EMF) and motor_viscous of the dof's own
// viscous damping (a bearing); the load keeps the rest of the inertia and damping. The two are left unconnected
// (the caller adds a shaft, a gear or a joint). Outputs measured on the motor side move to
// the motor when sensor_on_motor. Returns the motor dof.
int SplitMotor(ElectroMechanical& rig, int load_dof, double motor_inertia, double motor_viscous,
               bool sensor_on_motor);
// A linear spring and damper between dofs a and b.
void Connect(ElectroMechanical& rig, int a, int b, double stiffness, double damping);

}  // namespace physical_suite
