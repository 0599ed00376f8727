// The Python binding of the closed loop's run entry point (cpp/closed_loop.hpp): run_chunk takes
// three structs, as MuJoCo's rollout takes its few: _core.LoopSettings (the run's numbers,
// checked when made), _core.ChunkTables (the chunk's tables, ticks k0 .. k0 + n - 1) and
// _core.ChunkOutputs (its outputs, written in place); each array's shape is checked once against
// the plant, the controller and n (check_chunk) before a pointer is read. The contact loop
// (cpp/contact_bindings.cpp) binds the same structs.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>

#include <cmath>
#include <optional>
#include <string>
#include <tuple>
#include <utility>

#include "bindings.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mobman {

void check_chunk(std::int64_t nq, std::int64_t nv, Controller& controller,
                 KinematicLoop* kinematic_loop, const LoopSettings& settings,
                 const ChunkTablesIn& tables, const ChunkOutputsIn& out, const Out<1>& x) {
  require(controller.nv() == nv, "controller", "a model of nv " + std::to_string(controller.nv()),
          ("the plant's nv = " + std::to_string(nv)).c_str());
  if (kinematic_loop != nullptr) {
    require(kinematic_loop->nv() == nv, "kinematic_loop",
            "a model of nv " + std::to_string(kinematic_loop->nv()),
            ("the plant's nv = " + std::to_string(nv)).c_str());
  }
  const std::int64_t limits = settings.saturation.size(), n = tables.n;
  require(limits == 0 || limits == nv, "saturation", std::to_string(limits) + " entries",
          ("none or one per axis, nv = " + std::to_string(nv)).c_str());
  shape("x", x, {nq + nv + 1}, "the plant state [q (nq), v (nv), p_ml]");
  if (kinematic_loop != nullptr) {
    shape("reference", tables.reference, {n, kPathReference, kSpace},
          "(n, 2, 3): h*, h*' per tick");
  } else {
    shape("reference", tables.reference, {n, kJointReference, nv},
          "(n, 3, nv): p*, p*', p*'' per tick");
  }
  const std::int64_t stages = 2 * static_cast<std::int64_t>(settings.substeps) + 1;
  shape("tau_d", tables.tau_d, {n, stages, nv}, "(n, 2 substeps + 1, nv): at every RK4 stage");
  if (tables.noise.has_value()) {
    shape("noise", *tables.noise, {n, kNoiseRows, nv}, "(n, 2, nv) or None");
  }
  shape("q", out.q, {n, nq}, "(n, nq)");
  shape("v", out.v, {n, nv}, "(n, nv)");
  shape("p", out.p, {n, nv}, "(n, nv)");
  shape("p_ref", out.p_ref, {n, nv}, "(n, nv)");
  shape("tau", out.tau, {n, nv}, "(n, nv)");
  shape("diagnostics", out.diagnostics, {n, controller.n_diagnostics(), nv},
        "(n, the controller's diagnostics, nv)");
  const char* cartesian = "(n, 3) for a run with a kinematic loop (None is allowed without)";
  const std::optional<Out<2>>* path_outputs[] = {&out.h, &out.h_ref, &out.ee_error};
  const char* names[] = {"h", "h_ref", "ee_error"};
  for (int i = 0; i < 3; ++i) {
    if (path_outputs[i]->has_value()) {
      shape(names[i], **path_outputs[i], {n, kSpace}, cartesian);
    } else {
      require(kinematic_loop == nullptr, names[i], "None", cartesian);
    }
  }
}

namespace {

LoopSettings make_settings(double dt, int substeps, long n_ticks, long stride,
                           double velocity_limit, const In<1>& saturation) {
  positive("dt", dt);
  require(substeps >= 1, "substeps", std::to_string(substeps), "an integer >= 1");
  require(n_ticks >= 0, "n_ticks", std::to_string(n_ticks), "a tick >= 0");
  require(stride >= 1, "stride", std::to_string(stride), "an integer >= 1");
  require(!std::isnan(velocity_limit) && velocity_limit > 0.0, "velocity_limit",
          std::to_string(velocity_limit), "a number > 0 [m/s, rad/s]");
  const Eigen::VectorXd limits = vec(saturation);  // (copied: an empty ndarray has no data)
  require(!limits.hasNaN() && (limits.size() == 0 || limits.minCoeff() >= 0.0), "saturation",
          "an entry < 0 or NaN", "numbers >= 0 (inf: no limit)");
  return LoopSettings{dt, substeps, n_ticks, stride, velocity_limit, limits};
}

ChunkTablesIn make_tables(long k0, long n, const In<3>& reference, const In<3>& tau_d,
                          std::optional<In<3>> noise) {
  require(k0 >= 0, "k0", std::to_string(k0), "a tick >= 0");
  require(n >= 0, "n", std::to_string(n), "a number of ticks >= 0");
  return ChunkTablesIn{k0, n, reference, tau_d, std::move(noise)};
}

}  // namespace

void bind_chunk(nb::module_& m) {
  nb::class_<LoopSettings>(m, "LoopSettings")
      .def("__init__", [](LoopSettings* self, double dt, int substeps, long n_ticks,
                          long stride, double velocity_limit, const In<1>& saturation) {
             new (self) LoopSettings(make_settings(dt, substeps, n_ticks, stride,
                                                   velocity_limit, saturation));
           }, "dt"_a, "substeps"_a, "n_ticks"_a, "stride"_a, "velocity_limit"_a,
           "saturation"_a, "A run's settings: control period [s], RK4 sub-steps, last tick, "
           "record stride, divergence bound [m/s, rad/s], |tau_i| limits (nv, or none).")
      .def_ro("dt", &LoopSettings::dt)
      .def_ro("substeps", &LoopSettings::substeps)
      .def_ro("n_ticks", &LoopSettings::n_ticks);

  nb::class_<ChunkTablesIn>(m, "ChunkTables")
      .def("__init__", [](ChunkTablesIn* self, long k0, long n, const In<3>& reference,
                          const In<3>& tau_d, std::optional<In<3>> noise) {
             new (self) ChunkTablesIn(make_tables(k0, n, reference, tau_d, std::move(noise)));
           }, "k0"_a, "n"_a, "reference"_a, "tau_d"_a, "noise"_a.none() = nb::none(),
           "Ticks k0 .. k0 + n - 1: reference (n, 3, nv) or (n, 2, 3), tau_d (n, 2 substeps "
           "+ 1, nv), noise (n, 2, nv) or None.")
      .def_ro("k0", &ChunkTablesIn::k0)
      .def_ro("n", &ChunkTablesIn::n);

  nb::class_<ChunkOutputsIn>(m, "ChunkOutputs")
      .def("__init__", [](ChunkOutputsIn* self, Out<2> q, Out<2> v, Out<2> p, Out<2> p_ref,
                          Out<2> tau, Out<3> diagnostics, std::optional<Out<2>> h,
                          std::optional<Out<2>> h_ref, std::optional<Out<2>> ee_error) {
             new (self) ChunkOutputsIn{q, v, p, p_ref, tau, diagnostics, h, h_ref, ee_error};
           }, "q"_a.noconvert(), "v"_a.noconvert(), "p"_a.noconvert(), "p_ref"_a.noconvert(),
           "tau"_a.noconvert(), "diagnostics"_a.noconvert(),
           "h"_a.noconvert().none() = nb::none(), "h_ref"_a.noconvert().none() = nb::none(),
           "ee_error"_a.noconvert().none() = nb::none(),
           "A chunk's outputs, written in place: q (n, nq), v, p, p_ref, tau (n, nv), "
           "diagnostics (n, n_diag, nv), and with a kinematic loop h, h_ref, ee_error (n, 3).");

  m.def("run_chunk",
        [](Plant& plant, Controller& controller, const LoopSettings& settings,
           const ChunkTablesIn& tables, const ChunkOutputsIn& outputs, Out<1> x,
           KinematicLoop* kinematic_loop, Realism* realism) {
          const std::int64_t nq = plant.robot().nq(), nv = plant.robot().nv();
          require(realism == nullptr || (realism->nq() == nq && realism->nv() == nv),
                  "realism", "of another size", "a Realism(nq, nv) of the plant's sizes");
          check_chunk(nq, nv, controller, kinematic_loop, settings, tables, outputs, x);
          Eigen::Map<Eigen::VectorXd> state(x.data(), plant.state_size());
          Eigen::VectorXd xv = state;
          const ChunkTables table_view = tables.view();
          const ChunkOutputs output_view = outputs.view();
          ChunkResult result;
          {
            nb::gil_scoped_release release;  // the loop touches no Python object
            result = run_chunk(plant, controller, kinematic_loop, settings, tables.k0,
                               tables.n, xv, table_view, output_view, realism);
          }
          state = xv;
          return std::make_tuple(result.ticks, static_cast<int>(result.status), result.axis,
                                 result.value);
        },
        "plant"_a, "controller"_a, "settings"_a, "tables"_a, "outputs"_a, "x"_a.noconvert(),
        "kinematic_loop"_a.none() = nb::none(), "realism"_a.none() = nb::none(),
        "Run the chunk's ticks of a closed loop on x (in place); returns (ticks, status, "
        "axis, value).");
}

}  // namespace mobman
