// The control interface (mirrors controllers/base.py): each control period a controller gets the
// measurement and the reference sample and returns tau = [F, tau_a, tau1..taun] [N, N m].
#pragma once

#include <Eigen/Core>

namespace mobman {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Measurement {
  const VectorXd& p;  // [p_ml, phi, q1..qn] (eq 21)
  const VectorXd& q;  // [x, y, phi, q1..qn]
  const VectorXd& v;  // [u, omega, dq1..dqn]
};

struct ReferenceSample {
  VectorXd p, dp, ddp;  // p*, p*', p*''
};

class Controller {
 public:
  virtual ~Controller() = default;
  // tau (nv) for the next period; diagnostics: one row of nv per named diagnostic.
  virtual void compute(double t, const Measurement& m, const ReferenceSample& ref, VectorXd& tau,
                       Eigen::Ref<MatrixXd> diagnostics) = 0;
  virtual int n_diagnostics() const { return 0; }
  // The size of tau and of the measured p and v it expects: its model's nv (2 + n arm joints),
  // which must be the plant's (checked at the boundary, cpp/bindings.cpp).
  virtual int nv() const = 0;
};

}  // namespace mobman
