#include "actuator_lag.hpp"

namespace mobman {

ActuatorLag::ActuatorLag(double decay, double mean, int nv)
    : decay_(decay), mean_(mean), state_(Eigen::VectorXd::Zero(nv)), gap_(nv) {}

void ActuatorLag::step(Eigen::VectorXd& tau) {
  gap_ = state_ - tau;
  state_ = tau + gap_ * decay_;
  tau += gap_ * mean_;
}

}  // namespace mobman
