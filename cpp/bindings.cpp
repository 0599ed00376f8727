// Python bindings of the compiled closed loop: thin, typed, keyword names as in the Python rooms.
// Python (mobman_pin/_compiled.py) validates, builds these objects and reads their state back.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <optional>

#include "adaptive_gpi.hpp"
#include "closed_loop.hpp"
#include "pd_like.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace mobman;

using Array = nb::ndarray<double, nb::c_contig, nb::device::cpu>;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

double* data_or_null(const std::optional<Array>& a) {
  return a.has_value() ? a->data() : nullptr;
}

RobotSpec robot_spec(const Eigen::VectorXi& kinds, const RowMatrix& axes,
                     const Eigen::VectorXi& parents, const RowMatrix& rotations,
                     const RowMatrix& translations, const Eigen::VectorXd& masses,
                     const RowMatrix& levers, const RowMatrix& inertias, int ee_parent,
                     const Eigen::Matrix3d& ee_rotation, const Eigen::Vector3d& ee_translation,
                     const Eigen::Vector3d& gravity, const std::vector<int>& arm_q,
                     const std::vector<int>& arm_v, double l_p,
                     const Eigen::MatrixXd& wheel_inertia) {
  RobotSpec spec;
  for (int i = 0; i < kinds.size(); ++i) {
    JointSpec j;
    j.kind = static_cast<JointSpec::Kind>(kinds[i]);
    j.axis = axes.row(i).transpose();
    j.parent = parents[i];
    j.rotation = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        rotations.row(i).data());
    j.translation = translations.row(i).transpose();
    j.mass = masses[i];
    j.lever = levers.row(i).transpose();
    j.inertia = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        inertias.row(i).data());
    spec.joints.push_back(j);
  }
  spec.ee_parent = ee_parent;
  spec.ee_rotation = ee_rotation;
  spec.ee_translation = ee_translation;
  spec.gravity = gravity;
  spec.arm_q = arm_q;
  spec.arm_v = arm_v;
  spec.l_p = l_p;
  spec.wheel_inertia = wheel_inertia;
  return spec;
}

GPIState gpi_state(const Eigen::MatrixXd& states, const Eigen::MatrixXd& integrands,
                   bool started) {
  return GPIState{states, integrands, started};
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "The compiled closed loop of mobman_pin (see mobman_pin/_compiled.py).";

  nb::class_<RobotDynamics>(m, "RobotDynamics")
      .def("__init__", [](RobotDynamics* self, const Eigen::VectorXi& kinds,
                          const RowMatrix& axes, const Eigen::VectorXi& parents,
                          const RowMatrix& rotations, const RowMatrix& translations,
                          const Eigen::VectorXd& masses, const RowMatrix& levers,
                          const RowMatrix& inertias, int ee_parent,
                          const Eigen::Matrix3d& ee_rotation,
                          const Eigen::Vector3d& ee_translation, const Eigen::Vector3d& gravity,
                          const std::vector<int>& arm_q, const std::vector<int>& arm_v,
                          double l_p, const Eigen::MatrixXd& wheel_inertia) {
             new (self) RobotDynamics(robot_spec(kinds, axes, parents, rotations,
                                                 translations, masses, levers, inertias,
                                                 ee_parent, ee_rotation, ee_translation, gravity,
                                                 arm_q, arm_v, l_p, wheel_inertia));
           },
           "kinds"_a, "axes"_a, "parents"_a, "rotations"_a, "translations"_a, "masses"_a,
           "levers"_a, "inertias"_a, "ee_parent"_a, "ee_rotation"_a, "ee_translation"_a,
           "gravity"_a, "arm_q"_a, "arm_v"_a, "l_p"_a, "wheel_inertia"_a)
      .def_prop_ro("nq", &RobotDynamics::nq)
      .def_prop_ro("nv", &RobotDynamics::nv)
      .def("mass_and_bias", [](RobotDynamics& r, const Eigen::VectorXd& q,
                               const Eigen::VectorXd& v) {
             Eigen::MatrixXd D(r.nv(), r.nv());
             Eigen::VectorXd bias(r.nv());
             r.mass_and_bias(q, v, D, bias);
             return std::make_tuple(D, bias);
           }, "q"_a, "v"_a)
      .def("ee_position_and_jacobian", [](RobotDynamics& r, const Eigen::VectorXd& q) {
             Eigen::Vector3d h;
             Eigen::MatrixXd J(3, r.nv());
             r.ee_position_and_jacobian(q, h, J);
             return std::make_tuple(Eigen::VectorXd(h), J);
           }, "q"_a);

  nb::class_<Plant>(m, "Plant")
      .def(nb::init<const RobotDynamics&>(), "robot"_a)
      .def("advance", [](Plant& plant, Array x, const Eigen::VectorXd& tau, Array tau_d,
                         int substeps, double h) {
             Eigen::Map<Eigen::VectorXd> state(x.data(), plant.state_size());
             Eigen::VectorXd xv = state;
             plant.advance(xv, tau, tau_d.data(), substeps, h);
             state = xv;
           }, "x"_a, "tau"_a, "tau_d"_a, "substeps"_a, "h"_a,
           "Advance x (in place) by `substeps` RK4 steps of h under a held tau (eq 18).");

  nb::class_<Controller>(m, "Controller").def_prop_ro("n_diagnostics",
                                                     &Controller::n_diagnostics);

  nb::class_<PDLike, Controller>(m, "PDLike")
      .def(nb::init<const RobotDynamics&, const Eigen::VectorXd&, const Eigen::VectorXd&>(),
           "model"_a, "kp"_a, "kd"_a);

  nb::class_<RobustGPI, Controller>(m, "RobustGPI")
      .def("__init__", [](RobustGPI* self, const RobotDynamics& model,
                          const Eigen::VectorXd& omega, const Eigen::VectorXd& zeta,
                          const Eigen::VectorXd& p, double dt, const Eigen::MatrixXd& states,
                          const Eigen::MatrixXd& integrands, bool started) {
             new (self) RobustGPI(model, omega, zeta, p, dt, gpi_state(states, integrands,
                                                                       started));
           },
           "model"_a, "omega"_a, "zeta"_a, "p"_a, "dt"_a, "states"_a, "integrands"_a,
           "started"_a)
      .def_prop_ro("state", [](const RobustGPI& c) {
        return std::make_tuple(c.state().states, c.state().integrands, c.state().started);
      });

  nb::class_<AdaptiveGPI, RobustGPI>(m, "AdaptiveGPI")
      .def("__init__", [](AdaptiveGPI* self, const RobotDynamics& model,
                          const Eigen::VectorXd& omega, const Eigen::VectorXd& zeta,
                          const Eigen::VectorXd& p, double dt, const Eigen::MatrixXd& states,
                          const Eigen::MatrixXd& integrands, bool started,
                          const Eigen::MatrixXd& inv_scale, double variation, double filter_time,
                          const Eigen::VectorXd& filter, bool filter_started,
                          int order, int n_intervals, double input_lo, double input_hi,
                          const Eigen::MatrixXd& segments, const Eigen::VectorXd& output_lo,
                          const Eigen::VectorXd& output_hi, double learning_rate,
                          const RowMatrix& weights, int n_inputs, int n_outputs) {
             const BSplineConfig config{static_cast<int>(omega.size()), n_inputs, n_outputs,
                                        order, n_intervals, input_lo, input_hi, segments,
                                        output_lo, output_hi, learning_rate};
             new (self) AdaptiveGPI(model, omega, zeta, p, dt,
                                    gpi_state(states, integrands, started), inv_scale,
                                    variation, filter_time, BSplineNetwork(config, weights),
                                    AdaptiveState{filter, filter_started});
           },
           "model"_a, "omega"_a, "zeta"_a, "p"_a, "dt"_a, "states"_a, "integrands"_a,
           "started"_a, "inv_scale"_a, "variation"_a, "filter_time"_a, "filter"_a,
           "filter_started"_a, "order"_a, "n_intervals"_a, "input_lo"_a, "input_hi"_a,
           "segments"_a, "output_lo"_a, "output_hi"_a, "learning_rate"_a, "weights"_a,
           "n_inputs"_a, "n_outputs"_a)
      .def_prop_ro("weights", [](const AdaptiveGPI& c) { return RowMatrix(c.network().weights()); })
      .def_prop_ro("filter_state", [](const AdaptiveGPI& c) {
        return std::make_tuple(c.adaptive_state().filter, c.adaptive_state().filter_started);
      });

  nb::class_<KinematicLoop>(m, "KinematicLoop")
      .def("__init__", [](KinematicLoop* self, const RobotDynamics& model, double kp,
                          double epsilon, double lambda_max, double k0,
                          const Eigen::VectorXd& centre, const Eigen::VectorXd& weight,
                          const Eigen::VectorXd& p_ref, const Eigen::VectorXd& v_prev,
                          bool has_prev) {
             new (self) KinematicLoop(model, kp, epsilon, lambda_max, k0, centre, weight,
                                      KinematicLoopState{p_ref, v_prev, has_prev});
           },
           "model"_a, "kp"_a, "epsilon"_a, "lambda_max"_a, "k0"_a, "centre"_a, "weight"_a,
           "p_ref"_a, "v_prev"_a, "has_prev"_a)
      .def_prop_ro("state", [](const KinematicLoop& k) {
        return std::make_tuple(k.state().p_ref, k.state().v_prev, k.state().has_prev,
                               Eigen::VectorXd(k.h()), k.damped());
      });

  m.def("run_chunk",
        [](Plant& plant, Controller& controller, KinematicLoop* kinematic_loop, double dt,
           int substeps, long n_ticks, long stride, double velocity_limit,
           const Eigen::VectorXd& saturation, long k0, long n, Array x, Array reference,
           Array tau_d, std::optional<Array> noise, Array q, Array v, Array p, Array p_ref,
           Array tau, Array diagnostics, std::optional<Array> h, std::optional<Array> h_ref,
           std::optional<Array> ee_error) {
          const LoopSettings settings{dt, substeps, n_ticks, stride, velocity_limit, saturation};
          const ChunkTables tables{reference.data(), tau_d.data(), data_or_null(noise)};
          const ChunkOutputs out{q.data(), v.data(), p.data(), p_ref.data(), tau.data(),
                                 diagnostics.data(), data_or_null(h), data_or_null(h_ref),
                                 data_or_null(ee_error)};
          Eigen::Map<Eigen::VectorXd> state(x.data(), plant.state_size());
          Eigen::VectorXd xv = state;
          ChunkResult result;
          {
            nb::gil_scoped_release release;  // the loop touches no Python object
            result = run_chunk(plant, controller, kinematic_loop, settings, k0, n, xv, tables,
                               out);
          }
          state = xv;
          return std::make_tuple(result.ticks, static_cast<int>(result.status), result.axis,
                                 result.value);
        },
        "plant"_a, "controller"_a, "kinematic_loop"_a.none(), "dt"_a, "substeps"_a,
        "n_ticks"_a, "stride"_a, "velocity_limit"_a, "saturation"_a, "k0"_a, "n"_a, "x"_a,
        "reference"_a, "tau_d"_a, "noise"_a.none(), "q"_a, "v"_a, "p"_a, "p_ref"_a, "tau"_a,
        "diagnostics"_a, "h"_a.none(), "h_ref"_a.none(), "ee_error"_a.none(),
        "Run ticks k0 .. k0 + n - 1 of a closed loop; returns (ticks, status, axis, value).");
}
