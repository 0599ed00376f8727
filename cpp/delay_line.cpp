#include "delay_line.hpp"

namespace mobman {

DelayLine::DelayLine(long delay, int size)
    : delay_(delay), ring_(Eigen::MatrixXd::Zero(size, delay + 1)), first_(size) {}

Eigen::Ref<const Eigen::VectorXd> DelayLine::delayed(long k) {
  if (!started_) {  // the run's first measurement stands in for those before it
    first_ = ring_.col(k % (delay_ + 1));
    started_ = true;
  }
  if (delay_ == 0) return ring_.col(0);
  if (k < delay_) return first_;
  return ring_.col((k - delay_) % (delay_ + 1));
}

}  // namespace mobman
