"""The ``mobman`` command in a newcomer's second hour: run folders that never replace each
other, exit codes that tell failures apart, messages that name what to type, help that says
each default once."""

from __future__ import annotations

import re
import shutil
import subprocess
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


def test_help_lists_the_exit_statuses():
    text = cli.build_parser().format_help()
    for status in ("2 bad input", "3 a run diverged", "4 your code raised", "130 interrupted"):
        assert status in " ".join(text.split()), text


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
    from mobman_pin.errors import ParameterError
    from mobman_pin.envs.tracking import TrackingEnv

    with pytest.raises(ParameterError, match="mobman viz shows a saved run"):
        TrackingEnv("scenario1", render_mode="human")
