"""``alpc optimize --verify N``: the best designs of a search made with the mean-value convertor
driven again with the detailed one (docs/optimisation.md#checking-the-front-in-detail)."""
from __future__ import annotations

import pandas as pd
import pytest

from alpc import cli
from alpc.models import DriveScenario
from alpc.parameters import load_parameter_set
from alpc.simulation import simulate

BASE = """[source]
extends = "city-car"
name = "city-car-mean-value"

[convertor]
fidelity = "mean_value"
"""
SPEC = """[optimize]
base = "mean-value-car.toml"
population = 4
generations = 1
seed = 3

[drive]
cycle = "constant:30km/h:11s"

[parameters]
"drivetrain.gear_ratio" = { min = 6, max = 8 }
"tank.volume" = { min = "150 L", max = "200 L" }

[objectives]
tank_exergy_per_distance = "min"
rmsse = "min"
"""


def test_verify_drives_the_best_designs_with_the_detailed_convertor(tmp_path, capsys):
    """Oracle: the detailed car itself: each verified design's detailed numbers equal a drive of
    that design with convertor.fidelity = detailed (the same code path, so to 1e-12), its search
    numbers the evaluations table's, and the difference is their ratio less 1; the first one
    verified is the chosen design."""
    (tmp_path / "mean-value-car.toml").write_text(BASE)
    (tmp_path / "spec.toml").write_text(SPEC)
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(tmp_path / "spec.toml"), "--out", str(out), "--verify", "1", "--workers", "1",
                     "--no-progress"]) == 0
    checked = pd.read_csv(out / "verify.csv")
    evaluations = pd.read_csv(out / "evaluations.csv")
    assert len(checked) == 1 and "verify" in capsys.readouterr().out
    chosen = __import__("json").loads((out / "optimize.json").read_text())["chosen_design"]
    assert checked["design_id"].iloc[0] == chosen
    metric = "tank_exergy_per_distance [Wh/km]"
    for _, row in checked.iterrows():
        design = {"drivetrain.gear_ratio": row["drivetrain.gear_ratio [-]"], "tank.volume": row["tank.volume [m^3]"]}
        pset = load_parameter_set("city-car").with_values({**design, "convertor.fidelity": "detailed"}, origin="t")
        detailed = simulate(pset, DriveScenario("constant:30km/h:11s")).summary()["tank_exergy_per_distance"]
        assert row[f"{metric} detailed"] == pytest.approx(detailed, rel=1e-12)
        searched = evaluations.loc[evaluations["design_id"] == row["design_id"], metric].iloc[0]
        assert row[f"{metric} search"] == pytest.approx(searched, rel=1e-12)
        assert row["tank_exergy_per_distance difference"] == pytest.approx(searched / detailed - 1.0, rel=1e-9)


def test_verify_drives_at_the_default_tolerance_when_the_search_loosened_it(tmp_path, capsys):
    """Oracle: the detailed car at the drive's default rtol (1e-5): a search at rtol = 1e-4 is
    checked against drives at 1e-5 (to 1e-12: the same code path), not at its own tolerance; and a
    metric that is the same number in both (0 s outside the band) differs by exactly 0, not NaN."""
    from alpc.studies.verify import relative_difference

    (tmp_path / "mean-value-car.toml").write_text(BASE)
    spec = SPEC.replace('cycle = "constant:30km/h:11s"', 'cycle = "constant:30km/h:11s"\nrtol = 1e-4')
    (tmp_path / "spec.toml").write_text(spec.replace("[constraints]", "") + '[constraints]\ntime_outside_band = "<= 10 s"\n')
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(tmp_path / "spec.toml"), "--out", str(out), "--verify", "1", "--workers", "1",
                     "--no-progress"]) == 0
    row = pd.read_csv(out / "verify.csv").iloc[0]
    design = {"drivetrain.gear_ratio": row["drivetrain.gear_ratio [-]"], "tank.volume": row["tank.volume [m^3]"]}
    pset = load_parameter_set("city-car").with_values({**design, "convertor.fidelity": "detailed"}, origin="t")
    metric = "tank_exergy_per_distance [Wh/km]"
    at_default = simulate(pset, DriveScenario("constant:30km/h:11s")).summary()["tank_exergy_per_distance"]
    loose = simulate(pset, DriveScenario("constant:30km/h:11s", rtol=1e-4)).summary()["tank_exergy_per_distance"]
    assert row[f"{metric} detailed"] == pytest.approx(at_default, rel=1e-12) and loose != at_default
    assert row["time_outside_band [s] search"] == row["time_outside_band [s] detailed"] == 0.0
    assert row["time_outside_band difference"] == 0.0
    assert relative_difference(1.0, 0.0) != relative_difference(1.0, 0.0)  # NaN where the reference is 0


def test_verify_is_refused_for_the_convertor_before_any_run(tmp_path, capsys):
    """Oracle: the rule: the convertor alone has no other fidelity; refused with exit code 2, one
    line naming the base set, and nothing written."""
    spec = SPEC.replace('base = "mean-value-car.toml"', 'base = "paper"').replace('[drive]\ncycle = "constant:30km/h:11s"',
                                                                               '[scenario]\nduration = "1 s"')
    spec = spec.replace('"drivetrain.gear_ratio" = { min = 6, max = 8 }\n"tank.volume" = { min = "150 L", max = "200 L" }',
                        '"convertor.area_ratio" = { min = 6, max = 8 }')
    spec = spec.replace('tank_exergy_per_distance = "min"\nrmsse = "min"', 'torque_mean = "max"')
    (tmp_path / "spec.toml").write_text(spec)
    assert cli.main(["optimize", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "opt"), "--verify", "1"]) == 2
    assert "--verify drives the best designs again with the detailed convertor" in capsys.readouterr().err
    assert not (tmp_path / "opt").exists()
