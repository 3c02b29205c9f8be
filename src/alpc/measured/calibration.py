"""Calibrate model parameters to measured signals: a global search, then weighted least squares.

Residuals are (simulated reading - recorded sample) / (scale of the signal * sqrt(samples)),
both sides smoothed by the same Gaussian (``smoothing``, 20 ms), so each signal weighs by its
relative misfit whatever its unit and sampling. The scale is each signal's noise level in the
final fit (``normalise="noise"``, maximum likelihood for white Gaussian noise: the level given,
or estimated from the residual and refined until it settles), its standard deviation before.

The stages (counted in simulations, ``statistics["simulations_by_stage"]``):

1. **global**: the start values and a scrambled Sobol' sequence over the bounds (8 points per
   free parameter), each at its best time offset (found without a simulation: the offset only
   shifts the readings), on the first quarter of the record;
2. **local**: :func:`scipy.optimize.least_squares` (trust-region reflective, box bounds, scaled
   by the Jacobian) from the best few, then on the whole record from the best of them;
3. **noise weighting**: the whole record fitted again with each signal divided by its noise level;
4. **valley search**: along the least determined direction (two parameters that trade off
   make a long narrow valley in which a trust region stalls);
5. **uncertainty**: a sandwich covariance from a Jacobian of the phase-averaged readings over
   +-1 standard error (:mod:`alpc.measured.uncertainty`), the check of the residual against the
   noise, Student t intervals.

The time offset between the record and the simulation is fitted alongside (a nuisance
parameter) unless it is given, among the physical lags only: the record's start +- max_offset,
and at most a quarter of the measured cycle (:func:`offset_window`), so it cannot slip a stroke.
While searching, a reading taken at an instant (no sensor lag, no encoder) is the mean over one
sampling step (the expected value of a sample at an unknown phase): a 1 ms event crossing a
sample time then moves it continuously; the final fit reads it at the instant again, which is
what the rig did (a window would bias a curved signal).
"""
from __future__ import annotations

import copy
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
from alpc.errors import DataError, ParameterError, SolverError
from alpc.parameters import SPECS_BY_NAME, ParameterSet
from alpc.parameters.units import from_si, to_si

DEFAULT_WINDOW = 3.0  # default bounds start/3 .. 3*start
SENSOR_PARAMETERS = {"sensor.flow_time_constant": ("flow_time_constant", "ms")}
OFFSET = "time_offset"
RELATIVE_SE_LIMIT, CORRELATION_LIMIT = 0.5, 0.95
DIFF_STEP = 1e-5
DEFAULT_SMOOTHING = 0.02  # [s]
POOR_FIT_R2 = 0.9
RESTARTS = 3
GLOBAL_POINTS_PER_PARAMETER = 8
LOCAL_STARTS = 3  # least-squares runs from the best points of the global stage
SCREEN_TOLERANCE = 1e-4  # their ftol: enough to rank the basins
CACHE_RUNS = 4
INTERVAL_METHOD = "Student t on the sandwich covariance (Newey-West), its Jacobian over the interval's scale"
COARSE_STEPS = 4  # at most this many Gauss-Newton steps with the Jacobian over +-1 standard error
WIDER_SCALES, WIDER_BY = 2, 1.25  # Jacobians over 4 and 16 times that, kept while they widen an error by 25 %
VALLEY_ROUNDS = 3  # at most this many searches along the least determined direction
NOISE_ITERATIONS = 3  # at most this many fits reweighted by the noise levels
NOISE_SETTLED = 0.1  # the levels have settled when none changes by more than this fraction
FIT_TOLERANCE = 1e-9  # rtol and atol of the simulations in the fit
RETRY_TOLERANCE = 1e-7  # rtol and atol of a simulation retried after CVODE failed at FIT_TOLERANCE
FAILED_RESIDUAL = 10.0  # residual of each sample (relative to its scale) where the model cannot run
APERTURE = 1.0  # sampling aperture of an instantaneous reading while searching, in sampling steps
FINAL_APERTURE = 0.0  # and in the final, noise-weighted fit
FIT_OUTPUT_STEP = 5e-4  # [s] output step of the simulations in the fit
JACOBIAN = "2-point"
X_SCALE = "jac"  # trust region scaled by the Jacobian columns: long steps along a weakly identified direction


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


class _Run:
    """One simulation of the fit: the free values x [SI], the parameter set, the sensor model and
    its readings."""

    def __init__(self, x, pset, sensor, result):
        self.x, self.pset, self.sensor, self.result = x, pset, sensor, result
        self.sensors = SimulatedSensors(result, sensor)


class _Progress:
    """Simulated seconds of the stage under way, for a display: ``show(stage, seconds, total)``
    after each simulation (``total`` [s]: ``math.inf`` when the stage's work is not known in
    advance); ``show`` None: nothing shown."""

    def __init__(self, show):
        self.show, self.stage, self.done, self.total = show, None, 0.0, math.inf

    def begin(self, stage: str, total: float = math.inf) -> None:
        self.stage, self.done, self.total = stage, 0.0, total

    def simulated(self, seconds: float) -> None:
        self.done += seconds
        if self.show is not None and self.stage is not None:
            self.show(self.stage, self.done, self.total)


class _Problem:
    """The least-squares problem on one record (or a prefix of it): scaled unknowns z (the free
    parameters, then the offset when it is fitted, bounded by ``window``) -> normalised residuals.
    Simulations are cached by their free values, so a change of the offset alone costs none."""

    def __init__(self, measurement, parameters, free, sensor, names, weights, scales, smoothing,
                 offset, window, counter, progress=None):
        self.m, self.parameters, self.free, self.sensor = measurement, parameters, free, sensor
        self.names, self.offset, self.counter = names, offset, counter
        self.progress = progress or _Progress(None)
        self.window = window
        self.smooth = _smoother(smoothing / measurement.sampling_step)
        self.measured = {n: self.smooth(measurement.signals[n]) for n in names}
        self.aperture_width = measurement.sampling_step * APERTURE
        self.weights = weights
        self._weigh(scales)
        low, high = window if offset is None else (offset, offset)
        self.scenario = validation.simulation_scenario(measurement, 0.5 * (high - low), 0.5 * (low + high),
                                                       output_step=min(FIT_OUTPUT_STEP, measurement.sampling_step),
                                                       rtol=FIT_TOLERANCE, atol=FIT_TOLERANCE)
        self.model = [f for f in free if f.name in SPECS_BY_NAME]
        self.sensor_free = [f for f in free if f.name in SENSOR_PARAMETERS]
        fitted_offset = offset is None
        self.scale = np.array([abs(f.start) if f.start != 0 else f.high - f.low for f in free] + [0.1] * fitted_offset)
        self.lower = np.array([f.low for f in free] + [low] * fitted_offset) / self.scale
        self.upper = np.array([f.high for f in free] + [high] * fitted_offset) / self.scale
        self._cache: dict[bytes, _Run] = {}

    def _weigh(self, scales):
        """Residual scales [SI]: signal k's residuals are divided by scale_k * sqrt(N) (and
        multiplied by its weight)."""
        self.scales = dict(scales)
        self.norm = {n: self.weights[n] / (scales[n] * math.sqrt(self.m.time.size)) for n in self.names}

    def with_aperture(self, steps: float) -> "_Problem":
        """The same problem with the instantaneous readings' aperture set to ``steps`` sampling steps."""
        other = copy.copy(self)
        other.aperture_width = self.m.sampling_step * steps
        return other

    def with_scales(self, scales) -> "_Problem":
        """The same problem (record, scenario, simulations) with other residual scales [SI]."""
        other = copy.copy(self)
        other._weigh(scales)
        return other

    def noise_levels(self, z, given) -> dict[str, float]:
        """The noise standard deviation [SI] of each signal at ``z``: the given one, else
        estimated from the raw error's sample-to-sample differences
        (:func:`~alpc.measured.uncertainty.difference_noise`), at least 1e-6 of the signal's
        standard deviation."""
        from alpc.measured.uncertainty import difference_noise

        x, shift = self.split(z)
        errors = self.errors_of(self.run(x), shift)
        levels = {}
        for n in self.names:
            floor = 1e-6 * float(np.std(self.m.signals[n]))
            levels[n] = float(given[n]) if n in given else max(difference_noise(errors[n]), floor)
        return levels

    def errors_of(self, run: _Run, shift: float) -> dict[str, np.ndarray]:
        """Raw errors [SI] of ``run`` read at t_meas - shift: simulated reading - measured sample."""
        simulated = run.sensors.at(self.m.time - shift, self.names, smooth=True, gate=self.m.sampling_step,
                                   aperture=self.apertures(run))
        return {n: simulated[n] - self.m.signals[n] for n in self.names}

    def apertures(self, run) -> dict[str, float]:
        """Signal -> sampling aperture [s]: one sampling step for a signal read at an instant,
        none for a lagged one (its reading is smooth, and a window would bias its curvature)
        or the encoder (its gate is a window already)."""
        return {n: self.aperture_width if run.sensors.instantaneous(n) else 0.0 for n in self.names}

    def run(self, x) -> _Run:
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if key in self._cache:
            self._cache[key] = self._cache.pop(key)  # most recently used last
            return self._cache[key]
        values = dict(zip([f.name for f in self.free], x))
        pset = self.parameters.with_values({f.name: values[f.name] for f in self.model})
        sensor = dataclasses.replace(self.sensor, **{SENSOR_PARAMETERS[f.name][0]: values[f.name]
                                                     for f in self.sensor_free})
        self.counter["simulations"] += 1
        try:
            result = _simulation.simulate(pset, self.scenario)
        except SolverError:  # CVODE can fail at a tight tolerance where a looser one passes
            self.counter["simulations"] += 1
            self.counter["retried"] = self.counter.get("retried", 0) + 1
            result = _simulation.simulate(pset, dataclasses.replace(self.scenario, rtol=RETRY_TOLERANCE,
                                                                    atol=RETRY_TOLERANCE))
        self.progress.simulated(self.scenario.duration)
        run = _Run(x.copy(), pset, sensor, result)
        self._cache[key] = run
        while len(self._cache) > CACHE_RUNS:
            self._cache.pop(next(iter(self._cache)))
        return run

    def z(self, x, offset):
        values = np.append(x, [offset] if self.offset is None else [])
        return np.clip(values / self.scale, self.lower, self.upper)

    def split(self, z):
        values = z * self.scale
        n = len(self.free)
        return values[:n], (values[n] if self.offset is None else self.offset)

    def residuals_of(self, run: _Run, shift: float, smoothed: bool = True) -> np.ndarray:
        """Normalised residuals of ``run`` read at t_meas - shift: smoothed (what the fit
        minimises) or raw (simulated reading - measured sample, for the noise)."""
        t = self.m.time
        simulated = run.sensors.at(t - shift, self.names, smooth=True, gate=self.m.sampling_step,
                                   aperture=self.apertures(run))
        parts = []
        for n in self.names:
            error = (self.smooth(simulated[n]) - self.measured[n]) if smoothed else (simulated[n] - self.m.signals[n])
            parts.append(self.norm[n] * error)
        return np.concatenate(parts)

    def residuals(self, z, smoothed=True):
        x, shift = self.split(z)
        try:
            run = self.run(x)
        except SolverError:  # a point the model cannot run: a residual far above any fit's
            self.counter["failed"] = self.counter.get("failed", 0) + 1
            return np.full(self.m.time.size * len(self.names), FAILED_RESIDUAL / math.sqrt(self.m.time.size))
        return self.residuals_of(run, shift, smoothed)

    def cost_of(self, run, shift):
        r = self.residuals_of(run, shift)
        return 0.5 * float(r @ r)

    def best_offset(self, run: _Run) -> tuple[float, float]:
        """The offset in the window that minimises the cost of ``run`` (no simulation): every
        shift by a whole sampling step at once (sliding sums), then a bounded Brent search
        between the best one's neighbours on the exact cost. Returns (offset, cost); with a
        fixed offset, that offset and its cost."""
        if self.offset is not None:
            return self.offset, self.cost_of(run, self.offset)
        from scipy.optimize import minimize_scalar

        low, high = self.window
        grid, costs = self._grid_costs(run, low, high)
        k = int(np.argmin(costs))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        fine = minimize_scalar(lambda shift: self.cost_of(run, shift), bounds=(min(a, b), max(a, b)),
                               method="bounded", options={"xatol": 1e-3 * self.m.sampling_step})
        exact = self.cost_of(run, float(grid[k]))
        return (float(fine.x), float(fine.fun)) if fine.fun < exact else (float(grid[k]), exact)

    def _grid_costs(self, run, low, high):
        """Costs at the shifts high - k * step, k = 0..K, on a uniform record: the readings on one
        extended grid, each shift a slice of it (the smoothing's end effects of the slices are
        left out; the refinement uses the exact cost)."""
        t, step = self.m.time, self.m.sampling_step
        count = max(int(round((high - low) / step)), 1)
        shifts = high - step * np.arange(count + 1)
        if not np.allclose(np.diff(t), step, rtol=1e-6, atol=0.0):  # irregular sampling: one shift at a time
            return shifts, np.array([self.cost_of(run, shift) for shift in shifts])
        extended = t[0] - high + step * np.arange(t.size + count)
        simulated = run.sensors.at(extended, self.names, smooth=True, gate=step, aperture=self.apertures(run))
        costs = np.zeros(count + 1)
        for n in self.names:
            a, b = self.smooth(simulated[n]), self.measured[n]
            squares = np.concatenate([[0.0], np.cumsum(a * a)])
            window = squares[t.size:] - squares[:count + 1]
            costs += self.norm[n] ** 2 * (window - 2.0 * np.correlate(a, b, mode="valid") + float(b @ b))
        return shifts, 0.5 * costs

    def solve(self, x, offset, max_evaluations, tolerance=1e-8):
        """Least squares from (x, offset); ``tolerance``: its ftol and gtol (xtol 100 times it)."""
        from scipy.optimize import least_squares

        return least_squares(self.residuals, self.z(x, offset), bounds=(self.lower, self.upper), method="trf",
                             jac=JACOBIAN, diff_step=DIFF_STEP, x_scale=X_SCALE, xtol=min(100 * tolerance, 1e-6),
                             ftol=tolerance, gtol=tolerance, max_nfev=max_evaluations)


def stage_ends(measurement, stages: int) -> list[float]:
    """End times [s] of the fitting stages: the first 1/4, ..., then the whole record, so the
    phase of the strokes is caught on a short record before errors in the period add up."""
    t0, t1 = float(measurement.time[0]), float(measurement.time[-1])
    return [t0 + (t1 - t0) * 4.0 ** (k - stages + 1) for k in range(stages - 1)] + [t1]


def global_points(free: list[FreeParameter], count: int, seed: int | None) -> np.ndarray:
    """``count`` points [SI] of a scrambled Sobol' sequence over the bounds of ``free`` (one row
    each), uniform in the logarithm of a parameter whose bounds are both > 0 (bounds start/3 to
    3*start span a factor 9, and a ratio matters more than a difference), else uniform."""
    from scipy.stats import qmc

    if count <= 0:
        return np.empty((0, len(free)))
    unit = qmc.Sobol(d=len(free), scramble=True, seed=seed).random(count)
    points = np.empty_like(unit)
    for k, f in enumerate(free):
        if f.low > 0:
            points[:, k] = np.exp(np.log(f.low) + unit[:, k] * (np.log(f.high) - np.log(f.low)))
        else:
            points[:, k] = f.low + unit[:, k] * (f.high - f.low)
    return np.clip(points, [f.low for f in free], [f.high for f in free])


def default_global_points(free) -> int:
    """GLOBAL_POINTS_PER_PARAMETER points per free parameter, rounded up to a power of 2 (the
    balance of a Sobol' sequence): 8, 16, 32, 32, 64 for 1 to 5 parameters."""
    return 1 << int(math.ceil(math.log2(GLOBAL_POINTS_PER_PARAMETER * len(free))))


def offset_window(measurement, names, max_offset: float) -> tuple[float, float, str]:
    """The physical time offsets of a fit: the record's start +- the half-width of
    :func:`~alpc.measured.alignment.search_half_width` (max_offset, at most a quarter of the
    measured cycle). Returns (low, high, why) [s]."""
    from alpc.measured.alignment import cycle_period, detect_stroke_events, search_half_width

    event_signal = next((n for n in validation.EVENT_SIGNALS if n in names), None)
    cycle = None
    if event_signal is not None:
        cycle = cycle_period(detect_stroke_events(measurement.time, measurement.signals[event_signal],
                                                  event_signal == "piston_position"))
    half, why = search_half_width(max_offset, cycle)
    centre = float(measurement.time[0])
    return centre - half, centre + half, why


def calibrate(measurement, parameters: ParameterSet, free: list[FreeParameter], sensor=None, names=None,
              weights: Mapping[str, float] | None = None, normalise: str = "noise", offset: float | None = None,
              max_offset: float = 2.0, max_evaluations: int = 100, confidence_level: float = 0.95,
              smoothing: float = DEFAULT_SMOOTHING, stages: int = 2, starts: int | None = None,
              seed: int | None = 0, noise: Mapping[str, float] | None = None, progress=None) -> Calibration:
    """Fit ``free`` to ``measurement``; see the module docstring.

    ``offset`` [s] fixes the time offset; otherwise it is fitted among the physical lags of
    :func:`offset_window` (``max_offset`` [s], at most a quarter of the measured cycle).
    ``smoothing`` [s]: standard deviation of the Gaussian applied to both signals (0: none).
    ``stages``: fit the first 4**-(stages-1) of the record first, then longer ones (1: whole only).
    ``starts``: points of the global stage (default :func:`default_global_points`; 0: only the
    start values), drawn with ``seed``. ``noise``: signal -> known noise standard deviation [SI]
    for the fit check (the others are estimated from the residual). ``progress(stage, seconds,
    total)``: called after each simulation with the stage under way ("start", "global stage",
    "least squares", "noise weighting", "valley search", "uncertainty"), the seconds it has
    simulated so far and their total (``math.inf`` when not known in advance)."""
    from scipy import stats

    from alpc.measured import uncertainty

    sensor = dataclasses.replace(sensor or SensorModel(), noise={})  # the fit needs no added noise
    names = list(names or measurement.signals)
    weights = {n: float((weights or {}).get(n, 1.0)) for n in names}
    if normalise not in ("noise", "std", "range"):
        raise DataError(f"normalise = {normalise!r} must be noise, std or range")
    if not (math.isfinite(smoothing) and smoothing >= 0):
        raise DataError(f"smoothing = {smoothing!r} s must be >= 0")
    if not (isinstance(stages, int) and stages >= 1):
        raise DataError(f"stages = {stages!r} must be a whole number >= 1")
    starts = default_global_points(free) if starts is None else starts
    if not (isinstance(starts, int) and starts >= 0):
        raise DataError(f"starts = {starts!r} must be a whole number >= 0")
    noise = dict(noise or {})
    for name, std in noise.items():
        if name not in names or not (math.isfinite(std) and std > 0):
            raise DataError(f"noise of {name} = {std!r} must be > 0 for a fitted signal ({', '.join(names)})")
    scales = _scales(measurement, names, "std" if normalise == "noise" else normalise)
    n_residuals = measurement.time.size * len(names)
    n_fitted = len(free) + (offset is None)
    if n_residuals <= n_fitted + 1:
        raise DataError(f"{measurement.path}: {n_residuals} residuals cannot determine {n_fitted} unknowns")
    low, high, window_reason = offset_window(measurement, names, max_offset)
    counter = {"simulations": 0}
    spent = {}
    tracker = _Progress(progress)

    def problem(record):
        return _Problem(record, parameters, free, sensor, names, weights, scales, smoothing, offset, (low, high),
                        counter, tracker)

    def mark(stage):
        spent[stage] = counter["simulations"] - sum(spent.values())

    whole = problem(measurement)
    start = np.array([f.start for f in free])
    tracker.begin("start")
    run0 = whole.run(start)
    before = validation.compare(measurement, run0.result, run0.sensor, offset=offset, max_offset=max_offset,
                                names=names)
    shift0, cost_start = whole.best_offset(run0)
    mark("start")

    # global stage: the start values and a Sobol' sequence over the bounds, each with its best
    # offset, on the first stage's record
    ends = stage_ends(measurement, stages)
    parts = [whole if end >= measurement.time[-1] else problem(_prefix(measurement, end)) for end in ends]
    first = parts[0]
    candidates, failed = [], 0
    tracker.begin("global stage", (starts + (first is not whole)) * first.scenario.duration)
    for x in np.vstack([start[None, :], global_points(free, starts, seed)]):
        try:
            shift, cost = first.best_offset(first.run(x))
        except (SolverError, ParameterError):
            failed += 1
            continue
        candidates.append((cost, x, shift))
    candidates.sort(key=lambda c: c[0])
    global_costs = [c[0] for c in candidates]
    mark("global")

    # local stage: least squares from the best few, then on the longer records from the best
    tracker.begin("least squares")
    evaluations = 0
    fits = []
    for cost, x, shift in candidates[:LOCAL_STARTS]:
        # to the floor of each basin only (a loose tolerance): the later stages converge
        fit = first.solve(x, shift, max_evaluations, SCREEN_TOLERANCE)
        evaluations += fit.nfev
        fits.append(first.split(fit.x) + (fit,))
    for part in parts[1:]:
        ranked = []
        for x, shift, fit in fits:
            shift, cost = part.best_offset(part.run(x))
            ranked.append((cost, x, shift))
        _, x, shift = min(ranked, key=lambda c: c[0])
        if part is whole and normalise == "noise":
            fits = [(x, shift, None)]  # the whole record is fitted with the noise weights below
            break
        fit = part.solve(x, shift, max_evaluations)
        evaluations += fit.nfev
        fits = [part.split(fit.x) + (fit,)]
    x, shift, fit = min(fits, key=lambda f: math.inf if f[2] is None else f[2].cost)
    mark("local")

    # noise weighting: each signal's residual divided by its noise level (given, or estimated
    # at the fit so far), fitted again until the levels settle
    reweighted = 0
    tracker.begin("noise weighting" if normalise == "noise" else "least squares")
    if normalise == "noise":
        whole = whole.with_aperture(FINAL_APERTURE)
        levels = whole.noise_levels(whole.z(x, shift), noise)
        for _ in range(NOISE_ITERATIONS):
            whole = whole.with_scales(levels)
            fit = whole.solve(x, shift, max_evaluations)
            evaluations += fit.nfev
            reweighted += 1
            x, shift = whole.split(fit.x)
            new = whole.noise_levels(fit.x, noise)
            settled = all(abs(new[n] / levels[n] - 1.0) <= NOISE_SETTLED for n in names)
            levels = new
            if settled:
                break
    fit, more = _polish(whole, x, shift, fit, max_evaluations)
    evaluations += more
    mark("noise weighting" if normalise == "noise" else "polish")
    tracker.begin("valley search")
    fit, more, valley_moves = _valley_search(whole, fit, max_evaluations)
    evaluations += more
    mark("valley search")
    tracker.begin("uncertainty")
    scales = whole.scales
    # the covariance's Jacobian is that of the phase-averaged readings (the aperture of the
    # search): read at an instant, a sample that falls on a steep edge (a stroke end) makes the
    # local slope several times the slope over a cycle's phases, a dip that looks like certainty
    # (a 5 s record: 0.028 N for Coulomb friction at the instant, 0.084 N phase-averaged, where
    # its neighbours gave 0.1 N either way). It is a central difference over the interval's
    # scale: first +-1 standard error of each unknown (from a Jacobian at the fit's small step),
    # with Gauss-Newton steps that finish a fit stalled short of the minimum; then 4, 16 times as
    # much while that widens a standard error by more than a quarter. The estimate itself stays
    # the fit at the instant: phase-averaged, the fit smears a 1 ms pressure edge over a sampling
    # step and moved Coulomb friction 0.8 % (2.6 standard errors) on the 15 s recovery record
    z_hat = fit.x
    r_hat = whole.residuals(z_hat)
    small = DIFF_STEP * np.maximum(1.0, np.abs(z_hat))

    phase_averaged = whole.with_aperture(APERTURE)

    def covariance(steps):
        jac = _central_jacobian(phase_averaged.residuals, z_hat, whole.lower, whole.upper, steps)
        raw = np.split(whole.residuals(z_hat, smoothed=False), len(names))
        return (jac,) + uncertainty.sandwich(jac, raw, whole.smooth)

    def errors_of(cov):
        return np.sqrt(np.clip(np.diag(cov), 0.0, None))

    jacobian, cov_z, condition = covariance(small)
    coarse_steps = 0
    for _ in range(COARSE_STEPS + 1):
        scale = np.maximum(errors_of(cov_z), small)
        jacobian, cov_z, condition = covariance(scale)
        if coarse_steps == COARSE_STEPS:
            break
        step = np.linalg.lstsq(jacobian, -r_hat, rcond=None)[0]
        trial = np.clip(z_hat + step, whole.lower, whole.upper)
        r_trial = whole.residuals(trial)
        if not float(r_trial @ r_trial) < float(r_hat @ r_hat) * (1.0 - 1e-7):
            break
        z_hat, r_hat = trial, r_trial
        coarse_steps += 1
    widened = 0
    for _ in range(WIDER_SCALES):
        scale = 4.0 * scale
        wider = covariance(scale)
        if not np.max(errors_of(wider[1]) / np.maximum(errors_of(cov_z), 1e-300)) > WIDER_BY:
            break
        jacobian, cov_z, condition = wider
        widened += 1
    m, p = r_hat.size, z_hat.size
    cov = cov_z * np.outer(whole.scale, whole.scale)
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
    check = uncertainty.fit_check(whole.errors_of(whole.run(x_hat[:len(free)]), offset_hat),
                                  whole.noise_levels(z_hat, noise), set(noise), p)
    mark("uncertainty")

    run_hat = whole.run(x_hat[:len(free)])
    after = validation.compare(measurement, run_hat.result, run_hat.sensor, offset=offset_hat, names=names)
    warnings = _warnings(labels, estimates, errors, corr, x_hat, whole.lower * whole.scale,
                         whole.upper * whole.scale, fit, condition, after, check)
    statistics = {"method": "Sobol' global stage, then scipy.optimize.least_squares (trf)",
                  "status": int(fit.status), "message": str(fit.message), "success": bool(fit.status > 0),
                  "function_evaluations": evaluations, "simulations": counter["simulations"],
                  "simulations_by_stage": spent, "global_points": starts, "global_failed": failed,
                  "global_record_s": float(first.m.time[-1] - first.m.time[0]),
                  "coarse_steps": coarse_steps, "valley_moves": valley_moves,
                  "jacobian_scale_widened": widened,
                  "global_best_costs": global_costs[:LOCAL_STARTS], "local_starts": min(LOCAL_STARTS, len(candidates)),
                  "stages": stages, "residuals": m, "fitted": p, "cost_start": cost_start,
                  "time_offset_start_s": shift0 if offset is None else float(offset),
                  "cost_final": 0.5 * float(r_hat @ r_hat), "condition_number": condition, "normalise": normalise,
                  "smoothing_s": smoothing, "jacobian": JACOBIAN, "diff_step": DIFF_STEP,
                  "offset_window_s": None if offset is not None else [low, high],
                  "offset_window_reason": None if offset is not None else window_reason,
                  "weights": weights, "scales": scales, "fit_check": check,
                  "interval_method": INTERVAL_METHOD}
    calibrated = _calibrated_set(parameters, run_hat.pset, measurement, free, estimates, errors, intervals,
                                 confidence_level, names, after, statistics)
    return Calibration(free, estimates, errors, labels, cov, corr, confidence_level, intervals, offset_hat,
                       offset is None, before, after, calibrated, run_hat.sensor, names, statistics, warnings)


def _valley_search(problem, fit, max_evaluations):
    """Search along the least determined direction, then fit again from the best point found.

    The trust region of the least squares stalls in a long narrow valley (two parameters that
    trade off, such as C_d and Coulomb friction) where events crossing sample times make the
    cost rough at small scales: its steps along the valley fail and shrink it to nothing short of
    the minimum. This looks along the valley directly: the direction of the smallest singular
    value of the Jacobian, at 1, 2, 4 and 8 of its standard errors either way, each point taken
    back to the valley floor by one Gauss-Newton step in the other directions (two simulations
    a point), and from a better point runs the least squares again, up to VALLEY_ROUNDS times. Returns (the
    best fit, the function evaluations spent, the moves made)."""
    from alpc.measured.uncertainty import sandwich

    evaluations, moves = 0, 0
    for _ in range(VALLEY_ROUNDS):
        z = fit.x
        r = problem.residuals(z)
        jacobian = _central_jacobian(problem.residuals, z, problem.lower, problem.upper,
                                     DIFF_STEP * np.maximum(1.0, np.abs(z)))
        u, sv, vt = np.linalg.svd(jacobian, full_matrices=False)
        cov, _ = sandwich(jacobian, np.split(problem.residuals(z, smoothed=False), len(problem.names)),
                          problem.smooth)
        direction = vt[-1]
        scale = math.sqrt(max(float(direction @ cov @ direction), 0.0))
        if not scale > 0:
            break
        best, best_cost = None, float(r @ r)
        for t in (1.0, -1.0, 2.0, -2.0, 4.0, -4.0, 8.0, -8.0):
            trial = np.clip(z + t * scale * direction, problem.lower, problem.upper)
            # back onto the valley floor: one Gauss-Newton step in the well determined directions
            r_trial = problem.residuals(trial)
            across = -(vt[:-1].T @ ((u[:, :-1].T @ r_trial) / sv[:-1]))
            trial = np.clip(trial + across, problem.lower, problem.upper)
            r_trial = problem.residuals(trial)
            if float(r_trial @ r_trial) < best_cost * (1.0 - 1e-7):
                best, best_cost = trial, float(r_trial @ r_trial)
        if best is None:
            break
        again = problem.solve(*problem.split(best), max_evaluations)
        evaluations += again.nfev
        moves += 1
        if not again.cost < fit.cost * (1.0 - 1e-7):
            break
        fit = again
    return fit, evaluations, moves


def _polish(problem, x, shift, fit, max_evaluations):
    """Restart the least squares from its end until the cost stops falling by 1e-4 (at most
    RESTARTS times): a fresh trust region, since a weakly curved direction can stall a run
    early. Returns (the best fit, the function evaluations spent)."""
    evaluations = 0
    for _ in range(RESTARTS):
        again = problem.solve(x, shift, max_evaluations)
        evaluations += again.nfev
        improved = again.cost < fit.cost * (1.0 - 1e-4)
        if again.cost < fit.cost:
            fit = again
            x, shift = problem.split(fit.x)
        if not improved:
            break
    return fit, evaluations


def _smoother(sigma_samples: float):
    """The Gaussian smoothing F of the fit, ``sigma_samples`` wide (identity when < 0.3)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma_samples < 0.3:
        return lambda values: np.asarray(values, dtype=float)
    return lambda values: gaussian_filter1d(np.asarray(values, dtype=float), sigma_samples, mode="nearest")


def _central_jacobian(fun, z, lower, upper, steps):
    """Central differences of ``fun`` at ``z`` with one step per unknown (cut at the bounds)."""
    columns = []
    for k in range(z.size):
        h = float(steps[k])
        zp, zm = z.copy(), z.copy()
        zp[k], zm[k] = min(z[k] + h, upper[k]), max(z[k] - h, lower[k])
        columns.append((fun(zp) - fun(zm)) / (zp[k] - zm[k]))
    return np.column_stack(columns)


def _warnings(labels, estimates, errors, corr, x, low, high, fit, condition, after, check):
    from alpc.measured.uncertainty import fit_check_warning

    out = list(after.warnings)
    worse = fit_check_warning(check)
    if worse:
        out.append(worse)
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


def fit_check_text(check: Mapping) -> str:
    """One line: the reduced chi-square, its limit and verdict, and each signal's residual RMS
    in units of its noise level."""
    ratios = ", ".join(f"{n} {e['ratio']:.3g}" for n, e in check["signals"].items())
    verdict = "consistent with the noise" if check["consistent"] else "WORSE than the noise explains"
    return (f"reduced chi-square {check['reduced_chi2']:.3g} over {check['dof']} degrees of freedom "
            f"(limit {check['limit']:g}): {verdict}; residual RMS / noise level: {ratios}")


def interval_text(free, intervals, level: float) -> str:
    """One line: each parameter's interval in its display unit."""
    return "; ".join(f"{f.name} {f.show(intervals[f.name][0])} .. {f.show(intervals[f.name][1])}" for f in free) + \
        f" ({level:.0%}, {INTERVAL_METHOD})"


def _calibrated_set(base, fitted, measurement, free, estimates, errors, intervals, level, names, after, statistics):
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
        "calibration_intervals": interval_text(free, intervals, level),
        "calibration_fit": fit_text, "calibration_fit_check": fit_check_text(statistics["fit_check"]),
        "calibration_cost": statistics["cost_final"], "calibration_simulations": statistics["simulations"],
        "calibration_time_offset_s": after.alignment.offset,
    })
    verdict = "consistent with the noise" if statistics["fit_check"]["consistent"] else \
        "the fit is WORSE than the noise explains"
    provenance = dict(fitted.provenance)
    for f in free:
        if f.name in SPECS_BY_NAME:
            low, high = intervals[f.name]
            provenance[f.name] = (f"calibrated to {Path(measurement.path).name} (sha256 {measurement.sha256[:12]}) "
                                  f"on {today[:10]}: {f.show(estimates[f.name])} +- {f.show(errors[f.name], 3)}, "
                                  f"{level:.0%} interval {f.show(low)} .. {f.show(high)}; "
                                  f"reduced chi-square {statistics['fit_check']['reduced_chi2']:.3g}: {verdict}")
    return ParameterSet(f"{base.name}-calibrated", fitted.values, fitted.origins, source, provenance)
