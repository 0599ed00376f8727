// The closed loop at the control period (mirrors mobman_pin/sim/loop/python.py): measure
// (with the noise drawn beforehand), take the reference (a joint-space table, or the kinematic loop
// of eq 42 on a path table), compute tau, saturate, hold it while the plant advances (eq 18, RK4).
// It runs one chunk of ticks; Python samples the tables, keeps the metrics and the record.
#pragma once

#include "controller.hpp"
#include "kinematic_loop.hpp"
#include "loop_status.hpp"
#include "plant.hpp"
#include "realism.hpp"

namespace mobman {

struct LoopSettings {
  double dt;              // control period [s]
  int substeps;           // RK4 steps of the plant per period
  long n_ticks;           // the run's last tick (no plant step after it)
  long stride;            // ticks between recorded samples (the plant's h is computed there)
  double velocity_limit;  // |v_i| beyond it the run has diverged
  VectorXd saturation;    // |tau_i| <= saturation_i, or empty
};

// Row-major tables and outputs of one chunk of n ticks, as numpy lays them out.
struct ChunkTables {
  const double* reference;  // joint: (n, 3, nv) p*, p*', p*''; Cartesian: (n, 2, 3) h*, h*'
  const double* tau_d;      // (n, 2 substeps + 1, nv) at t + m h / 2
  const double* noise;      // (n, 2, nv): position then velocity noise, or nullptr
};

struct ChunkOutputs {
  double *q, *v, *p, *p_ref, *tau, *diagnostics;  // (n, nq), (n, nv) x 4, (n, n_diag, nv)
  double *h, *h_ref, *ee_error;                   // Cartesian runs: (n, 3) each, else nullptr
};

struct ChunkResult {
  long ticks;          // ticks completed and written
  ChunkStatus status;  // bad_input: tau non-finite at the next tick; diverged: after the last
  int axis;            // bad_input: first non-finite axis of tau
  double value;        // ... and its value
};

// realism: the delay, odometry, lag and motor lines between controller and plant, or nullptr.
ChunkResult run_chunk(Plant& plant, Controller& controller, KinematicLoop* kinematic_loop,
                      const LoopSettings& settings, long k0, long n, VectorXd& x,
                      const ChunkTables& tables, const ChunkOutputs& out,
                      Realism* realism = nullptr);

// The working vectors of one tick's control, sized from the model once.
struct ControlScratch {
  ControlScratch(int nq, int nv, int n_diagnostics);
  VectorXd q, v, p, q_meas, p_meas, v_meas, tau;
  ReferenceSample ref;
  MatrixXd diagnostics;
};

// The control half of tick k (row i of the chunk): measure x (the realism's odometry and delay,
// then the noise), take the reference, compute tau, saturate, actuate (the realism's lag and
// motor lines), write row i of the outputs (q, v, p: the plant's truth); tau is left in
// scratch.tau. Returns ok, or bad_input (ticks = 0) when tau is not finite. run_chunk and the
// contact loop (cpp/contact_loop.hpp) both run it; the plant step after it is theirs.
ChunkResult control_tick(RobotDynamics& robot, Controller& controller,
                         KinematicLoop* kinematic_loop, const LoopSettings& settings, long k,
                         long i, const Eigen::Ref<const VectorXd>& x, const ChunkTables& tables,
                         const ChunkOutputs& out, ControlScratch& scratch,
                         Realism* realism = nullptr);

}  // namespace mobman
