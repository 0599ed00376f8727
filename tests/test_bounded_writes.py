"""What a folder stores is bounded at write time by the caps its reads use
(mobman_pin.sweep.storage.bounded_json, mobman_pin.sim.user_controllers.MAX_ARGS_BYTES).

A 1-5 MB ``--controller-args`` table was copied into sweep.json and every row, which are read
back under a 1 MiB cap: the folder could never be resumed or replayed, and ``mobman bench``
computed a whole task, then exited 2 with no leaderboard. Now the table is refused in one line
before the first run, and nothing is written."""

from __future__ import annotations

from pathlib import Path

import pytest

from mobman_pin.cli import main
from mobman_pin.errors import ParameterError
from mobman_pin.sim import user_controllers as uc
from mobman_pin.sweep.storage import bounded_json

WIDE = '''
import numpy as np
import mobman_pin as mm
from mobman_pin.controllers import ControlOutput


class Wide(mm.Controller):
    """Zero torque; any keyword arguments (a table of data)."""

    name = "wide"

    def __init__(self, **table):
        self.table = table

    def compute(self, t, m, r):
        return ControlOutput(np.zeros(len(r.p)))
'''


@pytest.fixture()
def wide(tmp_path: Path) -> tuple[str, Path]:
    (tmp_path / "wide.py").write_text(WIDE)
    args = tmp_path / "args.toml"
    args.write_text(f'[Wide]\nblob = "{"x" * 2_000_000}"\n')
    return f"{tmp_path / 'wide.py'}:Wide", args


@pytest.mark.parametrize("command", ["sweep", "bench"])
def test_a_table_too_large_to_read_back_is_refused_before_the_first_run(command, wide, tmp_path,
                                                                        capsys):
    spec, args = wide
    out = tmp_path / "out"
    given = {"sweep": ["sweep", "scenario1", "--runs", "1", "--duration", "0.05", "--workers",
                       "1", "--controllers", spec, "--no-plot"],
             "bench": ["bench", "--controller", spec, "--workers", "1"]}[command]
    status = main([*given, "--controller-args", str(args), "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert "controller_args" in err and f"at most {uc.MAX_ARGS_BYTES} bytes" in err
    assert not out.exists()


def test_a_table_within_the_cap_is_accepted_and_the_writer_refuses_what_reads_refuse():
    example = Path(__file__).parents[1] / "examples" / "03_custom_controller.py"
    fits = uc.user_controller(f"{example}:JointPD", {"kp": 60.0})
    assert fits.args == '{"kp":60.0}'
    with pytest.raises(ParameterError, match="the cap it is read back under"):
        bounded_json({"row": "x" * (1 << 20)}, "r000000-pd.json")
