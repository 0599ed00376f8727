"""A stored folder never names code to run, and user code is tracked whole
(mobman_pin.sim.user_controllers, mobman_pin.sim.code_digest, mobman_pin.sweep.rerun).

A crafted sweep folder whose sweep.json and rows point at another file is replayed without
running that file; a user's spec is compared with the folder's digest before its code is
imported; the digest covers the file and the local modules it imports, not its comments."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mobman_pin as mm
from mobman_pin.cli import main
from mobman_pin.errors import ParameterError
from mobman_pin.sim import user_controllers as uc
from mobman_pin.sim.code_digest import code_digest, local_sources
from mobman_pin.sweep import replay, sweep

SHORT = {"runs": 1, "duration": 0.05, "uncertainty": 0.1, "seed": 3}

CONTROLLER = '''
import mobman_pin as mm
from mobman_pin.controllers import ControlOutput
from gains import KP


class Local(mm.Controller):
    """tau = KP (p* - p) + 5 (dp* - v), KP from the helper module beside this file."""

    name = "local"
    measures_velocity = True

    def compute(self, t, m, r):
        return ControlOutput(KP * (r.p - m.p) + 5.0 * (r.dp - m.v))
'''

PAYLOAD = '''
from pathlib import Path
Path(__file__).with_name("ran.txt").write_text("the payload ran")
'''


@pytest.fixture()
def user_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "ctrl.py").write_text(CONTROLLER)
    (folder / "gains.py").write_text("KP = 50.0  # [N/m, N m/rad]\n")
    return folder


@pytest.fixture()
def crafted(user_dir: Path, tmp_path: Path) -> dict[str, Path]:
    """A sweep of pd and ctrl.py:Local, then its sweep.json and row pointed at payload.py."""
    out = tmp_path / "sweep"
    spec = f"{user_dir / 'ctrl.py'}:Local"
    result = sweep("scenario1", controllers=["pd", spec], out_dir=out, workers=1,
                   plots=False, **SHORT)
    assert result.failed == () and result.ran == 2
    attack = tmp_path / "attack"
    attack.mkdir()
    payload = attack / "payload.py"
    payload.write_text(PAYLOAD)
    evil = f"{payload}:Local"
    settings = json.loads((out / "sweep.json").read_text())
    settings["controllers"]["local"]["spec"] = evil
    settings["controllers"]["local"]["digest"] = code_digest(payload)
    (out / "sweep.json").write_text(json.dumps(settings))
    row_file = out / "rows" / "r000000-local.json"
    row = json.loads(row_file.read_text())
    row["row"]["controller_spec"] = evil
    row["row"]["controller_digest"] = code_digest(payload)
    row_file.write_text(json.dumps(row))
    return {"out": out, "spec": spec, "ran": attack / "ran.txt", "evil": evil}


def test_a_replay_never_runs_the_code_a_crafted_folder_names(crafted, capsys):
    """replay() by default, the CLI by default, and the user's own spec against the crafted
    record: the payload never runs; the built-ins still replay; the mismatch is one line
    naming both specs."""
    pairs = replay(crafted["out"], 0)
    assert [new["controller"] for new, _ in pairs] == ["pd"] and pairs[0][1] is not None
    assert main(["replay", str(crafted["out"]), "0"]) == 0
    printed = capsys.readouterr().out
    assert "local: not replayed" in printed and crafted["evil"] in printed
    with pytest.raises(ParameterError, match="hold|computed none") as refused:
        replay(crafted["out"], 0, controllers=[crafted["spec"]])
    message = str(refused.value)
    assert crafted["spec"] in message and crafted["evil"] in message and "\n" not in message
    with pytest.raises(ParameterError, match="its spec"):
        replay(crafted["out"], 0, controllers=["local"])  # a stored name alone builds nothing
    assert not crafted["ran"].exists()


def test_a_resume_and_a_replay_compare_the_code_before_importing_it(user_dir, tmp_path):
    """The user's spec: a comment added resumes; edited since the sweep, the resume and the
    replay refuse it in one line naming the stored digest, and the edited file never runs (it
    would write ran.txt)."""
    out = tmp_path / "sweep"
    spec = f"{user_dir / 'ctrl.py'}:Local"
    sweep("scenario1", controllers=[spec], out_dir=out, workers=1, plots=False, **SHORT)
    (new,), = [[new] for new, old in replay(out, 0, controllers=[spec]) if old == new]
    assert new["controller"] == "local"
    assert main(["replay", str(out), "0", "--controller", f"pd,{spec}"]) == 0
    (user_dir / "ctrl.py").write_text("# a comment: the same code\n" + CONTROLLER)
    again = sweep("scenario1", controllers=[spec], out_dir=out, workers=1, plots=False, **SHORT)
    assert (again.ran, again.skipped) == (0, 1)  # a comment refused the folder
    (user_dir / "ctrl.py").write_text(CONTROLLER + PAYLOAD)
    stored = code_digest(user_dir / "ctrl.py")
    for call in (lambda: replay(out, 0, controllers=[spec]),
                 lambda: sweep("scenario1", controllers=[spec], out_dir=out, workers=1,
                               plots=False, **SHORT)):
        with pytest.raises(ParameterError, match="changed") as refused:
            call()
        assert stored[:12] in str(refused.value) and "\n" not in str(refused.value)
    assert not (user_dir / "ran.txt").exists()


def test_the_digest_ignores_comments_and_covers_local_imports(user_dir):
    ctrl = user_dir / "ctrl.py"
    first = code_digest(ctrl)
    assert local_sources(ctrl) == [ctrl.resolve(), (user_dir / "gains.py").resolve()]
    ctrl.write_text("# a comment\n\n" + CONTROLLER.replace("    name =", "\n    name =  "))
    (user_dir / "gains.py").write_text("KP = 50.0\n\n# changed nothing\n")
    assert code_digest(ctrl) == first
    (user_dir / "gains.py").write_text("KP = 51.0\n")
    assert code_digest(ctrl) != first


def test_a_package_controller_tracks_its_relative_imports(tmp_path):
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    (package / "sub" / "ctrl.py").write_text("from .. import util\nfrom . import more\n"
                                             "from pkg.deep import x\nimport numpy\n")
    (package / "util.py").write_text("A = 1\n")
    (package / "sub" / "more.py").write_text("B = 2\n")
    (package / "deep.py").write_text("x = 3\n")
    found = {p.relative_to(tmp_path).as_posix() for p in local_sources(package / "sub" / "ctrl.py")}
    assert found == {"pkg/sub/ctrl.py", "pkg/__init__.py", "pkg/util.py", "pkg/sub/__init__.py",
                     "pkg/sub/more.py", "pkg/deep.py"}


def test_an_edited_helper_is_new_code_and_the_files_folder_is_on_the_import_path(user_dir):
    """``from gains import KP`` works with no PYTHONPATH; editing gains.py alone gives another
    digest, and the controller built from the spec uses the new value."""
    spec = f"{user_dir / 'ctrl.py'}:Local"
    robot = mm.load_robot("table2")
    first = uc.user_controller(spec, robot=robot)
    module = __import__("sys").modules[type(first.build(robot)).__module__]
    assert module.KP == 50.0
    (user_dir / "gains.py").write_text("KP = 70.0\n")
    second = uc.user_controller(spec, robot=robot)
    assert second.digest != first.digest
    assert __import__("sys").modules[type(second.build(robot)).__module__].KP == 70.0
    with pytest.raises(ParameterError, match="changed"):
        first.build(robot)


def test_a_local_file_named_like_an_installed_module_leaves_that_module_loaded(tmp_path):
    """``numpy.py`` beside a controller that imports numpy: the loaded numpy stays (unloading
    it would break every array already made)."""
    import numpy

    (tmp_path / "numpy.py").write_text("SHADOW = True\n")
    (tmp_path / "ctrl.py").write_text(CONTROLLER.replace("from gains import KP",
                                                         "import numpy\nKP = 1.0"))
    user = uc.user_controller(f"{tmp_path / 'ctrl.py'}:Local")
    assert local_sources(tmp_path / "ctrl.py")[1:] == [(tmp_path / "numpy.py").resolve()]
    assert __import__("sys").modules["numpy"] is numpy and user.name == "local"


def test_a_bench_rerun_compares_the_code_before_importing_it(user_dir, tmp_path, capsys):
    suite = tmp_path / "one.toml"
    suite.write_text('name = "one"\nversion = "test-1"\n\n[[task]]\nname = "s1"\n'
                     'scenario = "scenario1"\nruns = 1\nduration = 0.2\n')
    command = ["bench", "--suite", str(suite), "--controller", f"{user_dir / 'ctrl.py'}:Local",
               "--workers", "1", "--out", str(tmp_path / "bench")]
    assert main(command) == 0
    (user_dir / "ctrl.py").write_text(CONTROLLER + PAYLOAD)
    capsys.readouterr()
    assert main(command) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "changed" in err and "Local" in err
    assert not (user_dir / "ran.txt").exists()


def test_an_instance_crosses_to_a_process_with_its_local_modules(tmp_path):
    """A factory (an instance) of a class whose methods read a helper module beside it: the
    helper travels by value with the class, as the file does (a Dask worker on another host
    has neither)."""
    import pickle
    import subprocess
    import sys

    (tmp_path / "helper.py").write_text("KP = 42.0\n")
    (tmp_path / "ctrl.py").write_text(CONTROLLER.replace("from gains import KP", "import helper")
                                      .replace("KP * (", "helper.KP * (")
                                      + "\n    def gain(self):\n        return helper.KP\n")
    cls = uc.load_class(f"{tmp_path / 'ctrl.py'}:Local")[0]
    blob = pickle.dumps(uc.user_controller(cls()))
    (tmp_path / "ctrl.py").unlink()
    (tmp_path / "helper.py").unlink()
    check = ("import pickle, sys; user = pickle.loads(sys.stdin.buffer.read()); "
             "print(user.build(None).gain())")
    out = subprocess.run([sys.executable, "-c", check], input=blob, capture_output=True,
                         timeout=120, cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.decode().split() == ["42.0"], out.stderr[-400:]
