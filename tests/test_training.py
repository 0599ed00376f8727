"""Offline training of the network (Section 4) and the shipped weights."""

from __future__ import annotations

import numpy as np

from mobman_pin.controllers import AdaptiveGPI, BSplineNetwork
from mobman_pin.controllers.adaptive_gpi import TRAINED_WEIGHTS
from mobman_pin.sim.run import make_controller
from mobman_pin.sim.training import train_offline


def test_training_is_deterministic_and_moves_the_weights(tmp_path, robots):
    a = train_offline(tmp_path / "a.npz", episodes=2, duration=3.0, seed=5)
    b = train_offline(tmp_path / "b.npz", episodes=2, duration=3.0, seed=5)
    wa, wb = BSplineNetwork.load(a).weights, BSplineNetwork.load(b).weights
    np.testing.assert_array_equal(wa, wb)
    nominal = AdaptiveGPI(robots["table2"]).network.weights
    assert np.abs(wa - nominal).max() > 1e-3
    assert not list(tmp_path.glob("*.tmp"))


def test_shipped_weights_load_and_respect_the_bounds(robots):
    network = BSplineNetwork.load(TRAINED_WEIGHTS)
    assert (network.n_channels, network.n_inputs, network.n_outputs) == (5, 2, 3)
    lo, hi = network.output_bounds.T
    assert (network.weights >= lo - 1e-12).all() and (network.weights <= hi + 1e-12).all()
    controller = make_controller("bspline", robots["table2"])
    assert controller.weights_file == TRAINED_WEIGHTS
