"""The car around the convertor (docs/theory/vehicle.md), end to end. Oracles: the analytic
coast-down, the steady-cruise power balance, conservation of air mass (tank loss = integrated
regulator flow), the energy chain's order (second law) and the wheel balance (work = road load +
brakes + kinetic energy), the regulator's droop law, and the issue's sizing targets."""
import json

import numpy as np
import pytest

from alpc import cli
from alpc.model.vehicle_derived import equivalent_mass
from alpc.parameters import load_parameter_set
from alpc.parameters.cycles import DriveCycle, load_cycle
from alpc.analysis.energy import CHAIN, LOSSES
from alpc.analysis.trace import time_outside_band, tolerance_band
from alpc.models import DriveScenario
from alpc.simulation import simulate

KMH = 1 / 3.6


def drive(parameters, cycle, repeat=1, **options):
    """One drive through the one pipeline (alpc.simulate with the car's scenario)."""
    return simulate(parameters, DriveScenario(cycle, repeat, **options))


@pytest.fixture(scope="module")
def wltc1():
    """The default car on a full WLTC class 1 (the issue's headline run)."""
    return drive("city-car", "wltc-class1")


def test_default_car_follows_wltc_class1_within_the_band(wltc1):
    """Oracle: the issue: within +-3.2 km/h / +-1 s of the cycle (less than 0.5 s outside the band
    in 1022 s, nowhere more than 2 s); and the distance equals the cycle's to 1 % (J2951 DR)."""
    r = wltc1
    lower, upper = tolerance_band(r.t, r["reference_speed"])
    outside = ((lower > 0) & (r["vehicle_speed"] < lower)) | (r["vehicle_speed"] > upper)
    longest, run = 0, 0
    for o in outside:
        run = run + 1 if o else 0
        longest = max(longest, run)
    assert longest * 0.1 <= 2.0
    assert time_outside_band(r.t, r["vehicle_speed"], r["reference_speed"]) < 0.5
    assert r["distance"][-1] == pytest.approx(load_cycle("wltc-class1").distance, rel=0.01)


def test_air_removed_equals_integrated_regulator_flow(wltc1):
    """Oracle: conservation of air: tank mass lost = integral of the regulator flow, 1e-6 relative."""
    r = wltc1
    removed = r.initial_state["tank_air_mass"] - r["tank_air_mass"][-1]
    assert removed > 1.0
    assert removed == pytest.approx(r.quadratures["regulator_air_mass"], rel=1e-6)


def test_energy_chain_is_ordered_and_the_wheel_balance_closes(wltc1):
    """Oracle: second law along the chain (tank exergy >= supply >= convertor air >= hydraulic,
    hydraulic + the regeneration accumulator's >= shaft >= wheel) and the wheel balance: net
    traction = road load + brakes + kinetic energy change, 0.5 %. The supply line (a litre at up
    to 1 MPa, its air at the regulated air's changing temperature) may end with a few grams more
    or less than it started: supply and convertor air agree within 1e-4 of either."""
    s = wltc1.summary()
    values = [s[k] for k in CHAIN]
    values[3] += s["regenerated_energy_used"]  # the motor's oil: the convertor's and the accumulator's
    assert values[0] >= values[1] and values[2] >= values[3] - s["regenerated_energy_used"], values
    assert values[1] == pytest.approx(values[2], rel=1e-4)
    assert all(a >= b for a, b in zip(values[2:], values[3:])), values
    assert values[-1] > 0.0
    assert abs(s["wheel_balance_error"]) < 5e-3


def test_delivery_pressure_max_is_the_highest_recorded_line_pressure(wltc1):
    """Oracle: the recorded signal (the summary's maximum is over the samples it was given) and
    statics: the line cannot rise above the convertor's stall pressure n p_set,max (gauge) at the
    highest set pressure, nor above the relief valve's cracking pressure plus its override."""
    s = wltc1.summary()
    assert s["delivery_pressure_max"] == pytest.approx(np.max(wltc1["delivery_pressure"]) / 1e6, rel=1e-12)
    pset = wltc1.parameters
    assert 1.0 < s["delivery_pressure_max"] < pset["convertor.area_ratio"] * pset["regulator.max_set_pressure"] / 1e6


def test_regulator_holds_the_set_pressure_within_its_band(wltc1):
    """Oracle: the droop law: while the tank is above the set pressure and the command is steady
    (the line's time constant is below a millisecond), p_set - band <= p_s (gauge) <= p_set (+1 kPa)."""
    r = wltc1
    pset = r.parameters
    band, p_atm = pset["regulator.band"], pset["ambient.pressure"]
    p_set, p_s = r["set_pressure"], r["supply_pressure_abs"] - p_atm
    steady = np.zeros(len(r.t), bool)  # the command changes by < 20 kPa over the neighbouring samples
    steady[1:-1] = np.maximum(np.abs(np.diff(p_set)[:-1]), np.abs(np.diff(p_set)[1:])) < 2e4
    steady &= (p_set > 0.2e6) & (r["tank_pressure_abs"] > p_set + p_atm + band)
    assert steady.sum() > 100
    assert np.all(p_s[steady] <= p_set[steady] + 1e3)
    assert np.all(p_s[steady] >= p_set[steady] - band - 1e3)


def test_regulator_follows_the_tank_below_the_set_pressure():
    """Oracle: below p_set the regulator is wide open: p_s <= p_t and within the valve's drop of it."""
    pset = load_parameter_set("city-car").with_values({"tank.initial_pressure": "1.3 MPa"}, numbers_are_si=False)
    r = drive(pset, "constant:45km/h:150s", stops=False)  # on past the empty tank
    low = r["tank_pressure_abs"] < r["set_pressure"] + pset["ambient.pressure"]
    assert low.sum() > 50
    p_t, p_s = r["tank_pressure_abs"][low], r["supply_pressure_abs"][low]
    assert np.all(p_s <= p_t + 1e3)
    assert np.median(p_t - p_s) < 0.05e6


def test_coast_down_matches_the_analytic_solution():
    """Oracle: m_eq dv/dt = -(A + C v^2), v = sqrt(A/C) tan(atan(v0 sqrt(C/A)) - sqrt(A C) t/m_eq),
    with the drive shut off and a frictionless motor (the paper's loss model, its torques at zero)
    freewheeling through a large make-up valve; 0.5 %."""
    pset = load_parameter_set("city-car").with_values({"motor.loss_model": "paper",
        "motor.breakout_torque": "0 N*m", "motor.coulomb_torque": "0 N*m", "motor.internal_leakage": "0 m^3/(s*Pa)",
        "motor.external_leakage": "0 m^3/(s*Pa)", "line.makeup_valve_diameter": "60 mm",
        "check_valve.cracking_pressure_suction": "0.001 MPa", "check_valve.opening_pressure_band": "0.002 MPa"},
        numbers_are_si=False)
    v0 = 60 * KMH
    r = drive(pset, DriveCycle("coast", np.array([0.0, 60.0]), np.array([0.0, 0.0])), drive_on=False,
              initial_speed=v0)
    m = equivalent_mass(pset)
    A = pset["vehicle.rolling_resistance"] * pset["vehicle.mass"] * 9.80665
    C = 0.5 * pset["ambient.air_density"] * pset["vehicle.drag_area"]
    analytic = np.sqrt(A / C) * np.tan(np.arctan(v0 * np.sqrt(C / A)) - np.sqrt(A * C) * r.t / m)
    moving = analytic > 2.0
    assert moving.sum() > 300
    np.testing.assert_allclose(r["vehicle_speed"][moving], analytic[moving], rtol=5e-3)


def test_steady_cruise_wheel_power_equals_road_load_power():
    """Oracle: at constant speed the wheels deliver the road-load power (no brakes, no
    acceleration): the work over the last 40 s agree to 1 %."""
    r = drive("city-car", "constant:50km/h:120s")
    k = r.t >= 80.0
    a, b = np.nonzero(k)[0][[0, -1]]
    wheel = (r["wheel_work"][b] - r["wheel_work"][a]) - (r["wheel_drag_work"][b] - r["wheel_drag_work"][a])
    road = r["road_load_work"][b] - r["road_load_work"][a]
    assert r["brake_work"][b] - r["brake_work"][a] < 1e-3 * road
    assert wheel == pytest.approx(road, rel=0.01)
    assert np.abs(r["vehicle_speed"][k] - 50 * KMH).max() < 3.2 * KMH


def test_sizing_rule_top_speed_and_acceleration():
    """Oracle: the city-car's sizing targets: 0-50 km/h within 15 s and 65 km/h on the flat, full tank
    (the drive goes on where the car falls behind its flat-out cycle)."""
    cycle = DriveCycle("flat out", np.array([0.0, 1.0, 50.0]), np.array([0.0, 75 * KMH, 75 * KMH]))
    r = drive("city-car", cycle, stops=False)
    v = r["vehicle_speed"]
    assert r.t[np.argmax(v >= 50 * KMH)] < 15.0 and v.max() >= 50 * KMH
    assert v[-1] >= 65 * KMH


@pytest.mark.parametrize("gas_model", ["ideal", "real"])
def test_mass_balance_for_both_gas_models(gas_model):
    """Oracle: conservation of air mass, 1e-6 relative, for either gas model; the ideal tank holds
    about 10 % more air at 30 MPa (CoolProp: real gas is less dense)."""
    pset = load_parameter_set("city-car").with_values({"tank.gas_model": gas_model})
    c = load_cycle("wltc-class1")
    short = DriveCycle("wltc1 0-120 s", c.time[:121], c.speed[:121])
    r = drive(pset, short)
    removed = r.initial_state["tank_air_mass"] - r["tank_air_mass"][-1]
    assert removed == pytest.approx(r.quadratures["regulator_air_mass"], rel=1e-6)
    expected = 62.8 if gas_model == "ideal" else 56.6  # the real tank: CoolProp's 56.64 kg
    assert r.initial_state["tank_air_mass"] == pytest.approx(expected, rel=0.01)


def test_cli_drive_writes_summary_with_the_issue_keys(tmp_path, capsys):
    """Oracle: the issue's summary contract; the JSON agrees with the API's summary."""
    out = tmp_path / "d"
    assert cli.main(["drive", "--cycle", "constant:30km/h:40s", "--out", str(out), "--no-plot"]) == 0
    s = json.loads((out / "summary.json").read_text())
    keys = {"distance_driven", "duration", "cycles_completed", "end_reason", "range", "tank_initial_air_mass",
            "air_mass_used", "air_mass_per_distance", "tank_pressure_end_gauge", "tank_exergy_used", "supply_air_exergy",
            "convertor_air_exergy", "hydraulic_work", "motoring_shaft_work", "wheel_work", "brake_work",
            "road_load_work", "wheel_work_per_tank_exergy_used", "tank_exergy_per_distance", "rmsse",
            "time_outside_band", "energy_rating", "distance_rating", "inertial_work_rating", "units"}
    assert keys <= set(s)
    assert s["end_reason"] == "cycle_done" and s["range"] is None
    assert s["air_mass_per_distance"] == pytest.approx(s["air_mass_used"] * 1e3 / s["distance_driven"], rel=1e-9)
    assert {p.name for p in out.iterdir()} == {"timeseries.csv", "summary.json", "parameters.toml"}


@pytest.mark.parametrize("argv, match", [
    (["--cycle", "wltc-clas1"], "did you mean wltc-class1"),
    (["--set", "tank.volume=0L"], r"tank.volume = 0 L must be > 0 L"),
    (["--set", "regulator.max_set_pressure=40MPa"], r"regulator.max_set_pressure = 40 MPa must be below tank.initial_pressure"),
    (["--set", "drivetrain.gear_ratio=0"], r"drivetrain.gear_ratio = 0 must be > 0"),
    (["--repeat", "0"], r"--repeat = '0' must be a whole number"),
])
def test_cli_drive_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, argv, match):
    """Oracle: the issue's bad-input contract: one line on stderr, exit 2, no output folder."""
    import re

    out = tmp_path / "bad"
    assert cli.main(["drive", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(match, err[0]), err
    assert not out.exists()


def test_cli_drive_bad_cycle_file(tmp_path, capsys):
    """Oracle: a cycle file that does not parse: exit 2 naming row and column."""
    bad = tmp_path / "c.csv"
    bad.write_text("time [s],speed [km/h]\n0,0\n1,x\n")
    assert cli.main(["drive", "--cycle", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "row 3, column 'speed [km/h]'" in capsys.readouterr().err


def test_range_run_ends_with_a_reason_and_the_loss_chain_explains_it(tmp_path, capsys):
    """Oracle: with a 25 L tank the car empties within one WLTC class 1: the run ends at the first
    moment the tank is below p_set,max + band (tank_empty), the range is the distance there, and the
    losses of the chain add up to tank exergy + what the regeneration accumulator gave the motor -
    wheel work (1e-9). The report is written, with the energy at the plug."""
    out = tmp_path / "range"
    code = cli.main(["drive", "--set", "tank.volume=25L", "--repeat", "until-empty", "--out", str(out)])
    assert code == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["end_reason"] == "tank_empty"
    assert 0.3 < s["range"] < 8.0 and s["range"] == s["distance_driven"]
    limit = 1.0 + 0.05  # regulator.max_set_pressure + regulator.band [MPa gauge]
    assert s["tank_pressure_end_gauge"] == pytest.approx(limit, abs=0.05)
    losses = sum(s[f"{name}_loss"] for name, _, _ in LOSSES)
    assert losses == pytest.approx(s["tank_exergy_used"] + s["regenerated_energy_used"] - s["wheel_work"], rel=1e-9)
    assert {"report.md", "report.html", "energy_chain.png", "speed.png", "tank.png", "pressures.png",
            "motor_map.png"} <= {p.name for p in out.iterdir()}
    report = (out / "report.md").read_text()
    assert "regulator throttling" in report and "Energy at the plug" in report
    assert "x3" not in report.splitlines()[0] and "until-empty" in report.splitlines()[0]


def test_range_run_ends_when_the_trace_is_lost():
    """Oracle: on a 12 % grade the car cannot hold 60 km/h (grade force alone is 530 N, about
    9 kW): the run ends with trace_lost while the tank is still full (> 25 MPa)."""
    pset = load_parameter_set("city-car").with_values({"vehicle.grade": "6.84 deg"}, numbers_are_si=False)
    r = drive(pset, "constant:60km/h:120s", "until-empty")
    assert r.summary()["end_reason"] == "trace_lost"
    assert r["tank_pressure_abs"][-1] > 25e6
    lower = tolerance_band(r.t, r["reference_speed"])[0]
    assert r["vehicle_speed"][-1] < lower[-1]


def test_repeats_continue_states_and_integrals():
    """Oracle: a cycle driven 3 times, each repeat continuing the last, covers 3 times the distance
    of one (1 %), and air mass stays conserved across the joins (1e-6)."""
    c = load_cycle("wltc-class1")
    short = DriveCycle("wltc1 0-120 s", c.time[:121], c.speed[:121])
    r = drive("city-car", short, repeat=3)
    assert r.t[-1] == pytest.approx(3 * short.duration)
    assert np.all(np.diff(r.t) > 0)
    assert r["distance"][-1] == pytest.approx(3 * short.distance, rel=0.01)
    removed = r.initial_state["tank_air_mass"] - r["tank_air_mass"][-1]
    assert removed == pytest.approx(r.quadratures["regulator_air_mass"], rel=1e-6)


def test_cli_drive_user_cycle_csv(tmp_path):
    """Oracle: a user CSV in mph and minutes drives its own distance (1 %)."""
    path = tmp_path / "mine.csv"
    path.write_text("# my commute\ntime [min],speed [mph]\n0,0\n0.25,20\n1.5,20\n1.75,0\n2,0\n")
    out = tmp_path / "o"
    assert cli.main(["drive", "--cycle", str(path), "--out", str(out), "--no-plot"]) == 0
    s = json.loads((out / "summary.json").read_text())
    expected = 20 * 0.44704 * (75 + 15)  # [m]: 75 s at 20 mph plus two 15 s ramps at half speed
    assert s["distance_driven"] * 1e3 == pytest.approx(expected, rel=0.01)
