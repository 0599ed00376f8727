"""The notebooks run, at a short horizon, without errors; and they are stored without outputs.

Each notebook's first code cell holds the parameter line ``DURATION = None`` (None: every run at
the scenario's full length). The execution test replaces it with ``DURATION = 2.0`` [s] and runs
the notebook in a fresh ``python3`` kernel with nbclient, from the ``notebooks/`` folder.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import nbclient
import nbformat
import pytest

NOTEBOOKS_DIR = Path(__file__).resolve().parent.parent / "notebooks"
EXPECTED = ("00_getting_started", "01_scenario1", "02_scenario2", "03_scenario3",
            "04_scenario4", "validation")
NOTEBOOKS = sorted(NOTEBOOKS_DIR.glob("*.ipynb"))
SHORT_HORIZON = "DURATION = 2.0"  # [s]
PARAMETER = re.compile(r"^DURATION = None$", re.MULTILINE)
CELL_TIMEOUT = 300  # [s] per cell: generous for a loaded machine; a normal run is far below


def _ids(paths: list[Path]) -> list[str]:
    return [path.stem for path in paths]


def _read(path: Path) -> nbformat.NotebookNode:
    return nbformat.read(path, as_version=4)


def test_every_expected_notebook_is_there():
    assert sorted(_ids(NOTEBOOKS)) == sorted(EXPECTED)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_is_stored_valid_and_without_outputs(path):
    nb = _read(path)
    nbformat.validate(nb)
    for k, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        assert cell.outputs == [], f"{path.name} cell {k} has outputs: strip them"
        assert cell.execution_count is None, f"{path.name} cell {k} has an execution count"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_has_the_duration_parameter_in_its_first_code_cell(path):
    first = next(cell for cell in _read(path).cells if cell.cell_type == "code")
    assert len(PARAMETER.findall(first.source)) == 1, (
        f"{path.name}: the first code cell must hold the line 'DURATION = None' once")


def _text_of(output: nbformat.NotebookNode) -> str:
    if output.output_type == "stream":
        return output.text
    if output.output_type == "error":
        return "\n".join(output.traceback)
    return str(output.get("data", {}).get("text/plain", ""))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_runs_at_a_short_horizon(path):
    nb = _read(path)
    first = next(cell for cell in nb.cells if cell.cell_type == "code")
    first.source, replaced = PARAMETER.subn(SHORT_HORIZON, first.source)
    assert replaced == 1
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=CELL_TIMEOUT,
                                     resources={"metadata": {"path": str(NOTEBOOKS_DIR)}})
    started = time.perf_counter()
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as exc:
        pytest.fail(f"{path.name} failed at {SHORT_HORIZON}:\n{exc}")
    elapsed = time.perf_counter() - started
    for k, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        for output in cell.outputs:
            text = _text_of(output)
            assert output.output_type != "error", f"{path.name} cell {k}: {text}"
            assert "Traceback" not in text, f"{path.name} cell {k} printed a traceback:\n{text}"
    print(f"{path.name}: {elapsed:.1f} s at {SHORT_HORIZON}")
