"""Drive cycles: the shipped data against the regulations' published figures, and the CSV reader's
refusals. Oracles: UN GTR No. 15 (WLTC), UN ECE R83 (NEDC), US EPA 40 CFR 86/600 (UDDS, HWFET)
duration, distance and top speed, each to 0.5 %; refusals must name the row and the column."""
import json
import math

import numpy as np
import pytest

from alpc import cli
from alpc.errors import DataError
from alpc.parameters.cycles import SHIPPED, load_cycle, read_cycle_csv

# (duration [s], distance [km], top speed [km/h]) as published by the regulations
REGULATION = {
    "wltc-class1": (1022.0, 3.324 + 4.767, 64.4),     # GTR 15 Annex 1: low 1 + medium 1
    "wltc-class3b": (1800.0, 23.266, 131.3),          # GTR 15 Annex 1: class 3b, four phases
    "nedc": (1180.0, 4 * 1.013 + 6.955, 120.0),       # R83 Annex 4a: 4 x ECE-15 + EUDC
    "udds": (1369.0, 7.45 * 1.609344, 56.7 * 1.609344),   # 40 CFR 86 App. I: 7.45 mi, 56.7 mph
    "hwfet": (765.0, 10.26 * 1.609344, 59.9 * 1.609344),  # 40 CFR 600 App. I: 10.26 mi, 59.9 mph
}


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_cycle_matches_regulation(name):
    """Oracle: the regulation's duration, distance and top speed, 0.5 %; the header cites a source."""
    c = load_cycle(name)
    duration, distance, top = REGULATION[name]
    f = c.figures()
    assert f["duration"] == pytest.approx(duration, rel=5e-3)
    assert f["distance"] == pytest.approx(distance, rel=5e-3)
    assert f["max_speed"] == pytest.approx(top, rel=5e-3)
    assert any("source:" in line for line in c.source)
    assert c.speed[0] == 0.0 and c.speed[-1] == 0.0


def test_nedc_is_four_ece15_and_eudc():
    """Oracle: R83 Annex 4a: ECE-15 is 195 s long, peaks at 50 km/h, covers 1.013 km (0.5 %) and repeats 4 times."""
    c = load_cycle("nedc")
    ece = c.speed[:196]
    for k in range(1, 4):
        np.testing.assert_allclose(c.speed[195 * k:195 * k + 196], ece, atol=1e-9)
    assert ece.max() * 3.6 == pytest.approx(50.0)
    assert np.trapezoid(ece, c.time[:196]) / 1e3 == pytest.approx(1.013, rel=5e-3)  # R83: 1.013 km per ECE-15


def test_constant_and_repeat():
    """Oracle: a constant 50 km/h for 600 s after a ramp covers v*(T - ramp/2); n repeats n times."""
    c = load_cycle("constant:50km/h:600s")
    v = 50 / 3.6
    ramp = c.time[1]
    assert c.distance == pytest.approx(v * (600 - ramp / 2), rel=1e-12)
    w = load_cycle("wltc-class1")
    w3 = w.repeated(3)
    assert w3.duration == pytest.approx(3 * w.duration)
    assert w3.distance == pytest.approx(3 * w.distance, rel=1e-12)


def _write(tmp_path, text):
    p = tmp_path / "cycle.csv"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, match", [
    ("time [s],speed [kg]\n0,0\n1,2\n", r"row 1, column 'speed \[kg\]': unit \[kg\] must be a speed unit"),
    ("time [s],speed [km/h]\n0,0\n1,-2\n", r"row 3, column 'speed \[km/h\]': speed -2 must be >= 0"),
    ("time [s],speed [km/h]\n0,0\n2,3\n2,4\n", r"row 4, column 'time \[s\]': time 2 must be greater"),
    ("# my cycle\ntime [s],velocity [km/h]\n0,0\n", r"row 2: missing column 'speed'"),
    ("time [s],speed [km/h]\n0,0\n1,abc\n", r"row 3, column 'speed \[km/h\]': 'abc' is not a number"),
    ("time [min],speed [mph]\n0,0\n1\n", r"row 3, column 'speed \[mph\]': '' is not a number"),
])
def test_bad_cycle_csv_is_refused_with_row_and_column(tmp_path, text, match):
    """Oracle: the issue's contract: wrong unit, negative speed, non-increasing time, missing column."""
    with pytest.raises(DataError, match=match):
        read_cycle_csv(_write(tmp_path, text))


def test_user_csv_units_are_converted(tmp_path):
    """Oracle: 1 min at 60 mph = 1 mile (trapezoid of a constant)."""
    c = read_cycle_csv(_write(tmp_path, "time [min],speed [mph]\n0,60\n1,60\n"))
    assert c.distance == pytest.approx(1609.344, rel=1e-9)


def test_cli_cycles_list_and_show(capsys):
    """Oracle: the issue's CLI contract (keys of --json) and the same figures as the API."""
    assert cli.main(["cycles", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(SHIPPED)
    assert set(rows[0]) == {"name", "duration", "distance", "max_speed"}
    assert cli.main(["cycles", "show", "nedc"]) == 0
    out = capsys.readouterr().out
    assert "R83" in out and "1180" in out


def test_cli_unknown_cycle_exits_2_with_close_match(capsys):
    """Oracle: bad input -> exit 2, one line, close matches suggested."""
    assert cli.main(["cycles", "show", "wltc-clas1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean wltc-class1" in err[0]


@pytest.mark.parametrize("unit, value, angle", [("%", 8.0, np.arctan(0.08)), ("deg", 4.0, np.radians(4.0)),
                                                ("rad", 0.05, 0.05)])
def test_grade_column_in_its_unit(tmp_path, unit, value, angle):
    """Oracle: the definitions of the units: a grade in % is 100 rise/run (angle = atan(g/100)), deg
    and rad are angles (1e-12); repeats carry the grade along."""
    path = tmp_path / "hill.csv"
    path.write_text(f"time [s],speed [km/h],grade [{unit}]\n0,0,0\n10,30,{value}\n20,30,{value}\n")
    c = read_cycle_csv(path)
    assert c.grade == pytest.approx([0.0, angle, angle], rel=1e-12)
    assert c.repeated(2).grade == pytest.approx([0.0, angle, angle, angle, angle], rel=1e-12)
    assert read_cycle_csv(tmp_path / "hill.csv").speed[1] == pytest.approx(30 / 3.6)


def test_constant_cycle_with_a_grade():
    """Oracle: constant:30km/h:300s:grade=8% is the constant cycle on a road of atan(0.08) throughout
    (1e-12); without a grade the cycle is flat (no grade array)."""
    c = load_cycle("constant:30km/h:300s:grade=8%")
    flat = load_cycle("constant:30km/h:300s")
    np.testing.assert_allclose(c.grade, np.arctan(0.08), rtol=1e-12)
    np.testing.assert_array_equal(c.time, flat.time)
    assert flat.grade is None and np.all(flat.grade_angle == 0.0)
    assert load_cycle("constant:30km/h:300s:grade=3deg").grade[0] == pytest.approx(np.radians(3.0))


@pytest.mark.parametrize("spec, match", [
    ("constant:30km/h:300s:grade=8", r"grade '8' must be a number with % \(100 rise/run\), deg or rad"),
    ("constant:30km/h:300s:grade=50%", r"grade '50%' must be within \+-17.2 deg \(31 %\)"),
    ("constant:30km/h:300s:grade=x%", r"grade 'x%' must be a number with %"),
])
def test_bad_constant_grade(spec, match):
    """Oracle: the error rule: the grade's text, what it must be, where it came from."""
    with pytest.raises(DataError, match=match):
        load_cycle(spec)


@pytest.mark.parametrize("header, row, match", [
    ("grade [m]", "0,0,1", r"row 2, column 'grade \[m\]': unit \[m\] must be \[%\] \(100 rise/run\), \[deg\] or \[rad\]"),
    ("grade [%]", "0,0,x", r"row 3, column 'grade \[%\]': 'x' is not a number"),
    ("grade [%]", "0,0,40", r"row 3, column 'grade \[%\]': grade 40 must be within"),
])
def test_bad_grade_column(tmp_path, header, row, match):
    """Oracle: the CSV reader's rule: a refusal names the row and the column."""
    path = tmp_path / "bad.csv"
    path.write_text(f"# a hill\ntime [s],speed [km/h],{header}\n{row}\n10,5,0\n")
    with pytest.raises(DataError, match=match):
        read_cycle_csv(path)


def test_performance_helpers_on_known_traces():
    """Oracle: traces built with a known answer: v = t (1 m/s^2) reaches 13.889 m/s at 13.889 s
    (linear between samples, 1e-12); a speed rising to 20 m/s at 60 s, dipping to 18 m/s over
    100-105 s and ending at 150 s never has 60 s at 20 m/s (40 s before the dip, 45 s after): it
    holds 18 m/s for 60 s, and 20 m/s for 30 s."""
    from alpc.analysis.performance import held_speed, time_to

    t = np.arange(0.0, 30.0, 0.5)
    assert time_to(t, t.copy(), 50 / 3.6) == pytest.approx(50 / 3.6, rel=1e-12)
    assert time_to(t, t.copy(), 100.0) is None
    t = np.arange(0.0, 150.0, 0.1)
    v = np.minimum(t / 3.0, 20.0)
    v[(t > 100) & (t < 105)] = 18.0
    assert held_speed(t, v)[0] == pytest.approx(18.0)
    assert held_speed(t, v, hold=30.0)[0] == pytest.approx(20.0)


def test_full_command_metrics_on_a_known_trace_and_nan_in_a_sweep_row(monkeypatch):
    """Oracle: a trace with a known answer: v = t / 3 m/s capped at 12 m/s (43.2 km/h) reaches
    30 km/h at 25 s (1e-12), never 50 km/h (None; NaN in the sweep row, so an objective on it
    makes the design infeasible), and holds 43.2 km/h for 60 s (1e-12)."""
    from alpc.analysis.performance import full_command_metrics
    from alpc.studies import acceleration

    t = np.arange(0.0, 240.0 + 1e-9, 0.1)
    v = np.minimum(t / 3.0, 12.0)
    numbers = full_command_metrics(t, v)
    assert numbers["acceleration_time_30"] == pytest.approx(25.0, rel=1e-12)
    assert numbers["acceleration_time_50"] is None
    assert numbers["top_speed"] == pytest.approx(43.2, rel=1e-12)
    monkeypatch.setattr(acceleration, "full_command_drive", lambda pset: (None, full_command_metrics(t, v)))
    row = acceleration.acceleration_metrics(None)
    assert list(row) == ["acceleration_time_30", "acceleration_time_50", "top_speed"]
    assert math.isnan(row["acceleration_time_50"]) and row["acceleration_time_30"] == pytest.approx(25.0, rel=1e-12)


def test_acceleration_flag_travels_with_the_drive_scenario_and_its_columns():
    """Oracle: the scenario's contract: the flag survives pickling (a worker gets it), adds the
    three columns (units of alpc performance) after the drive's and a key to the fingerprint's
    dict only when on (a sweep without it keeps the fingerprint it had before the key existed)."""
    import pickle

    from alpc.models import DriveScenario
    from alpc.studies.spec import metric_units

    on, off = DriveScenario("constant:30km/h:11s", acceleration=True), DriveScenario("constant:30km/h:11s")
    assert pickle.loads(pickle.dumps(on)).acceleration is True and pickle.loads(pickle.dumps(off)).acceleration is False
    assert "acceleration" not in off.to_dict() and on.to_dict()["acceleration"] is True
    units_on, units_off = metric_units(on), metric_units(off)
    assert list(units_on)[len(units_off):] == ["acceleration_time_30", "acceleration_time_50", "top_speed"]
    assert [units_on[n] for n in list(units_on)[len(units_off):]] == ["s", "s", "km/h"]
    with pytest.raises(Exception, match="acceleration = 'yes' must be true or false"):
        DriveScenario("constant:30km/h:11s", acceleration="yes")


def test_a_shipped_cycle_is_read_once_and_cannot_be_changed_by_its_users():
    """Oracle: the contract of the per-process cache of shipped cycles: a second load is the
    same cycle, its arrays refuse writes (so one caller cannot change what the next one drives),
    and they hold the file's values (the CSV read afresh)."""
    from alpc.parameters.cycles import shipped_cycle_path

    first, second = load_cycle("nedc"), load_cycle("nedc", origin="a spec")
    assert second is first
    with pytest.raises(ValueError, match="read-only"):
        first.speed[0] = 1.0
    fresh = read_cycle_csv(shipped_cycle_path("nedc"), name="nedc")
    assert np.array_equal(first.time, fresh.time) and np.array_equal(first.speed, fresh.speed)
