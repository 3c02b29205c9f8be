"""Examples run as tests (PyBaMM habit): they must keep working as the API changes."""
import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_simulate_paper_example(tmp_path):
    """Oracle: the paper's claim 1 direction (a longer stroke does not lower the mean torque;
    MODEL.md 6.3 found +1 %) and the cycle period growing with the stroke."""
    module = runpy.run_path(str(EXAMPLES / "simulate_paper.py"))
    rows = module["main"](tmp_path)
    (_, t900, _, _, c900), (_, t1100, _, _, c1100) = rows
    assert t1100 >= t900 * 0.995
    assert c1100 > c900
    assert (tmp_path / "overview_1100mm.png").stat().st_size > 10_000


def test_drive_city_car_example():
    """Oracle: CoolProp's real gas is less dense than the ideal gas at 30 MPa (the ideal tank holds
    5-15 % more air), while the wheel work per km is set by the car, not the gas model (2 %)."""
    module = runpy.run_path(str(EXAMPLES / "drive_city_car.py"))
    (_, ideal), (_, real) = module["main"](120.0)
    assert 1.05 < ideal["tank_initial_air_kg"] / real["tank_initial_air_kg"] < 1.15
    assert ideal["wheel_Wh_per_km"] == pytest.approx(real["wheel_Wh_per_km"], rel=0.02)
