// The joint-space reference of eq 34 sampled at given times (mirrors BezierReference.evaluate
// in mobman_pin/scenarios/references.py, the same numbers; its vectorised sample() agrees to
// rounding): on each of the nv = 2 + n axes the value holds `initial` until the axis' first
// segment; a segment takes it from `start` to `end` between T1 and T2 by the smooth step of
// eq 35 as corrected there (docs/conventions.md, reading 1), holds `end` after T2, and owns every
// t >= its T1 until the next segment's T1.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace mobman {

struct BezierSegment {
  int axis;          // 0 .. nv - 1
  double start, end;  // Pi_0, Pi_f [m or rad]
  double t1, t2;      // T1 < T2 [s]
};

class BezierReference {
 public:
  // segments: of each axis in time order (t1 >= the previous t2), as AxisProfile holds them.
  BezierReference(const Eigen::VectorXd& initial, std::vector<BezierSegment> segments);

  int nv() const { return static_cast<int>(initial_.size()); }
  // (p*, p*', p*'') at the n times ts [s], row-major (n, 3, nv), as the loop's table holds them.
  void sample(const double* ts, long n, double* out) const;

 private:
  Eigen::VectorXd initial_;
  std::vector<std::vector<BezierSegment>> axes_;  // the segments of each axis
};

}  // namespace mobman
