"""Friction laws (docs/theory/piston.md#friction, docs/theory/motor_and_load.md#equations-si)."""
import math

from numba import njit


@njit(cache=True)
def stribeck_tanh_friction(velocity, static, coulomb, viscous, stribeck_velocity, regularisation_velocity):
    """f = [F_c + (F_s - F_c) exp(-(v/v_s)^2)] tanh(v/v_c) + C v  (smooth, creeps at |v| < v_c).

    Works for linear [N, m/s] and rotary [N m, rad/s] motion alike.
    """
    return (coulomb + (static - coulomb) * math.exp(-(velocity / stribeck_velocity) ** 2)) * \
        math.tanh(velocity / regularisation_velocity) + viscous * velocity


@njit(cache=True)
def penalty_end_stops(position, velocity, length, stiffness, damping):
    """Spring-damper stops at 0 and L that only push back (docs/theory/piston.md#end-stops, Hopsan cylinder)."""
    if position > length:
        return min(0.0, -stiffness * (position - length) - damping * velocity)
    if position < 0.0:
        return max(0.0, -stiffness * position - damping * velocity)
    return 0.0
