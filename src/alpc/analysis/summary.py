"""The run summary (``summary.json``, :meth:`alpc.results.Result.summary`): the design metrics
of the averaging window under their documented summary keys, with counts and provenance.

It is built on :mod:`alpc.analysis.design_metrics`, so a run's summary and a sweep's row come
from one implementation.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from alpc.analysis import design_metrics as dm
from alpc.analysis import metrics

_key = dm.summary_key  # the summary's name of a metric (design_metrics.METRICS declares them)

# Scalar entries of the summary that are not design metrics: they cover the whole run, not the window.
WHOLE_RUN_KEYS = ("peak_pressure_whole_run_MPa", "air_mass_used_kg")


MIN_REVERSALS = 5  # the first complete cycle is start-up, then at least one more: 5 reversals


def no_cycle_note(result, rev) -> tuple[str, dict[str, Any] | None]:
    """Why a run has no averaging window, and the stall figures [MPa gauge] when the motor did
    not break away or stopped.

    The load needs the delivery pressure (T_L + T_sm + G theta) / D_m (load torque, motor breakout
    and the load spring where the shaft stands, over the displacement per radian); when the run's
    delivery pressure never reached (T_L + T_sm) / D_m the motor did not break away, and
    simulating longer cannot help."""
    from alpc.model.derived import derived_quantities

    duration = float(result.t[-1])
    head = (f"no complete working cycle after the first one: {len(rev)} valve reversal{'' if len(rev) == 1 else 's'} "
            f"in {duration:g} s")
    d = derived_quantities(result.parameters)
    pset = result.parameters
    reached = float(result.signals["delivery_pressure"].max())
    speed = result.signals["motor_speed"]
    # a load spring (G theta) adds to the torque the motor must overcome where it stands at the end
    spring = pset["load.stiffness"] * abs(float(result.signals["motor_angle"][-1]))
    need = d["breakout_pressure"] + spring / d["D_m"]
    stall = {"delivery_pressure_reached_MPa": reached * 1e-6, "load_needs_MPa": need * 1e-6,
             "static_limit_MPa": d["stall_pressure"] * 1e-6}
    spring_text = f" + spring {spring:.3g} N*m" if spring > 1e-3 else ""
    needs = (f"the load needs {need * 1e-6:.3g} MPa ((load torque "
             f"{pset.quantity_text('load.external_torque')} + breakout {pset.quantity_text('motor.breakout_torque')}"
             f"{spring_text}) / displacement {pset.quantity_text('motor.displacement')}); the convertor delivers "
             f"at most about {d['stall_pressure'] * 1e-6:.3g} MPa at rest (supply pressure x area ratio less friction)")
    if reached < d["breakout_pressure"]:
        stall["state"] = "did not break away"
        return (f"{head}: the motor did not break away: the delivery pressure reached {reached * 1e-6:.3g} MPa "
                f"gauge, {needs}; lower the load or raise the supply pressure or area ratio", stall)
    if speed.max() > 0 and speed[-1] < 0.01 * speed.max() and len(rev) < 2:
        stall["state"] = "stopped"
        stopped = float(result.t[np.flatnonzero(speed >= 0.01 * speed.max())[-1]])
        return (f"{head}: the motor broke away but stopped at t = {stopped:.3g} s: the delivery pressure "
                f"reached {reached * 1e-6:.3g} MPa gauge, {needs}; lower the load or raise the supply "
                f"pressure or area ratio", stall)
    # still working, only slowly: how long would MIN_REVERSALS take at the pace seen so far
    pace = (rev[-1] / len(rev)) if rev else duration
    longer = max(2.0 * duration, 1.2 * pace * (MIN_REVERSALS + 1))
    return (f"{head}; averages need at least {MIN_REVERSALS} (simulate longer, e.g. --duration {math.ceil(longer):d}s)",
            None)


def summarize(result) -> dict[str, Any]:
    """The summary of ``result``: time-weighted means and population variances over the
    complete cycles after the first (docs/theory/outputs_and_metrics.md#metrics), in display units, with counts and provenance.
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
        out["note"], stall = no_cycle_note(result, rev)
        if stall:
            out["stall"] = stall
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
    out["parameter_set"] = result.parameters.label  # "paper + 2 changes" when changed
    out["changed_parameters"] = {n: result.parameters.quantity_text(n) for n in result.parameters.changes}
    out["parameter_source"] = dict(result.parameters.source)
    out["parameters"] = result.parameters.to_dict()
    # what the "auto" entries of "parameters" came to in this run, in their display units
    out["auto_parameters"] = result.parameters.auto_values()
    out["alpc_version"] = result.version
    return out
