"""Figures: files written (atomically, valid PNGs), panel layouts, paper figure numbers, errors.

The results come from short real runs (2 s of scenarios 2 and 3; 10.5 s of scenario 2 with the
PD-like controller, so that the disturbances of eqs 36-40 have started at 10 s).
"""

from __future__ import annotations

import dataclasses
import struct
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.figure import Figure

from mobman_pin.controllers.base import AXES
from mobman_pin.errors import ParameterError
from mobman_pin.results import figures as plots
from mobman_pin.results.result import Result
from mobman_pin.sim.run import run_scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
AXIS_FILES = {f"axis_{axis}.png" for axis in AXES}


@pytest.fixture(scope="module")
def joint() -> Result:
    """Joint space, adaptive (omega, zeta, P recorded), no disturbance yet (t < 10 s)."""
    return run_scenario("scenario2", controller="bspline", duration=2.0, progress=False)


@pytest.fixture(scope="module")
def cartesian() -> Result:
    return run_scenario("scenario3", controller="bspline", duration=2.0, progress=False)


@pytest.fixture(scope="module")
def pd_disturbed() -> Result:
    """PD-like (no diagnostics), past the disturbances' start at 10 s."""
    return run_scenario("scenario2", controller="pd", duration=10.5, progress=False)


@pytest.fixture(scope="module")
def results(joint, cartesian, pd_disturbed) -> dict[str, Result]:
    cartesian_pd = dataclasses.replace(cartesian, controller="pd", diagnostics={})
    return {"joint": joint, "cartesian": cartesian, "pd": pd_disturbed,
            "cartesian-pd": cartesian_pd}


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) [px] from the IHDR chunk, after checking the signature."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def _assert_png(path: Path) -> None:
    width, height = _png_size(path)
    assert path.stat().st_size > 20_000, f"{path.name} is suspiciously small"
    assert 800 <= width <= 2000 and 400 <= height <= 2000, (width, height)
    image = mpimg.imread(path)  # decodes the whole file
    assert image.shape[:2] == (height, width)
    assert image.std() > 0.01, f"{path.name} is blank"


@pytest.mark.parametrize("kind, extra", [
    ("joint", set()),
    ("cartesian", {"cartesian.png"}),
    ("pd", {"disturbances.png"}),
], ids=["joint-adaptive", "cartesian-adaptive", "joint-pd-disturbed"])
def test_save_figures_writes_the_expected_pngs_and_nothing_else(results, kind, extra, tmp_path):
    out = tmp_path / "run"
    written = plots.save_figures(results[kind], out)
    expected = AXIS_FILES | extra
    assert [p.name for p in written][:5] == [f"axis_{axis}.png" for axis in AXES]
    assert {p.name for p in written} == expected
    assert len(written) == len(expected)
    assert all(p.parent == out for p in written)
    # No temporary (".<name>.*.tmp") files left over, nothing else written.
    assert {p.name for p in out.iterdir()} == expected
    for path in written:
        _assert_png(path)


def test_failed_save_leaves_no_file(joint, tmp_path, monkeypatch):
    def broken(self, *args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        plots.save_figures(joint, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_result_save_includes_the_figures(joint, tmp_path):
    written = joint.save(tmp_path)
    names = {p.name for p in written}
    assert AXIS_FILES <= names and {"timeseries.csv", "metrics.json"} <= names


@pytest.mark.parametrize("kind, panels", [
    ("joint", 6), ("cartesian", 7), ("pd", 3), ("cartesian-pd", 4),
], ids=["joint-adaptive", "cartesian-adaptive", "joint-pd", "cartesian-pd"])
def test_axis_figure_panel_count(results, kind, panels):
    for axis in AXES:
        fig = plots.axis_figure(results[kind], axis)
        assert len(fig.axes) == panels, axis


def test_axis_figure_labels_and_title(results):
    fig = plots.axis_figure(results["cartesian"], "linear")
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    unit = plots._scaled(results["cartesian"].e[:, 0], "m")[1]
    assert ylabels == ["p_ml [m]", "u [m/s]", "F_ml [N]", f"Err_ml [{unit}]", "omega_ml [rad/s]",
                       "zeta_ml [-]", "P_ml [rad/s]"]
    assert fig.axes[-1].get_xlabel() == "t [s]"
    legend = [text.get_text() for text in fig.axes[0].get_legend().get_texts()]
    assert legend == ["p_ml* (reference)", "p_ml (controlled)"]
    title = fig.get_suptitle()
    assert "scenario3" in title and "bspline" in title and "'linear'" in title
    assert "cf. paper Fig. 26" in title

    fig = plots.axis_figure(results["pd"], "q2")
    unit = plots._scaled(results["pd"].e[:, 3], "rad")[1]
    assert [ax.get_ylabel() for ax in fig.axes] == ["q2 [rad]", "tau_2 [N m]", f"Err_q2 [{unit}]"]
    assert "cf. paper Fig. 22" in fig.get_suptitle()
    fig = plots.axis_figure(results["joint"], "angular")
    assert fig.axes[1].get_ylabel() == "tau_ma [N m]"
    assert "cf. paper Fig. 15" in fig.get_suptitle()


def test_axis_figure_plots_the_data(joint):
    fig = plots.axis_figure(joint, "q1")
    ref, actual = fig.axes[0].get_lines()[:2]
    np.testing.assert_allclose(actual.get_ydata(), joint.p[:, 2])
    np.testing.assert_allclose(ref.get_ydata(), joint.p_ref[:, 2])
    np.testing.assert_allclose(fig.axes[1].get_lines()[0].get_ydata(), joint.tau[:, 2])
    np.testing.assert_allclose(fig.axes[2].get_lines()[0].get_ydata(),
                               plots._scaled(joint.e[:, 2], "rad")[0])
    np.testing.assert_allclose(fig.axes[3].get_lines()[0].get_ydata(),
                               joint.diagnostics["omega"][:, 2])


def test_diagnostics_with_nan_are_drawn_and_all_nan_ones_dropped(joint):
    diag = {k: v.copy() for k, v in joint.diagnostics.items()}
    diag["zeta"][:10] = np.nan  # partly NaN: still a panel
    diag["omega"][:, :] = np.nan  # nothing recorded: no panel
    fig = plots.axis_figure(dataclasses.replace(joint, diagnostics=diag), "linear")
    assert [ax.get_ylabel() for ax in fig.axes][3:] == ["zeta_ml [-]", "P_ml [rad/s]"]


@pytest.mark.parametrize("call", [
    lambda r: plots.axis_figure(r, "z"),
    lambda r: plots.axis_figure(r, "Linear"),
    lambda r: plots.compare_figure([r, r], "q4"),
], ids=["axis-z", "axis-capitalised", "compare-q4"])
def test_unknown_axis_raises_parameter_error(joint, call):
    with pytest.raises(ParameterError) as info:
        call(joint)
    assert info.value.field == "axis"
    assert "linear" in info.value.allowed and "q3" in info.value.allowed


def test_cartesian_figure(cartesian, joint):
    fig = plots.cartesian_figure(cartesian)
    assert len(fig.axes) == 7
    ax3 = fig.axes[0]
    assert ax3.name == "3d"
    start = [c for c in ax3.collections if c.get_label() == "start of h"]
    assert len(start) == 1
    np.testing.assert_allclose(start[0].get_facecolor()[0], [1, 0, 0, 1])
    error = cartesian.h - cartesian.h_ref
    units = [plots._scaled(error[:, j], "m")[1] for j in range(3)]
    ylabels = [ax.get_ylabel() for ax in fig.axes[1:]]
    assert ylabels == ["x [m]", f"e_x [{units[0]}]", "y [m]", f"e_y [{units[1]}]", "z [m]",
                       f"e_z [{units[2]}]"]
    np.testing.assert_allclose(fig.axes[2].get_lines()[0].get_ydata(),
                               plots._scaled(error[:, 0], "m")[0])
    assert ax3.get_aspect() == "equal" and ax3.get_adjustable() == "datalim"  # a metre cube
    fig.canvas.draw()  # the limits widen when the axes are drawn
    spans = np.array([abs(high - low) for low, high in (ax3.get_xlim(), ax3.get_ylim(),
                                                        ax3.get_zlim())])
    per_unit = spans / np.asarray(ax3.get_box_aspect())  # metres per unit of box length
    np.testing.assert_allclose(per_unit, per_unit[0], rtol=1e-6)
    assert "cf. paper Fig. 25" in fig.get_suptitle()
    with pytest.raises(ParameterError):
        plots.cartesian_figure(joint)


def test_disturbance_figure(pd_disturbed):
    fig = plots.disturbance_figure(pd_disturbed)
    assert len(fig.axes) == 5
    assert [ax.get_ylabel() for ax in fig.axes] == ["F_dL [N]", "tau_dA [N m]", "tau_d1 [N m]",
                                                    "tau_d2 [N m]", "tau_d3 [N m]"]
    assert "cf. paper Fig. 13" in fig.get_suptitle()
    drawn = np.concatenate([ax.get_lines()[0].get_ydata() for ax in fig.axes])
    assert np.any(drawn != 0)


def test_compare_figure_two_results(joint, pd_disturbed):
    fig = plots.compare_figure([joint, pd_disturbed], "q1")
    assert len(fig.axes) == 3
    assert [ax.get_ylabel() for ax in fig.axes] == ["q1 [rad]", "|Err_q1| [rad]", "tau_1 [N m]"]
    assert fig.axes[1].get_yscale() == "log"
    legend = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert legend == ["bspline", "pd"]
    # position: the reference + one line per run
    assert len(fig.axes[0].get_lines()) == 3
    low, _ = fig.axes[1].get_ylim()
    peak = max(np.nanmax(line.get_ydata()) for line in fig.axes[1].get_lines())
    assert low == pytest.approx(peak * 10.0 ** -plots.DECADES)  # no round-off floor shown
    drawn = fig.axes[1].get_lines()[1].get_ydata()
    error = np.abs(pd_disturbed.e[:, 2])
    np.testing.assert_allclose(drawn[error > 0], error[error > 0])


def test_a_controller_keeps_its_colour_in_every_figure(results):
    def colours(fig) -> dict[str, str]:
        return {line.get_label(): line.get_color() for line in fig.axes[1].get_lines()}

    forward = colours(plots.compare_figure([results["joint"], results["pd"]], "q2"))
    backward = colours(plots.compare_figure([results["pd"], results["joint"]], "q2"))
    assert forward == backward == {name: plots.CONTROLLER_COLORS[name]
                                   for name in ("bspline", "pd")}


@pytest.mark.parametrize("kind", ["cartesian", "pd"])
def test_no_offset_text_crowds_an_error_panel_title(results, kind):
    result = results[kind]
    figures = [plots.axis_figure(result, axis) for axis in AXES]
    if result.cartesian:
        figures.append(plots.cartesian_figure(result))
    for fig in figures:
        fig.canvas.draw()
        for ax in fig.axes:
            if "rr" in ax.get_ylabel() or ax.get_ylabel().startswith("e_"):
                assert ax.yaxis.get_offset_text().get_text() == "", ax.get_title()


def test_compare_labels_made_unique(joint):
    fig = plots.compare_figure([joint, joint], "linear")
    legend = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert len(set(legend)) == 2


def test_save_compare_figures(results, tmp_path):
    joint_files = plots.save_compare_figures([results["joint"], results["pd"]], tmp_path / "j")
    assert [p.name for p in joint_files] == [f"compare_{axis}.png" for axis in AXES]
    cart = plots.save_compare_figures([results["cartesian"], results["cartesian-pd"]],
                                      tmp_path / "c")
    assert {p.name for p in cart} == {f"compare_{a}.png" for a in AXES} | {"compare_ee.png"}
    for folder, files in ((tmp_path / "j", joint_files), (tmp_path / "c", cart)):
        assert {p.name for p in folder.iterdir()} == {p.name for p in files}
    for path in joint_files + cart:
        _assert_png(path)
    with pytest.raises(ParameterError):
        plots.save_compare_figures([], tmp_path / "none")


def test_paper_figure_numbers():
    assert plots.paper_figure_number("scenario1", "bspline", "linear") == 8
    assert plots.paper_figure_number("scenario1", "bspline", "q3") == 12
    assert plots.paper_figure_number("scenario2", "bspline", "q1") == 16
    assert plots.paper_figure_number("scenario2", "pd", "q3") == 23
    assert plots.paper_figure_number("scenario4", "bspline", "q3") == 36
    assert plots.paper_figure_number("scenario4", "bspline", "cartesian") == 31
    assert plots.paper_figure_number("scenario2", "gpi", "disturbances") == 13
    assert plots.paper_figure_number("scenario1", "gpi", "linear") is None


def test_decimation_keeps_extremes_and_bounds_points():
    rng = np.random.default_rng(7)
    y = np.sin(np.linspace(0, 60, 25_201)) + 0.01 * rng.standard_normal(25_201)
    y[12_345], y[20_000] = 5.0, -4.0  # one-sample spikes
    y[100:200] = np.nan
    idx = plots._decimate(y)
    assert len(idx) <= plots.MAX_POINTS + 2
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == len(y) - 1
    assert {12_345, 20_000} <= set(idx.tolist())
    assert np.nanmax(y[idx]) == np.nanmax(y) and np.nanmin(y[idx]) == np.nanmin(y)
    short = np.arange(10.0)
    np.testing.assert_array_equal(plots._decimate(short), np.arange(10))


def test_long_result_lines_are_decimated(joint):
    n = 25_201
    t = np.linspace(0.0, joint.t[-1], n)

    def stretch(a):
        return np.column_stack([np.interp(t, joint.t, a[:, j]) for j in range(a.shape[1])])

    long = dataclasses.replace(
        joint, t=t, p=stretch(joint.p), p_ref=stretch(joint.p_ref), e=stretch(joint.e),
        tau=stretch(joint.tau), v=stretch(joint.v), tau_d=stretch(joint.tau_d),
        diagnostics={k: stretch(v) for k, v in joint.diagnostics.items()})
    fig = plots.axis_figure(long, "q2")
    for ax in fig.axes:
        for line in ax.get_lines():
            assert len(line.get_xdata()) <= plots.MAX_POINTS + 2
