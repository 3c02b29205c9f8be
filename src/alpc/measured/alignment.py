"""The time offset between a record and a simulation: by cross-correlation of the signals or by
pairing stroke events (the dips after each valve reversal, or the piston's turning points).

Convention: ``offset`` [s] = measured time - simulated time of the same event, so the model is
read at ``t_sim = t_meas - offset``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from scipy.signal import find_peaks

from alpc.errors import DataError

CYCLE_FRACTION = 0.25  # the offset search spans at most +- this fraction of the measured cycle
AGREEMENT_FRACTION = 0.05  # cross-correlation and reversals disagree beyond this fraction of the cycle


@dataclass(frozen=True)
class Alignment:
    """The time offset [s] (measured - simulated), how it was found and how good the match is."""

    offset: float
    method: str
    score: float | None = None
    detail: str = ""


def _pearson(a, b):
    a, b = a - a.mean(), b - b.mean()
    denominator = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b) / denominator if denominator > 0 else 0.0


def estimate_offset_xcorr(t_meas, measured: Mapping[str, np.ndarray], model_at, centre: float,
                          max_offset: float, step: float | None = None) -> Alignment:
    """Offset in [centre - max_offset, centre + max_offset] [s] that maximises the mean Pearson
    correlation between the measured signals and ``model_at(simulated_times) -> {name: values}``,
    searched on a grid of ``step`` (default: the median sampling step) and refined by a parabola."""
    names = list(measured)
    step = step or float(np.median(np.diff(t_meas)))
    lags = centre + np.arange(-max_offset, max_offset + 0.5 * step, step)
    scores = np.empty(lags.size)
    for k, lag in enumerate(lags):
        simulated = model_at(t_meas - lag)
        scores[k] = np.mean([_pearson(np.asarray(measured[n]), simulated[n]) for n in names])
    k = int(np.argmax(scores))
    best = float(lags[k])
    if 0 < k < lags.size - 1:
        s0, s1, s2 = scores[k - 1:k + 2]
        curvature = s0 - 2.0 * s1 + s2
        if curvature < 0:
            best += 0.5 * step * (s0 - s2) / curvature
    edge = " (at the edge of the search range: widen --max-offset)" if k in (0, lags.size - 1) else ""
    return Alignment(best, "cross-correlation", float(scores[k]),
                     f"mean correlation {scores[k]:.4f} over {', '.join(names)}{edge}")


def detect_stroke_events(t, y, turning_points: bool = False, min_separation: float = 0.5) -> np.ndarray:
    """Times [s] of stroke events in a signal: its deep minima (the flow/speed/pressure dip after
    each valve reversal), or for a piston position its turning points (both extrema). Events are
    at least ``min_separation`` [s] apart; a dip must fall by >= 30 % of the 5-95 % range."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    dt = float(np.median(np.diff(t)))
    width = max(int(round(0.05 / dt)), 1)  # 50 ms moving average against noise and quantisation
    smooth = np.convolve(y, np.ones(width) / width, mode="same") if width > 1 else y
    spread = float(np.percentile(y, 95) - np.percentile(y, 5))
    if spread <= 0:
        return np.array([])
    distance = max(int(min_separation / dt), 1)
    found = [find_peaks(-smooth, prominence=0.3 * spread, distance=distance)[0]]
    if turning_points:
        found.append(find_peaks(smooth, prominence=0.3 * spread, distance=distance)[0])
    idx = np.sort(np.concatenate(found))
    idx = idx[(idx >= width) & (idx < y.size - width)]  # the moving average is biased at the ends
    return t[idx]


def cycle_period(events) -> float | None:
    """The cycle period [s] of a record from its stroke events (two a cycle: the dips after
    each valve reversal, or the piston's two turning points): twice their median spacing, or
    None with fewer than two events."""
    events = np.sort(np.asarray(events, dtype=float))
    return 2.0 * float(np.median(np.diff(events))) if events.size >= 2 else None


def search_half_width(max_offset: float, cycle: float | None) -> tuple[float, str]:
    """Half-width [s] of the offset search around the record's start, and why: ``max_offset``,
    but at most CYCLE_FRACTION of the measured cycle. A stroke event repeats every half cycle, so
    a wider search could pair each measured stroke with the simulated one before or after it,
    which any period mismatch makes look better than the true pairing."""
    if cycle is None or max_offset <= CYCLE_FRACTION * cycle:
        return max_offset, f"--max-offset {max_offset:g} s"
    return CYCLE_FRACTION * cycle, (f"{CYCLE_FRACTION:g} of the measured {cycle:.3g} s cycle, "
                                    f"inside --max-offset {max_offset:g} s")


def _line(me, se):
    """The line me = a + b*se through paired event times: (a, b, RMS scatter about it).

    The slope is kept at 1 (a = the median difference, the robust estimate of a model that
    keeps time) unless the least-squares slope differs from 1 by more than two of its standard
    errors: only a real period mismatch earns the extrapolation to se = 0, which a free slope
    costs in precision."""
    if me.size < 3:
        a = float(np.median(me - se))
        return a, 1.0, float(np.sqrt(np.mean((me - se - a) ** 2)))
    b, a = np.polyfit(se, me, 1)
    scatter = float(np.sqrt(np.sum((me - (a + b * se)) ** 2) / (me.size - 2)))
    spread = float(np.sqrt(np.sum((se - se.mean()) ** 2)))
    if abs(b - 1.0) <= 2.0 * scatter / spread:
        a = float(np.median(me - se))
        return a, 1.0, float(np.sqrt(np.mean((me - se - a) ** 2)))
    return float(a), float(b), scatter


def estimate_offset_events(measured_events, simulated_events, centre: float, max_offset: float) -> Alignment:
    """Offset [s] at the simulated start from paired stroke events, searched in centre +- max_offset.

    Each candidate pairs the first measured event with a simulated one (an offset in range);
    every measured event is then matched to the nearest simulated event (within a quarter of
    the simulated event spacing) and the line measured = a + b * simulated is fitted to the
    matched pairs, twice. The offset is its intercept a, the offset of the supply valve's
    opening (t_sim = 0); b is the ratio of the measured to the simulated period, 1 for a model
    that keeps time, and kept at 1 unless the events say otherwise (:func:`_line`). The
    candidate with the most matches, then the smallest scatter about its line, wins; one whose
    intercept leaves the range is dropped."""
    me, se = np.sort(np.asarray(measured_events, dtype=float)), np.sort(np.asarray(simulated_events, dtype=float))
    if me.size < 2 or se.size < 2:
        raise DataError(f"reversal alignment found {me.size} measured and {se.size} simulated stroke events; "
                        f"need at least 2 of each (use --align xcorr)")
    tolerance = 0.25 * float(np.median(np.diff(se)))
    best = None
    for first in me[0] - se:
        if abs(first - centre) > max_offset:
            continue
        a, b = float(first), 1.0
        for _ in range(2):
            mapped = a + b * se
            nearest = np.abs(me[:, None] - mapped[None, :]).argmin(axis=1)
            matched = np.abs(me - mapped[nearest]) < tolerance
            pairs_m, pairs_s = me[matched], se[nearest[matched]]
            if pairs_m.size == 0 or np.unique(nearest[matched]).size < pairs_m.size:
                break
            a, b, scatter = _line(pairs_m, pairs_s)
        else:
            if abs(a - centre) > max_offset or not 0.5 < b < 2.0:
                continue
            key = (-int(pairs_m.size), scatter)
            if best is None or key < best[0]:
                best = (key, a, b, int(pairs_m.size), scatter)
    if best is None:
        raise DataError(f"no stroke events pair within {centre:g} +- {max_offset:g} s; widen --max-offset or "
                        f"use --align xcorr")
    _, a, b, count, scatter = best
    return Alignment(a, "stroke reversals", None,
                     f"{count} of {me.size} measured events matched; measured/simulated period ratio {b:.4f}; "
                     f"scatter about the line {scatter * 1e3:.3g} ms")


def disagreement(xcorr: Alignment, reversals: Alignment, cycle: float | None) -> str | None:
    """A warning with both offsets when cross-correlation and stroke reversals differ by more
    than AGREEMENT_FRACTION of the measured cycle (None when they agree or no cycle is known)."""
    if cycle is None:
        return None
    gap = abs(xcorr.offset - reversals.offset)
    if gap <= AGREEMENT_FRACTION * cycle:
        return None
    return (f"the time offset is uncertain: cross-correlation gives {xcorr.offset:.4f} s and stroke reversals "
            f"{reversals.offset:.4f} s, {gap:.3g} s apart ({gap / cycle:.1%} of the measured {cycle:.3g} s cycle, "
            f"more than {AGREEMENT_FRACTION:.0%}; {reversals.detail}). A model whose period differs from the "
            f"record's has no single offset that fits every stroke: the reversals give the offset at the supply "
            f"valve's opening, cross-correlation the best overall overlay. Calibrate first, or fix it with --offset")
