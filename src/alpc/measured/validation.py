"""Compare a simulation with measurements: sensor effects, time alignment, fit metrics, per-cycle
statistics side by side, overlay figures (the paper's Figures 5-6) and a Markdown/HTML report.

Conventions: ``time_offset`` [s] = measured time - simulated time of the same event, so the model
is read at ``t_sim = t_meas - time_offset``. Errors are simulated - measured. Before the simulated
start the system is at rest: the model's signals hold their t = 0 values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping
from pathlib import Path

import numpy as np

from scipy.signal import find_peaks, lfilter

from alpc.analysis import metrics
from alpc import simulation as _simulation
from alpc.errors import DataError
from alpc.io.report import figure_png, write_report
from alpc.results import display_unit

FLOW_SIGNALS_UNIT = "m^3/s"
MAX_OUTPUT_STEP = 0.002  # [s] simulated output step cap: resolves the ~1 ms end-of-stroke transients well enough
FIGURE_OF = {"motor_flow": "Figure 5 (flow)", "motor_speed": "Figure 6 (rotate speed)"}


# ------------------------------------------------------------------------------------- sensors


@dataclass(frozen=True)
class SensorModel:
    """Sensor effects applied to simulated signals before they are compared with measurements.

    ``encoder_pulses`` [1/rev] and ``encoder_gate`` [s]: the speed is the count of encoder pulses
    in the gate before each sample, so it is a gate average quantised to 2*pi/(pulses*gate) rad/s.
    ``flow_time_constant`` [s]: first-order lag of the flow sensor(s) (0: ideal).
    ``pressure_time_constant`` [s]: first-order lag of the pressure (and torque) sensors: the
    transducer and the acquisition's anti-alias filter.
    ``noise``: signal name -> standard deviation of added white Gaussian noise [SI unit].
    ``seed`` makes noise and the encoder's initial phase repeatable.
    """

    encoder_pulses: int | None = None
    encoder_gate: float | None = None
    flow_time_constant: float = 0.0
    pressure_time_constant: float = 0.0
    noise: Mapping[str, float] = field(default_factory=dict)
    seed: int | None = 0

    def __post_init__(self):
        if self.encoder_pulses is not None and (not isinstance(self.encoder_pulses, int) or self.encoder_pulses < 1):
            raise DataError(f"encoder pulses = {self.encoder_pulses!r} must be a whole number >= 1 per revolution")
        if self.encoder_gate is not None and not (math.isfinite(self.encoder_gate) and self.encoder_gate > 0):
            raise DataError(f"encoder gate = {self.encoder_gate!r} s must be > 0")
        if self.encoder_gate is not None and self.encoder_pulses is None:
            raise DataError("an encoder gate needs the encoder pulses per revolution too")
        for label, value in (("flow", self.flow_time_constant), ("pressure", self.pressure_time_constant)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise DataError(f"{label} sensor time constant = {value!r} s must be >= 0")
        for name, std in self.noise.items():
            if not (math.isfinite(std) and std >= 0):
                raise DataError(f"noise of {name} = {std!r} must be >= 0")

    def describe(self) -> str:
        parts = []
        if self.encoder_pulses:
            gate = f"{self.encoder_gate * 1e3:g} ms gate" if self.encoder_gate else "gate = sample step"
            parts.append(f"speed encoder {self.encoder_pulses} pulses/rev, {gate}")
        if self.flow_time_constant:
            parts.append(f"flow sensor lag {self.flow_time_constant * 1e3:g} ms")
        if self.pressure_time_constant:
            parts.append(f"pressure/torque sensor lag {self.pressure_time_constant * 1e3:g} ms")
        for name, std in self.noise.items():
            unit, factor = display_unit(name, _unit_of(name))
            parts.append(f"noise on {name} {std * factor:.3g} {unit} (std)")
        return "; ".join(parts) or "ideal sensors"


def _unit_of(name: str) -> str:
    from alpc.measured.records import MEASURABLE

    return MEASURABLE.get(name, "")


def first_order_lag(t, u, time_constant: float) -> np.ndarray:
    """Output [unit of u] of a first-order lag tau*dy/dt = u - y on a uniform grid ``t`` [s],
    exact for an input that is linear between samples, starting at rest (y(t0) = u(t0))."""
    u = np.asarray(u, dtype=float)
    if time_constant <= 0.0 or u.size < 2:
        return u.copy()
    h = float(t[1] - t[0])
    a = math.exp(-h / time_constant)
    c = time_constant / h * (1.0 - a)
    y, _ = lfilter([1.0 - c, c - a], [1.0, -a], u, zi=[a * u[0]])
    return y


class SimulatedSensors:
    """What the sensors of :class:`SensorModel` would read from simulation ``result``, at any
    times [s] of the simulated clock (:meth:`at`)."""

    def __init__(self, result, sensor: SensorModel):
        self.result, self.sensor = result, sensor
        self.t = result.t
        self._lagged: dict[str, np.ndarray] = {}
        speed = result.signals["motor_speed"]
        self._angle = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(self.t))])
        self._phase = np.random.default_rng(sensor.seed).random()

    def _grid(self, name):
        if name not in self._lagged:
            values, unit = self.result[name], self.result.units[name]
            tau = {FLOW_SIGNALS_UNIT: self.sensor.flow_time_constant, "Pa": self.sensor.pressure_time_constant,
                   "N*m": self.sensor.pressure_time_constant}.get(unit, 0.0)
            if tau > 0:
                values = first_order_lag(self.t, values, tau)
            self._lagged[name] = values
        return self._lagged[name]

    def at(self, times, names, smooth: bool = False, gate: float | None = None, rng=None) -> dict[str, np.ndarray]:
        """Sensor readings [SI] of ``names`` at simulated ``times``. ``smooth`` leaves out the
        random parts (quantisation, noise) and keeps the gate average and lag: what a
        least-squares fit should match. ``gate`` [s] is used when the sensor model has none."""
        times = np.asarray(times, dtype=float)
        out = {}
        for name in names:
            if name == "motor_speed" and self.sensor.encoder_pulses:
                out[name] = self._encoder(times, self.sensor.encoder_gate or gate, smooth)
            else:
                out[name] = np.interp(times, self.t, self._grid(name))
            std = self.sensor.noise.get(name, 0.0)
            if std and not smooth:
                rng = rng if rng is not None else np.random.default_rng(self.sensor.seed)
                out[name] = out[name] + rng.normal(0.0, std, times.size)
        return out

    def _encoder(self, times, gate, smooth):
        if gate is None or gate <= 0:
            raise DataError("the encoder model needs a gate time (give --encoder-gate)")
        start, end = np.interp(times - gate, self.t, self._angle), np.interp(times, self.t, self._angle)
        if smooth:
            return (end - start) / gate
        per_pulse = 2.0 * math.pi / self.sensor.encoder_pulses
        counts = np.floor(end / per_pulse + self._phase) - np.floor(start / per_pulse + self._phase)
        return counts * per_pulse / gate


# ------------------------------------------------------------------------------------ alignment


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


def estimate_offset_events(measured_events, simulated_events, centre: float, max_offset: float) -> Alignment:
    """Offset [s] that best pairs measured and simulated stroke events: among the candidate
    differences within centre +- max_offset, the median of the matched differences that
    matches most events with the smallest spread."""
    me, se = np.asarray(measured_events), np.asarray(simulated_events)
    if me.size < 2 or se.size < 2:
        raise DataError(f"reversal alignment found {me.size} measured and {se.size} simulated stroke events; "
                        f"need at least 2 of each (use --align xcorr)")
    best = None
    for candidate in (me[:, None] - se[None, :]).ravel():
        if abs(candidate - centre) > max_offset:
            continue
        gaps = me[:, None] - (se[None, :] + candidate)
        nearest = np.abs(gaps).min(axis=1)
        tolerance = 0.25 * float(np.median(np.diff(se)))
        matched = nearest < tolerance
        diffs = gaps[np.arange(me.size), np.abs(gaps).argmin(axis=1)][matched] + candidate
        key = (-int(matched.sum()), float(np.median(np.abs(diffs - np.median(diffs)))))
        if best is None or key < best[0]:
            best = (key, float(np.median(diffs)), int(matched.sum()))
    if best is None:
        raise DataError(f"no stroke events pair within +-{max_offset:g} s; widen --max-offset or use --align xcorr")
    return Alignment(best[1], "stroke reversals", None, f"{best[2]} of {me.size} measured events matched")


# -------------------------------------------------------------------------------------- metrics


def fit_metrics(measured, simulated) -> dict[str, float]:
    """Agreement of ``simulated`` with ``measured`` sample by sample [unit of the signal]:
    RMSE, NRMSE (RMSE / measured max-min range, dimensionless), R² (1 - SS_res/SS_tot about the
    measured mean) and mean error (simulated - measured, the bias)."""
    y, s = np.asarray(measured, dtype=float), np.asarray(simulated, dtype=float)
    if y.shape != s.shape or y.size < 2:
        raise ValueError(f"need two equal-length signals with >= 2 samples, got {y.shape} and {s.shape}")
    e = s - y
    rmse = float(np.sqrt(np.mean(e * e)))
    spread = float(y.max() - y.min())
    total = float(np.sum((y - y.mean()) ** 2))
    return {"rmse": rmse, "nrmse": rmse / spread if spread > 0 else math.nan,
            "r2": 1.0 - float(np.sum(e * e)) / total if total > 0 else math.nan, "mean_error": float(e.mean())}


def _cycle_table(t, y, events):
    try:
        return metrics.cycle_statistics(t, y, events, skip_cycles=1)
    except ValueError:
        return None


# ----------------------------------------------------------------------------------- comparison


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

    event_signal = next((n for n in ("piston_position", "motor_flow", "motor_speed", "delivery_pressure",
                                     "output_torque") if n in names), None)
    centre = float(t_meas[0])
    if offset is not None:
        alignment = Alignment(float(offset), "given")
    elif align == "none":
        alignment = Alignment(centre, "none (record starts at the simulated start)")
    elif align == "xcorr":
        alignment = estimate_offset_xcorr(t_meas, measured, model_at, centre, max_offset)
    elif align == "reversals":
        if event_signal is None:
            raise DataError("reversal alignment needs a flow, speed, pressure, torque or position signal")
        turning = event_signal == "piston_position"
        sim_times = result.t[result.t <= t_meas[-1] - centre + max_offset]
        me = detect_stroke_events(t_meas, measured[event_signal], turning)
        se = detect_stroke_events(sim_times, model_at(sim_times)[event_signal], turning)
        alignment = estimate_offset_events(me, se, centre, max_offset)
    else:
        raise DataError(f"alignment {align!r} must be xcorr, reversals or none")
    simulated = sensors.at(t_meas - alignment.offset, names, smooth=False, gate=gate, rng=rng)

    notes = []
    events = {}
    if event_signal is not None:
        turning = event_signal == "piston_position"
        events["measured"] = detect_stroke_events(t_meas, measured[event_signal], turning)
        events["simulated"] = detect_stroke_events(t_meas, model_at(t_meas - alignment.offset)[event_signal], turning)
    comparisons = {}
    for n in names:
        unit, factor = display_unit(n, _unit_of(n))
        ym, ys = measured[n] * factor, simulated[n] * factor
        mc = _cycle_table(t_meas, ym, events["measured"]) if events else None
        sc = _cycle_table(t_meas, ys, events["simulated"]) if events else None
        comparisons[n] = SignalComparison(n, unit, ym, ys, fit_metrics(ym, ys), mc, sc)
    if events and (comparisons[names[0]].measured_cycles is None or comparisons[names[0]].simulated_cycles is None):
        notes.append(f"per-cycle statistics need >= 5 stroke events in {event_signal} (found "
                     f"{len(events['measured'])} measured, {len(events['simulated'])} simulated): record longer")
    return Comparison(measurement, result, sensor, alignment, t_meas, comparisons, event_signal, notes)


def validate(measurement, parameters, sensor: SensorModel | None = None, align: str = "xcorr",
             offset: float | None = None, max_offset: float = 2.0, names=None) -> Comparison:
    """Simulate ``parameters`` over the record of ``measurement`` and :func:`compare` them."""
    centre = float(measurement.time[0]) if offset is None else float(offset)
    scenario = simulation_scenario(measurement, 0.0 if offset is not None else max_offset, centre)
    result = _simulation.simulate(parameters, scenario)
    return compare(measurement, result, sensor, align, offset, max_offset, names)


# --------------------------------------------------------------------------------------- report


def readable(name: str) -> str:
    """``"motor_speed"`` -> ``"motor speed"``: a signal name as an axis label."""
    return name.replace("_", " ")


def plot_overlay(time, traces: Mapping[str, np.ndarray], name: str, unit: str, path=None, title=None):
    """Measured and simulated traces of one signal over time, a residual panel below (the
    paper's Figures 5-6 style). ``traces``: label -> values; the first is the measurement, drawn
    last and thinner so that a close fit never hides it."""
    from alpc.io.figures import pyplot as _pyplot

    plt = _pyplot()
    fig, (ax, ax_r) = plt.subplots(2, 1, figsize=(10, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    labels = list(traces)
    reference = traces[labels[0]]
    styles = [dict(color="black", lw=0.6, zorder=3), dict(color="tab:blue", lw=1.6, zorder=2),
              dict(color="tab:orange", lw=1.0, ls="--", zorder=1)]
    for label, style in zip(labels, styles):
        ax.plot(time, traces[label], label=label, **style)
        if label != labels[0]:
            ax_r.plot(time, traces[label] - reference, label=f"{label} - {labels[0]}", **style)
    ax.set_ylabel(f"{readable(name)} [{unit}]")
    ax_r.set_ylabel(f"error [{unit}]")
    ax_r.set_xlabel("measured time [s]")
    for a in (ax, ax_r):
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"{readable(name)}: measured and simulated", fontsize=10)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
        plt.close(fig)
    return fig


def comparison_blocks(comparison: Comparison, figures: bool = True, heading: str = "Validation") -> list:
    """The report of a :class:`Comparison` as blocks for :mod:`alpc.io.report`."""
    m, r = comparison.measurement, comparison.result
    blocks = [("h1", f"{heading}: {r.parameters.label} against {Path(m.path).name}"),
              ("p", f"Data: {m.describe()}; sha256 {m.sha256}."),
              ("p", f"Model: parameter set '{r.parameters.label}', alpc {r.version}; simulated "
                    f"{r.scenario.duration:g} s at {r.scenario.output_step * 1e3:.3g} ms output step."),
              ("p", f"Sensor model: {comparison.sensor.describe()}."),
              ("p", f"Alignment: time offset (measured - simulated) {comparison.alignment.offset:.4f} s by "
                    f"{comparison.alignment.method}{'; ' + comparison.alignment.detail if comparison.alignment.detail else ''}."),
              ("h2", "Fit metrics (simulated - measured)"),
              ("table", ["signal", "unit", "RMSE", "NRMSE (of range)", "R²", "mean error", "measured mean",
                         "simulated mean"],
               [[row["signal"], row["unit"], row["rmse"], row["nrmse"], row["r2"], row["mean_error"],
                 row["measured_mean"], row["simulated_mean"]] for row in comparison.metrics_table()])]
    blocks += cycle_blocks(comparison)
    for note in comparison.notes:
        blocks.append(("warn", note))
    if figures:
        for name, c in comparison.signals.items():
            fig = plot_overlay(comparison.time, {"measured": c.measured, "simulated": c.simulated}, name, c.unit,
                               title=f"{readable(name)}: measured and simulated" +
                                     (f" (cf. the paper's {FIGURE_OF[name]})" if name in FIGURE_OF else ""))
            blocks.append(("img", f"figure_{name}.png", f"{name}: measured vs simulated", figure_png(fig)))
    return blocks


def cycle_blocks(comparison: Comparison) -> list:
    """Per-cycle averages and variances side by side (cycles from the stroke events)."""
    rows = []
    for c in comparison.signals.values():
        if c.measured_cycles is None or c.simulated_cycles is None:
            continue
        mc, sc = c.measured_cycles, c.simulated_cycles
        for k in range(max(mc["n_cycles"], sc["n_cycles"])):
            def pick(stats, key):
                return stats[key][k] if k < stats["n_cycles"] else None
            rows.append([c.name, c.unit, k + 1, pick(mc, "cycle_means"), pick(sc, "cycle_means"),
                         pick(mc, "cycle_variances"), pick(sc, "cycle_variances")])
        rows.append([c.name, c.unit, "all", mc["mean"], sc["mean"], mc["variance"], sc["variance"]])
    if not rows:
        return []
    c0 = next(c for c in comparison.signals.values() if c.measured_cycles and c.simulated_cycles)
    period = [float(np.mean([b - a for a, b in s["cycle_windows"]])) for s in (c0.measured_cycles, c0.simulated_cycles)]
    return [("h2", "Per-cycle averages and variances (measured | simulated)"),
            ("p", f"Cycles run from one stroke event (dip of {comparison.event_signal}) to the second next; the "
                  f"first cycle is skipped (start-up). Cycle period: measured {period[0]:.4g} s, simulated "
                  f"{period[1]:.4g} s. Variances are time-weighted, in the unit squared."),
            ("table", ["signal", "unit", "cycle", "mean measured", "mean simulated", "variance measured",
                       "variance simulated"], rows)]


def comparison_record(comparison: Comparison) -> dict:
    """JSON-ready metrics, alignment and cycle statistics of a comparison."""
    out = {"data_file": comparison.measurement.path, "data_sha256": comparison.measurement.sha256,
           "parameter_set": comparison.result.parameters.label, "alpc_version": comparison.result.version,
           "sensor_model": comparison.sensor.describe(),
           "alignment": {"time_offset_s": comparison.alignment.offset, "method": comparison.alignment.method,
                         "score": comparison.alignment.score, "detail": comparison.alignment.detail},
           "signals": {}, "notes": comparison.notes}
    for name, c in comparison.signals.items():
        entry = {"unit": c.unit, **c.metrics}
        for side, stats in (("measured", c.measured_cycles), ("simulated", c.simulated_cycles)):
            if stats is not None:
                entry[f"{side}_cycles"] = {k: stats[k] for k in ("cycle_means", "cycle_variances", "mean", "variance",
                                                                 "n_cycles", "cycle_windows")}
        out["signals"][name] = entry
    return out


def write_comparison(comparison: Comparison, folder, figures: bool = True) -> list:
    """report.md, report.html, metrics.json, aligned.csv and figure_<signal>.png into ``folder``."""
    import pandas as pd

    from alpc.io.outputs import write_json

    written = write_report(comparison_blocks(comparison, figures), folder, "report",
                           f"alpc validation: {comparison.result.parameters.label} against "
                           f"{Path(comparison.measurement.path).name}")
    write_json(folder / "metrics.json", comparison_record(comparison))
    columns = {"time [s]": comparison.time}
    for name, c in comparison.signals.items():
        columns[f"measured_{name} [{c.unit}]"] = c.measured
        columns[f"simulated_{name} [{c.unit}]"] = c.simulated
    pd.DataFrame(columns).to_csv(folder / "aligned.csv", index=False)
    return written + [folder / "metrics.json", folder / "aligned.csv"]
