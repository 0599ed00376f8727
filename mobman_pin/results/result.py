"""A simulation's result: time series, metrics, and atomic saving.

``Result.save(dir)`` writes ``timeseries.csv``, ``metrics.json`` and (optionally) the figures,
each through a temporary file renamed into place, so an interrupted run never leaves a
half-written file.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin._io import atomic_folder, atomic_open, atomic_write_text
from mobman_pin._reading import is_regular_file, load_json
from mobman_pin.controllers.base import AXES
from mobman_pin.errors import ParameterError
from mobman_pin.results.plant_series import FILE_NAME as _SERIES_FILE
from mobman_pin.results.plant_series import PlantSeries
from mobman_pin.robot.description import axis_names

__all__ = ["Result", "RunningMetrics", "JointLimits", "summary_table", "check_writable"]

_Q_NAMES = ("x", "y", "phi", "q1", "q2", "q3")
#: v's columns: the base's heading rate is ``dphi`` (omega = dphi/dt, eq 16), so that it is
#: never confused with the adaptive GPI's bandwidth omega (``omega_q2``: that of axis q2).
_V_NAMES = ("u", "dphi", "dq1", "dq2", "dq3")
#: The heading rate's column in runs saved before it was renamed.
_OLD_HEADING_RATE = "omega"


def _state_names(axes: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Column names of q (nq,) and v (nv,) for a run with these axes (``_Q_NAMES``,
    ``_V_NAMES`` for the paper's robot)."""
    joints = axes[2:]
    return ("x", "y", "phi", *joints), ("u", "dphi", *(f"d{j}" for j in joints))
#: Labels of the modelled and the simulated robot that runs saved by earlier versions have
#: (``robot`` and ``plant`` say it now).
_OLD_LABELS = ("params", "plant_params")
#: The labels of metrics.json (the rest are the running metrics).
_META_KEYS = ("scenario", "controller", "duration_s", "dt_s", "wall_time_s", "engine",
              "real_time_factor", "units", "robot", "robot_digest", "plant", "sensing",
              "actuation", "run_plan", *_OLD_LABELS)
# Labels that runs saved by earlier versions may lack (and the old labels, no longer written).
_OPTIONAL_META_KEYS = ("engine", "real_time_factor", "units", "robot", "robot_digest", "plant",
                       "sensing", "actuation", "run_plan", *_OLD_LABELS)
#: Most control periods one run may take (~28 h of simulated time at 1 ms): the simulator's
#: bound, and what a loaded run may claim.
MAX_TICKS = 100_000_000


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """The arm's limits from its URDF (n joints), for the violation metrics.

    Attributes: names (n,); position (n, 2) [lower, upper] [rad or m]; velocity (n,)
    [rad/s or m/s]; effort (n,) [N m or N]; ±inf where there is none.
    """

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class RunningMetrics:
    """Exact per-tick accumulators of |e_p|, tau, the end-effector error (nv axes) and, given
    the arm's limits, how often and how far each joint went beyond them."""

    def __init__(self, *, cartesian: bool, size: int = len(AXES),
                 limits: JointLimits | None = None, axes: tuple[str, ...] | None = None
                 ) -> None:
        self.n = 0
        #: the axes' names (size,): the robot's ``axes``; None: linear, angular, q1..qn
        self.axes = axis_names(size) if axes is None else tuple(axes)
        self.sum_e2 = np.zeros(size)
        self.max_e = np.zeros(size)
        self.last_e = np.zeros(size)
        self.sum_tau2 = np.zeros(size)
        self.cartesian = cartesian
        self.sum_ee2 = 0.0
        self.max_ee = 0.0
        self.last_ee = 0.0
        self.limits = limits
        n_arm = size - 2
        #: per kind (position, velocity, effort): ticks beyond the limit, worst excess
        self.violations = {kind: (np.zeros(n_arm, dtype=np.int64), np.zeros(n_arm))
                           for kind in ("position", "velocity", "effort")}

    def add_batch(self, e: np.ndarray, tau: np.ndarray, ee: np.ndarray | None,
                  q: np.ndarray | None = None, v: np.ndarray | None = None) -> None:
        """Add consecutive ticks: e, tau, v (m, nv); q (m, nq); ee (m, 3) the end-effector
        error or None (q and v are needed only with limits)."""
        self.n += len(e)
        # one contiguous row per axis: numpy reduces (m, nv) along axis 0 ~3x slower than
        # (nv, m) along axis 1 (a chunk of 1 905 ticks: 873 -> 307 µs with the limits)
        abs_e = np.abs(np.ascontiguousarray(e.T))
        tau_t = np.ascontiguousarray(tau.T)
        with np.errstate(over="ignore"):  # a diverging run's last tau may square to inf
            self.sum_tau2 += np.einsum("ij,ij->i", tau_t, tau_t)
        self.sum_e2 += np.einsum("ij,ij->i", abs_e, abs_e)
        np.maximum(self.max_e, abs_e.max(axis=1), out=self.max_e)
        self.last_e = abs_e[:, -1].copy()
        if ee is not None:
            norm2 = (ee * ee).sum(axis=1)
            self.sum_ee2 += float(norm2.sum())
            self.max_ee = max(self.max_ee, math.sqrt(float(norm2.max())))
            self.last_ee = math.sqrt(float(norm2[-1]))
        if self.limits is not None and q is not None and v is not None:
            lim = self.limits
            arm = np.ascontiguousarray(q[:, 3:].T)  # (arm joints, m): one row each, as above
            excess = {"position": np.maximum(lim.position[:, :1] - arm, arm - lim.position[:, 1:]),
                      "velocity": np.abs(np.ascontiguousarray(v[:, 2:].T)) - lim.velocity[:, None],
                      "effort": np.abs(tau_t[2:]) - lim.effort[:, None]}
            for kind, beyond in excess.items():
                count, worst = self.violations[kind]
                count += np.count_nonzero(beyond > 0, axis=1)
                np.maximum(worst, beyond.max(axis=1), out=worst)

    def as_dict(self) -> dict[str, Any]:
        n = max(self.n, 1)
        axes = {
            axis: {"rms": float(np.sqrt(self.sum_e2[i] / n)), "max": float(self.max_e[i]),
                   "final": float(self.last_e[i]),
                   "effort_rms": float(np.sqrt(self.sum_tau2[i] / n))}
            for i, axis in enumerate(self.axes)
        }
        out: dict[str, Any] = {"axes": axes}
        if self.cartesian:
            out["ee"] = {"rms": math.sqrt(self.sum_ee2 / n), "max": self.max_ee,
                         "final": self.last_ee}
        if self.limits is not None:
            out["limits"] = {
                joint: {kind: {"ticks": int(count[j]), "worst": float(worst[j])}
                        for kind, (count, worst) in self.violations.items()}
                for j, joint in enumerate(self.limits.names)}
        return out


@dataclasses.dataclass
class Result:
    """A run's time series (recorded every ``record_period``) and exact metrics.

    Attributes (N samples):
        t (N,) [s]; q (N, 6); v (N, 5); p, p_ref, e (N, 5) positions, reference and error
        e = p - p*; tau, tau_d (N, 5) [N, N m]; diagnostics: name -> (N, 5) (e.g. the
        adaptive "omega", "zeta", "P"); h, h_ref (N, 3) [m] for Cartesian runs, else None.
        scenario, controller; params, plant_params: labels of the controllers' and the simulated
        robot (a parameter set's or model's name; not saved: on loading, those of files that
        have them, else made from ``robot`` and ``plant``); dt, duration, wall_time_s [s];
        since: start [s] of the second RMS window that :meth:`metrics` reports (scenario 2:
        10 s, when the disturbances start), or None; engine: which
        engine ran; units: of each axis' position (nv,), "m" or "rad" (the plant's
        ``axis_units``; None: m for linear, rad for the others, see :attr:`axis_units`);
        robot: what the controllers modelled, as the run was asked for it (a registered name
        or a file path, see :func:`~mobman_pin.robot.registry.load_robot`), robot_digest: its
        model's digest (``MobileManipulator.digest``); plant: what was simulated (``kind``
        and its settings, e.g. ``{"kind": "reduced", "mismatch": {"fraction": 0.2,
        "seed": 3}}``). None where a run did not say (:func:`simulate` of a robot object).
        sensing, actuation: the run's options (:mod:`mobman_pin.sim.options`: noise, delay,
        base pose source; saturation, lag, motor lines as resolved), None in runs saved
        before they were recorded. run_plan: how the run went (:class:`~mobman_pin.sim.plan.
        RunPlan`'s settings: engine, loop, the side of each piece, the reasons), None in runs
        saved before it was recorded. arm_axes: the arm's axis names (n,), the robot's
        ``axes[2:]`` (the CSV's and metrics' names); None: q1..qn.
        base_pose (N, 7), wheel_angles: wheel joint -> (N,): the contact plant's base where
        MuJoCo put it (its free joint, the yaw joint's frame in the world: x, y, z [m],
        quaternion w, x, y, z) and its wheels' hinge angles [rad] at each sample (the CSV's
        ``base_x`` .. ``base_qz``, ``angle_<wheel>``); None for the reduced plant.
        plant_series: what the contact plant measured every ``plant.record_period``, at its
        own samples (:class:`~mobman_pin.results.plant_series.PlantSeries`: slip, normal
        force, spin per wheel, e.g. ``plant_series["slip_lateral_O"]``; saved as
        ``contact.csv``); None for the reduced plant.
    """

    scenario: str
    controller: str
    params: str
    plant_params: str
    dt: float
    duration: float
    wall_time_s: float
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    e: np.ndarray
    tau: np.ndarray
    tau_d: np.ndarray
    diagnostics: dict[str, np.ndarray]
    h: np.ndarray | None
    h_ref: np.ndarray | None
    running: dict[str, Any]
    since: float | None = None
    engine: str = "python"
    units: tuple[str, ...] | None = None
    robot: str | None = None
    robot_digest: str | None = None
    plant: dict[str, Any] | None = None
    sensing: dict[str, Any] | None = None
    actuation: dict[str, Any] | None = None
    run_plan: dict[str, Any] | None = None
    arm_axes: tuple[str, ...] | None = None
    base_pose: np.ndarray | None = None
    wheel_angles: dict[str, np.ndarray] | None = None
    plant_series: PlantSeries | None = None

    @staticmethod
    def recorder(capacity: int, *, cartesian: bool, diagnostics: tuple[str, ...],
                 nq: int = len(_Q_NAMES), nv: int = len(AXES)) -> _Recorder:
        """A recorder of at most ``capacity`` samples (used by the simulator): it holds what is
        recorded, chunk by chunk, never ``capacity`` rows ahead; a capacity whose record
        would exceed :data:`MAX_RECORD_BYTES` is refused (ParameterError naming
        ``record_period``)."""
        need = capacity * _row_floats(cartesian, diagnostics, nq, nv) * _FLOAT_BYTES
        if need > MAX_RECORD_BYTES:
            raise ParameterError("record_period", f"{capacity} samples ({need / 2**30:.3g} GiB)",
                                 f"a record of at most {MAX_RECORD_BYTES / 2**30:.3g} GiB "
                                 "(a longer record period, or a shorter run)")
        return _Recorder(capacity, cartesian, diagnostics, nq, nv)

    @staticmethod
    def record_samples(*, cartesian: bool, diagnostics: tuple[str, ...], nq: int, nv: int
                       ) -> int:
        """The most samples one record may hold (:data:`MAX_RECORD_BYTES`)."""
        return MAX_RECORD_BYTES // (_row_floats(cartesian, diagnostics, nq, nv) * _FLOAT_BYTES)

    @property
    def cartesian(self) -> bool:
        return self.h is not None

    @property
    def axes(self) -> tuple[str, ...]:
        """Labels of this run's controlled axes (nv,): linear, angular, then :attr:`arm_axes`
        (the arm joints' names) or q1..qn (``AXES`` for the paper's robot)."""
        if self.arm_axes is None:
            return axis_names(self.e.shape[1])
        return ("linear", "angular", *self.arm_axes)

    @property
    def axis_units(self) -> tuple[str, ...]:
        """Unit of each axis' position (nv,): "m" (linear, prismatic joints) or "rad"."""
        return tuple(self.units) if self.units is not None else _revolute_units(self.e.shape[1])

    def metrics(self) -> dict[str, Any]:
        """The run's metrics, JSON-ready (the README's "Metrics" section lists them).

        Keys: scenario, controller; duration_s, dt_s, wall_time_s, real_time_factor; engine,
        units, robot, robot_digest, plant, sensing, actuation, run_plan; ``axes``: per axis of
        :attr:`axes`, over every control tick of the whole run, ``rms`` and ``max`` of |e|
        and ``final`` |e| [m or rad], ``effort_rms`` of tau
        [N or N m]; for Cartesian runs ``ee``: rms, max, final of |h - h*| [m]. With
        :attr:`since` set and reached: ``rms_since_s`` and, per axis, ``rms_since``, the RMS
        of |e| over the recorded samples with t >= rms_since_s.
        """
        out = {"scenario": self.scenario, "controller": self.controller,
               "duration_s": self.duration, "dt_s": self.dt,
               "wall_time_s": self.wall_time_s,
               "real_time_factor": self.duration / self.wall_time_s if self.wall_time_s else None,
               "engine": self.engine, "units": list(self.axis_units), "robot": self.robot,
               "robot_digest": self.robot_digest, "plant": self.plant,
               "sensing": self.sensing, "actuation": self.actuation,
               "run_plan": self.run_plan, **self.running}
        if self.since is not None and len(self.t) and self.t[-1] >= self.since:
            window = self.window_rms(self.since)
            out["rms_since_s"] = self.since
            out["axes"] = {a: {**m, "rms_since": m.get("rms_since", window[a])}  # as loaded
                           for a, m in out["axes"].items()}
        return out

    def window_rms(self, start: float, stop: float | None = None) -> dict[str, float]:
        """RMS of |e| per axis over recorded samples with start <= t <= stop."""
        mask = (self.t >= start) & (self.t <= (self.t[-1] if stop is None else stop))
        if not mask.any():
            raise ParameterError("start", start, f"a time within [0, {self.t[-1]}] s")
        rms = np.sqrt((self.e[mask] ** 2).mean(axis=0))
        return dict(zip(self.axes, rms.tolist()))

    def columns(self) -> dict[str, np.ndarray]:
        """Every time series as named 1-D columns (the CSV's header and data)."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        axes = self.axes
        q_names, v_names = _state_names(axes)
        for prefix, names, data in (("", q_names, self.q), ("", v_names, self.v),
                                    ("p_", axes, self.p), ("p_ref_", axes, self.p_ref),
                                    ("e_", axes, self.e), ("tau_", axes, self.tau),
                                    ("tau_d_", axes, self.tau_d)):
            cols.update({f"{prefix}{n}": data[:, i] for i, n in enumerate(names)})
        for key, data in self.diagnostics.items():
            cols.update({f"{key}_{n}": data[:, i] for i, n in enumerate(axes)})
        if self.h is not None and self.h_ref is not None:
            for i, n in enumerate("xyz"):
                cols[f"h_{n}"] = self.h[:, i]
                cols[f"h_ref_{n}"] = self.h_ref[:, i]
        if self.base_pose is not None:  # the contact plant's, last
            cols.update({name: self.base_pose[:, i] for i, name in enumerate(_POSE_NAMES)})
            cols.update({f"angle_{w}": angle for w, angle in (self.wheel_angles or {}).items()})
        return cols

    @classmethod
    def load(cls, folder: str | Path) -> Result:
        """Read a run back from a folder written by :meth:`save` (timeseries.csv and
        metrics.json, and contact.csv where there is one): the inverse of ``save`` for the time
        series, labels and metrics."""
        folder = Path(folder)
        allowed = "a folder written by Result.save / mobman run (timeseries.csv and metrics.json)"

        def bad(hint: str) -> ParameterError:
            return ParameterError("result_dir", str(folder), allowed, hint=hint)

        if not folder.is_dir():
            raise bad("it is a file, not a folder" if folder.exists() else "no such folder")
        csv, meta = folder / "timeseries.csv", folder / "metrics.json"
        missing = [path.name for path in (csv, meta) if not path.is_file()]
        if missing:
            raise bad(f"{' and '.join(missing)} missing")
        for path, limit in ((csv, MAX_TIMESERIES_BYTES), (meta, MAX_METRICS_BYTES)):
            if not is_regular_file(path):  # a FIFO or device is never opened (issue 19)
                raise bad(f"{path.name} is not a regular file")
            if path.stat().st_size > limit:
                raise bad(f"{path.name} is {path.stat().st_size} bytes, more than the {limit} "
                          "read")
        try:
            metrics = load_json(meta, field="metrics.json", limit=MAX_METRICS_BYTES, nan=True)
            with csv.open(encoding="utf-8") as handle:
                header = handle.readline().strip().split(",")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
                data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
        except (OSError, ValueError, RecursionError) as exc:
            raise bad(f"unreadable: {str(exc)[:200]}") from None
        if not isinstance(metrics, dict):
            raise bad("metrics.json is not a JSON object")
        if len(set(header)) != len(header):
            raise bad("timeseries.csv names a column twice")
        if data.size == 0:
            raise bad("timeseries.csv has no samples")
        if data.shape[1] != len(header):
            raise bad(f"timeseries.csv has {len(header)} names but {data.shape[1]} columns")
        columns = dict(zip(header, data.T))
        if "dphi" not in columns and _OLD_HEADING_RATE in columns:
            columns["dphi"] = columns.pop(_OLD_HEADING_RATE)
            header = ["dphi" if name == _OLD_HEADING_RATE else name for name in header]
        # the arm's axes: the q columns after phi, up to u (q1..qn, or the joints' names)
        end = header.index("u") if "u" in header else len(header)
        arm = tuple(header[header.index("phi") + 1:end]) if "phi" in header else ()
        axes = ("linear", "angular", *(arm or ("q1",)))
        q_names, v_names = _state_names(axes)
        blocks = {"q": list(q_names), "v": list(v_names)}
        for prefix in ("p", "p_ref", "e", "tau", "tau_d"):
            blocks[prefix] = [f"{prefix}_{axis}" for axis in axes]
        needed = ["t"] + [name for names in blocks.values() for name in names]
        lacking = [name for name in needed if name not in columns]
        absent = [key for key in _META_KEYS if key not in metrics
                  and key not in _OPTIONAL_META_KEYS]
        if lacking or absent:
            raise bad(f"lacks {', '.join(lacking + absent)}")
        contact = header[header.index(_POSE_NAMES[-1]) + 1:] if all(
            name in columns for name in _POSE_NAMES) else None  # the wheels' after the pose
        wheels = [name for name in contact or () if name.startswith("angle_")]
        _check_loaded(metrics, columns, [*needed, *(n for n in _PATH_NAMES if n in columns),
                                         *(n for n in _POSE_NAMES if n in columns), *wheels],
                      bad, axes)
        arrays = {key: np.column_stack([columns[n] for n in names])
                  for key, names in blocks.items()}
        cartesian = all(name in columns for name in _PATH_NAMES)
        known = set(needed) | set(_PATH_NAMES) | set(_POSE_NAMES) | set(wheels)
        axis_pattern = re.compile(rf"(.+)_({'|'.join(axes)})")
        diagnostic_keys = dict.fromkeys(m.group(1) for name in header if name not in known
                                        if (m := axis_pattern.fullmatch(name)))
        diagnostics = {key: np.column_stack([columns[f"{key}_{axis}"] for axis in axes])
                       for key in diagnostic_keys
                       if all(f"{key}_{axis}" in columns for axis in axes)}
        h = h_ref = None
        if cartesian:
            h = np.column_stack([columns[f"h_{c}"] for c in "xyz"])
            h_ref = np.column_stack([columns[f"h_ref_{c}"] for c in "xyz"])
        return cls(
            scenario=str(metrics["scenario"]), controller=str(metrics["controller"]),
            **_labels(metrics),
            dt=float(metrics["dt_s"]), duration=float(metrics["duration_s"]),
            wall_time_s=float(metrics["wall_time_s"]), t=columns["t"].copy(), **arrays,
            diagnostics=diagnostics, h=h, h_ref=h_ref,
            running={k: v for k, v in metrics.items() if k not in _META_KEYS
                     and k != "rms_since_s"},
            since=metrics.get("rms_since_s"), engine=str(metrics.get("engine", "python")),
            units=None if metrics.get("units") is None else tuple(metrics["units"]),
            robot=metrics.get("robot"), robot_digest=metrics.get("robot_digest"),
            plant=metrics.get("plant"), sensing=metrics.get("sensing"),
            actuation=metrics.get("actuation"), run_plan=metrics.get("run_plan"), arm_axes=arm,
            base_pose=None if contact is None else np.column_stack(
                [columns[name] for name in _POSE_NAMES]),
            wheel_angles=None if contact is None else {
                name.removeprefix("angle_"): columns[name].copy() for name in wheels},
            plant_series=_load_series(folder, metrics, metrics["duration_s"] + metrics["dt_s"]),
        )

    def save(self, out_dir: str | Path, *, plots: bool = True, overwrite: bool = False,
             mcap: bool = False) -> list[Path]:
        """Write timeseries.csv, metrics.json, contact.csv (the :attr:`plant_series`, when
        there is one), (if ``plots``) the figures and (if ``mcap``) ``run.mcap``, the run as a
        ROS 2 bag (:func:`~mobman_pin.logs.writer.write_bag`, docs/logs.md) as one folder,
        built beside ``out_dir`` and swapped in whole (:func:`~mobman_pin._io.atomic_folder`):
        no file of an earlier run survives, and a kill leaves the old folder or the new one.
        ``out_dir`` must be new, empty or written by mobman, unless ``overwrite``."""
        out = Path(out_dir)
        with atomic_folder(out, overwrite=overwrite) as staging:
            written = [self._save_csv(staging / "timeseries.csv"),
                       atomic_write_text(staging / "metrics.json",
                                         json.dumps(self.metrics(), indent=2) + "\n")]
            if self.plant_series is not None:
                written.append(self.plant_series.save(staging / _SERIES_FILE))
            if mcap:
                from mobman_pin.logs.writer import write_bag

                written.append(write_bag(self, staging / BAG_FILE))
            if plots:
                from mobman_pin.results.figures import save_figures

                written += save_figures(self, staging)
        return [out / path.relative_to(staging) for path in written]

    @classmethod
    def from_bag(cls, path: str | Path, *, robot: Any = None, topics: Any = None) -> Result:
        """Read a run from a ROS 2 bag: an MCAP file or a rosbag2 folder (sqlite3 or MCAP)
        with the topics of :class:`~mobman_pin.logs.topics.Topics` (``topics``: other names,
        for a real robot's bag); ``robot``: the robot that moved (None: the one the bag's run
        names). :mod:`mobman_pin.logs.reader` says what is made of a bag that lacks the run's
        own topics; the metrics are the run's (``/mobman/run``), else those of the samples."""
        from mobman_pin.logs.reader import bag_fields

        fields, run, model = bag_fields(path, robot=robot, topics=topics)
        if run is not None:  # the run's own metrics, every tick
            running = {k: v for k, v in run.items() if k not in _META_KEYS
                       and k != "rms_since_s"}
        else:  # those of the samples
            metrics = RunningMetrics(
                cartesian=fields["h"] is not None, size=model.nv, axes=model.axes,
                limits=JointLimits(names=model.arm_joints, position=model.position_limits,
                                   velocity=model.velocity_limits, effort=model.effort_limits))
            h, h_ref = fields["h"], fields["h_ref"]
            metrics.add_batch(fields["e"], fields["tau"], None if h is None or h_ref is None
                              else h - h_ref, fields["q"], fields["v"])
            running = metrics.as_dict()
        return cls(**fields, running=running)

    def _save_csv(self, path: Path) -> Path:
        cols = self.columns()
        data = np.column_stack(list(cols.values()))
        with atomic_open(path, "w") as handle:
            handle.write(",".join(cols) + "\n")
            np.savetxt(handle, data, delimiter=",", fmt="%.9g")
        return path


#: The run's ROS 2 bag in a folder written with ``save(..., mcap=True)``.
BAG_FILE = "run.mcap"
_PATH_NAMES = [f"{kind}_{c}" for kind in ("h", "h_ref") for c in "xyz"]
#: The contact plant's base pose columns (Result.base_pose).
_POSE_NAMES = ("base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz")
#: Largest files :meth:`Result.load` reads [bytes] (a 450 s run recorded every 10 ms is 20 MB).
MAX_TIMESERIES_BYTES = 2_000_000_000
MAX_METRICS_BYTES = 5_000_000


def _labels(metrics: dict[str, Any]) -> dict[str, str]:
    """params and plant_params of a loaded run: as written by versions that wrote them, else
    the robot (``custom`` when none is recorded) and the plant's robot, with its mismatch as
    perturb_params labels it (``NAME~FRACTION@SEED``)."""
    plant = metrics.get("plant") or {}
    params = str(metrics.get("params", metrics.get("robot") or plant.get("robot") or "custom"))
    simulated = str(plant.get("robot") or params)
    mismatch = plant.get("mismatch")
    if isinstance(mismatch, dict) and _is_number(mismatch.get("fraction")) \
            and mismatch["fraction"]:
        simulated += f"~{mismatch['fraction']:g}@{mismatch.get('seed')}"
    return {"params": params, "plant_params": str(metrics.get("plant_params", simulated))}


def _load_series(folder: Path, metrics: dict[str, Any], t_max: float) -> PlantSeries | None:
    """The folder's contact.csv, checked against metrics.json's ``plant.measured`` (samples,
    wheels, period), its time stamps within the run's; None where there is none."""
    path = folder / _SERIES_FILE
    if not (path.exists() or path.is_symlink()):
        return None
    measured = (metrics.get("plant") or {}).get("measured")
    measured = measured if isinstance(measured, dict) else {}
    wheels = measured.get("wheels")
    return PlantSeries.load(path, period=measured.get("period_s"), t_max=t_max * (1 + 1e-9),
                            samples=measured.get("samples"),
                            wheels=list(wheels) if isinstance(wheels, dict) else None)


def _revolute_units(nv: int) -> tuple[str, ...]:
    """Units of nv axes when no joint is prismatic: m for linear, rad for the others."""
    return ("m", *["rad"] * (nv - 1))


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _check_loaded(metrics: dict[str, Any], columns: dict[str, np.ndarray],
                  finite: list[str], bad: Any, axes: tuple[str, ...]) -> None:
    """Refuse what :meth:`Result.load` must not trust: labels that are not strings, periods
    and durations that are not finite positive numbers or exceed the simulator's tick bound,
    per-axis metrics that are not numbers, time stamps that are not finite, increasing and
    within the run's duration, non-finite states (NaN is allowed in diagnostics only: a tick
    where the controller reported none)."""
    for key in ("scenario", "controller"):
        if not isinstance(metrics[key], str):
            raise bad(f"metrics.json: {key} = {metrics[key]!r:.60} is not a string")
    for key in ("robot", "robot_digest", *_OLD_LABELS):
        if metrics.get(key) is not None and not isinstance(metrics[key], str):
            raise bad(f"metrics.json: {key} = {metrics[key]!r:.60} is not a string")
    if metrics.get("plant") is not None and not (
            isinstance(metrics["plant"], dict) and isinstance(metrics["plant"].get("kind"), str)):
        raise bad(f"metrics.json: plant = {metrics['plant']!r:.60} is not a plant's settings")
    for key in ("sensing", "actuation", "run_plan"):
        if metrics.get(key) is not None and not isinstance(metrics[key], dict):
            raise bad(f"metrics.json: {key} = {metrics[key]!r:.60} is not the run's options")
    for key in ("dt_s", "duration_s", "wall_time_s"):
        value = metrics[key]
        if not _is_number(value) or value < 0 or (value == 0 and key != "wall_time_s"):
            raise bad(f"metrics.json: {key} = {value!r:.60} is not a finite number "
                      + (">= 0" if key == "wall_time_s" else "> 0"))
    dt, duration = metrics["dt_s"], metrics["duration_s"]
    if duration / dt > MAX_TICKS:
        raise bad(f"metrics.json: duration_s / dt_s = {duration / dt:.3g} exceeds the "
                  f"simulator's {MAX_TICKS:.0e} control periods")
    per_axis = metrics.get("axes")
    if not isinstance(per_axis, dict) or any(
            not isinstance(per_axis.get(a), dict)
            or not all(map(_is_number, per_axis[a].values())) for a in axes):
        raise bad(f"metrics.json: axes must map each of {', '.join(axes)} to numbers")
    ee = metrics.get("ee")
    if ee is not None and (not isinstance(ee, dict) or not all(map(_is_number, ee.values()))):
        raise bad("metrics.json: ee must map rms, max, final to numbers")
    units = metrics.get("units")
    if units is not None and (not isinstance(units, list) or len(units) != len(axes)
                              or any(unit not in ("m", "rad") for unit in units)):
        raise bad(f"metrics.json: units = {units!r:.60} is not a list of {len(axes)} units "
                  "(m or rad)")
    since = metrics.get("rms_since_s")
    if since is not None and not _is_number(since):
        raise bad(f"metrics.json: rms_since_s = {since!r:.60} is not a finite number")
    for name, column in columns.items():
        wrong = ~np.isfinite(column) if name in finite else np.isinf(column)
        if wrong.any():
            raise bad(f"timeseries.csv: column {name} is not finite at line "
                      f"{int(np.flatnonzero(wrong)[0]) + 2}")
    t = columns["t"]
    if t[0] < 0 or (np.diff(t) <= 0).any() or t[-1] > duration + dt + 1e-9 * duration:
        raise bad(f"timeseries.csv: the time stamps t must increase from >= 0 up to the run's "
                  f"duration {duration:g} s (they run from {t[0]:g} to {t[-1]:g} s)")


#: Largest record one run may hold in memory [bytes]: its timeseries.csv ("%.9g" and a comma:
#: at most 17 characters a number, 8 bytes in memory) then stays within MAX_TIMESERIES_BYTES,
#: so every run that is accepted can be saved and read back.
MAX_RECORD_BYTES = MAX_TIMESERIES_BYTES * 8 // 17
_FLOAT_BYTES = 8  # float64


def _row_floats(cartesian: bool, diagnostics: tuple[str, ...], nq: int, nv: int) -> int:
    """Numbers of one recorded sample: t, q (nq), v, p, p*, e, tau, tau_d (nv each), each
    diagnostic (nv), h and h* (3 each) of a Cartesian run."""
    return 1 + nq + 6 * nv + len(diagnostics) * nv + (6 if cartesian else 0)


class _Recorder:
    """The record of a run, kept as the blocks each chunk of the loop records (a chunk that
    records no sample adds none): memory by what is recorded, joined once at the end."""

    def __init__(self, capacity: int, cartesian: bool, diagnostics: tuple[str, ...], nq: int,
                 nv: int) -> None:
        self.n, self.capacity = 0, capacity
        self.sizes = {"t": 1, "q": nq, "v": nv, "p": nv, "p_ref": nv, "e": nv, "tau": nv,
                      "tau_d": nv}
        if cartesian:
            self.sizes.update(h=3, h_ref=3)
        self.blocks: dict[str, list[np.ndarray]] = {name: [] for name in self.sizes}
        self.diag: dict[str, list[np.ndarray]] = {name: [] for name in diagnostics}
        self.nv = nv
        self.cartesian = cartesian

    def add_rows(self, *, diagnostics: Mapping[str, np.ndarray], **values: Any) -> None:
        """Append m samples: each value (m, size) (``t`` (m,)), None for an absent one."""
        m = len(values["t"])
        if m == 0:
            return
        if self.n + m > self.capacity:
            raise ParameterError("samples", self.n + m, f"at most the {self.capacity} samples "
                                 "this recorder was made for")
        for name, value in values.items():
            if value is not None:
                self.blocks[name].append(np.array(value, dtype=float).reshape(m, self.sizes[name]))
        for name in self.diag:
            value = diagnostics.get(name)
            self.diag[name].append(np.full((m, self.nv), np.nan) if value is None
                                   else np.array(value, dtype=float).reshape(m, self.nv))
        self.n += m

    def _joined(self, blocks: list[np.ndarray], size: int) -> np.ndarray:
        return np.concatenate(blocks) if blocks else np.zeros((0, size))

    def finish(self, *, running: RunningMetrics, **meta: Any) -> Result:
        """The Result of the samples added, with ``meta``'s labels; a plant's ``base_pose`` and
        ``wheel_angles`` (a sample for each of the loop's, maybe one more where a run stopped)
        cut to the samples."""
        a = {name: self._joined(self.blocks[name], size) for name, size in self.sizes.items()}
        if meta.get("base_pose") is not None:
            meta["base_pose"] = meta["base_pose"][:self.n]
            meta["wheel_angles"] = {w: angle[:self.n] for w, angle in
                                    (meta.get("wheel_angles") or {}).items()}
        return Result(t=a["t"][:, 0], q=a["q"], v=a["v"], p=a["p"], p_ref=a["p_ref"], e=a["e"],
                      tau=a["tau"], tau_d=a["tau_d"],
                      diagnostics={k: self._joined(v, self.nv) for k, v in self.diag.items()},
                      h=a.get("h"), h_ref=a.get("h_ref"), running=running.as_dict(), **meta)


def _plant_label(result: Result) -> str:
    """The plant column of :func:`summary_table`: its robot, and the contact plant's friction
    (``table2 contact mu=0.8``)."""
    plant = result.plant or {}
    if plant.get("kind") != "contact":
        return result.plant_params
    return f"{result.plant_params} contact mu={plant.get('friction', float('nan')):g}"


def summary_table(results: list[Result], *, since: float | None = None,
                  ratio: tuple[str, str] | None = None) -> str:
    """A plain-text table: one row per result, the RMS of |e| per axis [m or rad] (and the
    end-effector error for Cartesian runs) over the whole run, or with ``since`` over the
    recorded samples with t >= since (e.g. once the disturbances act). With ``ratio = (a, b)``
    and both controllers present, a last row "a / b" of their RMS ratios per axis."""
    axes = results[0].axes if results else AXES
    units = results[0].axis_units if results else _revolute_units(len(AXES))
    head = ["controller", "plant"] + [f"{a} rms [{unit}]" for a, unit in zip(axes, units)]
    cartesian = any(r.cartesian for r in results)
    if cartesian:
        head += ["ee rms [m]", "ee final [m]"]
    head += ["wall [s]"]
    rows, rms_of = [], {}
    for r in results:
        m = r.metrics()
        rms = r.window_rms(since) if since is not None else {a: m["axes"][a]["rms"] for a in axes}
        rms_of[r.controller] = rms
        row = [r.controller, _plant_label(r)] + [f"{rms[a]:.2e}" for a in axes]
        if cartesian:
            ee = m.get("ee", {})
            row += [f"{ee.get('rms', float('nan')):.2e}", f"{ee.get('final', float('nan')):.2e}"]
        rows.append(row + [f"{r.wall_time_s:.1f}"])
    if ratio is not None and all(name in rms_of for name in ratio):
        top, bottom = (rms_of[name] for name in ratio)
        rows.append([f"{ratio[0]} / {ratio[1]}", ""]
                    + [f"{top[a] / bottom[a]:.3g}x" if bottom[a] > 0 else "-" for a in axes]
                    + [""] * (len(head) - 2 - len(axes)))
    widths = [max(len(x) for x in column) for column in zip(head, *rows)]
    lines = ["  ".join(x.ljust(w) for x, w in zip(line, widths)) for line in [head, *rows]]
    return "\n".join([lines[0], "  ".join("-" * w for w in widths), *lines[1:]])


def check_writable(out_dir: str | Path) -> Path:
    """Create ``out_dir`` and check that files can be written there, before a long run."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / ".write-test", "")
        (out / ".write-test").unlink()
    except (OSError, ParameterError) as exc:
        raise ParameterError("out", str(out), "a folder that can be created and written",
                             hint=str(exc)) from None
    return out
