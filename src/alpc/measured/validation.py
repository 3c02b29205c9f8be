"""Compare a simulation with measurements: the sensors' readings of the simulation
(:mod:`alpc.measured.sensors`) aligned in time with the record (:mod:`alpc.measured.alignment`),
fit metrics per signal (:mod:`alpc.measured.fit`) and per-cycle statistics side by side; the
report of a comparison is :mod:`alpc.measured.validation_report`.

Conventions: ``time_offset`` [s] = measured time - simulated time of the same event, so the model
is read at ``t_sim = t_meas - time_offset``. Errors are simulated - measured. Before the simulated
start the system is at rest: the model's signals hold their t = 0 values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from alpc.analysis import metrics
from alpc import simulation as _simulation
from alpc.errors import DataError
from alpc.measured.alignment import (Alignment, cycle_period, detect_stroke_events, disagreement,
                                    estimate_offset_events, estimate_offset_xcorr, search_half_width)
from alpc.measured.fit import fit_metrics
from alpc.measured.sensors import SensorModel, SimulatedSensors, unit_of
from alpc.results import display_unit

MAX_OUTPUT_STEP = 0.002  # [s] simulated output step cap: resolves the ~1 ms end-of-stroke transients well enough


def _cycle_table(t, y, events):
    try:
        return metrics.cycle_statistics(t, y, events, skip_cycles=1)
    except ValueError:
        return None


@dataclass
class SignalComparison:
    """One signal, measured and simulated at the measured times, in display units."""

    name: str
    unit: str
    measured: np.ndarray
    simulated: np.ndarray
    metrics: dict[str, float]
    measured_cycles: dict | None
    simulated_cycles: dict | None


@dataclass
class Comparison:
    """A measurement set against one simulation: alignment, per-signal comparisons, the result."""

    measurement: Any
    result: Any
    sensor: SensorModel
    alignment: Alignment
    time: np.ndarray
    signals: dict[str, SignalComparison]
    event_signal: str | None
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    alignment_check: dict = field(default_factory=dict)

    def metrics_table(self) -> list[dict[str, Any]]:
        rows = []
        for c in self.signals.values():
            rows.append({"signal": c.name, "unit": c.unit, **c.metrics,
                         "measured_mean": float(np.mean(c.measured)), "simulated_mean": float(np.mean(c.simulated))})
        return rows


def simulation_scenario(measurement, max_offset: float, centre: float | None = None, output_step=None, **kw):
    """A scenario whose duration covers the record for any offset within centre +- max_offset
    and whose output step matches the sampling (at most MAX_OUTPUT_STEP, for the lag and gate models)."""
    centre = measurement.time[0] if centre is None else centre
    duration = float(measurement.time[-1] - centre + max_offset + 0.5)
    step = output_step or min(measurement.sampling_step, MAX_OUTPUT_STEP)
    return _simulation.Scenario(duration=duration, output_step=duration / math.ceil(duration / step), **kw)


def compare(measurement, result, sensor: SensorModel | None = None, align: str = "xcorr",
            offset: float | None = None, max_offset: float = 2.0, names=None, rng=None) -> Comparison:
    """Compare ``measurement`` with simulation ``result``. ``align``: 'xcorr', 'reversals' or
    'none' (offset = the record's first time); a given ``offset`` [s] overrides it."""
    sensor = sensor or SensorModel()
    names = list(names or measurement.signals)
    missing = [n for n in names if n not in measurement.signals]
    if missing:
        raise DataError(f"{measurement.path} has no signal {', '.join(missing)}")
    sensors = SimulatedSensors(result, sensor)
    t_meas, gate = measurement.time, measurement.sampling_step
    measured = {n: measurement.signals[n] for n in names}

    def model_at(times):
        return sensors.at(times, names, smooth=True, gate=gate)

    event_signal = next((n for n in EVENT_SIGNALS if n in names), None)
    centre = float(t_meas[0])
    if align not in ("xcorr", "reversals", "none"):
        raise DataError(f"alignment {align!r} must be xcorr, reversals or none")
    warnings, check = [], {}
    if offset is not None:
        alignment = Alignment(float(offset), "given")
    elif align == "none":
        alignment = Alignment(centre, "none (record starts at the simulated start)")
    else:
        if align == "reversals" and event_signal is None:
            raise DataError("reversal alignment needs a flow, speed, pressure, torque or position signal")
        alignment, warnings, check = align_record(measurement, result, sensors, names, event_signal, max_offset,
                                                  prefer=align)
    simulated = sensors.at(t_meas - alignment.offset, names, smooth=False, gate=gate, rng=rng)

    notes = []
    events = {}
    if event_signal is not None:
        turning = event_signal == "piston_position"
        events["measured"] = detect_stroke_events(t_meas, measured[event_signal], turning)
        events["simulated"] = detect_stroke_events(t_meas, model_at(t_meas - alignment.offset)[event_signal], turning)
    comparisons = {}
    for n in names:
        unit, factor = display_unit(n, unit_of(n))
        ym, ys = measured[n] * factor, simulated[n] * factor
        mc = _cycle_table(t_meas, ym, events["measured"]) if events else None
        sc = _cycle_table(t_meas, ys, events["simulated"]) if events else None
        comparisons[n] = SignalComparison(n, unit, ym, ys, fit_metrics(ym, ys), mc, sc)
    if events and (comparisons[names[0]].measured_cycles is None or comparisons[names[0]].simulated_cycles is None):
        notes.append(f"per-cycle statistics need >= 5 stroke events in {event_signal} (found "
                     f"{len(events['measured'])} measured, {len(events['simulated'])} simulated): record longer")
    return Comparison(measurement, result, sensor, alignment, t_meas, comparisons, event_signal, notes, warnings,
                      check)


EVENT_SIGNALS = ("piston_position", "motor_flow", "motor_speed", "delivery_pressure", "output_torque")


def align_record(measurement, result, sensors, names, event_signal, max_offset: float, prefer: str = "xcorr"):
    """The time offset of ``measurement`` against ``result`` by cross-correlation and by stroke
    reversals, both searched among physical lags only: within the record's start +- max_offset,
    and at most a quarter of the measured cycle (:func:`~alpc.measured.alignment.search_half_width`).

    Returns (the ``prefer`` method's alignment, warnings, a record of both numbers). The two are
    cross-checked: when they differ by more than 5 % of the measured cycle, a warning gives both.
    With ``prefer='reversals'`` a failed event pairing is an error; otherwise it is a note in the
    record and the cross-correlation stands alone."""
    t_meas, gate = measurement.time, measurement.sampling_step
    centre = float(t_meas[0])
    measured = {n: measurement.signals[n] for n in names}
    turning = event_signal == "piston_position"
    measured_events = detect_stroke_events(t_meas, measured[event_signal], turning) if event_signal else np.array([])
    cycle = cycle_period(measured_events)
    half, why = search_half_width(max_offset, cycle)

    def model_at(times):
        return sensors.at(times, names, smooth=True, gate=gate, aperture=gate)

    xcorr = estimate_offset_xcorr(t_meas, measured, model_at, centre, half)
    reversals, failure = None, None
    if event_signal is not None:
        sim_times = result.t[result.t <= t_meas[-1] - centre + half]
        simulated_events = detect_stroke_events(sim_times, model_at(sim_times)[event_signal], turning)
        try:
            reversals = estimate_offset_events(measured_events, simulated_events, centre, half)
        except DataError as exc:
            if prefer == "reversals":
                raise
            failure = str(exc)
    chosen = reversals if prefer == "reversals" else xcorr
    chosen = Alignment(chosen.offset, chosen.method, chosen.score,
                       "; ".join(filter(None, [chosen.detail, f"searched {centre:g} +- {half:.3g} s ({why})"])))
    warnings = []
    if reversals is not None:
        message = disagreement(xcorr, reversals, cycle)
        if message:
            warnings.append(message)
    check = {"xcorr_s": xcorr.offset, "reversals_s": None if reversals is None else reversals.offset,
             "reversals_detail": failure if reversals is None else reversals.detail,
             "measured_cycle_s": cycle, "search_centre_s": centre, "search_half_width_s": half,
             "search_limit": why, "agree": not warnings}
    return chosen, warnings, check


def validation_scenario(measurement, offset: float | None = None, max_offset: float = 2.0):
    """The scenario :func:`validate` simulates: the record, and ``max_offset`` either side of it
    when the offset is searched."""
    centre = float(measurement.time[0]) if offset is None else float(offset)
    return simulation_scenario(measurement, 0.0 if offset is not None else max_offset, centre)


def validate(measurement, parameters, sensor: SensorModel | None = None, align: str = "xcorr",
             offset: float | None = None, max_offset: float = 2.0, names=None, on_progress=None) -> Comparison:
    """Simulate ``parameters`` over the record of ``measurement`` and :func:`compare` them;
    ``on_progress(t)``: the simulation's progress hook (simulated time [s])."""
    result = _simulation.simulate(parameters, validation_scenario(measurement, offset, max_offset),
                                  on_progress=on_progress)
    return compare(measurement, result, sensor, align, offset, max_offset, names)
