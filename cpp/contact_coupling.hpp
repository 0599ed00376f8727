// Between MuJoCo's state and the package's coordinates on the contact plant (mirrors the
// measurement and the torque map of ContactStepper, mobman_pin/sim/contact.py): the measured
// x = [q (nq), v (nv)] from MuJoCo's qpos and qvel (the base's free joint first: position,
// quaternion w x y z; world linear, local angular velocity), and ctrl = A (tau - tau_d), the
// wheel-torque map of eq 3 transposed (each side's torque shared by its wheels) and the arm's
// torques, with the wheel motors' torque-speed line when they have a top speed.
#pragma once

#include <vector>

#include "controller.hpp"

namespace mobman {

struct ContactLayout {
  int nq, nv;                      // the package's sizes: 3 + n, 2 + n (n arm joints)
  double offset_x, offset_y;       // the base origin h_p in the free joint's frame [m]
  double yaw0;                     // the free joint's yaw at phi = 0 [rad]
  std::vector<int> arm_q, arm_v;   // MuJoCo qpos, qvel addresses of the arm joints (n each)
  std::vector<int> wheel_v;        // MuJoCo qvel addresses of the wheels (their ctrl first)
  MatrixXd A;                      // (nu, nv): ctrl = A (tau - tau_d)
  double top_speed;                // the wheel motors' top speed [rad/s], or 0: ideal sources
};

class ContactCoupling {
 public:
  // phi: the heading of the last measurement [rad] (it is kept continuous across ±pi).
  ContactCoupling(ContactLayout layout, double phi);

  // x[0 .. nq + nv) from qpos, qvel; returns u, the velocity of O along the heading [m/s].
  double measure(const double* qpos, const double* qvel, double* x);
  // u alone (between the sub-steps of a period) [m/s].
  double forward_speed(const double* qpos, const double* qvel) const;
  // ctrl (nu) = A (tau - tau_d) for tau (nv) and one row of tau_d (nv), each wheel's torque
  // then scaled by clip(1 - sign(ctrl) spin / top_speed, 0, 1) when the motors have one.
  void torque(const VectorXd& tau, const double* tau_d, const double* qvel, double* ctrl);

  double phi() const { return phi_; }
  // cos(tilt) of the last measurement: the base's z axis against the world's.
  double upright() const { return upright_; }
  const ContactLayout& layout() const { return layout_; }

 private:
  ContactLayout layout_;
  double phi_, upright_;
  VectorXd net_;  // tau - tau_d (nv)
};

}  // namespace mobman
