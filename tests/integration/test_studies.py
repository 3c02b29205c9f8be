"""The paper's studies: value parsing, the verdict rules on tables with known answers, and one
study end to end against direct simulation."""
import json

import pandas as pd
import pytest

from alpc import cli
from alpc.analysis.design_metrics import column_name
from alpc.errors import ParameterError, ScenarioError
from alpc.simulation import simulate
from alpc.studies.paper import STUDIES, StudyResult, parse_values
from alpc.studies.paper_report import verdict_area_ratio, verdict_input_pressure, verdict_stroke


def test_parse_values_units_and_ranges():
    """Oracle: unit conversion by pint (mm -> m, MPa -> Pa) and the parameter's allowed range."""
    assert parse_values(STUDIES["stroke"], "500mm:1500mm:3") == pytest.approx((0.5, 1.0, 1.5))
    assert parse_values(STUDIES["stroke"], "0.7m,900mm") == pytest.approx((0.7, 0.9))
    assert parse_values(STUDIES["input_pressure"], "0.5MPa:0.7MPa:3") == pytest.approx((5e5, 6e5, 7e5))
    assert parse_values(STUDIES["area_ratio"], "6,8") == pytest.approx((6.0, 8.0))
    with pytest.raises(ParameterError, match="converter.area_ratio = 1"):
        parse_values(STUDIES["area_ratio"], "1,8")
    with pytest.raises(ParameterError, match="converter.stroke = 500 has no unit .*write 500mm"):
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


def test_orifice_study_end_to_end(tmp_path, capsys):
    """`alpc study orifice --values 2.5,3.5`: tables equal direct simulation of the same designs
    (same metric functions, same scenario) to 1e-9; figures and a self-contained HTML report."""
    out = tmp_path / "study"
    code = cli.main(["study", "orifice", "--values", "2.5mm,3.5mm", "--duration", "30s", "--workers", "1",
                     "--out", str(out), "--quiet"])
    assert code == 0
    table = pd.read_csv(out / "study_orifice" / "table.csv")
    direct = simulate("paper", duration=30.0).summary()
    assert table[column_name("torque_mean")].iloc[0] == pytest.approx(direct["mean_torque_Nm"], rel=1e-9)
    assert table[column_name("flow_mean")].iloc[1] > table[column_name("flow_mean")].iloc[0]
    for name in ("curves.png", "trends.png", "table.parquet"):
        assert (out / "study_orifice" / name).stat().st_size > 0
    page = (out / "report.html").read_text()
    assert "data:image/png;base64," in page and "src=\"study_" not in page
    assert json.loads((out / "verdicts.json").read_text()) == []  # verdicts only for 'paper'


def test_study_bad_values_exit_2(tmp_path, capsys):
    code = cli.main(["study", "stroke", "--values", "700mm:-1100mm:3", "--out", str(tmp_path / "o")])
    assert code == 2
    assert "converter.stroke" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
