"""``mobman bench``: a user controller ranked among the built-ins on a tiny test-only suite
(a TOML file, short horizons), byte-identical files on re-run, the scoring's definitions on
rows built by hand, and the frozen suites (mobman_pin.bench)."""

from __future__ import annotations

import functools
import hashlib
import json
import math
from pathlib import Path

import pytest

from mobman_pin.bench import (
    DIVERGED_RATIO,
    FLOOR,
    SUITES,
    Suite,
    Task,
    aggregate,
    bench,
    get_suite,
    task_scores,
)
from mobman_pin.cli import main
from mobman_pin.controllers import Controller, ControlOutput
from mobman_pin.errors import ParameterError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "03_custom_controller.py"
TINY = """\
name = "tiny"
version = "test-1"

[[task]]
name = "s1-table2"
scenario = "scenario1"
runs = 1
duration = 1.5

[[task]]
name = "s3-table2"
scenario = "scenario3"
runs = 1
duration = 0.5
"""


def test_bench_ranks_a_user_controller_among_the_built_ins_and_reruns_identically(
        tmp_path, capsys):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out = tmp_path / "bench"
    command = ["bench", "--suite", str(suite), "--controller", f"{EXAMPLE}:JointPD",
               "--out", str(out)]
    assert main(command) == 0
    printed = capsys.readouterr().out
    board = json.loads((out / "leaderboard.json").read_text())
    ranking = {entry["name"]: entry for entry in board["ranking"]}
    assert set(ranking) == {"pd", "gpi", "bspline", "joint-pd"}
    assert sorted(e["rank"] for e in ranking.values()) == [1, 2, 3, 4]
    assert [e["name"] for e in board["ranking"]] == sorted(
        ranking, key=lambda n: ranking[n]["aggregate"])
    assert ranking["pd"]["aggregate"] == 1.0  # the baseline
    mine = ranking["joint-pd"]
    assert mine["spec"] == "03_custom_controller.py:JointPD" and len(mine["digest"]) == 64
    for task in ("s1-table2", "s3-table2"):
        scores = board["tasks"][task]["controllers"]
        assert all(s["status"] == "ok" and s["ratio"] > 0 for s in scores.values())
        assert scores["pd"]["ratio"] == 1.0
    assert "ee_rms" in board["tasks"]["s3-table2"]["controllers"]["joint-pd"]
    ratios = [board["tasks"][t]["controllers"]["joint-pd"]["ratio"] for t in board["tasks"]]
    assert mine["aggregate"] == pytest.approx(math.sqrt(ratios[0] * ratios[1]), rel=1e-5)
    markdown = (out / "leaderboard.md").read_text()
    for text in ("suite tiny vtest-1", "mobman_pin 0.1.0", "joint-pd", "## s3-table2"):
        assert text in markdown
    assert board["suite"]["version"] == "test-1" and board["mobman_pin"] == "0.1.0"
    assert "| joint-pd |" in printed

    first = {name: (out / name).read_bytes() for name in ("leaderboard.json",
                                                          "leaderboard.md")}
    assert main(command) == 0  # resumed: every row stored and validated, nothing computed
    assert {name: (out / name).read_bytes() for name in first} == first
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace('version = "test-1"', 'version = "test-2"'))
    assert main(["bench", "--suite", str(other), "--out", str(out)]) == 2
    assert "holds suite tiny vtest-1" in capsys.readouterr().err


def _row(controller: str, run: int, rms: float, diverged: int = 0) -> dict:
    value = None if diverged else rms
    return {"run": run, "controller": controller, "diverged": diverged,
            "divergence_time_s": 1.0 if diverged else None,
            "divergence_axis": "q2" if diverged else "", "rms_linear": value,
            "rms_q2": value, "max_linear": value, "max_q2": value,
            "effort_linear": value, "effort_q2": value}


def test_task_ratios_are_normalised_by_pd_and_a_divergence_is_scored_never_dropped():
    rows = [_row("pd", 0, 1e-2), _row("pd", 1, 3e-2), _row("mine", 0, 1e-3),
            _row("mine", 1, 3e-3), _row("wild", 0, 1e-3), _row("wild", 1, 0.0, diverged=1)]
    scores = task_scores(rows, ["pd", "mine", "wild", "absent"], runs=2, cartesian=False)
    assert scores["pd"]["ratio"] == 1.0 and scores["pd"]["error"] == pytest.approx(2e-2)
    assert scores["mine"]["ratio"] == pytest.approx(0.1)  # ten times smaller errors
    assert scores["wild"]["status"] == "diverged" and scores["wild"]["ratio"] == DIVERGED_RATIO
    assert scores["wild"]["divergences"] == [{"run": 1, "t_s": 1.0, "axis": "q2"}]
    assert scores["absent"]["status"] == "incomplete" and scores["absent"]["ratio"] is None
    assert aggregate([0.1, 10.0]) == pytest.approx(1.0)
    assert aggregate([0.1, None]) is None
    zero = task_scores([_row("pd", 0, 0.0), _row("mine", 0, 0.0)], ["pd", "mine"], runs=1,
                       cartesian=False)
    assert zero["pd"]["error"] == pytest.approx(FLOOR)  # floored: the ratio stays finite
    assert zero["mine"]["ratio"] == 1.0
    lost = task_scores([_row("pd", 0, 0.0, diverged=1), _row("mine", 0, 2e-3),
                        _row("gpi", 0, 4e-3)], ["pd", "mine", "gpi"], runs=1, cartesian=False)
    assert lost["mine"]["ratio"] == 1.0 and lost["gpi"]["ratio"] == pytest.approx(2.0)


#: The frozen suites' content: a change to a task must bump the suite's version (and this).
FROZEN = {"quick": ("1", "1043a3520801"), "full": ("1", "15c8176409cb")}


@pytest.mark.parametrize("name", sorted(SUITES))
def test_the_suites_are_frozen_and_versioned(name):
    suite = SUITES[name]
    text = json.dumps(suite.to_dict()["tasks"], sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    assert (suite.version, digest) == FROZEN[name], "bump the suite's version"
    assert [t.name for t in suite.tasks] == ["s1-table2", "s2-table2", "s3-table2",
                                             "s4-table3", "s2-tiago", "s3-tiago", "s2-panda"]
    assert get_suite(name) is suite


def test_a_bad_suite_is_one_line(tmp_path):
    with pytest.raises(ParameterError, match="one of quick, full or a .toml file"):
        get_suite("slow")
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nversion = "1"\n[[task]]\nname = "a"\nscenario = "scenario1"\n'
                   'horizon = 3\n')
    with pytest.raises(ParameterError, match="task.horizon"):
        get_suite(bad)
    with pytest.raises(ParameterError, match="distinct names"):
        Suite("x", "1", (Task("a", "scenario1"), Task("a", "scenario2")))


def test_a_bad_entry_is_one_line_and_leaves_no_folder(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--controller", f"{EXAMPLE}:NoSuchClass", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has no class NoSuchClass" in err and "JointPD" in err
    assert not out.exists()


class Lazy(Controller):
    """A PD at a tenth of the gains: a factory's controller, built fresh for every run."""

    name = "lazy"
    measures_velocity = True

    def __init__(self, *, kp: float = 5.0):
        self.kp = kp  # [N/m, N m/rad]

    def compute(self, t, m, r):
        return ControlOutput(self.kp * (r.p - m.p) + 0.1 * self.kp * (r.dp - m.v))


def test_bench_takes_a_factory_from_python(tmp_path):
    suite = Suite("one", "test-1", (Task("s1-table2", "scenario1", runs=1, duration=0.5),))
    result = bench(suite, controllers=[functools.partial(Lazy, kp=4.0)], out_dir=tmp_path,
                   built_ins=("pd",))
    entries = {entry["name"]: entry for entry in result.board["ranking"]}
    assert set(entries) == {"pd", "lazy"} and result.failed == ()
    assert entries["lazy"]["spec"].endswith("test_bench:Lazy")  # a factory: module:qualname
    assert entries["lazy"]["args"] == {"kp": 4.0} and entries["lazy"]["aggregate"] > 1
