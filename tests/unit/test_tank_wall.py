"""The tank's lumped wall and its free convection (alpc.physics.tank_wall). Oracles: CoolProp
(air's transport properties and dew line; the isentrope of an adiabatic tank), the first law of
the gas and its wall together, the limits of a heavy wall, and Churchill and Chu's correlation
written out again."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from alpc.physics.real_gas import density_from_pressure, gas_state
from alpc.physics.tank import tank_rates_with_heat
from alpc.physics.tank_wall import (air_transport, churchill_chu_cylinder, dew_temperature, massless_wall_temperature,
                                    wall_heat_flows)

CP = pytest.importorskip("CoolProp.CoolProp")
R, CV, P_ATM, T_A = 287.0, 287.0 / 0.4, 101325.0, 293.15
VOLUME = 0.175
DIAMETER = (4 * VOLUME / (3 * math.pi)) ** (1 / 3)
AREA = 3.5 * math.pi * DIAMETER ** 2


def _gas_points(t_min):
    for T in (160.0, 200.0, 240.0, 280.0, 320.0):
        if T < t_min:
            continue
        for p in np.geomspace(0.1e6, 35e6, 12):
            if CP.PropsSI("Phase", "P", p, "T", T, "Air") in (CP.iphase_gas, CP.iphase_supercritical,
                                                              CP.iphase_supercritical_gas):
                yield p, T, CP.PropsSI("D", "P", p, "T", T, "Air")


def test_viscosity_and_conductivity_against_coolprop():
    """Oracle: CoolProp's viscosity and thermal conductivity of air (gas phase, 0.1-35 MPa): the
    viscosity within 3 % from 160 K, the conductivity within 9 % from 160 K (its critical
    enhancement) and 5 % from 200 K, the tank's range."""
    for p, T, rho in _gas_points(160.0):
        mu, k = air_transport(rho, T)
        assert mu == pytest.approx(CP.PropsSI("V", "P", p, "T", T, "Air"), rel=0.03), (p, T)
        assert k == pytest.approx(CP.PropsSI("L", "P", p, "T", T, "Air"), rel=0.09 if T < 200 else 0.05), (p, T)


def test_dew_line_against_coolprop():
    """Oracle: CoolProp's dew-point temperature of air (pseudo-pure, quality 1) over 0.1-3.7 MPa;
    0.5 K. Above the critical pressure the limit is the critical temperature (Lemmon et al. 2000:
132.5306 K)."""
    for p in np.geomspace(0.1e6, 3.7e6, 20):
        assert dew_temperature(p) == pytest.approx(CP.PropsSI("T", "P", p, "Q", 1, "Air"), abs=0.5), p
    assert dew_temperature(30e6) == pytest.approx(132.5306)


def test_churchill_chu_as_written():
    """Oracle: Churchill and Chu (1975), horizontal cylinder, written out again:
    Nu = {0.60 + 0.387 Ra^(1/6) / [1 + (0.559/Pr)^(9/16)]^(8/27)}^2 (1e-12)."""
    for ra in (0.0, 1.0, 1e4, 1e9, 1e13):
        for pr in (0.7, 1.5, 5.0):
            expected = (0.60 + 0.387 * ra ** (1 / 6) / (1 + (0.559 / pr) ** (9 / 16)) ** (8 / 27)) ** 2
            assert churchill_chu_cylinder(ra, pr) == pytest.approx(expected, rel=1e-12)


def _blow_down(wall_capacity, inner, outer, q=0.05, p_end=10e6, real=True):
    """The tank (175 L from 30 MPa, 293.15 K) emptied at ``q`` [kg/s] down to ``p_end`` with the
    lumped wall of heat capacity ``wall_capacity`` [J/K] and the convection factors ``inner``,
    ``outer``; returns (gas mass, gas T, wall T, integrated wall-to-gas heat, ambient-to-wall heat)."""
    m0 = VOLUME * density_from_pressure(30e6 + P_ATM, T_A, R, real)
    flag = 1.0 if real else 0.0

    def rates(t, y):
        m, T, Tw = y[:3]
        rho = m / VOLUME
        if wall_capacity > 0:
            heat, heat_outer = wall_heat_flows(rho, T, Tw, T_A, P_ATM, DIAMETER, AREA, AREA, inner, outer, R, CV, flag)
            dTw = (heat_outer - heat) / wall_capacity
        else:
            Tw = massless_wall_temperature(rho, T, T_A, P_ATM, DIAMETER, AREA, AREA, inner, outer, R, CV, flag)
            heat, heat_outer = wall_heat_flows(rho, T, Tw, T_A, P_ATM, DIAMETER, AREA, AREA, inner, outer, R, CV, flag)
            dTw = 0.0
        dm, dT, p = tank_rates_with_heat(m, T, q, VOLUME, heat, R, CV, flag)
        return [dm, dT, dTw, heat, heat_outer]

    def reached(t, y):
        return gas_state(y[0] / VOLUME, y[1], R, CV, flag)[0] - (p_end + P_ATM)
    reached.terminal = True
    sol = solve_ivp(rates, (0.0, 1e5), [m0, T_A, T_A, 0.0, 0.0], events=reached, rtol=1e-10, atol=1e-9,
                    method="LSODA")
    return sol.y[:, -1]


def test_adiabatic_blow_down_with_a_massless_wall_without_convection():
    """Oracle: CoolProp's isentrope: with no wall mass and no convection the gas left in the tank
    expands isentropically (its outflow leaves at the tank state), T(p = 10 MPa, s = s(30 MPa,
    293.15 K)); 0.3 K (the real gas against CoolProp: 0.07 K)."""
    m, T, Tw, heat, _ = _blow_down(0.0, 0.0, 0.0)
    s0 = CP.PropsSI("S", "P", 30e6 + P_ATM, "T", T_A, "Air")
    assert T == pytest.approx(CP.PropsSI("T", "P", 10e6 + P_ATM, "S", s0, "Air"), abs=0.3)
    assert heat == 0.0


def test_a_very_heavy_wall_stays_at_ambient_and_gives_the_isothermal_limit():
    """Oracle: the limits. A wall of 1e12 J/K does not move from ambient (1e-3 K); with a strong
    exchange inside (factor 1e4) the gas stays at ambient too (0.1 K) and the mass left is
    CoolProp's density at 10 MPa and ambient temperature (0.1 %: the real gas's density within 0.023 %,
    the 0.1 K of temperature 0.04 %)."""
    m, T, Tw, heat, heat_outer = _blow_down(1e12, 1e4, 1.0, q=0.01)
    assert Tw == pytest.approx(T_A, abs=1e-3)
    assert T == pytest.approx(T_A, abs=0.1)
    assert m / VOLUME == pytest.approx(CP.PropsSI("D", "P", 10e6 + P_ATM, "T", T_A, "Air"), rel=1e-3)


def test_gas_and_wall_conserve_energy():
    """Oracle: the first law of the wall: m_w c_w (T_w,end - T_a) = heat from the ambient air - heat
    into the gas, both integrated (1e-6 relative); and the order of the temperatures: a 70 kg wall
    keeps the gas warmer than the adiabatic tank, and is itself between the gas and the ambient air."""
    capacity = 70.0 * 1100.0
    m, T, Tw, heat, heat_outer = _blow_down(capacity, 1.0, 1.0)
    assert capacity * (Tw - T_A) == pytest.approx(heat_outer - heat, rel=1e-6)
    T_adiabatic = _blow_down(0.0, 0.0, 0.0)[1]
    assert T_adiabatic < T < T_A and T < Tw < T_A


def test_massless_wall_balances_its_heat_flows():
    """Oracle: the definition of a massless wall: the heat from the ambient air equals the heat into
    the gas at its temperature (1e-6 of either), which lies between the two temperatures."""
    rho = density_from_pressure(20e6, 250.0, R, True)
    Tw = massless_wall_temperature(rho, 250.0, T_A, P_ATM, DIAMETER, AREA, AREA, 1.0, 1.0, R, CV, 1.0)
    heat, heat_outer = wall_heat_flows(rho, 250.0, Tw, T_A, P_ATM, DIAMETER, AREA, AREA, 1.0, 1.0, R, CV, 1.0)
    assert 250.0 < Tw < T_A
    assert heat == pytest.approx(heat_outer, rel=1e-6)
