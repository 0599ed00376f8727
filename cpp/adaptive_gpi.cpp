#include "adaptive_gpi.hpp"

#include <algorithm>
#include <cmath>

namespace mobman {

AdaptiveGPI::AdaptiveGPI(const RobotDynamics& model, const VectorXd& omega, const VectorXd& zeta,
                         const VectorXd& p, double dt, const GPIState& state,
                         const MatrixXd& inv_scale, double variation, double filter_time,
                         const BSplineNetwork& network, const AdaptiveState& adaptive)
    : RobustGPI(model, omega, zeta, p, dt, state), inv_scale_(inv_scale), variation_(variation),
      filter_time_(filter_time), dt_(dt), network_(network), adaptive_(adaptive) {
  const int nv = static_cast<int>(omega.size());
  nominal_ = MatrixXd(nv, 3);
  nominal_ << omega, zeta, p;
  x_ = MatrixXd::Zero(nv, 2);
  target_ = y_ = MatrixXd::Zero(nv, 3);
}

void AdaptiveGPI::gains(const VectorXd& e) {
  if (!adaptive_.filter_started) {
    adaptive_.filter = e;
    adaptive_.filter_started = true;
  }
  const VectorXd e_dot = (e - adaptive_.filter) / filter_time_;  // e_f' = (e - y) / T_f
  adaptive_.filter += dt_ * e_dot;
  for (int i = 0; i < e.size(); ++i) {
    x_(i, 0) = std::min(std::max(e[i] * inv_scale_(i, 0), -1.0), 1.0);
    x_(i, 1) = std::min(std::max(e_dot[i] * inv_scale_(i, 1), -1.0), 1.0);
    const double rho = std::max(std::abs(x_(i, 0)), std::abs(x_(i, 1)));
    target_.row(i) = nominal_.row(i) * (1.0 + variation_ * rho);
  }
  network_.learn(x_, target_, y_);
  omega_ = y_.col(0);
  zeta_ = y_.col(1);
  p_ = y_.col(2);
  gpi_gains(omega_, zeta_, p_, betas_);
}

}  // namespace mobman
