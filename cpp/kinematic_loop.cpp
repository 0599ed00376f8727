#include "kinematic_loop.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace mobman {

KinematicLoop::KinematicLoop(const RobotDynamics& model, double kp, double epsilon,
                             double lambda_max, double k0, const VectorXd& centre,
                             const VectorXd& weight, const KinematicLoopState& state)
    : model_(model), kp_(kp), epsilon_(epsilon), lambda_max_(lambda_max), k0_(k0),
      centre_(centre), weight_(weight), state_(state), gradient_(VectorXd::Zero(model.nv())),
      h_(Eigen::Vector3d::Zero()), J_(3, model.nv()), damped_(false) {}

void KinematicLoop::step(const VectorXd& q, const Eigen::Vector3d& h_ref,
                         const Eigen::Vector3d& hd_ref, double dt, ReferenceSample& out) {
  model_.ee_position_and_jacobian(q, h_, J_);
  const Eigen::Matrix3d A = J_ * J_.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(A, Eigen::EigenvaluesOnly);
  const double sigma_min = std::sqrt(std::max(eigen.eigenvalues()[0], 0.0));
  // damping only near a singularity (Nakamura & Hanafusa's schedule, as damped_pinv)
  const double ratio = sigma_min / epsilon_;
  const double damping = sigma_min >= epsilon_
                             ? 0.0 : (1.0 - ratio * ratio) * lambda_max_ * lambda_max_;
  damped_ = sigma_min < epsilon_;
  const Eigen::Matrix3d inverse = (A + damping * Eigen::Matrix3d::Identity()).inverse();
  VectorXd v_ref = J_.transpose() * (inverse * (hd_ref - kp_ * (h_ - h_ref)));  // eq 42
  if (k0_ != 0.0) {  // joint centring in the null space of J
    const Eigen::Index n = centre_.size();
    gradient_.tail(n) = weight_.cwiseProduct(centre_ - q.tail(n));
    v_ref += k0_ * (gradient_ - J_.transpose() * (inverse * (J_ * gradient_)));
  }
  out.p = state_.p_ref;
  out.dp = v_ref;
  if (state_.has_prev) {
    out.ddp = (v_ref - state_.v_prev) / dt;
  } else {
    out.ddp.setZero(v_ref.size());
  }
  state_.p_ref += dt * v_ref;
  state_.v_prev = v_ref;
  state_.has_prev = true;
}

}  // namespace mobman
