#include "bezier_reference.hpp"

namespace mobman {

namespace {

struct Step {
  double b, db, d2b;  // B, dB/dtau, d2B/dtau2 (dimensionless)
};

// Eq 35 as corrected (mirrors _bezier, the scalar path): B = 0 before and 1 after with zero
// derivatives; the polynomial in tau up to 1/2, 1 - B in s = 1 - tau above (no cancellation near
// 1); the powers by products in the same order, so that both give the same numbers.
Step bezier(double tau) {
  if (tau <= 0.0) return {0.0, 0.0, 0.0};
  if (tau >= 1.0) return {1.0, 0.0, 0.0};
  const double s = 1.0 - tau;
  const double t3 = tau * tau * tau;
  double s4 = s * s;
  s4 *= s4;
  double b;
  if (tau <= 0.5) {
    const double poly =
        252.0 + tau * (-1050.0 + tau * (1800.0 + tau * (-1575.0 + tau * (700.0 - 126.0 * tau))));
    b = t3 * tau * tau * poly;
  } else {
    b = 1.0 - s4 * s * s * (210.0 + s * (-720.0 + s * (945.0 + s * (-560.0 + s * 126.0))));
  }
  const double db = 1260.0 * t3 * tau * s4 * s;
  const double d2b = 1260.0 * t3 * s4 * (4.0 - 9.0 * tau);
  return {b, db, d2b};
}

// Eq 34 on one segment at t (mirrors BezierSegment._evaluate): Pi_0 up to T1, Pi_f from T2,
// Pi_0 + (Pi_f - Pi_0) B((t - T1) / (T2 - T1)) between, and its two time derivatives.
void evaluate(const BezierSegment& segment, double t, double& p, double& dp, double& ddp) {
  if (t <= segment.t1 || t >= segment.t2) {
    p = t <= segment.t1 ? segment.start : segment.end;
    dp = ddp = 0.0;
    return;
  }
  const double inv_T = 1.0 / (segment.t2 - segment.t1);
  const Step step = bezier((t - segment.t1) * inv_T);
  const double delta = segment.end - segment.start;
  p = segment.start + delta * step.b;
  dp = delta * step.db * inv_T;
  ddp = delta * step.d2b * inv_T * inv_T;
}

}  // namespace

BezierReference::BezierReference(const Eigen::VectorXd& initial,
                                 std::vector<BezierSegment> segments)
    : initial_(initial), axes_(initial.size()) {
  for (const BezierSegment& segment : segments) axes_[segment.axis].push_back(segment);
}

void BezierReference::sample(const double* ts, long n, double* out) const {
  const int nv = this->nv();
  for (long i = 0; i < n; ++i) {
    const double t = ts[i];
    double* p = out + i * 3 * nv;
    double* dp = p + nv;
    double* ddp = dp + nv;
    for (int a = 0; a < nv; ++a) {  // (mirrors AxisProfile._evaluate)
      const std::vector<BezierSegment>& segments = axes_[a];
      auto owner = segments.rbegin();  // the last segment with t1 <= t owns t
      while (owner != segments.rend() && t < owner->t1) ++owner;
      if (owner == segments.rend()) {
        p[a] = initial_[a];
        dp[a] = ddp[a] = 0.0;
      } else {
        evaluate(*owner, t, p[a], dp[a], ddp[a]);
      }
    }
  }
}

}  // namespace mobman
