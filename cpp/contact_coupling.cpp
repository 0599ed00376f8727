#include "contact_coupling.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace mobman {

namespace {

constexpr double kTau = 2.0 * M_PI;  // a full turn [rad] (Python's math.tau)

// The base's heading in the ground plane (its x axis) from the quaternion w, x, y, z.
void heading(const double* quaternion, double& hx, double& hy) {
  const double w = quaternion[0], qx = quaternion[1], qy = quaternion[2], qz = quaternion[3];
  hx = 1.0 - 2.0 * (qy * qy + qz * qz);
  hy = 2.0 * (qx * qy + w * qz);
}

double sign(double value) { return value > 0.0 ? 1.0 : value < 0.0 ? -1.0 : value; }

}  // namespace

ContactCoupling::ContactCoupling(ContactLayout layout, double phi)
    : layout_(std::move(layout)), phi_(phi), upright_(1.0), net_(layout_.nv) {}

double ContactCoupling::measure(const double* qpos, const double* qvel, double* x) {
  const int nq = layout_.nq, nv = layout_.nv;
  const double w = qpos[3], qx = qpos[4], qy = qpos[5], qz = qpos[6];
  const double vx = qvel[0], vy = qvel[1], wx = qvel[3], wy = qvel[4], wz = qvel[5];
  double hx, hy;
  heading(qpos + 3, hx, hy);
  const double yaw = std::atan2(hy, hx);
  phi_ = phi_ + std::remainder(yaw - layout_.yaw0 - phi_, kTau);  // continuous across ±pi
  const double u = (vx * hx + vy * hy) / std::sqrt(hx * hx + hy * hy);
  x[0] = qpos[0] - layout_.offset_x;
  x[1] = qpos[1] - layout_.offset_y;
  x[2] = phi_;
  for (int j = 0; j < nq - 3; ++j) x[3 + j] = qpos[layout_.arm_q[j]];
  x[nq] = u;
  x[nq + 1] = (2.0 * (qx * qz - w * qy) * wx + 2.0 * (qy * qz + w * qx) * wy +
               (1.0 - 2.0 * (qx * qx + qy * qy)) * wz);  // the world's z of omega
  for (int j = 0; j < nv - 2; ++j) x[nq + 2 + j] = qvel[layout_.arm_v[j]];
  upright_ = 1.0 - 2.0 * (qx * qx + qy * qy);
  return u;
}

double ContactCoupling::forward_speed(const double* qpos, const double* qvel) const {
  double hx, hy;
  heading(qpos + 3, hx, hy);
  return (qvel[0] * hx + qvel[1] * hy) / std::sqrt(hx * hx + hy * hy);
}

void ContactCoupling::torque(const VectorXd& tau, const double* tau_d, const double* qvel,
                             double* ctrl) {
  const int nv = layout_.nv;
  const MatrixXd& A = layout_.A;
  for (int a = 0; a < nv; ++a) net_[a] = tau[a] - tau_d[a];
  for (Eigen::Index r = 0; r < A.rows(); ++r) {
    double sum = 0.0;
    for (int a = 0; a < nv; ++a) sum += A(r, a) * net_[a];
    ctrl[r] = sum;
  }
  if (layout_.top_speed <= 0.0) return;
  for (std::size_t k = 0; k < layout_.wheel_v.size(); ++k) {
    const double spin = qvel[layout_.wheel_v[k]];
    const double scale = std::clamp(1.0 - sign(ctrl[k]) * spin / layout_.top_speed, 0.0, 1.0);
    ctrl[k] *= scale;
  }
}

}  // namespace mobman
