#include "slip_layer.hpp"

#include <algorithm>
#include <cmath>

namespace mobman {

namespace {
constexpr double kSlideFilterTime = 0.02;  // the slide gate's filter time constant [s]
}  // namespace

SlipLayer::SlipLayer(RobustGPI& inner, const RobotDynamics& model, const SlipSettings& settings,
                     const SlipState& state, double dt)
    : inner_(inner), model_(model), settings_(settings), state_(state), dt_(dt),
      D_scratch_(model.nv(), model.nv()), gravity_(model.nv()),
      zero_v_(VectorXd::Zero(model.nv())) {}

void SlipLayer::compute(double t, const Measurement& m, const ReferenceSample& given,
                        VectorXd& tau, Eigen::Ref<MatrixXd> diagnostics) {
  const SlipSettings& s = settings_;
  inner_.held() = state_.saturated;  // anti-windup: the axes bounded at the last tick
  const ReferenceSample& ref = govern(given);  // 0
  inner_.compute(t, m, ref, tau, diagnostics.topRows(inner_.n_diagnostics()));
  const double fed_estimate = s.friction_rate == 0.0 ? state_.estimate : state_.fed_estimate;
  const double moment = fed_estimate * s.moment_per_friction;  // 0 until read, if learning
  const double e_phi = m.p[1] - ref.p[1];
  const double sign = std::tanh((ref.dp[1] - s.heading_gain * e_phi) / s.sign_width);
  const double fed = s.compensation * moment * sign;
  tau[1] += fed;  // 1: toward where the loop turns
  model_.mass_and_bias(m.q, zero_v_, D_scratch_, gravity_);  // 2: G_bar at v = 0, arm rows
  tau.tail(tau.size() - 2) += gravity_.tail(gravity_.size() - 2);
  bound(tau);  // 3
  if (s.top_speed > 0.0) speed_line(tau, m.p);  // 4
  measure_yaw_rate(m.p[1]);
  learn(ref, fed);
  diagnostics.row(inner_.n_diagnostics()).setConstant(state_.estimate);
}

const ReferenceSample& SlipLayer::govern(const ReferenceSample& ref) {
  if (settings_.accel_share == 0.0) return ref;
  if (!state_.governed) {  // from rest at p*(0)
    state_.governor << 0.0, -ref.dp[0];
    state_.governed = true;
  }
  const double e_p = state_.governor[0];
  double e_v = state_.governor[1];
  const double a_ref = ref.ddp[0];
  const double limit =
      settings_.accel_share * std::max(state_.estimate, settings_.friction_guess) * settings_.gravity;
  const double a = std::min(std::max(a_ref - 40.0 * e_v - 400.0 * e_p, -limit), limit);
  governed_ = ref;
  governed_.p[0] += e_p;
  governed_.dp[0] += e_v;
  governed_.ddp[0] = a;
  e_v += dt_ * (a - a_ref);
  state_.governor << e_p + dt_ * e_v, e_v;
  return governed_;
}

void SlipLayer::bound(VectorXd& tau) {
  const SlipSettings& s = settings_;
  const double mu_b = std::max(state_.estimate, s.bound_floor);
  const double limits[2] = {mu_b * s.weight + s.d_F, mu_b * s.weight * s.half_track + s.d_a};
  for (int axis = 0; axis < 2; ++axis) {
    state_.saturated[axis] = std::abs(tau[axis]) > limits[axis];
    tau[axis] = std::min(std::max(tau[axis], -limits[axis]), limits[axis]);
  }
}

void SlipLayer::speed_line(VectorXd& tau, const VectorXd& p) {
  const Eigen::Vector2d last = state_.last_p;
  const bool had = state_.has_last_p;
  state_.last_p << p[0], p[1];
  state_.has_last_p = true;
  if (!had) return;
  const double r = settings_.wheel_radius, c = settings_.half_track;
  const double u = (p[0] - last[0]) / dt_, omega = (p[1] - last[1]) / dt_;
  const double F = tau[0], tau_a = tau[1];
  double sides[2];
  for (int k = 0; k < 2; ++k) {  // left, right: (u - side c omega) / r, r/2 (F - side tau_a / c)
    const double side = k == 0 ? 1.0 : -1.0;
    const double torque = 0.5 * r * (F - side * tau_a / c);
    const double spin = (u - side * c * omega) / r;
    const double scale = 1.0 - std::copysign(1.0, torque) * spin / settings_.top_speed;
    sides[k] = torque * std::min(std::max(scale, 0.0), 1.0);
  }
  tau[0] = (sides[0] + sides[1]) / r;
  tau[1] = c * (sides[1] - sides[0]) / r;
}

// omega_m += a ((phi_k - phi_{k-1}) / dt - omega_m), a = dt / (T + dt), T = 20 ms (0 at the
// first tick).
void SlipLayer::measure_yaw_rate(double phi) {
  const double last = state_.last_phi;
  const bool had = state_.has_last_phi;
  state_.last_phi = phi;
  state_.has_last_phi = true;
  if (!had) return;
  const double a = dt_ / (kSlideFilterTime + dt_);
  state_.yaw_rate += a * ((phi - last) / dt_ - state_.yaw_rate);
}

// The slide gate: the base turns the commanded way at > slide_share |omega*|.
bool SlipLayer::slides(double omega_ref) const {
  if (settings_.slide_share == 0.0) return true;
  return state_.yaw_rate * omega_ref > 0.0 &&
         std::abs(state_.yaw_rate) > settings_.slide_share * std::abs(omega_ref);
}

void SlipLayer::learn(const ReferenceSample& ref, double fed) {
  const SlipSettings& s = settings_;
  const double omega_ref = ref.dp[1];
  if (!(s.moment_per_friction > 1e-9) || state_.saturated[1] ||
      std::abs(omega_ref) <= s.learning_gate || s.friction_rate == 0.0 || !slides(omega_ref)) {
    return;
  }
  const double held_input = inner_.integral_input()[1];
  const double y = fed + held_input - inner_.mass().row(1).dot(ref.ddp);
  const int d = omega_ref > 0 ? 0 : 1;
  const double sign = d == 0 ? 1.0 : -1.0;
  const bool first = !state_.seen[d];
  state_.seen[d] = true;
  const double rate = dt_ * s.friction_rate;
  const double unit = s.sliding_share * s.moment_per_friction;
  Eigen::Vector2d* averages[2] = {&state_.averages, &state_.measured};  // from the guess, from 0
  double* estimates[2] = {&state_.estimate, &state_.fed_estimate};
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d& Y = *averages[k];
    if (first && state_.seen[1 - d]) Y[d] = Y[1 - d];  // a first reading starts from the other's
    Y[d] += rate * (sign * y - Y[d]);
    const double mean = state_.seen[1 - d] ? 0.5 * (Y[0] + Y[1]) : Y[d];
    *estimates[k] = std::min(std::max(mean / unit, s.friction_lo), s.friction_hi);
  }
}

}  // namespace mobman
