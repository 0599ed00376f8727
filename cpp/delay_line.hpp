// The measurement delay of Sensing.delay (mirrors the ring buffer of Realism.measured_state in
// mobman_pin/sim/realism.py): the controller at tick k is given the measured state of tick
// k - delay, and before the first delay ticks the one of the run's first tick.
#pragma once

#include <Eigen/Dense>

namespace mobman {

class DelayLine {
 public:
  // delay [control periods] >= 0; size: of one measured state (nq + nv + 1).
  DelayLine(long delay, int size);

  // The slot of tick k, to be written with this tick's measured state.
  Eigen::Ref<Eigen::VectorXd> slot(long k) { return ring_.col(k % (delay_ + 1)); }
  // The state the controller is given at tick k, once slot(k) is written.
  Eigen::Ref<const Eigen::VectorXd> delayed(long k);

 private:
  long delay_;
  Eigen::MatrixXd ring_;  // (size, delay + 1): a measured state per column
  Eigen::VectorXd first_;
  bool started_ = false;
};

}  // namespace mobman
