#include "wheel_odometry.hpp"

#include <cmath>
#include <utility>

namespace mobman {

RollingEncoders::RollingEncoders(WheelMap wheel_map) : wheel_map_(std::move(wheel_map)) {}

void RollingEncoders::read(const Eigen::Ref<const Eigen::VectorXd>& x, int nq, int nv,
                           Eigen::VectorXd& angles, Eigen::VectorXd& rates) {
  if (!started_) {
    phi0_ = x[2];
    started_ = true;
  }
  const double s = x[nq + nv], turned = x[2] - phi0_, u = x[nq], omega = x[nq + 1];
  for (Eigen::Index w = 0; w < wheel_map_.rows(); ++w) {
    angles[w] = wheel_map_(w, 0) * s + wheel_map_(w, 1) * turned;  // eq 3 integrated
    rates[w] = wheel_map_(w, 0) * u + wheel_map_(w, 1) * omega;    // eq 3
  }
}

Odometry::Odometry(WheelInverse inverse, double l_p, int nq, int nv)
    : inverse_(std::move(inverse)), l_p_(l_p), nq_(nq), nv_(nv) {}

void Odometry::update(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& angles) {
  if (!started_) {
    phi_ = x[2];
    x_O_ = x[0] - l_p_ * std::cos(phi_);
    y_O_ = x[1] - l_p_ * std::sin(phi_);
    s_ = x[nq_ + nv_];
    started_ = true;
  } else {
    double ds = 0.0, dphi = 0.0;  // W+ d theta
    for (Eigen::Index w = 0; w < inverse_.cols(); ++w) {
      const double increment = angles[w] - angles_[w];
      ds += inverse_(0, w) * increment;
      dphi += inverse_(1, w) * increment;
    }
    const double half = 0.5 * dphi;
    const double chord =
        ds * (std::abs(half) > 1e-12 ? std::sin(half) / half : 1.0 - half * half / 6);
    const double heading = phi_ + half;
    x_O_ += chord * std::cos(heading);
    y_O_ += chord * std::sin(heading);
    phi_ += dphi;
    s_ += ds;
  }
  angles_ = angles;
}

void Odometry::write(Eigen::Ref<Eigen::VectorXd> xm, const Eigen::VectorXd& rates) const {
  xm[0] = x_O_ + l_p_ * std::cos(phi_);
  xm[1] = y_O_ + l_p_ * std::sin(phi_);
  xm[2] = phi_;
  double u = 0.0, omega = 0.0;  // W+ rates
  for (Eigen::Index w = 0; w < inverse_.cols(); ++w) {
    u += inverse_(0, w) * rates[w];
    omega += inverse_(1, w) * rates[w];
  }
  xm[nq_] = u;
  xm[nq_ + 1] = omega;
  xm[nq_ + nv_] = s_;
}

}  // namespace mobman
