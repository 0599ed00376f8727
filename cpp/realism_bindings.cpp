// The Python binding of the compiled realism (cpp/realism.hpp), _core.Realism: made with the
// plant's sizes and the delay, then each piece switched on with its tables (checked here against
// nq, nv and the number of wheels); run_chunk takes it (realism=...). Also the loop's status
// codes (cpp/loop_status.hpp) as CHUNK_STATUS and CONTACT_STEP. mobman_pin/sim/compiled.py
// checks the same first (ParameterError).
#include <nanobind/stl/tuple.h>

#include <string>
#include <tuple>

#include "bindings.hpp"
#include "loop_status.hpp"
#include "realism.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mobman {

namespace {

// Largest delay [control periods] (mobman_pin.sim.options.MAX_DELAY).
constexpr long kMaxDelay = 1000000;

void use_motor_lines(Realism& r, const In<1>& arm_stall, const In<1>& arm_inverse_top,
                     const In<1>& wheel_stall, const In<1>& wheel_inverse_top,
                     const In<2>& to_wheels, const In<2>& from_wheels, bool arm_on,
                     bool wheels_on) {
  require(!wheels_on || r.has_encoders(), "wheels_on", "True", "use_encoders() first");
  const std::int64_t n_arm = r.nv() - 2, n_wheels = wheels_on ? r.n_wheels() : 0;
  shape("arm_stall", arm_stall, {n_arm}, "(n arm joints): stall torques");
  shape("arm_inverse_top", arm_inverse_top, {n_arm}, "(n arm joints): 1 / top speeds");
  shape("wheel_stall", wheel_stall, {n_wheels}, "(n wheels, none when off): stall torques");
  shape("wheel_inverse_top", wheel_inverse_top, {n_wheels}, "(n wheels): 1 / top speeds");
  shape("to_wheels", to_wheels, {n_wheels, 2}, "(n wheels, 2): [F, tau_a] to wheel torques");
  shape("from_wheels", from_wheels, {2, n_wheels}, "(2, n wheels): W^T");
  finite("arm_inverse_top", arm_inverse_top.data(), n_arm);
  finite("wheel_inverse_top", wheel_inverse_top.data(), n_wheels);
  finite("to_wheels", to_wheels.data(), 2 * n_wheels);
  finite("from_wheels", from_wheels.data(), 2 * n_wheels);
  r.use_motor_lines(MotorLines(MotorLineTables{
      vec(arm_stall), vec(arm_inverse_top), vec(wheel_stall), vec(wheel_inverse_top),
      mat(to_wheels), mat(from_wheels), arm_on, wheels_on}));
}

}  // namespace

void bind_realism(nb::module_& m) {
  m.attr("CHUNK_STATUS") = nb::make_tuple(
      nb::make_tuple("OK", static_cast<int>(ChunkStatus::ok)),
      nb::make_tuple("BAD_INPUT", static_cast<int>(ChunkStatus::bad_input)),
      nb::make_tuple("DIVERGED", static_cast<int>(ChunkStatus::diverged)));
  m.attr("CONTACT_STEP") = nb::make_tuple(
      nb::make_tuple("PERIOD_END", static_cast<int>(kPeriodEnd)),
      nb::make_tuple("DIVERGED", static_cast<int>(kDiverged)));

  nb::class_<Realism>(m, "Realism")
      .def("__init__", [](Realism* self, int nq, int nv, long delay) {
             require(nv >= 2 && nq == nv + 1, "nq", std::to_string(nq), "nv + 1, nv >= 2");
             require(delay >= 0 && delay <= kMaxDelay, "delay", std::to_string(delay),
                     "an integer in [0, 1000000] [control periods]");
             new (self) Realism(nq, nv, delay);
           }, "nq"_a, "nv"_a, "delay"_a)
      .def_prop_ro("nq", &Realism::nq)
      .def_prop_ro("nv", &Realism::nv)
      .def("use_encoders", [](Realism& r, const In<2>& wheel_map) {
             require(!r.has_encoders(), "encoders", "set", "one use_encoders() a realism");
             require(wheel_map.shape(0) >= 1, "wheel_map", "no wheels", "at least one wheel");
             shape("wheel_map", wheel_map, {kAnyExtent, 2}, "(n wheels, 2): eq 3's W");
             finite("wheel_map", wheel_map.data(), 2 * wheel_map.shape(0));
             r.use_encoders(RollingEncoders(mat(wheel_map)));
           }, "wheel_map"_a, "The reduced plant's wheel encoders (eq 3 integrated).")
      .def("use_odometry", [](Realism& r, const In<2>& inverse, double l_p) {
             require(r.has_encoders(), "odometry", "without encoders", "use_encoders() first");
             shape("inverse", inverse, {2, r.n_wheels()}, "(2, n wheels): W+");
             finite("inverse", inverse.data(), 2 * r.n_wheels());
             finite("l_p", l_p);
             r.use_odometry(Odometry(mat(inverse), l_p, r.nq(), r.nv()));
           }, "inverse"_a, "l_p"_a, "Dead reckoning of the base pose from the encoders.")
      .def("use_lag", [](Realism& r, double decay, double mean) {
             require(decay >= 0.0 && decay < 1.0, "decay", std::to_string(decay), "in [0, 1)");
             require(mean > 0.0 && mean <= 1.0, "mean", std::to_string(mean), "in (0, 1]");
             r.use_lag(ActuatorLag(decay, mean, r.nv()));
           }, "decay"_a, "mean"_a, "The first-order lag: decay e^(-dt/T), mean (T/dt)(1 - decay).")
      .def("use_motor_lines", &use_motor_lines, "arm_stall"_a, "arm_inverse_top"_a,
           "wheel_stall"_a, "wheel_inverse_top"_a, "to_wheels"_a, "from_wheels"_a, "arm_on"_a,
           "wheels_on"_a, "The motors' torque-speed lines.")
      .def_prop_ro("drift", [](const Realism& r) {
             const OdometryDrift& d = r.drift();
             return std::make_tuple(d.position_max, d.position_final, d.heading_max,
                                    d.heading_final);
           }, "Odometry's error so far: (position max, final [m], heading max, final [rad]).");
}

}  // namespace mobman
