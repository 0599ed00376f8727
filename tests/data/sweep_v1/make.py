"""Writes this folder's fixtures (run once, with the code of their time): python make.py OUT."""
import json, sys
from pathlib import Path
from mobman_pin.sweep.settings import SweepSettings
from mobman_pin.sweep.rows import run_one
from mobman_pin.sweep import sweep
out = Path(sys.argv[1]); out.mkdir(parents=True, exist_ok=True)
cases = {
 "plain": dict(seed=3, uncertainty=0.3, duration=0.3, noise_std=0.01),
 "realism": dict(seed=3, uncertainty=0.2, duration=0.3, dt=2e-3, engine="python", delay=2, sensing="odometry",
                 actuator_lag=0.01, motor_limits={"torque": {"wheels": 20.0}, "speed": {"q1": float("inf")}} ),
 "contact": dict(seed=1, uncertainty=0.2, duration=0.2, friction=0.7, wheel_top_speed=30.0, delay=1),
}
from mobman_pin.sim.options import MotorLimits
record = {}
for name, kw in cases.items():
    if "motor_limits" in kw: kw = {**kw, "motor_limits": MotorLimits(**kw["motor_limits"])}
    s = SweepSettings.for_scenario("scenario2", **kw)
    rows = {c: run_one(s, 1, c)[0] for c in ("pd", "gpi")}
    record[name] = {"settings": s.to_dict(), "digest": s.digest(), "rows": rows}
(out / "rows.json").write_text(json.dumps(record, indent=1, sort_keys=True, default=lambda o: None if o != o else repr(o)))
# a whole folder written by sweep()
sweep("scenario2", controllers="pd", runs=2, seed=5, uncertainty=0.2, duration=0.2, delay=1, actuator_lag=0.01, sensing="odometry",
      out_dir=out / "folder", plots=False)
