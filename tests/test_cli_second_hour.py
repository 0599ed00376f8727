"""The ``mobman`` command in a newcomer's second hour: run folders that never replace each
other, exit codes that tell failures apart, messages that name what to type, help that says
each default once."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mobman_pin import cli

ROOT = Path(__file__).resolve().parents[1]


def _subparsers() -> dict:
    parser = cli.build_parser()
    return {"mobman": parser,
            **next(a for a in parser._actions if a.dest == "command").choices}


def test_help_says_each_default_once():
    for name, parser in _subparsers().items():
        formatter = parser._get_formatter()
        for action in parser._actions:
            if not action.help:
                continue
            text = formatter._expand_help(action)
            said = re.findall(r"\bdefault\b", text, re.IGNORECASE)
            assert len(said) <= 1, f"mobman {name} {'/'.join(action.option_strings)}: {text}"


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(),
                    reason="not a git checkout")
def test_the_api_reference_folder_is_ignored_by_git():
    status = subprocess.run(["git", "check-ignore", "-q", "docs/api/index.html"], cwd=ROOT)
    assert status.returncode == 0


def _error_line(capsys, *needles: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("mobman: error: "), err
    for needle in needles:
        assert needle in err, err
    return err


def test_default_run_folders_tell_runs_apart_and_are_never_replaced(tmp_path, monkeypatch,
                                                                      capsys):
    monkeypatch.chdir(tmp_path)
    short = ["--duration", "0.2", "--no-plot"]
    assert cli.main(["run", "scenario2", "--plant", "contact", "--friction", "0.8", *short]) == 0
    table = capsys.readouterr().out
    assert "table2 contact mu=0.8" in table  # the plant, not just the robot
    contact = tmp_path / "runs" / "scenario2-bspline-table2-contact-mu0.8-T0.2"
    assert (contact / "contact.csv").is_file()
    assert cli.main(["run", "scenario2", *short]) == 0  # a reduced run: its own folder
    assert (tmp_path / "runs" / "scenario2-bspline-table2-T0.2" / "metrics.json").is_file()
    assert (contact / "contact.csv").is_file()
    before = (contact / "metrics.json").read_bytes()
    capsys.readouterr()
    assert cli.main(["run", "scenario2", "--plant", "contact", *short]) == 2  # the same run
    _error_line(capsys, str(contact.relative_to(tmp_path)), "--overwrite")
    assert (contact / "metrics.json").read_bytes() == before
    assert cli.main(["run", "scenario2", "--plant", "contact", "--overwrite", *short]) == 0
    assert cli.main(["compare", "scenario1", "--controllers", "pd", "--out", str(contact),
                     *short]) == 2
    _error_line(capsys, "--overwrite")
    assert (contact / "contact.csv").is_file()


def test_demo_replaces_its_own_folder_saying_so(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "_compare", lambda *args: [])
    monkeypatch.chdir(tmp_path)
    assert cli.main(["demo"]) == 0
    assert "replacing" not in capsys.readouterr().out
    assert cli.main(["demo"]) == 0
    assert f"replacing the earlier demo in {Path('runs') / 'demo'}" in capsys.readouterr().out


_BUGGY = '''
from mobman_pin import Controller


class Buggy(Controller):
    name = "buggy"

    def compute(self, t, measurement, reference):
        return helper(measurement)


def helper(measurement):
    return 1 / 0
'''


def test_exit_statuses_tell_bad_input_divergence_and_user_bugs_apart(tmp_path, capsys):
    short = ["--duration", "0.05", "--no-plot"]
    assert cli.main(["run", "scenario9", *short]) == 2
    _error_line(capsys, "scenario")
    assert cli.main(["run", "scenario2", "--controller", "gpi", "--plant", "table3",
                     "--out", str(tmp_path / "div"), "--no-plot"]) == 3
    assert "diverged" in capsys.readouterr().err
    (tmp_path / "buggy.py").write_text(_BUGGY)
    spec = f"{tmp_path / 'buggy.py'}:Buggy"
    assert cli.main(["run", "scenario1", "--controller", spec, "--out",
                     str(tmp_path / "bug"), *short]) == 4
    _error_line(capsys, "ZeroDivisionError", "buggy.py, line 13")
    (tmp_path / "bad_import.py").write_text("raise RuntimeError('at import')\n")
    assert cli.main(["run", "scenario1", "--controller", f"{tmp_path / 'bad_import.py'}:X",
                     "--out", str(tmp_path / "bug2"), *short]) == 4
    _error_line(capsys, "RuntimeError: at import")


@pytest.mark.parametrize("how", ["flag", "flag-first", "environment"])
def test_debug_prints_the_traceback_of_ones_own_bug(how, tmp_path, capsys, monkeypatch):
    (tmp_path / "buggy.py").write_text(_BUGGY)
    argv = ["run", "scenario1", "--controller", f"{tmp_path / 'buggy.py'}:Buggy",
            "--duration", "0.05", "--no-plot", "--out", str(tmp_path / "bug")]
    if how == "flag":
        argv.append("--debug")
    elif how == "flag-first":
        argv.insert(0, "--debug")
    else:
        monkeypatch.setenv("MOBMAN_DEBUG", "1")
    assert cli.main(argv) == 4
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err
    assert 'buggy.py", line 13, in helper' in err and "ZeroDivisionError" in err
    assert err.strip().splitlines()[-1].startswith("mobman: error: ")


def test_help_and_the_readme_list_the_exit_statuses():
    text = " ".join(cli.build_parser().format_help().split())
    for status in ("2 bad input", "3 a run diverged", "4 your code raised", "130 interrupted"):
        assert status in text, text
    row = next(line for line in (ROOT / "README.md").read_text().splitlines()
               if line.startswith("| `mobman --version`"))
    assert "--debug" in row and "MOBMAN_DEBUG=1" in row
    assert "2 bad input, 3 a run diverged, 4 your code raised, 130 Ctrl-C" in row
    assert {k for k in cli.EXIT_STATUSES if k} == {1, 2, 3, 4, 130}


@pytest.mark.parametrize("argv, needles", [
    (["run", "scenario1", "--controller", "PD"], ["did you mean pd?", "file.py:Class",
                                                  "lower case"]),
    (["compare", "scenario1", "--controllers", "pd,Bspline"], ["did you mean bspline?"]),
    (["sweep", "scenario1", "--controllers", "GPI", "--runs", "1", "--out", "{tmp}/s"],
     ["did you mean gpi?", "file.py:Class"]),
    (["run", "scenario1", "--controller", "pid"], ["one of pd, gpi, bspline", "file.py:Class"]),
])
def test_a_misspelt_controller_gets_a_hint(argv, needles, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert cli.main([*argv, "--duration", "0.05", "--no-plot"]) == 2
    _error_line(capsys, *needles)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("text, key", [
    ('urdf = "x.urdf"\narm_joint = ["a"]\nee_frame = "tool"\n', "arm_joint"),  # a description
    ('base = "table2"\nm_1 = 3.0\n', "m_1"),  # a parameter set
])
def test_a_robot_file_with_an_unknown_key_names_it_and_both_kinds(text, key, tmp_path,
                                                                   capsys):
    (tmp_path / "robot.toml").write_text(text)
    assert cli.main(["info", "--robot", str(tmp_path / "robot.toml")]) == 2
    err = _error_line(capsys, f"error: {key} = ", "(in robot.toml)")
    assert "a key of a robot description (arm_joints," in err and "ee_frame" in err
    assert "or of a parameter set (" in err and "m_p" in err


def test_the_gym_render_mode_error_names_the_viewer_command():
    from mobman_pin.envs.tracking import TrackingEnv
    from mobman_pin.errors import ParameterError

    with pytest.raises(ParameterError, match="mobman viz shows a saved run"):
        TrackingEnv("scenario1", render_mode="human")


_SELF_INTERRUPTING = '''
import os
import signal

import numpy as np
from mobman_pin import Controller, ControlOutput


class CtrlC(Controller):
    """PD on every axis; presses Ctrl-C at each time of PRESSES [s]."""

    name = "ctrlc"
    measures_velocity = True
    PRESSES = (0.5,)

    def compute(self, t, measurement, reference):
        if any(abs(t - when) < 1e-9 for when in self.PRESSES):
            os.kill(os.getpid(), signal.SIGINT)
        return ControlOutput(100.0 * (reference.p - measurement.p) - 20.0 * measurement.v)
'''


def test_an_interrupted_run_keeps_its_time_series_flagged(tmp_path, capsys):
    from mobman_pin.results.result import Result
    from mobman_pin.sim.loop import CHUNK_TICKS

    (tmp_path / "ctrlc.py").write_text(_SELF_INTERRUPTING)
    out = tmp_path / "run"
    assert cli.main(["run", "scenario1", "--controller", f"{tmp_path / 'ctrlc.py'}:CtrlC",
                     "--duration", "5", "--no-plot", "--out", str(out)]) == 130
    captured = capsys.readouterr()
    assert captured.err == "mobman: interrupted\n"
    assert f'is in {out} (metrics.json: "interrupted")' in captured.out
    back = Result.load(out)
    stop = (CHUNK_TICKS - 1) * 1e-3  # the end of the chunk holding t = 0.5 s
    assert back.metrics()["interrupted"] == {"t_s": pytest.approx(stop)}
    assert back.duration == pytest.approx(stop) and stop - 0.02 < back.t[-1] <= stop


def test_a_second_ctrl_c_ends_at_once_in_one_line(tmp_path):
    # the first press stops the run at the end of its chunk; the second, before, ends it
    (tmp_path / "ctrlc.py").write_text(_SELF_INTERRUPTING.replace("(0.5,)", "(0.5, 0.6)"))
    proc = subprocess.run([sys.executable, "-m", "mobman_pin.cli", "run", "scenario1",
                           "--controller", f"{tmp_path / 'ctrlc.py'}:CtrlC", "--duration", "5",
                           "--no-plot", "--out", str(tmp_path / "run")],
                          capture_output=True, text=True, timeout=300)
    assert (proc.returncode, proc.stderr) == (130, "mobman: interrupted\n")


def test_a_second_ctrl_c_in_a_sweep_ends_at_once_in_one_line():
    script = '''
import os, signal, time
from mobman_pin._interrupt import command_line_interrupts
from mobman_pin.sweep.cluster import _quiet_after_sigint
with command_line_interrupts(), _quiet_after_sigint():
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(30)
    except KeyboardInterrupt:  # the sweep stops, writing its outputs: a second Ctrl-C
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(30)
print("not reached")
'''
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert (proc.returncode, proc.stderr, proc.stdout) == (130, "mobman: interrupted\n", "")


@pytest.mark.parametrize("argv, ignored", [(["-c", "--multiprocessing-fork"], True),
                                           (["-c"], False)])
def test_a_cluster_worker_ignores_ctrl_c_from_its_first_import(argv, ignored):
    script = (f"import sys; sys.argv = {argv!r}; import signal, mobman_pin; "
              "print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "MOBMAN_CLUSTER_WORKER": "1"})
    assert proc.stdout.strip() == str(ignored), proc.stderr


def test_viz_live_takes_any_controller_spec_run_takes(tmp_path, capsys):
    import numpy as np

    from mobman_pin.results.result import Result

    example = ROOT / "examples" / "03_custom_controller.py"
    args = tmp_path / "args.toml"
    args.write_text("[JointPD]\nkp = 80.0\n")
    spec = ["--controller", f"{example}:JointPD", "--controller-args", str(args),
            "--duration", "0.3"]
    assert cli.main(["viz", "--live", "scenario1", *spec, "--speed", "100", "--port", "0",
                     "--serve-for", "0.05", str(tmp_path / "live")]) == 0
    assert cli.main(["run", "scenario1", *spec, "--no-plot", "--out",
                     str(tmp_path / "run")]) == 0
    shown, ran = Result.load(tmp_path / "live"), Result.load(tmp_path / "run")
    assert shown.controller == ran.controller == "joint-pd"
    np.testing.assert_array_equal(shown.q, ran.q)  # the same run, shown as it ran
    capsys.readouterr()
    assert cli.main(["viz", "--live", "scenario1", "--controller", "Gpi"]) == 2
    _error_line(capsys, "did you mean gpi?", "file.py:Class")
