// The motors' torque-speed lines of Actuation.motor_limits (mirrors MotorLines in
// mobman_pin/sim/realism.py): at rate w a motor gives a torque within
// tau_max [clip(-1 - w/w_max), clip(1 - w/w_max)] (clip to [-1, 1]); a motor without a torque
// limit drives freely below its top speed and not at all beyond it. The arm's motors drive their
// joints; the base's [F, tau_a] reach the wheels by the wheel-torque map of eq 3 (each side's
// torque shared by its wheels), each wheel's torque is clipped at its own spin rate, and the
// clipped wheel torques map back by the power-dual W^T.
#pragma once

#include <Eigen/Dense>

namespace mobman {

struct MotorLineTables {
  Eigen::VectorXd arm_stall, arm_inverse_top;      // (n arm joints): tau_max, 1 / w_max (0: none)
  Eigen::VectorXd wheel_stall, wheel_inverse_top;  // (n_wheels)
  Eigen::Matrix<double, Eigen::Dynamic, 2> to_wheels;  // (n_wheels, 2): [F, tau_a] -> wheels
  Eigen::Matrix<double, 2, Eigen::Dynamic> from_wheels;  // (2, n_wheels): W^T
  bool arm_on, wheels_on;                          // any finite line on that side
};

class MotorLines {
 public:
  explicit MotorLines(MotorLineTables tables);

  // tau (nv) within the lines at the plant's rates v (nv) and the wheels' spin rates.
  void clip(Eigen::VectorXd& tau, const Eigen::Ref<const Eigen::VectorXd>& v,
            const Eigen::VectorXd& wheel_rates);

 private:
  MotorLineTables t_;
};

}  // namespace mobman
