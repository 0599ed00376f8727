"""``mobman bench`` when the suite file is bad (refused whole before the first task runs);
markdown that shows a suite's strings literally (mobman_pin.bench)."""

from __future__ import annotations

import pytest

from mobman_pin.bench import Suite, Task, load_suite, task_scores
from mobman_pin.bench.leaderboard import build_leaderboard, to_markdown
from mobman_pin.cli import main
from mobman_pin.errors import ParameterError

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
    scores = task_scores([row], ["pd"], 1, False)
    board = build_leaderboard(suite, [{"name": "pd"}], {"s1": scores})
    markdown = to_markdown(board)
    assert "<script>" not in markdown
    assert "suite &lt;script&gt;alert(1)&lt;/script&gt; v1\\|\\*x\\*" in markdown
