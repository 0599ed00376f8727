// The slip layer around a GPI (mirrors controllers/slip_layer.py, which documents it): a reference
// governor on the linear axis, a_g = clip(a* - 40 e_v - 400 e_p, +-accel_share mu_hat g), friction
// compensation tau_a += k M_hat tanh((omega* - k_phi e_phi) / w), the arm rows of G_bar (eq 17),
// traction bounds |F| <= mu_b W + d_F, |tau_a| <= mu_b W c + d_a holding the GPI's integrators
// on a bounded axis, the wheel driver's torque-speed line, and the friction estimate from two
// running averages dY_d/dt = gamma (d y - Y_d) of y = k M_hat s - D_bar_1 (I_A + I_B) -
// D_bar_1 p*'', mu_hat = (Y_+ + Y_-) / (2 sigma M_hat / mu), learned only while the base slides
// the commanded way: omega* omega_m > 0 and |omega_m| > slide_share |omega*|, omega_m the measured
// yaw rate through a 20 ms first-order filter.
#pragma once

#include "gpi.hpp"

namespace mobman {

// The layer's settings and the robot's traction numbers (mobman_pin/robot/traction.py).
struct SlipSettings {
  double friction_lo, friction_hi;    // the estimate's range [-]
  double friction_guess;              // the least friction the governor assumes [-]
  double friction_rate;               // gamma [1/s]
  double learning_gate;               // smallest |omega*| it learns at [rad/s]
  double sliding_share;               // sigma: the share of M_hat the drive supplies [-]
  double accel_share;                 // the governor's a_max / (mu_hat g) [-]; 0: no governor
  double slide_share;                 // the slide gate's |omega_m| / |omega*| [-]; 0: no gate
  double gravity;                     // g [m/s^2]
  double bound_floor;                 // mu_b = max(mu_hat, bound_floor) [-]
  double compensation;                // k [-]
  double heading_gain, sign_width;    // k_phi [1/s], w [rad/s]
  double top_speed;                   // the wheels' top speed [rad/s]; 0: no line
  double d_F, d_a;                    // disturbance bounds [N], [N m]
  double moment_per_friction;         // M_hat / mu [N m]
  double weight, half_track, wheel_radius;  // W [N], c [m], r [m]
};

// What the layer carries from tick to tick (as the Python twin keeps it).
struct SlipState {
  double estimate;                            // mu_hat [-]
  Eigen::Vector2d averages;                   // Y_+, Y_- [N m], from the guess
  double fed_estimate;                        // the fed-forward moment's mu [-]
  Eigen::Vector2d measured;                   // the same averages from 0 [N m]
  Eigen::Array<bool, 2, 1> seen;              // each direction read yet
  Eigen::Array<bool, Eigen::Dynamic, 1> saturated;  // per axis, bounded at the last tick
  Eigen::Vector2d last_p;                     // p_ml, phi of the last tick (the speed line)
  bool has_last_p;
  Eigen::Vector2d governor;                   // e_p [m], e_v [m/s] of the linear reference
  bool governed;                              // the governor started
  double last_phi;                            // phi of the last tick [rad] (the slide gate)
  bool has_last_phi;
  double yaw_rate;                            // omega_m, the filtered yaw rate [rad/s]
};

class SlipLayer : public Controller {
 public:
  // ``inner`` is held by reference (its Python object is kept alive by the binding).
  SlipLayer(RobustGPI& inner, const RobotDynamics& model, const SlipSettings& settings,
            const SlipState& state, double dt);

  void compute(double t, const Measurement& m, const ReferenceSample& ref, VectorXd& tau,
               Eigen::Ref<MatrixXd> diagnostics) override;
  int n_diagnostics() const override { return inner_.n_diagnostics() + 1; }  // + friction
  int nv() const override { return model_.nv(); }
  const SlipState& state() const { return state_; }
  RobustGPI& inner() { return inner_; }

 private:
  const ReferenceSample& govern(const ReferenceSample& ref);
  void bound(VectorXd& tau);
  void speed_line(VectorXd& tau, const VectorXd& p);
  void measure_yaw_rate(double phi);
  bool slides(double omega_ref) const;
  void learn(const ReferenceSample& ref, double fed);

  RobustGPI& inner_;
  RobotDynamics model_;
  SlipSettings settings_;
  SlipState state_;
  double dt_;
  ReferenceSample governed_;
  MatrixXd D_scratch_;
  VectorXd gravity_, zero_v_;
};

}  // namespace mobman
