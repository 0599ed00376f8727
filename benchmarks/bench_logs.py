"""Speed and size of runs as ROS 2 bags, and of the identification.

    python benchmarks/bench_logs.py

A 20 s scenario 2 run on the paper's robot (recorded every 10 ms: 2 001 samples, the contact
plant's samples too for the contact run): the MCAP file's size, writing it
(:func:`~mobman_pin.logs.writer.write_bag`) and reading it back (``Result.from_bag``); then a
20 s ``mobman excite`` log (recorded every 1 ms tick) identified on the reduced plant. CPU
time of this process (the machine is shared), best of three; the load average is printed.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import mobman_pin as mm
from mobman_pin.identify import excite, identify
from mobman_pin.logs import write_bag
from mobman_pin.scenarios.carry_over import perturb_robot
from mobman_pin.sim.contact import ContactPlant


def _best(call, repeats: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        start = time.process_time()
        out = call()
        best = min(best, time.process_time() - start)
    return best, out


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as folder:
        for label, plant in (("reduced", None), ("contact", ContactPlant())):
            run = mm.run_scenario("scenario2", controller="pd", duration=20.0, plant=plant,
                                  progress=False)
            path = Path(folder) / f"{label}.mcap"
            write, _ = _best(lambda: write_bag(run, path, overwrite=True))
            read, _ = _best(lambda: mm.Result.from_bag(path))
            print(f"{label:8s} {len(run.t)} samples: {path.stat().st_size / 1e6:.2f} MB, write "
                  f"{write:.2f} s, read {read:.2f} s")
    robot = mm.load_robot("table2")
    log = excite(robot, plant=perturb_robot(robot, 0.2, 7), duration=20.0, progress=False)
    seconds, _ = _best(lambda: identify(log, robot), repeats=1)
    print(f"identify {len(log.t)} samples (20 s at 1 ms), reduced plant: {seconds:.2f} s")


if __name__ == "__main__":
    main()
