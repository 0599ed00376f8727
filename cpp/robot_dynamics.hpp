// The reduced dynamics and end-effector kinematics of a wheeled mobile manipulator
// (mirrors mobman_pin/model.py): a Pinocchio model rebuilt from plain arrays, in the paper's
// coordinates q = [x, y, phi, q1..qn], v = [u, omega, dq1..dqn] (eqs 12, 16).
//
// The base is one planar joint placed at the no-slip point O (mobman_pin/_compiled.py moves it
// there from h_p). Its velocity, in its own frame, is [u, 0, omega] at every configuration, so
// the projection S of eq 16 becomes a constant selection of Pinocchio's coordinates, S_dot = 0,
// and the reduced dynamics are D_bar = D[sel, sel], C_bar v + G_bar = RNEA(q, S v, 0)[sel].
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "paper_dynamics.hpp"

namespace mobman {

using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
// J of eq 6: the end effector's linear velocity (x, y, z) [m/s] per paper velocity (nv columns)
using Jacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>;

// One joint of the wheel-folded model, in Pinocchio's joint order.
struct JointSpec {
  enum class Kind { revolute, prismatic, planar };  // revolute: continuous joints too
  Kind kind;
  Vector3d axis;              // unit axis in the joint frame (revolute, prismatic)
  int parent;                 // parent joint index (0: the universe)
  Eigen::Matrix3d rotation;   // joint placement in the parent joint frame
  Vector3d translation;
  double mass;                // body attached to the joint [kg]
  Vector3d lever;             // its centre of mass in the joint frame [m]
  Eigen::Matrix3d inertia;    // its rotational inertia about the centre of mass [kg m^2]
};

// Everything the core needs to know about a robot; Python builds it (mobman_pin/_compiled.py).
struct RobotSpec {
  std::vector<JointSpec> joints;
  int ee_parent;                   // end-effector frame: parent joint and placement
  Eigen::Matrix3d ee_rotation;
  Vector3d ee_translation;
  Vector3d gravity;                // [m/s^2]
  std::vector<int> arm_q, arm_v;   // Pinocchio q and v index of each arm joint (n)
  double l_p;                      // O forward to h_p [m]
  MatrixXd wheel_inertia;          // constant D_bar term of the wheels' spin, (2 + n)^2
};

class RobotDynamics {
 public:
  explicit RobotDynamics(const RobotSpec& spec);
  RobotDynamics(const RobotDynamics& other);
  ~RobotDynamics();

  int nq() const { return n_arm_ + 3; }  // paper configuration size (the planar base first)
  int nv() const { return n_arm_ + 2; }  // paper velocity size
  int n_arm() const { return n_arm_; }
  double l_p() const { return l_p_; }  // O forward to h_p [m]

  // D_bar (nv x nv) and C_bar v + G_bar (nv) at (q, v), eq 17. They do not depend on the base
  // pose, so Pinocchio is evaluated with the base at the origin (as MobileManipulator does).
  void mass_and_bias(const VectorXd& q, const VectorXd& v, MatrixXd& D_bar, VectorXd& bias);
  // D_bar alone (one CRBA): what a positions-only controller needs.
  void reduced_mass(const VectorXd& q, MatrixXd& D_bar);
  // h(q) (3) [m] and J(q) = dh/dq S(q) (3 x nv), eq 6, from one kinematics pass.
  void ee_position_and_jacobian(const VectorXd& q, Vector3d& h, MatrixXd& J);
  // J(q) alone (3 x nv, row-major: the layout of MobileManipulator.ee_jacobian's numpy array),
  // eq 6, from one frame-Jacobian pass along the end effector's chain.
  void ee_jacobian(const VectorXd& q, Eigen::Map<Jacobian> J);
  Vector3d ee_position(const VectorXd& q);

  // The paper robot's generated reduced dynamics (cpp/paper_dynamics.hpp) for mass_and_bias
  // and reduced_mass from now on, with the robot's numbers P; the kinematics stay Pinocchio's.
  // Python decides when the robot has the paper's topology (mobman_pin/robot/
  // paper_parameters.py); here the arm must have kArmJoints joints.
  void use_generated(const PaperDynamics::Parameters& P);
  bool generated() const { return paper_.has_value(); }

 private:
  struct Impl;  // Pinocchio's model and data live in robot_dynamics.cpp only
  std::unique_ptr<Impl> impl_;
  int n_arm_;
  double l_p_;
  std::optional<PaperDynamics> paper_;  // set: the generated route (use_generated)
};

}  // namespace mobman
