#include "realism.hpp"

#include <cmath>
#include <utility>

namespace mobman {

Realism::Realism(int nq, int nv, long delay)
    : nq_(nq), nv_(nv), delay_(delay), delay_line_(delay, nq + nv + 1), measured_(nq + nv + 1) {}

void Realism::use_encoders(RollingEncoders encoders) {
  angles_ = Eigen::VectorXd::Zero(encoders.n_wheels());
  rates_ = Eigen::VectorXd::Zero(encoders.n_wheels());
  encoders_.emplace(std::move(encoders));
}

void Realism::use_odometry(Odometry odometry) { odometry_.emplace(std::move(odometry)); }

const Eigen::VectorXd* Realism::measure(long k, const Eigen::Ref<const Eigen::VectorXd>& x) {
  if (encoders_.has_value()) encoders_->read(x, nq_, nv_, angles_, rates_);
  if (!odometry_.has_value() && delay_ == 0) return nullptr;
  Eigen::Ref<Eigen::VectorXd> xm = delay_line_.slot(k);
  xm = x;
  if (odometry_.has_value()) {
    odometry_->update(x, angles_);
    odometry_->write(xm, rates_);
    track_drift(xm, x);
  }
  measured_ = delay_line_.delayed(k);
  return &measured_;
}

void Realism::actuate(Eigen::VectorXd& tau, const Eigen::Ref<const Eigen::VectorXd>& x) {
  if (lag_.has_value()) lag_->step(tau);
  if (lines_.has_value()) lines_->clip(tau, x.segment(nq_, nv_), rates_);
}

void Realism::track_drift(const Eigen::Ref<const Eigen::VectorXd>& xm,
                          const Eigen::Ref<const Eigen::VectorXd>& x) {
  const double position = std::hypot(xm[0] - x[0], xm[1] - x[1]);
  const double heading = std::abs(xm[2] - x[2]);
  drift_.position_final = position;
  drift_.heading_final = heading;
  if (position > drift_.position_max) drift_.position_max = position;
  if (heading > drift_.heading_max) drift_.heading_max = heading;
}

}  // namespace mobman
