#include "paper_dynamics.hpp"

#include <algorithm>

namespace mobman {

namespace {

constexpr int kArmOffset = 3;  // q = [x, y, phi, q1..q3]: the arm starts after the base pose
constexpr int kMassEntries = PaperDynamics::kVelocities * PaperDynamics::kVelocities;

// The last evaluation on this thread, with its inputs (one per thread: no sharing across
// threads, so no locking).
struct LastEvaluation {
  PaperDynamics::Parameters P{};
  std::array<double, PaperDynamics::kArmJoints> q_arm{};
  std::array<double, PaperDynamics::kVelocities> v{};
  std::array<double, kMassEntries> D{};  // row-major
  std::array<double, PaperDynamics::kVelocities> bias{};
  bool has_mass = false, has_bias = false;
};
thread_local LastEvaluation last;

template <std::size_t N>
bool same(const std::array<double, N>& kept, const double* now) {
  return std::equal(kept.begin(), kept.end(), now);
}

// True when `last` holds D_bar for (P, q_arm); otherwise `last` is re-keyed to them, empty.
bool mass_kept(const PaperDynamics::Parameters& P, const double* q_arm) {
  if (last.has_mass && same(last.q_arm, q_arm) && same(last.P, P.data())) return true;
  last.P = P;
  std::copy(q_arm, q_arm + PaperDynamics::kArmJoints, last.q_arm.begin());
  last.has_mass = last.has_bias = false;
  return false;
}

void copy_mass(Eigen::MatrixXd& D_bar) {
  for (int a = 0; a < PaperDynamics::kVelocities; ++a) {
    for (int b = 0; b < PaperDynamics::kVelocities; ++b) {
      D_bar(a, b) = last.D[a * PaperDynamics::kVelocities + b];
    }
  }
}

}  // namespace

void PaperDynamics::mass_and_bias(const Eigen::VectorXd& q, const Eigen::VectorXd& v,
                                  Eigen::MatrixXd& D_bar, Eigen::VectorXd& bias) const {
  const double* q_arm = q.data() + kArmOffset;
  if (!mass_kept(P_, q_arm)) {
    generated::reduced_mass_and_bias(P_.data(), q_arm, v.data(), last.D.data(),
                                     last.bias.data());
    last.has_mass = last.has_bias = true;
    std::copy(v.data(), v.data() + kVelocities, last.v.begin());
  } else if (!last.has_bias || !same(last.v, v.data())) {
    generated::reduced_bias(P_.data(), q_arm, v.data(), last.bias.data());
    last.has_bias = true;
    std::copy(v.data(), v.data() + kVelocities, last.v.begin());
  }
  copy_mass(D_bar);
  bias = Eigen::Map<const Eigen::VectorXd>(last.bias.data(), kVelocities);
}

void PaperDynamics::reduced_mass(const Eigen::VectorXd& q, Eigen::MatrixXd& D_bar) const {
  const double* q_arm = q.data() + kArmOffset;
  if (!mass_kept(P_, q_arm)) {
    generated::reduced_mass(P_.data(), q_arm, last.D.data());
    last.has_mass = true;
  }
  copy_mass(D_bar);
}

}  // namespace mobman
