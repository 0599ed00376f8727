// The realism between the controller and the plant inside the compiled tick (mirrors Realism in
// mobman_pin/sim/realism.py), composed of the pieces that are on:
// - sensing: the base pose from wheel odometry (cpp/wheel_odometry.hpp), then the delay of
//   Sensing.delay control periods (cpp/delay_line.hpp); the noise is the loop's, added after;
// - actuation: after the loop's saturation, the first-order lag (cpp/actuator_lag.hpp), then the
//   motors' torque-speed lines at the rates of the tick's start (cpp/motor_lines.hpp).
// The wheel encoders are those of the reduced plant (no slip: eq 3 integrated).
#pragma once

#include <Eigen/Dense>
#include <optional>

#include "actuator_lag.hpp"
#include "delay_line.hpp"
#include "motor_lines.hpp"
#include "wheel_odometry.hpp"

namespace mobman {

// Odometry's error so far: |h_p - h_p true| [m] and |phi - phi true| [rad], largest and last.
struct OdometryDrift {
  double position_max = 0.0, position_final = 0.0, heading_max = 0.0, heading_final = 0.0;
};

class Realism {
 public:
  Realism(int nq, int nv, long delay);

  int nq() const { return nq_; }
  int nv() const { return nv_; }
  // The pieces, each switched on once before the run (the wheels' pieces need the encoders).
  void use_encoders(RollingEncoders encoders);
  void use_odometry(Odometry odometry);
  void use_lag(ActuatorLag lag) { lag_.emplace(std::move(lag)); }
  void use_motor_lines(MotorLines lines) { lines_.emplace(std::move(lines)); }
  bool has_encoders() const { return encoders_.has_value(); }
  int n_wheels() const { return encoders_.has_value() ? encoders_->n_wheels() : 0; }

  // The state the controller measures at tick k, [q, v, p_ml] before noise, or nullptr when
  // sensing is the truth; x the plant's. Once per tick (it reads the encoders, steps the
  // odometry).
  const Eigen::VectorXd* measure(long k, const Eigen::Ref<const Eigen::VectorXd>& x);
  // The torque the plant gets this tick for the saturated command tau (nv), in place.
  void actuate(Eigen::VectorXd& tau, const Eigen::Ref<const Eigen::VectorXd>& x);
  const OdometryDrift& drift() const { return drift_; }

 private:
  void track_drift(const Eigen::Ref<const Eigen::VectorXd>& xm,
                   const Eigen::Ref<const Eigen::VectorXd>& x);

  int nq_, nv_;
  long delay_;
  DelayLine delay_line_;
  std::optional<RollingEncoders> encoders_;
  std::optional<Odometry> odometry_;
  std::optional<ActuatorLag> lag_;
  std::optional<MotorLines> lines_;
  Eigen::VectorXd angles_, rates_, measured_;
  OdometryDrift drift_;
};

}  // namespace mobman
