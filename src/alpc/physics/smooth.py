"""Smooth replacements of discontinuities, each with a named width (docs/theory/numerics.md#discontinuities-and-events)."""
import math

from numba import njit


@njit(cache=True)
def smoothstep(z):
    """C1 step: 0 for z <= 0, 3z^2 - 2z^3 on [0, 1], 1 for z >= 1.

    >>> smoothstep.py_func(0.5)
    0.5
    """
    if z <= 0.0:
        return 0.0
    if z >= 1.0:
        return 1.0
    return z * z * (3.0 - 2.0 * z)


@njit(cache=True)
def smoothstep_slope(z):
    """d smoothstep / dz: 6z(1 - z) on [0, 1], 0 outside."""
    if z <= 0.0 or z >= 1.0:
        return 0.0
    return 6.0 * z * (1.0 - z)


@njit(cache=True)
def softplus(z, width):
    """width * ln(1 + exp(z/width)), evaluated without overflow; -> max(z, 0) as width -> 0."""
    s = z / width
    if s > 30.0:
        return z + width * math.exp(-s)
    return width * math.log1p(math.exp(s))


@njit(cache=True)
def softplus_slope(z, width):
    """d softplus / dz: the logistic function 1 / (1 + exp(-z/width))."""
    s = z / width
    if s < -30.0:
        return math.exp(s)
    return 1.0 / (1.0 + math.exp(-s))
