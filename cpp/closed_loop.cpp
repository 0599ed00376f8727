#include "closed_loop.hpp"

#include <algorithm>
#include <cmath>

namespace mobman {

ChunkResult run_chunk(Plant& plant, Controller& controller, KinematicLoop* kinematic_loop,
                      const LoopSettings& settings, long k0, long n, VectorXd& x,
                      const ChunkTables& tables, const ChunkOutputs& out) {
  RobotDynamics& robot = plant.robot();
  const int nq = robot.nq(), nv = robot.nv(), nd = controller.n_diagnostics();
  const int stages = 2 * settings.substeps + 1;
  const double h = settings.dt / settings.substeps;
  VectorXd q(nq), v(nv), p(nv), q_meas(nq), p_meas(nv), v_meas(nv), tau(nv);
  ReferenceSample ref{VectorXd(nv), VectorXd(nv), VectorXd(nv)};
  MatrixXd diagnostics = MatrixXd::Zero(nd, nv);
  const bool saturate = settings.saturation.size() > 0;
  for (long i = 0; i < n; ++i) {
    const long k = k0 + i;
    const double t = k * settings.dt;
    q = x.head(nq);
    v = x.segment(nq, nv);
    p << x[nq + nv], q.tail(nq - 2);  // p = [p_ml, phi, q1..qn] (eq 21)
    p_meas = p;
    q_meas = q;
    v_meas = v;
    if (tables.noise != nullptr) {  // the same noise on phi in p and in q
      const Eigen::Map<const VectorXd> n_p(tables.noise + i * 2 * nv, nv),
          n_v(tables.noise + (i * 2 + 1) * nv, nv);
      p_meas += n_p;
      q_meas.tail(nq - 2) += n_p.tail(nv - 1);
      v_meas += n_v;
    }
    if (kinematic_loop != nullptr) {
      const Eigen::Map<const Eigen::Vector3d> h_ref(tables.reference + i * 6),
          hd_ref(tables.reference + i * 6 + 3);
      kinematic_loop->step(q_meas, h_ref, hd_ref, settings.dt, ref);
      Eigen::Map<Eigen::Vector3d>(out.h_ref + i * 3) = h_ref;
      Eigen::Map<Eigen::Vector3d>(out.ee_error + i * 3) = kinematic_loop->h() - h_ref;
      if (k % settings.stride == 0) Eigen::Map<Eigen::Vector3d>(out.h + i * 3) =
          robot.ee_position(q);
    } else {
      const double* row = tables.reference + i * 3 * nv;
      ref.p = Eigen::Map<const VectorXd>(row, nv);
      ref.dp = Eigen::Map<const VectorXd>(row + nv, nv);
      ref.ddp = Eigen::Map<const VectorXd>(row + 2 * nv, nv);
    }
    controller.compute(t, Measurement{p_meas, q_meas, v_meas}, ref, tau, diagnostics);
    for (int a = 0; a < nv && saturate; ++a) {  // NaN stays NaN (as numpy's minimum, maximum)
      if (!std::isnan(tau[a])) {
        tau[a] = std::min(std::max(tau[a], -settings.saturation[a]), settings.saturation[a]);
      }
    }
    for (int a = 0; a < nv; ++a) {
      if (!std::isfinite(tau[a])) return {i, ChunkStatus::bad_input, a, tau[a]};
    }
    Eigen::Map<VectorXd>(out.q + i * nq, nq) = q;
    Eigen::Map<VectorXd>(out.v + i * nv, nv) = v;
    Eigen::Map<VectorXd>(out.p + i * nv, nv) = p;
    Eigen::Map<VectorXd>(out.p_ref + i * nv, nv) = ref.p;
    Eigen::Map<VectorXd>(out.tau + i * nv, nv) = tau;
    if (nd > 0) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          out.diagnostics + i * nd * nv, nd, nv) = diagnostics;
    }
    if (k == settings.n_ticks) return {i + 1, ChunkStatus::ok, 0, 0.0};
    plant.advance(x, tau, tables.tau_d + i * stages * nv, settings.substeps, h);
    const bool finite = x.allFinite();
    if (!finite || x.segment(nq, nv).cwiseAbs().maxCoeff() > settings.velocity_limit) {
      return {i + 1, ChunkStatus::diverged, 0, 0.0};
    }
  }
  return {n, ChunkStatus::ok, 0, 0.0};
}

}  // namespace mobman
