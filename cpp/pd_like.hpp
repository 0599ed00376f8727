// The model-based PD-like baseline of eq 41 (mirrors controllers/pd.py):
// tau = D_bar(q) (p*'' - Kp e - Kd e') + C_bar v + G_bar, e = p - p*, e' = v - p*'.
#pragma once

#include "controller.hpp"
#include "robot_dynamics.hpp"

namespace mobman {

class PDLike : public Controller {
 public:
  PDLike(const RobotDynamics& model, const VectorXd& kp, const VectorXd& kd)
      : model_(model), kp_(kp), kd_(kd), D_bar_(model.nv(), model.nv()), bias_(model.nv()) {}

  void compute(double, const Measurement& m, const ReferenceSample& ref, VectorXd& tau,
               Eigen::Ref<MatrixXd>) override {
    model_.mass_and_bias(m.q, m.v, D_bar_, bias_);
    const VectorXd e = m.p - ref.p, e_dot = m.v - ref.dp;
    tau.noalias() = D_bar_ * (ref.ddp - kp_.cwiseProduct(e) - kd_.cwiseProduct(e_dot));
    tau += bias_;
  }
  int nv() const override { return model_.nv(); }

 private:
  RobotDynamics model_;
  VectorXd kp_, kd_;
  MatrixXd D_bar_;
  VectorXd bias_;
};

}  // namespace mobman
