// The closed loop on the contact plant, one control period at a time (mirrors
// mobman_pin/sim/loop/contact.py, whose Python loop steps MuJoCo between the two calls): control()
// runs the tick's control half (cpp/closed_loop.hpp, control_tick) on the measured x and writes
// MuJoCo's ctrl; after each MuJoCo sub-step, stepped() measures (cpp/contact_coupling.hpp),
// integrates p_ml and checks the period's end as ContactStepper.advance does. MuJoCo's state is
// read and written through the caller's arrays (qpos, qvel, ctrl: views of its MjData); the
// core links no MuJoCo.
#pragma once

#include "closed_loop.hpp"
#include "contact_coupling.hpp"

namespace mobman {

struct ContactLimits {
  double wheel_speed;  // a wheel spinning faster has run away [rad/s]
  double upright;      // cos(tilt_limit): a base tilted further has tipped over [-]
  long record_every;   // periods between two samples of the stepper's record
};

// The MuJoCo arrays the loop reads and writes (views of one MjData; sizes checked by the
// bindings against the layout's addresses).
struct ContactArrays {
  const double* qpos;
  const double* qvel;
  double* ctrl;
  double* x;  // the loop's state [q (nq), v (nv), p_ml]
};

class ContactLoop {
 public:
  // u, p_ml, periods: the stepper's state at the start (its last measurement, p_ml, the
  // periods it has advanced).
  ContactLoop(const RobotDynamics& robot, Controller& controller, KinematicLoop* kinematic_loop,
              LoopSettings settings, ContactCoupling coupling, ContactLimits limits,
              ContactArrays arrays, double u, double p_ml, long periods);

  // The tables and outputs of the chunk of ticks k0 .. k0 + n - 1.
  void bind(long k0, long n, const ChunkTables& tables, const ChunkOutputs& out);
  // Row i's control (ticks 1 or, with bad_input, 0); ctrl set for sub-step 0 unless i is the
  // run's last tick (no step follows it).
  ChunkResult control(long i);
  // After MuJoCo's sub-step j of row i: u, p_ml (trapezoidal rule), ctrl of sub-step j + 1; at
  // the last sub-step x measured, its checks: ContactStep flags.
  int stepped(long i, int j);

  long chunk_size() const { return n_; }
  const LoopSettings& settings() const { return settings_; }
  Controller& controller() { return controller_; }
  KinematicLoop* kinematic_loop() { return kinematic_loop_; }
  const RobotDynamics& robot() const { return robot_; }
  double u() const { return u_; }
  double p_ml() const { return p_ml_; }
  long periods() const { return periods_; }
  const ContactCoupling& coupling() const { return coupling_; }

 private:
  RobotDynamics robot_;
  Controller& controller_;
  KinematicLoop* kinematic_loop_;
  LoopSettings settings_;
  ContactCoupling coupling_;
  ContactLimits limits_;
  ContactArrays arrays_;
  double h_, u_, p_ml_;
  long periods_, k0_ = 0, n_ = 0;
  ChunkTables tables_{nullptr, nullptr, nullptr};
  ChunkOutputs out_{};
  ControlScratch scratch_;
};

}  // namespace mobman
