"""The renaming of issue 17 changes names, not numbers: every number that the tree before it wrote
(``tests/data/baseline``, made by commit 2a9d0ff with the commands of its README) is written again
by today's tree under its new name.

Oracle: the files of the tree before the change. Tolerance: integers and text exactly; floats
within the integration's error, since the structured Newton solver and the cheaper powers in the
flow laws changed the round-off, so CVODE takes other steps and every number moves within what the
tolerances allow (a pure round-off change, LAPACK's LU for SUNDIALS' own in the old tree, moves them
as far): summaries, tables, explorer rows and FMU outputs within 1e-4 relative (100 times the
convertor's rtol, 10 times the car's; measured: 1.2e-5 for the convertor's cycle variances), the
near-zero residuals of :data:`RESIDUALS` within an absolute amount in their unit, a sampled
signal's extremes (``*_min``, ``*_max``) within 1e-3; a time series sample moves with the reversal
times it follows (microseconds), so 99 % of each column's samples lie within 1 % of the column's
largest magnitude and its mean within 0.1 %. The CVODE work counts in the summaries are not
compared (tests/integration/test_work_budget.py checks them). Figures are not compared: their
labels change with the names by design, and their data are the signals compared here.

The car has since changed on purpose (docs/theory/vehicle.md: the regulator's cold air, the tank's
wall, the motor's losses, regeneration, a cold tank ending the drive), each behind a parameter;
its entries are driven with those switched off (``city-car-0.2.toml``: the car as 0.2 drove it),
and compared at the car's own solver tolerance: the new states and integrals (the wall, the
regeneration accumulator, four energy accounts) stay constant, but they join CVODE's error norm
(a root mean square over every component), so the steps differ and every number moves within the
car's rtol 1e-5 (measured: 1.4e-5 relative on the summary at most, 2e-4 absolute on the small
ratings in %). Its summary and sweep rows are compared within 1e-4 relative or 1e-3 absolute, and
its time series only in the slow columns (distance, speeds, the tank's state), within 1e-4 of each
column's largest value: a valve reversal a few microseconds earlier moves a sample of the
convertor's fast flows by up to 18 % of their range.
"""
from __future__ import annotations

import csv
import json
import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from alpc.cli import main
from alpc.parameters.renames import SECTIONS

BASELINE = Path(__file__).parents[1] / "data" / "baseline"

#: today's name of every summary key, table column, explorer row and FMU variable that issue 17
#: renamed (a name not listed kept its name; parameter sections follow alpc.parameters.renames)
RENAMED: dict[str, str] = {
    # the convertor's summary: the metric's name is the key, no unit in a name
    "mean_torque_Nm": "torque_mean", "variance_torque": "torque_variance", "mean_speed_rpm": "speed_mean",
    "variance_speed": "speed_variance", "mean_flow_lpm": "flow_mean", "variance_flow": "flow_variance",
    "mean_pressure_MPa": "pressure_mean", "variance_pressure": "pressure_variance", "peak_pressure_MPa": "pressure_max",
    "cycle_period_s": "cycle_period", "air_mass_per_cycle_kg": "air_mass_per_cycle",
    "peak_pressure_whole_run_MPa": "pressure_max_whole_run", "air_mass_used_kg": "air_mass_used",
    "reversal_times_s": "reversal_times", "metric_window_s": "metric_window",
    **{f"cycle_{stat}_{key}": f"{key}_cycle_{stat}" for stat in ("means", "variances")
       for key in ("torque", "speed", "flow", "pressure")},
    # the convertor's load work was its shaft work (after the motor's friction)
    "load_work_per_cycle": "shaft_work_per_cycle", "efficiency_load_over_air_exergy": "efficiency_shaft_over_air_exergy",
    # the car's summary and sweep columns
    "distance_km": "distance_driven", "duration_s": "duration", "range_km": "range",
    "tank_initial_air_kg": "tank_initial_air_mass", "air_used_kg": "air_mass_used",
    "air_per_km_g": "air_mass_per_distance", "tank_pressure_end_MPa": "tank_pressure_end_gauge",
    "tank_temperature_min_K": "tank_temperature_min", "Wh_per_km": "tank_exergy_per_distance",
    "wheel_Wh_per_km": "wheel_work_per_distance", "time_outside_band_s": "time_outside_band", "rmsse_kmh": "rmsse",
    "energy_rating_pct": "energy_rating", "distance_rating_pct": "distance_rating",
    "inertial_work_rating_pct": "inertial_work_rating",
    **{f"{stage}_kJ": stage for stage in ("tank_exergy_used", "tank_exergy_change", "convertor_air_exergy",
                                           "hydraulic_work", "wheel_work", "wheel_drag_work", "brake_work",
                                           "road_load_work", "kinetic_energy_change")},
    "supply_exergy_kJ": "supply_air_exergy", "shaft_work_kJ": "motoring_shaft_work",
    "supply_exergy_per_tank_exergy_used": "supply_air_exergy_per_tank_exergy_used",
    "convertor_air_exergy_per_supply_exergy": "convertor_air_exergy_per_supply_air_exergy",
    "shaft_work_per_hydraulic_work": "motoring_shaft_work_per_hydraulic_work",
    "wheel_work_per_shaft_work": "wheel_work_per_motoring_shaft_work",
    # signals: a pressure that exists gauge and absolute says which
    "supply_pressure": "supply_pressure_abs", "tank_pressure": "tank_pressure_abs",
    # the FMU's variables: the signal's name, the input's reference
    "air_mass_flow": "supply_mass_flow",
}
RENAMED_FMU = {"supply_pressure": "supply_pressure_gauge"}  # the input (gauge), not the signal

#: nested tables of the old summaries, now flat: {old table: today's key of each entry}
FLATTENED = {"losses_kJ": "{}_loss", "losses_Wh_per_km": "{}_loss_per_distance", "efficiencies": "{}",
             "stall": "stall_{}"}
STALL = {"delivery_pressure_reached_MPa": "delivery_pressure_reached", "load_needs_MPa": "load_needs",
         "static_limit_MPa": "static_limit"}

#: entries that say how or when a run was made, not what it gave; ``variance_units`` became the
#: summary's ``units`` (checked by tests/unit/test_results.py against the catalogue)
VOLATILE = {"wall_time_s", "wall_s", "alpc_version", "parameter_source", "variance_units",
            # CVODE's work, which the structured Newton solver cut (tests/integration/test_work_budget.py)
            "steps", "rhs_evaluations", "jacobian_rhs_evaluations", "jacobian_evaluations", "linear_solver_setups",
            "error_test_failures", "nonlinear_convergence_failures", "root_evaluations"}

#: the explorer's rows now give each number in its catalogue unit: (old unit, new unit): factor
UNIT_CHANGES = {("g", "kg"): 1e-3, ("%", "-"): 1e-2}

REL, ABS = 1e-4, 1e-12
#: differences of large terms that are near zero, each within an absolute amount in its unit (the
#: large terms' rtol: balances and storage changes in kJ, ratings in %); measured within a third
RESIDUALS = {"wheel_balance_error": 1e-4, "supply_line_storage_loss": 0.03, "supply_line_storage_loss_per_distance": 0.004,
             "kinetic_energy_change": 1e-4, "energy_rating": 3e-3, "inertial_work_rating": 3e-3, "distance_rating": 3e-3}
SERIES_SHARE, SERIES_SPAN, SERIES_MEAN = 0.99, 1e-2, 1e-3
EXTREME_REL = 1e-3  # a sampled signal's minimum or maximum sits at a transient (measured: 3.4e-4)
#: the car's entries: its set with the features of 0.2 and the tolerance of its solver (module docstring)
CAR_SET = BASELINE / "city-car-0.2.toml"
CAR_REL, CAR_ABS = 1e-4, 1e-3
#: the columns of the car's time series compared (its states and integrals, slow by nature)
CAR_SLOW = ("time", "distance", "vehicle_speed", "reference_speed", "tank_pressure", "tank_temperature",
            "tank_air_mass")


def new_name(old: str) -> str:
    section, dot, rest = old.partition(".")
    if dot and section in SECTIONS:
        return f"{SECTIONS[section]}.{rest}"
    return RENAMED.get(old, old)


def assert_same(old, new, where: str, rel: float = REL, abs_: float = ABS) -> None:
    """``new`` holds every entry of ``old`` under its new name, with the same value (floats within
    ``rel`` relative or ``abs_`` absolute)."""
    if isinstance(old, dict):
        assert isinstance(new, dict), f"{where}: a table became {new!r}"
        for key, value in old.items():
            if key in VOLATILE:
                continue
            if key in FLATTENED and isinstance(value, dict):
                for inner, entry in value.items():
                    flat = FLATTENED[key].format(STALL.get(inner, new_name(inner)))
                    assert flat in new, f"{where}: {key}.{inner} (now {flat!r}) is missing"
                    assert_same(entry, new[flat], f"{where}.{flat}", rel, abs_)
                continue
            renamed = new_name(key)
            assert renamed in new, f"{where}: {key!r} (now {renamed!r}) is missing; found {sorted(new)}"
            assert_same(value, new[renamed], f"{where}.{renamed}", rel, abs_)
    elif isinstance(old, list):
        assert isinstance(new, list) and len(new) == len(old), f"{where}: {len(old)} entries became {new!r}"
        for k, (a, b) in enumerate(zip(old, new)):
            assert_same(a, b, f"{where}[{k}]", rel, abs_)
    elif isinstance(old, float) or isinstance(new, float):
        if old is None or new is None or (isinstance(old, float) and math.isnan(old)):
            # JSON has no NaN: today's summary writes an undefined number as None
            undefined = lambda v: v is None or (isinstance(v, float) and math.isnan(v))  # noqa: E731
            assert undefined(old) and undefined(new), f"{where}: {old!r} became {new!r}"
        elif math.isnan(float(old)):
            assert math.isnan(float(new)), f"{where}: NaN became {new!r}"
        else:
            key = where.rsplit(".", 1)[-1].split("[")[0].split(":")[-1]
            rel_ = max(rel, EXTREME_REL) if key.endswith(("_min", "_max")) else rel
            assert new == pytest.approx(old, rel=rel_, abs=max(abs_, RESIDUALS.get(key, 0.0))), \
                f"{where}: {old!r} became {new!r}"
    elif isinstance(old, str) and isinstance(new, str):
        assert new_name(old) == new or old == new, f"{where}: {old!r} became {new!r}"
    else:
        assert new == old, f"{where}: {old!r} became {new!r}"


def _float(text: str):
    try:
        return float(text) if text != "" else math.nan
    except ValueError:
        return text


def read_table(path: Path) -> dict[str, list]:
    """A CSV as {name: values}, the unit of each header kept beside its name."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    columns = {}
    for k, header in enumerate(rows[0]):
        name, _, unit = header.partition(" [")
        columns[name] = {"unit": unit.rstrip("]"), "values": [_float(row[k]) for row in rows[1:]]}
    return columns


def assert_same_series(old: list, new: list, where: str) -> None:
    """A time series column: as many samples, SERIES_SHARE of them within SERIES_SPAN of the
    column's largest magnitude, the mean within SERIES_MEAN of it."""
    assert len(new) == len(old), f"{where}: {len(old)} samples became {len(new)}"
    a, b = np.array(old, dtype=float), np.array(new, dtype=float)
    assert np.array_equal(np.isnan(a), np.isnan(b)), f"{where}: undefined samples moved"
    a, b = a[~np.isnan(a)], b[~np.isnan(b)]
    if not len(a):
        return
    span = max(float(np.max(np.abs(a))), 1e-300)
    share = float(np.mean(np.abs(a - b) <= SERIES_SPAN * span + ABS))
    assert share >= SERIES_SHARE, f"{where}: only {share:.1%} of the samples within {SERIES_SPAN:g} of {span:g}"
    assert abs(float(np.mean(a - b))) <= SERIES_MEAN * span + ABS, f"{where}: the mean moved"


def assert_same_table(old_path: Path, new_columns: dict, thin: int = 1, rel: float = REL, abs_: float = ABS,
                      only=None, scaled: float = 0.0, series: bool = False) -> None:
    """Every column of the old table in the new one under its new name (``only``: those columns),
    the floats within ``rel`` or ``abs_``, or ``scaled`` times the column's largest magnitude; a
    time ``series`` column by :func:`assert_same_series`."""
    old = read_table(old_path)
    for name, column in old.items():
        if name in VOLATILE or (only is not None and name not in only):
            continue
        renamed = new_name(name)
        assert renamed in new_columns, f"{old_path.name}: column {name!r} (now {renamed!r}) is missing"
        values = new_columns[renamed]["values"][::thin]
        if name == "design_id":  # its digest part hashes the parameter names, which changed
            column = {"values": [v.split("-")[0] for v in column["values"]]}
            values = [v.split("-")[0] for v in values]
        if series and name != "time" and all(isinstance(v, float) for v in column["values"]):
            assert_same_series(column["values"], values, f"{old_path.name}:{renamed}")
            continue
        numbers = [abs(v) for v in column["values"] if isinstance(v, float) and math.isfinite(v)]
        tolerance = max(abs_, scaled * max(numbers, default=0.0))
        assert_same(column["values"], values, f"{old_path.name}:{renamed}", rel, tolerance)


def run(*argv: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)  # today's files and options use today's names
        assert main(list(argv)) == 0


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    work = tmp_path_factory.mktemp("baseline")
    shutil.copy(BASELINE / "short_cycle.csv", work / "short.csv")  # its name was short.csv (the cycle's name)
    for name in ("inputs.csv", "sweep_convertor.toml", "sweep_drive.toml"):
        shutil.copy(BASELINE / name, work / name)
    for name in ("sweep_convertor.toml", "sweep_drive.toml"):  # the specs as a user would write them today
        text = (work / name).read_text()
        for old, new in SECTIONS.items():
            text = text.replace(f'"{old}.', f'"{new}.')
        (work / name).write_text(text.replace('base = "city-car"', f'base = "{CAR_SET.as_posix()}"'))
    text = (work / "inputs.csv").read_text()  # and the input schedule
    (work / "inputs.csv").write_text(text.replace("supply_pressure [", "supply_pressure_gauge ["))
    return work


def test_simulate_paper(folder):
    """``alpc simulate`` of the default set: summary and time series (every 100th sample)."""
    run("simulate", "--out", str(folder / "sim"), "--no-plot")
    assert_same(json.loads((BASELINE / "simulate_paper_summary.json").read_text()),
                json.loads((folder / "sim" / "summary.json").read_text()), "summary")
    assert_same_table(BASELINE / "simulate_paper_timeseries.csv", read_table(folder / "sim" / "timeseries.csv"), 100,
                      series=True)


def test_simulate_experiment_and_inputs(folder):
    """The test-station set at a 5 ms output step, and a run with an input schedule."""
    run("simulate", "--params", "paper-experiment", "--duration", "20s", "--output-step", "5ms",
        "--out", str(folder / "exp"), "--no-plot")
    assert_same(json.loads((BASELINE / "simulate_experiment_summary.json").read_text()),
                json.loads((folder / "exp" / "summary.json").read_text()), "summary")
    run("simulate", "--input", str(folder / "inputs.csv"), "--duration", "20s", "--out", str(folder / "inp"),
        "--no-plot")
    assert_same(json.loads((BASELINE / "simulate_inputs_summary.json").read_text()),
                json.loads((folder / "inp" / "summary.json").read_text()), "summary")
    assert_same_table(BASELINE / "simulate_inputs_timeseries.csv", read_table(folder / "inp" / "timeseries.csv"), 200,
                      series=True)


def test_drive(folder):
    """``alpc drive`` of the city car (as 0.2 drove it: module docstring) twice over the first 200 s
    of WLTC class 1."""
    run("drive", "--params", str(CAR_SET), "--cycle", str(folder / "short.csv"), "--repeat", "2", "--out",
        str(folder / "drv"), "--no-plot")
    summary = json.loads((folder / "drv" / "summary.json").read_text())
    assert summary["parameter_set"] == "city-car-0.2"
    old = json.loads((BASELINE / "drive_short_summary.json").read_text())
    old["parameter_set"] = "city-car-0.2"  # the set of 0.2's features, by its own name
    old.pop("parameters", None)  # compared below, less the new ones
    old.pop("solver", None)  # the steps differ by design (module docstring)
    assert_same(old, summary, "summary", CAR_REL, CAR_ABS)
    old_parameters = json.loads((BASELINE / "drive_short_summary.json").read_text()).get("parameters", {})
    old_parameters["tank.gas_model"] = "peng-robinson"  # 0.2's "real" gas, by today's name (city-car-0.2.toml)
    assert_same(old_parameters, summary["parameters"], "summary.parameters")
    assert_same_table(BASELINE / "drive_short_timeseries.csv", read_table(folder / "drv" / "timeseries.csv"), 20,
                      CAR_REL, CAR_ABS, only=CAR_SLOW, scaled=CAR_REL)


@pytest.mark.parametrize("spec, table", [("sweep_convertor.toml", "sweep_convertor.csv"),
                                         ("sweep_drive.toml", "sweep_drive.csv")])
def test_sweeps(folder, spec, table, monkeypatch):
    """A sweep of the convertor and one of the car: every column of every row."""
    monkeypatch.chdir(folder)  # the drive spec names its cycle file relative to where it runs
    run("sweep", spec, "--out", str(folder / f"out-{table}"), "--workers", "1")
    car = table == "sweep_drive.csv"
    assert_same_table(BASELINE / table, read_table(folder / f"out-{table}" / "sweep.csv"), 1,
                      *((CAR_REL, CAR_ABS) if car else (REL, ABS)))


def test_explorer_rows():
    """The explorer's metric table of the default design."""
    from alpc.explore.core import explore

    old = json.loads((BASELINE / "explore_rows.json").read_text())
    rows = {m.key: m for m in explore("paper").metrics}
    for row in old:
        key = new_name(row["key"])
        assert key in rows, f"explorer row {row['key']!r} (now {key!r}) is missing"
        factor = 1.0 if rows[key].unit == row["unit"] else UNIT_CHANGES[(row["unit"], rows[key].unit)]
        assert rows[key].value == pytest.approx(row["value"] * factor, rel=REL, abs=ABS)


def test_fmu(tmp_path):
    """The FMU of set ``paper`` in FMPy: the same variables under their new names, the same
    outputs every 0.5 s over 6 s."""
    pytest.importorskip("pythonfmu", reason="the FMU needs the fmu extra (installed by .[test])")
    from fmpy import read_model_description, simulate_fmu

    from alpc.fmu import build_fmu
    from alpc.parameters import load_parameter_set

    old = json.loads((BASELINE / "fmu_paper.json").read_text())
    path = tmp_path / "paper.fmu"
    build_fmu(load_parameter_set("paper"), path)
    variables = {v.name: (v.causality, getattr(v, "unit", None)) for v in read_model_description(path).modelVariables}
    rename = lambda name: RENAMED_FMU.get(name, new_name(name))  # noqa: E731
    for name, causality, unit in old["variables"]:
        assert variables.get(rename(name)) == (causality, unit), f"FMU variable {name} (now {rename(name)})"
    outputs = simulate_fmu(str(path), stop_time=6.0, output_interval=0.5, step_size=0.01)
    for name, values in old["outputs"].items():
        assert_same(values, outputs[rename(name)].tolist(), f"fmu:{rename(name)}")
