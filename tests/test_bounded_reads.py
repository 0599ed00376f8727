"""Bounded reads of the files the package accepts (issue 19, item 5): regular files only, a size
cap before reading, nesting caps, big integers and complex numbers refused in one line; never a
hang, a MemoryError or a traceback (RecursionError, OverflowError, _ArrayMemoryError)."""

from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import PROMPT, within

from mobman_pin._reading import MAX_DEPTH, load_json, load_npz, load_toml
from mobman_pin.controllers.bspline_network import BSplineNetwork
from mobman_pin.errors import ParameterError
from mobman_pin.robot.params import MAX_PARAMS_BYTES, load_params
from mobman_pin.sim.gains_file import load_gains
from mobman_pin.sweep.settings import SweepSettings
from mobman_pin.sweep.storage import _Folder, _write_folder, read_rows


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


@pytest.fixture()
def sweep_folder(tmp_path: Path) -> Path:
    _write_folder(tmp_path, _Folder(SweepSettings.for_scenario("scenario1"), runs=3,
                                    weights_file=None))
    return tmp_path


def test_sweep_rows_that_are_no_regular_files_or_too_deep_are_rejected(sweep_folder) -> None:
    """A row that is a FIFO hung `mobman sweep`; one symlinked to /dev/zero read until
    MemoryError; deeply nested JSON gave RecursionError. Now each is a rejected row."""
    _fifo(sweep_folder / "r000000-pd.json")
    (sweep_folder / "r000001-pd.json").symlink_to("/dev/zero")
    (sweep_folder / "r000002-pd.json").write_text("[" * 100_000 + "]" * 100_000)
    assert within(PROMPT, read_rows, sweep_folder) == []


def test_a_deep_sweep_json_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "sweep.json").write_text('{"a":' * 100_000 + "1" + "}" * 100_000)
    with pytest.raises(ParameterError, match="sweep"):
        read_rows(tmp_path)


@pytest.mark.parametrize("text, match", [
    ("[pd]\nkp = " + "9" * 30 + "\n", "64 bits"),
    ("[pd]\nkp = " + "9" * 5000 + "\n", "valid TOML"),
    ("[pd]\nkp = " + "[" * 5000 + "]" * 5000 + "\n", "nested"),
    ("[pd]\nkp = inf\n", "finite"),
], ids=["big-integer", "huge-integer", "deep", "infinity"])
def test_gains_toml_refusals_are_one_line(tmp_path: Path, text: str, match: str) -> None:
    """Big integers and deep nesting gave OverflowError / ValueError / RecursionError
    tracebacks."""
    path = tmp_path / "gains.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=match) as info:
        load_gains(path)
    assert info.value.field == "gains" and "\n" not in str(info.value)


def test_a_gains_file_over_the_cap_is_refused(tmp_path: Path) -> None:
    """A 20 MB gains file was accepted though TOML over 5 MB is refused elsewhere."""
    path = tmp_path / "gains.toml"
    path.write_text("[pd]\nkp = 400.0\n" + "# padding\n" * (MAX_PARAMS_BYTES // 10 + 1))
    with pytest.raises(ParameterError, match=f"at most {MAX_PARAMS_BYTES} bytes"):
        load_gains(path)


def test_gains_from_a_fifo_or_a_device_are_refused(tmp_path: Path) -> None:
    for path in (_fifo(tmp_path / "gains.toml"), Path("/dev/zero")):
        outcome = within(PROMPT, load_gains, path)
        assert isinstance(outcome, ParameterError) and outcome.field == "gains"


def test_a_robot_parameter_file_too_deep_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ParameterError, match="nested"):
        load_params(str(path))


def test_nesting_by_dotted_keys_is_capped_too(tmp_path: Path) -> None:
    """Dotted TOML keys nest without brackets: the parsed value is walked as well."""
    path = tmp_path / "deep.toml"
    path.write_text("a." * (MAX_DEPTH + 1) + "b = 1\n")
    with pytest.raises(ParameterError, match="nesting"):
        load_toml(path, field="f", limit=1000)


def test_json_big_integers_and_constants_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "row.json"
    for text in ("[" + "9" * 5000 + "]", '{"x": NaN}', '{"x": 1e999}'):
        path.write_text(text)
        with pytest.raises(ParameterError):
            load_json(path, field="row", limit=1_000_000)
    path.write_text('{"x": [1, 2.5, "a", null, true]}')
    assert load_json(path, field="row", limit=1000) == {"x": [1, 2.5, "a", None, True]}


def _npz(path: Path, **arrays) -> Path:
    np.savez(path, **arrays)
    return path


def _lying_npz(path: Path, shape: tuple[int, ...]) -> Path:
    """An .npz whose weights header claims ``shape`` but holds 8 bytes."""
    header = io.BytesIO()
    np.lib.format.write_array_header_2_0(header, {"descr": "<f8", "fortran_order": False,
                                                  "shape": shape})
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("weights.npy", b"\x93NUMPY\x02\x00" + header.getvalue()[8:]
                         + b"\0" * 8)
    return path


def test_an_npz_header_claiming_terabytes_is_refused_before_loading(tmp_path: Path) -> None:
    """A weights .npz whose header claims 7 TiB gave _ArrayMemoryError."""
    path = _lying_npz(tmp_path / "w.npz", (1 << 40,))
    with pytest.raises(ParameterError, match="weights"):
        BSplineNetwork.load(path)


def test_an_npz_expanding_beyond_the_cap_is_refused_before_loading(tmp_path: Path) -> None:
    """2 MB of zeros compressed expanding to 2 GB took 2.2 GB before its shape was refused;
    here a member that expands beyond the cap is refused from the archive's directory."""
    path = tmp_path / "w.npz"
    np.savez_compressed(path, weights=np.zeros(3_000_000))  # 24 MB expanded, tiny on disk
    assert path.stat().st_size < 1_000_000
    with pytest.raises(ParameterError, match="expand"):
        load_npz(path, field="weights", limit=10_000_000)


def test_complex_weights_are_refused_not_cast(tmp_path: Path) -> None:
    """Complex weights lost their imaginary part with only a warning."""
    network = BSplineNetwork(n_channels=1, n_inputs=2, n_outputs=3, order=3, n_intervals=5)
    saved = network.save(tmp_path / "w.npz")
    with np.load(saved) as data:
        fields = {key: data[key] for key in data.files}
    fields["weights"] = fields["weights"] + 1j
    path = _npz(tmp_path / "complex.npz", **fields)
    with pytest.raises(ParameterError, match="complex"):
        BSplineNetwork.load(path)
    assert BSplineNetwork.load(saved).weights.shape == network.weights.shape  # a valid one loads


def test_a_sweep_rows_uint64_seeds_are_read(tmp_path: Path) -> None:
    """A row's seeds are numpy's uint64 draws (20 digits): read, not refused as big integers
    (an int64 bound refused every row, so no sweep resumed)."""
    from mobman_pin._reading import load_json

    path = tmp_path / "row.json"
    path.write_text('{"plant_seed": 18446744073709551615, "noise_seed": 13464360262196971257}')
    assert load_json(path, field="row", limit=1 << 20)["plant_seed"] == 2**64 - 1
    path.write_text('{"plant_seed": 18446744073709551616}')
    with pytest.raises(ParameterError, match="row"):
        load_json(path, field="row", limit=1 << 20)
