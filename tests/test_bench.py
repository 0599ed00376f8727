"""``mobman bench``: a user controller ranked among the built-ins on a tiny test-only suite
(a TOML file, short horizons), byte-identical files on re-run, the scoring's definitions on
rows built by hand, the limit violations, the HTML page and the contact tasks on one short
bench, and the frozen suites (mobman_pin.bench)."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import re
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
from mobman_pin.sweep import read_rows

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
    assert set(ranking) == {"pd", "gpi", "bspline", "slip-gpi", "slip-bspline", "joint-pd"}
    assert sorted(e["rank"] for e in ranking.values()) == [1, 2, 3, 4, 5, 6]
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


def _row(controller: str, run: int, rms: float, diverged: int = 0, beyond: float = 0.0
         ) -> dict:
    """A row of two axes; ``beyond``: each limit kind's fraction of ticks and excess."""
    value = None if diverged else rms
    limits = {f"limit_{kind}_{what}": None if diverged else beyond
              for kind in ("position", "velocity", "effort") for what in ("fraction", "excess")}
    return {"run": run, "controller": controller, "diverged": diverged,
            "divergence_time_s": 1.0 if diverged else None,
            "divergence_axis": "q2" if diverged else "", "rms_linear": value,
            "rms_q2": value, "max_linear": value, "max_q2": value,
            "effort_linear": value, "effort_q2": value, **limits}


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


def test_limit_violations_average_the_fractions_keep_the_worst_excess_and_skip_divergences():
    rows = [_row("mine", 0, 1e-3, beyond=0.1), _row("mine", 1, 1e-3, beyond=0.3),
            _row("mine", 2, 0.0, diverged=1), _row("pd", 0, 1e-3), _row("pd", 1, 1e-3),
            _row("pd", 2, 1e-3)]
    scores = task_scores(rows, ["pd", "mine"], runs=3, cartesian=False)
    for kind in ("position", "velocity", "effort"):
        assert scores["mine"]["limits"][kind]["fraction"] == pytest.approx(0.2)
        assert scores["mine"]["limits"][kind]["excess"] == 0.3
        assert scores["pd"]["limits"][kind] == {"fraction": 0.0, "excess": 0.0}
    assert scores["mine"]["status"] == "diverged"  # the violations do not hide it


#: The frozen suites' content: a change to a task must bump the suite's version (and this).
FROZEN = {"quick": ("1", "1043a3520801"), "full": ("1", "15c8176409cb"),
          "contact": ("2", "5fa695dbbf36")}
PAPER_TASKS = ["s1-table2", "s2-table2", "s3-table2", "s4-table3", "s2-tiago", "s3-tiago",
               "s2-panda"]
CONTACT_TASKS = [f"s{s}-{robot}-mu{mu}" for s, robot in ((2, "table2"), (3, "table2"),
                                                        (4, "table3"))
                 for mu in ("0.3", "0.8", "1.5")]


@pytest.mark.parametrize("name", sorted(SUITES))
def test_the_suites_are_frozen_and_versioned(name):
    suite = SUITES[name]
    text = json.dumps(suite.to_dict()["tasks"], sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    assert (suite.version, digest) == FROZEN[name], "bump the suite's version"
    assert [t.name for t in suite.tasks] == (CONTACT_TASKS if name == "contact"
                                             else PAPER_TASKS)
    assert {t.friction for t in suite.tasks} == ({0.3, 0.8, 1.5} if name == "contact"
                                                 else {None})
    assert get_suite(name) is suite


def test_a_bad_suite_is_one_line(tmp_path):
    with pytest.raises(ParameterError, match="one of quick, full, contact or a .toml file"):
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



def test_a_bad_worker_count_is_refused_before_any_task_naming_the_flag(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--workers", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mobman: error: --workers = 0 is not allowed") and not out.exists()
    with pytest.raises(ParameterError) as info:  # from Python, the parameter's name
        bench("quick", out_dir=out, workers=0)
    assert info.value.field == "workers"

class GainPD(Controller):
    """tau = kp (p* - p) + kd (dp* - v): a factory's controller, built fresh for every run."""

    name = "gain-pd"
    measures_velocity = True

    def __init__(self, *, kp: float = 5.0, kd: float = 0.5):
        self.kp, self.kd = kp, kd  # [N/m, N m/rad], [N s/m, N m s/rad]

    def compute(self, t, m, r):
        return ControlOutput(self.kp * (r.p - m.p) + self.kd * (r.dp - m.v))


def test_bench_takes_a_factory_from_python(tmp_path):
    suite = Suite("one", "test-1", (Task("s1-table2", "scenario1", runs=1, duration=0.5),))
    result = bench(suite, controllers=[functools.partial(GainPD, kp=4.0, kd=0.4)],
                   out_dir=tmp_path, built_ins=("pd",))
    entries = {entry["name"]: entry for entry in result.board["ranking"]}
    assert set(entries) == {"pd", "gain-pd"} and result.failed == ()
    assert entries["gain-pd"]["spec"].endswith("test_bench:GainPD")  # module:qualname
    assert entries["gain-pd"]["args"] == {"kp": 4.0, "kd": 0.4}
    assert entries["gain-pd"]["aggregate"] > 1  # a tenth of the gains: larger errors


#: A test-size variant of the contact suite (0.3 s, one draw; the suite runs minutes) beside
#: TIAGo's scenario 2, where huge gains overshoot its URDF limits within 0.4 s.
SHORT = Suite("short", "test-1", (
    Task("s2-tiago", "scenario2", robot="tiago-3dof", runs=1, duration=0.4),
    *(dataclasses.replace(task, runs=1, duration=0.3) for task in SUITES["contact"].tasks
      if task.name == "s2-table2-mu0.3")))
SHORT_NAMES = [task.name for task in SHORT.tasks]
#: Gains 2000 and 10 times the PD-like's order on TIAGo's arm [N m/rad, N m s/rad].
STIFF = functools.partial(GainPD, kp=1e5, kd=50.0)


@pytest.fixture(scope="module")
def short_bench(tmp_path_factory):
    """The short suite benched twice into one folder (the second run computes nothing):
    the two results and the folder."""
    out = tmp_path_factory.mktemp("short")
    first = bench(SHORT, controllers=[STIFF], out_dir=out, built_ins=("pd",))
    html = (out / "leaderboard.html").read_bytes()
    return first, html, bench(SHORT, controllers=[STIFF], out_dir=out, built_ins=("pd",)), out


def test_huge_gains_show_limit_violations_where_pd_shows_none(short_bench):
    first, _, _, out = short_bench
    assert first.failed == ()
    tiago = first.board["tasks"]["s2-tiago"]["controllers"]
    for kind in ("velocity", "effort"):
        assert tiago["pd"]["limits"][kind] == {"fraction": 0.0, "excess": 0.0}
        assert tiago["gain-pd"]["limits"][kind]["fraction"] > 0.01
        assert tiago["gain-pd"]["limits"][kind]["excess"] > 0
    rows = read_rows(out / "tasks" / "s2-tiago")  # the rows carry them
    stiff = next(row for row in rows if row["controller"] == "gain-pd")
    assert stiff["limit_effort_fraction"] == pytest.approx(
        tiago["gain-pd"]["limits"]["effort"]["fraction"], rel=1e-5)  # the board: 6 digits
    assert "ticks beyond limits [%] pos/vel/eff" in (out / "leaderboard.md").read_text()


def test_the_html_page_is_byte_identical_on_rerun_and_names_every_entry_and_task(short_bench):
    first, html, second, out = short_bench
    assert second.failed == () and (out / "leaderboard.html").read_bytes() == html
    page = html.decode()
    for text in ("suite short vtest-1", "mobman_pin 0.1.0", *SHORT_NAMES, "gain-pd", ">pd<"):
        assert text in page, text
    assert page.count("<svg") == 2 and page.startswith("<!DOCTYPE html>")
    for external in ("src=", "<link", "<script", "@import"):
        assert external not in page  # self-contained
    assert set(re.findall(r"url\((.)", page)) == {"#"}  # the SVGs' own clip paths only
    assert set(re.findall(r"https?://[^\"]*", page)) <= {"http://www.w3.org/2000/svg",
                                                         "http://www.w3.org/1999/xlink"}


def test_a_contact_task_runs_on_the_contact_plant_and_is_scored(short_bench):
    first, _, _, out = short_bench
    task = first.board["tasks"]["s2-table2-mu0.3"]
    assert "contact plant friction 0.3" in task["description"]
    settings = json.loads((out / "tasks" / "s2-table2-mu0.3" / "sweep.json").read_text())
    assert settings["settings"]["friction"] == 0.3  # each draw's friction within ±20 %
    assert task["controllers"]["pd"]["ratio"] == 1.0
    assert task["controllers"]["gain-pd"]["status"] in ("ok", "diverged")
    assert task["controllers"]["gain-pd"]["ratio"] > 0
