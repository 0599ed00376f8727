// The B-Spline associative memory of eqs 32-33, batched over independent channels (mirrors
// controllers/bspline_network.py, which documents the basis): uniform knots, tensor-product basis,
// local support, eq 33 on the active block, weights clipped to the output bounds.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace mobman {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct BSplineConfig {
  int n_channels, n_inputs, n_outputs, order, n_intervals;
  double input_lo, input_hi;
  MatrixXd segments;          // (order x order): basis values = [1, u, .., u^(k-1)] segments
  VectorXd output_lo, output_hi;  // (n_outputs); +-inf where unbounded
  double learning_rate;       // l of eq 33
};

class BSplineNetwork {
 public:
  // weights: (n_channels * n_basis) x n_outputs, row-major as the Python (C, n_basis, O) array.
  BSplineNetwork(const BSplineConfig& config, const RowMatrixXd& weights);

  // One step of eq 33 towards `target` (C x O) at inputs x (C x n); returns the new outputs y.
  void learn(const MatrixXd& x, const MatrixXd& target, MatrixXd& y);
  const RowMatrixXd& weights() const { return weights_; }

 private:
  void active_block(const Eigen::Ref<const VectorXd>& x);  // rows_ and a_ of one channel

  BSplineConfig c_;
  int n_basis_, block_size_;
  RowMatrixXd weights_;
  std::vector<int> strides_, rows_, block_digits_, block_offsets_;
  std::vector<double> values_;  // (n_inputs x order) univariate basis values
  VectorXd a_, powers_;
};

}  // namespace mobman
