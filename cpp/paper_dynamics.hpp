// The generated reduced dynamics of the paper's robot (cpp/generated_dynamics.*, eqs 13-18) as
// the plant and the controllers call them: D_bar and C_bar v + G_bar at (q, v), the robot's
// numbers P passed at run time (mobman_pin/robot/paper_parameters.py reads them from its
// Pinocchio model), so one function serves every parameter set and mismatch draw.
//
// The last D_bar (and C_bar v + G_bar) computed on a thread is kept with its inputs (P, q1..q3,
// v): a controller and the plant's first RK4 stage that evaluate the same model at the same
// state share one evaluation (the same numbers as two, as the functions are deterministic).
#pragma once

#include <Eigen/Core>
#include <array>

#include "generated_dynamics.hpp"

namespace mobman {

class PaperDynamics {
 public:
  static constexpr int kParameters = generated::kParameters;
  static constexpr int kArmJoints = generated::kArmJoints;
  static constexpr int kVelocities = generated::kVelocities;
  using Parameters = std::array<double, kParameters>;

  explicit PaperDynamics(const Parameters& P) : P_(P) {}

  // D_bar (kVelocities x kVelocities) and C_bar v + G_bar (kVelocities) at the paper's q
  // (3 + kArmJoints: only q1..q3 enter) and v (eq 17).
  void mass_and_bias(const Eigen::VectorXd& q, const Eigen::VectorXd& v, Eigen::MatrixXd& D_bar,
                     Eigen::VectorXd& bias) const;
  // D_bar alone: what a positions-only controller needs.
  void reduced_mass(const Eigen::VectorXd& q, Eigen::MatrixXd& D_bar) const;
  const Parameters& parameters() const { return P_; }

 private:
  Parameters P_;
};

}  // namespace mobman
