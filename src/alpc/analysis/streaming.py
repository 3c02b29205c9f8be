"""The summary's statistics of a run that arrives in blocks (a long run streamed to disk), exact.

:class:`WindowStatistics` keeps only the samples since the start of the next unfinished cycle,
so its memory does not grow with the duration. Each window cycle [r_2j, r_2j+2] (complete cycles
after the first, :func:`alpc.analysis.design_metrics.window_cycles`) is reduced, as soon as its
closing reversal has passed, by the same functions the in-memory summary uses
(:func:`alpc.analysis.design_metrics.interval_statistics`). The window's mean and variance follow
from the cycles' exactly, because the cycles tile the window and every statistic is an integral
of the piecewise-linear interpolant: with T_j the cycle lengths, m_j and v_j their means and
variances, the window mean is M = sum T_j m_j / sum T_j and its variance
sum T_j (v_j + (m_j - M)^2) / sum T_j (the law of total variance, for integrals).
"""
from __future__ import annotations

import math

import numpy as np

from alpc.analysis import design_metrics as dm
from alpc.analysis import metrics


class WindowStatistics:
    """Feed blocks with :meth:`add`; read :meth:`window` and :attr:`cycle` at the end."""

    def __init__(self):
        self.t = np.empty(0)
        self.y = {s.key: np.empty(0) for s in dm.SIGNALS}
        self.cycles: list[tuple[float, float]] = []
        self.cycle = {s.key: {"mean": [], "variance": [], "min": [], "max": []} for s in dm.SIGNALS}
        self.peak_delivery_pressure = -math.inf  # [Pa] over the whole run
        self.kept_samples = 0  # the largest number of samples held at once (memory check)

    def add(self, t, signals, reversal_times) -> None:
        """One block: times [s], the SI signals by name, and the reversals known so far [s]."""
        self.t = np.concatenate([self.t, t])
        for s in dm.SIGNALS:
            self.y[s.key] = np.concatenate([self.y[s.key], np.asarray(signals[s.name], float) * s.factor])
        if len(t):
            self.peak_delivery_pressure = max(self.peak_delivery_pressure, float(np.max(signals["delivery_pressure"])))
        self.kept_samples = max(self.kept_samples, len(self.t))
        self._reduce(list(reversal_times))

    def _reduce(self, rev) -> None:
        j = len(self.cycles) + 1  # the window skips the first cycle [r_0, r_2]
        while len(rev) > 2 * j + 2 and rev[2 * j + 2] <= self.t[-1]:
            a, b = rev[2 * j], rev[2 * j + 2]
            for key, y in self.y.items():
                stats = dm.interval_statistics(self.t, y, [(a, b)])
                _, yw = metrics.window(self.t, y, a, b)
                cyc = self.cycle[key]
                cyc["mean"] += stats["mean"]
                cyc["variance"] += stats["variance"]
                cyc["min"].append(float(np.min(yw)))
                cyc["max"].append(float(np.max(yw)))
            self.cycles.append((a, b))
            j += 1
        # keep from the last sample at or before the next cycle's start; if that reversal has not
        # happened yet it lies after the last sample, so the last sample is enough
        start = rev[2 * j] if len(rev) > 2 * j else math.inf
        keep = max(int(np.searchsorted(self.t, start, side="right")) - 1, 0)
        keep = min(keep, len(self.t) - 1)
        if keep > 0:
            self.t = self.t[keep:].copy()
            self.y = {key: y[keep:].copy() for key, y in self.y.items()}

    def window(self, key: str) -> dict[str, float]:
        """Mean, variance, min and max of signal ``key`` over the window (as
        :func:`alpc.analysis.design_metrics.window_statistics`); NaN without a window cycle."""
        if not self.cycles:
            return dict(mean=math.nan, variance=math.nan, min=math.nan, max=math.nan)
        lengths = np.array([b - a for a, b in self.cycles])
        cyc = self.cycle[key]
        means, variances = np.array(cyc["mean"]), np.array(cyc["variance"])
        mean = float(np.sum(lengths * means) / np.sum(lengths))
        variance = float(np.sum(lengths * (variances + (means - mean) ** 2)) / np.sum(lengths))
        return dict(mean=mean, variance=variance, min=float(min(cyc["min"])), max=float(max(cyc["max"])))
