"""Incompressible orifice and check-valve flow (docs/theory/check_valve.md#equations-si-pressures-gauge), oil bulk
modulus: the entrained-air mixture law and the older cavitation guard
(docs/theory/hydraulic_chamber.md#entrained-air-cavitation-model).

At atmospheric pressure 0.5 % of entrained air softens a 700 MPa oil to about 20 MPa:

>>> round(entrained_air_bulk_modulus.py_func(0.0, 7e8, 0.005, 1.0, 101325.0, 0.0) / 1e6, 2)
19.79
"""
import math

import numpy as np
from numba import njit

from alpc.physics.smooth import smoothstep, smoothstep_slope


@njit(cache=True)
def check_valve_flow(pressure_drop, max_area, cracking_pressure, discharge_coefficient, density,
                     opening_band, laminar_pressure, leakage_fraction):
    """Volume flow [m^3/s] through a smooth check valve in series with an orifice.

    Q = C_d A(dp) sqrt(2/rho) dp / (dp^2 + dp_lam^2)^(1/4),
    A(dp) = A_leak + (A_max - A_leak) smoothstep((dp - p_cr)/dp_open)   (Simscape Check Valve (IL)).
    Far above cracking and dp >> dp_lam this is the orifice law Q = C_d A sqrt(2 dp/rho).
    """
    leak = leakage_fraction * max_area
    area = leak + (max_area - leak) * smoothstep((pressure_drop - cracking_pressure) / opening_band)
    # x^(1/4) as two square roots: within an ulp of pow and several times cheaper (the model's hot spot)
    return discharge_coefficient * area * math.sqrt(2.0 / density) * pressure_drop / \
        math.sqrt(math.sqrt(pressure_drop * pressure_drop + laminar_pressure * laminar_pressure))


@njit(cache=True)
def check_valve_flow_slope(pressure_drop, max_area, cracking_pressure, discharge_coefficient, density,
                           opening_band, laminar_pressure, leakage_fraction):
    """dQ/d(dp) [m^3/(s Pa)] of :func:`check_valve_flow`: C_d sqrt(2/rho) (A'(dp) g + A(dp) g'),
    g = dp / (dp^2 + dp_lam^2)^(1/4), g' = (dp^2/2 + dp_lam^2) / (dp^2 + dp_lam^2)^(5/4)."""
    leak = leakage_fraction * max_area
    z = (pressure_drop - cracking_pressure) / opening_band
    area = leak + (max_area - leak) * smoothstep(z)
    area_slope = (max_area - leak) * smoothstep_slope(z) / opening_band
    sq = pressure_drop * pressure_drop + laminar_pressure * laminar_pressure
    root4 = math.sqrt(math.sqrt(sq))
    g = pressure_drop / root4
    g_slope = (0.5 * pressure_drop * pressure_drop + laminar_pressure * laminar_pressure) / (sq * root4)
    return discharge_coefficient * math.sqrt(2.0 / density) * (area_slope * g + area * g_slope)


@njit(cache=True)
def guarded_bulk_modulus(gauge_pressure, bulk_modulus, guard_pressure, atmospheric_pressure, floor):
    """Effective bulk modulus [Pa] with a cavitation guard (docs/theory/hydraulic_chamber.md#cavitation-guard).

    Constant above the guard pressure p_g (gauge); falling linearly to floor*beta at absolute
    zero (gauge -p_atm); floor*beta below. Keeps pressures from running far below vacuum.
    """
    if gauge_pressure >= guard_pressure:
        return bulk_modulus
    zero = -atmospheric_pressure
    if gauge_pressure <= zero:
        return floor * bulk_modulus
    w = (gauge_pressure - zero) / (guard_pressure - zero)
    return bulk_modulus * (floor + (1.0 - floor) * w)


@njit(cache=True)
def entrained_air_bulk_modulus(gauge_pressure, liquid_bulk_modulus, air_fraction, polytropic_index,
                               atmospheric_pressure, vapour_pressure):
    """Bulk modulus [Pa] of oil with entrained, non-dissolved air (docs/theory/hydraulic_chamber.md#entrained-air-cavitation-model).

    The Simscape Hydraulics (isothermal) mixture law, with the gas pressure measured from the
    vapour pressure p_v (absolute) so that the bubbles' air is at q = p + p_atm - p_v:

        g(p) = alpha (q0/q)^(1/n),   q0 = p_atm - p_v          (gas volume per liquid volume)
        E(p) = E_l (1 + g) / (1 + g E_l/(n q))
             = E_l n q (s + alpha) / (n q s + alpha E_l),  s = (q/q0)^(1/n)   (the form used here)

    With p_v = 0 this is Simscape's E = E_l (1 + a (p_a/(p_a+p))^(1/n)) / (1 + a p_a^(1/n) E_l /
    (n (p_a+p)^((n+1)/n))). E -> E_l at high pressure and E ~ n q near p_v, so dp/dt -> 0 there
    and the pressure approaches p_v without reaching it. Arguments: p gauge [Pa], E_l [Pa],
    alpha = V_gas/V_liquid at atmospheric pressure [-] (> 0), n [-], p_atm and p_v absolute [Pa].
    A state at or below p_v is outside the model's domain; the law is continued there by
    E(q = 0) = 0 (q clipped at 0, continuous), so a solver's trial iterate gets a finite value.
    """
    q0 = atmospheric_pressure - vapour_pressure
    q = max(gauge_pressure + atmospheric_pressure - vapour_pressure, 0.0)
    s = q / q0 if polytropic_index == 1.0 else (q / q0) ** (1.0 / polytropic_index)  # n = 1: no pow, same bits
    n_q = polytropic_index * q
    return liquid_bulk_modulus * n_q * (s + air_fraction) / (n_q * s + air_fraction * liquid_bulk_modulus)


_GAUSS_S, _GAUSS_W = np.polynomial.legendre.leggauss(32)


def entrained_air_compression(gauge_pressure, liquid_bulk_modulus, air_fraction, polytropic_index,
                              atmospheric_pressure, vapour_pressure):
    """G(p) = integral from 0 to p of dp'/E(p') [-] for the entrained-air law (array or float p, gauge [Pa]).

    V (G(p2) - G(p1)) is the oil volume [m^3] that must flow into a node of fixed volume V to
    raise its pressure from p1 to p2 (the compression term of the oil volume balance,
    docs/theory/hydraulic_chamber.md#compressed-volume-of-the-mixture). With 1/E = (1/E_l - g')/(1 + g) and
    g' = -g/(n q) (see :func:`entrained_air_bulk_modulus`):

        G(p) = (p - J(p))/E_l - ln((1 + g(p))/(1 + alpha)),
        J(p) = integral_0^p g/(1+g) dp' = n alpha q0 integral_0^{ln s(p)} s^n/(s + alpha) d(ln s),

    where s = (q/q0)^(1/n); J is evaluated by 32-point Gauss-Legendre quadrature in ln s (closed form
    alpha q0 ln((q + alpha q0)/(q0 (1 + alpha))) for n = 1). The log term is the air's volume
    change, (p - J)/E_l the liquid's. Requires p > p_v - p_atm (diverges as p -> p_v).

    >>> G = entrained_air_compression(np.array([0.0, 1e6]), 7e8, 0.005, 1.0, 101325.0, 0.0)
    >>> float(G[0]), round(float(G[1]), 6)
    (0.0, 0.005954)
    """
    p = np.asarray(gauge_pressure, dtype=float)
    q0 = atmospheric_pressure - vapour_pressure
    q = p + q0
    if np.any(q <= 0.0):
        raise ValueError(f"gauge_pressure = {float(np.min(p))!r} Pa must be above the vapour pressure, "
                         f"> {vapour_pressure - atmospheric_pressure!r} Pa gauge (the air's volume diverges there)")
    n, alpha = polytropic_index, air_fraction
    s_end = (q / q0) ** (1.0 / n)
    # in t = ln s the integrand s^n/(s + alpha) is smooth over any range of s: map the Gauss
    # nodes from [-1, 1] onto [0, ln s_end] for every pressure at once
    half = 0.5 * np.log(s_end)
    s = np.exp(half[..., None] * (_GAUSS_S + 1.0))
    J = n * alpha * q0 * half * np.sum(_GAUSS_W * s ** n / (s + alpha), axis=-1)
    g = alpha / s_end
    G = (p - J) / liquid_bulk_modulus - np.log((1.0 + g) / (1.0 + alpha))
    return G if G.ndim else float(G)
