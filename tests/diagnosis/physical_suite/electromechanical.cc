#include "electromechanical.h"

namespace physical_suite {

ElectroMechanical ElectroMechanical::Zero(int n, int ne, int m, int p) {
  ElectroMechanical r;
  r.M = Eigen::MatrixXd::Zero(n, n);
  r.C = Eigen::MatrixXd::Zero(n, n);
  r.K = Eigen::MatrixXd::Zero(n, n);
  r.force_input = Eigen::MatrixXd::Zero(n, m);
  r.inductance = Eigen::VectorXd::Zero(ne);
  r.resistance = Eigen::VectorXd::Zero(ne);
  r.back_emf = Eigen::MatrixXd::Zero(ne, n);
  r.voltage_input = Eigen::MatrixXd::Zero(ne, m);
  r.torque_per_current = Eigen::MatrixXd::Zero(n, ne);
  r.position_output = Eigen::MatrixXd::Zero(p, n);
  r.velocity_output = Eigen::MatrixXd::Zero(p, n);
  return r;
}

StateSpace ElectroMechanical::ToStateSpace() const {
  const int n = dofs(), ne = circuits(), m = inputs(), p = outputs();
  const Eigen::MatrixXd Minv = M.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
  StateSpace ss;
  ss.A = Eigen::MatrixXd::Zero(2 * n + ne, 2 * n + ne);
  ss.B = Eigen::MatrixXd::Zero(2 * n + ne, m);
  ss.C = Eigen::MatrixXd::Zero(p, 2 * n + ne);
  ss.D = Eigen::MatrixXd::Zero(p, m);
  ss.A.block(0, n, n, n) = Eigen::MatrixXd::Identity(n, n);
  ss.A.block(n, 0, n, n) = -Minv * K;
  ss.A.block(n, n, n, n) = -Minv * C;
  ss.B.block(n, 0, n, m) = Minv * force_input;
  if (ne > 0) {
    const Eigen::VectorXd Linv = inductance.cwiseInverse();
    ss.A.block(n, 2 * n, n, ne) = Minv * torque_per_current;
    ss.A.block(2 * n, n, ne, n) = -(Linv.asDiagonal() * back_emf);
    ss.A.block(2 * n, 2 * n, ne, ne) = Eigen::MatrixXd((-Linv.cwiseProduct(resistance)).asDiagonal());
    ss.B.block(2 * n, 0, ne, m) = Linv.asDiagonal() * voltage_input;
  }
  ss.C.block(0, 0, p, n) = position_output;
  ss.C.block(0, n, p, n) = velocity_output;
  return ss;
}

Eigen::MatrixXcd ElectroMechanical::Response(double w) const {
  const Complex jw(0.0, w);
  Eigen::MatrixXcd dynamic = K.cast<Complex>() - w * w * M.cast<Complex>() + jw * C.cast<Complex>();
  Eigen::MatrixXcd drive = force_input.cast<Complex>();
  if (circuits() > 0) {
    // i = (jw L + R)^-1 (V u - jw Ke q)
    const Eigen::VectorXcd admittance =
        (jw * inductance.cast<Complex>() + resistance.cast<Complex>()).cwiseInverse();
    const Eigen::MatrixXcd T_Y = torque_per_current.cast<Complex>() * admittance.asDiagonal();
    dynamic += jw * T_Y * back_emf.cast<Complex>();
    drive += T_Y * voltage_input.cast<Complex>();
  }
  const Eigen::MatrixXcd q = dynamic.partialPivLu().solve(drive);
  return (position_output.cast<Complex>() + jw * velocity_output.cast<Complex>()) * q;
}

namespace {
Eigen::MatrixXd Grow(const Eigen::MatrixXd& m, int rows, int cols) {
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(rows, cols);
  g.topLeftCorner(m.rows(), m.cols()) = m;
  return g;
}
}  // namespace

int ElectroMechanical::AddDof() {
  const int n = dofs() + 1;
  M = Grow(M, n, n);
  C = Grow(C, n, n);
  K = Grow(K, n, n);
  force_input = Grow(force_input, n, inputs());
  back_emf = Grow(back_emf, circuits(), n);
  torque_per_current = Grow(torque_per_current, n, circuits());
  position_output = Grow(position_output, outputs(), n);
  velocity_output = Grow(velocity_output, outputs(), n);
  return n - 1;
}

Port MakePort(const ElectroMechanical& rig, const Eigen::VectorXd& direction) {
  const int n = rig.dofs(), ne = rig.circuits();
  Port port;
  port.force_column = Eigen::VectorXd::Zero(2 * n + ne);
  const Eigen::VectorXd Minv_d = rig.M.ldlt().solve(direction);
  port.force_column.segment(n, n) = Minv_d;
  port.projection = Eigen::VectorXd::Zero(2 * n + ne);
  port.projection.segment(0, n) = Minv_d / direction.dot(Minv_d);
  port.position_row = Eigen::RowVectorXd::Zero(2 * n + ne);
  port.velocity_row = Eigen::RowVectorXd::Zero(2 * n + ne);
  port.position_row.segment(0, n) = direction.transpose();
  port.velocity_row.segment(n, n) = direction.transpose();
  return port;
}

int SplitMotor(ElectroMechanical& rig, int load_dof, double motor_inertia, double motor_viscous,
               bool sensor_on_motor) {
  const int motor = rig.AddDof();
  rig.M(load_dof, load_dof) -= motor_inertia;
  rig.M(motor, motor) = motor_inertia;
  rig.force_input.row(motor) = rig.force_input.row(load_dof);
  rig.force_input.row(load_dof).setZero();
  rig.torque_per_current.row(motor) = rig.torque_per_current.row(load_dof);
  rig.torque_per_current.row(load_dof).setZero();
  rig.back_emf.col(motor) = rig.back_emf.col(load_dof);
  rig.back_emf.col(load_dof).setZero();
  rig.C(motor, motor) = motor_viscous;
  rig.C(load_dof, load_dof) -= motor_viscous;
  if (sensor_on_motor) {
    rig.position_output.col(motor) = rig.position_output.col(load_dof);
    rig.position_output.col(load_dof).setZero();
    rig.velocity_output.col(motor) = rig.velocity_output.col(load_dof);
    rig.velocity_output.col(load_dof).setZero();
  }
  return motor;
}

void Connect(ElectroMechanical& rig, int a, int b, double stiffness, double damping) {
  rig.K(a, a) += stiffness;
  rig.K(b, b) += stiffness;
  rig.K(a, b) -= stiffness;
  rig.K(b, a) -= stiffness;
  rig.C(a, a) += damping;
  rig.C(b, b) += damping;
  rig.C(a, b) -= damping;
  rig.C(b, a) -= damping;
}

}  // namespace physical_suite

