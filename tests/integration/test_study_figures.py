"""The paper's studies as a new user reads them: each grid point run once, legends that name the
symbol, time figures that show working cycles rather than the start-up spike, and a report that
says what it cannot compare. Oracles: exact arithmetic of the grids (0.5 + 0.1 MPa is 0.6 MPa to
1e-9 relative), the averaging window's cycle times, and the runs' own start-up peaks."""
import math

import numpy as np
import pytest

import alpc
from alpc.analysis.design_metrics import window_cycles
from alpc.studies.paper import STUDIES, StudyResult, default_values, unique_values
from alpc.studies.paper_report import curve_label, curve_window, plot_curves, provenance_text


@pytest.mark.parametrize("key", list(STUDIES))
def test_each_default_grid_point_runs_once(key):
    """Oracle: the paper's values and the fine grid merged, no two within 1e-9 relative, and the
    paper's values present exactly (0.6 MPa, not 0.6000000000000001 MPa)."""
    values = default_values(STUDIES[key])
    gaps = np.diff(values) / np.asarray(values[1:])
    assert np.all(gaps > 1e-9), values
    study = STUDIES[key]
    factor = values[0] / study.fine_grid[0]
    for v in study.paper_values:
        assert sum(math.isclose(x, v * factor, rel_tol=1e-9) for x in values) == 1
    if key == "input_pressure":
        assert len(values) == 9 and 600000.0 in values and 700000.0 in values


def test_unique_values_keeps_the_preferred_copy():
    """Oracle: 0.1 * 6 = 0.6000000000000001 in binary floating point; the paper's 0.6 is kept."""
    assert unique_values([0.1 * 6, 0.5, 0.6, 0.7], prefer=(0.6,)) == (0.5, 0.6, 0.7)


@pytest.fixture(scope="module")
def pressure_study():
    study = STUDIES["input_pressure"]
    base = alpc.load_parameter_set("paper")
    scenario = alpc.Scenario(duration=30.0)
    curves = {v: alpc.simulate(base.with_values({study.parameter: v}), scenario) for v in (5e5, 7e5)}
    return StudyResult(study, None, (5e5, 7e5), (5e5, 7e5), curves, scenario)


def test_curve_figure_shows_working_cycles_with_named_legends(pressure_study):
    """Oracle: each row spans the first CURVE_CYCLES cycles of the averaging window (the cycle
    after start-up onward); the torque axis ends below the run's start-up peak, which the panel
    states; labels carry the symbol and gauge reference."""
    import matplotlib.pyplot as plt

    assert curve_label(pressure_study, 5e5) == "p_in = 0.5 MPa (gauge)"
    fig = plot_curves(pressure_study)
    axes = np.array(fig.axes).reshape(2, 2)
    for row, (value, result) in enumerate(sorted(pressure_study.curves.items())):
        windows = window_cycles(result)
        assert axes[row, 0].get_xlim() == pytest.approx((windows[0][0], windows[1][1]))
        assert curve_window(result) == pytest.approx((windows[0][0], windows[1][1]))
        assert axes[row, 0].get_title(loc="left").startswith(curve_label(pressure_study, value))
        startup = result["output_torque"][result.t < windows[0][0]].max()
        assert axes[row, 0].get_ylim()[1] < startup
        note = axes[row, 0].get_title(loc="right")
        assert "start-up peak" in note and f"{startup:.4g}" in note
    plt.close(fig)


def test_report_gives_date_scenario_and_what_it_cannot_compare(pressure_study):
    """Oracle: the scenario the runs used, today's date (UTC) and the statement on magnitudes."""
    from datetime import datetime, timezone

    text = provenance_text({"input_pressure": pressure_study})
    assert f"{datetime.now(timezone.utc):%Y-%m-%d}" in text
    assert "every run 30 s simulated, output step 1 ms" in text
    assert "figures (their data) are not available" in text and "magnitudes" in text
