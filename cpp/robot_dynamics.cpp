// Pinocchio's header-only algorithms (CRBA, RNEA, frame Jacobians) on a model rebuilt from the
// arrays of a RobotSpec: no libpinocchio is linked, so any `pin` wheel works at run time.
#include "robot_dynamics.hpp"

#include <cmath>
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <stdexcept>
#include <string>

namespace mobman {

namespace {

// The joint model of a 1-DOF joint: an axis-aligned type where the axis is +x, +y or +z.
pinocchio::JointModel joint_model(const JointSpec& j) {
  for (int k = 0; k < 3; ++k) {
    if (j.axis == Vector3d::Unit(k)) {
      if (j.prismatic) {
        if (k == 0) return pinocchio::JointModelPX();
        if (k == 1) return pinocchio::JointModelPY();
        return pinocchio::JointModelPZ();
      }
      if (k == 0) return pinocchio::JointModelRX();
      if (k == 1) return pinocchio::JointModelRY();
      return pinocchio::JointModelRZ();
    }
  }
  if (j.prismatic) return pinocchio::JointModelPrismaticUnaligned(j.axis);
  return pinocchio::JointModelRevoluteUnaligned(j.axis);
}

}  // namespace

struct RobotDynamics::Impl {
  pinocchio::Model model;
  pinocchio::Data data;
  std::vector<int> paper_index;
  double l_p;
  MatrixXd wheel_inertia;
  MatrixXd S0;                 // S at the origin (Pinocchio nv x paper nv)
  VectorXd q_pin, v_pin, a_pin;
  pinocchio::FrameIndex ee;
  pinocchio::Data::Matrix6x frame_jacobian;

  explicit Impl(const RobotSpec& spec) : paper_index(spec.paper_index), l_p(spec.l_p),
                                         wheel_inertia(spec.wheel_inertia) {
    for (std::size_t i = 0; i < spec.joints.size(); ++i) {
      const JointSpec& j = spec.joints[i];
      const pinocchio::SE3 placement(j.rotation, j.translation);
      const auto id = model.addJoint(j.parent, joint_model(j), placement,
                                     "joint" + std::to_string(i + 1));
      model.appendBodyToJoint(id, pinocchio::Inertia(j.mass, j.lever, j.inertia),
                              pinocchio::SE3::Identity());
    }
    ee = model.addFrame(pinocchio::Frame("end_effector", spec.ee_parent,
                                         pinocchio::SE3(spec.ee_rotation, spec.ee_translation),
                                         pinocchio::OP_FRAME));
    model.gravity.linear(spec.gravity);
    data = pinocchio::Data(model);
    const int nv_pin = model.nv, nv = static_cast<int>(paper_index.size()) - 1;
    if (model.nq != nv_pin) throw std::invalid_argument("every joint must have one DOF");
    // eq 16 at phi = 0: x' = u, y' = l_p omega, phi' = omega, arm rates one to one
    S0 = MatrixXd::Zero(nv_pin, nv);
    S0(paper_index[0], 0) = 1.0;
    S0(paper_index[1], 1) = l_p;
    S0(paper_index[2], 1) = 1.0;
    for (int i = 3; i < nv + 1; ++i) S0(paper_index[i], i - 1) = 1.0;
    q_pin = VectorXd::Zero(nv_pin);
    v_pin = VectorXd::Zero(nv_pin);
    a_pin = VectorXd::Zero(nv_pin);
    frame_jacobian = pinocchio::Data::Matrix6x::Zero(6, nv_pin);
  }

  // Pinocchio's configuration with the base at the origin and the arm at q[3:].
  void arm_only(const VectorXd& q) {
    q_pin.setZero();
    for (std::size_t i = 3; i < paper_index.size(); ++i) q_pin[paper_index[i]] = q[i];
  }
};

RobotDynamics::RobotDynamics(const RobotSpec& spec)
    : impl_(std::make_unique<Impl>(spec)),
      n_arm_(static_cast<int>(spec.paper_index.size()) - 3),
      l_p_(spec.l_p) {}

RobotDynamics::RobotDynamics(const RobotDynamics& other)
    : impl_(std::make_unique<Impl>(*other.impl_)), n_arm_(other.n_arm_), l_p_(other.l_p_) {
  impl_->data = pinocchio::Data(impl_->model);  // scratch of its own
}

RobotDynamics::~RobotDynamics() = default;

void RobotDynamics::mass_and_bias(const VectorXd& q, const VectorXd& v, MatrixXd& D_bar,
                                  VectorXd& bias) {
  Impl& m = *impl_;
  m.arm_only(q);
  const double u = v[0], w = v[1];
  m.v_pin.noalias() = m.S0 * v;
  // S_dot v at phi = 0 (the derivative of eq 16's x and y rows along omega)
  m.a_pin.setZero();
  m.a_pin[m.paper_index[0]] = -m.l_p * w * w;
  m.a_pin[m.paper_index[1]] = u * w;
  // RNEA(q, S v, S_dot v) = D S_dot v + C S v + G, so S^T of it is C_bar v + G_bar (eq 17)
  bias.noalias() = m.S0.transpose() * pinocchio::rnea(m.model, m.data, m.q_pin, m.v_pin, m.a_pin);
  reduced_mass(q, D_bar);
}

void RobotDynamics::reduced_mass(const VectorXd& q, MatrixXd& D_bar) {
  Impl& m = *impl_;
  m.arm_only(q);
  pinocchio::crba(m.model, m.data, m.q_pin);
  m.data.M.triangularView<Eigen::StrictlyLower>() =
      m.data.M.transpose().triangularView<Eigen::StrictlyLower>();
  D_bar.noalias() = m.S0.transpose() * m.data.M * m.S0;  // eq 17: D_bar = S^T D S
  D_bar += m.wheel_inertia;
}

void RobotDynamics::ee_position_and_jacobian(const VectorXd& q, Vector3d& h, MatrixXd& J) {
  Impl& m = *impl_;
  for (std::size_t i = 0; i < m.paper_index.size(); ++i) m.q_pin[m.paper_index[i]] = q[i];
  pinocchio::computeJointJacobians(m.model, m.data, m.q_pin);
  h = pinocchio::updateFramePlacement(m.model, m.data, m.ee).translation();
  m.frame_jacobian.setZero();
  pinocchio::getFrameJacobian(m.model, m.data, m.ee, pinocchio::LOCAL_WORLD_ALIGNED,
                              m.frame_jacobian);
  // J = dh/dq S(q), eq 6: the base columns through eq 16, the arm columns as they are
  const double c = std::cos(q[2]), s = std::sin(q[2]);
  const auto top = m.frame_jacobian.topRows<3>();
  const auto jx = top.col(m.paper_index[0]), jy = top.col(m.paper_index[1]),
             jphi = top.col(m.paper_index[2]);
  J.col(0) = c * jx + s * jy;
  J.col(1) = -m.l_p * s * jx + m.l_p * c * jy + jphi;
  for (int i = 3; i < nq(); ++i) J.col(i - 1) = top.col(m.paper_index[i]);
}

Vector3d RobotDynamics::ee_position(const VectorXd& q) {
  Impl& m = *impl_;
  for (std::size_t i = 0; i < m.paper_index.size(); ++i) m.q_pin[m.paper_index[i]] = q[i];
  pinocchio::forwardKinematics(m.model, m.data, m.q_pin);
  return pinocchio::updateFramePlacement(m.model, m.data, m.ee).translation();
}

}  // namespace mobman
