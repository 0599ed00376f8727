"""Speed of the contact plant beside the reduced plant: µs per control period and real-time factor.

    python benchmarks/bench_contact.py            # scenario 2 on the paper's robot, 5 controllers
    python benchmarks/bench_engines.py            # prints the same table among its own

Per control period (1 ms, one MuJoCo step of 1 ms): the reduced plant's whole compiled tick
(closed loop in C++), the contact plant with the compiled contact loop (engine "hybrid",
:mod:`mobman_pin.sim.loop.contact`: controller, measurement and torque map in C++, two core
calls and ``mj_step`` a period from Python), the contact plant on the Python loop (engine
"python": the controller in numpy, the stepper's measurement and torque map in numpy), and the
floor: a bare ``mujoco.mj_step`` of the same model, and the contact stepper's ``advance`` (the
step plus the torque map and the measurement in Python, as the python engine pays them). CPU
time of this thread (the machine is shared), interleaved repeats, medians; the load average is
printed with the table.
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
