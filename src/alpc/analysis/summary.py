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

_SUMMARY_TAGS = {"torque": "Nm", "speed": "rpm", "flow": "lpm", "pressure": "MPa"}  # mean_torque_Nm, ...


def summarize(result) -> dict[str, Any]:
    """The summary of ``result``: time-weighted means and population variances over the
    complete cycles after the first (docs/theory/outputs_and_metrics.md#metrics), in display units, with counts and provenance.
    The statistics are :mod:`alpc.analysis.design_metrics`' (one implementation for runs and sweeps)."""
    rev = dm.reversals(result)
    counts = metrics.count_strokes_and_cycles(rev, float(result.t[-1])) if rev else None
    out: dict[str, Any] = {
        "strokes": counts.strokes if counts else 0,
        "cycles": counts.cycles if counts else 0,
        "reversal_times_s": [round(r, 6) for r in rev],
    }
    windows = dm.window_cycles(result)
    if windows:
        out["metric_window_s"] = [windows[0][0], windows[-1][1]]
        out["metric_cycles"] = len(windows)
        out["cycle_period_s"] = float(np.mean([b - a for a, b in windows]))
        for s in dm.SIGNALS:
            whole, per_cycle = dm.window_statistics(result, s.key), dm.cycle_statistics(result, s.key)
            out[f"mean_{s.key}_{_SUMMARY_TAGS[s.key]}"] = whole["mean"]
            out[f"variance_{s.key}"] = whole["variance"]
            out[f"cycle_means_{s.key}"] = per_cycle["mean"]
            out[f"cycle_variances_{s.key}"] = per_cycle["variance"]
        out["peak_pressure_MPa"] = dm.window_statistics(result, "pressure")["max"]
        out["air_mass_per_cycle_kg"] = dm.air_mass_per_cycle(result)
        out["efficiency_shaft_over_air_exergy"] = dm.efficiency_load_over_air_exergy(result)
    else:
        out["note"] = (f"no complete working cycle after the first one: {len(rev)} valve reversals in "
                       f"{result.t[-1]:g} s; averages need at least 5 (simulate longer, e.g. --duration 30s)")
        for key, tag in _SUMMARY_TAGS.items():
            out[f"mean_{key}_{tag}"] = None
            out[f"variance_{key}"] = None
        out["peak_pressure_MPa"] = None
        out["cycle_period_s"] = None
    out["peak_pressure_whole_run_MPa"] = float(result.signals["delivery_pressure"].max() * 1e-6)
    out["air_mass_used_kg"] = result.quadratures["regulator_air_mass"]
    out["variance_units"] = {"torque": "(N*m)^2", "speed": "(r/min)^2", "flow": "(L/min)^2",
                             "pressure": "MPa^2"}
    out["solver"] = dict(result.statistics)
    out["scenario"] = result.scenario.to_dict()
    out["parameter_set"] = result.parameters.name
    out["parameter_source"] = dict(result.parameters.source)
    out["parameters"] = result.parameters.to_dict()
    out["alpc_version"] = result.version
    return out
