// The first-order lag of Actuation.lag (mirrors Lag in mobman_pin/sim/realism.py):
// T dtau/dt = tau_cmd - tau from zero torque, exact over a period dt with tau_cmd held:
// tau(t_k + dt) = tau_cmd + (tau(t_k) - tau_cmd) e^(-dt/T); the plant is given the period's
// mean, tau_cmd + (tau(t_k) - tau_cmd) (T/dt)(1 - e^(-dt/T)).
#pragma once

#include <Eigen/Dense>

namespace mobman {

class ActuatorLag {
 public:
  // decay e^(-dt/T), mean (T/dt)(1 - e^(-dt/T)) (computed once, by Python), nv axes.
  ActuatorLag(double decay, double mean, int nv);

  // The command tau (nv) replaced by the period's mean torque; the state advanced.
  void step(Eigen::VectorXd& tau);

 private:
  double decay_, mean_;
  Eigen::VectorXd state_, gap_;
};

}  // namespace mobman
