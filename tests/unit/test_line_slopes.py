"""The slopes Newton's method of the mean-value car's quasi-static line uses
(alpc.model.mean_value_line.line_pressure): each against a central difference of the function it
is the slope of. The oracle is the definition of the derivative; the tolerance 1e-6 relative (the
difference step is 1e-4 of the scale, so its own error is about 1e-8) plus an absolute floor
where the slope vanishes."""
import numpy as np
import pytest

from alpc.physics.hydraulics import check_valve_flow, check_valve_flow_slope
from alpc.physics.motor_losses import leakage_coefficient, motor_losses
from alpc.physics.smooth import smoothstep, smoothstep_slope, softplus, softplus_slope


def central(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


def test_smoothstep_and_softplus_slopes_are_their_derivatives():
    for z in np.linspace(-0.2, 1.2, 29):
        assert smoothstep_slope(z) == pytest.approx(central(smoothstep.py_func, z, 1e-6), rel=1e-6, abs=1e-5)
    for z in np.linspace(-50.0, 50.0, 41):
        assert softplus_slope(z, 2.0) == pytest.approx(central(lambda x: softplus(x, 2.0), z, 1e-4), rel=1e-6,
                                                       abs=1e-12)


def test_check_valve_slope_is_the_derivative_of_its_flow():
    """Across reverse flow (leakage), the laminar end, the opening band and far above cracking."""
    args = (2e-4, 3e4, 0.62, 870.0, 2e4, 5e3, 1e-3)  # area, cracking, C_d, rho, band, laminar, leakage
    for dp in np.concatenate([np.linspace(-2e5, 2e5, 41), [3.1e4, 4.9e4, 1e6]]):
        if abs(dp - 3e4) < 1.0 or abs(dp - 5e4) < 1.0:
            continue  # the band's ends, where smoothstep's second derivative jumps
        expected = central(lambda x: check_valve_flow(x, *args), dp, 1e-2)
        assert check_valve_flow_slope(dp, *args) == pytest.approx(expected, rel=1e-6, abs=1e-16)


def test_the_leakage_coefficient_is_the_motors_leakage_per_pressure():
    """Both loss models' leakage is laminar: motor_losses' leakage is the coefficient times the pressure."""
    for md in (0.0, 1.0):
        k = leakage_coefficient(4e-6, 0.028, 1.8e-9, 3e-12, md)
        for dp in (-2e5, 1e6, 9e6):
            leak = motor_losses(300.0, dp, 4e-6, 0.028, 1.8e-9, 6e4, 0.007, 3e-12, 0.5, 0.3, 2.5, 0.5, md)[0]
            assert leak == pytest.approx(k * dp, rel=1e-14)


def test_the_line_balance_slope_is_the_derivative_of_the_balance():
    """The net inflow of the line (map delivery with its cubics across columns and rows, make-up,
    relief, leakage) against its central difference, at supply pressures between and beyond the
    map's rows and line pressures from the make-up valve's range to the relief's."""
    from alpc.model import vehicle_layout as V
    from alpc.model.mean_value_line import line_inflow
    from alpc.models import CAR, DriveScenario
    from alpc.parameters import load_parameter_set

    pset = load_parameter_set("city-car").with_values({"convertor.fidelity": "mean_value"}, origin="test")
    B = CAR.pack(pset, DriveScenario("hwfet"))
    P = B[:V.N_PARAMS]
    M = B[V.CYCLE_OFFSET + V.CYCLE_ARRAYS * int(P[V.K_N_CYCLE]):]
    checked = 0
    for p_supply in (3.3e4, 2.5e5, 7.7e5, 1.3e6):
        for pu in np.linspace(-9e4, 9.9e6, 37):
            f = lambda x: line_inflow(x, p_supply, 210.0, 0.8, P, M, 0.97)[0]
            expected = central(f, pu, 10.0)
            assert line_inflow(pu, p_supply, 210.0, 0.8, P, M, 0.97)[1] == pytest.approx(expected, rel=1e-5,
                                                                                       abs=1e-14)
            checked += 1
    assert checked == 148
