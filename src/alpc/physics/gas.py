"""Compressible flow of air through a restriction and ideal-gas relations (docs/theory/air_flow.md#equations-si, docs/theory/air_chamber.md#equations-si-pressures-absolute)."""
import math

from numba import njit


@njit(cache=True)
def critical_pressure_ratio(kappa):
    """b* = (2/(kappa+1))^(kappa/(kappa-1)); 0.5283 for kappa = 1.4."""
    return (2.0 / (kappa + 1.0)) ** (kappa / (kappa - 1.0))


@njit(cache=True)
def _forward_mass_flow(upstream_pressure, downstream_pressure, upstream_temperature, area,
                       kappa, gas_constant, laminar_ratio):
    """Mass flow [kg/s] for p_h >= p_l (Saint-Venant with effective area, ISO 6358 laminar end).

    r <= b*:          q = S p_h sqrt(kappa/(R T_h)) (2/(kappa+1))^((kappa+1)/(2(kappa-1)))
    b* < r < r_lam:   q = S p_h sqrt(2 kappa/((kappa-1) R T_h) (r^(2/kappa) - r^((kappa+1)/kappa)))
    r_lam <= r <= 1:  q = q(r_lam) (1 - r)/(1 - r_lam)    (finite dq/dp at r -> 1)
    """
    ph = upstream_pressure
    r = downstream_pressure / ph
    b = critical_pressure_ratio(kappa)
    if r <= b:
        return area * ph * math.sqrt(kappa / (gas_constant * upstream_temperature)) * \
            (2.0 / (kappa + 1.0)) ** ((kappa + 1.0) / (2.0 * (kappa - 1.0)))
    rr = r if r < laminar_ratio else laminar_ratio
    a = rr ** (1.0 / kappa)  # r^(2/k) - r^((k+1)/k) = a^2 - r a: one pow instead of two
    core = a * a - rr * a
    if core < 0.0:
        core = 0.0
    q = area * ph * math.sqrt(2.0 * kappa / ((kappa - 1.0) * gas_constant * upstream_temperature) * core)
    if r < laminar_ratio:
        return q
    return q * (1.0 - r) / (1.0 - laminar_ratio)


@njit(cache=True)
def restriction_mass_flow(pressure_a, temperature_a, pressure_b, temperature_b, area,
                          kappa, gas_constant, laminar_ratio):
    """Signed mass flow a -> b [kg/s] through a restriction of effective area ``area`` [m^2].

    The higher pressure side is upstream and its temperature is used (docs/theory/air_flow.md#equations-si).
    Pressures absolute [Pa], temperatures [K].

    >>> round(restriction_mass_flow.py_func(701325.0, 293.15, 101325.0, 293.15, 25e-6, 1.4, 287.0, 0.999), 5)
    0.04139
    """
    if area <= 0.0:
        return 0.0
    if pressure_a >= pressure_b:
        return _forward_mass_flow(pressure_a, pressure_b, temperature_a, area, kappa, gas_constant,
                                  laminar_ratio)
    return -_forward_mass_flow(pressure_b, pressure_a, temperature_b, area, kappa, gas_constant,
                               laminar_ratio)
