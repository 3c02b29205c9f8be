"""Calibrate model parameters to measured signals by weighted least squares.

The fit is :func:`scipy.optimize.least_squares` (trust-region reflective, box bounds), in
parameters scaled by their start values. Residuals are (simulated - measured) / (scale of the
measured signal * sqrt(samples)), so each signal weighs by its relative misfit whatever its unit
and sampling. Both signals are first smoothed by the same Gaussian kernel (``smoothing``, 20 ms):
the end-of-stroke transients last about 1 ms, so without it a sample's residual jumps whenever a
transient crosses it and the objective becomes too rough for finite-difference Jacobians.

Standard errors come from a central-difference Jacobian J of the smoothed residuals at the
optimum and the sandwich cov = (J^T J)^-1 (sum_k s_k^2 J_k^T F F^T J_k) (J^T J)^-1, with F the
smoothing, J_k the rows of signal k and s_k^2 the variance of its unsmoothed residuals (with
F = I and one signal this is the usual s^2 (J^T J)^-1).
The time offset between the record and the simulation is fitted alongside (a nuisance
parameter) unless it is given.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import difflib
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from alpc.version import __version__
from alpc import simulation as _simulation
from alpc.measured import validation
from alpc.measured.sensors import SensorModel, SimulatedSensors
from alpc.errors import DataError, ParameterError
from alpc.parameters import SPECS_BY_NAME, ParameterSet
from alpc.parameters.units import from_si, to_si

DEFAULT_WINDOW = 3.0  # default bounds start/3 .. 3*start
SENSOR_PARAMETERS = {"sensor.flow_time_constant": ("flow_time_constant", "ms")}
OFFSET = "time_offset"
RELATIVE_SE_LIMIT, CORRELATION_LIMIT = 0.5, 0.95
DIFF_STEP = 1e-3
DEFAULT_SMOOTHING = 0.02  # [s]
POOR_FIT_R2 = 0.9
RESTARTS = 3
FIT_TOLERANCE = 1e-6  # rtol and atol of the simulations in the fit
JACOBIAN = "2-point"


@dataclass(frozen=True)
class FreeParameter:
    """A fitted parameter: name, start value and bounds [SI], display unit."""

    name: str
    start: float
    low: float
    high: float
    unit: str

    def show(self, value: float, digits: int = 6) -> str:
        """``value`` [SI] in the display unit, to ``digits`` significant digits."""
        spec = SPECS_BY_NAME.get(self.name)
        if spec is not None:
            return f"{from_si(value, spec):.{digits}g} {spec.display_unit}".strip()
        return f"{value * 1e3:.{digits}g} ms"


def _parse_value(name: str, text: str, origin: str) -> float:
    spec = SPECS_BY_NAME.get(name)
    if spec is not None:
        return to_si(text, spec, origin)
    from alpc.parameters.units import parse_quantity

    try:
        quantity = parse_quantity(text.strip())  # one number and its unit: no arithmetic reaches pint
        return float(quantity.to("s").magnitude)
    except Exception:
        raise ParameterError(f"{name} = {text!r} must be a time such as 50 ms ({origin})") from None


def parse_bounds(name: str, text: str) -> tuple[float, float]:
    """``'50:200 N'``, ``'50N:200N'`` or ``'0.5 ms:80 ms'`` -> (low, high) in SI."""
    low_text, sep, high_text = text.partition(":")
    if not sep or not low_text.strip() or not high_text.strip():
        raise ParameterError(f"--bounds {name}={text!r} must look like {name}=LOW:HIGH with units, e.g. 50:200 N")
    low_text, high_text = low_text.strip(), high_text.strip()
    try:
        float(low_text)  # a bare number takes the unit written after the high value
        unit = high_text.lstrip("0123456789.+-eE ")
        if unit:
            low_text = f"{low_text} {unit}"
    except ValueError:
        pass
    origin = f"--bounds {name}"
    return _parse_value(name, low_text, origin), _parse_value(name, high_text, origin)


def _unknown(name: str) -> ParameterError:
    choices = list(SPECS_BY_NAME) + list(SENSOR_PARAMETERS)
    close = difflib.get_close_matches(name, choices, n=3, cutoff=0.6)
    if not close:
        tail = name.rsplit(".", 1)[-1]
        close = [n for n in choices if n.rsplit(".", 1)[-1] == tail][:3]
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return ParameterError(f"--free: unknown parameter {name!r}{hint}")


def resolve_free_parameters(parameters: ParameterSet, names, bounds: Mapping[str, str] | None = None,
                            starts: Mapping[str, str] | None = None, sensor=None) -> list[FreeParameter]:
    """Check the free parameters and give each a start value and bounds (SI).

    Default bounds: start/3 .. 3*start (3*start .. start/3 if negative), intersected with the
    parameter's allowed range, and narrowed so every corner of the box is a valid set (for
    example friction.coulomb <= friction.static). ``bounds``/``starts``: name -> text with units.
    """
    bounds, starts = dict(bounds or {}), dict(starts or {})
    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise ParameterError("--free needs at least one parameter name")
    for label, given in (("--bounds", bounds), ("--start", starts)):
        for name in given:
            if name not in names:
                raise ParameterError(f"{label} {name}: not among the free parameters ({', '.join(names)})")
    if len(set(names)) != len(names):
        raise ParameterError(f"--free lists a parameter twice: {', '.join(names)}")
    free = []
    for name in names:
        spec = SPECS_BY_NAME.get(name)
        if spec is None and name not in SENSOR_PARAMETERS:
            raise _unknown(name)
        if spec is not None and spec.kind not in ("float", "float_or_auto"):
            raise ParameterError(f"--free {name}: a {spec.kind} parameter cannot be fitted")
        if name in starts:
            start = _parse_value(name, starts[name], f"--start {name}")
        elif spec is not None:
            start = parameters[name]
            if start == "auto":
                raise ParameterError(f"--free {name} = {parameters.quantity_text(name)} in set {parameters.name!r} "
                                     f"must have a start to be fitted; give --start {name}=VALUE")
        else:
            start = getattr(sensor or SensorModel(), SENSOR_PARAMETERS[name][0])
        if name in bounds:
            low, high = parse_bounds(name, bounds[name])
            given = True
        elif start == 0.0:
            raise ParameterError(f"--free {name} starts at 0, so it has no default bounds (start/3..3*start); "
                                 f"give --bounds {name}=LOW:HIGH")
        else:
            low, high = sorted((start / DEFAULT_WINDOW, start * DEFAULT_WINDOW))
            given = False
        allowed_low, allowed_high = (spec.low, spec.high) if spec is not None else (0.0, 10.0)
        if given and (low < allowed_low or high > allowed_high):
            raise ParameterError(f"--bounds {name}: {bounds[name]} is outside the allowed range "
                                 f"{spec.range_text() if spec else '>= 0 s'}")
        low, high = max(low, allowed_low), min(high, allowed_high)
        if spec is not None and not spec.low_inclusive and low == spec.low:
            low = spec.low + 1e-9 * max(abs(start), 1e-30)
        if spec is not None and not spec.high_inclusive and high == spec.high:
            high = spec.high - 1e-9 * max(abs(start), 1e-30)
        if not low < high:
            raise ParameterError(f"--free {name}: empty bounds [{low:g}, {high:g}] (SI)")
        if not low <= start <= high:
            raise ParameterError(f"--free {name}: start {start:g} is outside its bounds [{low:g}, {high:g}] (SI)")
        unit = spec.display_unit if spec is not None else "ms"
        if spec is not None and not given:
            low, high = _narrow(parameters, name, start, low, high)
        free.append(FreeParameter(name, float(start), float(low), float(high), unit))
    _check_corners(parameters, free)
    return free


def _valid(parameters: ParameterSet, changes: dict) -> str | None:
    try:
        parameters.with_values(changes)
    except ParameterError as exc:
        return str(exc)
    return None


def _narrow(parameters, name, start, low, high):
    """Shrink default bounds towards the start until the set stays valid (bisection, 40 steps)."""
    out = []
    for bound in (low, high):
        if _valid(parameters, {name: bound}) is None:
            out.append(bound)
            continue
        good, bad = start, bound
        for _ in range(40):
            middle = 0.5 * (good + bad)
            good, bad = (middle, bad) if _valid(parameters, {name: middle}) is None else (good, middle)
        out.append(good)
    return out[0], out[1]


def _check_corners(parameters, free):
    model = [f for f in free if f.name in SPECS_BY_NAME]
    for corner in itertools.product(*[(f.low, f.high) for f in model]):
        message = _valid(parameters, {f.name: v for f, v in zip(model, corner)})
        if message is not None:
            raise ParameterError(f"the bounds of {', '.join(f.name for f in model)} allow an invalid set: "
                                 f"{message}; narrow them with --bounds")


@dataclass
class Calibration:
    """Outcome of :func:`calibrate`. Values SI; ``covariance`` and ``correlation`` cover the
    fitted parameters and (if fitted) the time offset, in that order (``labels``)."""

    free: list[FreeParameter]
    estimates: dict[str, float]
    standard_errors: dict[str, float]
    labels: list[str]
    covariance: np.ndarray
    correlation: np.ndarray
    confidence_level: float
    confidence_intervals: dict[str, tuple[float, float]]
    offset: float
    offset_fitted: bool
    before: Any
    after: Any
    parameters: ParameterSet
    sensor: Any
    signals: list[str]
    statistics: dict[str, Any]
    warnings: list[str] = field(default_factory=list)


def _scales(measurement, names, normalise):
    scales = {}
    for n in names:
        y = measurement.signals[n]
        scale = float(np.std(y)) if normalise == "std" else float(np.ptp(y))
        if not scale > 0:
            raise DataError(f"{measurement.path}: signal {measurement.columns[n]!r} is constant; it cannot be fitted")
        scales[n] = scale
    return scales


def _prefix(measurement, end: float):
    keep = measurement.time <= end
    return dataclasses.replace(measurement, time=measurement.time[keep],
                               signals={k: v[keep] for k, v in measurement.signals.items()})


class _Problem:
    """The least-squares problem on one record (or a prefix of it): scaled unknowns z (the free
    parameters, then the offset when it is fitted) -> normalised residuals."""

    def __init__(self, measurement, parameters, free, sensor, names, weights, scales, smoothing,
                 offset, max_offset, counter):
        self.m, self.parameters, self.free, self.sensor = measurement, parameters, free, sensor
        self.names, self.weights, self.scales, self.offset, self.counter = names, weights, scales, offset, counter
        self.smooth = _smoother(smoothing / measurement.sampling_step)
        self.measured = {n: self.smooth(measurement.signals[n]) for n in names}
        centre = float(measurement.time[0])
        self.scenario = validation.simulation_scenario(measurement, max_offset if offset is None else 0.0,
                                                       centre if offset is None else offset,
                                                       rtol=FIT_TOLERANCE, atol=FIT_TOLERANCE)
        self.model = [f for f in free if f.name in SPECS_BY_NAME]
        self.sensor_free = [f for f in free if f.name in SENSOR_PARAMETERS]
        fitted_offset = offset is None
        self.scale = np.array([abs(f.start) if f.start != 0 else f.high - f.low for f in free] + [0.1] * fitted_offset)
        self.lower = np.array([f.low for f in free] + [centre - max_offset] * fitted_offset) / self.scale
        self.upper = np.array([f.high for f in free] + [centre + max_offset] * fitted_offset) / self.scale

    def run(self, x):
        values = dict(zip([f.name for f in self.free], x))
        pset = self.parameters.with_values({f.name: values[f.name] for f in self.model})
        sensor = dataclasses.replace(self.sensor, **{SENSOR_PARAMETERS[f.name][0]: values[f.name]
                                                     for f in self.sensor_free})
        self.counter["simulations"] += 1
        return pset, sensor, _simulation.simulate(pset, self.scenario)

    def z(self, x, offset):
        values = np.append(x, [offset] if self.offset is None else [])
        return np.clip(values / self.scale, self.lower, self.upper)

    def split(self, z):
        values = z * self.scale
        n = len(self.free)
        return values[:n], (values[n] if self.offset is None else self.offset)

    def residuals(self, z, smoothed=True):
        x, shift = self.split(z)
        _, sensor, result = self.run(x)
        t = self.m.time
        simulated = SimulatedSensors(result, sensor).at(t - shift, self.names, smooth=True,
                                                                   gate=self.m.sampling_step)
        parts = []
        for n in self.names:
            error = (self.smooth(simulated[n]) - self.measured[n]) if smoothed else (simulated[n] - self.m.signals[n])
            parts.append(self.weights[n] * error / (self.scales[n] * math.sqrt(t.size)))
        return np.concatenate(parts)

    def solve(self, x, offset, max_evaluations):
        from scipy.optimize import least_squares

        fit = least_squares(self.residuals, self.z(x, offset), bounds=(self.lower, self.upper), method="trf",
                            jac=JACOBIAN, diff_step=DIFF_STEP, x_scale=1.0, xtol=1e-6, ftol=1e-8, gtol=1e-8,
                            max_nfev=max_evaluations)
        return fit


def stage_ends(measurement, stages: int) -> list[float]:
    """End times [s] of the fitting stages: the first 1/4, ..., then the whole record, so the
    phase of the strokes is caught on a short record before errors in the period add up."""
    t0, t1 = float(measurement.time[0]), float(measurement.time[-1])
    return [t0 + (t1 - t0) * 4.0 ** (k - stages + 1) for k in range(stages - 1)] + [t1]


def calibrate(measurement, parameters: ParameterSet, free: list[FreeParameter], sensor=None, names=None,
              weights: Mapping[str, float] | None = None, normalise: str = "std", offset: float | None = None,
              max_offset: float = 2.0, max_evaluations: int = 100, confidence_level: float = 0.95,
              smoothing: float = DEFAULT_SMOOTHING, stages: int = 2) -> Calibration:
    """Fit ``free`` to ``measurement``; see the module docstring. ``offset`` [s] fixes the time
    offset; otherwise it starts from cross-correlation and is fitted within +-max_offset.
    ``smoothing`` [s]: standard deviation of the Gaussian applied to both signals (0: none).
    ``stages``: fit the first 4**-(stages-1) of the record first, then longer ones (1: whole only)."""
    from scipy import stats

    sensor = dataclasses.replace(sensor or SensorModel(), noise={})  # the fit needs no added noise
    names = list(names or measurement.signals)
    weights = {n: float((weights or {}).get(n, 1.0)) for n in names}
    if normalise not in ("std", "range"):
        raise DataError(f"normalise {normalise!r} must be std or range")
    if not (math.isfinite(smoothing) and smoothing >= 0):
        raise DataError(f"smoothing = {smoothing!r} s must be >= 0")
    if not (isinstance(stages, int) and stages >= 1):
        raise DataError(f"stages = {stages!r} must be a whole number >= 1")
    scales = _scales(measurement, names, normalise)
    n_residuals = measurement.time.size * len(names)
    n_fitted = len(free) + (offset is None)
    if n_residuals <= n_fitted + 1:
        raise DataError(f"{measurement.path}: {n_residuals} residuals cannot determine {n_fitted} unknowns")
    counter = {"simulations": 0}

    def problem(record):
        return _Problem(record, parameters, free, sensor, names, weights, scales, smoothing, offset, max_offset,
                        counter)

    whole = problem(measurement)
    start = np.array([f.start for f in free])
    _, sensor0, result0 = whole.run(start)
    before = validation.compare(measurement, result0, sensor0, offset=offset, max_offset=max_offset, names=names)
    z0 = whole.z(start, before.alignment.offset)
    cost_start = 0.5 * float(np.sum(whole.residuals(z0) ** 2))
    x, shift = start, before.alignment.offset
    evaluations = 0
    for end in stage_ends(measurement, stages):
        part = whole if end >= measurement.time[-1] else problem(_prefix(measurement, end))
        if part is not whole and offset is None:  # re-align on the prefix: its correlation peak is sharper
            _, s, r = part.run(x)
            shift = validation.compare(part.m, r, s, max_offset=max_offset, names=names).alignment.offset
        fit = part.solve(x, shift, max_evaluations)
        evaluations += fit.nfev
        for _ in range(RESTARTS if part is whole else 0):
            # a fresh trust region: a weakly curved direction can stall the first run early
            again = part.solve(*part.split(fit.x), max_evaluations)
            evaluations += again.nfev
            improved = again.cost < fit.cost * (1.0 - 1e-4)
            fit = again if again.cost < fit.cost else fit
            if not improved:
                break
        x, shift = part.split(fit.x)

    z_hat = fit.x
    r_hat = whole.residuals(z_hat)
    r_raw = whole.residuals(z_hat, smoothed=False)
    jacobian = _central_jacobian(whole.residuals, z_hat, whole.lower, whole.upper, DIFF_STEP)
    m, p = r_hat.size, z_hat.size
    _, sv, vt = np.linalg.svd(jacobian, full_matrices=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    with np.errstate(divide="ignore"):
        inverse = (vt.T / np.where(sv > sv[0] * 1e-12, sv ** 2, np.inf)) @ vt
    meat = np.zeros((p, p))
    for seg, raw in zip(np.split(jacobian, len(names)), np.split(r_raw, len(names))):
        filtered = np.column_stack([whole.smooth(col) for col in seg.T])
        meat += float(raw @ raw) / (raw.size * (1.0 - p / m)) * (filtered.T @ filtered)
    cov = (inverse @ meat @ inverse) * np.outer(whole.scale, whole.scale)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    x_hat = z_hat * whole.scale
    labels = [f.name for f in free] + ([OFFSET] if offset is None else [])
    quantile = float(stats.t.ppf(0.5 + confidence_level / 2.0, m - p))
    estimates = dict(zip(labels, map(float, x_hat)))
    errors = dict(zip(labels, map(float, se)))
    intervals = {k: (estimates[k] - quantile * errors[k], estimates[k] + quantile * errors[k]) for k in labels}
    offset_hat = float(x_hat[-1]) if offset is None else float(offset)

    pset_hat, sensor_hat, result_hat = whole.run(x_hat[:len(free)])
    after = validation.compare(measurement, result_hat, sensor_hat, offset=offset_hat, names=names)
    warnings = _warnings(labels, estimates, errors, corr, x_hat, whole.lower * whole.scale,
                         whole.upper * whole.scale, fit, condition, after)
    statistics = {"method": "scipy.optimize.least_squares (trf)", "status": int(fit.status),
                  "message": str(fit.message), "success": bool(fit.status > 0), "function_evaluations": evaluations,
                  "simulations": counter["simulations"], "stages": stages, "residuals": m, "fitted": p,
                  "cost_start": cost_start, "cost_final": 0.5 * float(r_hat @ r_hat),
                  "condition_number": condition, "normalise": normalise,
                  "smoothing_s": smoothing, "jacobian": JACOBIAN, "diff_step": DIFF_STEP,
                  "weights": weights, "scales": scales}
    calibrated = _calibrated_set(parameters, pset_hat, measurement, free, estimates, errors, names, after, statistics)
    return Calibration(free, estimates, errors, labels, cov, corr, confidence_level, intervals, offset_hat,
                       offset is None, before, after, calibrated, sensor_hat, names, statistics, warnings)


def _smoother(sigma_samples: float):
    """The Gaussian smoothing F of the fit, ``sigma_samples`` wide (identity when < 0.3)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma_samples < 0.3:
        return lambda values: np.asarray(values, dtype=float)
    return lambda values: gaussian_filter1d(np.asarray(values, dtype=float), sigma_samples, mode="nearest")


def _central_jacobian(fun, z, lower, upper, step=1e-3):
    columns = []
    for k in range(z.size):
        h = step * max(1.0, abs(z[k]))
        zp, zm = z.copy(), z.copy()
        zp[k], zm[k] = min(z[k] + h, upper[k]), max(z[k] - h, lower[k])
        columns.append((fun(zp) - fun(zm)) / (zp[k] - zm[k]))
    return np.column_stack(columns)


def _warnings(labels, estimates, errors, corr, x, low, high, fit, condition, after):
    out = []
    if fit.status <= 0:
        out.append(f"the fit did not converge: {fit.message} (raise --max-evaluations)")
    poor = [f"{n} (R2 {c.metrics['r2']:.3f})" for n, c in after.signals.items() if not c.metrics["r2"] >= POOR_FIT_R2]
    if poor:
        out.append(f"the calibrated model still fits poorly: {', '.join(poor)}; the fit may have stopped in a "
                   f"local minimum (try other --start values) or the model lacks something the rig has")
    for k, name in enumerate(labels):
        rel = errors[name] / abs(estimates[name]) if estimates[name] != 0 else math.inf
        if name != OFFSET and not rel <= RELATIVE_SE_LIMIT:
            out.append(f"{name} is not identifiable from these data: relative standard error {rel:.0%}")
        span = high[k] - low[k]
        if min(x[k] - low[k], high[k] - x[k]) <= 1e-6 * span:
            out.append(f"{name} ended at a bound ({'lower' if x[k] - low[k] < high[k] - x[k] else 'upper'}); "
                       f"its standard error is not meaningful: widen --bounds or fix it")
    for i, j in itertools.combinations(range(len(labels)), 2):
        if abs(corr[i, j]) > CORRELATION_LIMIT:
            out.append(f"{labels[i]} and {labels[j]} are not separately identifiable: correlation "
                       f"{corr[i, j]:+.3f}; fix one of them or add a signal that tells them apart")
    if condition > 1e8:
        out.append(f"the problem is ill-conditioned (Jacobian condition number {condition:.2g})")
    return out


def _calibrated_set(base, fitted, measurement, free, estimates, errors, names, after, statistics):
    today = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    fit_text = "; ".join(f"{n}: NRMSE {c.metrics['nrmse']:.4g}, R2 {c.metrics['r2']:.4f}"
                         for n, c in after.signals.items())
    estimate_text = "; ".join(f"{f.name} = {f.show(estimates[f.name])} +- {f.show(errors[f.name], 3)}" for f in free)
    source = dict(base.source)
    source.pop("extends", None)
    source.update({
        "name": f"{base.name}-calibrated", "title": f"{base.source.get('title', base.name)} - calibrated",
        "calibrated_from": base.name, "calibration_data_file": str(Path(measurement.path).name),
        "calibration_data_path": str(measurement.path), "calibration_data_sha256": measurement.sha256,
        "calibration_signals": ", ".join(names), "calibration_date": today, "calibration_alpc_version": __version__,
        "calibration_method": statistics["method"], "calibration_estimates": estimate_text,
        "calibration_fit": fit_text, "calibration_cost": statistics["cost_final"],
        "calibration_time_offset_s": after.alignment.offset,
    })
    provenance = dict(fitted.provenance)
    for f in free:
        if f.name in SPECS_BY_NAME:
            provenance[f.name] = (f"calibrated to {Path(measurement.path).name} (sha256 {measurement.sha256[:12]}) "
                                  f"on {today[:10]}: {f.show(estimates[f.name])} +- {f.show(errors[f.name], 3)}")
    return ParameterSet(f"{base.name}-calibrated", fitted.values, fitted.origins, source, provenance)
