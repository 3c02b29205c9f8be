"""The paper's studies: value parsing, the verdict rules on tables with known answers, and one
study end to end against direct simulation."""
import json

import numpy as np
import pandas as pd
import pytest

from alpc import cli
from alpc.analysis.design_metrics import column_name
from alpc.errors import ParameterError, ScenarioError
from alpc.simulation import simulate
from alpc.studies.paper import STUDIES, StudyResult, parse_values
from alpc.model.derived import derived_quantities
from alpc.parameters import load_parameter_set
from alpc.results import Result
from alpc.studies.paper_report import (VERDICTS, verdict_area_ratio, verdict_input_pressure, verdict_orifice,
                                       verdict_stroke, verdict_waveform)


def test_parse_values_units_and_ranges():
    """Oracle: unit conversion by pint (mm -> m, MPa -> Pa) and the parameter's allowed range."""
    assert parse_values(STUDIES["stroke"], "500mm:1500mm:3") == pytest.approx((0.5, 1.0, 1.5))
    assert parse_values(STUDIES["stroke"], "0.7m,900mm") == pytest.approx((0.7, 0.9))
    assert parse_values(STUDIES["input_pressure"], "0.5MPa:0.7MPa:3") == pytest.approx((5e5, 6e5, 7e5))
    assert parse_values(STUDIES["area_ratio"], "6,8") == pytest.approx((6.0, 8.0))
    with pytest.raises(ParameterError, match="convertor.area_ratio = 1"):
        parse_values(STUDIES["area_ratio"], "1,8")
    with pytest.raises(ParameterError, match="convertor.stroke = 500 has no unit .*write 500mm"):
        parse_values(STUDIES["stroke"], "500:1500:3")  # one rule: a length says its unit
    with pytest.raises(ScenarioError, match="START:STOP:COUNT"):
        parse_values(STUDIES["stroke"], "1:2")
    with pytest.raises(ParameterError, match="wrong unit"):
        parse_values(STUDIES["stroke"], "5kg,6kg")


def _fake(key, x, **columns):
    from alpc.studies.runner import parameter_column

    table = pd.DataFrame({parameter_column(STUDIES[key].parameter): x, "status": "ok",
                          **{column_name(k): v for k, v in columns.items()}})
    return StudyResult(STUDIES[key], table, tuple(x), tuple(x))


def test_stroke_verdict_rules():
    """Known answers: a clear, diminishing rise with falling variances is 'reproduced'; a 0.2 % rise
    is only 'partly reproduced' (direction without magnitude); falling averages are not."""
    x = [0.7, 0.9, 1.1]
    good = _fake("stroke", x, torque_mean=[1.8, 2.0, 2.1], speed_mean=[1600, 1800, 1900],
                 torque_variance=[0.5, 0.4, 0.35], speed_variance=[5e5, 4e5, 3.5e5])
    assert verdict_stroke(good).status == "reproduced"
    weak = _fake("stroke", x, torque_mean=[2.070, 2.073, 2.074], speed_mean=[1870, 1873, 1874],
                 torque_variance=[0.5, 0.4, 0.35], speed_variance=[5e5, 4e5, 3.5e5])
    assert verdict_stroke(weak).status == "partly reproduced"
    bad = _fake("stroke", x, torque_mean=[2.1, 2.0, 1.9], speed_mean=[1900, 1800, 1700],
                torque_variance=[0.3, 0.4, 0.5], speed_variance=[3e5, 4e5, 5e5])
    assert verdict_stroke(bad).status == "not reproduced"


def test_area_ratio_and_pressure_verdict_rules():
    """Known answers: peak at the middle value with a variance dip and vanishing sharp points is
    'reproduced'; a variance range of 22 % fails the 'variance unchanged' criterion (< 10 %)."""
    n = [6.0, 8.0, 10.0]
    peak = _fake("area_ratio", n, torque_mean=[2.0, 2.1, 2.0], torque_variance=[0.4, 0.3, 0.4],
                 torque_sharp_points_per_cycle=[2, 2, 0])
    assert verdict_area_ratio(peak).status == "reproduced"
    p = [5e5, 6e5, 7e5]
    flat = _fake("input_pressure", p, torque_mean=[1.9, 2.0, 2.1], torque_variance=[0.30, 0.31, 0.31],
                 speed_variance=[3e5, 3.1e5, 3.1e5])
    assert verdict_input_pressure(flat).status == "reproduced"
    growing = _fake("input_pressure", p, torque_mean=[1.9, 2.0, 2.1], torque_variance=[0.26, 0.30, 0.33],
                    speed_variance=[3e5, 3.1e5, 3.1e5])
    assert verdict_input_pressure(growing).status == "partly reproduced"


def test_orifice_verdict_rules():
    """Known answers on the fine grid 2.0-4.5 mm with the paper's 2.5/3.0/3.5 mm inside it:
    flow and speed rising, the cycle shortening and the flow gain per step falling is
    'reproduced'; the same with a constant gain (no saturation) or a cycle that does not shorten
    is 'partly reproduced'; a falling flow is 'not reproduced'."""
    x = tuple(np.round(np.arange(2.0, 4.51, 0.5), 3) * 1e-3)
    paper = (2.5e-3, 3.0e-3, 3.5e-3)

    def study(flow, period):
        from alpc.studies.runner import parameter_column

        table = pd.DataFrame({parameter_column(STUDIES["orifice"].parameter): x, "status": "ok",
                              column_name("flow_mean"): flow, column_name("speed_mean"): [100 * q for q in flow],
                              column_name("cycle_period"): period})
        return StudyResult(STUDIES["orifice"], table, x, paper)

    saturating = [30.0 * (1.0 - np.exp(-v / 2.5e-3)) for v in x]   # gains 3.4 ... 1.1 L/min per step
    linear = [10.0 + 4000.0 * v for v in x]                          # gains 2 L/min per step, constant
    shorter = [8.0 - 500.0 * v for v in x]
    assert verdict_orifice(study(saturating, shorter)).status == "reproduced"
    assert "saturating: yes" in verdict_orifice(study(saturating, shorter)).evidence
    assert verdict_orifice(study(linear, shorter)).status == "partly reproduced"
    assert verdict_orifice(study(saturating, [6.0] * len(x))).status == "partly reproduced"
    assert verdict_orifice(study(saturating[::-1], shorter)).status == "not reproduced"
    assert set(VERDICTS) == {"stroke", "area_ratio", "orifice", "input_pressure"}


def _waveform_result(peak_at, fall_time, startup_drop=True):
    """Reversals at 1..9 s (the window's strokes are [3, 4], ..., [8, 9] s). In each stroke the
    torque ramps from 1 to 3 N m until ``peak_at`` of the stroke, then falls linearly back to 1 N m
    over ``fall_time`` [s]. Before the first trigger (0.97 s) the delivery pressure rises to 1.5
    times the motor's breakout pressure at 0.3 s and then drops to half of it (or stays)."""
    pset = load_parameter_set("paper")
    breakout = derived_quantities(pset)["breakout_pressure"]
    t = np.arange(10001) / 1000.0
    phase = t % 1.0
    ramp = 1.0 + 2.0 * np.minimum(phase / peak_at, 1.0)
    torque = np.where(phase <= peak_at, ramp, np.maximum(1.0, 3.0 - 2.0 * (phase - peak_at) / fall_time))
    pressure = np.interp(t, [0.0, 0.3, 0.9, 10.0], [0.0, 1.5, 0.5 if startup_drop else 1.5, 1.0]) * breakout
    reversals = [float(k) for k in range(1, 10)]
    return Result(t=t, signals={"output_torque": torque, "delivery_pressure": pressure}, units={}, descriptions={},
                  reversal_times=reversals, trigger_times=[r - 0.03 for r in reversals], quadratures={},
                  reversal_quadratures=[], statistics={}, parameters=pset, scenario=None, version="test")


def test_waveform_verdict_rules():
    """Known answers for claim 5's criteria: a late peak (0.8 of the stroke) with a fall to half
    within 1 % of the stroke and a start-up pressure peak above breakout that then drops 67 % is
    'reproduced'; a late peak that falls slowly (over 30 % of the stroke), or a start-up peak that
    does not drop, is 'partly reproduced'; peaks early in the stroke (0.3) are 'not reproduced'."""
    good = verdict_waveform(_waveform_result(0.8, 0.01))
    assert good.status == "reproduced"
    assert "6 of 6 strokes peak in their second half, 6 of 6 fall to half their peak" in good.evidence
    slow = verdict_waveform(_waveform_result(0.6, 0.3))
    assert slow.status == "partly reproduced" and "0 of 6 fall to half" in slow.evidence
    assert verdict_waveform(_waveform_result(0.8, 0.01, startup_drop=False)).status == "partly reproduced"
    assert verdict_waveform(_waveform_result(0.3, 0.01)).status == "not reproduced"


def test_orifice_study_end_to_end(tmp_path, capsys):
    """`alpc study orifice --values 2.5,3.5`: tables equal direct simulation of the same designs
    (same metric functions, same scenario) to 1e-9; figures and a self-contained HTML report."""
    out = tmp_path / "study"
    code = cli.main(["study", "orifice", "--values", "2.5mm,3.5mm", "--duration", "30s", "--workers", "1",
                     "--out", str(out), "--no-progress"])
    assert code == 0
    table = pd.read_csv(out / "study_orifice" / "table.csv")
    direct = simulate("paper", duration=30.0).summary()
    assert table[column_name("torque_mean")].iloc[0] == pytest.approx(direct["torque_mean"], rel=1e-9)
    assert table[column_name("flow_mean")].iloc[1] > table[column_name("flow_mean")].iloc[0]
    for name in ("curves.png", "trends.png", "table.parquet"):
        assert (out / "study_orifice" / name).stat().st_size > 0
    page = (out / "report.html").read_text()
    assert "data:image/png;base64," in page and "src=\"study_" not in page
    assert json.loads((out / "verdicts.json").read_text()) == []  # verdicts only for 'paper'


def test_study_bad_values_exit_2(tmp_path, capsys):
    code = cli.main(["study", "stroke", "--values", "700mm:-1100mm:3", "--out", str(tmp_path / "o")])
    assert code == 2
    assert "convertor.stroke" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_one_study_on_given_values_says_its_verdict_or_why_not(tmp_path, capsys):
    """Oracle: the verdict rule needs the paper's three values (docs/studies.md): with them among
    --values the claim's verdict is printed; without them a 'no verdict' line names the missing
    values; either way the time curves of the values run are drawn (curves.png)."""
    out = tmp_path / "with"
    assert cli.main(["study", "stroke", "--values", "700mm,900mm,1100mm", "--no-fine", "--workers", "1",
                     "--no-progress", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "1. A longer stroke gives higher average torque" in printed and "no verdict" not in printed
    out = tmp_path / "without"
    assert cli.main(["study", "stroke", "--values", "600mm,800mm", "--no-fine", "--workers", "1",
                     "--no-progress", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "no verdict: study stroke: the paper's values (700/900/1100 mm) are not all among" in printed
    assert (out / "study_stroke" / "curves.png").stat().st_size > 10_000
