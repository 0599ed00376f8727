#include "plant.hpp"

#include <cmath>
#include <stdexcept>

namespace mobman {

Plant::Plant(const RobotDynamics& robot) : robot_(robot) {
  const int nq = robot_.nq(), nv = robot_.nv();
  D_bar_ = MatrixXd::Zero(nv, nv);
  bias_ = rhs_ = v_ = v_dot_ = VectorXd::Zero(nv);
  q_ = VectorXd::Zero(nq);
  k1_ = k2_ = k3_ = k4_ = stage_ = VectorXd::Zero(state_size());
  l_p_ = robot_.l_p();
}

void Plant::forward_dynamics(const VectorXd& q, const VectorXd& v, const VectorXd& tau,
                             const double* tau_d, VectorXd& v_dot) {
  robot_.mass_and_bias(q, v, D_bar_, bias_);
  rhs_ = tau - bias_ - Eigen::Map<const VectorXd>(tau_d, v.size());  // E_bar = I (eq 18)
  llt_.compute(D_bar_);
  if (llt_.info() != Eigen::Success) throw std::domain_error("D_bar is not positive definite");
  v_dot = llt_.solve(rhs_);
}

void Plant::derivative(const VectorXd& x, const VectorXd& tau, const double* tau_d,
                       VectorXd& dx) {
  const int nq = robot_.nq(), nv = robot_.nv();
  q_ = x.head(nq);
  v_ = x.segment(nq, nv);
  const double phi = x[2], u = v_[0], w = v_[1];
  const double c = std::cos(phi), s = std::sin(phi);
  // q' = S(q) v (eq 16): h_p moves with O plus the lever l_p turning at omega
  dx[0] = c * u - l_p_ * s * w;
  dx[1] = s * u + l_p_ * c * w;
  dx[2] = w;
  dx.segment(3, nq - 3) = v_.tail(nv - 2);
  forward_dynamics(q_, v_, tau, tau_d, v_dot_);
  dx.segment(nq, nv) = v_dot_;
  dx[nq + nv] = u;
}

void Plant::advance(VectorXd& x, const VectorXd& tau, const double* tau_d, int substeps,
                    double h) {
  const int nv = robot_.nv();
  for (int j = 0; j < substeps; ++j) {
    const double* d0 = tau_d + (2 * j) * nv;  // stages t, t + h/2, t + h of this sub-step
    const double* d_mid = d0 + nv;
    const double* d1 = d_mid + nv;
    derivative(x, tau, d0, k1_);
    stage_ = x + (0.5 * h) * k1_;
    derivative(stage_, tau, d_mid, k2_);
    stage_ = x + (0.5 * h) * k2_;
    derivative(stage_, tau, d_mid, k3_);
    stage_ = x + h * k3_;
    derivative(stage_, tau, d1, k4_);
    x += (h / 6.0) * (k1_ + 2.0 * (k2_ + k3_) + k4_);
  }
}

}  // namespace mobman
