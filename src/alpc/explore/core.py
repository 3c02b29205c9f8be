"""``explore(parameters, scenario) -> Exploration``: what the design explorer's page shows, with no
web framework in sight, so it is tested like any other function.

The page is a thin layer over three things here:

- :func:`apply_changes` turns the page's values (numbers in display units, or choice text) into a
  :class:`~alpc.parameters.ParameterSet` through the set's own validation (``with_values``);
- :func:`explorer_scenario` makes the :class:`~alpc.simulation.Scenario`, with the duration capped
  at :data:`MAX_DURATION_S` so a page cannot ask for an hour-long run;
- :func:`explore` simulates and returns the traces (display units, thinned for the screen by the
  figures' min/max envelope, :class:`alpc.plotting.overview.Envelope`, which keeps every peak) and
  the metric table (the convertor's headline metrics, by their catalogue names and units), taken from
  :meth:`alpc.results.Result.summary` (one implementation for ``alpc simulate``, sweeps and here).
"""
from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from alpc.errors import ParameterError, ScenarioError
from alpc.parameters import SPECS_BY_NAME, ParameterSet, load_parameter_set
from alpc.models import CONVERTOR, model_of
from alpc.plotting.overview import PANELS as OVERVIEW_PANELS, Envelope
from alpc.simulation import Scenario, simulate

#: The paper's four design parameters, the explorer's default sliders.
PAPER_PARAMETERS = ("convertor.area_ratio", "convertor.stroke", "hydraulics.orifice_diameter", "supply.pressure")

#: Longest scenario the page may ask for [s]: many cycles, yet short enough for the page to answer a
#: slider at once (docs/explore.md, "Speed").
MAX_DURATION_S = 120.0
DEFAULT_DURATION_S = 30.0  # as `alpc simulate`: ten strokes of the paper's design

#: Slider spans of the paper's parameters in display units (start, end, step): the paper's studies
#: and their finer grids with a margin, inside each parameter's allowed range.
PAPER_SPANS = {"convertor.area_ratio": (3.0, 16.0, 0.5), "convertor.stroke": (300.0, 1500.0, 10.0),
               "hydraulics.orifice_diameter": (1.0, 6.0, 0.1), "supply.pressure": (0.2, 1.0, 0.01)}

#: Curves the page draws, the overview's panels (alpc.plotting.overview.PANELS): (panel key,
#: y-axis title with the unit, signals). Torque and speed as the paper's Figures 7-8, then the
#: pressures and the piston.
PANELS = tuple((key, label, names) for key, (label, names) in
               zip(("torque", "speed", "oil", "air", "piston"), OVERVIEW_PANELS))

#: Metric table rows, the convertor's headline metrics: (name, label, unit) from its catalogue.
METRIC_ROWS = tuple((name, CONVERTOR.catalogue[name].label or name.replace("_", " "), CONVERTOR.catalogue[name].unit)
                    for name in CONVERTOR.headline)

#: Points per trace sent to the browser: the min/max envelope of the 1 ms samples, two points per
#: pixel column of a full-HD-wide plot.
SCREEN_POINTS = 2400


@dataclass(frozen=True)
class SliderRange:
    """A slider for one float parameter, in its display unit: ``start``, ``end``, ``step``,
    ``value``; ``unit`` and ``allowed`` (the catalogue's range text) label it."""

    name: str
    start: float
    end: float
    step: float
    value: float
    unit: str
    allowed: str


@dataclass(frozen=True)
class Trace:
    """One curve in display units: ``t`` [s], ``y`` [``unit``]."""

    name: str
    t: np.ndarray
    y: np.ndarray
    unit: str


@dataclass(frozen=True)
class Metric:
    """One row of the metric table; ``value`` is None when the run has too few cycles."""

    key: str
    label: str
    value: float | None
    unit: str


@dataclass(frozen=True)
class Exploration:
    """What the page shows for one design: the traces by signal name, the metric rows, the
    summary they came from, and the time the simulation (with its summary) took [s]."""

    parameters: ParameterSet
    scenario: Scenario
    traces: dict[str, Trace]
    metrics: tuple[Metric, ...]
    summary: dict[str, Any]
    simulation_time_s: float
    result: Any

    def metric(self, key: str) -> float | None:
        return next(m.value for m in self.metrics if m.key == key)

    def parameters_toml(self) -> str:
        """The design as a parameter file that ``alpc simulate --params`` reads."""
        return self.parameters.to_toml()

    def data_csv(self) -> bytes:
        """Every signal at every sample, as ``alpc simulate`` writes ``timeseries.csv``."""
        from alpc.io.outputs import write_table_csv

        with tempfile.TemporaryDirectory(prefix="alpc-explore-") as folder:
            path = Path(folder) / "timeseries.csv"
            write_table_csv(self.result.to_dataframe(), path)
            return path.read_bytes()


def _nice_step(span: float) -> float:
    """A 1-2-5 step giving about 200 slider positions over ``span``."""
    raw = span / 200.0
    power = 10.0 ** math.floor(math.log10(raw))
    return float(f"{next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw):.1g}")


def slider_range(pset: ParameterSet, name: str) -> SliderRange:
    """The slider of float parameter ``name``: the paper's span for the paper's four, otherwise a
    quarter to four times the current value, always inside the allowed range."""
    from alpc.parameters.units import from_si

    spec = SPECS_BY_NAME.get(name)
    if spec is None or spec.kind != "float":
        raise ParameterError(f"{name} must be a float parameter of the catalogue to get a slider")
    value = from_si(pset[name], spec)
    low = from_si(spec.low, spec) if math.isfinite(spec.low) else -math.inf
    high = from_si(spec.high, spec) if math.isfinite(spec.high) else math.inf
    if name in PAPER_SPANS:
        start, end, step = PAPER_SPANS[name]
    else:
        start, end = sorted((value / 4.0, value * 4.0)) if value != 0.0 else (-1.0, 1.0)
        step = None
    # keep a margin from an exclusive bound (sliders include their ends)
    if start < low or (start == low and not spec.low_inclusive):
        start = low if spec.low_inclusive else low + 0.01 * (value - low)
    if end > high or (end == high and not spec.high_inclusive):
        end = high if spec.high_inclusive else high - 0.01 * (high - value)
    step = step or _nice_step(end - start)
    start, end = min(start, value), max(end, value)
    return SliderRange(name, start, end, step, value, spec.display_unit, spec.range_text())


def apply_changes(base: ParameterSet, changes: Mapping[str, Any], origin: str = "explorer") -> ParameterSet:
    """``base`` with the page's values: floats in each parameter's display unit, bools, choice
    text. Everything goes through :meth:`ParameterSet.with_values` (range and consistency checks);
    unknown names are refused there with suggestions."""
    texts = {}
    for name, value in changes.items():
        spec = SPECS_BY_NAME.get(name)
        if spec is not None and spec.kind in ("float", "float_or_auto"):
            if spec.kind == "float_or_auto" and isinstance(value, str) and value.strip().lower() == "auto":
                value = "auto"
            else:  # a number only: the page never hands unit text (or anything else) to the parser
                try:
                    number = float(value) if not isinstance(value, bool) else math.nan
                except (TypeError, ValueError):
                    number = math.nan
                if not math.isfinite(number):
                    expected = "a number" + (" or auto" if spec.kind == "float_or_auto" else "")
                    raise ParameterError(f"{name} = {value!r} must be {expected} in "
                                         f"{spec.display_unit or 'no unit'} (from {origin})")
                value = f"{number!r} {spec.display_unit}".strip()
        texts[name] = value
    return base.with_values(texts, origin=origin, numbers_are_si=False)


def explorer_scenario(duration: float = DEFAULT_DURATION_S, origin: str = "the page") -> Scenario:
    """The scenario of one page run: ``duration`` [s], at most :data:`MAX_DURATION_S`; the other
    settings are ``alpc simulate``'s defaults, so the page's numbers are the command's. ``origin``
    names where the duration came from (the page, or ``--duration``)."""
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not duration <= MAX_DURATION_S:
        raise ScenarioError(f"scenario duration = {duration!r} s must be at most {MAX_DURATION_S:g} s in the "
                            f"explorer (from {origin}); use alpc simulate for longer runs")
    return Scenario(duration=float(duration))


def explore(parameters: ParameterSet | str = "paper", scenario: Scenario | None = None) -> Exploration:
    """Simulate ``parameters`` (a set, or the name/path of one) over ``scenario`` (default
    :func:`explorer_scenario`) and return what the page shows. Raises ParameterError/ScenarioError
    for bad input, SolverError if the run fails."""
    if not isinstance(parameters, ParameterSet):
        parameters = load_parameter_set(parameters)
    if model_of(parameters) is not CONVERTOR:
        raise ParameterError(f"the explorer shows the convertor, but parameter set {parameters.label!r} is for the "
                             f"{model_of(parameters).name} model; alpc simulate --params {parameters.name} runs it")
    scenario = scenario or explorer_scenario()
    if scenario.duration > MAX_DURATION_S:
        explorer_scenario(scenario.duration)  # the explorer's own cap, with its message
    started = time.perf_counter()
    result = simulate(parameters, scenario)
    summary = result.summary()
    elapsed = time.perf_counter() - started
    shown = [name for _, _, names in PANELS for name in names]
    # one time axis for every trace; whole buckets of at least one sample leave fewer than one over
    screen = Envelope(max(1, len(result.t) // (SCREEN_POINTS // 2)))
    screen.add(result.t, {name: result.display(name)[0] for name in shown})
    t, values = screen.result()
    traces = {name: Trace(name, t, values[name], result.display_units[name][0]) for name in shown}
    metrics = tuple(Metric(key, label, None if summary.get(key) is None else float(summary[key]), unit)
                    for key, label, unit in METRIC_ROWS)
    return Exploration(parameters, scenario, traces, metrics, summary, elapsed, result)
