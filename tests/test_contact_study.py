"""scripts/contact_study.py: the cells' distributions by hand, and the script end to end at a
horizon of a fraction of a second (so that it cannot rot between its long runs)."""

from __future__ import annotations

import json

import pytest
from conftest import load_script

study = load_script("contact_study")


def _row(controller: str, seed: int, angular: float, *, diverged: float | None = None,
         ee_late: float | None = None, friction_end: float | None = None) -> dict:
    return {"robot": "paper", "robot_name": "table2", "scenario": "scenario3",
            "controller": controller, "friction": 0.8, "top_speed": None, "seed": seed,
            "duration": None,
            "diverged": None if diverged is None else {"time": diverged, "axis": "q2",
                                                        "what": "velocity"},
            "axes": {"linear": 1e-4, "angular": angular, "q1": 1e-3, "q2": 3e-3, "q3": 2e-3},
            "ee_late": ee_late, "friction_end": friction_end}


def test_a_cell_is_its_divergence_fraction_and_the_median_and_worst_of_the_runs_that_held():
    rows = [_row("slip-gpi", 1, 1e-3, ee_late=0.02, friction_end=0.7),
            _row("slip-gpi", 2, 3e-3, ee_late=0.04, friction_end=0.9),
            _row("slip-gpi", 3, 2e-3, ee_late=0.01, friction_end=0.8),
            _row("slip-gpi", 4, 9.0, diverged=50.0),  # its errors count nowhere
            _row("slip-gpi", 5, 9.0, diverged=12.5),
            _row("pd", 1, 2e-2), _row("pd", 2, 4e-2)]
    slip, pd = study.summarise(rows)
    assert (slip["runs"], slip["diverged"]) == (5, 2)
    assert slip["first_divergence"]["time"] == 12.5
    assert slip["angular"] == pytest.approx((2e-3, 3e-3))
    assert slip["arm"] == pytest.approx((3e-3, 3e-3))
    assert slip["ee_late"] == pytest.approx((0.02, 0.04))
    assert slip["friction_end"] == pytest.approx((0.8, 0.9))
    assert pd["angular"] == pytest.approx((3e-2, 4e-2)) and pd["friction_end"] is None
    line = study.table([slip, pd]).splitlines()[2]
    assert "| 2/5 (12.50 s: velocity) |" in line
    assert "| 15.0 |" in line  # PD-like's median heading 3e-2 over 2e-3


def test_a_cell_whose_every_run_diverged_has_no_errors():
    (cell,) = study.summarise([_row("gpi", 1, 1.0, diverged=0.5)])
    assert cell["diverged"] == 1 and cell["angular"] is None
    assert "| 1/1 (0.50 s: velocity) | - |" in study.table([cell])


def test_the_study_runs_end_to_end_records_its_commit_and_resumes(tmp_path):
    (tmp_path / "contact.md").write_text("# page\n<!-- contact-study:start -->\nold\n"
                                         "<!-- contact-study:end -->\ntail\n")
    argv = ["--duration", "0.2", "--runs", "2", "--robots", "paper", "--scenarios",
            "scenario2", "--controllers", "pd", "slip-gpi", "--frictions", "0.8",
            "--no-reduced", "--no-top-speed", "--no-figure", "--out", str(tmp_path)]
    study.main(argv)
    rows = study.read_rows(tmp_path / "contact_study.jsonl")
    assert [(r["controller"], r["seed"]) for r in rows] == [
        ("pd", 1), ("pd", 2), ("slip-gpi", 1), ("slip-gpi", 2)]
    assert all(r["commit"] != "" and r["t_end"] == pytest.approx(0.2) for r in rows)
    assert rows[0]["axes"] != rows[1]["axes"]  # the seeds' noise makes the runs differ
    assert rows[2]["friction_end"] is not None and rows[0]["friction_end"] is None
    page = (tmp_path / "contact.md").read_text()
    assert "old" not in page and page.endswith("tail\n")
    assert f"Made with commit {rows[0]['commit']} (paper pd, paper slip-gpi) (4 runs" in page
    assert "| table2 | 2 | slip-gpi | contact | 0.8 | - | 0/2 |" in page
    study.main([*argv, "--resume"])  # nothing left to run: the same four rows
    assert study.read_rows(tmp_path / "contact_study.jsonl") == json.loads(
        json.dumps(rows))


def test_the_variants_are_built_ins_with_gains_they_accept():
    import mobman_pin as mm
    from mobman_pin.sim.run import make_controller

    robot = mm.load_robot("table2")
    for name, (built_in, gains) in study.VARIANTS.items():
        assert built_in in study.CONTROLLERS and name not in study.CONTROLLERS
        assert make_controller(built_in, robot, **gains).name == built_in
