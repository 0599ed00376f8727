"""The batched B-Spline network (eqs 32-33) against a slow Cox-de Boor reference, and its laws."""

from __future__ import annotations

import itertools
import os

import numpy as np
import pytest

from mobman_pin.controllers.bspline_network import BSplineNetwork
from mobman_pin.errors import ParameterError

BOUNDS = [[0.5, 20.0], [0.2, 3.0], [0.5, 40.0]]  # (lo, hi) of ω [rad/s], ζ [-], P [rad/s]


def knots(order: int, n_intervals: int, lo: float, hi: float) -> np.ndarray:
    """The uniform knot vector, extended by order - 1 knots beyond each end of [lo, hi]."""
    h = (hi - lo) / n_intervals
    return lo + h * np.arange(-(order - 1), n_intervals + order)


def cox_de_boor(t: np.ndarray, i: int, order: int, x: float) -> float:
    """N_{i,order}(x) by the Cox-de Boor recursion, half-open intervals [t_i, t_{i+1})."""
    if order == 1:
        return 1.0 if t[i] <= x < t[i + 1] else 0.0
    left = (x - t[i]) / (t[i + order - 1] - t[i]) * cox_de_boor(t, i, order - 1, x)
    right = (t[i + order] - x) / (t[i + order] - t[i + 1]) * cox_de_boor(t, i + 1, order - 1, x)
    return left + right


def reference_basis(net: BSplineNetwork, x: np.ndarray) -> np.ndarray:
    """Dense a(x), shape (C, n_basis): tensor product (C order) of Cox-de Boor on clipped x."""
    lo, hi = net.input_range
    t = knots(net.order, net.n_intervals, lo, hi)
    per_input = net.n_intervals + net.order - 1
    rows = []
    for channel in np.clip(x, lo, hi):
        a = np.ones(1)
        for value in channel:
            a = np.outer(a, [cox_de_boor(t, i, net.order, value) for i in range(per_input)])
            a = a.ravel()
        rows.append(a)
    return np.array(rows)


def random_inputs(rng: np.random.Generator, net: BSplineNetwork, spread: float = 1.0) -> np.ndarray:
    lo, hi = net.input_range
    middle, half = (lo + hi) / 2.0, (hi - lo) / 2.0 * spread
    return rng.uniform(middle - half, middle + half, (net.n_channels, net.n_inputs))


def special_inputs(net: BSplineNetwork) -> list[np.ndarray]:
    """Every knot inside the range, both range ends, and points just inside them."""
    lo, hi = net.input_range
    points = np.concatenate((
        np.linspace(lo, hi, net.n_intervals + 1),
        [np.nextafter(lo, hi), np.nextafter(hi, lo)],
    ))
    combos = itertools.product(points, repeat=net.n_inputs)
    flat = np.array(list(combos))
    return [
        np.resize(flat[start:], (net.n_channels, net.n_inputs))
        for start in range(0, len(flat), net.n_channels)
    ]


CONFIGS = [
    {"order": 1, "n_inputs": 2},
    {"order": 2, "n_inputs": 2},
    {"order": 3, "n_inputs": 2},
    {"order": 4, "n_inputs": 2},
    {"order": 3, "n_inputs": 1, "n_intervals": 7},
    {"order": 2, "n_inputs": 3, "n_intervals": 3},
    {"order": 4, "n_inputs": 2, "n_intervals": 2, "input_range": (-0.5, 2.0)},
]
CONFIG_IDS = [
    "order1", "order2", "order3", "order4", "1-input", "3-inputs", "order4-range(-0.5,2)"
]


@pytest.mark.parametrize("config", CONFIGS, ids=CONFIG_IDS)
def test_partition_of_unity_and_non_negative(config: dict) -> None:
    net = BSplineNetwork(n_channels=5, **config)
    rng = np.random.default_rng(0)
    inputs = [random_inputs(rng, net) for _ in range(200)] + special_inputs(net)
    for x in inputs:
        a = net.basis(x)
        assert a.shape == (5, net.n_basis)
        assert (a >= 0.0).all()
        np.testing.assert_allclose(a.sum(axis=1), 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("config", CONFIGS, ids=CONFIG_IDS)
def test_local_support(config: dict) -> None:
    net = BSplineNetwork(n_channels=5, **config)
    k, n = net.order, net.n_inputs
    per_input = net.n_intervals + k - 1
    lo, hi = net.input_range
    t = knots(k, net.n_intervals, lo, hi)
    rng = np.random.default_rng(1)
    for x in [random_inputs(rng, net) for _ in range(100)] + special_inputs(net):
        a = net.basis(x)
        for channel in range(net.n_channels):
            nonzero = np.flatnonzero(a[channel])
            assert nonzero.size <= k**n
            for j in range(net.n_basis):
                index = np.unravel_index(j, (per_input,) * n)
                starts, ends = t[list(index)], t[[i + k for i in index]]
                inside_closed = ((starts <= x[channel]) & (x[channel] <= ends)).all()
                # Strictly inside, by more than the rounding of the map from x to knot units.
                margin = 1e-12 * (hi - lo)
                inside_open = ((starts + margin < x[channel]) & (x[channel] < ends - margin)).all()
                if a[channel, j] > 0.0:
                    assert inside_closed, (x[channel], index)
                if inside_open and k > 1:
                    assert a[channel, j] > 0.0, (x[channel], index)


@pytest.mark.parametrize("config", CONFIGS[1:], ids=CONFIG_IDS[1:])
def test_fast_basis_matches_cox_de_boor(config: dict) -> None:
    net = BSplineNetwork(n_channels=4, **config)
    rng = np.random.default_rng(2)
    inputs = [random_inputs(rng, net, spread=1.2) for _ in range(60)] + special_inputs(net)
    for x in inputs:
        np.testing.assert_allclose(net.basis(x), reference_basis(net, x), rtol=0, atol=1e-13)


def test_order_one_matches_cox_de_boor_inside_the_range() -> None:
    net = BSplineNetwork(n_channels=3, order=1)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = random_inputs(rng, net, spread=0.999)
        np.testing.assert_array_equal(net.basis(x), reference_basis(net, x))


def test_inputs_outside_the_range_are_clipped() -> None:
    net = BSplineNetwork(n_channels=3, initial_weights=np.arange(3.0))
    x = np.array([[-5.0, 0.3], [np.inf, -np.inf], [0.2, 1.0 + 1e-9]])
    clipped = np.array([[-1.0, 0.3], [1.0, -1.0], [0.2, 1.0]])
    np.testing.assert_array_equal(net.basis(x), net.basis(clipped))


def test_output_is_basis_times_weights() -> None:
    rng = np.random.default_rng(4)
    net = BSplineNetwork(initial_weights=rng.normal(size=(5, 49, 3)))
    for _ in range(20):
        x = random_inputs(rng, net)
        expected = np.einsum("cb,cbo->co", net.basis(x), net.weights)
        np.testing.assert_allclose(net.predict(x), expected, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("learning_rate", [0.2, 0.5, 1.0, 1.7], ids=lambda v: f"l={v}")
def test_update_on_fixed_input_shrinks_error_geometrically(learning_rate: float) -> None:
    rng = np.random.default_rng(5)
    net = BSplineNetwork(
        initial_weights=rng.uniform(1.0, 2.0, (5, 3)), learning_rate=learning_rate
    )
    x = random_inputs(rng, net)
    target = rng.uniform(3.0, 4.0, (5, 3))
    error = target - net.predict(x)
    for _ in range(12):
        after = net.update(x, error)
        np.testing.assert_allclose(after, net.predict(x), rtol=1e-15)
        new_error = target - after
        np.testing.assert_allclose(new_error, (1.0 - learning_rate) * error, atol=1e-12)
        error = new_error


def test_update_changes_only_the_active_weights_of_each_channel() -> None:
    rng = np.random.default_rng(6)
    net = BSplineNetwork(initial_weights=1.0)
    x = random_inputs(rng, net)
    before = net.weights
    e_n = np.zeros((5, 3))
    e_n[2] = [1.0, -2.0, 0.5]
    net.update(x, e_n)
    changed = net.weights != before
    assert not changed[[0, 1, 3, 4]].any()
    active = net.basis(x)[2] > 0.0
    assert (changed[2].any(axis=1) == active).all()


def test_learns_a_smooth_map() -> None:
    rng = np.random.default_rng(7)
    net = BSplineNetwork(n_channels=2, n_outputs=1, learning_rate=0.5)

    def target(x: np.ndarray) -> np.ndarray:
        return (np.sin(2.0 * x[:, :1]) * np.cos(x[:, 1:]) + 2.0) * [[1.0], [3.0]]

    for _ in range(4000):
        x = random_inputs(rng, net)
        net.update(x, target(x) - net.predict(x))
    test_points = [random_inputs(rng, net) for _ in range(200)]
    errors = np.array([abs(target(x) - net.predict(x)) for x in test_points])
    assert errors.mean() < 0.02  # from about 5 before training
    assert errors.max() < 0.3


def test_bounded_outputs_stay_in_bounds_under_adversarial_errors() -> None:
    rng = np.random.default_rng(8)
    bounds = np.array(BOUNDS)
    net = BSplineNetwork(initial_weights=[2.0, 0.9, 3.0], output_bounds=bounds)
    for step in range(500):
        x = random_inputs(rng, net, spread=1.3)
        e_n = rng.choice([-1.0, 1.0], (5, 3)) * 10.0 ** rng.uniform(-3, 8, (5, 3))
        if step % 50 == 0:
            e_n[:] = 1e300 * (1 if step % 100 else -1)
        y = net.update(x, e_n)
        weights = net.weights
        assert (weights >= bounds[:, 0]).all() and (weights <= bounds[:, 1]).all()
        for out in (y, net.predict(random_inputs(rng, net, spread=1.3))):
            tolerance = 1e-14 * abs(bounds).max()
            assert (out >= bounds[:, 0] - tolerance).all()
            assert (out <= bounds[:, 1] + tolerance).all()
    # Saturation is reachable: pushing one way for long enough pins outputs at a bound.
    x = random_inputs(rng, net)
    for _ in range(200):
        y = net.update(x, np.full((5, 3), 1e3))
    np.testing.assert_allclose(y, np.broadcast_to(bounds[:, 1], (5, 3)), rtol=1e-12)


def test_one_sided_bounds() -> None:
    net = BSplineNetwork(
        initial_weights=1.0, output_bounds=[[0.1, np.inf], [-np.inf, 2.0], [0.0, 1.0]]
    )
    x = np.zeros((5, 2))
    y = net.update(x, np.array([[-1e6, 1e6, 5.0]] * 5))
    np.testing.assert_allclose(y, [[0.1, 2.0, 1.0]] * 5)


@pytest.mark.parametrize(
    ("initial", "check"),
    [
        (1.5, lambda w: (w == 1.5).all()),
        ([1.0, 2.0, 3.0], lambda w: (w == [1.0, 2.0, 3.0]).all()),
        (np.arange(15.0).reshape(5, 3), lambda w: (w[4, 17] == [12.0, 13.0, 14.0]).all()),
        (np.ones((5, 49, 3)), lambda w: (w == 1.0).all()),
    ],
    ids=["scalar", "per output", "per channel and output", "full"],
)
def test_initial_weights(initial: object, check) -> None:
    net = BSplineNetwork(initial_weights=initial)
    weights = net.weights
    assert weights.shape == (5, 49, 3)
    assert check(weights)
    weights[:] = -7.0  # a copy: the network is untouched
    assert check(net.weights)


def test_predict_sees_inputs_changed_in_place() -> None:
    rng = np.random.default_rng(9)
    net = BSplineNetwork(initial_weights=rng.normal(size=(5, 49, 3)))
    x = random_inputs(rng, net)
    first = net.predict(x)
    x[1, 0] = -x[1, 0] + 0.1
    second = net.predict(x)
    np.testing.assert_allclose(second, np.einsum("cb,cbo->co", net.basis(x), net.weights))
    assert not np.allclose(first[1], second[1])


@pytest.mark.parametrize("bounds", [None, BOUNDS], ids=["unbounded", "bounded"])
def test_save_load_round_trip(tmp_path, bounds) -> None:
    rng = np.random.default_rng(10)
    net = BSplineNetwork(
        n_channels=4, order=4, n_intervals=3, input_range=(-2.0, 0.5), learning_rate=0.35,
        initial_weights=[2.0, 0.9, 3.0], output_bounds=bounds,
    )
    for _ in range(30):
        x = random_inputs(rng, net)
        net.update(x, rng.normal(size=(4, 3)))
    path = net.save(tmp_path / "network.npz")
    assert sorted(os.listdir(tmp_path)) == ["network.npz"]  # no temporary file left behind
    loaded = BSplineNetwork.load(path)
    for name in ("n_channels", "n_inputs", "n_outputs", "order", "n_intervals", "input_range",
                 "learning_rate", "n_basis"):
        assert getattr(loaded, name) == getattr(net, name), name
    np.testing.assert_array_equal(loaded.weights, net.weights)
    if bounds is None:
        assert loaded.output_bounds is None
    else:
        np.testing.assert_array_equal(loaded.output_bounds, net.output_bounds)
    x = random_inputs(rng, net)
    np.testing.assert_array_equal(loaded.predict(x), net.predict(x))


def fields_of(net: BSplineNetwork) -> dict:
    return {
        "order": net.order, "n_intervals": net.n_intervals, "n_inputs": net.n_inputs,
        "input_range": np.array(net.input_range), "output_bounds": np.zeros((0, 2)),
        "learning_rate": net.learning_rate, "weights": net.weights,
    }


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"weights": np.zeros((5, 48, 3))}, "initial_weights"),
        ({"weights": np.zeros((5, 49))}, "weights"),
        ({"order": 4}, "initial_weights"),
        ({"n_inputs": np.array([2, 2])}, "n_inputs"),
        ({"output_bounds": np.zeros((2, 2))}, "output_bounds"),
        ({"input_range": np.array([1.0, 0.0])}, "input_range"),
        ({"learning_rate": 3.0}, "learning_rate"),
        ({"weights": None}, "weights"),
    ],
    ids=["n_basis", "weights 2-D", "order", "n_inputs array", "bounds", "range", "rate", "no W"],
)
def test_load_rejects_inconsistent_files(tmp_path, change: dict, field: str) -> None:
    fields = fields_of(BSplineNetwork()) | change
    path = tmp_path / "bad.npz"
    np.savez(path, **{key: value for key, value in fields.items() if value is not None})
    with pytest.raises(ParameterError) as info:
        BSplineNetwork.load(path)
    assert info.value.field == field


def test_load_rejects_files_that_are_not_npz(tmp_path) -> None:
    path = tmp_path / "network.npz"
    path.write_text("not a zip file")
    with pytest.raises(ParameterError) as info:
        BSplineNetwork.load(path)
    assert info.value.field == "path"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"order": 0}, "order"),
        ({"order": 2.0}, "order"),
        ({"order": True}, "order"),
        ({"n_intervals": 0}, "n_intervals"),
        ({"n_channels": 0}, "n_channels"),
        ({"n_inputs": -1}, "n_inputs"),
        ({"n_outputs": 0}, "n_outputs"),
        ({"learning_rate": 0.0}, "learning_rate"),
        ({"learning_rate": 2.0}, "learning_rate"),
        ({"learning_rate": -0.1}, "learning_rate"),
        ({"learning_rate": float("nan")}, "learning_rate"),
        ({"learning_rate": "fast"}, "learning_rate"),
        ({"input_range": (1.0, -1.0)}, "input_range"),
        ({"input_range": (0.0, np.inf)}, "input_range"),
        ({"input_range": (0.0, 1.0, 2.0)}, "input_range"),
        ({"output_bounds": [[0.0, 1.0]] * 2}, "output_bounds"),
        ({"output_bounds": [[1.0, 0.0]] * 3}, "output_bounds"),
        ({"output_bounds": [[0.0, np.nan]] * 3}, "output_bounds"),
        ({"initial_weights": np.zeros((5, 48, 3))}, "initial_weights"),
        ({"initial_weights": [1.0, 2.0]}, "initial_weights"),
        ({"initial_weights": np.nan}, "initial_weights"),
        ({"initial_weights": 5.0, "output_bounds": [[0.0, 1.0]] * 3}, "initial_weights"),
    ],
    ids=lambda value: None,
)
def test_bad_configuration_raises(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        BSplineNetwork(**kwargs)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("x", "e_n", "field"),
    [
        (np.zeros((5, 3)), np.zeros((5, 3)), "x"),
        (np.zeros(10), np.zeros((5, 3)), "x"),
        (np.zeros((4, 2)), np.zeros((5, 3)), "x"),
        (np.array([[0.0, np.nan]] * 5), np.zeros((5, 3)), "x"),
        (np.zeros((5, 2)), np.zeros((5, 2)), "e_n"),
        (np.zeros((5, 2)), np.zeros(15), "e_n"),
        (np.zeros((5, 2)), np.full((5, 3), np.nan), "e_n"),
        (np.zeros((5, 2)), np.array([[np.inf, -np.inf, 0.0]] * 5), "e_n"),
    ],
    ids=["x 3 inputs", "x flat", "x 4 channels", "x NaN", "e_n 2 outputs", "e_n flat",
         "e_n NaN", "e_n inf"],
)
def test_bad_call_arguments_raise(x: np.ndarray, e_n: np.ndarray, field: str) -> None:
    net = BSplineNetwork(initial_weights=1.0)
    before = net.weights
    with pytest.raises(ParameterError) as info:
        net.update(x, e_n)
    assert info.value.field == field
    np.testing.assert_array_equal(net.weights, before)
    if field == "x":
        with pytest.raises(ParameterError):
            net.predict(x)


def test_huge_finite_errors_are_accepted() -> None:
    net = BSplineNetwork(initial_weights=1.0, output_bounds=BOUNDS)
    y = net.update(np.zeros((5, 2)), np.full((5, 3), 1e308))
    np.testing.assert_allclose(y, np.broadcast_to(np.array(BOUNDS)[:, 1], (5, 3)))


def test_learn_equals_predict_then_update():
    rng = np.random.default_rng(11)
    kwargs = dict(initial_weights=[20.0, 1.0, 20.0], output_bounds=[[10, 30], [0.5, 1.5], [10, 30]])
    fused, split = BSplineNetwork(**kwargs), BSplineNetwork(**kwargs)
    for _ in range(50):
        x = rng.uniform(-1.2, 1.2, size=(5, 2))
        target = rng.uniform(15, 35, size=(5, 3)) * [1, 0.05, 1]
        y_fused = fused.learn(x, target)
        y_split = split.update(x, target - split.predict(x))
        np.testing.assert_allclose(y_fused, y_split, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fused.weights, split.weights, atol=1e-12)
