"""User controllers everywhere: ``module:Class`` and ``path/to/file.py:Class`` specs, factories
and instances in sweep(), each way a spec can be wrong as one line naming it, and the file's
digest in the sweep's identity (mobman_pin.sim.user_controllers)."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.cli import main
from mobman_pin.controllers import ControlOutput
from mobman_pin.errors import ParameterError
from mobman_pin.robot.params import load_params
from mobman_pin.scenarios.paper import perturb_params
from mobman_pin.sim import user_controllers as uc
from mobman_pin.sim.code_digest import code_digest
from mobman_pin.sim.run import run_scenario
from mobman_pin.sweep import draw_disturbance, sweep

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "03_custom_controller.py"
#: 10.2 s: scenario 2's disturbances of the linear axis and q1 start at 10 s.
SMALL = {"runs": 2, "uncertainty": 0.3, "seed": 4, "noise_std": 1e-4, "duration": 10.2}

CONTROLLER_FILE = '''
import numpy as np
import mobman_pin as mm
from mobman_pin.controllers import ControlOutput


class Damped(mm.Controller):
    """tau = kp (p* - p) + kd (dp* - v) + G_bar(q), on the nominal model it is given."""

    name = "damped"
    measures_velocity = True

    def __init__(self, robot, *, kp=60.0, kd=6.0):
        self.robot, self.kp, self.kd = robot, kp, kd

    def compute(self, t, m, r):
        gravity = self.robot.reduced_dynamics(m.q, np.zeros(self.robot.nv)).G
        return ControlOutput(self.kp * (r.p - m.p) + self.kd * (r.dp - m.v) + gravity)


class NotAController:
    pass


class Refuses(mm.Controller):
    def __init__(self, *, kp=1.0):
        raise ValueError("kp must be a list")

    def compute(self, t, m, r):
        return ControlOutput(np.zeros(5))


class Fails(mm.Controller):
    name = "fails"

    def compute(self, t, m, r):
        return ControlOutput(np.zeros(5) / 0.0 if t < 0 else 1 / (t - t))
'''


class Stateful(mm.Controller):
    """A PD that counts its ticks: a run that reused another's instance would differ."""

    name = "stateful"
    measures_velocity = True

    def __init__(self, *, kp: float = 50.0, kd: float = 5.0):
        self.kp, self.kd, self.ticks = kp, kd, 0  # [N/m, N m/rad], [N s/m, N m s/rad]

    def compute(self, t, m, r):
        self.ticks += 1
        boost = 1.0 + min(self.ticks, 1000) / 1000  # kp ramps up over the first second
        return ControlOutput(boost * self.kp * (r.p - m.p) + self.kd * (r.dp - m.v))


@pytest.fixture()
def controller_file(tmp_path: Path) -> Path:
    path = tmp_path / "my_controllers.py"
    path.write_text(CONTROLLER_FILE)
    return path


def _by_hand(row: dict, controller) -> mm.Result:
    """The run a row of the paper's robot says ran: the drawn plant, disturbance and noise."""
    return run_scenario("scenario2", controller=controller, seed=row["noise_seed"],
                        duration=SMALL["duration"], plant=perturb_params(
                            load_params("table2"), SMALL["uncertainty"], row["plant_seed"]),
                        disturbance=draw_disturbance(row["disturbance_seed"],
                                                     SMALL["uncertainty"]),
                        sensing=mm.Sensing(noise_std=SMALL["noise_std"]))


def test_a_sweep_of_user_controllers_equals_runs_by_hand_and_a_changed_file_is_another_sweep(
        controller_file, tmp_path):
    """A spec with TOML arguments (built with the nominal robot) and a factory (a fresh
    instance per run, shipped to the workers): each row is the hand-built run of its draw; the
    rows record name, file digest and arguments; the file changed, the folder is refused."""
    spec = f"{controller_file}:Damped"
    args = tmp_path / "args.toml"
    args.write_text("[Damped]\nkp = 80.0\nkd = 8.0\n")
    out = tmp_path / "sweep"
    result = sweep("scenario2", controllers=[spec, functools.partial(Stateful, kp=40.0)],
                   controller_args=args, out_dir=out, workers=2, plots=False, **SMALL)
    assert result.failed == () and result.controllers == ("damped", "stateful")
    rows = {(row["run"], row["controller"]): row for row in result.rows}
    assert len(rows) == 4 and not any(row["diverged"] for row in rows.values())
    digest = code_digest(controller_file)
    damped = rows[1, "damped"]
    assert (damped["controller_spec"], damped["controller_digest"], damped["controller_args"]) \
        == (spec, digest, '{"kd":8.0,"kp":80.0}')
    assert rows[1, "stateful"]["controller_args"] == '{"kp":40.0}'
    module_class = uc.load_class(spec)[0]
    robot = mm.load_robot("table2")
    for run, name in ((1, "damped"), (0, "stateful"), (1, "stateful")):  # a fresh one per run
        controller = (module_class(robot, kp=80.0, kd=8.0) if name == "damped"
                      else Stateful(kp=40.0))
        by_hand = _by_hand(rows[run, name], controller)
        assert by_hand.engine == "hybrid" and np.abs(by_hand.tau_d[-1]).max() > 0
        for axis in ("linear", "angular", "q1", "q2", "q3"):
            for kind in ("rms", "max", "effort"):
                measured = by_hand.metrics()["axes"][axis]["effort_rms" if kind == "effort"
                                                           else kind]
                assert measured == pytest.approx(rows[run, name][f"{kind}_{axis}"], rel=1e-12,
                                                 abs=1e-300)
    stored = json.loads((out / "sweep.json").read_text())["controllers"]
    assert stored["damped"]["digest"] == digest and stored["stateful"]["kind"] == "factory"

    again = sweep("scenario2", controllers=[spec], controller_args=args, out_dir=out,
                  workers=2, plots=False, **SMALL)  # resumable: nothing to compute
    assert again.ran == 0 and again.skipped == 2, again.rejected

    controller_file.write_text(CONTROLLER_FILE.replace("kp=60.0", "kp=61.0"))
    assert uc.user_controller(spec).digest != digest
    with pytest.raises(ParameterError, match=r"controller = .*Damped.* changed"):
        sweep("scenario2", controllers=[spec], controller_args=args, out_dir=out, workers=2,
              plots=False, **SMALL)
    other = tmp_path / "other_args.toml"
    other.write_text("[Damped]\nkp = 90.0\n")
    controller_file.write_text(CONTROLLER_FILE)
    with pytest.raises(ParameterError, match=r"controller damped: args"):
        sweep("scenario2", controllers=[spec], controller_args=other, out_dir=out, workers=2,
              plots=False, **SMALL)


@pytest.mark.parametrize("spec, names", [
    ("missing.py:Damped", ["missing.py", "no readable file"]),
    ("FILE:Nope", ["Nope", "has no class Nope", "it defines Damped, Fails, Refuses"]),
    ("FILE:NotAController", ["NotAController", "does not derive from mobman_pin.Controller"]),
    ("FILE:Refuses", ["Refuses(kp=2.0) raised ValueError: kp must be a list"]),
    ("FILE:Fails", ["Fails.compute raised ZeroDivisionError", "my_controllers.py, line"]),
    ("no_such_module_xyz:Damped", ["no module named no_such_module_xyz"]),
], ids=["missing-file", "no-such-class", "not-a-controller", "constructor-raises",
        "compute-raises", "missing-module"])
def test_a_bad_spec_is_one_line_naming_it(spec, names, controller_file, tmp_path, capsys):
    spec = spec.replace("FILE", str(controller_file))
    args = tmp_path / "args.toml"
    args.write_text("[Refuses]\nkp = 2.0\n")
    given = ["--controller-args", str(args)] if spec.endswith(":Refuses") else []
    status = main(["run", "scenario1", "--controller", spec, *given,
                   "--duration", "0.05", "--no-plot", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    raised = spec.endswith((":Refuses", ":Fails"))  # the user's code raised: exit status 4
    assert status == (4 if raised else 2) and err.count("\n") == 1 \
        and err.startswith("mobman: error: ")
    for name in names:
        assert name in err
    assert spec.rpartition(":")[2] in err


def test_a_spec_loads_from_a_file_path_and_from_a_module_name(controller_file, monkeypatch):
    from_file, source, digest = uc.load_class(f"{controller_file}:Damped")
    assert from_file.__name__ == "Damped" and source == str(controller_file)
    assert digest == code_digest(controller_file)
    assert uc.load_class(f"{controller_file}:Damped")[0] is from_file  # loaded once per content
    monkeypatch.syspath_prepend(str(controller_file.parent))
    from_module, source, digest_m = uc.load_class("my_controllers:Damped")
    assert source == "my_controllers" and digest_m == digest
    robot = mm.load_robot("table2")
    user = uc.user_controller("my_controllers:Damped", {"kp": 70.0}, robot=robot)
    built = user.build(robot)
    assert isinstance(built, from_module) and built.kp == 70.0 and built.robot is robot
    plain = uc.user_controller(f"{EXAMPLE}:JointPD", {"kd": 3.0})  # no robot argument
    assert plain.name == "joint-pd" and plain.build(robot).kd == 3.0
    with pytest.raises(ParameterError, match="module:Class or path/to/file.py:Class"):
        uc.parse_spec("no_class_here:")


def test_a_user_controller_runs_from_the_command_line_beside_the_built_ins(tmp_path, capsys):
    out = tmp_path / "compare"
    status = main(["compare", "scenario1", "--controllers", f"pd,{EXAMPLE}:JointPD",
                   "--duration", "0.1", "--no-plot", "--out", str(out)])
    assert status == 0 and (out / "joint-pd").is_dir() and (out / "pd").is_dir()
    table = capsys.readouterr().out
    assert "joint-pd" in table and "pd " in table


def test_a_changed_file_changes_the_digest_and_loads_as_new_code(controller_file):
    first = uc.user_controller(f"{controller_file}:Damped")
    controller_file.write_text(CONTROLLER_FILE.replace("kp=60.0", "kp=65.0"))
    second = uc.user_controller(f"{controller_file}:Damped")
    assert first.digest != second.digest and first != second
    assert second.build(mm.load_robot("table2")).kp == 65.0
    with pytest.raises(ParameterError, match="changed"):
        first.build(mm.load_robot("table2"))


def test_an_instance_gives_each_run_a_fresh_copy():
    instance = Stateful()
    user = uc.user_controller(instance, robot=mm.load_robot("table2"))
    a, b = user.build(None), user.build(None)
    assert a is not instance and b is not a and a.ticks == 0 and user.name == "stateful"
    with pytest.raises(ParameterError, match="none for a Controller instance"):
        uc.user_controller(instance, {"kp": 1.0})


def test_an_instance_of_a_class_from_a_file_crosses_to_a_process_that_never_loaded_it(
        controller_file):
    """Dask pickles task arguments with plain pickle first: the factory travels as cloudpickle
    bytes, the file's class by value, so a worker needs neither the file nor its module."""
    import pickle
    import subprocess
    import sys

    cls = uc.load_class(f"{controller_file}:Damped")[0]
    user = uc.user_controller(cls(mm.load_robot("table2"), kp=70.0))
    assert user.spec == f"{controller_file}:Damped" and user.kind == "factory"
    blob = pickle.dumps(user)
    controller_file.unlink()  # the other process cannot load it
    check = ("import pickle, sys; user = pickle.loads(sys.stdin.buffer.read()); "
             "built = user.build(None); print(type(built).__name__, built.kp)")
    out = subprocess.run([sys.executable, "-c", check], input=blob, capture_output=True,
                         check=True, timeout=120).stdout.decode().split()
    assert out == ["Damped", "70.0"]


@pytest.mark.parametrize("command", ["run", "sweep", "bench"])
def test_arguments_for_no_given_controller_are_one_line(command, controller_file, tmp_path,
                                                        capsys):
    """A --controller-args table that names no controller given as module:Class (a built-in,
    a misspelt class) was silently ignored; now one line naming the table."""
    args = tmp_path / "args.toml"
    args.write_text("[Dampd]\nkp = 2.0\n")
    out = str(tmp_path / "out")
    given = {"run": ["run", "scenario1", "--controller", f"{controller_file}:Damped",
                     "--duration", "0.05", "--no-plot", "--out", out],
             "sweep": ["sweep", "scenario1", "--runs", "1", "--controllers",
                       f"{controller_file}:Damped", "--out", out],
             "bench": ["bench", "--controller", f"{controller_file}:Damped", "--out", out]}
    status = main(given[command] + ["--controller-args", str(args)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "controller-args = '[Dampd]'" in err
    assert "Damped" in err and not (tmp_path / "out").exists()
    builtin = main(["run", "scenario1", "--controller", "pd", "--controller-args", str(args),
                    "--duration", "0.05", "--no-plot", "--out", out])
    assert builtin == 2 and "the built-in controllers take --gains" in capsys.readouterr().err
