"""Peng-Robinson equation of state for air with a constant volume translation (docs/theory/vehicle.md#tank).

Per unit mass, with the specific volume v = 1/rho [m^3/kg] shifted by ``VOLUME_SHIFT`` s
(v_PR = v - s, Peneloux's idea with a constant chosen for air):

    p = R T/(v_PR - b) - a alpha(T)/(v_PR^2 + 2 b v_PR - b^2),
    a = 0.45724 R^2 T_c^2/p_c,  b = 0.07780 R T_c/p_c,
    alpha = (1 + k (1 - sqrt(T/T_c)))^2,  k = 0.37464 + 1.54226 omega - 0.26992 omega^2.

The internal energy follows from (du/dv)_T = T (dp/dT)_v - p and the heat capacity from
c_v = c_v0 + T a alpha''(T)/(2 sqrt(2) b) ln((v_PR + (1 + sqrt 2) b)/(v_PR + (1 - sqrt 2) b)).
The departures from the ideal gas at the same T and v, for the closed tank's exergy, follow by
integrating from v = infinity: with L = ln((v_PR + (1 + sqrt 2) b)/(v_PR + (1 - sqrt 2) b)),
u - u_ig = a (T alpha' - alpha) L/(2 sqrt 2 b) and s - s_ig = R ln((v_PR - b)/v) + a alpha' L/(2 sqrt 2 b).
Air as a pseudo-pure fluid: T_c = 132.5 K, p_c = 3.786 MPa, omega = 0.035 [L]. Untranslated PR is
up to 8 % dense at 35 MPa, 220 K against CoolProp; the shift s = 1.2e-4 m^3/kg [C, fitted to
CoolProp over 0.1-35 MPa, 220-320 K] brings it within 1.4 %. Valid for the gas phase above
about 150 K.
"""
import math

from numba import njit

CRITICAL_TEMPERATURE = 132.5     # [K]  air, pseudo-pure [L]
CRITICAL_PRESSURE = 3.786e6      # [Pa] [L]
ACENTRIC_FACTOR = 0.035          # [-]  [L]
VOLUME_SHIFT = 1.2e-4            # [m^3/kg] [C]
_SQRT2 = math.sqrt(2.0)


@njit(cache=True)
def peng_robinson_state(density, temperature, gas_constant, cv_ideal):
    """Pressure [Pa abs], (du/drho)_T [J m^3/kg^2] and c_v [J/(kg K)] of air at ``density``
    [kg/m^3] and ``temperature`` [K]; ``cv_ideal`` [J/(kg K)] is the ideal-gas part.

    >>> p, dudrho, cv = peng_robinson_state(1.2, 293.15, 287.0, 717.5)
    >>> round(p / (1.2 * 287.0 * 293.15), 3)   # nearly ideal at 1 bar
    1.0
    """
    R, Tc, pc = gas_constant, CRITICAL_TEMPERATURE, CRITICAL_PRESSURE
    a = 0.45724 * R * R * Tc * Tc / pc
    b = 0.07780 * R * Tc / pc
    k = 0.37464 + 1.54226 * ACENTRIC_FACTOR - 0.26992 * ACENTRIC_FACTOR ** 2
    v = 1.0 / density - VOLUME_SHIFT
    sq = math.sqrt(temperature / Tc)
    alpha = (1.0 + k * (1.0 - sq)) ** 2
    dalpha = -k * (1.0 + k * (1.0 - sq)) / math.sqrt(temperature * Tc)       # d alpha / dT
    d2alpha = 0.5 * k * (1.0 + k) / (math.sqrt(Tc) * temperature ** 1.5)    # d2 alpha / dT2
    denominator = v * v + 2.0 * b * v - b * b
    p = R * temperature / (v - b) - a * alpha / denominator
    dpdT = R / (v - b) - a * dalpha / denominator
    dudv = temperature * dpdT - p                       # (du/dv)_T
    dudrho = -dudv / (density * density)                # dv = -drho/rho^2
    cv = cv_ideal + temperature * a * d2alpha / (2.0 * _SQRT2 * b) * math.log(
        (v + (1.0 + _SQRT2) * b) / (v + (1.0 - _SQRT2) * b))
    return p, dudrho, cv


@njit(cache=True)
def gas_state(density, temperature, gas_constant, cv_ideal, real):
    """(p [Pa abs], (du/drho)_T, c_v) for the ideal gas (``real`` = 0) or Peng-Robinson (1)."""
    if real > 0.5:
        return peng_robinson_state(density, temperature, gas_constant, cv_ideal)
    return density * gas_constant * temperature, 0.0, cv_ideal


def peng_robinson_departures(density, temperature, gas_constant):
    """(u - u_ig [J/kg], s - s_ig [J/(kg K)]) of air at ``density`` [kg/m^3] and ``temperature``
    [K], against the ideal gas at the same temperature and specific volume.

    >>> du, ds = peng_robinson_departures(1.2, 293.15, 287.0)   # 1 bar: about 0.1 % of c_v T
    >>> round(du / (717.5 * 293.15), 4), round(ds / 287.0, 4)
    (-0.0011, -0.0023)
    >>> du, ds = peng_robinson_departures(300.0, 293.15, 287.0)  # 30 MPa: attraction lowers u by a quarter
    >>> round(du / (717.5 * 293.15), 2)
    -0.24
    """
    R, Tc, pc = gas_constant, CRITICAL_TEMPERATURE, CRITICAL_PRESSURE
    a = 0.45724 * R * R * Tc * Tc / pc
    b = 0.07780 * R * Tc / pc
    k = 0.37464 + 1.54226 * ACENTRIC_FACTOR - 0.26992 * ACENTRIC_FACTOR ** 2
    v = 1.0 / density
    v_pr = v - VOLUME_SHIFT
    sq = math.sqrt(temperature / Tc)
    alpha = (1.0 + k * (1.0 - sq)) ** 2
    dalpha = -k * (1.0 + k * (1.0 - sq)) / math.sqrt(temperature * Tc)
    log_term = math.log((v_pr + (1.0 + _SQRT2) * b) / (v_pr + (1.0 - _SQRT2) * b)) / (2.0 * _SQRT2 * b)
    du = a * (temperature * dalpha - alpha) * log_term
    ds = R * math.log((v_pr - b) / v) + a * dalpha * log_term
    return du, ds


def density_from_pressure(pressure, temperature, gas_constant, real) -> float:
    """Density [kg/m^3] at ``pressure`` [Pa abs] and ``temperature`` [K] (bracketed root)."""
    from scipy.optimize import brentq

    if not real:
        return pressure / (gas_constant * temperature)
    ideal = pressure / (gas_constant * temperature)
    upper = 0.999 / (0.07780 * gas_constant * CRITICAL_TEMPERATURE / CRITICAL_PRESSURE + VOLUME_SHIFT)
    return brentq(lambda rho: peng_robinson_state(rho, temperature, gas_constant, 0.0)[0] - pressure,
                  1e-3 * ideal, upper, xtol=1e-12, rtol=1e-13)


@njit(cache=True)
def peng_robinson_properties(density, temperature, gas_constant, cv_ideal):
    """(p [Pa abs], h [J/kg], c_p [J/(kg K)], beta [1/K], (dp/drho)_T [Pa m^3/kg]) of the shifted
    Peng-Robinson air at ``density`` [kg/m^3] and ``temperature`` [K]: the enthalpy
    h = c_v0 T + (u - u_ig) + p/rho (zero at T = 0 of the ideal gas, the reference of every
    enthalpy difference alpc takes), the isobaric heat capacity
    c_p = c_v + T (dp/dT)_rho^2 / (rho^2 (dp/drho)_T) and the expansion coefficient
    beta = (dp/dT)_rho / (rho (dp/drho)_T).

    >>> p, h, cp, beta, dpdrho = peng_robinson_properties(1.2, 293.15, 287.0, 717.5)
    >>> round(h / (1004.5 * 293.15), 3), round(cp / 1004.5, 3), round(beta * 293.15, 3)  # nearly ideal at 1 bar
    (0.999, 1.002, 1.003)
    """
    R, Tc, pc = gas_constant, CRITICAL_TEMPERATURE, CRITICAL_PRESSURE
    a = 0.45724 * R * R * Tc * Tc / pc
    b = 0.07780 * R * Tc / pc
    k = 0.37464 + 1.54226 * ACENTRIC_FACTOR - 0.26992 * ACENTRIC_FACTOR ** 2
    v = 1.0 / density - VOLUME_SHIFT
    sq = math.sqrt(temperature / Tc)
    alpha = (1.0 + k * (1.0 - sq)) ** 2
    dalpha = -k * (1.0 + k * (1.0 - sq)) / math.sqrt(temperature * Tc)
    d2alpha = 0.5 * k * (1.0 + k) / (math.sqrt(Tc) * temperature ** 1.5)
    denominator = v * v + 2.0 * b * v - b * b
    p = R * temperature / (v - b) - a * alpha / denominator
    dpdT = R / (v - b) - a * dalpha / denominator
    dpdv = -R * temperature / (v - b) ** 2 + a * alpha * (2.0 * v + 2.0 * b) / denominator ** 2
    dpdrho = -dpdv / (density * density)
    log_term = math.log((v + (1.0 + _SQRT2) * b) / (v + (1.0 - _SQRT2) * b)) / (2.0 * _SQRT2 * b)
    u_departure = a * (temperature * dalpha - alpha) * log_term
    cv = cv_ideal + temperature * a * d2alpha * log_term
    h = cv_ideal * temperature + u_departure + p / density
    cp = cv + temperature * dpdT * dpdT / (density * density * dpdrho)
    beta = dpdT / (density * dpdrho)
    return p, h, cp, beta, dpdrho


@njit(cache=True)
def gas_density(pressure, temperature, gas_constant, cv_ideal, real, guess):
    """Density [kg/m^3] of the gas phase at ``pressure`` [Pa abs] and ``temperature`` [K]: the ideal
    gas, or Newton's method on the shifted Peng-Robinson pressure from ``guess`` (or the ideal-gas
    density if ``guess`` <= 0), which finds the gas root wherever the gas phase exists (the
    regulator outlet: at most a few MPa, above the dew line)."""
    ideal = pressure / (gas_constant * temperature)
    if real < 0.5:
        return ideal
    rho = guess if guess > 0.0 else ideal
    for _ in range(50):
        p, h, cp, beta, dpdrho = peng_robinson_properties(rho, temperature, gas_constant, cv_ideal)
        if dpdrho <= 0.0:  # inside the spinodal: back towards the ideal gas
            rho = 0.5 * (rho + ideal)
            continue
        step = (p - pressure) / dpdrho
        rho_new = rho - step
        if rho_new <= 0.0:
            rho_new = 0.5 * rho
        if abs(rho_new - rho) <= 1e-14 * rho:
            return rho_new
        rho = rho_new
    return rho


@njit(cache=True)
def throttle_temperature(density, temperature, pressure_out, gas_constant, cv_ideal, real, guess=-1.0):
    """[K] the temperature after an adiabatic throttle (h_out = h_in, docs/theory/vehicle.md#regulator)
    from the gas at ``density`` [kg/m^3] and ``temperature`` [K] to ``pressure_out`` [Pa abs], by
    Newton's method on h(p_out, T) with the real c_p, from ``guess`` [K] (the last answer, when the
    caller keeps it; the inlet temperature if ``guess`` <= 0) to 1e-13 of T; the ideal gas
    (``real`` = 0) keeps its temperature."""
    if real < 0.5:
        return temperature
    h_in = peng_robinson_properties(density, temperature, gas_constant, cv_ideal)[1]
    T = guess if guess > 0.3 * temperature else temperature
    rho = -1.0
    for _ in range(60):
        rho = gas_density(pressure_out, T, gas_constant, cv_ideal, real, rho)
        p, h, cp, beta, dpdrho = peng_robinson_properties(rho, T, gas_constant, cv_ideal)
        step = (h - h_in) / cp
        T_new = T - step
        if T_new < 0.3 * T:
            T_new = 0.3 * T
        if abs(T_new - T) <= 1e-13 * T:
            return T_new
        T = T_new
    return T
