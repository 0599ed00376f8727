"""Speed of the two engines: cost per tick of each piece, and the real-time factor of every
scenario x controller at full length (python engine optional: it takes minutes).

    python benchmarks/bench_engines.py                 # compiled: pieces + every scenario
    python benchmarks/bench_engines.py --python        # also the python engine, same runs
    python benchmarks/bench_engines.py --hybrid        # a user's controller: python vs hybrid
    python benchmarks/bench_engines.py --sweep-runs 1000   # the sweep of 3 x N runs (default 40)
    python benchmarks/bench_engines.py --no-contact    # without the contact plant's table
    python benchmarks/bench_engines.py --model         # only the model API against Pinocchio
    python benchmarks/bench_engines.py --realism       # only the realism options' cost

The contact plant's table (benchmarks/bench_contact.py): µs per tick of the MuJoCo plant beside
the reduced plant's compiled tick, per controller. The model API's table
(benchmarks/bench_model.py): each ``MobileManipulator`` call beside the raw Pinocchio calls it
wraps, on the same model (issue 18: within 3x), for the paper's robot and TIAGo.

Times are medians of repeats on this machine; compare ratios within one run (shared machines
are noisy). The README's speed table comes from this script.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from mobman_pin import Actuation, Integration, Sensing
from mobman_pin.controllers.base import Controller, ControlOutput
from mobman_pin.controllers.gpi import RobustGPI
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.paper import SCENARIOS, get_scenario
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.plant import PythonPlant as _PythonPlant
from mobman_pin.sim.run import run_scenario

CONTROLLERS = ("pd", "gpi", "bspline")


def _median_us(fn, repeats: int = 5, number: int = 2000) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times) * 1e6


def pieces() -> None:
    """µs per tick of the plant step and of each controller, per engine."""
    robot = MobileManipulator.from_params("table2")
    rng = np.random.default_rng(0)
    x = np.concatenate([robot.random_configuration(rng), rng.normal(size=5) * 0.1, [0.0]])
    tau, tau_d = rng.normal(size=5), np.zeros((3, 5))
    python_plant, core_plant = _PythonPlant(robot), _compiled.plant(robot)
    print("piece                                   python [µs]   compiled [µs]")
    py = _median_us(lambda: python_plant.advance(x.copy(), tau, tau_d, 1, 1e-3), number=500)
    cc = _median_us(lambda: core_plant.advance(x.copy(), tau, tau_d, 1, 1e-3))
    print(f"plant RK4 step (eq 18)                  {py:11.1f}   {cc:13.2f}  (one call from "
          "Python)")
    # each controller in the compiled closed loop: scenario 2 (joint space) per tick, and the
    # kinematic loop as the difference scenario 3 - scenario 2
    per_tick = {}
    for name in ("scenario2", "scenario3"):
        for ctrl in CONTROLLERS:
            runs = [run_scenario(name, controller=ctrl, duration=20.0) for _ in range(3)]
            per_tick[name, ctrl] = min(r.wall_time_s for r in runs) / 20_000 * 1e6
    for ctrl in CONTROLLERS:
        cost = per_tick["scenario2", ctrl]
        print(f"closed loop per tick, {ctrl:<8} (scen. 2)            {cost:13.2f}")
    kl = statistics.median(per_tick["scenario3", c] - per_tick["scenario2", c]
                           for c in CONTROLLERS)
    print(f"kinematic loop eq 42 (scen. 3 - 2)                    {kl:13.2f}")


def scenarios(engines: list[str]) -> None:
    """Real-time factor of every scenario x controller at full length, per engine."""
    print("\nscenario   controller  duration [s]  " + "  ".join(f"{e:>16}" for e in engines))
    for name in SCENARIOS:
        duration = get_scenario(name).duration
        for ctrl in CONTROLLERS:
            cells = []
            for engine in engines:
                result = run_scenario(name, controller=ctrl,
                                      integration=Integration(engine=engine))
                factor = result.duration / result.wall_time_s
                cells.append(f"{result.wall_time_s:6.2f} s {factor:5.0f}x")
            row = "  ".join(f"{c:>16}" for c in cells)
            print(f"{name:<10} {ctrl:<11} {duration:12.0f}  {row}")


def robots() -> None:
    """Real-time factor of scenario 3 (first 60 s) with the adaptive controller per robot."""
    from mobman_pin.robot.registry import robots as registry

    print("\nrobot           n   scenario 3 (60 s), bspline, compiled")
    for record in registry():
        result = run_scenario("scenario3", controller="bspline", robot=record.name,
                              duration=60.0)
        n = len(result.q[0]) - 3
        print(f"{record.name:<15} {n:2d}   {result.wall_time_s:6.2f} s "
              f"{result.duration / result.wall_time_s:5.0f}x  "
              f"({result.wall_time_s / 60_000 * 1e6:.1f} µs per tick)")


class _UserGPI(RobustGPI):
    """A user's own controller (a subclass is not a built-in): runs through the hybrid path."""


class _JointPD(Controller):
    """The README's controller of one's own: a joint PD, no model."""

    name, measures_velocity = "joint-pd", True

    def compute(self, t, m, r):
        return ControlOutput(50.0 * (r.p - m.p) + 5.0 * (r.dp - m.v))


def hybrid() -> None:
    robot = MobileManipulator.from_params("table2")
    print("\na user's controller (scenario 2, 40 s):")
    for make in (lambda: _UserGPI(robot), _JointPD):
        for engine in ("python", "auto"):
            result = run_scenario("scenario2", controller=make(),
                                  integration=Integration(engine=engine))
            print(f"  {type(make()).__name__:<9} {result.engine:<8} {result.wall_time_s:6.2f} s"
                  f"  {result.duration / result.wall_time_s:5.1f}x real time")


def sweep(runs: int) -> None:
    """Sweep throughput beside one process's (benchmarks/bench_sweep.py, one repeat): pairs per
    second of ``runs`` x 3 pairs on the default local cluster against the same pairs simulated
    in this process, and the machine's own ceiling for that many processes at that moment."""
    from bench_sweep import bench_serial, bench_sweep, cpu_ceiling  # this folder

    from mobman_pin.sweep import SweepSettings
    from mobman_pin.sweep.cluster import default_workers

    workers = default_workers()
    settings = SweepSettings.for_scenario("scenario2", seed=0, uncertainty=0.3)
    options = argparse.Namespace(scenario="scenario2", runs=runs, seed=0, duration=None,
                                  engine="auto", group=None, workers=workers)
    one, _ = bench_serial(settings, max(2, runs // 10))
    many, wall, start_up, _ = bench_sweep(options, settings)
    ceiling = cpu_ceiling(workers)
    print(f"\nsweep: scenario 2, {runs} runs x 3 controllers on {workers} workers: "
          f"{many:.2f} pairs/s against {one:.2f} pairs/s in one process ({many / one:.2f}x; "
          f"the machine's ceiling now {ceiling:.2f}x), {wall:.1f} s wall after a start-up of "
          f"{start_up:.1f} s")


def routes(repeats: int = 7) -> None:
    """The paper robot's generated reduced dynamics (cpp/generated_dynamics.*, issue 18 item 1)
    against the Pinocchio route (CRBA + RNEA), measured in one run: µs per call of D_bar and
    C_bar v + G_bar (from Python: both include the same binding overhead; two states
    alternate so that no evaluation is reused), µs per RK4 plant step inside C++ (1000 steps
    in one call), and every scenario x controller at full length (µs per tick, real-time
    factor); the routes interleaved, medians of repeats (the pieces) or the best of two runs.
    Times are CPU time of this thread (the closed loop runs in it), which a loaded machine
    disturbs far less than wall time; the scenarios' wall time is printed beside."""
    from mobman_pin._core import Plant as _CorePlant

    robot = MobileManipulator.from_params("table2")
    rng = np.random.default_rng(0)
    qs = [robot.random_configuration(rng) for _ in range(2)]
    vs = [rng.normal(size=5) for _ in range(2)]
    cores = {route: _compiled.robot_dynamics(robot, generated=route == "generated")
             for route in ("generated", "pinocchio")}
    steps = 1000
    x0 = np.concatenate([robot.home(), np.zeros(robot.nv + 1)])
    tau, tau_d = rng.normal(size=5), np.zeros((2 * steps + 1, 5))
    cells: dict[str, dict[str, float]] = {route: {} for route in cores}
    for route, core in cores.items():
        plant = _CorePlant(core)

        def both(core=core):
            core.mass_and_bias(qs[0], vs[0])
            core.mass_and_bias(qs[1], vs[1])

        def mass(core=core):
            core.reduced_mass(qs[0])
            core.reduced_mass(qs[1])

        def rk4(plant=plant):
            plant.advance(x0.copy(), tau, tau_d, steps, 1e-3)

        cells[route]["D_bar, C_bar v + G_bar (call from Python)"] = _cpu_us(
            both, repeats, 1000) / 2
        cells[route]["D_bar alone (call from Python)"] = _cpu_us(mass, repeats, 1000) / 2
        cells[route]["plant RK4 step, in C++"] = _cpu_us(rk4, repeats, 5) / steps
    print("\nreduced dynamics of the paper's robot          generated [µs]  pinocchio [µs]  "
          "ratio")
    for piece, generated in cells["generated"].items():
        pinocchio = cells["pinocchio"][piece]
        print(f"  {piece:<44} {generated:10.2f}  {pinocchio:14.2f}  {pinocchio / generated:5.2f}")
    print("\n(CPU time)            generated route:             pinocchio route:")
    print("scenario   controller [s]  CPU [s] µs/tick x real  wall [s]   CPU [s] µs/tick x real  "
          "wall [s]   speed-up")
    for name in SCENARIOS:
        duration = get_scenario(name).duration
        for ctrl in CONTROLLERS:
            cpu, wall = {}, {}
            for route in ("generated", "pinocchio", "generated", "pinocchio"):
                _compiled.GENERATED_DYNAMICS = route == "generated"
                try:
                    start = time.thread_time()
                    result = run_scenario(name, controller=ctrl)
                    spent = time.thread_time() - start
                finally:
                    _compiled.GENERATED_DYNAMICS = True
                cpu[route] = min(cpu.get(route, np.inf), spent)
                wall[route] = min(wall.get(route, np.inf), result.wall_time_s)
            ticks = round(duration * 1000)
            row = "  ".join(f"{cpu[r]:8.2f} {cpu[r] / ticks * 1e6:7.2f} {duration / cpu[r]:6.0f}"
                            f"  {wall[r]:8.2f}" for r in ("generated", "pinocchio"))
            print(f"{name:<10} {ctrl:<7} {duration:5.0f}  {row}   "
                  f"{cpu['pinocchio'] / cpu['generated']:8.2f}")


def model_api(repeats: int = 21) -> None:
    """The model API beside the raw Pinocchio calls it wraps (bench_model.py, this folder)."""
    from bench_model import compare

    from mobman_pin.robot.registry import load_robot

    print("\nmodel API (CPU time, interleaved, medians)")
    compare(MobileManipulator.from_params("table2"), "table2", repeats=repeats)
    compare(load_robot("tiago"), "tiago", repeats=repeats)


def _cpu_us(fn, repeats: int, number: int) -> float:
    """Median over ``repeats`` of the CPU time of this thread per call [µs]."""
    times = []
    for _ in range(repeats):
        start = time.thread_time()
        for _ in range(number):
            fn()
        times.append((time.thread_time() - start) / number)
    return statistics.median(times) * 1e6


def simulator_step(robots: tuple[str, ...] = ("table2", "table2+panda"), number: int = 500,
                   repeats: int = 60) -> None:
    """µs per control period of ``Simulator.step`` called from Python on the compiled plant
    (tau checked, plant stepped, divergence checked, observation built) against the compiled
    plant's bare ``advance`` (``_core.Plant``, no Python between ticks); issue 17's target is
    at most 3x. Interleaved blocks of ``number`` ticks over the same trajectory (from the
    scenarios' q0, tau = 0), CPU time of this thread (shared machines), medians of blocks."""
    from mobman_pin import Simulator
    from mobman_pin._core import Plant as _CorePlant

    print("\nsteppable simulator, one control period (1 ms, 1 RK4 step)   [µs]   x bare")
    for name in robots:
        sim = Simulator(name, integration=Integration(engine="compiled"))
        q0 = sim.model.home()
        checked = _compiled.plant(sim.model).advance
        bare = _CorePlant(_compiled.robot_dynamics(sim.model)).advance
        tau, tau_d = np.zeros(sim.nv), np.zeros((3, sim.nv))
        x0 = np.concatenate([q0, np.zeros(sim.nv + 1)])
        times: dict[str, list[float]] = {"step": [], "checked": [], "bare": []}
        for _ in range(repeats):
            times["step"].append(_steps_cpu(sim, q0, tau, number))
            times["checked"].append(_advances_cpu(checked, x0, tau, tau_d, number))
            times["bare"].append(_advances_cpu(bare, x0, tau, tau_d, number))
        us = {key: statistics.median(value) / number * 1e6 for key, value in times.items()}
        for key, label in (("step", "Simulator.step"),
                           ("checked", "compiled plant advance, checked (sim/compiled.py)"),
                           ("bare", "compiled plant advance, bare (_core.Plant)")):
            print(f"  {name:<13} {label:<50} {us[key]:6.2f}  {us[key] / us['bare']:5.2f}")


def _steps_cpu(sim, q0: np.ndarray, tau: np.ndarray, number: int) -> float:
    """CPU time [s] of ``number`` Simulator.step calls from a reset at q0."""
    sim.reset(q0)
    step = sim.step
    start = time.thread_time()
    for _ in range(number):
        step(tau)
    return time.thread_time() - start


def _advances_cpu(advance, x0: np.ndarray, tau: np.ndarray, tau_d: np.ndarray,
                  number: int) -> float:
    """CPU time [s] of ``number`` plant advances (1 ms, one RK4 step) from x0."""
    x = x0.copy()
    start = time.thread_time()
    for _ in range(number):
        advance(x, tau, tau_d, 1, 1e-3)
    return time.thread_time() - start


def samplers(repeats: int = 7) -> None:
    """The loop's input tables (issue 18 item 2): µs per tick of sampling scenario 2's Bézier
    reference (eq 34, several moves) and its disturbance (eqs 36-40 at the RK4 stages) by the
    Python classes' numpy ``sample()`` and by their C++ twins (cpp/bezier_reference.*,
    cpp/disturbance_profile.*), chunk by chunk as sim/tables.py does (40 s, 2000 ticks a chunk);
    the eq-45 path likewise (scenario 3's 252 s); then whole scenario 2 (40 s) runs per
    controller, the tables sampled by numpy (before) or in C++ (after). Interleaved repeats,
    medians, CPU time of this thread (the run's wall time beside)."""
    from mobman_pin.sim import tables as _tables

    scenario, dt = get_scenario("scenario2"), 1e-3
    twins = {"reference": (scenario.joint_reference(), 5),
             "disturbance": (scenario.disturbance(), 5), "path": (get_scenario("scenario3").path(),
                                                                   3)}
    stages = np.arange(3) * (0.5 * dt)

    def chunks(duration: float):
        ticks = round(duration / dt) + 1
        return [np.arange(k0, min(k0 + 2000, ticks)) * dt for k0 in range(0, ticks, 2000)]

    def numpy_way(piece: str, ts: np.ndarray) -> None:
        source = twins[piece][0]
        if piece == "disturbance":
            _tables.sampled_disturbance(source, (ts[:, None] + stages).reshape(-1), 5)
        else:
            np.stack(source.sample(ts)[:3 if piece == "reference" else 2], axis=1)

    def cpp_way(piece: str, ts: np.ndarray, twin) -> None:
        if piece == "disturbance":
            _tables._finite_table(twins[piece][0], _compiled.sample(
                twin, (ts[:, None] + stages).reshape(-1)), 5)
        else:
            _compiled.sample(twin, ts)

    print("\nsampling the loop's tables, per tick       numpy [µs]   C++ [µs]   ratio")
    for piece, (source, size) in twins.items():
        twin = _compiled.sampler(source, size)
        times = chunks(252.0 if piece == "path" else 40.0)
        spent: dict[str, list[float]] = {"numpy": [], "C++": []}
        for _ in range(repeats):
            for way in spent:
                start = time.thread_time()
                for ts in times:
                    numpy_way(piece, ts) if way == "numpy" else cpp_way(piece, ts, twin)
                spent[way].append((time.thread_time() - start) / sum(t.size for t in times))
        us = {way: statistics.median(v) * 1e6 for way, v in spent.items()}
        label = {"reference": "Bézier reference (scen. 2, 15 moves)",
                 "disturbance": "disturbance eqs 36-40, 3 stages",
                 "path": "path eq 45 (scen. 3)"}[piece]
        print(f"  {label:<40} {us['numpy']:9.3f}  {us['C++']:9.3f}  {us['numpy'] / us['C++']:6.1f}")
    print("\nscenario 2 (40 s), compiled engine   numpy tables: CPU [s] wall [s]   C++ tables: "
          "CPU [s] wall [s]   saved CPU")
    for ctrl in CONTROLLERS:
        cpu: dict[bool, list[float]] = {True: [], False: []}
        wall: dict[bool, list[float]] = {True: [], False: []}
        for _ in range(max(3, repeats // 2)):
            for cpp in (False, True):
                _tables.COMPILED_SAMPLING = cpp
                try:
                    start = time.thread_time()
                    result = run_scenario("scenario2", controller=ctrl)
                    cpu[cpp].append(time.thread_time() - start)
                finally:
                    _tables.COMPILED_SAMPLING = True
                wall[cpp].append(result.wall_time_s)
        c = {k: statistics.median(v) for k, v in cpu.items()}
        w = {k: statistics.median(v) for k, v in wall.items()}
        print(f"  {ctrl:<8} {'':26} {c[False]:8.3f} {w[False]:8.3f}  {'':11} {c[True]:8.3f} "
              f"{w[True]:8.3f}   {(c[False] - c[True]) * 1e3:6.1f} ms "
              f"({(1 - c[True] / c[False]) * 100:4.1f} %)")


#: The realism options timed by :func:`realism` (scenario 2, gpi, 20 s).
REALISM_OPTIONS = {
    "plain": {},
    "Sensing(delay=1)": {"sensing": Sensing(delay=1)},
    "Actuation(lag=0.005)": {"actuation": Actuation(lag=0.005)},
    'Sensing(base="odometry")': {"sensing": Sensing(base="odometry")},
    'Actuation(motor_limits="urdf")': {"actuation": Actuation(motor_limits="urdf")},
    "all four": {"sensing": Sensing(delay=1, base="odometry"),
                 "actuation": Actuation(lag=0.005, motor_limits="urdf")},
}


def realism(repeats: int = 7, duration: float = 20.0) -> None:
    """Scenario 2, gpi, 20 s: the plain run beside each realism option and all four together,
    in the compiled tick (the realism's C++ twins, ``cpp/realism.hpp``) and on the route they
    took before it (the compiled controller called tick by tick, the realism in Python around
    the compiled plant: ``sim/loop/realism.py``), best of ``repeats`` CPU times of this thread
    (the run's, set-up included: a loaded machine disturbs it far less than wall time),
    interleaved, in this one process."""
    from mobman_pin.sim.loop import driver

    plan = driver.make_plan

    def before(*args, **kwargs):  # the plan as it was: the realism in Python
        decided = plan(*args, **kwargs)
        if decided.realism and decided.loop == "compiled":
            return dataclasses.replace(decided, engine="hybrid", loop="realism")
        return decided

    best: dict[tuple[str, str], float] = {}
    for _ in range(repeats):
        for label, options in REALISM_OPTIONS.items():
            for route in ("compiled tick", "realism in Python"):
                if route == "realism in Python" and not options:
                    continue
                driver.make_plan = before if route == "realism in Python" else plan
                start = time.thread_time()
                try:
                    run_scenario("scenario2", controller="gpi", duration=duration,
                                 progress=False, **options)
                finally:
                    driver.make_plan = plan
                key = (label, route)
                best[key] = min(best.get(key, np.inf), time.thread_time() - start)
    plain = best["plain", "compiled tick"]
    print(f"\nrealism options, scenario 2, gpi, {duration:g} s (best of {repeats} CPU times)")
    print("option                            compiled tick [s]  x plain  x real   "
          "realism in Python [s]  x plain")
    for label in REALISM_OPTIONS:
        fast = best[label, "compiled tick"]
        slow = best.get((label, "realism in Python"))
        tail = "" if slow is None else f"   {slow:14.3f}  {slow / plain:7.1f}"
        print(f"  {label:<31} {fast:15.3f}  {fast / plain:7.2f}  {duration / fast:6.0f}{tail}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--python", action="store_true", help="also time the python engine")
    parser.add_argument("--hybrid", action="store_true", help="time a user's controller")
    parser.add_argument("--sweep-runs", type=int, default=40,
                        help="runs of the sweep timing (x 3 controllers; 0: none)")
    parser.add_argument("--no-scenarios", action="store_true", help="skip the full-length runs")
    parser.add_argument("--robots", action="store_true", help="scenario 3 on every robot")
    parser.add_argument("--samplers", action="store_true",
                        help="only the tables sampled by numpy against their C++ twins")
    parser.add_argument("--routes", action="store_true",
                        help="only the generated against the Pinocchio reduced dynamics")
    parser.add_argument("--no-contact", action="store_true",
                        help="skip the contact plant's table (bench_contact.py)")
    parser.add_argument("--model", action="store_true",
                        help="only the model API against raw Pinocchio (bench_model.py)")
    parser.add_argument("--realism", action="store_true",
                        help="only the realism options beside the plain run")
    args = parser.parse_args()
    if args.model:
        model_api()
        return
    _compiled.require()
    if args.realism:
        realism()
        return
    if args.samplers:
        samplers()
        return
    routes()
    if args.routes:
        return
    model_api()
    pieces()
    samplers()
    if not args.no_contact:
        from bench_contact import contact  # this folder: the contact plant beside the reduced

        contact(repeats=1)
    simulator_step()
    realism()
    if not args.no_scenarios:
        scenarios(["compiled", "python"] if args.python else ["compiled"])
    if args.robots:
        robots()
    if args.hybrid:
        hybrid()
    if args.sweep_runs:
        sweep(args.sweep_runs)


if __name__ == "__main__":
    main()
