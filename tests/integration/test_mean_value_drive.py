"""The car with the mean-value convertor (docs/theory/mean_value.md) against the detailed car:
range, tank exergy per km and RMSSE on the shipped cycles. The oracle is the detailed car (the
same parameters with ``convertor.fidelity = "detailed"``), the tolerance the mean-value model's
target, 2 %."""
import pytest

from alpc.errors import ParameterError
from alpc.models import DriveScenario, Scenario
from alpc.parameters import load_parameter_set
from alpc.simulation import simulate

#: the three designs of the accuracy test: the default car, a bigger convertor ratio on a shorter
#: stroke, and a longer gear with a lower set-point range and a smaller tank
DESIGNS = {
    "city-car": {},
    "ratio-10-stroke-400mm": {"convertor.area_ratio": 10.0, "convertor.stroke": 0.4},
    "gear-6-0.9MPa-150L": {"drivetrain.gear_ratio": 6.0, "regulator.max_set_pressure": 0.9e6, "tank.volume": 0.15},
}
CYCLES = ("wltc-class1", "wltc-class3b", "nedc", "udds", "hwfet")
COMPARED = ("range", "tank_exergy_per_distance", "rmsse")
TOLERANCE = 0.02


def design(name: str, fidelity: str):
    base = load_parameter_set("city-car")
    return base.with_values({**DESIGNS[name], "convertor.fidelity": fidelity}, origin=f"design {name}")


def range_runs(name: str, cycle: str):
    """Both fidelities' range runs of one design on one cycle."""
    return {f: simulate(design(name, f), DriveScenario(cycle, "until-empty")) for f in ("mean_value", "detailed")}


def differences(runs) -> dict:
    mean_value, detailed = runs["mean_value"].summary(), runs["detailed"].summary()
    return {name: mean_value[name] / detailed[name] - 1.0 for name in COMPARED}


@pytest.fixture(scope="module")
def hwfet():
    return range_runs("city-car", "hwfet")


def test_mean_value_car_matches_the_detailed_car_on_hwfet(hwfet):
    """Oracle: the detailed car, range run of the default car on HWFET: range, tank exergy per km
    (Wh/km) and RMSSE within 2 %; both end for the same reason."""
    off = differences(hwfet)
    assert all(abs(v) <= TOLERANCE for v in off.values()), off
    assert hwfet["mean_value"].summary()["end_reason"] == hwfet["detailed"].summary()["end_reason"]


def test_mean_value_car_has_no_reversals_and_keeps_its_air_account(hwfet):
    """Oracle: the model's definition (no piston, so no valve reversal, where the detailed car
    reverses hundreds of times) and conservation of air mass: the tank's loss equals the
    integrated regulator flow (to the solver's tolerance, 1e-6 relative, as the detailed car)."""
    mv = hwfet["mean_value"]
    assert mv.statistics["reversals"] == 0 < hwfet["detailed"].statistics["reversals"]
    removed = mv.initial_state["tank_air_mass"] - mv["tank_air_mass"][-1]
    assert removed == pytest.approx(mv.quadratures["regulator_air_mass"], rel=1e-6)
    # the air through the convertor: what the line took in, less what it holds more at the end
    assert mv.quadratures["supplied_air_mass"] == pytest.approx(mv.quadratures["regulator_air_mass"], rel=1e-3)


def test_the_convertor_alone_refuses_the_mean_value_fidelity():
    """Oracle: the rule of the parameter: the mean-value convertor is a car's; the convertor alone
    says so, naming the parameter, its value and where it came from."""
    pset = load_parameter_set("paper").with_values({"convertor.fidelity": "mean_value"}, origin="--set")
    with pytest.raises(ParameterError, match=r"convertor.fidelity = mean_value must be detailed .*--set"):
        simulate(pset, Scenario(duration=0.1))


#: the two of the 15 that miss 2 %, and why (docs/theory/mean_value.md#accuracy-on-the-drive-cycles)
MISSES = {("ratio-10-stroke-400mm", "wltc-class1"): "the range ends where the tank gas grazes its rated "
          "minimum temperature: the detailed car's misses it by 2.5 K and drives on (range -23 %)",
          ("gear-6-0.9MPa-150L", "hwfet"): "the car loses the trace after 48 m: Wh/km of the start-up (-3 %)"}


@pytest.mark.slow
@pytest.mark.parametrize("cycle", CYCLES)
@pytest.mark.parametrize("name", list(DESIGNS))
def test_mean_value_car_matches_the_detailed_car_on_every_cycle(name, cycle, request):
    """Oracle: the detailed car, range runs of three designs on every shipped cycle: range, tank
    exergy per km (Wh/km) and RMSSE within 2 % (two known misses expected to fail, strictly: if
    they pass, the table in the docs is out of date)."""
    if (name, cycle) in MISSES:
        request.applymarker(pytest.mark.xfail(reason=MISSES[name, cycle], strict=True))
    off = differences(range_runs(name, cycle))
    assert all(abs(v) <= TOLERANCE for v in off.values()), off


def test_the_quasi_static_line_balances_its_flows_at_every_sample(hwfet):
    """Oracle: conservation of oil on a line without compliance (docs/theory/mean_value.md#the-quasi-static-line):
    at every stored sample of the HWFET range run the convertor's delivery plus the make-up flow
    equals the motor's draw on the line plus the relief, to 1e-8 of the largest delivery (the root's
    tolerance of 1e-3 Pa times the steepest slope, the open make-up valve's ~1e-8 m^3/(s Pa), is
    1e-11 m^3/s); the line pressure is no longer its initial value, and the held accumulator
    neither fills nor empties. (With the integrated line of the earlier version the accumulator
    and the line's compliance took up to 4e-4 m^3/s in the transients: the check fails there.)"""
    import numpy as np

    mv = hwfet["mean_value"]
    net = mv["delivery_flow"] + mv["makeup_flow"] - mv["motor_flow"] - mv["relief_flow"]
    assert np.max(np.abs(net)) <= 1e-8 * np.max(mv["delivery_flow"])
    assert np.ptp(mv["delivery_pressure"]) > 1e6
    assert np.ptp(mv["accumulator_oil_volume"]) == 0.0


def test_the_line_pressure_is_the_root_of_the_line_balance():
    """Oracle: the definition of the root: the line's net inflow (mean_value_line.line_inflow) at
    the returned pressure is zero within its slope (tests/unit/test_line_slopes.py) times the
    tolerance, and of opposite signs 1 kPa either side; or, where the motor draws more than the
    make-up valve can feed even at the oil's vapour pressure (the physical bound), the line
    stands at that pressure and its inflow there is negative. Across supply pressures from the
    map's first row to above its last, motor speeds from standing to 6000 r/min (the make-up
    valve's range) and line shares 0-1; both cases occur."""
    import numpy as np

    from alpc.model import vehicle_layout as V
    from alpc.model.mean_value_line import LINE_PRESSURE_TOLERANCE, cavitation_pressure, line_inflow, line_pressure
    from alpc.models import CAR

    pset = design("city-car", "mean_value")
    B = CAR.pack(pset, DriveScenario("hwfet"))
    P = B[:V.N_PARAMS]
    M = B[V.CYCLE_OFFSET + V.CYCLE_ARRAYS * int(P[V.K_N_CYCLE]):]
    floor = cavitation_pressure(P)
    assert floor == pset["hydraulics.vapour_pressure"] - pset["ambient.pressure"]
    roots = cavitating = 0
    for p_supply in np.linspace(0.0, 1.2e6, 9):
        for w in np.linspace(0.0, 630.0, 8):
            for d_l in (0.0, 0.4, 1.0):
                pu = line_pressure(p_supply, w, d_l, P, M, 1.0)
                f, slope = line_inflow(pu, p_supply, w, d_l, P, M, 1.0)
                if pu == floor and f < 0.0:
                    cavitating += 1
                    continue
                below, above = (line_inflow(pu + dp, p_supply, w, d_l, P, M, 1.0)[0] for dp in (-1e3, 1e3))
                assert abs(f) <= abs(slope) * LINE_PRESSURE_TOLERANCE + 1e-15, (p_supply, w, d_l, pu, f)
                assert below > 0.0 > above or (below == above == 0.0), (p_supply, w, d_l, pu)
                roots += 1
    assert roots + cavitating == 216 and roots > 150 and cavitating > 0
