"""Optimisation specs: a TOML file -> parameter ranges, objectives, constraints and settings.

The file is written like a sweep spec (docs/sweeps.md): ``[optimize]`` (method, base, population,
generations, seed), ``[scenario]``, ``[parameters]`` (min/max ranges, ``scale = "log"``, parsed by
:func:`alpc.studies.spec.parse_range`), ``[objectives]`` (design-metric name = "min" or "max") and
an optional ``[constraints]`` (metric name = "<= 8 MPa", a quantity in the metric's unit). A
``[drive]`` table in place of ``[scenario]`` makes every design a drive of the car, and its metrics
(``range``, ``tank_exergy_per_distance``, ...) the ones to optimise (docs/drive.md#optimising-a-car). Every
mistake is found here, before any run (docs/optimisation.md).
"""
from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path

from alpc.analysis.design_metrics import METRIC_UNITS
from alpc.analysis.performance import ACCELERATION_METRICS
from alpc.errors import ScenarioError
from alpc.io.files import read_config
from alpc.parameters import ParameterSet
from alpc.parameters.renames import metric_name
from alpc.simulation import Scenario
from alpc.studies.spec import (MAX_DESIGNS, MAX_SEED, ParameterRange, ScenarioMetrics, _flatten, _integer,
                               _load_base, metric_units, parse_range, parse_run_scenario, settings_table)

METHODS = ("nsga2", "nsga3", "ga", "auto")
DIRECTIONS = ("min", "max")
_TABLES = ("optimize", "scenario", "drive", "parameters", "objectives", "constraints")
_OPTIMIZE_KEYS = ("method", "base", "population", "generations", "seed")
_CONSTRAINT = re.compile(r"^\s*(<=|>=)\s*(.+?)\s*$")
#: The largest population and number of generations (a run of 100 designs for 1000 generations is
#: already 10^5 runs, the limit of designs of any study, MAX_DESIGNS).
MAX_POPULATION = 10_000
MAX_GENERATIONS = 10_000
#: the metrics of a car design's acceleration test, there only with ``[drive] acceleration = true``
ACCELERATION_UNITS: dict[str, str] = {m.name: m.unit for m in ACCELERATION_METRICS}


@dataclass(frozen=True)
class Objective:
    """A design metric to minimise or maximise."""

    metric: str
    direction: str  # "min" or "max"


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` or ``metric >= bound``, the bound in the metric's table unit."""

    metric: str
    operator: str  # "<=" or ">="
    bound: float
    text: str      # as written, for the report


@dataclass(frozen=True)
class OptimizeSpec(ScenarioMetrics):
    """A parsed optimisation problem and its settings."""

    origin: str
    method: str  # the algorithm used: nsga2, nsga3 or ga (resolved from "auto"/the objective count)
    base: ParameterSet
    parameters: tuple[ParameterRange, ...]
    scenario: Scenario  # the base set's model's (alpc.models): a Scenario or a DriveScenario
    objectives: tuple[Objective, ...]
    constraints: tuple[Constraint, ...] = ()
    population: int = 40
    generations: int = 25
    seed: int = 1


def suggest_metric(name: str, units=METRIC_UNITS) -> str:
    close = difflib.get_close_matches(name, list(units), n=3, cutoff=0.5)
    if close:
        return f"; did you mean {', '.join(close)}?"
    if units is METRIC_UNITS:
        return "; the metric names are listed in docs/sweeps.md"
    return f"; this scenario's metrics are {', '.join(units)}"


def check_metric(name, where: str, units=METRIC_UNITS) -> str:
    """``name`` must be a metric of the table (without its unit): a design metric of the convertor,
    or one of ``units`` (the scenario's own, e.g. a drive's)."""
    if isinstance(name, str):
        name = metric_name(name, where)  # an old name, read for one more release
    if isinstance(name, str) and name not in units and name in ACCELERATION_UNITS:
        raise ScenarioError(f"{where}: {name} is a number of the car's acceleration test, which a design drives "
                            f"only with acceleration = true in [drive]; set acceleration = true in [drive] "
                            f"(with a car's base set, such as city-car)")
    if not isinstance(name, str) or name not in units:
        raise ScenarioError(f"{where}: unknown metric {name!r}{suggest_metric(str(name), units)}")
    return name


def parse_objectives(table, origin: str, units=METRIC_UNITS) -> tuple[Objective, ...]:
    if not isinstance(table, dict) or not table:
        example = next(iter(units))
        raise ScenarioError(f"{origin} has no [objectives]; write e.g. {example} = \"max\"")
    out = []
    for name, direction in table.items():
        name = check_metric(name, f"{origin} [objectives]", units)
        if direction not in DIRECTIONS:
            raise ScenarioError(f"{origin} [objectives] {name} = {direction!r} must be \"min\" or \"max\"")
        out.append(Objective(name, direction))
    return tuple(out)


def parse_bound(metric: str, text, where: str, units=METRIC_UNITS) -> tuple[str, float]:
    """``"<= 8 MPa"`` -> ("<=", 8.0) in the metric's table unit ``units[metric]``."""
    unit = units[metric]
    match = _CONSTRAINT.match(text) if isinstance(text, str) else None
    example = f"\"<= 8 {unit}\"" if unit != "-" else "\"<= 0.5\""
    if not match:
        raise ScenarioError(f"{where} = {text!r} must be a bound such as {example}")
    operator, quantity = match.groups()
    # a pressure's reference is part of the metric (pressure_max is gauge): the bound may repeat it
    unit, _, reference = unit.partition(" ")
    said = quantity.split()[-1] if quantity.split() and quantity.split()[-1] in ("gauge", "abs") else ""
    if said:
        if said != reference:
            raise ScenarioError(f"{where} = {text!r}: {metric} is {'not a pressure' if not reference else reference}; "
                                f"write it as {example}")
        quantity = quantity[:quantity.rindex(said)].strip()
    from alpc.parameters.units import MAX_VALUE_CHARS, QuantityTextError, parse_quantity

    if len(quantity) > MAX_VALUE_CHARS:
        raise ScenarioError(f"{where} = {text[:20]!r}... is {len(text)} characters long; write it as {example}")
    try:
        value = parse_quantity(quantity)  # one number and its unit: no arithmetic, no inf or nan
    except QuantityTextError as exc:
        raise ScenarioError(f"{where} = {text!r}: {quantity!r} {exc}; write it as {example}") from None
    except Exception:
        raise ScenarioError(f"{where} = {text!r}: {quantity!r} is not a quantity; write it as {example}") from None
    if unit == "-":
        if hasattr(value, "units") and not value.dimensionless:
            raise ScenarioError(f"{where} = {text!r}: {metric} is dimensionless; give a plain number ({example})")
        return operator, float(getattr(value, "magnitude", value))  # finite: parse_quantity refuses inf and nan
    if not hasattr(value, "units") or value.unitless:
        raise ScenarioError(f"{where} = {text!r} has no unit; {metric} is in {unit}, write it as {example}")
    try:
        bound = float(value.to(unit.replace("^", "**")).magnitude)
    except Exception:
        raise ScenarioError(f"{where} = {text!r} has the wrong unit: {metric} is in {unit}; "
                            f"write it as {example}") from None
    if not math.isfinite(bound):  # "<= 1e308 GPa": beyond a float in the metric's unit
        raise ScenarioError(f"{where} = {text!r} must be a finite bound; write it as {example}")
    return operator, bound


def parse_constraints(table, origin: str, units=METRIC_UNITS) -> tuple[Constraint, ...]:
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise ScenarioError(f"[constraints] in {origin} must be a table such as pressure_max = \"<= 8 MPa\"")
    out = []
    for name, text in table.items():
        name = check_metric(name, f"{origin} [constraints]", units)
        where = f"{origin} [constraints] {name}"
        operator, bound = parse_bound(name, text, where, units)
        out.append(Constraint(name, operator, bound, text.strip()))
    return tuple(out)


def parse_parameters(base: ParameterSet, table, origin: str) -> tuple[ParameterRange, ...]:
    """``[parameters]`` min/max ranges (``scale`` optional) or catalogues (``values``: the design
    takes one of them, e.g. standard strokes), checked by the sweep spec's parser."""
    if not isinstance(table, dict) or not table:
        raise ScenarioError(f"{origin} has no [parameters]; the search needs at least one "
                            f"{{ min = ..., max = ... }} range")
    ranges = []
    for name, entry in _flatten(table, origin).items():
        where = f"{origin} [parameters] {name}"
        if isinstance(entry, dict) and "points" in entry:
            raise ScenarioError(f"{where}: points is for a grid sweep; the optimiser searches "
                                f"{{ min = ..., max = ... }} or a catalogue {{ values = [...] }}")
        if isinstance(entry, dict) and "values" in entry:
            r = parse_range(base, name, entry, origin, "list")
            if any(isinstance(v, str) for v in r.values):
                raise ScenarioError(f"{where}: values = {entry['values']!r} must be quantities (a catalogue "
                                    f"of sizes such as [\"300 mm\", \"400 mm\"]), not choices")
            values = tuple(sorted(set(float(v) for v in r.values)))
            if len(values) < 2:
                raise ScenarioError(f"{where}: values = {entry['values']!r} must hold at least two different "
                                    f"values (one value is not a search: put it in the base set)")
            ranges.append(ParameterRange(name, low=values[0], high=values[-1], values=values))
            continue
        ranges.append(parse_range(base, name, entry, origin, "lhs"))
    return tuple(ranges)


def resolve_method(method, n_objectives: int, where: str) -> str:
    """nsga2 for 2-3 objectives, nsga3 for 4 and more, ga for a single objective."""
    if method not in METHODS:
        raise ScenarioError(f"{where} method = {method!r} must be one of {', '.join(METHODS)}")
    natural = "ga" if n_objectives == 1 else ("nsga2" if n_objectives <= 3 else "nsga3")
    if method == "auto":
        return natural
    if (method == "ga") != (n_objectives == 1):
        raise ScenarioError(f"{where} method = {method!r} does not fit {n_objectives} objective(s); "
                            f"use {natural!r} (or \"auto\")")
    return method


def parse_optimize_spec(data: dict, origin: str = "optimize spec", folder: Path | str = ".",
                        duration: float | None = None) -> OptimizeSpec:
    """An optimisation spec read from TOML -> :class:`OptimizeSpec` (``duration`` [s] overrides); its
    scenario is in the table of its base set's model (:func:`alpc.studies.spec.parse_run_scenario`)."""
    data = dict(data)
    labels = data.pop(_OVERRIDDEN, {})  # --population, --generations: named as the user wrote them
    settings = settings_table(data, _TABLES, "optimize", _OPTIMIZE_KEYS, origin)
    base = _load_base(settings.get("base", "paper"), origin, Path(folder))
    scenario = parse_run_scenario(data, origin, base, duration)
    units = metric_units(scenario)
    parameters = parse_parameters(base, data.get("parameters"), origin)
    objectives = parse_objectives(data.get("objectives"), origin, units)
    constraints = parse_constraints(data.get("constraints"), origin, units)
    method = resolve_method(settings.get("method", "auto"), len(objectives), f"{origin} [optimize]")
    population = _integer(settings.get("population", 40), labels.get("population", f"{origin} [optimize] population"),
                          4, MAX_POPULATION)
    generations = _integer(settings.get("generations", 25),
                           labels.get("generations", f"{origin} [optimize] generations"), 1, MAX_GENERATIONS)
    seed = _integer(settings.get("seed", 1), f"{origin} [optimize] seed", 0, MAX_SEED)
    if population * generations > MAX_DESIGNS:
        raise ScenarioError(f"{origin} [optimize]: population x generations = {population} x {generations} = "
                            f"{population * generations} designs, more than {MAX_DESIGNS}; make one of them smaller")
    return OptimizeSpec(origin, method, base, parameters, scenario, objectives, constraints, population,
                        generations, seed)


def read_optimize_spec(path, duration: float | None = None, population: int | None = None,
                       generations: int | None = None) -> OptimizeSpec:
    """Read and check an optimisation spec file (docs/optimisation.md); ``duration`` [s],
    ``population`` and ``generations`` override the file's."""
    path = Path(path)
    data = read_config(path, f"optimize spec {path}", ScenarioError)
    _override(data, population, generations)
    return parse_optimize_spec(data, origin=str(path), folder=path.parent, duration=duration)


#: ``alpc optimize paper``: the paper's four parameters over ranges wider than its studies.
PAPER_SPEC = {
    "optimize": {"method": "nsga2", "base": "paper", "population": 40, "generations": 25, "seed": 1},
    # every design averaged over the same three cycles after start-up, however slow it is
    "scenario": {"cycles": 3, "duration": "120 s"},
    "parameters": {"convertor.stroke": {"min": "0.5 m", "max": "1.5 m"},
                   "convertor.area_ratio": {"min": 4, "max": 14},
                   "hydraulics.orifice_diameter": {"min": "2 mm", "max": "4.5 mm"},
                   "supply.pressure": {"min": "0.4 MPa", "max": "0.8 MPa"}},
    "objectives": {"torque_mean": "max", "torque_cycle_variance": "min", "efficiency_shaft_over_air_exergy": "max"},
}


def paper_spec(duration: float | None = None, population: int | None = None,
               generations: int | None = None) -> OptimizeSpec:
    """The built-in ``paper`` problem, optionally smaller or shorter."""
    import copy

    data = copy.deepcopy(PAPER_SPEC)
    _override(data, population, generations)
    return parse_optimize_spec(data, origin="paper", duration=duration)


_OVERRIDDEN = object()  # key of the labels of the values an option put into the spec's data


def _override(data: dict, population, generations) -> None:
    settings = data.setdefault("optimize", {})
    if isinstance(settings, dict):
        for key, value in (("population", population), ("generations", generations)):
            if value is not None:
                settings[key] = value
                data.setdefault(_OVERRIDDEN, {})[key] = f"--{key}"
