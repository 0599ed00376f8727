"""The run plan: one object decides how a closed loop runs, the rest carry it out.

:func:`plan` takes what a run is made of (the simulated robot and its plant kind, the
controller, the reference, the disturbance, the options) and returns a frozen
:class:`RunPlan`: which engine runs (``"compiled"``, ``"hybrid"`` or ``"python"``, as
results record it), which loop carries it out, which side (C++ or Python) runs each piece,
and why (:attr:`RunPlan.reasons`, in metrics.json ``run_plan`` and printed by
``mobman run -v``). The options' robot-dependent checks are made here too, once: one value
per axis, ``Actuation(saturation="urdf")`` and ``motor_limits="urdf"`` resolved against the
robot, the number of ticks, the memory of a chunk's tables, a delay shorter than the run.

Engines:

- ``"compiled"``: every piece has a compiled twin; the whole tick runs in C++;
- ``"hybrid"``: the compiled plant stepped from Python around a piece of the user's (their
  controller, reference or disturbance), or a compiled controller around the MuJoCo contact
  plant stepped from Python;
- ``"python"``: the readable reference loop on the numpy plant (or the contact plant).

``engine="auto"`` takes the fastest the pieces allow, ``"compiled"`` refuses a piece without
a compiled twin naming it, ``"python"`` runs the reference.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from mobman_pin.controllers.base import Controller
from mobman_pin.errors import ParameterError
from mobman_pin.results.result import MAX_TICKS
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.disturbances import Disturbance
from mobman_pin.scenarios.references import BezierReference, SinusoidalPath
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.options import Actuation, Integration, Sensing
from mobman_pin.sim.plant import Plant
from mobman_pin.sim.tables import builtin_disturbance, check_table_memory

__all__ = ["RunPlan", "plan", "check_delay", "realism_pieces", "LOOPS", "CHUNK_TICKS",
           "MAX_PLANT_STEPS"]

#: Most plant RK4 steps (ticks x substeps) one run may take.
MAX_PLANT_STEPS = 400_000_000
#: Ticks per chunk: tables sampled ahead, metrics and record taken, Ctrl-C seen, between chunks.
CHUNK_TICKS = 2000
#: The loops that carry a plan out (:mod:`mobman_pin.sim.loop`): the C++ tick, the Python tick
#: (the reference; the hybrid engine on the compiled plant), the compiled controller around
#: the contact plant, the compiled controller with realism acting in Python, and the caller's
#: own loop (:class:`~mobman_pin.sim.simulator.Simulator`).
LOOPS = ("compiled", "python", "contact", "realism", "stepper")
CPP, PYTHON = "C++", "Python"


@dataclasses.dataclass(frozen=True, eq=False)
class RunPlan:
    """How one run goes (see the module docstring); made by :func:`plan` only.

    Attributes:
        engine: ``"compiled"``, ``"hybrid"`` or ``"python"`` (the result's ``engine``).
        loop: which loop carries the plan out, one of :data:`LOOPS`.
        sides: (piece, ``"C++"`` or ``"Python"``) for each piece present: controller,
            reference, disturbance, delay, odometry, lag, motor_limits, plant.
        reasons: why, one sentence each.
        kind: the plant kind; robot: the simulated robot.
        sensing, actuation, integration: the options, ``"urdf"`` resolved.
        n_ticks: the run's last tick (None: no end, the steppable simulator).
        stride: ticks between recorded samples.
        noise_std: the noise per axis (nv,), None when there is none.
        saturation: |tau_i| <= saturation_i (nv,), None when there is none.
        compiled_sampling: the built-ins' tables sampled by their C++ twins.
        path_ahead: the Cartesian path sampled ahead (the core's kinematic loop reads it).
    """

    engine: str
    loop: str
    sides: tuple[tuple[str, str], ...]
    reasons: tuple[str, ...]
    kind: Plant
    robot: MobileManipulator
    sensing: Sensing
    actuation: Actuation
    integration: Integration
    n_ticks: int | None
    stride: int
    noise_std: np.ndarray | None
    saturation: np.ndarray | None
    compiled_sampling: bool
    path_ahead: bool

    @property
    def dt(self) -> float:
        """The control period [s]."""
        return self.integration.dt

    @property
    def substeps(self) -> int:
        """RK4 sub-steps of the plant per control period."""
        return self.integration.substeps

    @property
    def realism(self) -> tuple[str, ...]:
        """The realism pieces that are on (delay, odometry, lag, motor_limits)."""
        return tuple(piece for piece, _ in self.sides if piece in _REALISM)

    def side(self, piece: str) -> str | None:
        """``"C++"`` or ``"Python"`` for a piece of the run, None when it is absent."""
        return dict(self.sides).get(piece)

    def likely_causes(self) -> str:
        """The realism options in force, named for a divergence's message ("" when none):
        a delay, a lag, odometry or motor limits destabilise a loop tuned without them."""
        dt = self.integration.dt
        named = {"delay": f"Sensing.delay = {self.sensing.delay} ({self.sensing.delay * dt:g} s "
                          "of measurement delay)",
                 "odometry": "Sensing.base = 'odometry' (the base pose dead-reckoned)",
                 "lag": f"Actuation.lag = {self.actuation.lag:g} s (the torque lags the command)",
                 "motor_limits": "Actuation.motor_limits (the motors' torque-speed lines clip "
                                 "the torque)"}
        return ", ".join(named[piece] for piece in self.realism)

    def settings(self) -> dict[str, Any]:
        """What a result records (metrics.json ``run_plan``)."""
        return {"engine": self.engine, "loop": self.loop, "sides": dict(self.sides),
                "reasons": list(self.reasons)}


_REALISM = ("delay", "odometry", "lag", "motor_limits")


def plan(robot: MobileManipulator, kind: Plant, *, controller: Controller | None = None,
         reference: Any = None, disturbance: Disturbance | None = None,
         sensing: Sensing | None = None, actuation: Actuation | None = None,
         integration: Integration | None = None, duration: float | None = None) -> RunPlan:
    """The plan of a run of ``controller`` on ``robot`` simulated as ``kind`` (the module
    docstring says what it decides). ``controller`` None: the caller's own loop (the steppable
    :class:`~mobman_pin.sim.simulator.Simulator`, no end: ``duration`` None).

    Raises ParameterError naming the field for an option the robot or the engine refuses.
    """
    sensing = option(sensing, Sensing, "sensing")
    actuation = resolved_actuation(option(actuation, Actuation, "actuation"), robot)
    integration = option(integration, Integration, "integration")
    dt, substeps, nv = integration.dt, integration.substeps, robot.nv
    n_ticks = None if duration is None else _ticks(duration, dt, substeps)
    check_table_memory(substeps, nv, CHUNK_TICKS if n_ticks is None
                       else min(CHUNK_TICKS, n_ticks + 1))
    check_delay(sensing, n_ticks)
    noise = vector("Sensing.noise_std", sensing.noise_std, nv)
    saturation = None if actuation.saturation is None else _saturation(actuation.saturation, nv)
    if controller is None:
        decision = _Decision.for_stepper(integration.engine, kind, robot)
        decision.realism = realism_pieces(sensing, actuation)
    else:
        decision = _Decision.for_loop(integration.engine, kind, robot, controller, reference,
                                      disturbance, sensing, actuation)
    stride = max(1, int(round(integration.record_period / dt)))
    return RunPlan(engine=decision.engine, loop=decision.loop,
                   sides=decision.sides(kind, controller, reference, disturbance),
                   reasons=tuple(decision.reasons), kind=kind, robot=robot, sensing=sensing,
                   actuation=actuation, integration=integration, n_ticks=n_ticks,
                   stride=stride, noise_std=noise if noise.any() else None,
                   saturation=saturation, compiled_sampling=decision.engine != "python",
                   path_ahead=decision.loop in ("compiled", "contact", "realism"))


def option(value: object, kind: type, field: str) -> Any:
    """An option object (``kind()`` when None), or ParameterError naming ``field``."""
    if value is None:
        return kind()
    if not isinstance(value, kind):
        raise ParameterError(field, type(value).__name__, f"a {kind.__name__}(...) or None")
    return value


def resolved_actuation(actuation: Actuation, robot: MobileManipulator) -> Actuation:
    """``Actuation(saturation="urdf")`` as numbers: each arm joint within its URDF effort
    limit, the base axes free (``motor_limits="urdf"`` is resolved by the option itself)."""
    if not isinstance(actuation.saturation, str):
        return actuation
    return dataclasses.replace(actuation, saturation=np.concatenate(
        [[np.inf, np.inf], robot.effort_limits]))


def vector(name: str, value: object, size: int) -> np.ndarray:
    """A finite number or ``size`` of them, as an array (size,)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"a finite number or {size} of them") from None
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,) or not np.isfinite(array).all():
        raise ParameterError(name, np.asarray(value).tolist(), f"a finite number or {size} of them")
    return array


def _saturation(value: float | tuple[float, ...], size: int) -> np.ndarray:
    """|tau_i| <= value_i (size,) from an :class:`Actuation`'s (checked) saturation."""
    if isinstance(value, tuple) and len(value) != size:
        raise ParameterError("Actuation.saturation", list(value), f"a number >= 0 or {size} of "
                             "them [N, N m] (inf: no limit)")
    return np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()


def _ticks(duration: float, dt: float, substeps: int) -> int:
    """The run's number of control periods, bounded (and its plant steps)."""
    from mobman_pin._values import check_positive

    duration = check_positive("duration", duration)
    if dt > duration:
        raise ParameterError("Integration.dt", dt, f"<= duration = {duration} s")
    if duration / dt > MAX_TICKS:
        raise ParameterError("duration", duration, f"<= {MAX_TICKS * dt:.6g} s at dt = {dt:g} s "
                             f"(at most {MAX_TICKS:.0e} control periods)")
    n_ticks = int(round(duration / dt))
    if n_ticks * substeps > MAX_PLANT_STEPS:
        raise ParameterError("Integration.substeps", substeps, f"<= {MAX_PLANT_STEPS // n_ticks} "
                             f"for {n_ticks} control periods (at most {MAX_PLANT_STEPS:.0e} plant "
                             "steps a run)")
    return n_ticks


def python_pieces(controller: Controller, reference: Any, disturbance: Disturbance | None
                  ) -> list[str]:
    """The pieces that have no compiled twin, named for an error message."""
    pieces = []
    if type(controller) not in _compiled.COMPILED_CONTROLLERS:
        pieces.append(f"controller {type(controller).__name__}")
    if isinstance(reference, KinematicLoop):
        if type(reference) is not KinematicLoop:
            pieces.append(f"reference {type(reference).__name__}")
        elif type(reference.path) is not SinusoidalPath:
            pieces.append(f"path {type(reference.path).__name__}")
    elif type(reference) is not BezierReference:
        pieces.append(f"reference {type(reference).__name__}")
    if disturbance is not None and not builtin_disturbance(disturbance):
        pieces.append(f"disturbance {type(disturbance).__name__}")
    return pieces


def realism_pieces(sensing: Sensing, actuation: Actuation) -> dict[str, str]:
    """The realism pieces that are on, each named as its option (``Sensing.delay = 2``)."""
    pieces = {}
    if sensing.delay:
        pieces["delay"] = f"Sensing.delay = {sensing.delay}"
    if sensing.base != "truth":
        pieces["odometry"] = f"Sensing.base = {sensing.base!r}"
    if actuation.lag:
        pieces["lag"] = f"Actuation.lag = {actuation.lag:g}"
    if actuation.motor_limits is not None:
        pieces["motor_limits"] = "Actuation.motor_limits"
    return pieces


def check_delay(sensing: Sensing, n_ticks: int | None) -> None:
    """Refuse a delay as long as the run (``n_ticks`` control periods; None: no end)."""
    if n_ticks is not None and sensing.delay >= n_ticks:
        raise ParameterError("Sensing.delay", sensing.delay, f"< {n_ticks} control periods "
                             f"(the run's duration / dt = {n_ticks})")


class _Decision:
    """The engine and the loop, with the reasons, as :func:`plan` decides them."""

    def __init__(self, engine: str, loop: str, reasons: list[str],
                 realism: dict[str, str] | None = None) -> None:
        self.engine, self.loop, self.reasons = engine, loop, reasons
        self.realism = realism or {}

    @classmethod
    def for_stepper(cls, engine: str, kind: Plant, robot: MobileManipulator) -> _Decision:
        """The steppable simulator's: the caller's loop around the compiled or numpy plant."""
        if engine == "python" or (engine == "auto" and not _compiled.available()):
            return cls("python", "stepper", [_asked(engine) + ": the numpy plant"])
        why = (f"the {kind.kind} plant is stepped from Python" if not kind.compiled
               else _compiled.unsupported(robot) if _compiled.available() else "")
        if engine == "compiled":
            _compiled.require()
            if why:
                raise ParameterError("Integration.engine", "compiled", "a plant the compiled "
                                     "core can run", hint=f"{why}: use engine='auto' or 'python'")
        if why:
            return cls("python", "stepper", [why])
        return cls("hybrid", "stepper", ["the compiled plant, stepped by the caller's loop "
                                         "in Python"])

    @classmethod
    def for_loop(cls, engine: str, kind: Plant, robot: MobileManipulator,
                 controller: Controller, reference: Any, disturbance: Disturbance | None,
                 sensing: Sensing, actuation: Actuation) -> _Decision:
        """A closed loop's: the engine the pieces allow (module docstring), then the realism
        pieces: inside the compiled tick (``cpp/realism.hpp``) when the whole tick is compiled,
        else in Python between the controller and the plant."""
        decision = cls._pieces(engine, kind, robot, controller, reference, disturbance)
        realism = realism_pieces(sensing, actuation)
        decision.realism = realism
        names = ", ".join(realism.values())
        if not realism:
            return decision
        if decision.loop == "compiled":
            decision.reasons.append(f"{names}: inside the compiled tick (their C++ twins)")
            return decision
        why = f"{names} acts in Python between the controller and the plant"
        if decision.loop in ("compiled", "contact"):  # the compiled controller stays
            return cls("hybrid", "realism", ["the controller and the reference have compiled "
                                             "twins (the core computes tau)", why], realism)
        return cls(decision.engine, "python", [*decision.reasons, why], realism)

    @classmethod
    def _pieces(cls, engine: str, kind: Plant, robot: MobileManipulator,
                controller: Controller, reference: Any, disturbance: Disturbance | None
                ) -> _Decision:
        if engine == "python" or (engine == "auto" and not _compiled.available()):
            return cls("python", "python", [_asked(engine) + ": the Python reference loop"])
        model = getattr(controller, "model", None)
        pieces = python_pieces(controller, reference, disturbance)
        if not kind.compiled:
            if engine == "compiled":
                raise ParameterError("Integration.engine", "compiled", "a plant the compiled "
                                     "core can run", hint=f"the {kind.kind} plant runs in the "
                                     "Python loop: use engine='auto' or 'python'")
            unsupported = _compiled.unsupported(robot) or (
                _compiled.unsupported(model) if isinstance(model, MobileManipulator) else "")
            if getattr(kind, "compiled_controller", False) \
                    and isinstance(model, MobileManipulator) and not (pieces or unsupported):
                return cls("hybrid", "contact", [f"the {kind.kind} plant (MuJoCo) is stepped "
                                                 "from Python around the compiled controller"])
            return cls("python", "python", [f"the {kind.kind} plant runs in the Python loop",
                                            *(f"{piece} runs in Python" for piece in pieces),
                                            *([unsupported] if unsupported else [])])
        _compiled.require()
        why = _compiled.unsupported(robot)
        if why:
            if engine == "compiled":
                raise ParameterError("Integration.engine", "compiled", "a plant the compiled "
                                     "core can run", hint=why)
            return cls("python", "python", [why])
        if isinstance(model, MobileManipulator) and model is not robot \
                and _compiled.unsupported(model):
            pieces.append(f"the controller's model {_label(controller)}")
        if engine == "compiled" and pieces:
            raise ParameterError("Integration.engine", "compiled", "pieces that all have a "
                                 "compiled twin", hint=f"{', '.join(pieces)} runs in Python "
                                 "only: use engine='auto' (hybrid: compiled plant, your piece "
                                 "in Python) or 'python'")
        if pieces:
            return cls("hybrid", "python", [f"{piece} runs in Python only: the Python loop "
                                            "on the compiled plant" for piece in pieces])
        return cls("compiled", "compiled", ["every piece has a compiled twin: the whole tick "
                                            "runs in C++"])

    def sides(self, kind: Plant, controller: Controller | None, reference: Any,
              disturbance: Disturbance | None) -> tuple[tuple[str, str], ...]:
        """(piece, side) of each piece present."""
        compiled_controller = self.loop in ("compiled", "contact", "realism")
        sampled = self.engine != "python"
        out = []
        if controller is not None:
            out.append(("controller", CPP if compiled_controller else PYTHON))
            cartesian = isinstance(reference, KinematicLoop)
            out.append(("reference", CPP if (compiled_controller if cartesian else sampled
                                             and type(reference) is BezierReference)
                        else PYTHON))
        if disturbance is not None:
            out.append(("disturbance", CPP if sampled and builtin_disturbance(disturbance)
                        else PYTHON))
        for piece in self.realism:
            out.append((piece, CPP if self.loop == "compiled" else PYTHON))
        out.append(("plant", CPP if kind.compiled and self.engine != "python" else PYTHON))
        return tuple(out)


def _asked(engine: str) -> str:
    return ("engine='python'" if engine == "python"
            else "engine='auto' without a compiled core")


def _label(obj: object) -> str:
    """The parameter-set name of a robot or of a controller's nominal model."""
    robot = obj if isinstance(obj, MobileManipulator) else getattr(obj, "model", None)
    if not isinstance(robot, MobileManipulator):
        return "custom"
    return robot.params.name if robot.params is not None else robot.model.name
