// The robust GPI output feedback of eqs 23-31 in its partial-fraction realisation (mirrors
// controllers/gpi.py, whose docstring derives it): per axis, W = -K(s) E with
// K(s) = b3 + A/s^2 + B/s + C/(s + b4), A = b0/b4, B = (b1 - A)/b4, C = b2 - b3 b4 - B;
// Tustin at the control period; tau = D_bar(q) w (eq 27, E_bar = I). An axis marked held (set by
// the slip layer that bounds the input, cpp/slip_layer.hpp) keeps J, I_A, I_B that tick.
#pragma once

#include "controller.hpp"
#include "robot_dynamics.hpp"

namespace mobman {

// The gains b0..b4 of eq 31 for (omega, zeta, P), one row per axis: b (nv x 5).
void gpi_gains(const VectorXd& omega, const VectorXd& zeta, const VectorXd& p, MatrixXd& b);

// The GPI's integrator states, as controllers/gpi.py keeps them (each nv).
struct GPIState {
  MatrixXd states;      // rows J, I_A, I_B, x
  MatrixXd integrands;  // rows A e, J, B e, e of the previous tick
  bool started;         // false before the first tick
};

class RobustGPI : public Controller {
 public:
  RobustGPI(const RobotDynamics& model, const VectorXd& omega, const VectorXd& zeta,
            const VectorXd& p, double dt, const GPIState& state);

  void compute(double t, const Measurement& m, const ReferenceSample& ref, VectorXd& tau,
               Eigen::Ref<MatrixXd> diagnostics) override;
  int n_diagnostics() const override { return 3; }  // omega, zeta, P
  int nv() const override { return model_.nv(); }
  const GPIState& state() const { return state_; }
  // Anti-windup: per axis, true holds the integrator states J, I_A, I_B at the next tick.
  Eigen::Array<bool, Eigen::Dynamic, 1>& held() { return held_; }
  // D_bar(q) of the last tick and -D_bar (I_A + I_B), the input the double integrators hold.
  const MatrixXd& mass() const { return D_bar_; }
  VectorXd integral_input() const;

 protected:
  // (omega, zeta, P) for this tick's error; fixed here, learned by the adaptive controller.
  virtual void gains(const VectorXd& e) {}

  RobotDynamics model_;
  VectorXd omega_, zeta_, p_;
  MatrixXd betas_;

 private:
  double dt_;
  GPIState state_;
  Eigen::Array<bool, Eigen::Dynamic, 1> held_;
  MatrixXd D_bar_;
  VectorXd w_;
};

}  // namespace mobman
