"""Incompressible orifice and check-valve flow, oil bulk modulus (docs/theory/check_valve.md#equations-si-pressures-gauge)."""
import math

from numba import njit

from alpc.physics.smooth import smoothstep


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
    return discharge_coefficient * area * math.sqrt(2.0 / density) * pressure_drop / \
        (pressure_drop * pressure_drop + laminar_pressure * laminar_pressure) ** 0.25


@njit(cache=True)
def orifice_flow(pressure_drop, area, discharge_coefficient, density):
    """Turbulent orifice Q = C_d A sqrt(2 |dp|/rho) sign(dp) [m^3/s] (the ideal limit)."""
    q = discharge_coefficient * area * math.sqrt(2.0 * abs(pressure_drop) / density)
    return q if pressure_drop >= 0.0 else -q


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
