#include "contact_loop.hpp"

#include <cmath>
#include <utility>

namespace mobman {

ContactLoop::ContactLoop(const RobotDynamics& robot, Controller& controller,
                         KinematicLoop* kinematic_loop, LoopSettings settings,
                         ContactCoupling coupling, ContactLimits limits, ContactArrays arrays,
                         double u, double p_ml, long periods)
    : robot_(robot), controller_(controller), kinematic_loop_(kinematic_loop),
      settings_(std::move(settings)), coupling_(std::move(coupling)), limits_(limits),
      arrays_(arrays), h_(settings_.dt / settings_.substeps), u_(u), p_ml_(p_ml),
      periods_(periods), scratch_(robot.nq(), robot.nv(), controller.n_diagnostics()) {}

void ContactLoop::bind(long k0, long n, const ChunkTables& tables, const ChunkOutputs& out) {
  k0_ = k0;
  n_ = n;
  tables_ = tables;
  out_ = out;
}

ChunkResult ContactLoop::control(long i) {
  const long k = k0_ + i;
  const int nq = robot_.nq(), nv = robot_.nv();
  const Eigen::Map<const VectorXd> x(arrays_.x, nq + nv + 1);
  const ChunkResult result = control_tick(robot_, controller_, kinematic_loop_, settings_, k, i,
                                          x, tables_, out_, scratch_);
  if (result.status == ChunkStatus::ok && k != settings_.n_ticks) {
    const double* tau_d = tables_.tau_d + i * (2 * settings_.substeps + 1) * nv;
    coupling_.torque(scratch_.tau, tau_d, arrays_.qvel, arrays_.ctrl);  // tau_d[0]: sub-step 0
  }
  return result;
}

int ContactLoop::stepped(long i, int j) {
  const int nq = robot_.nq(), nv = robot_.nv();
  const bool last = j == settings_.substeps - 1;
  const double u_next = last ? coupling_.measure(arrays_.qpos, arrays_.qvel, arrays_.x)
                             : coupling_.forward_speed(arrays_.qpos, arrays_.qvel);
  p_ml_ += 0.5 * h_ * (u_ + u_next);
  u_ = u_next;
  if (!last) {  // sub-step j + 1 acts with tau - tau_d[2 (j + 1)] (eq 18's stages)
    const double* tau_d =
        tables_.tau_d + (i * (2 * settings_.substeps + 1) + 2 * (j + 1)) * nv;
    coupling_.torque(scratch_.tau, tau_d, arrays_.qvel, arrays_.ctrl);
    return kStepOk;
  }
  arrays_.x[nq + nv] = p_ml_;
  ++periods_;
  int flags = periods_ % limits_.record_every == 0 ? kPeriodEnd : kStepOk;
  if (coupling_.upright() < limits_.upright) flags |= kPeriodEnd;
  for (const int address : coupling_.layout().wheel_v) {  // (NaN: MuJoCo's warnings next step)
    const double spin = arrays_.qvel[address];
    if (spin > limits_.wheel_speed || spin < -limits_.wheel_speed) flags |= kPeriodEnd;
  }
  for (int a = 0; a < nv; ++a) {  // NaN fails the comparison
    if (!(std::abs(arrays_.x[nq + a]) <= settings_.velocity_limit)) return flags | kDiverged;
  }
  return flags;
}

}  // namespace mobman
