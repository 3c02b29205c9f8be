"""The convertor's run summary, computed from its samples as they arrive, exactly.

:class:`ConvertorStatistics` is fed the samples block by block (all of a run held in memory is one
block) and keeps only the samples since the start of the next unfinished window cycle, so its
memory does not grow with the duration: ``alpc simulate`` streams an hour-long run through it, and
``Result.summary()`` of a run in memory goes through the same code. Each window cycle [r_2j,
r_2j+2] (complete cycles after the first, :func:`alpc.analysis.design_metrics.window_cycles`) is
reduced, as soon as its closing reversal has passed, by
:func:`alpc.analysis.design_metrics.interval_statistics`. The window's mean and variance follow
from the cycles' exactly, because the cycles tile the window and every statistic is an integral of
the piecewise-linear interpolant: with T_j the cycle lengths, m_j and v_j their means and
variances, the window mean is M = sum T_j m_j / sum T_j and its variance
sum T_j (v_j + (m_j - M)^2) / sum T_j (the law of total variance, for integrals).

:meth:`ConvertorStatistics.finish` gives every summary metric of the catalogue
(:data:`alpc.analysis.design_metrics.METRICS`) by name; a run without a complete cycle after the
first gets a ``note`` saying why, and the stall figures when the motor did not break away.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from alpc.analysis import windows as dm
from alpc.analysis import metrics

MIN_REVERSALS = 5  # the first complete cycle is start-up, then at least one more: 5 reversals


class ConvertorStatistics:
    """Feed blocks with :meth:`add`; read :meth:`window`, :attr:`cycle` and :meth:`finish`."""

    def __init__(self, pset=None, scenario=None):
        self.asked = getattr(scenario, "cycles", None)  # the window cycles the scenario ends on, if any
        # the times [s] of the input schedule's changes after the start (the averages may span them)
        self.changes = [float(t) for t, _ in getattr(scenario, "inputs", ()) if t > 0.0]
        self.t = np.empty(0)
        self.y = {s.key: np.empty(0) for s in dm.SIGNALS}
        self.cycles: list[tuple[float, float]] = []
        self.cycle = {s.key: {"mean": [], "variance": [], "min": [], "max": []} for s in dm.SIGNALS}
        self.reversals: list[float] = []
        self.t_end = 0.0
        self.kept_samples = 0  # the largest number of samples held at once (memory check)
        # the whole run's extremes, for the peak pressure and the note of a run that stalled
        self.peak_delivery_pressure = -math.inf  # [Pa gauge]
        self.speed_max = -math.inf  # [rad/s]
        self.speed_last = 0.0
        self.angle_last = 0.0
        self.last_moving = 0.0  # [s] last sample at >= 1 % of the highest speed so far

    def add(self, t, signals, reversal_times) -> None:
        """One block: times [s], the SI signals by name, and the reversals known so far [s]."""
        if not len(t):
            return
        self.t = np.concatenate([self.t, t])
        for s in dm.SIGNALS:
            self.y[s.key] = np.concatenate([self.y[s.key], np.asarray(signals[s.name], float) * s.factor])
        self.peak_delivery_pressure = max(self.peak_delivery_pressure, float(np.max(signals["delivery_pressure"])))
        speed = np.asarray(signals["motor_speed"], float)
        running = np.maximum.accumulate(np.concatenate([[self.speed_max], speed]))[1:]
        moving = np.flatnonzero(speed >= 0.01 * running)
        if len(moving):
            self.last_moving = float(t[moving[-1]])
        self.speed_max, self.speed_last = float(running[-1]), float(speed[-1])
        self.angle_last = float(signals["motor_angle"][-1])
        self.t_end = float(t[-1])
        self.reversals = [float(r) for r in reversal_times if r <= self.t_end]
        self.kept_samples = max(self.kept_samples, len(self.t))
        self._reduce(self.reversals)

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
        """Mean, variance, min and max of signal ``key`` over the window; NaN without a window cycle."""
        if not self.cycles:
            return dict(mean=math.nan, variance=math.nan, min=math.nan, max=math.nan)
        lengths = np.array([b - a for a, b in self.cycles])
        cyc = self.cycle[key]
        means, variances = np.array(cyc["mean"]), np.array(cyc["variance"])
        mean = float(np.sum(lengths * means) / np.sum(lengths))
        variance = float(np.sum(lengths * (variances + (means - mean) ** 2)) / np.sum(lengths))
        return dict(mean=mean, variance=variance, min=float(min(cyc["min"])), max=float(max(cyc["max"])))

    def end(self):
        """A convertor run ends at its duration."""
        return None

    def finish(self, result, note: bool = True) -> dict[str, Any]:
        """Every summary metric of :data:`alpc.analysis.design_metrics.METRICS` by name (None where
        undefined); ``result`` brings the valve reversals' integrals, the end integrals and the
        parameters (for the ``note`` of a run without a window; ``note=False``: the numbers only)."""
        rev = self.reversals
        counts = metrics.count_strokes_and_cycles(rev, self.t_end) if rev else None
        out: dict[str, Any] = {}
        out.update(strokes=counts.strokes if counts else 0, cycles=counts.cycles if counts else 0,
                   reversal_times=[round(r, 6) for r in rev], metric_cycles=len(self.cycles))
        if self.cycles:
            out["metric_window"] = [self.cycles[0][0], self.cycles[-1][1]]
            out["cycle_period"] = float(np.mean([b - a for a, b in self.cycles]))
            for s in dm.SIGNALS:
                whole = self.window(s.key)
                out[f"{s.key}_mean"], out[f"{s.key}_variance"] = whole["mean"], whole["variance"]
                out[f"{s.key}_cycle_means"] = list(self.cycle[s.key]["mean"])
                out[f"{s.key}_cycle_variances"] = list(self.cycle[s.key]["variance"])
            out["pressure_max"] = self.window("pressure")["max"]
            change = {name: dm.quadrature_change(rev, self.cycles, result.reversal_quadratures, name)
                      for name in ("regulator_air_mass", "shaft_work", "supply_air_exergy")}
            out["air_mass_per_cycle"] = change["regulator_air_mass"] / len(self.cycles)
            out["efficiency_shaft_over_air_exergy"] = dm.ratio(change["shaft_work"], change["supply_air_exergy"])
        elif note:
            out.update(no_cycle_note(result.parameters, self))
        spanned = [t for t in self.changes if self.cycles and self.cycles[0][0] < t < self.cycles[-1][1]]
        if note and spanned:
            out["note"] = (f"the averages span the input schedule's changes at t = "
                           f"{', '.join(f'{t:g}' for t in spanned)} s (the window is every complete cycle after "
                           f"the first)")
        if note and self.cycles and self.asked and len(self.cycles) < self.asked:
            out["note"] = (f"only {len(self.cycles)} of the {self.asked} cycles asked for after start-up within "
                           f"{self.t_end:g} s (the scenario's time limit); the averages rest on those")
        out["pressure_max_whole_run"] = self.peak_delivery_pressure * 1e-6
        out["air_mass_used"] = result.quadratures["regulator_air_mass"]
        return out


def no_cycle_note(pset, stats: ConvertorStatistics) -> dict[str, Any]:
    """Why a run has no averaging window (``note``), and the stall figures [MPa gauge] when the
    motor did not break away or stopped.

    The load needs the delivery pressure (T_L + T_sm + G theta) / D_m (load torque, motor breakout
    and the load spring where the shaft stands, over the displacement per radian); when the run's
    delivery pressure never reached (T_L + T_sm) / D_m the motor did not break away, and
    simulating longer cannot help."""
    from alpc.model.derived import derived_quantities

    rev, duration = stats.reversals, stats.t_end
    head = (f"no complete working cycle after the first one: {len(rev)} valve reversal{'' if len(rev) == 1 else 's'} "
            f"in {duration:g} s")
    d = derived_quantities(pset)
    reached = stats.peak_delivery_pressure
    # a load spring (G theta) adds to the torque the motor must overcome where it stands at the end
    spring = pset["load.stiffness"] * abs(stats.angle_last)
    need = d["breakout_pressure"] + spring / d["D_m"]
    stall = {"stall_delivery_pressure_reached": reached * 1e-6, "stall_load_needs": need * 1e-6,
             "stall_static_limit": d["stall_pressure"] * 1e-6}
    spring_text = f" + spring {spring:.3g} N*m" if spring > 1e-3 else ""
    needs = (f"the load needs {need * 1e-6:.3g} MPa ((load torque "
             f"{pset.quantity_text('load.external_torque')} + breakout {pset.quantity_text('motor.breakout_torque')}"
             f"{spring_text}) / displacement {pset.quantity_text('motor.displacement')}); the convertor delivers "
             f"at most about {d['stall_pressure'] * 1e-6:.3g} MPa at rest (supply pressure x area ratio less friction)")
    cutoff = pset["valve.cutoff"]
    # with expansion the driving force falls along the stroke: the piston may stop short of the
    # switch position although the static limit is met at full admission
    remedy = ("lower the load or raise the supply pressure or area ratio" if cutoff >= 1.0 else
              f"raise the supply cut-off (valve.cutoff = {cutoff:g}: the supply shuts after {cutoff:.0%} of the "
              f"stroke and the expanding air may not push the piston to the switch position), lower the load, or "
              f"raise the supply pressure or area ratio")
    overshoot = (f" (more than the static limit: the first stroke's transient overshoots it, and the delivery "
                 f"check valves hold that peak in the line)" if reached > d["stall_pressure"] else "")
    if reached < d["breakout_pressure"]:
        return {"note": f"{head}: the motor did not break away: the delivery pressure reached {reached * 1e-6:.3g} MPa "
                        f"gauge{overshoot}, {needs}; {remedy}",
                "stall_state": "did not break away", **stall}
    if stats.speed_max > 0 and stats.speed_last < 0.01 * stats.speed_max and len(rev) < 2:
        return {"note": f"{head}: the motor broke away but stopped at t = {stats.last_moving:.3g} s: the delivery "
                        f"pressure reached {reached * 1e-6:.3g} MPa gauge{overshoot}, {needs}; {remedy}",
                "stall_state": "stopped", **stall}
    # still working, only slowly: how long would MIN_REVERSALS take at the pace seen so far
    pace = (rev[-1] / len(rev)) if rev else duration
    longer = max(2.0 * duration, 1.2 * pace * (MIN_REVERSALS + 1))
    return {"note": f"{head}; averages need at least {MIN_REVERSALS} (simulate longer, e.g. --duration "
                    f"{math.ceil(longer):d}s)"}
