"""Real-gas air for the tank and the regulator: the residual part of the reference equation of state
of Lemmon et al. (2000) on alpc's own ideal gas
(docs/theory/vehicle.md#real-gas-the-reference-equation-of-state-of-air).

Why this equation: the regulator cools the air by isenthalpic throttling, and its outlet temperature
is set by the tank air's residual enthalpy; a cubic equation (Peng-Robinson, shifted or not) misses it
by up to 2 K at 5-20 MPa, the reference equation of air meets CoolProp within 0.2 K.

The specific Helmholtz energy is a = a_ig(T, rho) + R T alpha_r(delta, tau) with
delta = rho/rho_r, tau = T_r/T and alpha_r from :mod:`alpc.physics.air_eos`. The ideal-gas part a_ig is
alpc's own: constant ``cv_ideal`` = c_v0 and ``gas_constant`` = R (the ``gas.*`` parameters), and
R also scales the residual part, so that ``real`` = 0 (the ideal gas) and ``real`` = 1 differ by
the residual part alone and every enthalpy alpc takes has the same reference (h = c_p0 T of the
ideal gas at T = 0). Lemmon's own ideal part (a c_p0(T) of air rising 0.3 % from 200 to 320 K) is not
used: with alpc's c_p0 = 1004.5 J/(kg K) the throttled temperature moves by at most 0.2 K, and
the convertor downstream, an ideal gas of the same c_v0, stays consistent with the tank. In the
scaled derivatives A = alpha_r, A_d = delta dA/d delta, A_t = tau dA/d tau, A_dd, A_tt, A_dt
(alpc.physics.air_eos.residual_helmholtz):

    p = rho R T (1 + A_d),                       (dp/drho)_T = R T (1 + 2 A_d + A_dd),
    (dp/dT)_rho = rho R (1 + A_d - A_dt),        u - u_ig = R T A_t,   (du/drho)_T = R T A_dt/rho,
    c_v = c_v0 - R A_tt,                         h = c_v0 T + R T (1 + A_t + A_d),
    s - s_ig = R (A_t - A)   (against the ideal gas at the same T and rho).

Valid for the gas and the supercritical fluid; the model's states (above the dew line, below 35 MPa)
lie well inside the equation's range (59.75-2000 K, up to 2000 MPa).

The gas model's code ``real`` (``model``), from ``tank.gas_model`` (GAS_MODELS): 0 the ideal gas, 1
this equation, 2 alpc 0.2's shifted Peng-Robinson air (alpc.physics.peng_robinson), kept for the
car of 0.2.
"""
from numba import njit

from alpc.physics.air_eos import (CRITICAL_PRESSURE, CRITICAL_TEMPERATURE, REDUCING_DENSITY,  # noqa: F401
                                  REDUCING_TEMPERATURE, residual_helmholtz)
from alpc.physics.peng_robinson import PC, TC, VOLUME_SHIFT, peng_robinson_point

GAS_MODELS = {"ideal": 0.0, "real": 1.0, "peng-robinson": 2.0}


@njit(cache=True)
def _point(density, temperature, gas_constant, cv_ideal, model):
    """(p, h, c_v, (dp/drho)_T, (dp/dT)_rho, (du/drho)_T, u - u_ig, s - s_ig) of the real gas
    ``model`` (1 or 2) at ``density`` and ``temperature``: what every function below takes."""
    R, T, rho = gas_constant, temperature, density
    if model > 1.5:
        p, du, ds, cv, dpdrho, dpdT = peng_robinson_point(rho, T, R, cv_ideal)
        return (p, cv_ideal * T + du + p / rho, cv, dpdrho, dpdT, -(T * dpdT - p) / (rho * rho), du, ds)
    a, ad, at, add, att, adt = residual_helmholtz(rho / REDUCING_DENSITY, REDUCING_TEMPERATURE / T)
    RT = R * T
    return (rho * RT * (1.0 + ad), cv_ideal * T + RT * (1.0 + at + ad), cv_ideal - R * att,
            RT * (1.0 + 2.0 * ad + add), rho * R * (1.0 + ad - adt), RT * adt / rho, RT * at, R * (at - a))


@njit(cache=True)
def real_gas_state(density, temperature, gas_constant, cv_ideal, model=1.0):
    """Pressure [Pa abs], (du/drho)_T [J m^3/kg^2] and c_v [J/(kg K)] of air at ``density``
    [kg/m^3] and ``temperature`` [K]; ``cv_ideal`` [J/(kg K)] is the ideal-gas part.

    >>> p, dudrho, cv = real_gas_state(1.2, 293.15, 287.0, 717.5)
    >>> round(p / (1.2 * 287.0 * 293.15), 3)   # nearly ideal at 1 bar
    1.0
    """
    p, h, cv, dpdrho, dpdT, dudrho, du, ds = _point(density, temperature, gas_constant, cv_ideal, model)
    return p, dudrho, cv


@njit(cache=True)
def gas_state(density, temperature, gas_constant, cv_ideal, real):
    """(p [Pa abs], (du/drho)_T, c_v) for the ideal gas (``real`` = 0), the reference equation (1)
    or alpc 0.2's Peng-Robinson air (2)."""
    if real > 0.5:
        return real_gas_state(density, temperature, gas_constant, cv_ideal, real)
    return density * gas_constant * temperature, 0.0, cv_ideal


@njit(cache=True)
def real_gas_departures(density, temperature, gas_constant, model=1.0):
    """(u - u_ig [J/kg], s - s_ig [J/(kg K)]) of air at ``density`` [kg/m^3] and ``temperature``
    [K], against the ideal gas at the same temperature and specific volume.

    >>> du, ds = real_gas_departures(1.2, 293.15, 287.0)   # 1 bar: about 0.1 % of c_v T
    >>> round(du / (717.5 * 293.15), 4), round(ds / 287.0, 4)
    (-0.001, -0.0021)
    >>> du, ds = real_gas_departures(300.0, 293.15, 287.0)  # 30 MPa: attraction lowers u by a quarter
    >>> round(du / (717.5 * 293.15), 2)
    -0.24
    """
    point = _point(density, temperature, gas_constant, 0.0, model)
    return point[6], point[7]


@njit(cache=True)
def real_gas_properties(density, temperature, gas_constant, cv_ideal, model=1.0):
    """(p [Pa abs], h [J/kg], c_p [J/(kg K)], beta [1/K], (dp/drho)_T [Pa m^3/kg]) of air at
    ``density`` [kg/m^3] and ``temperature`` [K]: the enthalpy h = c_v0 T + (u - u_ig) + p/rho
    (zero at T = 0 of the ideal gas, the reference of every enthalpy difference alpc takes), the
    isobaric heat capacity c_p = c_v + T (dp/dT)_rho^2 / (rho^2 (dp/drho)_T) and the expansion
    coefficient beta = (dp/dT)_rho / (rho (dp/drho)_T).

    >>> p, h, cp, beta, dpdrho = real_gas_properties(1.2, 293.15, 287.0, 717.5)
    >>> round(h / (1004.5 * 293.15), 3), round(cp / 1004.5, 3), round(beta * 293.15, 3)  # nearly ideal at 1 bar
    (0.999, 1.002, 1.003)
    """
    T, rho = temperature, density
    p, h, cv, dpdrho, dpdT, dudrho, du, ds = _point(rho, T, gas_constant, cv_ideal, model)
    cp = cv + T * dpdT * dpdT / (rho * rho * dpdrho)
    beta = dpdT / (rho * dpdrho)
    return p, h, cp, beta, dpdrho


def density_from_pressure(pressure, temperature, gas_constant, real) -> float:
    """Density [kg/m^3] at ``pressure`` [Pa abs] and ``temperature`` [K] of the gas model ``real``
    (a code of GAS_MODELS; True is 1): a bracketed root, above the critical temperature, where the
    isotherm rises monotonically, the only one."""
    from scipy.optimize import brentq

    ideal = pressure / (gas_constant * temperature)
    if not real:
        return ideal
    model = float(real)
    # about 1000 kg/m^3, denser than liquid air at its triple point; Peng-Robinson's own co-volume limit
    upper = 3.3 * REDUCING_DENSITY if model < 1.5 else 0.999 / (0.07780 * gas_constant * TC / PC + VOLUME_SHIFT)
    return brentq(lambda rho: real_gas_state(rho, temperature, gas_constant, 0.0, model)[0] - pressure,
                  1e-3 * ideal, upper, xtol=1e-12, rtol=1e-13)


@njit(cache=True)
def gas_density(pressure, temperature, gas_constant, cv_ideal, real, guess):
    """Density [kg/m^3] of the gas phase at ``pressure`` [Pa abs] and ``temperature`` [K]: the ideal
    gas, or Newton's method on the real-gas pressure from ``guess`` (or the ideal-gas density if
    ``guess`` <= 0), which finds the gas root wherever the gas phase exists (the regulator outlet:
    at most a few MPa, above the dew line)."""
    ideal = pressure / (gas_constant * temperature)
    if real < 0.5:
        return ideal
    rho = guess if guess > 0.0 else ideal
    for _ in range(50):
        p, h, cv, dpdrho, dpdT, dudrho, du, ds = _point(rho, temperature, gas_constant, cv_ideal, real)
        if dpdrho <= 0.0:  # inside the spinodal: back towards the ideal gas
            rho = 0.5 * (rho + ideal)
            continue
        rho_new = rho - (p - pressure) / dpdrho
        if rho_new <= 0.0:
            rho_new = 0.5 * rho
        if abs(rho_new - rho) <= 1e-14 * rho:
            return rho_new
        rho = rho_new
    return rho


#: the throttle's Newton iteration ends after a step below this share of T and rho
THROTTLE_STEP_TOLERANCE = 1e-7


@njit(cache=True)
def throttle_temperature(density, temperature, pressure_out, gas_constant, cv_ideal, real):
    """[K] the temperature after an adiabatic throttle (h_out = h_in, docs/theory/vehicle.md#regulator)
    from the gas at ``density`` [kg/m^3] and ``temperature`` [K] to ``pressure_out`` [Pa abs]; the
    ideal gas (``real`` = 0) keeps its temperature. Newton's method on both outlet equations at once,
    p(rho, T) = p_out and h(rho, T) = h_in, in the unknowns (rho, T): one evaluation of the equation
    of state per step, from the ideal gas of the same enthalpy (T = h_in / (c_v0 + R), a few kelvin
    from the answer at a regulator's outlet pressure) and its density, until a step is below
    :data:`THROTTLE_STEP_TOLERANCE` of T and rho (then, converging quadratically, the answer is good
    to about its square: within 3e-16 of the iteration carried to 1e-13 over 1-35 MPa, 200-320 K and
    outlets of 0.3-1.1 MPa; four or five evaluations with the inlet's). Always from there, so the
    answer is a function of the arguments alone, to the last bit: the solver's difference quotients
    compare right-hand sides at states a hair apart, and a start from the previous call's answer
    made a change in the last bits where no state had changed, which hid the Jacobian's sparsity.
    Its Jacobian:
    (dh/dT)_rho = c_v + (dp/dT)_rho/rho, (dh/drho)_T = (du/drho)_T + (dp/drho)_T/rho - p/rho^2
    (for the reference equation c_v0 + R (1 + A_d - A_tt - A_dt) and R T (A_d + A_dd + A_dt)/rho)."""
    if real < 0.5:
        return temperature
    R, p_out = gas_constant, pressure_out
    h_in = _point(density, temperature, R, cv_ideal, real)[1]
    T = h_in / (cv_ideal + R)
    if not T > 0.3 * temperature:
        T = temperature
    rho = p_out / (R * T)
    for _ in range(60):
        p, h, cv, p_rho, p_T, dudrho, du, ds = _point(rho, T, R, cv_ideal, real)
        if p_rho <= 0.0:  # inside the spinodal: back towards the ideal gas
            rho = 0.5 * (rho + p_out / (R * T))
            continue
        h_rho = dudrho + p_rho / rho - p / (rho * rho)
        h_T = cv + p_T / rho
        f_p = p - p_out
        f_h = h - h_in
        det = p_rho * h_T - p_T * h_rho
        d_rho = (f_p * h_T - f_h * p_T) / det
        d_T = (p_rho * f_h - h_rho * f_p) / det
        rho_new, T_new = rho - d_rho, T - d_T
        if rho_new <= 0.0:
            rho_new = 0.5 * rho
        if T_new < 0.3 * T:
            T_new = 0.3 * T
        if abs(T_new - T) <= THROTTLE_STEP_TOLERANCE * T and abs(rho_new - rho) <= THROTTLE_STEP_TOLERANCE * rho:
            return T_new
        rho, T = rho_new, T_new
    return T
