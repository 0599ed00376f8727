"""A run in a meshcat viewer: :func:`animate` sends a :class:`~mobman_pin.results.result.Result`
to a server as an animation that the browser plays (real time at ``speed=1``, faster above),
wheels turning, with the end effector's reference path h* and actual path h drawn as lines for
Cartesian runs; :func:`live` shows a scenario while it is being simulated."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mobman_pin.viz._checks import _check_fps, _check_frames, _check_positive
from mobman_pin.viz.scene import (
    _ACTUAL_COLOR,
    _REFERENCE_COLOR,
    DEFAULT_FPS,
    RobotScene,
    robot_for,
    wheel_angles,
)
from mobman_pin.viz.server_process import DEFAULT_PORT
from mobman_pin.viz.window import open_viewer

if TYPE_CHECKING:
    from mobman_pin.controllers.base import Controller
    from mobman_pin.results.result import Result
    from mobman_pin.robot.model import MobileManipulator

__all__ = ["animate", "live"]


def animate(result: Result, *, robot: MobileManipulator | None = None, speed: float = 1.0,
            viewer: Any = None, fps: int = DEFAULT_FPS, play: bool = True,
            host: str | None = None, port: int = DEFAULT_PORT,
            zmq_url: str | None = None) -> RobotScene:
    """Replay a run in meshcat, as an animation that the browser plays.

    Args:
        result: the run (from :func:`~mobman_pin.sim.run.run_scenario`, or
            :meth:`Result.load`).
        robot: the robot to draw (default: :func:`robot_for` (result)).
        speed: playback speed [x real time] (2: twice as fast).
        viewer: a ``meshcat.Visualizer``; default :func:`open_viewer` (``host``, ``port``,
            ``zmq_url``): this process's own server, started on first use.
        fps: animation frames per second of playback.
        play: start playing at once (else press "play" in the viewer's Animations panel).

    Returns the :class:`RobotScene` (``.viewer`` is the visualizer, ``.viewer.url()`` its page).
    """
    robot = robot_for(result) if robot is None else robot
    if viewer is None:
        viewer = open_viewer(zmq_url=zmq_url, host=host, port=port)
    scene = RobotScene(robot, viewer)
    scene.show(result, speed=speed, fps=fps, play=play)
    return scene


def live(scenario: str, *, controller: str | Controller = "bspline",
         duration: float | None = None,
         speed: float = 1.0, fps: int = DEFAULT_FPS, viewer: Any = None,
         host: str | None = None, port: int = DEFAULT_PORT,
         zmq_url: str | None = None,
         robot: str | Path | MobileManipulator | None = None) -> Result:
    """Simulate one of the paper's scenarios and show it while it runs; returns the Result.

    ``controller``: a built-in's name or a Controller instance (its model: ``robot``).
    ``robot``: a robot of the registry (a name or a .toml/.urdf file) or a MobileManipulator,
    which runs the scenario carried over to it (:mod:`mobman_pin.scenarios.carry_over`); None: the
    scenario's own robot (the paper's).

    The simulator is :func:`~mobman_pin.sim.run.run_scenario`, unchanged: the controller is
    wrapped in an observer (a :class:`~mobman_pin.controllers.base.Controller` that calls the
    real one), which sees every tick's measured q and p and, every ``speed / fps`` simulated
    seconds, places the robot in the viewer, sleeping when the simulation runs ahead of
    ``speed`` x real time (a slower simulation is shown as fast as it runs). Cartesian runs draw
    h* at once and h as it grows. At the end the whole run is loaded as an animation (press
    "play" in the viewer to see it again).
    """
    from mobman_pin.controllers.base import Controller
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.scenarios import carry_over as robot_scenarios
    from mobman_pin.scenarios.paper import get_scenario
    from mobman_pin.sim.run import make_controller, run_scenario

    spec = get_scenario(scenario)
    speed = _check_positive("speed", speed, "(x real time)")
    fps = _check_fps(fps)
    total = spec.duration if duration is None else _check_positive("duration", duration, "[s]")
    _check_frames(total, speed, fps)
    if robot is None:
        robot = MobileManipulator.from_params(spec.params)
    elif not isinstance(robot, MobileManipulator):
        robot = load_robot(robot)
    paper = robot_scenarios.is_paper_robot(robot)
    inner = controller if isinstance(controller, Controller) else make_controller(controller,
                                                                                  robot)
    if viewer is None:
        viewer = open_viewer(zmq_url=zmq_url, host=host, port=port)
    scene = RobotScene(robot, viewer)
    times = np.linspace(0.0, total, max(2, int(total * 4) + 1))
    q0 = np.asarray(spec.q0, dtype=float) if paper else robot.home()
    if spec.kind == "cartesian":
        path = spec.path() if paper else robot_scenarios.cartesian_path(scenario, robot, q0)
        h_ref = path.sample(times)[0]
        scene.draw_path("reference", h_ref, _REFERENCE_COLOR)
        scene.frame(scene._points_of(q0[None, :], h_ref))
    else:
        reference = (spec.joint_reference() if paper
                     else robot_scenarios.joint_reference(scenario, robot, q0))
        scene.frame(scene._points_of(_dead_reckoning(reference, times, q0)))
    scene.display(q0, np.zeros(len(robot.description.wheels)))

    state: dict[str, Any] = {"next": 0.0, "start": None, "p0": None, "h": [], "drawn": 0.0}
    step = speed / fps

    def on_tick(t: float, p: np.ndarray, q: np.ndarray) -> None:
        if t + 1e-9 < state["next"]:
            return
        state["next"] = t + step
        now = time.perf_counter()
        if state["start"] is None:
            state["start"], state["p0"] = now - t / speed, p.copy()
        ahead = state["start"] + t / speed - now
        if ahead > 0:
            time.sleep(ahead)
        scene.display(q, wheel_angles(robot, np.vstack([state["p0"], p]))[1])
        scene.set_clock(t)
        if spec.kind == "cartesian":
            state["h"].append(robot.ee_position(q))
            if time.perf_counter() - state["drawn"] > 0.5:
                scene.draw_path("actual", np.array(state["h"]), _ACTUAL_COLOR)
                state["drawn"] = time.perf_counter()

    class Observed(Controller):
        name = inner.name
        measures_velocity = inner.measures_velocity
        diagnostics = inner.diagnostics

        def __init__(self) -> None:
            self.model = getattr(inner, "model", None)  # the result's "params" label

        def reset(self, dt: float) -> None:
            super().reset(dt)
            inner.reset(dt)

        def compute(self, t, measurement, reference):
            out = inner.compute(t, measurement, reference)
            on_tick(t, measurement.p, measurement.q)
            return out

    result = run_scenario(scenario, controller=Observed(), duration=total, progress=False,
                          robot=robot)
    scene.show(result, speed=speed, fps=fps, play=False, frame=False)
    return result


def _dead_reckoning(reference: Any, times: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Approximate q (N, 3 + n) along a joint reference (for framing the view before a run)."""
    p = reference.sample(times)[0]
    phi = p[:, 1]
    step = np.diff(p[:, 0], prepend=p[0, 0])
    q = np.zeros((len(times), 1 + p.shape[1]))
    q[:, 0] = q0[0] + np.cumsum(step * np.cos(phi))
    q[:, 1] = q0[1] + np.cumsum(step * np.sin(phi))
    q[:, 2:] = p[:, 1:]
    return q
