"""The tank's gas model and energy balance. Oracles: CoolProp (air, pseudo-pure; a test
dependency), the exact isentrope of an adiabatic open tank, the ideal-gas closed form, and the
isothermal limit."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from alpc.model.vehicle_derived import initial_tank_mass, tank_wall_area
from alpc.parameters import load_parameter_set
from alpc.physics.real_gas import density_from_pressure, real_gas_state
from alpc.physics.tank import tank_rates

CP = pytest.importorskip("CoolProp.CoolProp")
R, CV, P_ATM, T_A = 287.0, 287.0 / 0.4, 101325.0, 293.15


@pytest.mark.parametrize("temperature", [200.0, 220.0, 250.0, 280.0, 300.0, 320.0])
def test_real_gas_density_within_0_1_percent_of_coolprop(temperature):
    """Oracle: CoolProp air density over 0.1-35 MPa at 200-320 K; tolerance 0.1 % (measured 0.023 % at
    worst: the same equation of state, with alpc's R = 287 J/(kg K) for CoolProp's 287.05), and the
    pressure back from that density to 0.1 % likewise."""
    for p in np.geomspace(0.1e6, 35e6, 25):
        rho = density_from_pressure(p, temperature, R, True)
        reference = CP.PropsSI("D", "P", p, "T", temperature, "Air")
        assert rho == pytest.approx(reference, rel=1e-3), (p, temperature)
        assert real_gas_state(reference, temperature, R, CV)[0] == pytest.approx(p, rel=1e-3), (p, temperature)


def test_ideal_gas_is_10_percent_off_at_30_MPa():
    """Oracle: CoolProp; the reason the real-gas model exists (ideal ~10 % off at 30 MPa, 293 K)."""
    ideal = density_from_pressure(30e6, 293.15, R, False)
    ratio = ideal / CP.PropsSI("D", "P", 30e6, "T", 293.15, "Air")
    assert 1.07 < ratio < 1.14  # the ideal gas overstates the mass by about 10 %


def test_default_tank_air_mass():
    """Oracle: CoolProp mass of 175 L at 30 MPa gauge, 293.15 K (about 56.6 kg); 1 %."""
    pset = load_parameter_set("city-car")
    reference = 0.175 * CP.PropsSI("D", "P", 30e6 + P_ATM, "T", T_A, "Air")
    assert initial_tank_mass(pset) == pytest.approx(reference, rel=0.01)
    # the tank's own wall: a cylinder L = 3 D of 175 L
    D = (4 * 0.175 / (3 * np.pi)) ** (1 / 3)
    assert tank_wall_area(pset) == pytest.approx(np.pi * D * 3 * D + 2 * np.pi * D ** 2 / 4, rel=1e-12)


def _blow_down(real, conductance, p_end, q=0.05, volume=0.175):
    m0 = volume * density_from_pressure(30e6 + P_ATM, T_A, R, real)

    def rates(t, y):
        dm, dT, p, heat = tank_rates(y[0], y[1], q, volume, conductance, T_A, R, CV, 1.0 if real else 0.0)
        return [dm, dT]

    def reached(t, y):
        return tank_rates(y[0], y[1], q, volume, conductance, T_A, R, CV, 1.0 if real else 0.0)[2] - p_end
    reached.terminal = True
    sol = solve_ivp(rates, (0.0, 1e4), [m0, T_A], events=reached, rtol=1e-10, atol=1e-10, method="LSODA")
    return sol.y[:, -1], m0


def test_adiabatic_blow_down_matches_coolprop_isentrope():
    """Oracle: with the gas leaving at the tank state, the gas left in an adiabatic tank follows
    its isentrope exactly; CoolProp's T(p = 10 MPa, s = s(30 MPa, 293.15 K)); tolerance 0.3 K
    (measured 0.07 K: alpc's constant c_v0 for air's)."""
    (m, T), _ = _blow_down(True, 0.0, 10e6 + P_ATM)
    s0 = CP.PropsSI("S", "P", 30e6 + P_ATM, "T", T_A, "Air")
    reference = CP.PropsSI("T", "P", 10e6 + P_ATM, "S", s0, "Air")
    assert T == pytest.approx(reference, abs=0.3)
    assert T < 230.0  # a real cooling, not a trivially isothermal tank


def test_ideal_adiabatic_blow_down_closed_form():
    """Oracle: ideal gas isentrope T = T0 (p/p0)^((kappa-1)/kappa); 1e-6 relative."""
    (m, T), _ = _blow_down(False, 0.0, 10e6 + P_ATM)
    assert T == pytest.approx(T_A * ((10e6 + P_ATM) / (30e6 + P_ATM)) ** (0.4 / 1.4), rel=1e-6)


def test_isothermal_limit():
    """Oracle: a wall conductance far above the flow's cooling keeps T_t = T_a (0.05 K), and the
    mass left is then CoolProp's density at 10 MPa, T_a (0.1 %; measured 0.02 %)."""
    (m, T), _ = _blow_down(True, 1e7, 10e6 + P_ATM, q=0.01)
    assert T == pytest.approx(T_A, abs=0.05)
    assert m / 0.175 == pytest.approx(CP.PropsSI("D", "P", 10e6 + P_ATM, "T", T_A, "Air"), rel=1e-3)


def test_energy_derivatives_are_consistent():
    """Oracle: thermodynamic consistency of the compiled real-gas functions: (du/drho)_T from the
    pressure equals -(T dp/dT - p)/rho^2 by central differences, 1e-6 relative."""
    rho, T = 300.0, 260.0
    p, dudrho, cv = real_gas_state(rho, T, R, CV)
    h = 1e-4 * T
    dpdT = (real_gas_state(rho, T + h, R, CV)[0] - real_gas_state(rho, T - h, R, CV)[0]) / (2 * h)
    assert dudrho == pytest.approx(-(T * dpdT - p) / rho ** 2, rel=1e-6)
    assert cv > CV  # the real gas stores more energy per kelvin at high density


def _coolprop_exergy(mass, temperature, volume=0.175):
    """m [(u - u_a) + p_a (v - v_a) - T_a (s - s_a)] with CoolProp's air (the oracle)."""
    v = volume / mass
    u, s = (CP.PropsSI(k, "D", 1.0 / v, "T", temperature, "Air") for k in ("U", "S"))
    ua, sa, rhoa = (CP.PropsSI(k, "P", P_ATM, "T", T_A, "Air") for k in ("U", "S", "D"))
    return mass * ((u - ua) + P_ATM * (v - 1.0 / rhoa) - T_A * (s - sa))


def _states():
    return [(p, T) for p in (0.5e6, 2e6, 10e6, 20e6, 30e6, 35e6) for T in (220.0, 250.0, 293.15, 320.0)]


@pytest.mark.parametrize("pressure, temperature", _states())
def test_closed_tank_exergy_real_gas_within_0_1_percent_of_coolprop(pressure, temperature):
    """Oracle: CoolProp's u and s of air (closed-system exergy against 1 atm, 293.15 K) over
    0.5-35 MPa, 220-320 K; the real gas's departures bring it within 0.1 % (measured: 0.04 % at
    worst, from alpc's constant c_v0)."""
    from alpc.analysis.energy import tank_exergy

    mass = 0.175 * CP.PropsSI("D", "P", pressure, "T", temperature, "Air")
    real = tank_exergy(mass, temperature, 0.175, R, CV, P_ATM, T_A, True)
    assert real == pytest.approx(_coolprop_exergy(mass, temperature), rel=1e-3)


def test_closed_tank_exergy_change_real_gas_beats_the_ideal_gas():
    """Oracle: CoolProp. The summary reports the change of the tank's exergy over a drive, a
    difference of two large numbers: from 30 MPa, 293 K to 28 MPa, 280 K (a cooled tank after a
    cycle) the real gas gives it within 0.1 % (measured 0.006 %), the ideal-gas relations are 2.6 %
    off (why the real model is used for the real tank). At ambient the exergy is zero in both models."""
    from alpc.analysis.energy import tank_exergy

    m0 = 0.175 * CP.PropsSI("D", "P", 30e6, "T", 293.15, "Air")
    m1 = 0.175 * CP.PropsSI("D", "P", 28e6, "T", 280.0, "Air")
    reference = _coolprop_exergy(m0, 293.15) - _coolprop_exergy(m1, 280.0)

    def change(real):
        return (tank_exergy(m0, 293.15, 0.175, R, CV, P_ATM, T_A, real)
                - tank_exergy(m1, 280.0, 0.175, R, CV, P_ATM, T_A, real))

    assert change(True) == pytest.approx(reference, rel=1e-3)
    assert abs(change(False) / reference - 1) > 0.02
    ambient = 0.175 * density_from_pressure(P_ATM, T_A, R, True)
    assert abs(tank_exergy(ambient, T_A, 0.175, R, CV, P_ATM, T_A, True)) < 1e-6


def _throttle_cases():
    return [(p, T, p_out) for p in (1.2e6, 2e6, 5e6, 10e6, 20e6, 30e6) for T in (200.0, 225.0, 250.0, 275.0, 300.0)
            for p_out in (0.15e6, 0.6e6, 1.1e6)]


def test_regulator_outlet_temperature_against_coolprop():
    """Oracle: CoolProp's isenthalpic throttling, T(p_out, h = h(p_t, T_t)), for tanks at 1.2-30 MPa
    and 200-300 K throttled to 0.15-1.1 MPa (the regulator's outlet). Tolerance 1 K (measured: 0.20 K
    at worst, 0.04 K warmer on average; what remains is alpc's constant c_p0 for air's, which rises
    0.3 % over 200-320 K; docs/theory/vehicle.md#regulator-outlet-temperature)."""
    from alpc.physics.real_gas import throttle_temperature

    errors = []
    for p, T, p_out in _throttle_cases():
        rho = density_from_pressure(p, T, R, True)
        reference = CP.PropsSI("T", "P", p_out, "H", CP.PropsSI("H", "P", p, "T", T, "Air"), "Air")
        errors.append(throttle_temperature(rho, T, p_out, R, CV, 1.0) - reference)
    errors = np.array(errors)
    assert np.abs(errors).max() < 1.0, np.abs(errors).max()
    assert abs(errors.mean()) < 0.2
    # the cooling itself is large: 30 MPa at 293 K gives about 252 K at 1.1 MPa (CoolProp: 252.12 K)
    rho = density_from_pressure(30e6, 293.15, R, True)
    assert throttle_temperature(rho, 293.15, 1.1e6, R, CV, 1.0) == pytest.approx(252.12, abs=1.0)


def test_throttling_keeps_the_enthalpy_and_the_ideal_gas_keeps_its_temperature():
    """Oracle: the definition of the throttle: the real gas's h at the outlet state equals h at the
    tank state (1e-9 relative); an ideal gas's enthalpy depends on T only, so it leaves at the tank's
    temperature (exact)."""
    from alpc.physics.real_gas import gas_density, real_gas_properties, throttle_temperature

    rho = density_from_pressure(20e6, 240.0, R, True)
    T_out = throttle_temperature(rho, 240.0, 0.8e6, R, CV, 1.0)
    h_in = real_gas_properties(rho, 240.0, R, CV)[1]
    rho_out = gas_density(0.8e6, T_out, R, CV, 1.0, -1.0)
    assert real_gas_properties(rho_out, T_out, R, CV)[0] == pytest.approx(0.8e6, rel=1e-10)
    assert real_gas_properties(rho_out, T_out, R, CV)[1] == pytest.approx(h_in, rel=1e-9)
    assert throttle_temperature(rho, 240.0, 0.8e6, R, CV, 0.0) == 240.0


def test_real_gas_cp_and_expansion_against_coolprop():
    """Oracle: CoolProp's c_p and isobaric expansion coefficient of air at 1-30 MPa, 220-300 K
    (what the tank's free convection takes from the gas); tolerance 0.5 % (measured: c_p 0.19 %,
    from alpc's constant c_p0, and beta 0.03 % at worst)."""
    from alpc.physics.real_gas import real_gas_properties

    for p in (1e6, 5e6, 10e6, 20e6, 30e6):
        for T in (220.0, 260.0, 300.0):
            rho = density_from_pressure(p, T, R, True)
            _, _, cp, beta, _ = real_gas_properties(rho, T, R, CV)
            assert cp == pytest.approx(CP.PropsSI("CPMASS", "P", p, "T", T, "Air"), rel=5e-3), (p, T)
            assert beta == pytest.approx(CP.PropsSI("ISOBARIC_EXPANSION_COEFFICIENT", "P", p, "T", T, "Air"),
                                         rel=5e-3), (p, T)


def test_ideal_gas_switch_is_the_ideal_gas():
    """Oracle: the ideal gas p = rho R T with u = c_v0 T (exact): ``real`` = 0 keeps it unchanged."""
    from alpc.physics.real_gas import gas_density, gas_state

    for rho, T in ((1.2, 293.15), (300.0, 220.0)):
        assert gas_state(rho, T, R, CV, 0.0) == (rho * R * T, 0.0, CV)
        assert gas_density(rho * R * T, T, R, CV, 0.0, -1.0) == rho * R * T / (R * T)
    assert density_from_pressure(30e6, 293.15, R, False) == 30e6 / (R * 293.15)


def test_residual_helmholtz_is_the_published_sum():
    """Oracle: the residual part of Lemmon et al. (2000) written term by term from its table,
    alpha_r = sum N delta^d tau^t exp(-delta^l), with its derivatives by central differences;
    1e-12 relative for the sum (the compiled one builds its powers by multiplication), 1e-6 for
    the derivatives."""
    import math

    from alpc.physics.air_eos import D, L_EXP, N, T_EXP, residual_helmholtz

    def alpha_r(delta, tau):
        return sum(n * delta ** d * tau ** t * (math.exp(-delta ** l) if l else 1.0)
                   for n, d, t, l in zip(N, D, T_EXP, L_EXP))

    for delta in (0.01, 0.3, 1.0, 1.8):
        for tau in (0.4, 0.6, 0.9):
            a, ad, at, add, att, adt = residual_helmholtz(delta, tau)
            assert a == pytest.approx(alpha_r(delta, tau), rel=1e-12)
            h = 1e-5
            assert ad == pytest.approx(delta * (alpha_r(delta * (1 + h), tau) - alpha_r(delta * (1 - h), tau))
                                       / (2 * h * delta), rel=1e-6)
            assert at == pytest.approx(tau * (alpha_r(delta, tau * (1 + h)) - alpha_r(delta, tau * (1 - h)))
                                       / (2 * h * tau), rel=1e-6)
            assert att == pytest.approx((residual_helmholtz(delta, tau * (1 + h))[2]
                                         - residual_helmholtz(delta, tau * (1 - h))[2]) / (2 * h) - at, rel=1e-6)
            assert add == pytest.approx((residual_helmholtz(delta * (1 + h), tau)[1]
                                         - residual_helmholtz(delta * (1 - h), tau)[1]) / (2 * h) - ad, rel=1e-6)
            assert adt == pytest.approx((residual_helmholtz(delta * (1 + h), tau)[2]
                                         - residual_helmholtz(delta * (1 - h), tau)[2]) / (2 * h), rel=1e-6)


def test_peng_robinson_is_alpc_0_2_s_tank_air():
    """Oracle: CoolProp, at the tolerances alpc 0.2 held its shifted Peng-Robinson air to (kept as
    ``tank.gas_model = "peng-robinson"`` for the car of 0.2): density within 2 % over 0.1-35 MPa,
    220-320 K (measured 1.4 %), the regulator's outlet temperature within 2.5 K (measured 2.2 K) on
    the grid above; and its (du/drho)_T consistent with its pressure (central differences, 1e-6)."""
    from alpc.physics.real_gas import gas_state, throttle_temperature

    for T in (220.0, 320.0):
        for p in np.geomspace(0.1e6, 35e6, 9):
            rho = density_from_pressure(p, T, R, 2.0)
            assert rho == pytest.approx(CP.PropsSI("D", "P", p, "T", T, "Air"), rel=0.02), (p, T)
    worst = 0.0
    for p, T, p_out in _throttle_cases():
        rho = density_from_pressure(p, T, R, 2.0)
        reference = CP.PropsSI("T", "P", p_out, "H", CP.PropsSI("H", "P", p, "T", T, "Air"), "Air")
        worst = max(worst, abs(throttle_temperature(rho, T, p_out, R, CV, 2.0) - reference))
    assert 1.0 < worst < 2.5  # the reason the city car uses the reference equation
    rho, T, h = 300.0, 260.0, 1e-4 * 260.0
    p, dudrho, cv = gas_state(rho, T, R, CV, 2.0)
    dpdT = (gas_state(rho, T + h, R, CV, 2.0)[0] - gas_state(rho, T - h, R, CV, 2.0)[0]) / (2 * h)
    assert dudrho == pytest.approx(-(T * dpdT - p) / rho ** 2, rel=1e-6)
