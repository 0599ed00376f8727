#include "bezier_reference.hpp"

#include <algorithm>
#include <cmath>

namespace mobman {

namespace {

struct Step {
  double b, db, d2b;  // B, dB/dtau, d2B/dtau2 (dimensionless)
};

// Eq 35 as corrected (mirrors _bezier_array): tau clipped to [0, 1], the polynomial in tau below
// 1/2 and 1 - B in s = 1 - tau above (no cancellation near 1). The powers are std::pow, as
// numpy's ** calls it, so that both give the same numbers; B(0) = 0 and B(1) = 1 exactly.
Step bezier(double tau) {
  tau = std::min(std::max(tau, 0.0), 1.0);
  if (tau == 0.0) return {0.0, 0.0, 0.0};
  if (tau == 1.0) return {1.0, 0.0, 0.0};
  const double s = 1.0 - tau;
  double b;  // (one branch of the two numpy computes and picks from)
  if (tau <= 0.5) {
    b = std::pow(tau, 5) *
        (252.0 + tau * (-1050.0 + tau * (1800.0 + tau * (-1575.0 + tau * (700.0 - 126.0 * tau)))));
  } else {
    b = 1.0 - std::pow(s, 6) * (210.0 + s * (-720.0 + s * (945.0 + s * (-560.0 + s * 126.0))));
  }
  const double db = 1260.0 * std::pow(tau, 4) * std::pow(s, 5);
  const double d2b = 1260.0 * std::pow(tau, 3) * std::pow(s, 4) * (4.0 - 9.0 * tau);
  return {b, db, d2b};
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
    for (int a = 0; a < nv; ++a) {
      const std::vector<BezierSegment>& segments = axes_[a];
      auto owner = segments.rend();  // the last segment with t1 <= t owns t
      for (auto it = segments.rbegin(); it != segments.rend(); ++it) {
        if (t >= it->t1) {
          owner = it;
          break;
        }
      }
      if (owner == segments.rend()) {
        p[a] = initial_[a];
        dp[a] = 0.0;
        ddp[a] = 0.0;
        continue;
      }
      // eq 34: Pi_0 + (Pi_f - Pi_0) B((t - T1) / (T2 - T1)) and its two time derivatives
      const double inv_T = 1.0 / (owner->t2 - owner->t1);
      const Step step = bezier((t - owner->t1) * inv_T);
      const double delta = owner->end - owner->start;
      p[a] = owner->start + delta * step.b;
      dp[a] = delta * step.db * inv_T;
      ddp[a] = delta * step.d2b * inv_T * inv_T;
    }
  }
}

}  // namespace mobman
