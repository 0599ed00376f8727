"""What tracking a user controller's code costs each run: its digest (the syntax trees of the
file and the local modules it imports, :mod:`mobman_pin.sim.code_digest`) beside the SHA-256 of
the file's bytes it replaced, and a whole build (digest, then the class from the loaded module,
then an instance), as a sweep's worker pays them once per run.

    python benchmarks/bench_code_digest.py

CPU time of this thread (the machine is shared), medians of interleaved repeats; the load
average is printed with the table.
"""

from __future__ import annotations

import hashlib
import os
import statistics
import time
from pathlib import Path

from mobman_pin.robot.registry import load_robot
from mobman_pin.sim import user_controllers as uc
from mobman_pin.sim.code_digest import code_digest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "03_custom_controller.py"
REPEATS, CALLS = 15, 20


def _per_call(f) -> float:
    """CPU time of one call of f [ms]."""
    start = time.thread_time()
    for _ in range(CALLS):
        f()
    return (time.thread_time() - start) / CALLS * 1e3


def main() -> None:
    robot = load_robot("table2")
    user = uc.user_controller(f"{EXAMPLE}:JointPD", robot=robot)
    cases = {"SHA-256 of the file's bytes": lambda: hashlib.sha256(EXAMPLE.read_bytes()),
             "code digest (syntax trees)": lambda: code_digest(EXAMPLE),
             "build (digest + class + instance)": lambda: user.build(robot)}
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(REPEATS):
        for name, f in cases.items():
            times[name].append(_per_call(f))
    print(f"load average {os.getloadavg()[0]:.2f}; {EXAMPLE.name} ({EXAMPLE.stat().st_size} "
          "bytes, no local imports)")
    print("| what | ms per run |\n|---|---|")
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.3f} |")


if __name__ == "__main__":
    main()
