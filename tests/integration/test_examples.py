"""Examples run as tests (PyBaMM habit): they must keep working as the API changes."""
import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_simulate_paper_example(tmp_path):
    """Oracles: the paper's claim 1 direction, strictly (a longer stroke raises the mean torque
    and speed; in this model only weakly, under 2 %, as the stroke verdict of docs/studies.md
    says: measured +0.07 %), and kinematics: the piston runs at nearly the same speed, so the cycle
    period scales with the stroke, 1100/900 = 1.222, within 3 % (measured 1.219)."""
    module = runpy.run_path(str(EXAMPLES / "simulate_paper.py"))
    rows = module["main"](tmp_path)
    (_, t900, n900, _, c900), (_, t1100, n1100, _, c1100) = rows
    assert 0.0 < (t1100 - t900) / t900 < 0.02
    assert 0.0 < (n1100 - n900) / n900 < 0.02
    assert c1100 / c900 == pytest.approx(1100.0 / 900.0, rel=0.03)
    assert (tmp_path / "overview_1100mm.png").stat().st_size > 10_000


def test_drive_city_car_example():
    """Oracle: CoolProp's real gas is less dense than the ideal gas at 30 MPa (the ideal tank holds
    5-15 % more air), while the wheel work per km is set by the car, not the gas model (2 %)."""
    module = runpy.run_path(str(EXAMPLES / "drive_city_car.py"))
    (_, ideal), (_, real) = module["main"](120.0)
    assert 1.05 < ideal["tank_initial_air_mass"] / real["tank_initial_air_mass"] < 1.15
    assert ideal["wheel_work_per_distance"] == pytest.approx(real["wheel_work_per_distance"], rel=0.02)


SPECS = sorted(p.name for p in EXAMPLES.glob("*.toml") if "[source]" not in p.read_text())
PARAMETER_FILES = sorted(p.name for p in EXAMPLES.glob("*.toml") if "[source]" in p.read_text())


@pytest.mark.parametrize("name", PARAMETER_FILES)
def test_every_example_parameter_file_loads_and_is_used(name):
    """Oracle: the parameter-set reader (every value checked against its unit and range), and the
    spec that names it as its base reads it: a shipped parameter file is valid and not orphaned."""
    from alpc.parameters import load_parameter_set

    import tomllib

    declared = tomllib.loads((EXAMPLES / name).read_text())
    pset = load_parameter_set(str(EXAMPLES / name))
    assert pset.name == declared["source"]["name"]
    for table, entries in declared.items():  # every value the file sets is the set's (in SI)
        for key in entries if table != "source" else ():
            assert f"{table}.{key}" in pset.values
    users = [s for s in SPECS if f'base = "{name}"' in (EXAMPLES / s).read_text()]
    assert users, f"{name}: no example spec uses it as its base"


@pytest.mark.parametrize("spec", SPECS)
def test_every_example_spec_is_valid(spec, capsys):
    """Oracle: the spec readers of the command each example's header names (its first
    ``alpc COMMAND examples/NAME`` line): ``--dry-run`` accepts it (exit 0, nothing run), so no
    shipped example is out of date with the spec format."""
    import re

    from alpc import cli

    text = (EXAMPLES / spec).read_text()
    command = re.search(rf"alpc (\w+) examples/{re.escape(spec)}", text)
    assert command, f"{spec}: its header names no 'alpc COMMAND examples/{spec}' line"
    assert cli.main([command.group(1), str(EXAMPLES / spec), "--dry-run"]) == 0
    assert "dry run" in capsys.readouterr().out
