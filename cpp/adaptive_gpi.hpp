// The B-Spline adaptive GPI (mirrors controllers/adaptive_gpi.py, which documents the choices):
// the network maps (e / e_scale, e_f' / e_dot_scale), clipped to [-1, 1], to (omega, zeta, P) per
// axis, learning online towards y* = y0 (1 + variation rho) (eqs 32-33); the GPI of eqs 23-31
// runs with those gains.
#pragma once

#include "bspline_network.hpp"
#include "gpi.hpp"

namespace mobman {

struct AdaptiveState {
  VectorXd filter;  // the derivative filter's state y (nv)
  bool filter_started;
};

class AdaptiveGPI : public RobustGPI {
 public:
  AdaptiveGPI(const RobotDynamics& model, const VectorXd& omega, const VectorXd& zeta,
              const VectorXd& p, double dt, const GPIState& state,
              const MatrixXd& inv_scale, double variation, double filter_time,
              const BSplineNetwork& network, const AdaptiveState& adaptive);

  const BSplineNetwork& network() const { return network_; }
  const AdaptiveState& adaptive_state() const { return adaptive_; }

 protected:
  void gains(const VectorXd& e) override;

 private:
  MatrixXd nominal_, inv_scale_, x_, target_, y_;  // (nv x 3), (nv x 2), ...
  double variation_, filter_time_, dt_;
  BSplineNetwork network_;
  AdaptiveState adaptive_;
};

}  // namespace mobman
