#include "closed_loop.hpp"

#include <algorithm>
#include <cmath>

namespace mobman {

ControlScratch::ControlScratch(int nq, int nv, int n_diagnostics)
    : q(nq), v(nv), p(nv), q_meas(nq), p_meas(nv), v_meas(nv), tau(nv),
      ref{VectorXd(nv), VectorXd(nv), VectorXd(nv)},
      diagnostics(MatrixXd::Zero(n_diagnostics, nv)) {}

ChunkResult control_tick(RobotDynamics& robot, Controller& controller,
                         KinematicLoop* kinematic_loop, const LoopSettings& settings, long k,
                         long i, const Eigen::Ref<const VectorXd>& x, const ChunkTables& tables,
                         const ChunkOutputs& out, ControlScratch& s, Realism* realism) {
  const int nq = robot.nq(), nv = robot.nv(), nd = controller.n_diagnostics();
  const double t = k * settings.dt;
  s.q = x.head(nq);
  s.v = x.segment(nq, nv);
  s.p << x[nq + nv], s.q.tail(nq - 2);  // p = [p_ml, phi, q1..qn] (eq 21)
  const VectorXd* measured = realism != nullptr ? realism->measure(k, x) : nullptr;
  if (measured != nullptr) {  // odometry, delay: the state the controller is given
    s.q_meas = measured->head(nq);
    s.v_meas = measured->segment(nq, nv);
    s.p_meas << (*measured)[nq + nv], s.q_meas.tail(nq - 2);
  } else {
    s.p_meas = s.p;
    s.q_meas = s.q;
    s.v_meas = s.v;
  }
  if (tables.noise != nullptr) {  // the same noise on phi in p and in q
    const Eigen::Map<const VectorXd> n_p(tables.noise + i * 2 * nv, nv),
        n_v(tables.noise + (i * 2 + 1) * nv, nv);
    s.p_meas += n_p;
    s.q_meas.tail(nq - 2) += n_p.tail(nv - 1);
    s.v_meas += n_v;
  }
  if (kinematic_loop != nullptr) {
    const Eigen::Map<const Eigen::Vector3d> h_ref(tables.reference + i * 6),
        hd_ref(tables.reference + i * 6 + 3);
    kinematic_loop->step(s.q_meas, h_ref, hd_ref, settings.dt, s.ref);
    Eigen::Map<Eigen::Vector3d>(out.h_ref + i * 3) = h_ref;
    Eigen::Map<Eigen::Vector3d>(out.ee_error + i * 3) = kinematic_loop->h() - h_ref;
    if (k % settings.stride == 0) Eigen::Map<Eigen::Vector3d>(out.h + i * 3) =
        robot.ee_position(s.q);
  } else {
    const double* row = tables.reference + i * 3 * nv;
    s.ref.p = Eigen::Map<const VectorXd>(row, nv);
    s.ref.dp = Eigen::Map<const VectorXd>(row + nv, nv);
    s.ref.ddp = Eigen::Map<const VectorXd>(row + 2 * nv, nv);
  }
  VectorXd& tau = s.tau;
  controller.compute(t, Measurement{s.p_meas, s.q_meas, s.v_meas}, s.ref, tau, s.diagnostics);
  const bool saturate = settings.saturation.size() > 0;
  for (int a = 0; a < nv && saturate; ++a) {  // NaN stays NaN (as numpy's minimum, maximum)
    if (!std::isnan(tau[a])) {
      tau[a] = std::min(std::max(tau[a], -settings.saturation[a]), settings.saturation[a]);
    }
  }
  for (int a = 0; a < nv; ++a) {
    if (!std::isfinite(tau[a])) return {0, ChunkStatus::bad_input, a, tau[a]};
  }
  if (realism != nullptr) realism->actuate(tau, x);  // lag, motor lines: what the plant gets
  Eigen::Map<VectorXd>(out.q + i * nq, nq) = s.q;
  Eigen::Map<VectorXd>(out.v + i * nv, nv) = s.v;
  Eigen::Map<VectorXd>(out.p + i * nv, nv) = s.p;
  Eigen::Map<VectorXd>(out.p_ref + i * nv, nv) = s.ref.p;
  Eigen::Map<VectorXd>(out.tau + i * nv, nv) = tau;
  if (nd > 0) {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        out.diagnostics + i * nd * nv, nd, nv) = s.diagnostics;
  }
  return {1, ChunkStatus::ok, 0, 0.0};
}

ChunkResult run_chunk(Plant& plant, Controller& controller, KinematicLoop* kinematic_loop,
                      const LoopSettings& settings, long k0, long n, VectorXd& x,
                      const ChunkTables& tables, const ChunkOutputs& out, Realism* realism) {
  RobotDynamics& robot = plant.robot();
  const int nq = robot.nq(), nv = robot.nv();
  const int stages = 2 * settings.substeps + 1;
  const double h = settings.dt / settings.substeps;
  ControlScratch scratch(nq, nv, controller.n_diagnostics());
  for (long i = 0; i < n; ++i) {
    const long k = k0 + i;
    const ChunkResult control = control_tick(robot, controller, kinematic_loop, settings, k, i,
                                             x, tables, out, scratch, realism);
    if (control.status != ChunkStatus::ok) return {i, control.status, control.axis,
                                                   control.value};
    if (k == settings.n_ticks) return {i + 1, ChunkStatus::ok, 0, 0.0};
    plant.advance(x, scratch.tau, tables.tau_d + i * stages * nv, settings.substeps, h);
    const bool finite = x.allFinite();
    if (!finite || x.segment(nq, nv).cwiseAbs().maxCoeff() > settings.velocity_limit) {
      return {i + 1, ChunkStatus::diverged, 0, 0.0};
    }
  }
  return {n, ChunkStatus::ok, 0, 0.0};
}

}  // namespace mobman
