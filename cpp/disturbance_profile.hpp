// The disturbance tau_d(t) of eqs 36-40 and of every built-in Disturbance sampled at given times
// (mirrors the sample() of mobman_pin/scenarios/disturbances.py): a sum of terms, each on one
// axis, zero before its onset and bias + amplitude sin(omega t + phase) from the onset on
// [N or N m]. A Sinusoid is one term, a SinusoidBank its terms in onset order, a Step a term of
// bias = its amplitude and amplitude 0, a NoDisturbance none, a SumDisturbance its terms' terms
// in order; the terms are added in that order, as the Python sums add their samples.
#pragma once

#include <vector>

namespace mobman {

struct DisturbanceTerm {
  int axis;                            // 0 .. nv - 1
  double onset;                        // [s]
  double bias, amplitude, omega, phase;  // [N or N m], [N or N m], [rad/s], [rad]
};

class DisturbanceProfile {
 public:
  DisturbanceProfile(int nv, std::vector<DisturbanceTerm> terms);

  int nv() const { return nv_; }
  // tau_d at the n times ts [s], row-major (n, nv).
  void sample(const double* ts, long n, double* out) const;

 private:
  int nv_;
  std::vector<DisturbanceTerm> terms_;
};

}  // namespace mobman
