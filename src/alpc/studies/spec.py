"""Sweep specifications: a TOML file -> a base parameter set, a scenario and a list of designs.

A design is a dict {parameter name: SI value}. Three methods make them (docs/sweeps.md):
``grid`` (full factorial of per-parameter ranges or value lists, first parameter slowest),
``lhs`` (a seeded Latin hypercube, scipy.stats.qmc.LatinHypercube, over [min, max) ranges) and
``list`` (value lists of equal length, zipped). Everything is checked here, before any run:
unknown names and keys (with suggestions), units, each parameter's allowed range, empty grids,
bad TOML; the rules between parameters are checked per design by the runner.
"""
from __future__ import annotations

import difflib
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from alpc.errors import ParameterError, ScenarioError
from alpc.io.files import read_config
from alpc.parameters import SPECS_BY_NAME, ParameterSet, load_parameter_set
from alpc.parameters.renames import parameter_name
from alpc.parameters import check_value, suggest_parameter
from alpc.models import MODELS, Scenario, model_of, model_of_scenario
from alpc.io.columns import column

METHODS = ("grid", "lhs", "list")
#: The most designs a sweep (or a study's sample) may have: each checked design keeps its whole
#: parameter set (about 11 kB) until the sweep ends, so 10^5 designs take about 1 GB before a run,
#: and about a day of runs on one core at 30 s simulated each. Counted before any design is built.
MAX_DESIGNS = 100_000
_TABLES = ("sweep", "parameters", "scenario", "drive")
_SWEEP_KEYS = ("method", "base", "samples", "seed")
_RANGE_KEYS = ("min", "max", "points", "values", "scale")
DEFAULT_SEED = 1


@dataclass(frozen=True)
class ParameterRange:
    """How one parameter is swept: ``low``/``high`` [SI] with ``points`` (grid) or none (lhs), or
    explicit ``values`` [SI]; ``scale`` "linear" or "log" spacing/sampling."""

    name: str
    low: float | None = None
    high: float | None = None
    points: int | None = None
    values: tuple | None = None
    scale: str = "linear"


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep: where it came from, the method, the base set, the ranges, the scenario and
    the designs ({name: SI value}, in run order)."""

    origin: str
    method: str
    base: ParameterSet
    parameters: tuple[ParameterRange, ...]
    scenario: Scenario
    designs: tuple[dict[str, Any], ...]
    samples: int | None = None
    seed: int | None = None


def _bad_key(key: str, allowed, where: str) -> ScenarioError:
    close = difflib.get_close_matches(key, list(allowed), n=2, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else f"; expected {', '.join(allowed)}"
    return ScenarioError(f"unknown key {key!r} in {where}{hint}")


def settings_table(data: dict, tables, section: str, keys, origin: str) -> dict:
    """The ``[section]`` table of a spec, after checking that the spec has only ``tables`` and the
    section only ``keys`` (an unknown key names its close matches); one check for every spec kind."""
    for key in data:
        if key not in tables:
            raise _bad_key(key, tables, f"{origin} (top level)")
    settings = data.get(section, {})
    if not isinstance(settings, dict):
        raise ScenarioError(f"[{section}] in {origin} must be a table")
    for key in settings:
        if key not in keys:
            raise _bad_key(key, keys, f"{origin} [{section}]")
    return settings


MAX_SEED = 2**32 - 1  # numpy's and SALib's seeds


def _integer(value, what: str, minimum: int, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ScenarioError(f"{what} = {value!r} must be an integer >= {minimum}")
    if maximum is not None and value > maximum:
        raise ScenarioError(f"{what} = {value!r} must be an integer from {minimum} to {maximum}")
    return value


def _si_value(base: ParameterSet, name: str, raw, origin: str):
    """One spec value -> its SI value, checked against the parameter's own unit and allowed range.
    The rules between parameters (Coulomb <= static friction, ...) are checked per design when the
    designs are built (a design breaking one becomes an ``invalid`` row, or a refusal with
    ``--strict``), since a range valid on its own may hold both kinds of design."""
    return check_value(name, raw, origin, numbers_are_si=False)


def _flatten(table: dict, origin: str, prefix: str = "") -> dict[str, dict]:
    """``[parameters]`` entries by dotted name; nested tables ("convertor.stroke" written unquoted)
    are walked until a table holding range keys."""
    flat = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value and not set(value) & set(_RANGE_KEYS) \
                and all(isinstance(v, dict) for v in value.values()):
            flat.update(_flatten(value, origin, prefix=f"{name}."))
        else:
            flat[parameter_name(name, f"{origin} [parameters]")] = value
    return flat


def parse_range(base: ParameterSet, name: str, entry, origin: str, method: str) -> ParameterRange:
    """Check and convert one ``[parameters]`` entry for ``method``."""
    where = f"{origin} [parameters] {name}"
    if name not in SPECS_BY_NAME:
        raise ParameterError(f"unknown parameter {name!r} (from {origin} [parameters]){suggest_parameter(name)}")
    example = '{ min = "500 mm", max = "1500 mm", points = 5 } or { values = ["700 mm", "900 mm"] }'
    if not isinstance(entry, dict):
        raise ScenarioError(f"{where} = {entry!r} must be a table such as {example}")
    for key in entry:
        if key not in _RANGE_KEYS:
            raise _bad_key(key, _RANGE_KEYS, where)
    spec = SPECS_BY_NAME[name]
    scale = entry.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ScenarioError(f"{where}: scale = {scale!r} must be \"linear\" or \"log\"")
    if "values" in entry:
        if set(entry) - {"values"}:
            raise ScenarioError(f"{where}: give either values or min/max, not both")
        raw = entry["values"]
        if not isinstance(raw, list):
            raise ScenarioError(f"{where}: values = {raw!r} must be a list such as [\"700 mm\", \"900 mm\"]")
        if not raw:
            raise ScenarioError(f"empty grid: {where} has values = []")
        if len(raw) > MAX_DESIGNS:
            raise ScenarioError(f"{where}: values has {len(raw)} entries, more than {MAX_DESIGNS} designs")
        if method == "lhs":
            raise ScenarioError(f"{where}: a Latin hypercube needs {{ min = ..., max = ... }}, not values")
        values = tuple(_si_value(base, name, v, f"{where} values[{i}]") for i, v in enumerate(raw))
        return ParameterRange(name, values=values)
    if method == "list":
        raise ScenarioError(f"{where}: method = \"list\" needs {{ values = [...] }} for every parameter")
    missing = [k for k in ("min", "max") if k not in entry]
    if missing:
        raise ScenarioError(f"{where} lacks {' and '.join(missing)}; write it as {example}")
    if spec.kind not in ("float", "float_or_auto"):
        raise ScenarioError(f"{where}: {name} is a {spec.kind} parameter; list its values = [...]")
    low = _si_value(base, name, entry["min"], f"{where} min")
    high = _si_value(base, name, entry["max"], f"{where} max")
    if isinstance(low, str) or isinstance(high, str):
        raise ScenarioError(f"{where}: min and max must be quantities, not \"auto\"")
    if not low < high:
        raise ScenarioError(f"{where}: min = {entry['min']!r} must be less than max = {entry['max']!r}")
    if scale == "log" and low <= 0.0:
        raise ScenarioError(f"{where}: scale = \"log\" needs min > 0")
    points = None
    if method == "grid":
        if "points" not in entry:
            raise ScenarioError(f"{where} lacks points; a grid range is {{ min = ..., max = ..., points = N }}")
        points = entry["points"]
        if isinstance(points, int) and not isinstance(points, bool) and points <= 0:
            raise ScenarioError(f"empty grid: {where} has points = {points}")
        points = _integer(points, f"{where} points", 2, MAX_DESIGNS)
    elif "points" in entry:
        raise ScenarioError(f"{where}: points is for method = \"grid\"; a Latin hypercube takes the count "
                            f"from [sweep] samples")
    return ParameterRange(name, low=low, high=high, points=points, scale=scale)


def range_values(r: ParameterRange) -> tuple:
    """The grid values of one range [SI]: its value list, or ``points`` evenly spaced (linear or
    logarithmic) from low to high inclusive."""
    if r.values is not None:
        return r.values
    spaced = np.geomspace if r.scale == "log" else np.linspace
    values = spaced(r.low, r.high, r.points)
    values[0], values[-1] = r.low, r.high  # exact end points
    return tuple(float(v) for v in values)


def grid_designs(ranges, origin: str = "") -> list[dict[str, Any]]:
    """Full factorial over the ranges, the first range varying slowest; ``origin`` (the spec)
    names where a grid that is too large came from."""
    ranges = list(ranges)
    count = math.prod(len(r.values) if r.values is not None else r.points for r in ranges)  # nothing built yet
    if count > MAX_DESIGNS:
        shown = " x ".join(str(len(r.values) if r.values is not None else r.points) for r in ranges)
        where = f"{origin}: " if origin else ""
        raise ScenarioError(f"{where}the grid has {shown} = {count} designs, more than {MAX_DESIGNS}; use fewer "
                            f"points or method = \"lhs\"")
    names = [r.name for r in ranges]
    return [dict(zip(names, combo)) for combo in itertools.product(*(range_values(r) for r in ranges))]


def list_designs(ranges) -> list[dict[str, Any]]:
    """Designs from value lists of equal length, zipped: design k takes the k-th value of each."""
    ranges = list(ranges)
    lengths = {r.name: len(r.values) for r in ranges}
    if len(set(lengths.values())) > 1:
        shown = ", ".join(f"{n}: {k}" for n, k in lengths.items())
        raise ScenarioError(f"method = \"list\" needs value lists of one length; got {shown}")
    return [dict(zip(lengths, combo)) for combo in zip(*(r.values for r in ranges))]


def lhs_designs(ranges, samples: int, seed: int = DEFAULT_SEED) -> list[dict[str, Any]]:
    """``samples`` designs of a Latin hypercube (scipy.stats.qmc.LatinHypercube, scrambled, seeded
    with ``seed``): on each parameter, exactly one design falls in each of ``samples`` equal strata
    of [low, high) (of log(low)..log(high) for scale = "log")."""
    from scipy.stats import qmc

    ranges = list(ranges)
    samples = _integer(samples, "[sweep] samples", 1)
    if samples > MAX_DESIGNS:
        raise ScenarioError(f"[sweep] samples = {samples} must be at most {MAX_DESIGNS}")
    unit = qmc.LatinHypercube(d=len(ranges), rng=np.random.default_rng(seed)).random(samples)
    designs = [{} for _ in range(samples)]
    for j, r in enumerate(ranges):
        u = unit[:, j]
        column = r.low * (r.high / r.low) ** u if r.scale == "log" else r.low + u * (r.high - r.low)
        for design, value in zip(designs, column):
            design[r.name] = float(min(max(value, r.low), r.high))
    return designs


def _load_base(ref, origin: str, folder: Path) -> ParameterSet:
    if not isinstance(ref, str) or not ref.strip():
        raise ScenarioError(f"{origin} [sweep] base = {ref!r} must be a parameter set name or a .toml file")
    beside = folder / ref
    return load_parameter_set(str(beside) if ref.endswith(".toml") and beside.exists() else ref)


def metrics_of(scenario) -> tuple:
    """The metric columns of a scenario's designs as (name, unit, meaning): the tabular metrics of
    the catalogue of the model the scenario is for (``alpc.models``), then, for a drive with
    ``acceleration`` (``[drive] acceleration = true``), those of its full-command drive
    (:data:`alpc.analysis.performance.ACCELERATION_METRICS`)."""
    metrics = model_of_scenario(scenario).tabular_metrics()
    if getattr(scenario, "acceleration", False):
        from alpc.analysis.performance import ACCELERATION_METRICS

        metrics += ACCELERATION_METRICS
    return tuple((m.name, m.unit, m.meaning) for m in metrics)


def metric_units(scenario) -> dict[str, str]:
    """{metric name: table unit} of the metrics a scenario's designs report."""
    return {name: unit for name, unit, _ in metrics_of(scenario)}


class ScenarioMetrics:
    """For a spec with a ``scenario``: the units and table headers of the metrics its designs report
    (its model's), so optimisation and sensitivity specs name them one way."""

    @property
    def units(self) -> dict[str, str]:
        """{metric: table unit} of the scenario's metrics."""
        return metric_units(self.scenario)

    def column(self, metric: str) -> str:
        """The sweep-table header of ``metric``: ``torque_mean [N m]``, ``tank_exergy_per_distance [Wh/km]``."""
        return column(metric, self.units[metric])


def scenario_text(scenario) -> str:
    """What each design runs, for a report: "30 s simulated" or "drive wltc-class1 x 1 driven"."""
    return f"{scenario.describe()} {model_of_scenario(scenario).verb}"


def parse_run_scenario(data: dict, origin: str, base: ParameterSet, duration: float | None = None):
    """The scenario of a spec, in the table of the model its base set is for (``[scenario]`` for
    the convertor, ``[drive]`` for the car); ``duration`` [s] (``--duration``) overrides the
    convertor's. A table of another model is refused, saying which base set runs it."""
    model = model_of(base)
    for other in MODELS.values():
        if other is not model and other.scenario_table in data and other.scenario_table != model.scenario_table:
            raise ScenarioError(f"{origin} has a [{other.scenario_table}] table, which runs the {other.name} model, "
                                f"but its base set {base.label!r} is for the {model.name} model; use "
                                f"[{model.scenario_table}] or a base set for the {other.name} (such as "
                                f"{other.default_set})")
    return model.parse_table(data.get(model.scenario_table, {}), origin, duration)


def parse_sweep_spec(data: dict, origin: str = "sweep spec", folder: Path | str = ".",
                     duration: float | None = None) -> SweepSpec:
    """A sweep spec already read from TOML -> :class:`SweepSpec`; ``folder`` resolves a relative
    base file; ``duration`` [s] overrides ``[scenario] duration``. The scenario is in the table of
    the base set's model (:func:`parse_run_scenario`): ``[drive]`` for a car's set makes every
    design a drive."""
    for key in data:
        if key not in _TABLES:
            raise _bad_key(key, _TABLES, f"{origin} (top level)")
    sweep = data.get("sweep")
    if not isinstance(sweep, dict):
        raise ScenarioError(f"{origin} has no [sweep] table; it needs at least method = \"grid\", \"lhs\" or \"list\"")
    for key in sweep:
        if key not in _SWEEP_KEYS:
            raise _bad_key(key, _SWEEP_KEYS, f"{origin} [sweep]")
    method = sweep.get("method")
    if method not in METHODS:
        raise ScenarioError(f"{origin} [sweep] method = {method!r} must be one of {', '.join(METHODS)}")
    if method != "lhs":
        for key in ("samples", "seed"):
            if key in sweep:
                raise ScenarioError(f"{origin} [sweep] {key} is for method = \"lhs\", not {method!r}")
    base = _load_base(sweep.get("base", "paper"), origin, Path(folder))
    scenario = parse_run_scenario(data, origin, base, duration)
    table = data.get("parameters")
    if not isinstance(table, dict) or not table:
        raise ScenarioError(f"empty grid: {origin} has no [parameters] to sweep")
    ranges = tuple(parse_range(base, name, entry, origin, method)
                   for name, entry in _flatten(table, origin).items())
    samples = seed = None
    if method == "grid":
        designs = grid_designs(ranges, origin)
    elif method == "list":
        designs = list_designs(ranges)
    else:
        if "samples" not in sweep:
            raise ScenarioError(f"{origin} [sweep] needs samples = N for method = \"lhs\"")
        samples = _integer(sweep["samples"], f"{origin} [sweep] samples", 1, MAX_DESIGNS)
        seed = _integer(sweep.get("seed", DEFAULT_SEED), f"{origin} [sweep] seed", 0, MAX_SEED)
        designs = lhs_designs(ranges, samples, seed)
    return SweepSpec(origin=origin, method=method, base=base, parameters=ranges, scenario=scenario,
                     designs=tuple(designs), samples=samples, seed=seed)


def read_sweep_spec(path, duration: float | None = None) -> SweepSpec:
    """Read and check a sweep spec file (docs/sweeps.md); ``duration`` [s] overrides its scenario's."""
    path = Path(path)
    data = read_config(path, f"sweep spec {path}", ScenarioError)
    return parse_sweep_spec(data, origin=str(path), folder=path.parent, duration=duration)
