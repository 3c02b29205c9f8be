"""The tank's wall as one lumped heat capacity between the gas and the ambient air
(docs/theory/vehicle.md#tank-wall), with free convection on both sides, and the dew line of air.

    m_w c_w dT_w/dt = Q_i' + Q_o,   Q_i' = h_i A_i (T_g - T_w) (from the gas),
                                    Q_o  = h_o A_o (T_a - T_w) (from the ambient air);

the gas receives Q_w = -Q_i' = h_i A_i (T_w - T_g). Both coefficients come from the free-convection
correlation of Churchill and Chu (1975) for a horizontal cylinder of diameter D [L]

    Nu_D = {0.60 + 0.387 Ra_D^(1/6) / [1 + (0.559/Pr)^(9/16)]^(8/27)}^2,
    Ra_D = g beta |dT| D^3 rho^2 c_p / (mu k),   Pr = mu c_p / k,   h = Nu_D k / D,

inside with the tank gas's properties (c_p and beta of alpc.physics.real_gas; viscosity and
conductivity of :func:`air_transport`), outside with ambient air at 1 atm. ``|dT|`` is smoothed as
sqrt(dT^2 + (0.5 K)^2) so that h stays smooth through dT = 0 (Ra^(1/6) has no slope there).
"""
import math

import numpy as np
from numba import njit

from alpc.physics.real_gas import CRITICAL_PRESSURE, CRITICAL_TEMPERATURE, real_gas_properties

GRAVITY = 9.80665
DT_SMOOTH = 0.5  # [K] the temperature difference below which |dT| is rounded off [A]

# dilute-gas viscosity and conductivity of air: Sutherland's law (White, Viscous Fluid Flow) [L]
MU_REF, MU_S = 1.716e-5, 110.4      # [Pa s], [K] at 273.15 K
K_REF, K_S = 0.02414, 194.4         # [W/(m K)], [K] at 273.15 K
# dense-gas (residual) parts, polynomials in density [kg/m^3] fitted here to CoolProp's air over
# 0.1-35 MPa and 160-320 K, gas phase [C]: viscosity within 3 %, conductivity within 9 % (4 % above 200 K)
MU_RESIDUAL = (1.92718427e-08, -1.91797163e-11, 1.43757854e-13)
K_RESIDUAL = (4.50610175e-05, 9.03259989e-09, 1.18002244e-10)
# air's dew line, 1/T = c0 ln(p)^2 + c1 ln(p) + c2 (p in Pa), fitted to CoolProp over
# 0.1-3.7 MPa [C] (within 0.4 K); above the critical pressure the critical temperature
DEW_LINE = (-1.70946790e-06, -1.26368738e-03, 2.70398360e-02)


@njit(cache=True)
def air_transport(density, temperature):
    """(viscosity [Pa s], thermal conductivity [W/(m K)]) of air at ``density`` [kg/m^3] and
    ``temperature`` [K]: Sutherland's dilute-gas laws plus the fitted residual parts.

    >>> mu, k = air_transport(1.2, 293.15)
    >>> round(mu * 1e5, 3), round(k, 4)
    (1.816, 0.0258)
    """
    T = temperature
    mu = MU_REF * (T / 273.15) ** 1.5 * (273.15 + MU_S) / (T + MU_S)
    k = K_REF * (T / 273.15) ** 1.5 * (273.15 + K_S) / (T + K_S)
    r = density
    mu += r * (MU_RESIDUAL[0] + r * (MU_RESIDUAL[1] + r * MU_RESIDUAL[2]))
    k += r * (K_RESIDUAL[0] + r * (K_RESIDUAL[1] + r * K_RESIDUAL[2]))
    return mu, k


@njit(cache=True)
def churchill_chu_cylinder(rayleigh, prandtl):
    """Nu_D of free convection around a horizontal cylinder (Churchill and Chu 1975) [L].

    >>> round(churchill_chu_cylinder(0.0, 0.71), 2)   # conduction limit
    0.36
    >>> round(churchill_chu_cylinder(1e9, 0.71), 1)   # turbulent: about 0.1 Ra^(1/3)
    115.8
    """
    f = (1.0 + (0.559 / prandtl) ** (9.0 / 16.0)) ** (8.0 / 27.0)
    root = 0.60 + 0.387 * max(rayleigh, 0.0) ** (1.0 / 6.0) / f
    return root * root


@njit(cache=True)
def free_convection_coefficient(density, temperature, cp, beta, delta_t, diameter):
    """h [W/(m^2 K)] of a fluid at ``density`` and ``temperature`` with heat capacity ``cp`` and
    expansion coefficient ``beta`` along a cylinder of ``diameter`` [m], ``delta_t`` [K] between
    wall and fluid."""
    mu, k = air_transport(density, temperature)
    dT = math.sqrt(delta_t * delta_t + DT_SMOOTH * DT_SMOOTH)
    rayleigh = GRAVITY * abs(beta) * dT * diameter ** 3 * density * density * cp / (mu * k)
    return churchill_chu_cylinder(rayleigh, mu * cp / k) * k / diameter


@njit(cache=True)
def inner_coefficient(density, gas_temperature, wall_temperature, diameter, gas_constant, cv_ideal, real):
    """h_i [W/(m^2 K)] between the tank gas and its wall; the gas's c_p and beta from the real gas
    (``real`` a code of alpc.physics.real_gas.GAS_MODELS) or the ideal gas (0)."""
    if real > 0.5:
        p, h, cp, beta, dpdrho = real_gas_properties(density, gas_temperature, gas_constant, cv_ideal, real)
    else:
        cp, beta = cv_ideal + gas_constant, 1.0 / gas_temperature
    return free_convection_coefficient(density, gas_temperature, cp, beta, wall_temperature - gas_temperature,
                                       diameter)


@njit(cache=True)
def outer_coefficient(wall_temperature, ambient_temperature, ambient_pressure, diameter, gas_constant, cv_ideal):
    """h_o [W/(m^2 K)] between the tank's outer wall and still ambient air (ideal gas at the film
    temperature)."""
    T_film = 0.5 * (wall_temperature + ambient_temperature)
    density = ambient_pressure / (gas_constant * T_film)
    return free_convection_coefficient(density, T_film, cv_ideal + gas_constant, 1.0 / T_film,
                                       ambient_temperature - wall_temperature, diameter)


@njit(cache=True)
def dew_temperature(pressure):
    """[K] air's dew-point temperature at ``pressure`` [Pa abs] (fitted, DEW_LINE), the critical
    temperature above the critical pressure.

    >>> round(dew_temperature(101325.0), 1), round(dew_temperature(1.1e6), 1)
    (81.7, 109.5)
    """
    if pressure >= CRITICAL_PRESSURE:
        return CRITICAL_TEMPERATURE
    x = math.log(max(pressure, 1e3))
    return 1.0 / (DEW_LINE[2] + x * (DEW_LINE[1] + x * DEW_LINE[0]))


@njit(cache=True)
def dew_temperatures(pressures):
    """[K] :func:`dew_temperature` of each of ``pressures`` [Pa abs] (an array, compiled: a drive's
    end is checked on every sample)."""
    out = np.empty(len(pressures))
    for i in range(len(pressures)):
        out[i] = dew_temperature(pressures[i])
    return out


@njit(cache=True)
def wall_heat_flows(density, gas_temperature, wall_temperature, ambient_temperature, ambient_pressure, diameter,
                    inner_area, outer_area, inner_factor, outer_factor, gas_constant, cv_ideal, real):
    """(Q_w [W] into the gas from the wall, Q_o [W] into the wall from the ambient air)."""
    h_i = inner_factor * inner_coefficient(density, gas_temperature, wall_temperature, diameter, gas_constant,
                                           cv_ideal, real) if inner_factor > 0.0 else 0.0
    h_o = outer_factor * outer_coefficient(wall_temperature, ambient_temperature, ambient_pressure, diameter,
                                           gas_constant, cv_ideal) if outer_factor > 0.0 else 0.0
    return h_i * inner_area * (wall_temperature - gas_temperature), h_o * outer_area * (ambient_temperature
                                                                                        - wall_temperature)


@njit(cache=True)
def massless_wall_temperature(density, gas_temperature, ambient_temperature, ambient_pressure, diameter, inner_area,
                              outer_area, inner_factor, outer_factor, gas_constant, cv_ideal, real):
    """[K] the temperature of a wall without heat capacity, where the heat from the ambient air
    equals the heat into the gas (bisection between the two temperatures; the gas's if the
    inside exchanges no heat, the ambient's if the outside exchanges none)."""
    if inner_factor <= 0.0 and outer_factor <= 0.0:
        return gas_temperature
    if inner_factor <= 0.0:
        return ambient_temperature
    if outer_factor <= 0.0:
        return gas_temperature
    lo, hi = min(gas_temperature, ambient_temperature), max(gas_temperature, ambient_temperature)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        q_w, q_o = wall_heat_flows(density, gas_temperature, mid, ambient_temperature, ambient_pressure, diameter,
                                   inner_area, outer_area, inner_factor, outer_factor, gas_constant, cv_ideal, real)
        if q_o - q_w > 0.0:  # the wall would warm: its balance temperature is higher
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-9:
            break
    return 0.5 * (lo + hi)
