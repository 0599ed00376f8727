// The simulated plant (mirrors the RK4 stepper of mobman_pin/simulate.py): the reduced dynamics
// of eq 18, D_bar v' + C_bar v + G_bar = tau - tau_d, integrated by classical RK4 with the input
// held, on the state x = [q (3+n), v (2+n), p_ml] (p_ml = integral of u: the odometry, eq 21).
#pragma once

#include "robot_dynamics.hpp"

namespace mobman {

class Plant {
 public:
  explicit Plant(const RobotDynamics& robot);

  int state_size() const { return robot_.nq() + robot_.nv() + 1; }
  RobotDynamics& robot() { return robot_; }

  // Advance x by `substeps` RK4 steps of h; `tau_d` holds the disturbance at the 2 substeps + 1
  // stage times t + m h / 2 (row m, each of size nv), row-major.
  void advance(VectorXd& x, const VectorXd& tau, const double* tau_d, int substeps, double h);
  // v' of eq 18 (nv) at (q, v).
  void forward_dynamics(const VectorXd& q, const VectorXd& v, const VectorXd& tau,
                        const double* tau_d, VectorXd& v_dot);

 private:
  void derivative(const VectorXd& x, const VectorXd& tau, const double* tau_d, VectorXd& dx);

  RobotDynamics robot_;
  double l_p_;
  MatrixXd D_bar_;
  VectorXd bias_, q_, v_, v_dot_, k1_, k2_, k3_, k4_, stage_;
};

}  // namespace mobman
