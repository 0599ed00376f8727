// The Python binding of the contact plant's closed loop (cpp/contact_loop.hpp), _core.ContactLoop:
// built once per run with MuJoCo's qpos, qvel, ctrl views and the state x (checked against the
// robot and the MuJoCo model's addresses), bound to each chunk's tables and outputs (checked
// once, as run_chunk checks them), then called twice a period with row numbers only (checked
// against the bound chunk). mobman_pin/sim/compiled.py checks the same first (ParameterError).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bindings.hpp"
#include "contact_loop.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mobman {

namespace {

constexpr std::int64_t kFreeJointQ = 7;  // MuJoCo's free joint in qpos: position, quaternion
constexpr std::int64_t kFreeJointV = 6;  // ... in qvel: linear, angular velocity
constexpr std::int64_t kPlane = 2;       // x, y [m]

// The contact loop (cpp/contact_loop.hpp) with the arrays whose pointers it holds: MuJoCo's
// views and x for the run, the bound chunk's tables and outputs until the next bind.
struct BoundContactLoop {
  ContactLoop loop;
  In<1> qpos, qvel;
  Out<1> ctrl, x;
  std::optional<ChunkTablesIn> tables;
  std::optional<ChunkOutputsIn> outputs;
};

// How the loop couples to MuJoCo, as Python hands it over (_core.ContactCoupling): the views of
// its MjData, the addresses in them (checked against their sizes when made), the torque map,
// the contact limits and the measurement's start.
struct ContactCouplingIn {
  In<1> qpos, qvel;
  Out<1> ctrl;
  std::vector<int> arm_q, arm_v, wheel_v;
  RowMatrix A;
  double offset_x, offset_y, yaw0, top_speed, wheel_speed_limit, upright_limit;
  long record_every;
  double phi, u, p_ml;
  long periods;
};

// A MuJoCo address table, checked: `size` entries, each inside an array of `extent`.
std::vector<int> addresses(const char* name, const IntIn& table, std::int64_t size,
                           std::int64_t extent, const char* why) {
  shape(name, table, {size}, why);
  std::vector<int> out(table.data(), table.data() + size);
  for (const int a : out) {
    require(a >= 0 && a < extent, name, std::to_string(a),
            ("an address 0.." + std::to_string(extent - 1)).c_str());
  }
  return out;
}

// i (and j) inside the bound chunk (and the period's sub-steps): the per-tick check.
void check_row(const ContactLoop& loop, long i, int j) {
  if (i < 0 || i >= loop.chunk_size()) {
    require(false, "i", std::to_string(i), "a row of the bound chunk");
  }
  if (j < 0 || j >= loop.settings().substeps) {
    require(false, "j", std::to_string(j), "a sub-step of the period");
  }
}

}  // namespace

void bind_contact_loop(nb::module_& m) {
  nb::class_<ContactCouplingIn>(m, "ContactCoupling")
      .def("__init__", [](ContactCouplingIn* self, In<1> qpos, In<1> qvel, Out<1> ctrl,
                          const IntIn& arm_q, const IntIn& arm_v, const IntIn& wheel_v,
                          const In<2>& A, const In<1>& offset, double yaw0, double top_speed,
                          double wheel_speed_limit, double upright_limit, long record_every,
                          double phi, double u, double p_ml, long periods) {
             const std::int64_t mj_nq = static_cast<std::int64_t>(qpos.shape(0)),
                                mj_nv = static_cast<std::int64_t>(qvel.shape(0)),
                                nu = static_cast<std::int64_t>(ctrl.shape(0));
             require(mj_nq >= kFreeJointQ && mj_nv >= kFreeJointV, "qpos",
                     std::to_string(mj_nq) + " entries", "MuJoCo's qpos, the free joint first");
             const std::vector<int> arm_qs = addresses(
                 "arm_q", arm_q, static_cast<std::int64_t>(arm_q.shape(0)), mj_nq,
                 "one per arm joint"),
                 arm_vs = addresses("arm_v", arm_v, static_cast<std::int64_t>(arm_q.shape(0)),
                                    mj_nv, "one per arm joint"),
                 wheels = addresses("wheel_v", wheel_v, static_cast<std::int64_t>(
                     wheel_v.shape(0)), mj_nv, "one per wheel");
             require(static_cast<std::int64_t>(wheels.size()) <= nu, "wheel_v",
                     std::to_string(wheels.size()) + " wheels", "one ctrl each, first");
             shape("A", A, {nu, kAnyExtent}, "(nu, nv): ctrl = A (tau - tau_d)");
             shape("offset", offset, {kPlane}, "(2,): the base origin in the free joint's frame");
             finite("A", A.data(), nu * static_cast<std::int64_t>(A.shape(1)));
             finite("offset", offset.data(), kPlane);
             for (const double value : {yaw0, top_speed, upright_limit, phi, u, p_ml}) {
               finite("yaw0, top_speed, upright_limit, phi, u, p_ml", value);
             }
             require(top_speed >= 0.0, "top_speed", std::to_string(top_speed),
                     ">= 0 [rad/s] (0: ideal torque sources)");
             positive("wheel_speed_limit", wheel_speed_limit);
             require(record_every >= 1 && periods >= 0, "record_every",
                     std::to_string(record_every), "an integer >= 1 (periods >= 0)");
             new (self) ContactCouplingIn{qpos, qvel, ctrl, arm_qs, arm_vs, wheels, mat(A),
                                          offset.data()[0], offset.data()[1], yaw0, top_speed,
                                          wheel_speed_limit, upright_limit, record_every, phi, u,
                                          p_ml, periods};
           },
           "qpos"_a.noconvert(), "qvel"_a.noconvert(), "ctrl"_a.noconvert(), "arm_q"_a,
           "arm_v"_a, "wheel_v"_a, "A"_a, "offset"_a, "yaw0"_a, "top_speed"_a,
           "wheel_speed_limit"_a, "upright_limit"_a, "record_every"_a, "phi"_a, "u"_a, "p_ml"_a,
           "periods"_a, "How the loop couples to MuJoCo: its MjData's qpos, qvel, ctrl, the "
           "addresses in them, the torque map A, the limits and the measurement's start.");

  nb::class_<BoundContactLoop>(m, "ContactLoop")
      .def("__init__", [](BoundContactLoop* self, const RobotDynamics& robot,
                          Controller& controller, const LoopSettings& settings,
                          const ContactCouplingIn& c, Out<1> x, KinematicLoop* kinematic_loop) {
             const std::int64_t nq = robot.nq(), nv = robot.nv(), n = robot.n_arm();
             require(controller.nv() == nv, "controller",
                     "a model of nv " + std::to_string(controller.nv()), "the robot's nv");
             require(kinematic_loop == nullptr || kinematic_loop->nv() == nv, "kinematic_loop",
                     "another model's", "the robot's nv");
             const std::int64_t limits = settings.saturation.size();
             require(limits == 0 || limits == nv, "saturation", std::to_string(limits) +
                     " entries", "none or one per axis (nv)");
             shape("x", x, {nq + nv + 1}, "the plant state [q (nq), v (nv), p_ml]");
             require(static_cast<std::int64_t>(c.arm_q.size()) == n, "arm_q",
                     std::to_string(c.arm_q.size()) + " addresses", "one per arm joint");
             require(c.A.cols() == nv, "A", std::to_string(c.A.cols()) + " columns",
                     "(nu, nv): one column per axis of the robot");
             ContactLayout layout{static_cast<int>(nq), static_cast<int>(nv), c.offset_x,
                                  c.offset_y, c.yaw0, c.arm_q, c.arm_v, c.wheel_v, c.A,
                                  c.top_speed};
             new (self) BoundContactLoop{
                 ContactLoop(robot, controller, kinematic_loop, settings,
                             ContactCoupling(std::move(layout), c.phi),
                             ContactLimits{c.wheel_speed_limit, c.upright_limit,
                                           c.record_every},
                             ContactArrays{c.qpos.data(), c.qvel.data(), c.ctrl.data(),
                                           x.data()},
                             c.u, c.p_ml, c.periods),
                 c.qpos, c.qvel, c.ctrl, x, std::nullopt, std::nullopt};
           },
           "robot"_a, "controller"_a, "settings"_a, "coupling"_a, "x"_a.noconvert(),
           "kinematic_loop"_a.none() = nb::none(), nb::keep_alive<1, 3>(),
           nb::keep_alive<1, 7>())
      .def("bind", [](BoundContactLoop& self, const ChunkTablesIn& tables,
                      const ChunkOutputsIn& outputs) {
             ContactLoop& loop = self.loop;
             check_chunk(loop.robot().nq(), loop.robot().nv(), loop.controller(),
                         loop.kinematic_loop(), loop.settings(), tables, outputs, self.x);
             self.tables.emplace(tables);
             self.outputs.emplace(outputs);
             loop.bind(tables.k0, tables.n, tables.view(), outputs.view());
           }, "tables"_a, "outputs"_a,
           "Bind a chunk: its tables and outputs (ChunkTables, ChunkOutputs), checked once.")
      .def("control", [](BoundContactLoop& self, long i) {
             check_row(self.loop, i, 0);
             const ChunkResult r = self.loop.control(i);
             return std::make_tuple(r.ticks, static_cast<int>(r.status), r.axis, r.value);
           }, "i"_a, "Row i's control and ctrl of its first sub-step; (ticks, status, axis, "
           "value) as run_chunk.")
      .def("stepped", [](BoundContactLoop& self, long i, int j) {
             check_row(self.loop, i, j);
             return self.loop.stepped(i, j);
           }, "i"_a, "j"_a, "After MuJoCo's sub-step j of row i: flags 1 (the stepper's end "
           "of period is due), 2 (v diverged).")
      .def_prop_ro("phi", [](const BoundContactLoop& s) { return s.loop.coupling().phi(); })
      .def_prop_ro("upright", [](const BoundContactLoop& s) {
        return s.loop.coupling().upright();
      })
      .def_prop_ro("u", [](const BoundContactLoop& s) { return s.loop.u(); })
      .def_prop_ro("p_ml", [](const BoundContactLoop& s) { return s.loop.p_ml(); })
      .def_prop_ro("periods", [](const BoundContactLoop& s) { return s.loop.periods(); });
}

}  // namespace mobman
