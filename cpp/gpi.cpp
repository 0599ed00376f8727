#include "gpi.hpp"

namespace mobman {

void gpi_gains(const VectorXd& omega, const VectorXd& zeta, const VectorXd& p, MatrixXd& b) {
  for (int i = 0; i < omega.size(); ++i) {  // eq 31 (as controllers/gains.py expands eq 30)
    const double bb = 2.0 * zeta[i] * omega[i], c = omega[i] * omega[i];
    const double m = bb * bb + 2.0 * c, bc = bb * c, cc = c * c;
    b(i, 0) = p[i] * cc;
    b(i, 1) = cc + 2.0 * bc * p[i];
    b(i, 2) = 2.0 * bc + p[i] * m;
    b(i, 3) = m + 2.0 * bb * p[i];
    b(i, 4) = 2.0 * bb + p[i];
  }
}

RobustGPI::RobustGPI(const RobotDynamics& model, const VectorXd& omega, const VectorXd& zeta,
                     const VectorXd& p, double dt, const GPIState& state)
    : model_(model), omega_(omega), zeta_(zeta), p_(p), betas_(omega.size(), 5), dt_(dt),
      state_(state), held_(Eigen::Array<bool, Eigen::Dynamic, 1>::Constant(model.nv(), false)),
      D_bar_(MatrixXd::Zero(model.nv(), model.nv())), w_(model.nv()) {
  gpi_gains(omega_, zeta_, p_, betas_);
}

void RobustGPI::compute(double, const Measurement& m, const ReferenceSample& ref, VectorXd& tau,
                        Eigen::Ref<MatrixXd> diagnostics) {
  const VectorXd e = m.p - ref.p;
  gains(e);
  const double h = 0.5 * dt_;
  auto J = state_.states.row(0), IA = state_.states.row(1), IB = state_.states.row(2),
       X = state_.states.row(3);
  auto gA = state_.integrands.row(0), gJ = state_.integrands.row(1),
       gB = state_.integrands.row(2), ge = state_.integrands.row(3);
  for (int i = 0; i < e.size(); ++i) {
    const double b0 = betas_(i, 0), b1 = betas_(i, 1), b2 = betas_(i, 2), b3 = betas_(i, 3),
                 b4 = betas_(i, 4);
    const double A = b0 / b4, B = (b1 - A) / b4, C = b2 - b3 * b4 - B;
    const double fA = A * e[i], fB = B * e[i];
    if (state_.started) {  // the trapezoidal rule on J, I_A, I_B and x' = -b4 x + e
      if (!held_[i]) {
        const double J_new = J[i] + h * (fA + gA[i]);
        IA[i] += h * (J_new + gJ[i]);
        J[i] = J_new;
        IB[i] += h * (fB + gB[i]);
      }
      X[i] = ((1.0 - b4 * h) * X[i] + h * (e[i] + ge[i])) / (1.0 + b4 * h);
    }
    gA[i] = fA;
    gJ[i] = J[i];
    gB[i] = fB;
    ge[i] = e[i];
    w_[i] = -(b3 * e[i] + IA[i] + IB[i] + C * X[i]);  // eq 25 through K(s)
  }
  state_.started = true;
  model_.reduced_mass(m.q, D_bar_);
  tau.noalias() = D_bar_ * w_;  // eq 27
  diagnostics.row(0) = omega_.transpose();
  diagnostics.row(1) = zeta_.transpose();
  diagnostics.row(2) = p_.transpose();
}

VectorXd RobustGPI::integral_input() const {
  return -(D_bar_ * (state_.states.row(1) + state_.states.row(2)).transpose());
}

}  // namespace mobman
