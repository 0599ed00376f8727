#include "motor_lines.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace mobman {

namespace {

// tau clipped to one motor's band at rate w (as _line in mobman_pin/sim/realism.py).
double line(double tau, double w, double stall, double inverse_top) {
  const double r = w * inverse_top;  // w / w_max (0 without a top speed)
  const double inf = std::numeric_limits<double>::infinity();
  double hi, lo;
  if (stall == inf) {
    hi = r < 1.0 ? inf : 0.0;
    lo = r > -1.0 ? -inf : 0.0;
  } else {
    hi = stall * std::min(1.0, std::max(-1.0, 1.0 - r));
    lo = stall * std::min(1.0, std::max(-1.0, -1.0 - r));
  }
  return std::min(std::max(tau, lo), hi);
}

}  // namespace

MotorLines::MotorLines(MotorLineTables tables) : t_(std::move(tables)) {}

void MotorLines::clip(Eigen::VectorXd& tau, const Eigen::Ref<const Eigen::VectorXd>& v,
                      const Eigen::VectorXd& wheel_rates) {
  if (t_.arm_on) {
    for (Eigen::Index a = 0; a < t_.arm_stall.size(); ++a) {
      tau[2 + a] = line(tau[2 + a], v[2 + a], t_.arm_stall[a], t_.arm_inverse_top[a]);
    }
  }
  if (t_.wheels_on) {
    const double force = tau[0], torque = tau[1];
    tau[0] = tau[1] = 0.0;
    for (Eigen::Index w = 0; w < t_.to_wheels.rows(); ++w) {
      const double wheel = line(t_.to_wheels(w, 0) * force + t_.to_wheels(w, 1) * torque,
                                wheel_rates[w], t_.wheel_stall[w], t_.wheel_inverse_top[w]);
      tau[0] += t_.from_wheels(0, w) * wheel;
      tau[1] += t_.from_wheels(1, w) * wheel;
    }
  }
}

}  // namespace mobman
