#include "bspline_network.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mobman {

BSplineNetwork::BSplineNetwork(const BSplineConfig& config, const RowMatrixXd& weights)
    : c_(config), weights_(weights) {
  const int k = c_.order, per_input = c_.n_intervals + k - 1;
  n_basis_ = 1;
  block_size_ = 1;
  strides_.assign(c_.n_inputs, 1);
  for (int i = c_.n_inputs - 1; i >= 0; --i) {
    strides_[i] = n_basis_;
    n_basis_ *= per_input;
    block_size_ *= k;
  }
  rows_.assign(block_size_, 0);
  values_.assign(c_.n_inputs * k, 0.0);
  // the active block's entries, first input outermost (C order): each entry's basis index per
  // input and its row offset, computed once
  block_digits_.assign(block_size_ * c_.n_inputs, 0);
  block_offsets_.assign(block_size_, 0);
  for (int b = 0; b < block_size_; ++b) {
    int rest = b;
    for (int i = c_.n_inputs - 1; i >= 0; --i) {
      block_digits_[b * c_.n_inputs + i] = rest % k;
      block_offsets_[b] += strides_[i] * (rest % k);
      rest /= k;
    }
  }
  a_ = VectorXd::Zero(block_size_);
  powers_ = VectorXd::Zero(k);
}

void BSplineNetwork::active_block(const Eigen::Ref<const VectorXd>& x) {
  const int k = c_.order, m = c_.n_intervals;
  const double scale = m / (c_.input_hi - c_.input_lo), shift = -c_.input_lo * scale;
  int base_row = 0;
  for (int i = 0; i < c_.n_inputs; ++i) {
    if (std::isnan(x[i])) throw std::domain_error("network input is NaN");
    // knot units t in [0, m]; inputs outside the range are clipped to it
    const double t = std::min(std::max(x[i] * scale + shift, 0.0), static_cast<double>(m));
    const int j = std::min(static_cast<int>(t), m - 1);  // t = m belongs to the last interval
    const double u = t - j;
    powers_[0] = 1.0;
    for (int r = 1; r < k; ++r) powers_[r] = powers_[r - 1] * u;
    for (int r = 0; r < k; ++r) {  // cancellation near u = 1 can give -1e-17: clip at 0
      values_[i * k + r] = std::max(powers_.dot(c_.segments.col(r)), 0.0);
    }
    base_row += strides_[i] * j;
  }
  // tensor product over the inputs
  for (int b = 0; b < block_size_; ++b) {
    double a = 1.0;
    for (int i = 0; i < c_.n_inputs; ++i) {
      a *= values_[i * k + block_digits_[b * c_.n_inputs + i]];
    }
    a_[b] = a;
    rows_[b] = base_row + block_offsets_[b];
  }
}

void BSplineNetwork::learn(const MatrixXd& x, const MatrixXd& target, MatrixXd& y) {
  for (int ch = 0; ch < c_.n_channels; ++ch) {
    active_block(x.row(ch).transpose());
    const int first = ch * n_basis_;
    // y = a W (eq 32) on the active block, e_n = target - y, W += l e_n a / |a|^2 (eq 33)
    double norm2 = 0.0;
    for (int b = 0; b < block_size_; ++b) norm2 += a_[b] * a_[b];
    const double gain = c_.learning_rate / norm2;
    for (int o = 0; o < c_.n_outputs; ++o) {
      double out = 0.0;
      for (int b = 0; b < block_size_; ++b) out += a_[b] * weights_(first + rows_[b], o);
      const double e_n = target(ch, o) - out;
      double updated = 0.0;
      for (int b = 0; b < block_size_; ++b) {
        double& w = weights_(first + rows_[b], o);
        w = std::min(std::max(w + a_[b] * gain * e_n, c_.output_lo[o]), c_.output_hi[o]);
        updated += a_[b] * w;
      }
      y(ch, o) = updated;
    }
  }
}

}  // namespace mobman
