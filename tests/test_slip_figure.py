"""A contact run's slip figure (``slip.png``): per wheel the lateral and longitudinal slip and
the normal force, and the lateral slip of O, drawn from the run's plant series itself."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_pin.errors import ParameterError
from mobman_pin.results.figures import save_figures, slip_figure
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.sim.run import run_scenario


@pytest.fixture(scope="module")
def contact_run():
    return run_scenario("scenario2", controller="pd", plant=ContactPlant(friction=0.5),
                        duration=0.6, progress=False)


def test_the_slip_figure_draws_every_wheels_measured_series(contact_run):
    series = contact_run.plant_series
    fig = slip_figure(contact_run)
    panels = [ax for ax in fig.axes if ax.get_lines()]
    assert len(panels) == 4 and len(series.wheels) == 4
    for ax, kind in zip(panels, ("slip_lateral", "slip_longitudinal", "normal_force")):
        lines = ax.get_lines()
        assert [line.get_label() for line in lines] == list(series.wheels)
        for line, wheel in zip(lines, series.wheels):
            np.testing.assert_array_equal(line.get_xdata(), series.t)
            np.testing.assert_array_equal(line.get_ydata(), series[f"{kind}_{wheel}"])
    np.testing.assert_array_equal(panels[3].get_lines()[0].get_ydata(), series["slip_lateral_O"])
    assert np.all(series["normal_force_" + series.wheels[0]] > 0)  # on the ground: a real run
    assert "friction 0.5" in fig._suptitle.get_text()


def test_contact_runs_save_a_slip_figure_beside_the_error_figures(contact_run, tmp_path):
    names = {p.name for p in save_figures(contact_run, tmp_path / "contact")}
    assert "slip.png" in names and "axis_q1.png" in names
    reduced = run_scenario("scenario2", controller="pd", duration=0.2, progress=False)
    assert "slip.png" not in {p.name for p in save_figures(reduced, tmp_path / "reduced")}
    with pytest.raises(ParameterError, match="contact plant"):
        slip_figure(reduced)
