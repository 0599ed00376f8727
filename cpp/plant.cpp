#include "plant.hpp"

#include <cmath>
#include <stdexcept>

namespace mobman {

namespace {

// Solve A x = b for a symmetric positive definite A by Cholesky (A = L L^T), in place (L in
// A's lower triangle, x in b); false when A is not positive definite (NaN goes on through, for
// the loop's divergence check to name). Plain loops: at these sizes Eigen's blocked LLT costs
// several times more.
bool cholesky_solve(MatrixXd& A, VectorXd& b) {
  const int n = static_cast<int>(A.rows());
  for (int j = 0; j < n; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= A(j, k) * A(j, k);
    if (d <= 0.0) return false;
    d = std::sqrt(d);
    A(j, j) = d;
    for (int i = j + 1; i < n; ++i) {
      double s = A(i, j);
      for (int k = 0; k < j; ++k) s -= A(i, k) * A(j, k);
      A(i, j) = s / d;
    }
  }
  for (int i = 0; i < n; ++i) {  // L y = b
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= A(i, k) * b[k];
    b[i] = s / A(i, i);
  }
  for (int i = n - 1; i >= 0; --i) {  // L^T x = y
    double s = b[i];
    for (int k = i + 1; k < n; ++k) s -= A(k, i) * b[k];
    b[i] = s / A(i, i);
  }
  return true;
}

}  // namespace

Plant::Plant(const RobotDynamics& robot) : robot_(robot) {
  const int nq = robot_.nq(), nv = robot_.nv();
  D_bar_ = MatrixXd::Zero(nv, nv);
  bias_ = v_ = v_dot_ = VectorXd::Zero(nv);
  q_ = VectorXd::Zero(nq);
  k1_ = k2_ = k3_ = k4_ = stage_ = VectorXd::Zero(state_size());
  l_p_ = robot_.l_p();
}

void Plant::forward_dynamics(const VectorXd& q, const VectorXd& v, const VectorXd& tau,
                             const double* tau_d, VectorXd& v_dot) {
  robot_.mass_and_bias(q, v, D_bar_, bias_);
  v_dot = tau - bias_ - Eigen::Map<const VectorXd>(tau_d, v.size());  // E_bar = I (eq 18)
  if (!cholesky_solve(D_bar_, v_dot)) throw std::domain_error("D_bar is not positive definite");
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
