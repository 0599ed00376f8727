"""Speed of the contact plant beside the reduced plant: µs per control period and real-time factor.

    python benchmarks/bench_contact.py            # scenario 2 on the paper's robot, 5 controllers
    python benchmarks/bench_engines.py            # prints the same table among its own

Per control period (1 ms, one MuJoCo step of 1 ms): the reduced plant's whole compiled tick
(closed loop in C++), the contact plant with the compiled contact loop (engine "hybrid",
:mod:`mobman_pin.sim.contact_loop`: controller, measurement and torque map in C++, two core
calls and ``mj_step`` a period from Python), the contact plant on the Python loop (engine
"python": the controller in numpy, the stepper's measurement and torque map in numpy), and the
floor: a bare ``mujoco.mj_step`` of the same model, and the contact stepper's ``advance`` (the
step plus the torque map and the measurement in Python, as the python engine pays them). CPU
time of this thread (the machine is shared), interleaved repeats, medians; the load average is
printed with the table.

Then side by side (:func:`side_by_side`): the hybrid run's tick against a bare ``mj_step`` of
the model it steps (``ContactPlant.mujoco_model``) on the same trajectory (the run's controls
replayed from its first state, checked to end where the run ended).
"""

from __future__ import annotations

import os
import statistics
import time

import mujoco
import numpy as np

from mobman_pin import Integration
from mobman_pin.robot.registry import load_robot
from mobman_pin.sim.contact import ContactPlant, ContactStepper
from mobman_pin.sim.run import run_scenario

CONTROLLERS = ("pd", "gpi", "bspline", "slip-gpi", "slip-bspline")


def _run_cpu(controller: str, plant, engine: str, duration: float) -> tuple[float, str]:
    """CPU time per tick [µs] of one scenario 2 run, and the engine that ran (the contact
    plant without settling: the timed ticks are the run's, the build is a few ms)."""
    start = time.thread_time()
    result = run_scenario("scenario2", controller=controller, plant=plant, duration=duration,
                          integration=Integration(engine=engine), progress=False)
    return (time.thread_time() - start) / (duration / 1e-3) * 1e6, result.engine


def _floor_cpu(number: int = 2000) -> tuple[float, float]:
    """(bare mj_step, ContactStepper.advance) CPU µs per 1 ms step, the robot at rest."""
    robot = load_robot("table2")
    stepper = ContactStepper(robot, ContactPlant(settle_time=0.2))
    x = np.concatenate([robot.home(), np.zeros(robot.nv + 1)])
    stepper.reset(x)
    m, d = stepper.mj_model, stepper.mj_data
    tau = np.zeros(robot.nv)
    tau[2:] = robot.reduced_mass_and_bias(x[:robot.nq], np.zeros(robot.nv))[1][2:]
    tau_d = np.zeros((3, robot.nv))
    stepper.advance(x, tau, tau_d, 1, 1e-3)
    start = time.thread_time()
    for _ in range(number):
        mujoco.mj_step(m, d)
    bare = time.thread_time() - start
    stepper.reset(x)
    start = time.thread_time()
    for _ in range(number):
        stepper.advance(x, tau, tau_d, 1, 1e-3)
    advance = time.thread_time() - start
    return bare / number * 1e6, advance / number * 1e6


def _recorded(controller: str, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A hybrid run's MuJoCo state before its first step (mjSTATE_FULLPHYSICS), the ctrl of
    every step (steps, nu) and qpos after the last: mj_step wrapped for one untimed run."""
    first, controls, last = [], [], []
    real = mujoco.mj_step
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS

    def step(m, d, nstep=1):
        if not first:
            state = np.zeros(mujoco.mj_stateSize(m, full))
            mujoco.mj_getState(m, d, state, full)
            first.append((state, d.qacc_warmstart.copy()))
        controls.append(d.ctrl.copy())
        real(m, d, nstep)
        last[:] = [d.qpos.copy()]

    mujoco.mj_step = step
    try:
        run_scenario("scenario2", controller=controller, plant=ContactPlant(settle_time=0.0),
                     duration=duration, progress=False)
    finally:
        mujoco.mj_step = real
    return first[0], np.array(controls), last[0]


def _bare_cpu(start: tuple[np.ndarray, np.ndarray], controls: np.ndarray,
              end: np.ndarray) -> float:
    """CPU µs per step of a bare Python loop of ``mj_step`` on ``ContactPlant.mujoco_model``,
    replaying a run's controls from its start (the same trajectory: checked at the end)."""
    m = ContactPlant(settle_time=0.0).mujoco_model(load_robot("table2"))
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, start[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.qacc_warmstart[:] = start[1]
    step, ctrl = mujoco.mj_step, d.ctrl
    begin = time.thread_time()
    for row in controls:
        ctrl[:] = row
        step(m, d)
    elapsed = time.thread_time() - begin
    if not np.array_equal(d.qpos, end):
        raise RuntimeError("the replay left the run's trajectory: not the run's model")
    return elapsed / len(controls) * 1e6


def side_by_side(duration: float = 5.0, repeats: int = 5) -> dict[str, tuple[float, float]]:
    """Per controller: (the hybrid contact run's CPU µs per 1 ms tick, a bare mj_step's on the
    same model and trajectory). The tick is the difference of a ``duration`` run and a
    ``duration / 5`` run over the ticks between them (the build and the first chunk's set-up
    cancel); the bare step replays the run's controls on ``ContactPlant.mujoco_model``."""
    out = {}
    short = duration / 5
    for ctrl in CONTROLLERS:
        start, controls, end = _recorded(ctrl, duration)
        ticks, bare = [], []
        for _ in range(repeats):
            long_us = _run_cpu(ctrl, ContactPlant(settle_time=0.0), "auto", duration)[0]
            short_us = _run_cpu(ctrl, ContactPlant(settle_time=0.0), "auto", short)[0]
            ticks.append((long_us * duration - short_us * short) / (duration - short))
            bare.append(_bare_cpu(start, controls, end))
        out[ctrl] = statistics.median(ticks), statistics.median(bare)
    print(f"\ncontact tick beside a bare mj_step of the same model (ContactPlant.mujoco_model)"
          f", scenario 2, the same trajectory, CPU µs; load average {os.getloadavg()[0]:.1f}")
    print(f"{'controller':<10} {'hybrid tick':>12} {'bare mj_step':>13} {'ratio':>6}")
    for ctrl, (tick, bare) in out.items():
        print(f"{ctrl:<10} {tick:9.2f} µs {bare:10.2f} µs {tick / bare:6.2f}")
    return out


def contact(duration: float = 5.0, repeats: int = 3) -> None:
    """The table: per controller, µs per tick and real-time factor of each route."""
    unsettled = ContactPlant(settle_time=0.0)
    run_scenario("scenario2", controller="pd", plant=unsettled, duration=1e-2,
                 progress=False)  # imports and first builds out of the timings
    rows: dict[tuple[str, str], list[float]] = {}
    floors: list[tuple[float, float]] = []
    for _ in range(repeats):
        for ctrl in CONTROLLERS:
            for label, plant, engine in (("reduced, compiled", None, "compiled"),
                                         ("contact, hybrid", unsettled, "auto"),
                                         ("contact, python", unsettled, "python")):
                us, _ = _run_cpu(ctrl, plant, engine, duration)
                rows.setdefault((ctrl, label), []).append(us)
        floors.append(_floor_cpu())
    bare = statistics.median(f[0] for f in floors)
    advance = statistics.median(f[1] for f in floors)
    print(f"\ncontact plant vs reduced plant, scenario 2 ({duration:g} s), paper's robot, "
          f"CPU µs per 1 ms tick (real-time factor); load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} CPUs")
    print(f"{'controller':<12} {'reduced, compiled':>22} {'contact, hybrid':>22} "
          f"{'contact, python':>22}")
    for ctrl in CONTROLLERS:
        cells = []
        for label in ("reduced, compiled", "contact, hybrid", "contact, python"):
            us = statistics.median(rows[ctrl, label])
            cells.append(f"{us:8.1f} µs {1e3 / us:6.1f}x")
        print(f"{ctrl:<12} " + " ".join(f"{c:>22}" for c in cells))
    print(f"floor: bare mj_step {bare:.1f} µs ({1e3 / bare:.0f}x), ContactStepper.advance "
          f"{advance:.1f} µs ({1e3 / advance:.0f}x)")


if __name__ == "__main__":
    contact()
    side_by_side()
