"""Offline training for any robot of the registry: episodes inside the robot's limits, weights
with one channel per axis, refused by a robot with another number of axes."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import cli
from mobman_pin.controllers import AdaptiveGPI, BSplineNetwork
from mobman_pin.scenarios import carry_over as robot_scenarios
from mobman_pin.sim.training import ARM_MOVE, random_episode, train_offline


@pytest.fixture(scope="module")
def tiago_weights(tmp_path_factory):
    """``mobman train --robot tiago`` (one short episode): the file it wrote."""
    out = tmp_path_factory.mktemp("train") / "tiago.npz"
    assert cli.main(["train", "--robot", "tiago", "--episodes", "1", "--duration", "2.5",
                     "--seed", "4", "--out", str(out)]) == 0
    return out


def test_weights_have_a_channel_per_axis_and_learned(tiago_weights):
    tiago = mm.load_robot("tiago")
    network = BSplineNetwork.load(tiago_weights)
    assert network.n_channels == tiago.nv == 10
    nominal = AdaptiveGPI(tiago).network.weights
    moved = np.abs(network.weights - nominal).max(axis=(1, 2))
    assert (moved > 1e-3).all()  # every axis' network learned, the arm's too
    assert AdaptiveGPI(tiago, weights=tiago_weights).network.n_channels == 10


def test_training_a_robot_is_deterministic(tmp_path):
    a, b = (train_offline(tmp_path / f"{k}.npz", robot="table2+ur5", episodes=1, duration=2.5,
                          seed=2) for k in "ab")
    np.testing.assert_array_equal(BSplineNetwork.load(a).weights, BSplineNetwork.load(b).weights)


def test_weights_are_refused_by_a_robot_with_other_axes(tiago_weights, tmp_path, capsys):
    with pytest.raises(mm.ParameterError, match="8 channels"):
        AdaptiveGPI(mm.load_robot("table2+ur5"), weights=tiago_weights)
    out = tmp_path / "run"
    status = cli.main(["run", "scenario1", "--robot", "table2+ur5", "--weights",
                       str(tiago_weights), "--duration", "0.1", "--no-plot", "--out", str(out)])
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "weights" in err and "8 channels" in err
    assert not out.exists()


@pytest.mark.parametrize("name", ["table2+panda", "tiago"])
def test_episodes_stay_inside_the_limits_with_scaled_disturbances(name):
    robot = mm.load_robot(name)
    q0 = robot.home()
    lower, upper = robot.position_limits.T
    span = np.minimum(upper - lower, 2 * np.pi)
    rng = np.random.default_rng(0)
    sources, ratios = robot_scenarios.disturbance_scales(robot, q0)
    for _ in range(20):
        reference, disturbance = random_episode(rng, 20.0, robot)
        p = reference.sample(np.linspace(0.0, 20.0, 401))[0]
        arm = p[:, 2:]
        assert (arm >= lower - 1e-12).all() and (arm <= upper + 1e-12).all()
        assert (np.abs(arm - q0[3:]) <= ARM_MOVE * span + 1e-12).all()
        np.testing.assert_array_equal(p[0], np.concatenate([[0.0, q0[2]], q0[3:]]))
        assert disturbance(1.0).shape == (robot.nv,)
        for axis, term in enumerate(disturbance.terms):
            size = [2.0, 2.5, 0.8, 0.6, 0.4][sources[axis]] * ratios[axis]
            assert abs(term.bias) <= size and abs(term.amplitude) <= size


def test_the_paper_robot_trains_on_the_paper_episodes(robots):
    draw = [random_episode(np.random.default_rng(3), 20.0, robot)
            for robot in (None, robots["table2"])]
    ts = np.linspace(0.0, 20.0, 101)
    np.testing.assert_array_equal(draw[0][0].sample(ts)[0], draw[1][0].sample(ts)[0])
    np.testing.assert_array_equal(draw[0][1].sample(ts), draw[1][1].sample(ts))


def test_params_is_a_spelling_of_robot(tmp_path, capsys):
    """--params and --robot are one option (the paper's sets are robots of the registry): a
    bad name through either is one line naming the robot."""
    for flag in ("--robot", "--params"):
        assert cli.main(["train", flag, "nope", "--out", str(tmp_path / "w.npz")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "robot = 'nope'" in err
    assert not list(tmp_path.iterdir())
