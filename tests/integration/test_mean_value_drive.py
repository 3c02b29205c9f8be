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


def test_the_mean_value_line_crosses_the_accumulators_precharge_slowly_without_failing():
    """Oracle: the accumulator's law of the detailed convertor (system._accumulator) outside the
    join, a continuous value and slope at both its ends (one-sided differences agree to 1e-3, or
    1e-4 of the stop's stiffness), the pressure rising with the volume through it; and a drive whose delivery line rises slowly through the
    precharge (gear 5.72, 30 km/h), where the kink made CVODE fail at rtol 1e-6, finishes at both
    tolerances."""
    import numpy as np

    from alpc.model import layout as L
    from alpc.model.mean_value_system import _accumulator_joined
    from alpc.model.system import _accumulator
    from alpc.models import CAR

    pset = design("city-car", "mean_value").with_values({"drivetrain.gear_ratio": 5.720798063598169,
                                                          "tank.volume": 0.19486494471372443}, origin="test")
    P = CAR.pack(pset, DriveScenario("constant:30km/h:20s"))[:L.N_PARAMS]
    width = P[L.K_P_0] / P[L.K_K_HS]
    for V in (-3 * width, -1.01 * width, 0.0, 1e-9, 1e-6):
        assert _accumulator_joined(V, P) == _accumulator(V, P)
    h = 1e-5 * width
    for edge in (-width, 0.0):
        left = (_accumulator_joined(edge, P) - _accumulator_joined(edge - h, P)) / h
        right = (_accumulator_joined(edge + h, P) - _accumulator_joined(edge, P)) / h
        assert right == pytest.approx(left, rel=1e-3, abs=1e-4 * P[L.K_K_HS])
    values = [_accumulator_joined(V, P) for V in np.linspace(-1.5 * width, 0.5 * width, 201)]
    assert np.all(np.diff(values) > 0)
    for rtol in (1e-5, 1e-6):
        r = simulate(pset, DriveScenario("constant:30km/h:20s", rtol=rtol))
        assert r.summary()["end_reason"] == "cycle_done"
