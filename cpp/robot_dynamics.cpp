// Pinocchio's header-only algorithms (CRBA, RNEA, frame Jacobians) on a model rebuilt from the
// arrays of a RobotSpec: no libpinocchio is linked, so any `pin` wheel works at run time.
#include "robot_dynamics.hpp"

#include "joint_collection.hpp"

#include <algorithm>
#include <cmath>
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace mobman {

namespace {

// The joint model of a spec: an axis-aligned type where the axis is +x, +y or +z.
PinJointModel joint_model(const JointSpec& j) {
  if (j.kind == JointSpec::Kind::planar) return pinocchio::JointModelPlanar();
  const bool prismatic = j.kind == JointSpec::Kind::prismatic;
  for (int k = 0; k < 3; ++k) {
    if (j.axis == Vector3d::Unit(k)) {
      if (prismatic) {
        if (k == 0) return pinocchio::JointModelPX();
        if (k == 1) return pinocchio::JointModelPY();
        return pinocchio::JointModelPZ();
      }
      if (k == 0) return pinocchio::JointModelRX();
      if (k == 1) return pinocchio::JointModelRY();
      return pinocchio::JointModelRZ();
    }
  }
  if (prismatic) return pinocchio::JointModelPrismaticUnaligned(j.axis);
  return pinocchio::JointModelRevoluteUnaligned(j.axis);
}

// The planar base joint's coordinates: q = [x_O, y_O, cos phi, sin phi], v = [vx, vy, omega]
// in its own frame; it is the first joint.
constexpr int kBaseX = 0, kBaseY = 1, kBaseCos = 2, kBaseSin = 3;
constexpr int kBaseForward = 0, kBaseTurn = 2;

}  // namespace

// Pinocchio's model of a spec (its indices checked at the boundary, cpp/bindings.cpp).
PinModel build_model(const RobotSpec& spec) {
  if (spec.joints.empty() || spec.joints[0].kind != JointSpec::Kind::planar) {
    throw std::invalid_argument("the first joint must be the planar base");
  }
  PinModel model;
  for (std::size_t i = 0; i < spec.joints.size(); ++i) {
    const JointSpec& j = spec.joints[i];
    const pinocchio::SE3 placement(j.rotation, j.translation);
    const auto id = model.addJoint(j.parent, joint_model(j), placement,
                                   "joint" + std::to_string(i + 1));
    model.appendBodyToJoint(id, pinocchio::Inertia(j.mass, j.lever, j.inertia),
                            pinocchio::SE3::Identity());
  }
  model.addFrame(pinocchio::Frame("end_effector", spec.ee_parent,
                                  pinocchio::SE3(spec.ee_rotation, spec.ee_translation),
                                  pinocchio::OP_FRAME));
  model.gravity.linear(spec.gravity);
  return model;
}

struct RobotDynamics::Impl {
  PinModel model;
  PinData data;
  std::vector<int> arm_q;
  std::vector<int> selection;  // Pinocchio v index of each paper velocity: S is a selection
  double l_p;
  MatrixXd wheel_inertia;
  VectorXd q_pin, v_pin, a_pin;
  pinocchio::FrameIndex ee;
  PinData::Matrix6x frame_jacobian;

  // pinocchio::Data is built in place from the model, never copied or assigned: its
  // Eigen::LLT members hold an indeterminate ComputationInfo until computed, and copying one
  // reads it (undefined behaviour, which UndefinedBehaviorSanitizer reports).
  explicit Impl(const RobotSpec& spec)
      : model(build_model(spec)), data(model), arm_q(spec.arm_q), l_p(spec.l_p),
        wheel_inertia(spec.wheel_inertia), ee(model.getFrameId("end_effector")) {
    selection = {kBaseForward, kBaseTurn};  // eq 16 at O: u along the heading, omega
    selection.insert(selection.end(), spec.arm_v.begin(), spec.arm_v.end());
    q_pin = pinocchio::neutral(model);
    v_pin = VectorXd::Zero(model.nv);
    a_pin = VectorXd::Zero(model.nv);  // S_dot v = 0: S is constant in the base's frame
    frame_jacobian = PinData::Matrix6x::Zero(6, model.nv);
  }

  // A copy gets scratch data of its own, built from the model (as above).
  Impl(const Impl& other)
      : model(other.model), data(model), arm_q(other.arm_q), selection(other.selection),
        l_p(other.l_p), wheel_inertia(other.wheel_inertia), q_pin(other.q_pin),
        v_pin(other.v_pin), a_pin(other.a_pin), ee(other.ee),
        frame_jacobian(other.frame_jacobian) {}

  // Pinocchio's configuration with the base at the origin and the arm at q[3:].
  void arm_only(const VectorXd& q) {
    q_pin[kBaseX] = q_pin[kBaseY] = q_pin[kBaseSin] = 0.0;
    q_pin[kBaseCos] = 1.0;
    for (std::size_t i = 0; i < arm_q.size(); ++i) q_pin[arm_q[i]] = q[3 + i];
  }

  // Pinocchio's configuration at the paper's q: O lies l_p behind h_p = (x, y).
  void full(const VectorXd& q) {
    const double c = std::cos(q[2]), s = std::sin(q[2]);
    q_pin[kBaseX] = q[0] - l_p * c;
    q_pin[kBaseY] = q[1] - l_p * s;
    q_pin[kBaseCos] = c;
    q_pin[kBaseSin] = s;
    for (std::size_t i = 0; i < arm_q.size(); ++i) q_pin[arm_q[i]] = q[3 + i];
  }

  // The end effector's position h at the paper's q; frame_jacobian holds its 6 x model.nv
  // Jacobian after.
  Vector3d ee_frame_jacobian(const VectorXd& q);

  // J = dh/dq S(q) (eq 6), 3 x nv: S selects the base's forward and turning rates and the arm's
  template <typename Out>
  void select_columns(Out& J) const {
    for (std::size_t a = 0; a < selection.size(); ++a)
      J.col(a) = frame_jacobian.col(selection[a]).template head<3>();
  }
};

RobotDynamics::RobotDynamics(const RobotSpec& spec)
    : impl_(std::make_unique<Impl>(spec)),
      n_arm_(static_cast<int>(spec.arm_q.size())),
      l_p_(spec.l_p) {}

RobotDynamics::RobotDynamics(const RobotDynamics& other)
    : impl_(std::make_unique<Impl>(*other.impl_)), n_arm_(other.n_arm_), l_p_(other.l_p_),
      paper_(other.paper_) {}

RobotDynamics::~RobotDynamics() = default;

void RobotDynamics::use_generated(const PaperDynamics::Parameters& P) {
  if (n_arm_ != PaperDynamics::kArmJoints) {
    throw std::invalid_argument("the generated dynamics are for an arm of " +
                                std::to_string(PaperDynamics::kArmJoints) + " joints, not " +
                                std::to_string(n_arm_));
  }
  paper_.emplace(P);
}

void RobotDynamics::mass_and_bias(const VectorXd& q, const VectorXd& v, MatrixXd& D_bar,
                                  VectorXd& bias) {
  if (paper_) return paper_->mass_and_bias(q, v, D_bar, bias);
  Impl& m = *impl_;
  m.arm_only(q);
  for (int a = 0; a < nv(); ++a) m.v_pin[m.selection[a]] = v[a];  // S v
  // RNEA(q, S v, S_dot v = 0) = C S v + G, so its selected rows are C_bar v + G_bar (eq 17)
  const VectorXd& tau = pinocchio::rnea(m.model, m.data, m.q_pin, m.v_pin, m.a_pin);
  for (int a = 0; a < nv(); ++a) bias[a] = tau[m.selection[a]];
  reduced_mass(q, D_bar);
}

void RobotDynamics::reduced_mass(const VectorXd& q, MatrixXd& D_bar) {
  if (paper_) return paper_->reduced_mass(q, D_bar);
  Impl& m = *impl_;
  m.arm_only(q);
  // CRBA fills the upper triangle of D
  const MatrixXd& D = pinocchio::crba(m.model, m.data, m.q_pin, pinocchio::Convention::WORLD);
  for (int a = 0; a < nv(); ++a) {  // eq 17: D_bar = S^T D S (+ the wheels' spin)
    for (int b = a; b < nv(); ++b) {
      const int i = std::min(m.selection[a], m.selection[b]);
      const int j = std::max(m.selection[a], m.selection[b]);
      D_bar(a, b) = D_bar(b, a) = D(i, j) + m.wheel_inertia(a, b);
    }
  }
}

// One Jacobian route (computeJointJacobians, then the frame's columns) for both entry points:
// Pinocchio's computeFrameJacobian would instantiate a second forward pass over the joint
// variant, ~140 MB more to compile this file (docs/speed.md, Install).
Vector3d RobotDynamics::Impl::ee_frame_jacobian(const VectorXd& q) {
  full(q);
  pinocchio::computeJointJacobians(model, data, q_pin);
  const Vector3d h = pinocchio::updateFramePlacement(model, data, ee).translation();
  frame_jacobian.setZero();
  pinocchio::getFrameJacobian(model, data, ee, pinocchio::LOCAL_WORLD_ALIGNED, frame_jacobian);
  return h;
}

void RobotDynamics::ee_position_and_jacobian(const VectorXd& q, Vector3d& h, MatrixXd& J) {
  Impl& m = *impl_;
  h = m.ee_frame_jacobian(q);
  m.select_columns(J);
}

void RobotDynamics::ee_jacobian(const VectorXd& q, Eigen::Map<Jacobian> J) {
  Impl& m = *impl_;
  m.ee_frame_jacobian(q);
  m.select_columns(J);
}

Vector3d RobotDynamics::ee_position(const VectorXd& q) {
  Impl& m = *impl_;
  m.full(q);
  pinocchio::forwardKinematics(m.model, m.data, m.q_pin);
  return pinocchio::updateFramePlacement(m.model, m.data, m.ee).translation();
}

}  // namespace mobman
