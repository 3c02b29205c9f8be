"""Calibration by weighted least squares (alpc.measured.calibration), end to end on synthetic records.

Oracles: records simulated with known parameter values (the truth) and read through noisy,
quantising sensors; the fit must find the truth from a start 40-45 % off. Tolerances are stated
per test. Identifiability is checked on a pair the sensitivity study found degenerate
(friction.coulomb vs friction.viscous: correlation -0.99).
"""
import runpy
from pathlib import Path

import pytest

from alpc.measured.calibration import calibrate, resolve_free_parameters
from alpc.measured.calibration_report import write_calibration
from alpc.data.make_synthetic import make, sensor_model
from alpc.errors import ParameterError
from alpc.measured.records import read_measurements
from alpc.parameters import load_parameter_set

TRUTH = {"load.damping": 0.0095, "friction.coulomb": 120.0}  # SI; paper-experiment has 0.008 and 100
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def recovery(tmp_path_factory):
    """Record: 15 s of paper-experiment with TRUTH, flow lag 50 ms + noise 0.15 L/min, 60 pulse/rev
    encoder over 10 ms, pressure noise 5 kPa, logger 0.25 s ahead. Start: damping +45 %, Coulomb -40 %."""
    folder = tmp_path_factory.mktemp("recovery")
    path = make(folder / "rig.csv", truth={"load.damping": "0.0095 N*m*s/rad", "friction.coulomb": "120 N"},
                duration=15.0, seed=11)
    record = read_measurements(path)
    start = load_parameter_set("paper-experiment").with_values({"load.damping": 0.0095 * 1.45,
                                                                 "friction.coulomb": 120.0 * 0.6})
    free = resolve_free_parameters(start, list(TRUTH))
    return record, free, calibrate(record, start, free, sensor_model()), folder


def test_recovers_known_parameters_within_tolerance_and_interval(recovery):
    """Oracle: TRUTH. Tolerance: 1 % relative (observed about 0.2 %), and the truth inside the
    reported 95 % interval; the time offset within 2 ms of the 0.25 s put in."""
    record, free, cal, _ = recovery
    assert cal.statistics["success"], cal.statistics["message"]
    for name, true in TRUTH.items():
        assert cal.estimates[name] == pytest.approx(true, rel=0.01), name
        low, high = cal.confidence_intervals[name]
        assert low <= true <= high, (name, cal.estimates[name], cal.standard_errors[name])
        assert 0 < cal.standard_errors[name] < 0.01 * true
    assert cal.offset == pytest.approx(0.25, abs=0.002)
    assert not cal.warnings, cal.warnings
    for name in cal.signals:
        assert cal.after.signals[name].metrics["r2"] > max(0.97, cal.before.signals[name].metrics["r2"])
    assert cal.statistics["simulations"] < 400  # work budget: about 2 s


def test_calibrated_file_reads_back_with_provenance(recovery):
    """Oracle: the written TOML round-trips through load_parameter_set (values to 10 digits) and
    carries the data file, its sha256, the signals, the date, the version and the fit."""
    record, free, cal, folder = recovery
    (folder / "out").mkdir()
    written = write_calibration(cal, folder / "out", figures=False)
    names = {p.name for p in written}
    assert {"calibrated.toml", "calibration.md", "calibration.html", "calibration.json"} <= names
    pset = load_parameter_set(folder / "out" / "calibrated.toml")
    for name in TRUTH:
        assert pset[name] == pytest.approx(cal.estimates[name], rel=1e-9)
        assert "calibrated to rig.csv" in pset.source_of(name)
    source = pset.source
    assert source["calibration_data_sha256"] == record.sha256
    assert source["calibration_signals"] == "motor_flow, motor_speed, delivery_pressure"
    assert source["calibration_alpc_version"] and source["calibration_date"][:2] == "20"
    assert "NRMSE" in source["calibration_fit"] and "load.damping" in source["calibration_estimates"]
    report = (folder / "out" / "calibration.md").read_text()
    assert "Correlations of the estimates" in report and "RMSE before" in report and "standard error" in report


def test_degenerate_pair_is_flagged_not_identifiable(tmp_path):
    """Oracle: Coulomb and viscous friction act almost alike over a stroke (sensitivity study:
    correlation -0.99), so the fit must warn with |correlation| > 0.95."""
    path = make(tmp_path / "rig.csv", truth={}, duration=12.0, seed=5)
    pset = load_parameter_set("paper-experiment")
    free = resolve_free_parameters(pset, ["friction.coulomb", "friction.viscous"],
                                   starts={"friction.coulomb": "70 N", "friction.viscous": "300 N*s/m"})
    cal = calibrate(read_measurements(path), pset, free, sensor_model(), stages=1)
    i, j = cal.labels.index("friction.coulomb"), cal.labels.index("friction.viscous")
    assert abs(cal.correlation[i, j]) > 0.95
    assert any("not separately identifiable" in w for w in cal.warnings), cal.warnings


def test_free_parameter_checks():
    """Oracle: the issue's bad-input list for free parameters and the bound rules (start/3..3*start
    within the allowed range; narrowed so friction.coulomb <= friction.static = 150 N)."""
    pset = load_parameter_set("paper-experiment")
    cases = {
        ("friction.colomb",): "did you mean friction.coulomb",
        ("load.stiffness",): "starts at 0, so it has no default bounds",
        ("accumulator.enabled",): "cannot be fitted",
        ("load.damping", "load.damping"): "twice",
        (): "at least one",
    }
    for names, fragment in cases.items():
        with pytest.raises(ParameterError, match=fragment):
            resolve_free_parameters(pset, list(names))
    with pytest.raises(ParameterError, match="outside the allowed range"):
        resolve_free_parameters(pset, ["hydraulics.orifice_discharge_coefficient"],
                                {"hydraulics.orifice_discharge_coefficient": "0.5:1.5"})
    with pytest.raises(ParameterError, match="LOW:HIGH"):
        resolve_free_parameters(pset, ["load.damping"], {"load.damping": "0.01"})
    with pytest.raises(ParameterError, match="not among the free"):
        resolve_free_parameters(pset, ["load.damping"], {"friction.coulomb": "1:2 N"})
    with pytest.raises(ParameterError, match="invalid set"):
        resolve_free_parameters(pset, ["friction.coulomb"], {"friction.coulomb": "50:200 N"})
    (damping, coulomb, cd) = resolve_free_parameters(
        pset, ["load.damping", "friction.coulomb", "hydraulics.orifice_discharge_coefficient"],
        {"load.damping": "1e-3:0.05 N*m*s/rad"}, {"friction.coulomb": "90 N"})
    assert (damping.low, damping.high, damping.start) == (1e-3, 0.05, 0.008)
    assert coulomb.start == 90.0 and coulomb.low == pytest.approx(30.0)
    assert coulomb.high == pytest.approx(150.0, abs=1e-6)  # narrowed from 270 N to friction.static
    assert cd.low == pytest.approx(0.62 / 3) and cd.high == 1.0  # 3 * 0.62 cut to the allowed 1


def test_calibrate_demo_example(tmp_path):
    """Oracle: the shipped SYNTHETIC record was made with load.damping 0.0095 N m s/rad,
    C_d 0.58, Coulomb 120 N (data/README.md). Tolerance: 0.5 % for the damping and C_d,
    3 % for Coulomb friction, the weakest direction (observed 0.02 %, 0.05 %, 1.4 % with the
    entrained-air law and the record regenerated with it; 0.02 %, 0.06 %, 1.6 % before)."""
    module = runpy.run_path(str(EXAMPLES / "calibrate_demo.py"))
    rows, cal = module["main"](tmp_path)
    tolerance = {"load.damping": 0.005, "hydraulics.orifice_discharge_coefficient": 0.005, "friction.coulomb": 0.03}
    for name, start, true, fitted, error in rows:
        assert fitted == pytest.approx(true, rel=tolerance[name]), name
    assert (tmp_path / "calibration" / "calibration.html").stat().st_size > 50_000
    assert (tmp_path / "validation" / "report.html").stat().st_size > 50_000
