"""The run summary (``summary.json``, :meth:`alpc.results.Result.summary`): the design metrics
of the averaging window under their documented summary keys, with counts and provenance.

It is built on :mod:`alpc.analysis.design_metrics`, so a run's summary and a sweep's row come
from one implementation.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from alpc.analysis import design_metrics as dm
from alpc.analysis import metrics

_key = dm.summary_key  # the summary's name of a metric (design_metrics.METRICS declares them)

# Scalar entries of the summary that are not design metrics: they cover the whole run, not the window.
WHOLE_RUN_KEYS = ("peak_pressure_whole_run_MPa", "air_mass_used_kg")


def summarize(result) -> dict[str, Any]:
    """The summary of ``result``: time-weighted means and population variances over the
    complete cycles after the first (MODEL.md 4), in display units, with counts and provenance.
    The statistics are :mod:`alpc.analysis.design_metrics`' (one implementation for runs and sweeps)."""
    rev = dm.reversals(result)
    counts = metrics.count_strokes_and_cycles(rev, float(result.t[-1])) if rev else None
    out: dict[str, Any] = {
        _key("strokes"): counts.strokes if counts else 0,
        _key("cycles"): counts.cycles if counts else 0,
        "reversal_times_s": [round(r, 6) for r in rev],
    }
    windows = dm.window_cycles(result)
    if windows:
        out["metric_window_s"] = [windows[0][0], windows[-1][1]]
        out[_key("metric_cycles")] = len(windows)
        out[_key("cycle_period")] = float(np.mean([b - a for a, b in windows]))
        for s in dm.SIGNALS:
            whole, per_cycle = dm.window_statistics(result, s.key), dm.cycle_statistics(result, s.key)
            out[_key(f"{s.key}_mean")] = whole["mean"]
            out[_key(f"{s.key}_variance")] = whole["variance"]
            out[f"cycle_means_{s.key}"] = per_cycle["mean"]
            out[f"cycle_variances_{s.key}"] = per_cycle["variance"]
        out[_key("pressure_max")] = dm.window_statistics(result, "pressure")["max"]
        out[_key("air_mass_per_cycle")] = dm.air_mass_per_cycle(result)
        out[_key("efficiency_load_over_air_exergy")] = dm.efficiency_load_over_air_exergy(result)
    else:
        out["note"] = (f"no complete working cycle after the first one: {len(rev)} valve reversals in "
                       f"{result.t[-1]:g} s; averages need at least 5 (simulate longer, e.g. --duration 30s)")
        for s in dm.SIGNALS:
            out[_key(f"{s.key}_mean")] = None
            out[_key(f"{s.key}_variance")] = None
        out[_key("pressure_max")] = None
        out[_key("cycle_period")] = None
    out["peak_pressure_whole_run_MPa"] = float(dm.signal(result, "pressure").max())
    out["air_mass_used_kg"] = result.quadratures["regulator_air_mass"]
    out["variance_units"] = {s.key: dm.METRIC_UNITS[f"{s.key}_variance"] for s in dm.SIGNALS}
    out["solver"] = dict(result.statistics)
    out["scenario"] = result.scenario.to_dict()
    out["parameter_set"] = result.parameters.name
    out["parameter_source"] = dict(result.parameters.source)
    out["parameters"] = result.parameters.to_dict()
    out["alpc_version"] = result.version
    return out
