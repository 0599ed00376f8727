// The Python binding of the slip layer (cpp/slip_layer.hpp), _core.SlipLayer: built around a
// compiled GPI (kept alive with the layer) from the layer's settings and the robot's traction
// numbers, each checked here (mobman_pin/sim/compiled.py checks the same first, ParameterError).
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <string>
#include <utility>
#include <vector>

#include "bindings.hpp"
#include "slip_layer.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace mobman {

namespace {

using BoolIn = nb::ndarray<const bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
constexpr std::int64_t kPair = 2;  // (lowest, highest), (Y_+, Y_-), (p_ml, phi), (d_F, d_a)

void at_least(const char* name, double value, double low) {
  require(std::isfinite(value) && value >= low, name, std::to_string(value),
          ("a finite number >= " + std::to_string(low)).c_str());
}

}  // namespace

void bind_slip_layer(nb::module_& m) {
  nb::class_<SlipLayer, Controller>(m, "SlipLayer")
      .def("__init__", [](SlipLayer* self, RobustGPI& inner, const RobotDynamics& model,
                          double dt, const In<1>& friction_range, double friction_guess,
                          double friction_rate,
                          double learning_gate, double sliding_share, double accel_share,
                          double slide_share, double gravity, double bound_floor, double compensation,
                          double heading_gain, double sign_width, double top_speed,
                          const In<1>& disturbance_bounds, double moment_per_friction,
                          double weight, double half_track, double wheel_radius,
                          double estimate, const In<1>& averages, double fed_estimate,
                          const In<1>& measured, std::tuple<bool, bool> seen,
                          const BoolIn& saturated, const In<1>& last_p, bool has_last_p,
                          const In<1>& governor, bool governed, double last_phi,
                          bool has_last_phi, double yaw_rate) {
             const std::int64_t nv = model.nv();
             require(inner.nv() == nv, "inner.nv", std::to_string(inner.nv()),
                     ("the model's nv = " + std::to_string(nv)).c_str());
             positive("dt", dt);
             shape("friction_range", friction_range, {kPair}, "(lowest, highest)");
             finite("friction_range", friction_range.data(), kPair);
             require(friction_range.data()[0] >= 0.0 &&
                         friction_range.data()[1] >= friction_range.data()[0],
                     "friction_range", std::to_string(friction_range.data()[0]),
                     "0 <= lowest <= highest");
             for (const auto& [name, value] :
                  {std::pair{"friction_rate", friction_rate}, {"learning_gate", learning_gate},
                   {"bound_floor", bound_floor}, {"accel_share", accel_share},
                   {"gravity", gravity}, {"friction_guess", friction_guess}, {"compensation", compensation},
                   {"heading_gain", heading_gain}, {"top_speed", top_speed},
                   {"moment_per_friction", moment_per_friction}, {"weight", weight}}) {
               at_least(name, value, 0.0);
             }
             positive("sign_width", sign_width);
             require(sliding_share > 0.0 && sliding_share <= 1.0, "sliding_share",
                     std::to_string(sliding_share), "a number in (0, 1]");
             require(slide_share >= 0.0 && slide_share <= 1.0, "slide_share",
                     std::to_string(slide_share), "a number in [0, 1]");
             finite("last_phi", last_phi);
             finite("yaw_rate", yaw_rate);
             positive("half_track", half_track);
             positive("wheel_radius", wheel_radius);
             shape("disturbance_bounds", disturbance_bounds, {kPair}, "(d_F, d_a)");
             finite("disturbance_bounds", disturbance_bounds.data(), kPair);
             finite("estimate", estimate);
             shape("averages", averages, {kPair}, "(Y_+, Y_-)");
             finite("averages", averages.data(), kPair);
             finite("fed_estimate", fed_estimate);
             shape("measured", measured, {kPair}, "(Y_+, Y_-) from 0");
             finite("measured", measured.data(), kPair);
             shape("saturated", saturated, {nv}, "one per axis of the model");
             shape("last_p", last_p, {kPair}, "(p_ml, phi)");
             finite("last_p", last_p.data(), kPair);
             shape("governor", governor, {kPair}, "(e_p, e_v)");
             finite("governor", governor.data(), kPair);
             const SlipSettings settings{
                 friction_range.data()[0], friction_range.data()[1], friction_guess, friction_rate,
                 learning_gate, sliding_share, accel_share, slide_share, gravity, bound_floor, compensation, heading_gain, sign_width, top_speed,
                 disturbance_bounds.data()[0], disturbance_bounds.data()[1],
                 moment_per_friction, weight, half_track, wheel_radius};
             SlipState state{estimate, Eigen::Vector2d(vec(averages)), fed_estimate,
                             Eigen::Vector2d(vec(measured)), {}, {},
                             Eigen::Vector2d(vec(last_p)), has_last_p,
                             Eigen::Vector2d(vec(governor)), governed, last_phi, has_last_phi,
                             yaw_rate};
             state.seen << std::get<0>(seen), std::get<1>(seen);
             state.saturated = Eigen::Map<const Eigen::Array<bool, Eigen::Dynamic, 1>>(
                 saturated.data(), nv);
             new (self) SlipLayer(inner, model, settings, state, dt);
           },
           "inner"_a, "model"_a, "dt"_a, "friction_range"_a, "friction_guess"_a,
           "friction_rate"_a,
           "learning_gate"_a, "sliding_share"_a, "accel_share"_a, "slide_share"_a, "gravity"_a, "bound_floor"_a, "compensation"_a, "heading_gain"_a,
           "sign_width"_a, "top_speed"_a, "disturbance_bounds"_a, "moment_per_friction"_a,
           "weight"_a, "half_track"_a, "wheel_radius"_a, "estimate"_a, "averages"_a,
           "fed_estimate"_a, "measured"_a, "seen"_a, "saturated"_a, "last_p"_a, "has_last_p"_a, "governor"_a, "governed"_a,
           "last_phi"_a, "has_last_phi"_a, "yaw_rate"_a, nb::keep_alive<1, 2>())
      .def_prop_ro("inner", [](SlipLayer& c) -> RobustGPI& { return c.inner(); },
                   nb::rv_policy::reference_internal)
      .def_prop_ro("state", [](const SlipLayer& c) {
        const SlipState& s = c.state();
        return std::make_tuple(s.estimate, VectorXd(s.averages), s.fed_estimate,
                               VectorXd(s.measured),
                               std::make_tuple(bool(s.seen[0]), bool(s.seen[1])),
                               std::vector<bool>(s.saturated.data(),
                                                 s.saturated.data() + s.saturated.size()),
                               VectorXd(s.last_p), s.has_last_p, VectorXd(s.governor),
                               s.governed, s.last_phi, s.has_last_phi, s.yaw_rate);
      });
}

}  // namespace mobman
