#include "cartesian_path.hpp"

#include <cmath>

namespace mobman {

SinusoidalPath::SinusoidalPath(const Eigen::Vector3d& offset, const Eigen::Vector3d& amplitude,
                               const Eigen::Vector3d& omega, const Eigen::Vector3d& phase)
    : offset_(offset), amplitude_(amplitude), omega_(omega), phase_(phase),
      rate_(amplitude.cwiseProduct(omega)) {}

void SinusoidalPath::sample(const double* ts, long n, double* out) const {
  constexpr int kSpace = 3;  // x, y, z
  for (long i = 0; i < n; ++i) {
    double* h = out + i * 2 * kSpace;
    double* hd = h + kSpace;
    for (int c = 0; c < kSpace; ++c) {  // eqs 45-46
      const double arg = ts[i] * omega_[c] + phase_[c];
      h[c] = offset_[c] + amplitude_[c] * std::sin(arg);
      hd[c] = rate_[c] * std::cos(arg);
    }
  }
}

}  // namespace mobman
