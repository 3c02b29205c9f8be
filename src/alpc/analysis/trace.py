"""How well a drive follows its cycle (docs/theory/vehicle.md#range): the tolerance band, the
time outside it, the trace-lost rule of a range run, and the SAE J2951 ratings.

All functions take sampled arrays: ``t`` [s], driven speed ``v`` and cycle speed ``v_ref`` [m/s].
"""
from __future__ import annotations

import numpy as np

BAND_MARGIN = 2.0 * 0.44704   # [m/s] 2 mph = 3.2 km/h (SAE J1634 / J2951 style)
BAND_WINDOW = 1.0             # [s] the band takes the extreme of v_ref over [t - 1 s, t + 1 s]
LOST_AFTER = 2.0              # [s] below the lower band this long: the car cannot follow
STALL_SPEED = 0.5             # [m/s] below it, a car that lost the trace has stalled (it cannot go on)


def tolerance_band(t, v_ref, window: float = BAND_WINDOW, margin: float = BAND_MARGIN):
    """(lower, upper) [m/s]: min/max of v_ref over [t - window, t + window] -/+ margin; the lower
    band is not below zero."""
    t = np.asarray(t, float)
    v_ref = np.asarray(v_ref, float)
    lo = np.searchsorted(t, t - window - 1e-9, side="left")
    hi = np.searchsorted(t, t + window + 1e-9, side="right")
    lower = window_extreme(v_ref, lo, hi, np.minimum) - margin
    upper = window_extreme(v_ref, lo, hi, np.maximum) + margin
    return np.maximum(lower, 0.0), upper


def window_extreme(values, lo, hi, op):
    """``op``'s reduction (np.minimum or np.maximum) of ``values[lo[i]:hi[i]]`` for every i (each
    window non-empty), exactly, in O(n log w) array operations: a sparse table of the extremes of
    windows of 2^j samples, each window the union of two overlapping ones of the largest 2^j that
    fits (a drive has 10^4-10^6 samples; a loop over them was most of a short drive's run time)."""
    values = np.asarray(values, float)
    lo, hi = np.asarray(lo, np.int64), np.asarray(hi, np.int64)
    length = hi - lo
    if not len(values) or not len(length):
        return np.empty(len(length))
    levels = [values]
    while (2 << (len(levels) - 1)) <= length.max():
        half = 1 << (len(levels) - 1)
        levels.append(op(levels[-1][:-half], levels[-1][half:]))
    k = np.floor(np.log2(length)).astype(np.int64)
    out = np.empty(len(length))
    for j in np.unique(k):
        pick = k == j
        out[pick] = op(levels[j][lo[pick]], levels[j][hi[pick] - (1 << j)])
    return out


def _below(v, lower):
    """Below a lower band that is above zero (a car at rest, or a hair below it, is never below
    a band that has fallen to zero)."""
    return (lower > 0.0) & (v < lower)


def _durations(t):
    dt = np.diff(t, append=t[-1])  # each sample stands for the interval that follows it
    return dt


def time_outside_band(t, v, v_ref) -> float:
    """[s] total time with v below the lower or above the upper band."""
    lower, upper = tolerance_band(t, v_ref)
    outside = _below(v, lower) | (v > upper)
    return float(np.sum(_durations(np.asarray(t, float))[outside]))


def trace_lost_time(t, v, v_ref, hold: float = LOST_AFTER, stalled: bool = False):
    """[s] the first time at which v has been below the lower band for more than ``hold``
    seconds without a break, or None if that never happens; with ``stalled``, only while the car
    is also below :data:`STALL_SPEED` (it stopped where the cycle moves on: a grade it cannot
    climb, a tank that cannot drive it)."""
    t = np.asarray(t, float)
    lower, _ = tolerance_band(t, v_ref)
    below = _below(v, lower)
    if stalled:
        below &= np.asarray(v, float) < STALL_SPEED
    if not below.any():
        return None
    starts = below & ~np.concatenate(([False], below[:-1]))  # the first sample of each run below
    run_start = t[np.maximum.accumulate(np.where(starts, np.arange(len(t)), 0))]
    hits = np.nonzero(below & (t - run_start > hold))[0]
    return float(t[hits[0]]) if len(hits) else None


def _tractive_energy(t, v, m_eq, road_load):
    """Positive tractive work [J] of a speed trace: sum of max(F_road(v) + m_eq a, 0) v dt."""
    a = np.gradient(v, t)
    force = road_load(v) + m_eq * a
    return float(np.sum(np.maximum(force, 0.0) * v * _durations(t)))


def _inertial_work(t, v, m_eq):
    a = np.gradient(v, t)
    return float(np.sum(np.maximum(m_eq * a, 0.0) * v * _durations(t)))


def j2951_ratings(t, v, v_ref, m_eq: float, road_load) -> dict:
    """SAE J2951 drive-quality metrics: ``rmsse`` (root-mean-square speed error [km/h]),
    ``energy_rating`` ER, ``distance_rating`` DR, ``inertial_work_rating`` IWR, each
    (driven - cycle)/cycle [%]; ``road_load(v)`` gives F_road [N] at speed v [m/s]."""
    t, v, v_ref = (np.asarray(x, float) for x in (t, v, v_ref))
    dt = _durations(t)
    ce = _tractive_energy(t, v_ref, m_eq, road_load)
    de = _tractive_energy(t, v, m_eq, road_load)
    dc, dd = float(np.sum(v_ref * dt)), float(np.sum(v * dt))
    iwc, iwd = _inertial_work(t, v_ref, m_eq), _inertial_work(t, v, m_eq)

    def pct(driven, cycle):
        return 100.0 * (driven - cycle) / cycle if cycle > 0 else float("nan")

    return {"rmsse": float(np.sqrt(np.mean((v - v_ref) ** 2))) * 3.6,
            "energy_rating": pct(de, ce), "distance_rating": pct(dd, dc),
            "inertial_work_rating": pct(iwd, iwc)}
