// The Cartesian path of eqs 45-46 sampled at given times (mirrors SinusoidalPath.sample in
// mobman_pin/scenarios/references.py): h*_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i),
// i in (x, y, z) [m], and h*'_i = amplitude_i omega_i cos(omega_i t + phase_i) [m/s]; h*'' is
// not sampled (the kinematic loop of eq 42 reads h* and h*' only).
#pragma once

#include <Eigen/Core>

namespace mobman {

class SinusoidalPath {
 public:
  SinusoidalPath(const Eigen::Vector3d& offset, const Eigen::Vector3d& amplitude,
                 const Eigen::Vector3d& omega, const Eigen::Vector3d& phase);

  // (h*, h*') at the n times ts [s], row-major (n, 2, 3), as the loop's path table holds them.
  void sample(const double* ts, long n, double* out) const;

 private:
  Eigen::Vector3d offset_, amplitude_, omega_, phase_;
  Eigen::Vector3d rate_;  // amplitude omega [m/s], as numpy forms it before the cosine
};

}  // namespace mobman
