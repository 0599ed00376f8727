"""``mobman bench`` when a controller fails a task (scored as failed, the worst score, with
its one-line reason; the command exits 0) and when the suite file is bad (refused whole before
the first task runs); markdown that shows a suite's strings literally (mobman_pin.bench)."""

from __future__ import annotations

import json

import pytest

from mobman_pin.bench import DIVERGED_RATIO, Suite, Task, load_suite, task_scores
from mobman_pin.bench.leaderboard import build_leaderboard, to_markdown
from mobman_pin.cli import main
from mobman_pin.errors import ParameterError

FIVE_AXES = '''
import numpy as np
from mobman_pin import Controller, ControlOutput


class FivePD(Controller):
    """A PD that assumes the paper's robot: five axes, whatever the robot."""

    name = "fivepd"
    measures_velocity = True

    def compute(self, t, measurement, reference):
        return ControlOutput(100.0 * (reference.p[:5] - measurement.p[:5])
                             - 20.0 * measurement.v[:5])
'''
SUITE = """\
name = "two-robots"
version = "test-1"

[[task]]
name = "s1-table2"
scenario = "scenario1"
runs = 1
duration = 0.3

[[task]]
name = "s1-panda"
scenario = "scenario1"
robot = "table2+panda"
runs = 1
duration = 0.3
"""


def test_a_task_a_controller_fails_is_scored_failed_with_its_reason(tmp_path, capsys):
    (tmp_path / "five.py").write_text(FIVE_AXES)
    (tmp_path / "suite.toml").write_text(SUITE)
    out = tmp_path / "bench"
    assert main(["bench", "--suite", str(tmp_path / "suite.toml"), "--controller",
                 f"{tmp_path / 'five.py'}:FivePD", "--workers", "1", "--out", str(out)]) == 0
    board = json.loads((out / "leaderboard.json").read_text())
    mine = next(entry for entry in board["ranking"] if entry["name"] == "fivepd")
    assert mine["tasks_failed"] == 1 and mine["rank"] is not None  # ranked, not dropped
    failed = board["tasks"]["s1-panda"]["controllers"]["fivepd"]
    assert failed["status"] == "failed" and failed["ratio"] == DIVERGED_RATIO
    assert "shape (9,)" in failed["reason"] and "\n" not in failed["reason"]
    ok = board["tasks"]["s1-table2"]["controllers"]["fivepd"]
    assert ok["status"] == "ok"  # the paper's robot has five axes
    assert mine["aggregate"] == pytest.approx((ok["ratio"] * DIVERGED_RATIO) ** 0.5, rel=1e-5)
    markdown = (out / "leaderboard.md").read_text()
    assert "fivepd failed: run 0: fivepd.compute() at tick 0" in markdown
    assert "fivepd failed:" in (out / "leaderboard.html").read_text()


@pytest.mark.parametrize("task, field", [
    ('robot = "no-such-robot"', "task bad: robot"),
    ("uncertainty = 5.0", "task bad: uncertainty"),
    ("duration = 1e9", "task bad: duration"),
    ("runs = 100000000", "task bad: runs"),
])
def test_a_bad_task_is_refused_before_the_first_task_runs(task, field, tmp_path, capsys):
    (tmp_path / "suite.toml").write_text(SUITE + f"""
[[task]]
name = "bad"
scenario = "scenario1"
{task}
""")
    out = tmp_path / "bench"
    assert main(["bench", "--suite", str(tmp_path / "suite.toml"), "--workers", "1",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"mobman: error: {field} = "), err
    assert not out.exists()  # nothing ran, nothing written


@pytest.mark.parametrize("name", [".", "..", "-x", "_x", "", "a/b", "A"])
def test_a_task_name_must_be_a_plain_identifier(name, tmp_path):
    (tmp_path / "suite.toml").write_text(
        f'name = "n"\nversion = "1"\n[[task]]\nname = "{name}"\nscenario = "scenario1"\n')
    with pytest.raises(ParameterError, match="task.name"):
        load_suite(tmp_path / "suite.toml")


def test_leaderboard_markdown_shows_a_suites_strings_literally():
    suite = Suite("<script>alert(1)</script>", "1|*x*", (Task("s1", "scenario1", runs=1),))
    row = {"controller": "pd", "run": 0, "diverged": False, "rms_q1": 1e-3, "max_q1": 2e-3,
           "effort_q1": 1.0, **{f"limit_{k}_{w}": 0.0 for k in ("position", "velocity",
                                                                "effort")
                                for w in ("fraction", "excess")}}
    scores = task_scores([row], ["pd", "mine"], 1, False,
                         failures={"mine": "run 0: <b>bad</b> | tau"})
    assert scores["mine"]["status"] == "failed" and scores["mine"]["ratio"] == DIVERGED_RATIO
    board = build_leaderboard(suite, [{"name": "pd"}, {"name": "mine"}], {"s1": scores})
    markdown = to_markdown(board)
    assert "<script>" not in markdown and "<b>" not in markdown
    assert "suite &lt;script&gt;alert(1)&lt;/script&gt; v1\\|\\*x\\*" in markdown
    assert "mine failed: run 0: &lt;b&gt;bad&lt;/b&gt; \\| tau" in markdown
