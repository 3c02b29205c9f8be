"""Sweeps accept drive scenarios: a spec's [drive] table makes every design a drive of the car and
its row the drive's metrics. Oracles: each row equals the direct API drive of that design (the same
numbers, 1e-9), and bad [drive] tables are refused before any run (exit 2, one line)."""
import math

import pandas as pd
import pytest

from alpc import cli
from alpc.parameters import load_parameter_set
from alpc.models import DriveScenario
from alpc.simulation import simulate

SPEC = """
[sweep]
method = "list"
base = "city-car"

[parameters]
"drivetrain.gear_ratio" = {values = [6, 8]}

[drive]
cycle = "constant:30km/h:30s"
"""


def test_sweep_over_drive_scenario_rows_equal_direct_drives(tmp_path, capsys):
    """Oracle: the row of a design equals the metrics of the same design's drive (alpc.simulate) (1e-9), and two
    gear ratios give different consumption."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    frame = pd.read_csv(out / "sweep.csv")
    assert list(frame["status"]) == ["ok", "ok"]
    assert {"tank_exergy_per_distance [Wh/km]", "range [km]", "air_mass_per_distance [g/km]", "rmsse [km/h]"} <= set(frame.columns)
    assert frame["range [km]"].isna().all()  # not a range run
    direct = simulate(load_parameter_set("city-car").with_values({"drivetrain.gear_ratio": 8.0}),
                      DriveScenario(cycle="constant:30km/h:30s")).metrics()
    assert frame["tank_exergy_per_distance [Wh/km]"].iloc[1] == pytest.approx(direct["tank_exergy_per_distance"], rel=1e-9)
    assert frame["tank_exergy_per_distance [Wh/km]"].iloc[0] != pytest.approx(frame["tank_exergy_per_distance [Wh/km]"].iloc[1], rel=1e-3)
    assert not math.isnan(direct["distance_driven"])


@pytest.mark.parametrize("table, match", [
    ('[drive]\ncycle = "wltc-clas1"\n', "did you mean wltc-class1"),
    ('[drive]\ncycle = "nedc"\nrepet = 2\n', "unknown key 'repet'.*did you mean repeat"),
    ('[drive]\nrepeat = "until-full"\n', r"\[drive\] repeat = 'until-full' must be a whole number"),
    ('[drive]\ncycle = "nedc"\n[scenario]\nduration = "10s"\n', "has a \\[scenario\\] table, which runs the convertor"),
])
def test_bad_drive_table_is_refused_before_any_run(tmp_path, capsys, table, match):
    """Oracle: the bad-input contract: exit 2, one line naming the key or value, nothing written."""
    import re

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.split("[drive]")[0] + table)
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(match, err[0]), err
    assert not out.exists()


def test_a_loosened_drive_that_fails_is_driven_again_at_the_default_tolerance(monkeypatch):
    """Oracle: the reference implementation, the drive at the default rtol (1e-5): a design whose
    drive at a search's loosened rtol (1e-4) makes the solver fail keeps its place with the default
    tolerance's numbers (1e-12) and says so; a drive that fails at the default tolerance stays
    failed (nothing to retry)."""
    from alpc.errors import SolverError
    from alpc.studies import executors
    from alpc.studies.designs import DesignTask, prepare_designs

    real = executors.simulate

    def fails_when_loose(pset, scenario):
        if scenario.rtol > 1e-5:
            raise SolverError("solver failed at t = 12.5 s with the mean-value convertor: CV_ERR_FAILURE; try ...")
        return real(pset, scenario)

    monkeypatch.setattr(executors, "simulate", fails_when_loose)
    base = load_parameter_set("city-car")
    _, (design,) = prepare_designs(base, [{"drivetrain.gear_ratio": 6.5}])
    out = executors.evaluate_design(DesignTask(design, DriveScenario("constant:30km/h:20s", rtol=1e-4)))
    direct = real(design.parameter_set(), DriveScenario("constant:30km/h:20s")).metrics()
    assert out["status"] == "ok" and out["message"].startswith("driven at rtol 1e-05: at rtol 0.0001 the solver failed")
    assert out["metrics"]["tank_exergy_per_distance"] == pytest.approx(direct["tank_exergy_per_distance"], rel=1e-12)
    monkeypatch.setattr(executors, "simulate", lambda pset, scenario: fails_when_loose(pset, scenario.__class__(
        "constant:30km/h:20s", rtol=1e-3)))
    failed = executors.evaluate_design(DesignTask(design, DriveScenario("constant:30km/h:20s")))
    assert failed["status"] == "failed" and "SolverError" in failed["message"]
