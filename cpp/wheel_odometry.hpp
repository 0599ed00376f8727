// The wheel encoders of the reduced plant and the dead reckoning of the base from them (mirror
// Encoders and Odometry in mobman_pin/sim/realism.py).
//
// The reduced plant's wheels roll without slip, so their angles are eq 3 integrated:
// theta = W [p_ml, phi - phi_0], their rates W [u, omega], W (n_wheels, 2) the wheel-rate map.
// The odometry takes each tick's increments d theta, solves eq 3 for the distance ds of O along
// the heading and the heading change dphi by least squares ([ds, dphi] = W+ d theta), moves O
// along the arc of constant curvature (by ds sinc(dphi / 2) at phi + dphi / 2) and puts the base
// point h_p l_p ahead of O; it starts from the true pose.
#pragma once

#include <Eigen/Dense>

namespace mobman {

// W (n_wheels, 2) and its pseudo-inverse W+ (2, n_wheels): a few wheels, every tick.
using WheelMap = Eigen::Matrix<double, Eigen::Dynamic, 2>;
using WheelInverse = Eigen::Matrix<double, 2, Eigen::Dynamic>;

class RollingEncoders {
 public:
  explicit RollingEncoders(WheelMap wheel_map);

  int n_wheels() const { return static_cast<int>(wheel_map_.rows()); }
  // Angles [rad] and spin rates [rad/s] (n_wheels) at the plant state x = [q, v, p_ml].
  void read(const Eigen::Ref<const Eigen::VectorXd>& x, int nq, int nv, Eigen::VectorXd& angles,
            Eigen::VectorXd& rates);

 private:
  WheelMap wheel_map_;
  double phi0_ = 0.0;
  bool started_ = false;
};

class Odometry {
 public:
  // inverse: W+ (2, n_wheels), [u, omega] of the wheel rates; l_p: O to h_p [m].
  Odometry(WheelInverse inverse, double l_p, int nq, int nv);

  // This tick's encoder angles (the first call: the start pose from x).
  void update(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& angles);
  // The odometric x, y, phi, u, omega, p_ml into the measured state xm, in place.
  void write(Eigen::Ref<Eigen::VectorXd> xm, const Eigen::VectorXd& rates) const;

 private:
  WheelInverse inverse_;
  double l_p_;
  int nq_, nv_;
  Eigen::VectorXd angles_;
  bool started_ = false;
  double x_O_ = 0.0, y_O_ = 0.0, phi_ = 0.0, s_ = 0.0;
};

}  // namespace mobman
