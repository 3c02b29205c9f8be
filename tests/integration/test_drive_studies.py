"""``alpc optimize``, ``alpc sensitivity`` and ``alpc study`` on drive scenarios: a spec's [drive]
table (or ``alpc study --drive CYCLE``) makes every design a drive of the car, so tank_exergy_per_distance,
range or the trace metrics are optimised, analysed and studied like any design metric.

Oracles: ``alpc drive`` of the chosen design (an independent command on the written chosen.toml)
gives the optimiser's numbers bit for bit; Pareto dominance (no feasible evaluated design is at
least as good on both objectives and better on one than a front design); the constraint's own
definition (feasible = ok and bound met); an input the car ignores (``supply.pressure``: the
regulator sets the supply, docs/theory/vehicle.md) has Morris mu* = 0 exactly while the gear ratio
does not; each study row equals the direct API drive of its design (``simulate(...).metrics()``,
exactly); the CLI contract for bad input (exit 2, one line, nothing written).
"""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from alpc import cli

CYCLE = "constant:30km/h:30s"
SPEC = f"""
[optimize]
base = "city-car"
population = 4
generations = 2
seed = 1

[drive]
cycle = "{CYCLE}"

[parameters]
"drivetrain.gear_ratio" = {{ min = 5, max = 10 }}
"regulator.max_set_pressure" = {{ min = "0.6 MPa", max = "1.2 MPa" }}

[objectives]
tank_exergy_per_distance = "min"
rmsse = "min"

[constraints]
time_outside_band = "<= 5 s"
"""


def _write(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_optimise_a_drive_and_drive_the_chosen_design(tmp_path, capsys):
    """Oracles: alpc drive on chosen.toml reproduces the chosen row bit for bit; the constraint
    decides feasibility; no front design is dominated by a feasible evaluated design."""
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(_write(tmp_path, SPEC)), "--out", str(out), "--workers", "2",
                     "--no-progress"]) == 0
    assert f"drive {CYCLE} x 1 each" in capsys.readouterr().out
    table = pd.read_csv(out / "evaluations.csv")
    assert len(table) == 8 and (table["status"] == "ok").all()
    wh, err, band = "tank_exergy_per_distance [Wh/km]", "rmsse [km/h]", "time_outside_band [s]"
    assert list(table["feasible"]) == list(table[band] <= 5.0)
    info = json.loads((out / "optimize.json").read_text())
    assert info["scenario"]["kind"] == "drive"
    assert [o["unit"] for o in info["objectives"]] == ["Wh/km", "km/h"]
    front = pd.read_csv(out / "pareto.csv")
    ok = table[table["feasible"]]
    for _, f in front.iterrows():
        dominated = (ok[wh] <= f[wh]) & (ok[err] <= f[err]) & ((ok[wh] < f[wh]) | (ok[err] < f[err]))
        assert not dominated.any(), f["design_id"]
    chosen = table[table["design_id"] == info["chosen_design"]].iloc[0]
    assert chosen["feasible"]
    report = (out / "report.md").read_text()
    assert "drive constant:30km/h:30s x 1 driven per design" in report and "tank_exergy_per_distance [Wh/km]" in report
    assert "paper's designs" not in report  # the base is the city car: no paper designs to mark

    drive_out = tmp_path / "drive"
    assert cli.main(["drive", "--params", str(out / "chosen.toml"), "--cycle", CYCLE, "--repeat", "1",
                     "--out", str(drive_out)]) == 0
    summary = json.loads((drive_out / "summary.json").read_text())
    assert summary["tank_exergy_per_distance"] == chosen[wh]
    assert summary["rmsse"] == chosen[err]
    assert summary["time_outside_band"] == chosen[band]


@pytest.mark.parametrize("change, message", [
    (('tank_exergy_per_distance = "min"', 'torque_mean = "max"'), "unknown metric 'torque_mean'; this scenario's metrics are distance_driven"),
    (('tank_exergy_per_distance = "min"', 'tank_exergy_per_distanse = "min"'), "unknown metric 'tank_exergy_per_distanse'; did you mean tank_exergy_per_distance"),
    (('"<= 5 s"', '"<= 5 MPa"'), "has the wrong unit: time_outside_band is in s"),
    ((f'cycle = "{CYCLE}"', 'cycle = "wltc-clas1"'), "did you mean wltc-class1"),
    (('[drive]', '[scenario]\nduration = "10 s"\n[drive]'), "has a \\[scenario\\] table, which runs the convertor model, but its base set 'city-car' is for the car model"),
])
def test_bad_drive_optimisation_exits_2_and_writes_nothing(tmp_path, capsys, change, message):
    """Oracle: the CLI contract (exit 2, one line on stderr naming the problem, --out not created)."""
    spec = _write(tmp_path, SPEC.replace(*change))
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(message, err), err
    assert not out.exists()


def test_duration_does_not_apply_to_a_drive(tmp_path, capsys):
    """Oracle: the CLI contract; a drive runs whole cycles, so --duration is refused, not ignored."""
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(_write(tmp_path, SPEC)), "--duration", "10s", "--out", str(out)]) == 2
    assert "--duration does not apply" in capsys.readouterr().err
    assert not out.exists()


SENSITIVITY = f"""
[sensitivity]
method = "morris"
base = "city-car"
samples = 2
levels = 4
seed = 3

[drive]
cycle = "constant:30km/h:20s"

[parameters]
"drivetrain.gear_ratio" = {{ min = 5, max = 10 }}
"supply.pressure" = {{ min = "0.4 MPa", max = "0.8 MPa" }}

[metrics]
names = ["tank_exergy_per_distance", "air_mass_per_distance"]
"""


def test_morris_on_a_drive_finds_the_input_the_car_ignores(tmp_path, capsys):
    """Oracle: supply.pressure is not an input of the car (its regulator sets the supply), so every
    elementary effect on it is exactly 0 and mu* = 0; the gear ratio changes the consumption
    (mu* > 0). The sample rows are drives of the car (air_mass_per_distance > 0)."""
    out = tmp_path / "sens"
    assert cli.main(["sensitivity", str(_write(tmp_path, SENSITIVITY)), "--out", str(out), "--workers", "2",
                     "--no-progress"]) == 0
    indices = pd.read_csv(out / "indices.csv")
    final = indices.set_index(["metric", "parameter"])
    for metric in ("tank_exergy_per_distance", "air_mass_per_distance"):
        assert final.loc[(metric, "supply.pressure"), "mu_star"] == 0.0
        assert final.loc[(metric, "drivetrain.gear_ratio"), "mu_star"] > 0.0
    sample = pd.read_csv(out / "sample.csv")
    assert len(sample) == 6 and np.all(sample["air_mass_per_distance [g/km]"] > 0)
    assert "drive constant:30km/h:20s x 1 driven per design" in (out / "report.md").read_text()


def test_study_driven_in_the_car_rows_equal_direct_drives(tmp_path, capsys):
    """Oracle: each row of ``alpc study stroke --drive`` equals the metrics of the city car's drive (alpc.simulate)
    with that stroke (exactly: the same deterministic run), and the two strokes differ."""
    from alpc.models import DriveScenario
    from alpc.parameters import load_parameter_set
    from alpc.simulation import simulate

    out = tmp_path / "study"
    cycle = "constant:30km/h:20s"
    assert cli.main(["study", "stroke", "--drive", cycle, "--values", "700mm,1100mm", "--out", str(out),
                     "--workers", "2", "--no-progress"]) == 0
    table = pd.read_csv(out / "study_stroke" / "table.csv")
    assert list(table["status"]) == ["ok", "ok"]
    car = load_parameter_set("city-car")
    assert list(table["convertor.stroke [m]"]) == pytest.approx([0.7, 1.1], rel=1e-15)
    for _, row in table.iterrows():  # the row's own value: one ulp of stroke moves Wh/km by ~1e-6 (rtol 1e-5)
        direct = simulate(car.with_values({"convertor.stroke": row["convertor.stroke [m]"]}),
                          DriveScenario(cycle=cycle)).metrics()
        assert row["tank_exergy_per_distance [Wh/km]"] == direct["tank_exergy_per_distance"]
        assert row["rmsse [km/h]"] == direct["rmsse"]
    assert table["tank_exergy_per_distance [Wh/km]"].iloc[0] != table["tank_exergy_per_distance [Wh/km]"].iloc[1]
    report = (out / "report.md").read_text()
    assert "driven in the car" in report and "Base set 'city-car'" in report
    assert (out / "study_stroke" / "drive_trends.png").stat().st_size > 10_000


@pytest.mark.parametrize("argv, message", [
    (["input_pressure", "--drive", "nedc"], "regulator sets the supply pressure.*regulator.max_set_pressure"),
    (["stroke", "--drive", "wltc-clas1"], "did you mean wltc-class1"),
    (["stroke", "--drive", "nedc", "--repeat", "0"], "--repeat = '0' must be a whole number"),
    (["stroke", "--drive", "nedc", "--duration", "10s"], "--duration does not apply with --drive"),
    (["stroke", "--repeat", "2"], "--repeat goes with --drive"),
    (["stroke", "--drive", "nedc", "--params", "city_car"], "did you mean city-car"),
])
def test_bad_drive_study_exits_2_and_writes_nothing(tmp_path, capsys, argv, message):
    """Oracle: the CLI contract (exit 2, one line on stderr naming the problem, --out not created)."""
    out = tmp_path / "study"
    assert cli.main(["study", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not out.exists()


def test_a_drive_that_stopped_early_is_marked_in_the_study_table():
    """Oracle: the definition of the status column (a row of 1 requested cycle of which 0.13 were
    driven says so; a complete one and a range run say ok; a failed one keeps its message). Seen in
    `alpc study paper --drive wltc-class1`: the paper's orifices stall the city car."""
    from alpc.studies.drive_study import _status
    from alpc.studies.spec import metric_units
    from alpc.models import DriveScenario

    units = metric_units(DriveScenario())
    col = f"cycles_completed [{units['cycles_completed']}]"
    assert _status({"status": "ok", col: 0.126}, DriveScenario(repeat=1), units).startswith(
        "ok, but stopped after 0.126 of 1 cycles")
    assert _status({"status": "ok", col: 1.0}, DriveScenario(repeat=1), units) == "ok"
    assert _status({"status": "ok", col: 2.2}, DriveScenario(repeat="until-empty"), units) == "ok"
    assert _status({"status": "failed", "message": "SolverError: x", col: math.nan}, DriveScenario(), units) == \
        "failed: SolverError: x"
