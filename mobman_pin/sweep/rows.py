"""One row of a sweep: :func:`run_one` simulates a (run, controller) pair with the run's draws
and returns its row (what the settings and seeds determine, the divergence, the metrics, the
draws: always these keys in this order) and its timing (wall time, worker, code)."""

from __future__ import annotations

import functools
import os
import socket
import threading
import time
from typing import Any

import numpy as np

from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.sweep.draws import RunDraw, axes, draw_run, sweep_robot
from mobman_pin.sweep.fingerprint import code_fingerprint, file_sha256
from mobman_pin.sweep.settings import SweepSettings

__all__ = ["run_one"]

# Plant fields drawn by perturb_params, in its order (lengths, masses, inertias).
_DRAWN_FIELDS = ("c", "r", "l", "l_p", "l1", "l2", "l3", "a", "b", "m_p", "m_w", "m1", "m2",
                 "m3", "I_zp", "I_yw", "I_zw", "I_z1", "I_y2", "I_z2", "I_y3", "I_z3")
_DIVERGENCE_KEYS = ("diverged", "divergence_time_s", "divergence_axis", "message")
_TIMING_KEYS = ("run", "controller", "wall_time_s", "worker", "code")


def _gains(settings: SweepSettings, controller: str, weights_file: str | None
           ) -> dict[str, Any]:
    """run_scenario's ``gains`` for ``controller``: the sweep's initial weights for bspline,
    checked against the digest in the settings (a worker may see another file there)."""
    if controller not in ("bspline", "slip-bspline") or settings.weights is None:
        return {}
    if weights_file is None:
        raise ParameterError("weights", None, f"the weights file of this sweep (SHA-256 "
                             f"{settings.weights[:12]}...)")
    if file_sha256(weights_file) != settings.weights:
        raise ParameterError("weights", weights_file, f"the file of SHA-256 "
                             f"{settings.weights[:12]}... this sweep was started with",
                             hint="the file has changed since")
    return {"weights": weights_file}


def run_friction(settings: SweepSettings, run: int) -> float:
    """Run ``run``'s wheel-ground friction: the nominal times U(1 - u, 1 + u), u the
    uncertainty, from a stream of its own (the sweep's seed and 15, spawn key (run,)), so the
    other draws are those of the same sweep on the reduced plant."""
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, 15], spawn_key=(run,)))
    u = settings.uncertainty
    return float(settings.friction * rng.uniform(1.0 - u, 1.0 + u))


def _nominal(params: str):
    from mobman_pin.robot.registry import load_robot

    return load_robot(params)


def _drawn(settings: SweepSettings, run: int, plant: Any):
    """The simulated robot of run ``run`` whose drawn plant is ``plant`` (RunDraw.plant)."""
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.scenarios.carry_over import scale_masses

    if settings.robot is None:
        return load_robot(plant)
    return scale_masses(sweep_robot(settings), np.array(plant),
                        f"{settings.uncertainty:g}@run{run}")


class _Models(threading.local):
    """The robots a worker thread has built (each thread its own: a MobileManipulator's
    scratch data is never shared): the paper's nominal model by parameter-set name, built once
    (another robot's is :func:`~mobman_pin.sweep.draws.sweep_robot`'s, by model digest); and
    the last run's drawn plant, which every controller of the run shares (a task's pairs are
    consecutive, run by run)."""

    def __init__(self) -> None:
        self.nominal = functools.lru_cache(maxsize=2)(_nominal)
        self.drawn = functools.lru_cache(maxsize=1)(_drawn)


_MODELS = _Models()


def _simulate(settings: SweepSettings, draw: RunDraw, controller: str,
              weights_file: str | None, user: Any = None):
    """The run's Result (or raises DivergenceError): run_scenario with the drawn plant,
    disturbance and noise seed, on the settings' engine; ``user`` (a
    :class:`~mobman_pin.sim.user_controllers.UserController`) builds a fresh instance on the
    nominal model."""
    from mobman_pin.scenarios.disturbances import NoDisturbance
    from mobman_pin.sim.run import run_scenario

    models: dict[str, Any] = {
        "robot": (_MODELS.nominal(settings.params) if settings.robot is None
                  else sweep_robot(settings)),
        "plant": _MODELS.drawn(settings, draw.run, draw.plant)}
    if settings.friction is not None:  # the drawn robot on the MuJoCo contact plant
        from mobman_pin.sim.contact import ContactPlant

        models["plant"] = ContactPlant(robot=models["plant"],
                                       friction=run_friction(settings, draw.run),
                                       wheel_top_speed=settings.wheel_top_speed)
    options = {"sensing": settings.sensing, "actuation": settings.actuation,
               "integration": settings.integration, "seed": draw.noise_seed,
               "duration": settings.duration, "progress": False,
               "disturbance": draw.disturbance or NoDisturbance(len(axes(settings)))}
    if user is None:
        return run_scenario(settings.scenario, controller=controller, **models, **options,
                            gains=_gains(settings, controller, weights_file) or None)
    from mobman_pin.sim.user_controllers import guarded

    with guarded(user):
        return run_scenario(settings.scenario, controller=user.build(models["robot"]),
                            **models, **options)


def _row_head(settings: SweepSettings, run: int, controller: str, draw: RunDraw,
              user: Any = None) -> dict[str, Any]:
    """The first columns of a row: what the settings and the run id determine (with the
    robot's name after the scenario's on a robot other than the paper's, and a user
    controller's source, file digest and arguments after its name)."""
    robot = {} if settings.robot is None else {"robot": settings.robot}
    code = {} if user is None else {"controller_spec": user.spec,
                                    "controller_digest": user.digest,
                                    "controller_args": user.args}
    return {"run": run, "seed": settings.seed, "controller": controller, **code,
            "scenario": settings.scenario, **robot, "uncertainty": settings.uncertainty,
            "noise_std": settings.sensing.noise_std, "duration_s": settings.duration,
            "dt_s": settings.integration.dt, "plant_seed": draw.seeds[0],
            "disturbance_seed": draw.seeds[1], "noise_seed": draw.seeds[2]}


def _row_tail(settings: SweepSettings, draw: RunDraw) -> dict[str, Any]:
    """The last columns of a row: the plant's draws (``plant_FIELD`` on the paper's robot,
    ``plant_factor_JOINT`` per body of another) and the disturbance's."""
    if settings.robot is None:
        tail: dict[str, Any] = {f"plant_{name}": getattr(draw.plant, name)
                                for name in _DRAWN_FIELDS}
    else:
        names = sweep_robot(settings).model.names
        tail = {f"plant_factor_{name}": factor for name, factor in zip(names, draw.plant)}
    if draw.disturbance is not None:
        for k, term in enumerate(draw.disturbance.terms):
            tail[f"dist{k}_bias"] = term.bias
            tail[f"dist{k}_amplitude"] = term.amplitude
            tail[f"dist{k}_phase"] = term.phase
    return tail


#: The URDF limits whose violations a row counts (``Result.metrics()['limits']``).
LIMIT_KINDS = ("position", "velocity", "effort")


def _metric_keys(settings: SweepSettings) -> tuple[str, ...]:
    """The metric columns of a row (floats, or None when the run diverged)."""
    from mobman_pin.scenarios.paper import get_scenario

    keys = [f"{kind}_{axis}" for kind in ("rms", "max", "effort") for axis in axes(settings)]
    if get_scenario(settings.scenario).kind == "cartesian":
        keys += ["ee_rms", "ee_max"]
    keys += [f"limit_{kind}_{what}" for kind in LIMIT_KINDS for what in ("fraction", "excess")]
    return tuple(keys)


def _limit_columns(result: Any, limits: dict[str, Any]) -> dict[str, float]:
    """Per limit kind over the arm's joints: ``fraction``, the largest fraction of the run's
    control ticks that one joint spent beyond its URDF limit [-], and ``excess``, the largest
    amount by which one went beyond it [rad or m; rad/s or m/s; N m or N]."""
    ticks = int(round(result.duration / result.dt)) + 1  # the loop's ticks, t = 0 included
    out = {}
    for kind in LIMIT_KINDS:
        joints = [joint[kind] for joint in limits.values()]
        out[f"limit_{kind}_fraction"] = max((j["ticks"] / ticks for j in joints), default=0.0)
        out[f"limit_{kind}_excess"] = float(max((j["worst"] for j in joints), default=0.0))
    return out


def _metrics_row(settings: SweepSettings, result: Any) -> dict[str, Any]:
    """The metric columns of a run's Result (None: the run diverged)."""
    metrics = result.metrics() if result is not None else None
    ee = {} if metrics is None else metrics.get("ee", {})
    limits = {} if metrics is None else _limit_columns(result, metrics["limits"])
    row: dict[str, Any] = {}
    for key in _metric_keys(settings):
        kind, axis = key.split("_", 1)
        if metrics is None:
            row[key] = None
        elif kind == "ee":
            row[key] = ee.get(axis)
        elif kind == "limit":
            row[key] = limits[key]
        else:
            row[key] = metrics["axes"][axis]["effort_rms" if kind == "effort" else kind]
    return row


def run_one(settings: SweepSettings, run: int, controller: str, *,
            weights_file: str | None = None, keep_result: bool = False, user: Any = None
            ) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """Simulate one (run, controller) pair: (row, timing, Result or None).

    The row holds only deterministic values (seeds, draws, metrics, divergence); the timing
    holds the wall time [s] and where it ran. The Result is returned with ``keep_result``
    (None when the run diverged). ``weights_file``: the file whose SHA-256 is
    ``settings.weights`` (needed by bspline when it is set). ``user``: the
    :class:`~mobman_pin.sim.user_controllers.UserController` named ``controller`` (None: a
    built-in).
    """
    code_fingerprint()  # of the code this process has just imported
    started = time.perf_counter()
    draw = draw_run(settings, run)
    row = _row_head(settings, run, controller, draw, user)
    result = None
    try:
        result = _simulate(settings, draw, controller, weights_file, user)
    except DivergenceError as exc:
        row.update(diverged=1, divergence_time_s=float(exc.time), divergence_axis=exc.axis,
                   message=str(exc))
    else:
        row.update(diverged=0, divergence_time_s=None, divergence_axis="", message="")
    row.update(_metrics_row(settings, result))
    row.update(_row_tail(settings, draw))
    timing = {"run": run, "controller": controller,
              "wall_time_s": time.perf_counter() - started,
              "worker": f"{socket.gethostname()}:{os.getpid()}", "code": code_fingerprint()}
    return row, timing, (result if keep_result else None)
