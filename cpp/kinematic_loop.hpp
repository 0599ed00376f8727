// The kinematic loop of eq 42 (mirrors mobman_pin/kinematic_loop.py): v* = J^+(q) (h*' - kp (h - h*))
// with the damped pseudoinverse of mobman_pin/kinematics.py (exactly eq 8 outside the singular
// region), p* integrated by forward Euler at the control period, p*'' a backward difference;
// with k0 > 0 plus the null-space joint centring k0 (I - J^+ J) grad w(q) (Siciliano et al.,
// eq 3.55; grad w = weight (centre - q) on the arm joints, zero on u and omega).
#pragma once

#include "controller.hpp"
#include "robot_dynamics.hpp"

namespace mobman {

struct KinematicLoopState {
  VectorXd p_ref;   // p* of this tick (nv)
  VectorXd v_prev;  // v* of the previous tick (nv)
  bool has_prev;    // false at the first tick (p*'' = 0 there)
};

class KinematicLoop {
 public:
  // centre, weight: per arm joint (n), as mobman_pin.kinematic_loop.centring gives them.
  KinematicLoop(const RobotDynamics& model, double kp, double epsilon, double lambda_max,
                double k0, const VectorXd& centre, const VectorXd& weight,
                const KinematicLoopState& state);

  // The reference for this tick from the measured q and the path sample (h*, h*'); advances p*.
  void step(const VectorXd& q, const Eigen::Vector3d& h_ref, const Eigen::Vector3d& hd_ref,
            double dt, ReferenceSample& out);
  const Eigen::Vector3d& h() const { return h_; }  // h(q) of the last step [m]
  bool damped() const { return damped_; }
  const KinematicLoopState& state() const { return state_; }
  int nv() const { return model_.nv(); }  // its model's: the plant's (checked at the boundary)

 private:
  RobotDynamics model_;
  double kp_, epsilon_, lambda_max_, k0_;
  VectorXd centre_, weight_;
  KinematicLoopState state_;
  VectorXd gradient_;  // grad w(q) (nv)
  Eigen::Vector3d h_;
  MatrixXd J_;
  bool damped_;
};

}  // namespace mobman
