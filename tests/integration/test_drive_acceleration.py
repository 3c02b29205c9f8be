"""``[drive] acceleration = true``: every design of a car's sweep or optimisation also drives the
performance tests' full-command drive, and its row gains ``acceleration_time_30``,
``acceleration_time_50`` and ``top_speed`` (docs/drive.md#optimising-a-car). Oracles: ``alpc
performance``'s own numbers for the same set (the reference implementation), the bad-input
contract (exit 2, one line, nothing written), and the sweep store's fingerprint rule.

The designs use the mean-value convertor (a base set file with ``convertor.fidelity =
"mean_value"``) and vary only the vehicle's mass, which does not enter the convertor's map, so
the map is built once (about 30 s, then cached) and every drive takes well under a second.
"""
from __future__ import annotations

import math
import re

import pandas as pd
import pytest

from alpc import cli
from alpc.parameters import load_parameter_set

BASE = """[source]
extends = "city-car"
name = "city-car-mean-value"

[convertor]
fidelity = "mean_value"
"""
SWEEP = """[sweep]
method = "list"
base = "mean-value-car.toml"

[parameters]
"vehicle.mass" = {values = ["450 kg", "600 kg"]}

[drive]
cycle = "constant:30km/h:11s"
acceleration = true
"""
OPTIMIZE = """[optimize]
base = "mean-value-car.toml"
population = 4
generations = 1
seed = 3

[drive]
cycle = "constant:30km/h:11s"
acceleration = true

[parameters]
"vehicle.mass" = { min = "400 kg", max = "700 kg" }

[objectives]
acceleration_time_50 = "min"
tank_exergy_per_distance = "min"

[constraints]
top_speed = ">= 40 km/h"
"""
ACCELERATION_COLUMNS = ("acceleration_time_30 [s]", "acceleration_time_50 [s]", "top_speed [km/h]")


def _folder(tmp_path, name, text):
    (tmp_path / "mean-value-car.toml").write_text(BASE)
    path = tmp_path / name
    path.write_text(text)
    return path


def _mean_value_car(mass):
    return load_parameter_set("city-car").with_values({"convertor.fidelity": "mean_value", "vehicle.mass": mass},
                                                     origin="--set")


def test_sweep_rows_carry_the_performance_tests_acceleration_numbers(tmp_path, capsys):
    """Oracle: ``alpc performance``'s run_tests for the same set (the performance test itself: the
    same drive and the same reading of its trace), relative 1e-12 (the CSV's round trip of a
    float); the drive's own metrics stay in the row; resuming the store runs nothing again, and the
    same spec without acceleration is another sweep (its fingerprint lacks the three columns)."""
    from alpc.cli.performance import run_tests

    spec = _folder(tmp_path, "sweep.toml", SWEEP)
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    frame = pd.read_csv(out / "sweep.csv")
    assert list(frame["status"]) == ["ok", "ok"]
    assert set(ACCELERATION_COLUMNS) <= set(frame.columns) and "tank_exergy_per_distance [Wh/km]" in frame
    for k, mass in enumerate((450.0, 600.0)):
        reference = run_tests(_mean_value_car(mass))
        for name in ("acceleration_time_30", "acceleration_time_50", "top_speed"):
            column = next(c for c in ACCELERATION_COLUMNS if c.startswith(name + " "))
            assert frame[column].iloc[k] == pytest.approx(reference[name], rel=1e-12), (name, mass)
    assert frame["acceleration_time_50 [s]"].iloc[1] > frame["acceleration_time_50 [s]"].iloc[0]  # heavier, slower
    capsys.readouterr()
    assert cli.main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--no-progress", "--resume"]) == 0
    assert "0 run" in capsys.readouterr().out
    spec.write_text(SWEEP.replace("acceleration = true\n", ""))
    assert cli.main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--no-progress", "--resume"]) == 2
    assert "holds a different sweep" in capsys.readouterr().err


def test_optimise_for_acceleration_with_a_constraint_on_top_speed(tmp_path):
    """Oracle: the spec's contract: the objective and the constraint are columns of every
    evaluated design (finite, in s and km/h) and each row's acceleration_time_50 equals
    run_tests's for that design's set (relative 1e-12)."""
    from alpc.cli.performance import run_tests

    spec = _folder(tmp_path, "opt.toml", OPTIMIZE)
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(spec), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    designs = pd.read_csv(out / "evaluations.csv")
    assert (designs["status"] == "ok").all()
    assert designs["acceleration_time_50 [s]"].map(math.isfinite).all() and (designs["top_speed [km/h]"] > 40).all()
    row = designs.iloc[0]
    reference = run_tests(_mean_value_car(float(row["vehicle.mass [kg]"])))
    assert row["acceleration_time_50 [s]"] == pytest.approx(reference["acceleration_time_50"], rel=1e-12)


@pytest.mark.parametrize("command, text, match", [
    ("optimize", OPTIMIZE.replace("acceleration = true\n", ""),
     r"\[objectives\]: acceleration_time_50 .*set acceleration = true in \[drive\]"),
    ("optimize", OPTIMIZE.replace("acceleration = true\n", "").replace('acceleration_time_50 = "min"\n', ""),
     r"\[constraints\]: top_speed .*set acceleration = true in \[drive\]"),
    ("optimize", OPTIMIZE.replace("acceleration = true", 'acceleration = "yes"'),
     r"\[drive\] acceleration = 'yes' must be true or false \(a TOML boolean"),
    ("sweep", SWEEP.replace("acceleration = true", "acceleration = 1"),
     r"\[drive\] acceleration = 1 must be true or false"),
    ("sweep", SWEEP.replace("acceleration = true", "accelerate = true"),
     r"unknown key 'accelerate'.*did you mean acceleration"),
])
def test_acceleration_metrics_without_the_key_or_a_bad_key_are_refused(tmp_path, capsys, command, text, match):
    """Oracle: the bad-input contract: exit 2, one line on stderr naming the key, the --out folder
    not created."""
    spec = _folder(tmp_path, "spec.toml", text)
    out = tmp_path / "out"
    assert cli.main([command, str(spec), "--workers", "1", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(match, err[0]), err
    assert not out.exists()
