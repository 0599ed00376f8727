"""Writes this folder's fixtures, run once with the flat-keyword sweep code of their time
(``python make.py OUT``): OUT/rows.json and OUT/folder."""

import json
import sys
from pathlib import Path

from mobman_pin.sim.options import MotorLimits
from mobman_pin.sweep import sweep
from mobman_pin.sweep.rows import run_one
from mobman_pin.sweep.settings import SweepSettings

CASES = {
    "plain": dict(seed=3, uncertainty=0.3, duration=0.3, noise_std=0.01),
    "realism": dict(seed=3, uncertainty=0.2, duration=0.3, dt=2e-3, engine="python", delay=2,
                    sensing="odometry", actuator_lag=0.01,
                    motor_limits=MotorLimits(torque={"wheels": 20.0},
                                             speed={"q1": float("inf")})),
    "contact": dict(seed=1, uncertainty=0.2, duration=0.2, friction=0.7, wheel_top_speed=30.0,
                    delay=1),
}


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    record = {}
    for name, keywords in CASES.items():
        settings = SweepSettings.for_scenario("scenario2", **keywords)
        rows = {c: run_one(settings, 1, c)[0] for c in ("pd", "gpi")}
        record[name] = {"settings": settings.to_dict(), "digest": settings.digest(),
                        "rows": rows}
    (out / "rows.json").write_text(json.dumps(record, indent=1, sort_keys=True))
    sweep("scenario2", controllers="pd", runs=2, seed=5, uncertainty=0.2, duration=0.2,
          delay=1, actuator_lag=0.01, sensing="odometry", out_dir=out / "folder", plots=False)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
