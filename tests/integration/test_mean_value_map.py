"""The mean-value convertor's map (docs/theory/mean_value.md#the-map): built from detailed runs
of alpc's convertor, kept in alpc's cache under a key of everything that decides it."""
import numpy as np
import pytest

from alpc.models import mean_value_map as M
from alpc.model.mean_value_lookup import map_lookup
from alpc.parameters import load_parameter_set


@pytest.fixture(scope="module")
def car():
    return load_parameter_set("city-car")


@pytest.fixture(scope="module")
def table(car):
    return M.convertor_map(car)


def test_map_costs_one_detailed_run_per_point(table):
    """Oracle: the recipe: one detailed convertor run per (supply pressure, speed) point and per
    temperature probe, and a zero-flow row below the first supply pressure."""
    assert table.detailed_runs == len(M.PRESSURE_FRACTIONS) * len(M.SPEED_FRACTIONS) + len(M.PROBES) == 115
    assert len(table.points) == 112 and 0.0 <= table.pace_exponent <= 0.5
    assert len(table.rows) == len(M.PRESSURE_FRACTIONS) + 1 and np.all(table.flow[0] == 0.0)
    assert np.all(np.diff(table.rows) > 0) and np.all(np.diff(table.stall) > 0)


@pytest.mark.parametrize("supply, speed", [(0.37e6, 60.0), (0.7e6, 130.0), (0.15e6, 30.0), (0.95e6, 640.0)])
def test_map_reproduces_detailed_runs_off_its_grid(car, table, supply, speed):
    """Oracle: a detailed run of the convertor (alpc's own, the map's source) at a supply pressure
    and a held motor speed between the map's rows and columns. At the flow that run delivered, the
    map's delivery pressure (what the car's torque is made of) is within 1 % of the stall pressure
    of the run's, and its air per oil volume within 1 %."""
    pu, flow, air, _ = M.map_point(car, supply, speed)
    stall = np.interp(supply, table.rows, table.stall)
    assert M.delivery_pressure(table, supply, flow) == pytest.approx(pu, abs=0.01 * stall)
    q, m = map_lookup(supply, pu, table.packed())
    assert m / q == pytest.approx(air / flow, rel=0.01)


@pytest.mark.parametrize("supply, speed", [(0.9e6, 500.0), (0.9e6, 40.0), (0.3e6, 300.0)])
def test_map_scaled_to_a_colder_supply_reproduces_detailed_runs(car, table, supply, speed):
    """Oracle: a detailed run with the supply air at 273.15 K (the car's regulator and heat
    exchanger give 265-280 K), the map built at ambient: scaled as the mean-value convertor scales
    it (the pace as (T_s/T_map)^e with the map's measured e, air per oil volume as 1/T_s), its
    delivery pressure at the run's flow within 1 % of the stall pressure (unscaled it is off by
    2 % at 500 rad/s), its air per oil volume within 1.5 %."""
    cold = 273.15
    pu, flow, air, _ = M.map_point(car, supply, speed, temperature=cold)
    stall = np.interp(supply, table.rows, table.stall)
    assert M.delivery_pressure(table, supply, flow, temperature=cold) == pytest.approx(pu, abs=0.01 * stall)
    q, m = map_lookup(supply, pu, table.packed())
    assert m / q * table.temperature / cold == pytest.approx(air / flow, rel=0.015)


def test_map_gives_no_flow_at_and_above_the_stall_nor_below_the_friction(table):
    """Oracle: statics: at the stall pressure the piston stands (no oil, no air), and a supply
    pressure that cannot overcome the piston's static friction moves nothing."""
    packed = table.packed()
    for row, stall in zip(table.rows[1:], table.stall[1:]):
        assert map_lookup(row, 1.001 * stall, packed) == (0.0, 0.0)
        assert map_lookup(row, 0.5 * stall, packed)[0] > 0.0
    assert map_lookup(0.5 * table.rows[0], 0.0, packed) == (0.0, 0.0)


def test_map_is_kept_keyed_and_rebuilt_when_its_parameters_change(car, tmp_path, monkeypatch):
    """Oracle: the cache's rules (alpc.caches): a map is built once and then read back; a
    parameter the convertor reads (the stroke) changes its key and rebuilds it, one only the car
    reads (the tank's volume) does not; a damaged file is rebuilt. Builds are counted (a stand-in
    builder, so no detailed run is needed here)."""
    built = []

    def build(pset):
        built.append(pset["convertor.stroke"])
        return M.ConvertorMap(np.array([0.0, 1.0]), np.array([0.0, 2.0]), np.array([0.0, 1.0]), np.ones((2, 2)),
                              np.ones((2, 2)), 293.15, np.zeros((1, 5)), {"key": M.caches.key(M.parts(pset))}, 0.3)

    monkeypatch.setattr(M, "build_map", build)
    monkeypatch.setattr(M, "cache_places", lambda key: [tmp_path / f"map-{key[:24]}.npz"])
    monkeypatch.setattr(M, "_memo", {})
    first = M.convertor_map(car)
    M._memo.clear()
    again = M.convertor_map(car)  # from the file
    assert len(built) == 1 and np.array_equal(again.packed(), first.packed())
    M._memo.clear()
    M.convertor_map(car.with_values({"tank.volume": 0.1}, origin="test"))
    assert len(built) == 1
    # the car's gear, wheel and a set pressure within the same R10 step are not the convertor's
    for change in ({"drivetrain.gear_ratio": 9.5}, {"vehicle.wheel_radius": 0.31},
                   {"regulator.max_set_pressure": 0.85e6}, {"tank.initial_pressure": 25e6}):
        M.convertor_map(car.with_values(change, origin="test"))
    assert len(built) == 1
    M.convertor_map(car.with_values({"regulator.max_set_pressure": 1.1e6}, origin="test"))  # rows to 1.25 MPa
    assert len(built) == 2
    built.pop()
    M.convertor_map(car.with_values({"convertor.stroke": 0.4}, origin="test"))
    assert built[-1] == 0.4 and len(built) == 2
    M._memo.clear()
    for path in tmp_path.glob("map-*.npz"):
        path.write_bytes(path.read_bytes()[:-10])  # cut short
    M.convertor_map(car)
    assert len(built) == 3


@pytest.mark.parametrize("set_pressure, top", [(1e6, 1e6), (0.9e6, 1e6), (1.1e6, 1.25e6), (1.25e6, 1.25e6),
                                               (3.2e6, 4e6), (0.099e6, 0.1e6), (0.7e6, 0.8e6)])
def test_top_pressure_is_the_next_r10_preferred_number(car, set_pressure, top):
    """Oracle: ISO 3's R10 series (1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 x 10^k): the map's top
    row is the first of them at or above the regulator's maximum set pressure, exactly."""
    assert M.top_pressure(car.with_values({"regulator.max_set_pressure": set_pressure}, origin="test")) == top
