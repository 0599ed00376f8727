#include "disturbance_profile.hpp"

#include <cmath>
#include <utility>

namespace mobman {

DisturbanceProfile::DisturbanceProfile(int nv, std::vector<DisturbanceTerm> terms)
    : nv_(nv), terms_(std::move(terms)) {}

void DisturbanceProfile::sample(const double* ts, long n, double* out) const {
  for (long i = 0; i < n; ++i) {
    const double t = ts[i];
    double* row = out + i * nv_;
    for (int a = 0; a < nv_; ++a) row[a] = 0.0;
    for (const DisturbanceTerm& term : terms_) {  // eqs 36-40: zero before the onset
      if (t >= term.onset) {
        row[term.axis] += term.bias + term.amplitude * std::sin(term.omega * t + term.phase);
      }
    }
  }
}

}  // namespace mobman
