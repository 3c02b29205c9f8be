"""Design metrics: small pure functions of a :class:`~alpc.results.Result`, and one flat row of them.

Words and window follow docs/theory/outputs_and_metrics.md#metrics (the array math is :mod:`alpc.analysis.metrics`): a **stroke** runs
between two valve reversals, a **cycle** is two strokes, and the **window** is the complete cycles
after the first one, [r_2, r_2N+2] for reversals r_0 < r_1 < ..., as :func:`alpc.analysis.summary.summarize`
uses. Signals are taken in display units: output torque [N m], motor speed [r/min], motor flow
[L/min], delivery pressure [MPa gauge]. Every metric and its unit is declared once in
:data:`METRICS`; docs/sweeps.md defines each one. A metric that is not defined for a run (too few
cycles, zero denominator) is NaN, never an exception.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from alpc.analysis import metrics
from alpc.model import layout


class Signal(NamedTuple):
    key: str       # short name used in metric names
    name: str      # the Result signal
    unit: str      # display unit, from the signal's layout slot (without the pressure reference)
    factor: float  # SI -> display unit, from the signal's layout slot
    tag: str       # unit tag of its summary keys: mean_torque_Nm, mean_speed_rpm, ...


def _signal(key: str, name: str, tag: str) -> Signal:
    slot = layout.SLOTS[name]
    # the reference is part of the signal's meaning (delivery pressure is gauge), not of the column
    unit = slot.display_unit.removesuffix(f" {layout.REFERENCE_WORD.get(slot.reference, '')}")
    return Signal(key, name, unit, slot.display_factor, tag)


SIGNALS = (_signal("torque", "output_torque", "Nm"), _signal("speed", "motor_speed", "rpm"),
           _signal("flow", "motor_flow", "lpm"), _signal("pressure", "delivery_pressure", "MPa"))
SIGNALS_BY_KEY = {s.key: s for s in SIGNALS}

# Sharp points (docs/sweeps.md): alpc.analysis.metrics.sharp_points with these settings, on torque and speed.
SHARP_POINT_SIGNALS = ("torque", "speed")
SHARP_POINT_OPTIONS = dict(prominence_fraction=0.10, width_fraction=0.02, resample_hz=1000.0,
                           prominence_window_fraction=0.2)
SHARP_POINT_SHIFT = 0.25  # count windows start this fraction of a period before each cycle's reversal


class Metric(NamedTuple):
    """One design metric: its name (the table column is ``name [unit]``), its unit, what it
    means, and the key under which the run summary (``summary.json``) reports the same number
    (empty if the summary does not report it)."""

    name: str
    unit: str
    meaning: str
    summary_key: str = ""


def _signal_metrics():
    rows = []
    for s in SIGNALS:
        u, u2 = s.unit, f"({s.unit})^2"
        rows += [(f"{s.key}_mean", u, f"time-weighted mean of {s.name} over the window", f"mean_{s.key}_{s.tag}"),
                 (f"{s.key}_variance", u2, f"time-weighted population variance of {s.name} over the window",
                  f"variance_{s.key}"),
                 (f"{s.key}_min", u, f"minimum of {s.name} over the window"),
                 (f"{s.key}_max", u, f"maximum of {s.name} over the window",
                  "peak_pressure_MPa" if s.key == "pressure" else ""),
                 (f"{s.key}_ripple", u, f"peak-to-peak range of {s.name} in each cycle, averaged over cycles"),
                 (f"{s.key}_cycle_mean", u, f"per-cycle time-weighted means of {s.name}, averaged over cycles"),
                 (f"{s.key}_cycle_variance", u2, f"per-cycle variances of {s.name}, averaged over cycles"),
                 (f"{s.key}_stroke_mean", u, f"per-stroke time-weighted means of {s.name}, averaged over strokes"),
                 (f"{s.key}_stroke_variance", u2, f"per-stroke variances of {s.name}, averaged over strokes")]
    return rows


#: Every entry of :func:`design_metrics`, in row order, with the summary key of the same number.
METRICS: tuple[Metric, ...] = tuple(Metric(*row) for row in (
    [("strokes", "-", "complete strokes in the whole run", "strokes"),
     ("cycles", "-", "complete cycles in the whole run (strokes // 2)", "cycles"),
     ("metric_cycles", "-", "complete cycles in the window (after the first cycle)", "metric_cycles"),
     ("cycle_period", "s", "mean duration of the cycles in the window", "cycle_period_s")]
    + _signal_metrics()
    + [(f"{k}_sharp_points_per_cycle", "1/cycle", f"sharp extrema of {SIGNALS_BY_KEY[k].name} per cycle")
       for k in SHARP_POINT_SIGNALS]
    + [("air_mass_per_cycle", "kg", "air mass drawn from the supply per cycle in the window", "air_mass_per_cycle_kg"),
       ("air_exergy_per_cycle", "J", "isothermal exergy of that air, q R T_a ln(p_s/p_atm) integrated, per cycle"),
       ("hydraulic_work_per_cycle", "J", "work of the oil on the motor, D_m p_u omega integrated, per cycle"),
       ("load_work_per_cycle", "J", "work delivered to the load, (D_m p_u - T_fm) omega integrated, per cycle"),
       ("efficiency_load_over_air_exergy", "-", "load_work / supply_air_exergy over the window",
        "efficiency_shaft_over_air_exergy"),
       ("efficiency_hydraulic_over_air_exergy", "-", "hydraulic_work / supply_air_exergy over the window")]))
METRIC_UNITS: dict[str, str] = {m.name: m.unit for m in METRICS}
#: summary key -> metric name, for the metrics the run summary reports.
SUMMARY_KEYS: dict[str, str] = {m.summary_key: m.name for m in METRICS if m.summary_key}
_SUMMARY_KEY_OF: dict[str, str] = {m.name: m.summary_key for m in METRICS if m.summary_key}


def summary_key(metric: str) -> str:
    """The run summary's key for ``metric``: ``summary_key("torque_mean") == "mean_torque_Nm"``."""
    return _SUMMARY_KEY_OF[metric]


def column_name(metric: str) -> str:
    """Table header of a metric, with its unit: ``torque_mean [N m]``."""
    return f"{metric} [{METRIC_UNITS[metric]}]"


def reversals(result) -> list[float]:
    """Valve reversal times [s] within the simulated time."""
    return [float(r) for r in result.reversal_times if r <= result.t[-1]]


def window_cycles(result) -> list[tuple[float, float]]:
    """The window's cycles as (start, end) [s]: complete cycles after the first (may be empty)."""
    rev = reversals(result)
    return metrics.cycle_windows(rev, skip_cycles=1) if len(rev) >= 2 else []


def window_strokes(result) -> list[tuple[float, float]]:
    """The strokes inside the window, (start, end) [s]: two per window cycle."""
    strokes, rev = [], reversals(result)
    for start, end in window_cycles(result):
        middle = rev[rev.index(start) + 1]
        strokes += [(start, middle), (middle, end)]
    return strokes


def signal(result, key: str) -> np.ndarray:
    """Signal ``key`` (torque, speed, flow, pressure) in its display unit (:data:`SIGNALS`)."""
    s = SIGNALS_BY_KEY[key]
    return np.asarray(result.signals[s.name], dtype=float) * s.factor


def interval_statistics(t, y, intervals) -> dict[str, list[float]]:
    """Time-weighted mean [unit of y], variance [(unit of y)^2] and peak-to-peak range [unit of y]
    of ``y`` on each (start, end) interval [s]."""
    out = {"mean": [], "variance": [], "peak_to_peak": []}
    for start, end in intervals:
        tw, yw = metrics.window(t, y, start, end)
        out["mean"].append(metrics.time_weighted_mean(tw, yw))
        out["variance"].append(metrics.time_weighted_variance(tw, yw))
        out["peak_to_peak"].append(metrics.peak_to_peak(tw, yw))
    return out


def cycle_statistics(result, key: str) -> dict[str, list[float]]:
    """Per-cycle mean, variance and peak-to-peak of signal ``key`` over the window's cycles."""
    return interval_statistics(result.t, signal(result, key), window_cycles(result))


def stroke_statistics(result, key: str) -> dict[str, list[float]]:
    """Per-stroke mean, variance and peak-to-peak of signal ``key`` over the window's strokes."""
    return interval_statistics(result.t, signal(result, key), window_strokes(result))


def window_statistics(result, key: str) -> dict[str, float]:
    """Mean, variance, min and max of signal ``key`` over the whole window [r_2, r_2N+2]."""
    cycles = window_cycles(result)
    if not cycles:
        return dict(mean=math.nan, variance=math.nan, min=math.nan, max=math.nan)
    tw, yw = metrics.window(result.t, signal(result, key), cycles[0][0], cycles[-1][1])
    return dict(mean=metrics.time_weighted_mean(tw, yw), variance=metrics.time_weighted_variance(tw, yw),
                min=float(np.min(yw)), max=float(np.max(yw)))


def sharp_points_per_cycle(result, key: str, **options) -> list[int]:
    """Sharp points of signal ``key`` in each window cycle (docs/sweeps.md, "Sharp points").

    Extrema are found by :func:`alpc.analysis.metrics.sharp_points` (``options`` override
    :data:`SHARP_POINT_OPTIONS`; the width limit uses the mean cycle period P) on the span
    [r_2 - P/2, r_2N+2], and each is counted in the cycle whose count window
    [r_2j - P/4, r_2j+2 - P/4) holds it. Why the shift: the spikes follow the reversals within
    a few hundredths of P, so a window edge at a reversal would cut them in half and miss them.
    """
    cycles = window_cycles(result)
    if not cycles:
        return []
    period = float(np.mean([b - a for a, b in cycles]))
    shift = SHARP_POINT_SHIFT * period
    start = max(cycles[0][0] - 2.0 * shift, float(result.t[0]))
    tw, yw = metrics.window(result.t, signal(result, key), start, cycles[-1][1])
    found = metrics.sharp_points(tw, yw, period, **{**SHARP_POINT_OPTIONS, **options}).times
    return [int(np.count_nonzero((found >= a - shift) & (found < b - shift))) for a, b in cycles]


def _quadrature_change(result, name: str) -> float:
    """Change of quadrature ``name`` (SI) between the window's first and last reversal."""
    cycles = window_cycles(result)
    if not cycles:
        return math.nan
    rev = reversals(result)
    first, last = rev.index(cycles[0][0]), rev.index(cycles[-1][1])
    q = result.reversal_quadratures
    return float(q[last][name] - q[first][name])


def air_mass_per_cycle(result) -> float:
    """Air drawn from the source per window cycle [kg] (quadrature ``regulator_air_mass``: through
    the regulator, which is the valve's supply flow when the source is ideal)."""
    return _per_cycle(result, "regulator_air_mass")


def efficiency_load_over_air_exergy(result) -> float:
    """Load (shaft) work over the supply-air exergy in the window [-]:
    ∫(D_m p_u − T_fm) ω dt / ∫ q_regulator R T_a ln(p_set/p_atm) dt."""
    return _ratio(_quadrature_change(result, "load_work"), _quadrature_change(result, "supply_air_exergy"))


def efficiency_hydraulic_over_air_exergy(result) -> float:
    """Hydraulic work over the supply-air exergy in the window [-]:
    ∫ D_m p_u ω dt / ∫ q_regulator R T_a ln(p_set/p_atm) dt."""
    return _ratio(_quadrature_change(result, "hydraulic_work"), _quadrature_change(result, "supply_air_exergy"))


def _per_cycle(result, quadrature: str) -> float:
    n = len(window_cycles(result))
    return _quadrature_change(result, quadrature) / n if n else math.nan


def _ratio(a: float, b: float) -> float:
    return a / b if math.isfinite(a) and math.isfinite(b) and b != 0.0 else math.nan


def _mean(values) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def design_metrics(result) -> dict[str, float]:
    """Every metric of :data:`METRICS` for ``result``, as one flat row of floats (NaN where
    undefined: no complete cycle after the first, a zero mean for sharp points, ...).

    A result thinned to a coarse output step by :func:`alpc.simulation.simulate` brings its run at
    the metric step (``result.fine_samples``, :mod:`alpc.analysis.fine_samples`); the row is taken
    from that, so it does not depend on the output step."""
    fine = getattr(result, "fine_samples", None)
    if fine is not None and fine.applies_to(result):
        return fine.design_metrics()
    row = dict.fromkeys(METRIC_UNITS, math.nan)
    rev = reversals(result)
    counts = metrics.count_strokes_and_cycles(rev, float(result.t[-1]))
    cycles = window_cycles(result)
    row.update(strokes=float(counts.strokes), cycles=float(counts.cycles), metric_cycles=float(len(cycles)))
    if not cycles:
        return row
    row["cycle_period"] = _mean([b - a for a, b in cycles])
    for s in SIGNALS:
        whole = window_statistics(result, s.key)
        per_cycle = cycle_statistics(result, s.key)
        per_stroke = stroke_statistics(result, s.key)
        row.update({f"{s.key}_mean": whole["mean"], f"{s.key}_variance": whole["variance"],
                    f"{s.key}_min": whole["min"], f"{s.key}_max": whole["max"],
                    f"{s.key}_ripple": _mean(per_cycle["peak_to_peak"]),
                    f"{s.key}_cycle_mean": _mean(per_cycle["mean"]),
                    f"{s.key}_cycle_variance": _mean(per_cycle["variance"]),
                    f"{s.key}_stroke_mean": _mean(per_stroke["mean"]),
                    f"{s.key}_stroke_variance": _mean(per_stroke["variance"])})
    for key in SHARP_POINT_SIGNALS:
        try:
            row[f"{key}_sharp_points_per_cycle"] = _mean(sharp_points_per_cycle(result, key))
        except ValueError:  # zero window mean or a period too short for the width limit
            pass
    row["air_mass_per_cycle"] = air_mass_per_cycle(result)
    row["air_exergy_per_cycle"] = _per_cycle(result, "supply_air_exergy")
    row["hydraulic_work_per_cycle"] = _per_cycle(result, "hydraulic_work")
    row["load_work_per_cycle"] = _per_cycle(result, "load_work")
    row["efficiency_load_over_air_exergy"] = efficiency_load_over_air_exergy(result)
    row["efficiency_hydraulic_over_air_exergy"] = efficiency_hydraulic_over_air_exergy(result)
    return row
