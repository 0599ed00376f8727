// Python bindings of the compiled closed loop: thin, typed, keyword names as in the Python rooms.
// Python (mobman_pin/sim/compiled.py) validates, builds these objects and reads their state back.
// Every array is a typed nanobind ndarray (float64, C-contiguous, CPU, of fixed rank); its
// extents are checked against the model (cpp/boundary.hpp) before a pointer is read. Arrays the
// core writes into (the state x, the chunk's outputs) are never converted: an int64, read-only
// or non-contiguous one is a TypeError, not a copy that is written and dropped.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "adaptive_gpi.hpp"
#include "bezier_reference.hpp"
#include "boundary.hpp"
#include "cartesian_path.hpp"
#include "bindings.hpp"
#include "closed_loop.hpp"
#include "disturbance_profile.hpp"
#include "pd_like.hpp"
#include "plant_batch.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace mobman;

using BoolIn = nb::ndarray<const bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Matrix3Row = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

namespace {

// The core's fixed sizes (the Python twins use the same): rows of the GPI state, of the
// reference tables, of the noise table; the adaptive network's inputs and outputs.
constexpr std::int64_t kGPIRows = 4;        // J, I_A, I_B, x and their integrands (gpi.hpp)
constexpr std::int64_t kRotation = 9;        // a 3x3 rotation, row-major
constexpr std::int64_t kNetworkInputs = 2;   // e and e_f' (adaptive_gpi.hpp)
constexpr std::int64_t kNetworkOutputs = 3;  // omega, zeta, P (adaptive_gpi.hpp)
constexpr std::int64_t kSegmentColumns = 4;  // start, end, t1, t2 (bezier_reference.hpp)
constexpr std::int64_t kTermColumns = 5;     // onset, bias, amplitude, omega, phase
                                             // (disturbance_profile.hpp)

// The robot description, checked: every table n rows, every index inside the model. Joint i of
// the spec is Pinocchio's joint i + 1; the planar base (joint 1) has q [x, y, cos, sin] and v
// [vx, vy, omega], each other joint one coordinate: q index i + 3, v index i + 2.
RobotSpec robot_spec(const IntIn& kinds, const In<2>& axes, const IntIn& parents,
                     const In<2>& rotations, const In<2>& translations, const In<1>& masses,
                     const In<2>& levers, const In<2>& inertias, int ee_parent,
                     const Eigen::Matrix3d& ee_rotation, const Eigen::Vector3d& ee_translation,
                     const Eigen::Vector3d& gravity, const std::vector<int>& arm_q,
                     const std::vector<int>& arm_v, double l_p, const In<2>& wheel_inertia) {
  const std::int64_t n = static_cast<std::int64_t>(kinds.shape(0));
  require(n >= 1, "kinds", "[]", "one kind per joint, the planar base first");
  const char* per_joint = "one row per joint of the folded model";
  shape("axes", axes, {n, kSpace}, per_joint);
  shape("parents", parents, {n}, per_joint);
  shape("rotations", rotations, {n, kRotation}, per_joint);
  shape("translations", translations, {n, kSpace}, per_joint);
  shape("masses", masses, {n}, per_joint);
  shape("levers", levers, {n, kSpace}, per_joint);
  shape("inertias", inertias, {n, kRotation}, per_joint);
  finite("axes", axes.data(), n * kSpace);
  finite("rotations", rotations.data(), n * kRotation);
  finite("translations", translations.data(), n * kSpace);
  finite("masses", masses.data(), n);
  finite("levers", levers.data(), n * kSpace);
  finite("inertias", inertias.data(), n * kRotation);
  finite("ee_rotation", ee_rotation.data(), kRotation);
  finite("ee_translation", ee_translation.data(), kSpace);
  finite("gravity", gravity.data(), kSpace);
  finite("l_p", l_p);
  const int planar = static_cast<int>(JointSpec::Kind::planar);
  const int revolute = static_cast<int>(JointSpec::Kind::revolute);
  const int prismatic = static_cast<int>(JointSpec::Kind::prismatic);
  for (std::int64_t i = 0; i < n; ++i) {
    const int kind = kinds.data()[i], parent = parents.data()[i];
    const std::string at = "[" + std::to_string(i) + "]";
    if (i == 0) {
      require(kind == planar && parent == 0, ("kinds" + at).c_str(),
              std::to_string(kind) + " on parent " + std::to_string(parent),
              "the planar base (kind 2) on the universe (parent 0)");
    } else {
      require(kind == revolute || kind == prismatic, ("kinds" + at).c_str(),
              std::to_string(kind), "0 (revolute) or 1 (prismatic)");
      require(parent >= 1 && parent <= i, ("parents" + at).c_str(), std::to_string(parent),
              ("a joint before it, 1.." + std::to_string(i)).c_str());
    }
    require(masses.data()[i] >= 0.0, ("masses" + at).c_str(), std::to_string(masses.data()[i]),
            ">= 0 [kg]");
  }
  require(ee_parent >= 0 && ee_parent <= n, "ee_parent", std::to_string(ee_parent),
          ("a joint, 0.." + std::to_string(n)).c_str());
  require(arm_q.size() == arm_v.size(), "arm_q", std::to_string(arm_q.size()) + " entries",
          "one per entry of arm_v");
  std::set<int> seen;
  for (std::size_t i = 0; i < arm_v.size(); ++i) {
    const int v = arm_v[i];
    const std::string at = "[" + std::to_string(i) + "]";
    require(v >= 3 && v < n + 2 && arm_q[i] == v + 1 && seen.insert(v).second,
            ("arm_v" + at).c_str(), std::to_string(v) + " (arm_q " + std::to_string(arm_q[i]) + ")",
            ("a distinct joint's v index in 3.." + std::to_string(n + 1) +
             ", its q index one more").c_str());
  }
  const std::int64_t nv = 2 + static_cast<std::int64_t>(arm_v.size());
  shape("wheel_inertia", wheel_inertia, {nv, nv}, "(nv, nv), nv = 2 + n arm joints");
  finite("wheel_inertia", wheel_inertia.data(), nv * nv);

  RobotSpec spec;
  for (std::int64_t i = 0; i < n; ++i) {
    JointSpec j;
    j.kind = static_cast<JointSpec::Kind>(kinds.data()[i]);
    j.axis = Eigen::Map<const Eigen::Vector3d>(axes.data() + i * kSpace);
    j.parent = parents.data()[i];
    j.rotation = Eigen::Map<const Matrix3Row>(rotations.data() + i * kRotation);
    j.translation = Eigen::Map<const Eigen::Vector3d>(translations.data() + i * kSpace);
    j.mass = masses.data()[i];
    j.lever = Eigen::Map<const Eigen::Vector3d>(levers.data() + i * kSpace);
    j.inertia = Eigen::Map<const Matrix3Row>(inertias.data() + i * kRotation);
    spec.joints.push_back(j);
  }
  spec.ee_parent = ee_parent;
  spec.ee_rotation = ee_rotation;
  spec.ee_translation = ee_translation;
  spec.gravity = gravity;
  spec.arm_q = arm_q;
  spec.arm_v = arm_v;
  spec.l_p = l_p;
  spec.wheel_inertia = mat(wheel_inertia);
  return spec;
}

// The GPI's gains and state, checked against the model's nv.
GPIState gpi_state(const RobotDynamics& model, const In<1>& omega, const In<1>& zeta,
                   const In<1>& p, double dt, const In<2>& states, const In<2>& integrands,
                   bool started) {
  const std::int64_t nv = model.nv();
  const char* per_axis = "one per axis of the model, nv = 2 + n arm joints";
  shape("omega", omega, {nv}, per_axis);
  shape("zeta", zeta, {nv}, per_axis);
  shape("p", p, {nv}, per_axis);
  positive("dt", dt);
  shape("states", states, {kGPIRows, nv}, "rows J, I_A, I_B, x; one column per axis");
  shape("integrands", integrands, {kGPIRows, nv}, "rows A e, J, B e, e; one column per axis");
  return GPIState{mat(states), mat(integrands), started};
}

}  // namespace

namespace {

// The times a sampler is evaluated at: finite [s].
void check_times(const In<1>& ts) {
  finite("ts", ts.data(), static_cast<std::int64_t>(ts.shape(0)));
}

// The segments of eq 34, checked: each on an axis of initial, T2 > T1, an axis' in time order.
std::vector<BezierSegment> bezier_segments(const In<1>& initial, const IntIn& axes,
                                           const In<2>& segments) {
  const std::int64_t nv = static_cast<std::int64_t>(initial.shape(0));
  const std::int64_t count = static_cast<std::int64_t>(axes.shape(0));
  require(nv >= 1, "initial", "[]", "one value per axis");
  finite("initial", initial.data(), nv);
  shape("segments", segments, {count, kSegmentColumns}, "(S, 4): start, end, t1, t2 per axes[s]");
  finite("segments", segments.data(), count * kSegmentColumns);
  std::vector<double> last_t2(nv, -std::numeric_limits<double>::infinity());
  std::vector<BezierSegment> out;
  for (std::int64_t k = 0; k < count; ++k) {
    const int axis = axes.data()[k];
    const double* row = segments.data() + k * kSegmentColumns;
    const std::string at = "[" + std::to_string(k) + "]";
    require(axis >= 0 && axis < nv, ("axes" + at).c_str(), std::to_string(axis),
            ("an axis 0.." + std::to_string(nv - 1)).c_str());
    require(row[3] > row[2] && row[2] >= last_t2[axis], ("segments" + at).c_str(),
            "t1 " + std::to_string(row[2]) + ", t2 " + std::to_string(row[3]),
            "t2 > t1 >= the t2 of the axis' previous segment");
    last_t2[axis] = row[3];
    out.push_back({axis, row[0], row[1], row[2], row[3]});
  }
  return out;
}

// The terms of a disturbance, checked: each on an axis 0..nv-1, finite.
std::vector<DisturbanceTerm> disturbance_terms(int nv, const IntIn& axes, const In<2>& terms) {
  const std::int64_t count = static_cast<std::int64_t>(axes.shape(0));
  require(nv >= 1, "nv", std::to_string(nv), "an integer >= 1");
  shape("terms", terms, {count, kTermColumns},
        "(K, 5): onset, bias, amplitude, omega, phase per axes[k]");
  finite("terms", terms.data(), count * kTermColumns);
  std::vector<DisturbanceTerm> out;
  for (std::int64_t k = 0; k < count; ++k) {
    const int axis = axes.data()[k];
    const double* row = terms.data() + k * kTermColumns;
    require(axis >= 0 && axis < nv, ("axes[" + std::to_string(k) + "]").c_str(),
            std::to_string(axis), ("an axis 0.." + std::to_string(nv - 1)).c_str());
    out.push_back({axis, row[0], row[1], row[2], row[3], row[4]});
  }
  return out;
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "The compiled closed loop of mobman_pin (see mobman_pin/sim/compiled.py).";

  nb::class_<RobotDynamics>(m, "RobotDynamics")
      .def("__init__", [](RobotDynamics* self, const IntIn& kinds, const In<2>& axes,
                          const IntIn& parents, const In<2>& rotations,
                          const In<2>& translations, const In<1>& masses, const In<2>& levers,
                          const In<2>& inertias, int ee_parent,
                          const Eigen::Matrix3d& ee_rotation,
                          const Eigen::Vector3d& ee_translation, const Eigen::Vector3d& gravity,
                          const std::vector<int>& arm_q, const std::vector<int>& arm_v,
                          double l_p, const In<2>& wheel_inertia) {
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
      .def("mass_and_bias", [](RobotDynamics& r, const In<1>& q, const In<1>& v) {
             shape("q", q, {r.nq()}, "(nq,) = [x, y, phi, q1..qn]");
             shape("v", v, {r.nv()}, "(nv,) = [u, omega, dq1..dqn]");
             Eigen::MatrixXd D(r.nv(), r.nv());
             Eigen::VectorXd bias(r.nv());
             r.mass_and_bias(vec(q), vec(v), D, bias);
             return std::make_tuple(D, bias);
           }, "q"_a, "v"_a)
      // the paper robot's generated dynamics (cpp/paper_dynamics.hpp), P from
      // mobman_pin.robot.paper_parameters (issue 18)
      .def("use_generated", [](RobotDynamics& r, const In<1>& P) {
             shape("P", P, {PaperDynamics::kParameters}, "(kParameters,): paper_parameters()");
             PaperDynamics::Parameters parameters;
             std::copy(P.data(), P.data() + PaperDynamics::kParameters, parameters.begin());
             r.use_generated(parameters);
           }, "P"_a)
      .def_prop_ro("generated", &RobotDynamics::generated)
      .def("reduced_mass", [](RobotDynamics& r, const In<1>& q) {
             shape("q", q, {r.nq()}, "(nq,) = [x, y, phi, q1..qn]");
             Eigen::MatrixXd D(r.nv(), r.nv());
             r.reduced_mass(vec(q), D);
             return D;
           }, "q"_a)
      .def("ee_position_and_jacobian", [](RobotDynamics& r, const In<1>& q) {
             shape("q", q, {r.nq()}, "(nq,) = [x, y, phi, q1..qn]");
             Eigen::Vector3d h;
             Eigen::MatrixXd J(kSpace, r.nv());
             r.ee_position_and_jacobian(vec(q), h, J);
             return std::make_tuple(Eigen::VectorXd(h), J);
           }, "q"_a)
      // MobileManipulator.ee_jacobian's compiled route (mobman_pin/robot/model.py, issue 18)
      // (J written in place: numpy's array made in Python costs a third of one exported here)
      .def("ee_jacobian", [](RobotDynamics& r, const In<1>& q, Out<2> J) {
             shape("q", q, {r.nq()}, "(nq,) = [x, y, phi, q1..qn]");
             shape("J", J, {kSpace, r.nv()}, "(3, nv): one column per paper velocity");
             Eigen::Map<Jacobian> out(J.data(), kSpace, r.nv());
             r.ee_jacobian(vec(q), out);
           }, "q"_a, "J"_a.noconvert(), "J(q) of eq 6 (3, nv) into J: the end effector's "
           "velocity [m/s] per unit of v.");

  nb::class_<Plant>(m, "Plant")
      .def(nb::init<const RobotDynamics&>(), "robot"_a)
      .def("advance", [](Plant& plant, Out<1> x, const In<1>& tau, const In<2>& tau_d,
                         int substeps, double h) {
             const std::int64_t nv = plant.robot().nv();
             shape("x", x, {plant.state_size()}, "the plant state [q (nq), v (nv), p_ml]");
             shape("tau", tau, {nv}, "(nv,)");
             require(substeps >= 1, "substeps", std::to_string(substeps), "an integer >= 1");
             shape("tau_d", tau_d, {2 * static_cast<std::int64_t>(substeps) + 1, nv},
                   "(2 substeps + 1, nv): at every RK4 stage");
             finite("h", h);
             Eigen::Map<Eigen::VectorXd> state(x.data(), plant.state_size());
             Eigen::VectorXd xv = state;
             plant.advance(xv, vec(tau), tau_d.data(), substeps, h);
             state = xv;
           }, "x"_a.noconvert(), "tau"_a, "tau_d"_a, "substeps"_a, "h"_a,
           "Advance x (in place) by `substeps` RK4 steps of h under a held tau (eq 18).")
      // MobileManipulator.forward_dynamics's compiled route (mobman_pin/robot/model.py, issue
      // 18); v_dot written in place, as ee_jacobian's J. A D_bar that is not positive definite
      // or a result that is not finite is a ValueError: Python's route then says which.
      .def("forward_dynamics", [](Plant& plant, const In<1>& q, const In<1>& v, const In<1>& tau,
                                  const std::optional<In<1>>& tau_d, Out<1> v_dot) {
             const std::int64_t nq = plant.robot().nq(), nv = plant.robot().nv();
             shape("q", q, {nq}, "(nq,) = [x, y, phi, q1..qn]");
             shape("v", v, {nv}, "(nv,) = [u, omega, dq1..dqn]");
             shape("tau", tau, {nv}, "(nv,)");
             if (tau_d) shape("tau_d", *tau_d, {nv}, "(nv,)");
             shape("v_dot", v_dot, {nv}, "(nv,)");
             const Eigen::VectorXd none = Eigen::VectorXd::Zero(nv);
             Eigen::VectorXd result(nv);
             plant.forward_dynamics(vec(q), vec(v), vec(tau),
                                    tau_d ? tau_d->data() : none.data(), result);
             require(result.allFinite(), "v_dot", "not finite", "a finite result");
             Eigen::Map<Eigen::VectorXd>(v_dot.data(), nv) = result;
           }, "q"_a, "v"_a, "tau"_a, "tau_d"_a.none(), "v_dot"_a.noconvert(),
           "v' of eq 18 (nv,) into v_dot; tau_d None: no disturbance.");

  nb::class_<PlantBatch>(m, "PlantBatch")
      .def(nb::init<const std::vector<const RobotDynamics*>&>(), "robots"_a)
      .def_prop_ro("size", &PlantBatch::size)
      .def("advance", [](PlantBatch& batch, Out<2> x, const In<2>& tau, const In<3>& tau_d,
                         const BoolIn& active, int substeps, double h) {
             const std::int64_t n = batch.size(), nv = batch.nv();
             shape("x", x, {n, batch.state_size()}, "(N, nq + nv + 1): a plant state a row");
             shape("tau", tau, {n, nv}, "(N, nv)");
             require(substeps >= 1, "substeps", std::to_string(substeps), "an integer >= 1");
             shape("tau_d", tau_d, {n, 2 * static_cast<std::int64_t>(substeps) + 1, nv},
                   "(N, 2 substeps + 1, nv): at every RK4 stage");
             shape("active", active, {n}, "(N,): which rows to advance");
             finite("h", h);
             nb::gil_scoped_release release;  // touches no Python object
             batch.advance(x.data(), tau.data(), tau_d.data(), active.data(), substeps, h);
           }, "x"_a.noconvert(), "tau"_a, "tau_d"_a, "active"_a, "substeps"_a, "h"_a,
           "Advance row i of x (in place) for every active i as Plant.advance does (eq 18).");

  nb::class_<Controller>(m, "Controller")
      .def_prop_ro("n_diagnostics", &Controller::n_diagnostics)
      .def_prop_ro("nv", &Controller::nv);

  nb::class_<PDLike, Controller>(m, "PDLike")
      .def("__init__", [](PDLike* self, const RobotDynamics& model, const In<1>& kp,
                          const In<1>& kd) {
             const char* per_axis = "one per axis of the model, nv = 2 + n arm joints";
             shape("kp", kp, {model.nv()}, per_axis);
             shape("kd", kd, {model.nv()}, per_axis);
             new (self) PDLike(model, vec(kp), vec(kd));
           }, "model"_a, "kp"_a, "kd"_a);

  nb::class_<RobustGPI, Controller>(m, "RobustGPI")
      .def("__init__", [](RobustGPI* self, const RobotDynamics& model, const In<1>& omega,
                          const In<1>& zeta, const In<1>& p, double dt, const In<2>& states,
                          const In<2>& integrands, bool started) {
             const GPIState state = gpi_state(model, omega, zeta, p, dt, states, integrands,
                                               started);
             new (self) RobustGPI(model, vec(omega), vec(zeta), vec(p), dt, state);
           },
           "model"_a, "omega"_a, "zeta"_a, "p"_a, "dt"_a, "states"_a, "integrands"_a,
           "started"_a)
      .def_prop_ro("state", [](const RobustGPI& c) {
        return std::make_tuple(c.state().states, c.state().integrands, c.state().started);
      });

  nb::class_<AdaptiveGPI, RobustGPI>(m, "AdaptiveGPI")
      .def("__init__", [](AdaptiveGPI* self, const RobotDynamics& model, const In<1>& omega,
                          const In<1>& zeta, const In<1>& p, double dt, const In<2>& states,
                          const In<2>& integrands, bool started, const In<2>& inv_scale,
                          double variation, double filter_time, const In<1>& filter,
                          bool filter_started, int order, int n_intervals, double input_lo,
                          double input_hi, const In<2>& segments, const In<1>& output_lo,
                          const In<1>& output_hi, double learning_rate, const In<2>& weights,
                          int n_inputs, int n_outputs) {
             const GPIState state = gpi_state(model, omega, zeta, p, dt, states, integrands,
                                               started);
             const std::int64_t nv = model.nv();
             shape("inv_scale", inv_scale, {nv, kNetworkInputs}, "(nv, 2): 1/e_scale, "
                   "1/e_dot_scale per axis");
             finite("variation", variation);
             positive("filter_time", filter_time);
             shape("filter", filter, {nv}, "(nv,)");
             require(n_inputs == kNetworkInputs, "n_inputs", std::to_string(n_inputs),
                     "2 (e and e_f')");
             require(n_outputs == kNetworkOutputs, "n_outputs", std::to_string(n_outputs),
                     "3 (omega, zeta, P)");
             require(order >= 1, "order", std::to_string(order), "an integer >= 1");
             require(n_intervals >= 1, "n_intervals", std::to_string(n_intervals),
                     "an integer >= 1");
             shape("segments", segments, {order, order}, "(order, order)");
             shape("output_lo", output_lo, {n_outputs}, "(n_outputs,)");
             shape("output_hi", output_hi, {n_outputs}, "(n_outputs,)");
             finite("input_lo", input_lo);
             finite("input_hi", input_hi);
             // knot units t = (x - lo) m / (hi - lo) (bspline_network.cpp): finite for |x| <= 1
             const double scale = n_intervals / (input_hi - input_lo);
             require(input_hi > input_lo && std::isfinite(scale) &&
                         std::isfinite(input_lo * scale), "input_hi",
                     std::to_string(input_hi), "> input_lo, a range of finite knot units");
             finite("learning_rate", learning_rate);
             std::int64_t basis = 1;  // (n_intervals + order - 1)^n_inputs weights per channel
             for (int i = 0; i < n_inputs; ++i) {
               basis = checked_product(basis, static_cast<std::int64_t>(n_intervals) + order - 1);
             }
             const std::int64_t rows = checked_product(nv, basis);
             require(rows >= 0, "n_intervals", std::to_string(n_intervals),
                     "a network whose weights can be counted");
             shape("weights", weights, {rows, n_outputs},
                   "(nv (n_intervals + order - 1)^n_inputs, n_outputs)");
             const BSplineConfig config{static_cast<int>(nv), n_inputs, n_outputs, order,
                                        n_intervals, input_lo, input_hi, mat(segments),
                                        vec(output_lo), vec(output_hi), learning_rate};
             new (self) AdaptiveGPI(model, vec(omega), vec(zeta), vec(p), dt, state,
                                    mat(inv_scale), variation, filter_time,
                                    BSplineNetwork(config, mat(weights)),
                                    AdaptiveState{vec(filter), filter_started});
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
                          double epsilon, double lambda_max, double k0, const In<1>& centre,
                          const In<1>& weight, const In<1>& p_ref, const In<1>& v_prev,
                          bool has_prev) {
             const char* per_arm = "one per arm joint of the model";
             shape("centre", centre, {model.n_arm()}, per_arm);
             shape("weight", weight, {model.n_arm()}, per_arm);
             shape("p_ref", p_ref, {model.nv()}, "(nv,)");
             shape("v_prev", v_prev, {model.nv()}, "(nv,)");
             new (self) KinematicLoop(model, kp, epsilon, lambda_max, k0, vec(centre),
                                      vec(weight),
                                      KinematicLoopState{vec(p_ref), vec(v_prev), has_prev});
           },
           "model"_a, "kp"_a, "epsilon"_a, "lambda_max"_a, "k0"_a, "centre"_a, "weight"_a,
           "p_ref"_a, "v_prev"_a, "has_prev"_a)
      .def_prop_ro("nv", &KinematicLoop::nv)
      .def_prop_ro("state", [](const KinematicLoop& k) {
        return std::make_tuple(k.state().p_ref, k.state().v_prev, k.state().has_prev,
                               Eigen::VectorXd(k.h()), k.damped());
      });

  // The samplers of the loop's input tables (twins of the Python sample()s; issue 18)
  nb::class_<BezierReference>(m, "BezierReference")
      .def("__init__", [](BezierReference* self, const In<1>& initial, const IntIn& axes,
                          const In<2>& segments) {
             std::vector<BezierSegment> checked = bezier_segments(initial, axes, segments);
             new (self) BezierReference(vec(initial), std::move(checked));
           }, "initial"_a, "axes"_a, "segments"_a)
      .def_prop_ro("nv", &BezierReference::nv)
      .def("sample", [](const BezierReference& r, const In<1>& ts, Out<3> out) {
             check_times(ts);
             shape("out", out, {static_cast<std::int64_t>(ts.shape(0)), kJointReference, r.nv()},
                   "(n, 3, nv): p*, p*', p*'' per time");
             r.sample(ts.data(), static_cast<long>(ts.shape(0)), out.data());
           }, "ts"_a, "out"_a.noconvert(), "Eq 34 at ts [s] into out (n, 3, nv).");

  nb::class_<SinusoidalPath>(m, "SinusoidalPath")
      .def("__init__", [](SinusoidalPath* self, const Eigen::Vector3d& offset,
                          const Eigen::Vector3d& amplitude, const Eigen::Vector3d& omega,
                          const Eigen::Vector3d& phase) {
             finite("offset", offset.data(), kSpace);
             finite("amplitude", amplitude.data(), kSpace);
             finite("omega", omega.data(), kSpace);
             finite("phase", phase.data(), kSpace);
             new (self) SinusoidalPath(offset, amplitude, omega, phase);
           }, "offset"_a, "amplitude"_a, "omega"_a, "phase"_a)
      .def("sample", [](const SinusoidalPath& path, const In<1>& ts, Out<3> out) {
             check_times(ts);
             shape("out", out, {static_cast<std::int64_t>(ts.shape(0)), kPathReference, kSpace},
                   "(n, 2, 3): h*, h*' per time");
             path.sample(ts.data(), static_cast<long>(ts.shape(0)), out.data());
           }, "ts"_a, "out"_a.noconvert(), "Eqs 45-46 at ts [s] into out (n, 2, 3).");

  nb::class_<DisturbanceProfile>(m, "DisturbanceProfile")
      .def("__init__", [](DisturbanceProfile* self, int nv, const IntIn& axes,
                          const In<2>& terms) {
             new (self) DisturbanceProfile(nv, disturbance_terms(nv, axes, terms));
           }, "nv"_a, "axes"_a, "terms"_a)
      .def_prop_ro("nv", &DisturbanceProfile::nv)
      .def("sample", [](const DisturbanceProfile& d, const In<1>& ts, Out<2> out) {
             check_times(ts);
             shape("out", out, {static_cast<std::int64_t>(ts.shape(0)), d.nv()},
                   "(n, nv): tau_d per time");
             d.sample(ts.data(), static_cast<long>(ts.shape(0)), out.data());
           }, "ts"_a, "out"_a.noconvert(), "Eqs 36-40 at ts [s] into out (n, nv).");

  bind_chunk(m);
  bind_contact_loop(m);
  bind_slip_layer(m);
  bind_realism(m);
}
