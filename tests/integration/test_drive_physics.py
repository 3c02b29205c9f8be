"""The car's thermal chain, motor losses, regeneration and hills, end to end (docs/theory/vehicle.md).
Oracles: CoolProp's isentrope (an adiabatic tank), the first law of the tank wall and of the
regeneration accumulator (its gas's closed-form work), the isothermal limit of a perfect heat
exchanger (0.2's regulator), the McCandlish-Dorey equations written out again, the road-load
equation with the grade, and the convertor's own numbers (which no car parameter may move)."""
import json
import math

import numpy as np
import pytest

from alpc import cli
from alpc.models import DriveScenario
from alpc.parameters import load_parameter_set
from alpc.parameters.cycles import load_cycle
from alpc.simulation import simulate

KMH = 1 / 3.6


def drive(parameters, cycle, repeat=1, **options):
    return simulate(parameters, DriveScenario(cycle, repeat, **options))


def car(**changes):
    return load_parameter_set("city-car").with_values(changes, numbers_are_si=False)


@pytest.fixture(scope="module")
def wltc1():
    """The default car (every feature on) on one WLTC class 1."""
    return drive("city-car", "wltc-class1")


def test_supply_air_is_the_throttled_tank_air_through_the_heat_exchanger(wltc1):
    """Oracle: the definitions: the regulator outlet temperature is the isenthalpic throttling of
    the stored tank state to the stored line pressure (recomputed, 1e-6 K), the air into the
    convertor T_s = T_out + eps (T_a - T_out) (1e-9), and the heat exchanger's heat is the
    integral of q_reg c_p (T_s - T_out) (trapezoid of the samples, 1 %)."""
    from alpc.physics.real_gas import throttle_temperature

    r, pset = wltc1, wltc1.parameters
    R, kappa = pset["gas.gas_constant"], pset["gas.heat_capacity_ratio"]
    cv, cp = R / (kappa - 1), kappa * R / (kappa - 1)
    rho = r["tank_air_mass"] / pset["tank.volume"]
    for k in range(0, len(r.t), 997):
        T_out = throttle_temperature(rho[k], r["tank_temperature"][k], r["supply_pressure_abs"][k], R, cv, 1.0)
        assert r["regulator_outlet_temperature"][k] == pytest.approx(T_out, abs=1e-6)
    eps, T_a = pset["regulator.heat_exchanger_effectiveness"], pset["ambient.temperature"]
    T_out = r["regulator_outlet_temperature"]
    np.testing.assert_allclose(r["supply_temperature"], T_out + eps * (T_a - T_out), rtol=1e-9)
    assert T_out.min() < 250.0  # the throttled air is really cold
    heat = np.trapezoid(r["regulator_mass_flow"] * cp * (r["supply_temperature"] - T_out), r.t)
    assert r["heat_exchanger_heat"][-1] == pytest.approx(heat, rel=0.01)


def test_a_perfect_heat_exchanger_gives_the_isothermal_regulator():
    """Oracle: with effectiveness 1 the air reaches the convertor at ambient temperature, which is
    the isothermal regulator at supply.temperature = ambient: the same drive (1e-5 relative, the
    car's solver tolerance: T_out + 1 (T_a - T_out) rounds to T_a within an ulp, and the solver's
    steps follow)."""
    cycle = "constant:40km/h:60s"
    perfect = drive(car(**{"regulator.heat_exchanger_effectiveness": 1.0}), cycle).summary()
    isothermal = drive(car(**{"regulator.thermal_model": "isothermal"}), cycle).summary()
    for key in ("air_mass_used", "hydraulic_work", "wheel_work", "distance_driven"):
        assert perfect[key] == pytest.approx(isothermal[key], rel=1e-5), key


def test_cold_supply_air_costs_air():
    """Oracle: the convertor fills its chambers by volume, so colder air is more mass per stroke:
    without the heat exchanger the car needs more air for the same distance than with a perfect one
    (the ratio between 1 and the largest T_a/T_s of the drive)."""
    cycle = "constant:40km/h:60s"
    cold = drive(car(**{"regulator.heat_exchanger_effectiveness": 0.0}), cycle)
    warm = drive(car(**{"regulator.heat_exchanger_effectiveness": 1.0}), cycle).summary()
    ratio = cold.summary()["air_mass_used"] / warm["air_mass_used"]
    assert 1.02 < ratio < 293.15 / cold["supply_temperature"].min()


def test_tank_wall_first_law_along_a_drive(wltc1):
    """Oracle: the first law of the lumped wall: m_w c_w (T_w,end - T_a) = heat from the ambient
    air - heat into the gas, both integrated by the model (1e-4, the integrator's tolerance)."""
    pset = wltc1.parameters
    capacity = pset["tank.wall_mass"] * pset["tank.wall_specific_heat"]
    stored = capacity * (wltc1["tank_wall_temperature"][-1] - pset["ambient.temperature"])
    exchanged = wltc1["tank_wall_outer_heat"][-1] - wltc1["tank_heat"][-1]  # [J], a Result is in SI
    assert stored < 0 and stored == pytest.approx(exchanged, rel=1e-4)


def test_adiabatic_tank_follows_coolprops_isentrope():
    """Oracle: CoolProp's isentrope: with no wall mass and no convection the tank's gas expands
    isentropically along the drive: T_end = T(p_end, s(30 MPa gauge, 293.15 K)), 0.5 K (the real
    gas's isentrope is within 0.1 K of CoolProp's, the rest is the drive's solver tolerance; measured
    0.15 K)."""
    CP = pytest.importorskip("CoolProp.CoolProp")
    pset = car(**{"tank.wall_mass": "0 kg", "tank.inner_convection_factor": 0.0, "tank.outer_convection_factor": 0.0,
                  "tank.volume": "40 L", "tank.min_temperature": "50 K"})
    r = drive(pset, "constant:60km/h:200s")
    s0 = CP.PropsSI("S", "P", pset["tank.initial_pressure"] + pset["ambient.pressure"], "T", 293.15, "Air")
    expected = CP.PropsSI("T", "P", r["tank_pressure_abs"][-1], "S", s0, "Air")
    assert r["tank_pressure_abs"][-1] < 15e6
    assert r["tank_temperature"][-1] == pytest.approx(expected, abs=0.5), r["tank_temperature"][-1] - expected


def test_heavy_wall_and_strong_convection_keep_the_tank_isothermal():
    """Oracle: the isothermal limit: a wall of 1e6 kg and a gas-wall exchange 1e4 times the
    correlation's keep the gas at ambient temperature (0.5 K) and the wall there (0.01 K)."""
    pset = car(**{"tank.wall_mass": "1e6 kg", "tank.inner_convection_factor": 1e4, "tank.volume": "40 L"})
    r = drive(pset, "constant:60km/h:200s")
    assert r["tank_pressure_abs"][-1] < 15e6
    assert np.abs(r["tank_temperature"] - 293.15).max() < 0.5
    assert np.abs(r["tank_wall_temperature"] - 293.15).max() < 0.01


def test_a_cold_tank_ends_the_drive(tmp_path, capsys):
    """Oracle: the rule of docs/theory/vehicle.md#tank-wall: the drive ends at the first sample with
    the gas below tank.min_temperature (here 285 K: the sample before is above it, the last at or
    below it within a sample's cooling, 0.5 K), with end_reason tank_cold in the summary and on the
    console."""
    out = tmp_path / "cold"
    assert cli.main(["drive", "--set", "tank.min_temperature=285K", "--out", str(out), "--no-plot"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["end_reason"] == "tank_cold" and s["cycles_completed"] < 1.0
    assert s["tank_temperature_min"] == pytest.approx(285.0, abs=0.5)
    assert "end: tank_cold: the tank gas reached its rated minimum temperature" in capsys.readouterr().out


def test_motor_torque_and_flow_follow_mccandlish_and_dorey():
    """Oracle: McCandlish and Dorey's equations written out again (D per radian), for the motor on
    the convertor's line alone (regeneration off): shaft torque = D p - [T_0(omega) + C_v mu D omega
    + C_f D p tanh(omega/omega_c)] and motor flow = D omega + C_s D p / mu (1e-9 relative)."""
    from alpc.parameters.cycles import DriveCycle

    cycle = load_cycle("wltc-class1")
    r = drive(car(**{"regeneration.enabled": False}), DriveCycle("wltc1 0-200 s", cycle.time[:201], cycle.speed[:201]))
    p = r.parameters
    D = p["motor.displacement"] / (2 * math.pi)
    mu, w, pu = p["hydraulics.oil_viscosity"], r["motor_speed"], r["delivery_pressure"]
    idle = w > 10.0
    assert idle.sum() > 300
    w_c, w_s = p["motor.regularisation_speed"], p["motor.stribeck_speed"]
    base = (p["motor.coulomb_torque"] + (p["motor.breakout_torque"] - p["motor.coulomb_torque"])
            * np.exp(-(w / w_s) ** 2)) * np.tanh(w / w_c)
    torque = D * pu - (base + p["motor.viscous_coefficient"] * mu * D * w
                       + p["motor.friction_coefficient"] * D * np.maximum(pu, 0) * np.tanh(w / w_c))
    flow = D * w + p["motor.slip_coefficient"] * D * pu / mu
    np.testing.assert_allclose(r["shaft_torque"][idle], torque[idle], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r["motor_flow"][idle], flow[idle], rtol=1e-9)


def test_efficiency_map_by_hand():
    """Oracle: the efficiency map's definitions at one point worked by hand: 25 cm^3/rev at
    3000 r/min and 5 MPa with the city car's coefficients: volumetric D w/(D w + C_s D p/mu),
    mechanical (D p - T_l)/(D p) (1e-12)."""
    from alpc.physics.motor_losses import efficiency_map

    p = load_parameter_set("city-car")
    w, dp = 3000 * 2 * math.pi / 60, 5e6
    D, mu = 25e-6 / (2 * math.pi), p["hydraulics.oil_viscosity"]
    leak = p["motor.slip_coefficient"] * D * dp / mu
    loss = (p["motor.coulomb_torque"] + (p["motor.breakout_torque"] - p["motor.coulomb_torque"])
            * math.exp(-(w / p["motor.stribeck_speed"]) ** 2)) * math.tanh(w / p["motor.regularisation_speed"]) \
        + p["motor.viscous_coefficient"] * mu * D * w + p["motor.friction_coefficient"] * D * dp \
        * math.tanh(w / p["motor.regularisation_speed"])
    vol, mech, total = efficiency_map(p, [w], [dp])
    assert vol[0, 0] == pytest.approx(D * w / (D * w + leak), rel=1e-12)
    assert mech[0, 0] == pytest.approx((D * dp - loss) / (D * dp), rel=1e-12)
    assert total[0, 0] == pytest.approx(vol[0, 0] * mech[0, 0], rel=1e-12)
    assert 0.7 < total[0, 0] < 0.95


def test_the_convertor_ignores_the_cars_parameters():
    """Oracle: the paper's convertor numbers themselves: the car's motor model, regeneration, wall and
    regulator parameters change nothing of a convertor run (exact)."""
    base = simulate("paper", duration=2.0).summary()
    changed = load_parameter_set("paper").with_values({
        "motor.loss_model": "mccandlish_dorey", "regeneration.enabled": True, "tank.wall_model": "lumped",
        "regulator.thermal_model": "isenthalpic"})
    other = simulate(changed, duration=2.0).summary()
    for key in ("torque_mean", "speed_mean", "flow_mean", "pressure_mean", "air_mass_used"):
        assert other[key] == base[key], key


def test_regeneration_accumulator_first_law_and_rating(wltc1):
    """Oracle: the gas's closed-form work: energy pumped in - energy given back = the work stored in
    the accumulator at the end, (p0 + p_a) V0/(n - 1) ((V0/(V0 - V))^(n - 1) - 1) - p_a V
    (1e-3 of what was pumped in, the integrator's tolerance); the pressure stays below the rating
    plus the valves' band; it takes most of the braking energy (> 80 %) and gives it back."""
    from alpc.model.vehicle_system import regeneration_energy

    r, s, p = wltc1, wltc1.summary(), wltc1.parameters
    stored = regeneration_energy(r["regeneration_oil_volume"][-1], p) / 1e3  # [kJ], as the summary
    assert s["regenerated_energy"] > 20.0
    assert s["regenerated_energy"] - s["regenerated_energy_used"] == pytest.approx(stored,
                                                                                   abs=1e-3 * s["regenerated_energy"])
    assert r["regeneration_pressure"].max() < p["regeneration.max_pressure"] + 0.5e6
    assert s["regenerated_energy_per_braking_energy"] > 0.8
    assert abs(s["wheel_balance_error"]) < 5e-3


def test_regeneration_saves_air():
    """Oracle: energy: the braking energy the motor stores drives it again, so the same car without
    regeneration uses more air on the same stop-and-go drive, and its friction brakes do all the
    braking."""
    cycle = load_cycle("wltc-class1")
    from alpc.parameters.cycles import DriveCycle

    short = DriveCycle("wltc1 0-300 s", cycle.time[:301], cycle.speed[:301])
    with_regen = drive("city-car", short).summary()
    without = drive(car(**{"regeneration.enabled": False}), short).summary()
    assert with_regen["air_mass_used"] < without["air_mass_used"]
    assert without["regenerated_energy"] == 0.0 and with_regen["brake_work"] < 0.2 * without["brake_work"]


def test_grade_enters_the_road_load_and_the_power_balance():
    """Oracle: the road-load equation with the grade, F = C_rr m g cos(theta) tanh(v/0.1) +
    rho CdA v|v|/2 + m g sin(theta), theta = atan(8 %) (1e-9), and at steady speed the wheels
    deliver the road-load power over the last 60 s (1 %)."""
    p = load_parameter_set("city-car")
    r = drive(p, "constant:30km/h:200s:grade=8%")
    theta = math.atan(0.08)
    v = r["vehicle_speed"]
    expected = (p["vehicle.rolling_resistance"] * p["vehicle.mass"] * 9.80665 * math.cos(theta) * np.tanh(v / 0.1)
                + 0.5 * p["ambient.air_density"] * p["vehicle.drag_area"] * v * np.abs(v)
                + p["vehicle.mass"] * 9.80665 * math.sin(theta))
    np.testing.assert_allclose(r["road_load_force"], expected, rtol=1e-9)
    np.testing.assert_allclose(r["road_grade"], theta, rtol=1e-9)
    k = r.t >= 140.0
    a, b = np.nonzero(k)[0][[0, -1]]
    wheel = (r["wheel_work"][b] - r["wheel_work"][a]) - (r["wheel_drag_work"][b] - r["wheel_drag_work"][a])
    road = r["road_load_work"][b] - r["road_load_work"][a]
    assert wheel == pytest.approx(road, rel=0.01)
    assert np.abs(v[k] - 30 * KMH).max() < 3.2 * KMH


def test_a_grade_the_car_cannot_climb_ends_cleanly(tmp_path, capsys):
    """Oracle: the end rule of docs/theory/vehicle.md#range: on 11 degrees (19 %) the car stalls at
    the start, so the drive ends with trace_lost a few seconds in; exit 0, the summary and the report
    written, one console line saying why, no traceback."""
    out = tmp_path / "hill"
    code = cli.main(["drive", "--set", "vehicle.grade=11deg", "--cycle", "constant:30km/h:120s", "--out", str(out),
                     "--report"])
    captured = capsys.readouterr()
    assert code == 0 and "Traceback" not in captured.err
    s = json.loads((out / "summary.json").read_text())
    assert s["end_reason"] == "trace_lost" and s["duration"] < 15.0 and s["distance_driven"] < 0.01
    assert "end: trace_lost: the car could not follow the cycle" in captured.out
    assert (out / "report.md").exists()


def test_a_drive_of_cycles_ends_where_the_tank_empties(tmp_path, capsys):
    """Oracle: the end rule: with a 25 L tank three WLTC class 1 end on the first of them, at the
    first sample below p_set,max + band (tank_empty): the summary's distance, duration and cycles are
    those of the last sample (the time series ends there), its cycle says what was asked."""
    import pandas as pd

    out = tmp_path / "short"
    assert cli.main(["drive", "--set", "tank.volume=25L", "--repeat", "3", "--out", str(out), "--no-plot"]) == 0
    s = json.loads((out / "summary.json").read_text())
    ts = pd.read_csv(out / "timeseries.csv")
    assert s["end_reason"] == "tank_empty" and s["cycle"] == "wltc-class1 x3"
    assert s["cycles_completed"] == pytest.approx(ts["time [s]"].iloc[-1] / load_cycle("wltc-class1").duration)
    assert s["duration"] == pytest.approx(ts["time [s]"].iloc[-1])
    assert s["distance_driven"] == pytest.approx(ts["distance [km]"].iloc[-1])
    assert ts["tank_pressure_abs [MPa abs]"].iloc[-1] < 1.0 + 0.05 + 0.101325
    assert ts["tank_pressure_abs [MPa abs]"].iloc[-2] >= 1.0 + 0.05 + 0.101325
    assert "end: tank_empty" in capsys.readouterr().out


def test_pressures_figure_names_every_line_outside_the_data(wltc1):
    """Oracle: the figure's own objects: one legend naming the driver's command and the
    regeneration accumulator beside the pressures, placed below the axes (its box under the axes'
    bottom edge), so it covers no data."""
    from alpc.plotting.drive import plot_pressures

    ax = plot_pressures(wltc1)
    legend = ax.get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    assert "driver command u (right axis)" in labels and "regeneration accumulator (gauge)" in labels
    fig = ax.figure
    fig.canvas.draw()
    assert legend.get_window_extent().y1 <= ax.get_window_extent().y0 + 1.0


def test_performance_tests(tmp_path, capsys, monkeypatch):
    """Oracle: the tests' definitions checked on their own drives: the 0-50 km/h time is where the
    full-command speed crosses 50 km/h (0.1 s, a sample); the top speed is the lowest speed of its
    60 s window (1e-9) and no higher than the highest speed driven; the grade found holds 20 km/h for
    60 s within the SAE band and the next one tried, 0.25 % steeper at most, does not. Exit 0 and
    the three files."""
    from alpc.analysis.trace import trace_lost_time
    from alpc.cli import performance

    kept = {}
    run_tests = performance.run_tests
    monkeypatch.setattr(performance, "run_tests", lambda pset, **kw: kept.setdefault("r", run_tests(pset, **kw)))
    out = tmp_path / "perf"
    assert cli.main(["performance", "--out", str(out)]) == 0
    s = json.loads((out / "performance.json").read_text())
    assert {p.name for p in out.iterdir()} == {"performance.json", "performance.png", "parameters.toml"}
    assert "0-50 km/h" in capsys.readouterr().out
    results = kept["r"]
    full = results["drives"]["full command"]
    v = full["vehicle_speed"]
    crossing = full.t[np.argmax(v >= 50 * KMH)]
    assert s["acceleration_time_50"] == pytest.approx(crossing, abs=0.1)
    a, b = results["top_speed_window"]
    window = (full.t >= a - 1e-9) & (full.t <= b + 1e-9)
    assert s["top_speed"] == pytest.approx(v[window].min() / KMH, rel=1e-9)
    assert s["top_speed"] <= v.max() / KMH
    held, steeper = results["drives"][s["gradeability"]], results["drives"][results["steeper_grade"]]
    assert trace_lost_time(held.t, held["vehicle_speed"], held["reference_speed"]) is None
    assert trace_lost_time(steeper.t, steeper["vehicle_speed"], steeper["reference_speed"]) is not None
    assert results["steeper_grade"] - s["gradeability"] <= 0.25 + 1e-9
    assert 5.0 < s["gradeability"] < 30.0 and s["acceleration_time_50"] < 20.0


def test_the_console_counts_its_cycles_in_words(tmp_path, capsys):
    """Oracle: English number agreement on the line after ``alpc drive``'s header: one whole cycle
    is "1 cycle of", two are "2 cycles of"."""
    for repeat, words in (("1", "(1 cycle of constant 30km/h 20s"), ("2", "(2 cycles of constant 30km/h 20s")):
        assert cli.main(["drive", "--cycle", "constant:30km/h:20s", "--repeat", repeat, "--out",
                         str(tmp_path / repeat), "--no-plot"]) == 0
        out = capsys.readouterr().out
        assert words in out, out
