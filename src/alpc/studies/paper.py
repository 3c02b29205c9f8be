"""The paper's one-factor studies (its Figures 7-22) and studies on any grid.

Each study varies one parameter of the ``paper`` set, the others at the paper's defaults:
stroke 700/900/1100 mm, area ratio 6/8/10, orifice 2.5/3.0/3.5 mm, input pressure
0.5/0.6/0.7 MPa (docs/theory/expected_trends.md#the-papers-claims). ``run_study`` runs the paper's values and a finer grid through
:func:`alpc.studies.runner.run_designs` (parallel, optionally on Dask) and keeps the time curves of the
paper's values for the figures. Nothing is tuned per study.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from alpc.errors import ParameterError, ScenarioError
from alpc.parameters import ParameterSet, SPECS_BY_NAME, load_parameter_set
from alpc.parameters.units import to_si
from alpc.models import model_of_scenario
from alpc.simulation import Scenario, simulate

#: Every study run ends after this many complete cycles after the first (the averaging window), so
#: every design's averages rest on the same number of cycles ...
STUDY_CYCLES = 3
#: ... at the latest after this simulated time [s] (the slowest designs of the fine grids, area
#: ratio 4, cycle in about 14 s; a design that has fewer cycles by then says so in its row)
STUDY_DURATION = 60.0


@dataclass(frozen=True)
class StudyDefinition:
    """One of the paper's studies: which parameter, the paper's values and a finer grid
    (start, stop, count in ``unit``), and the paper's figures it reproduces."""

    key: str
    parameter: str
    symbol: str
    unit: str
    paper_values: tuple[float, ...]
    fine_grid: tuple[float, float, int]
    figures_curves: str
    figures_trends: str
    title: str

    @property
    def spec(self):
        return SPECS_BY_NAME[self.parameter]


STUDIES: dict[str, StudyDefinition] = {s.key: s for s in (
    StudyDefinition("stroke", "convertor.stroke", "L", "mm", (700.0, 900.0, 1100.0), (500.0, 1500.0, 11),
                    "Figures 7-8", "Figures 9-10", "piston stroke L"),
    StudyDefinition("area_ratio", "convertor.area_ratio", "n", "", (6.0, 8.0, 10.0), (4.0, 14.0, 11),
                    "Figures 11-12", "Figures 13-14", "area ratio n"),
    StudyDefinition("orifice", "hydraulics.orifice_diameter", "d_or", "mm", (2.5, 3.0, 3.5), (2.0, 4.5, 11),
                    "Figures 15-16", "Figures 17-18", "oil orifice d_or (the paper's R)"),
    StudyDefinition("input_pressure", "supply.pressure", "p_in", "MPa", (0.5, 0.6, 0.7), (0.4, 0.8, 9),
                    "Figures 19-20", "Figures 21-22", "input pressure p_in (gauge)"),
)}


#: Two grid values closer than this (relative) are one design: 0.5 + 0.1 MPa and 0.6 MPa differ
#: only by rounding (0.6000000000000001), far below any physical difference.
SAME_VALUE_RTOL = 1e-9


def unique_values(values, prefer=()) -> tuple[float, ...]:
    """``values`` sorted, with values within :data:`SAME_VALUE_RTOL` of each other kept once
    (as the one in ``prefer``, e.g. the paper's exact value, when there is one)."""
    kept: list[float] = []
    for v in sorted(float(x) for x in values):
        if kept and math.isclose(v, kept[-1], rel_tol=SAME_VALUE_RTOL, abs_tol=0.0):
            continue
        kept.append(v)
    return tuple(next((float(p) for p in prefer if math.isclose(p, v, rel_tol=SAME_VALUE_RTOL)), v) for v in kept)


def _quantity(value: float, unit: str) -> str:
    return f"{value:g} {unit}".strip() if unit else f"{value:g}"


def parse_values(study: StudyDefinition, text: str, base: ParameterSet | str = "paper") -> tuple[float, ...]:
    """``"500mm:1500mm:11"`` (start:stop:count, with units) or a comma list ``"700mm,0.9m"``
    -> SI values, each checked against the parameter's allowed range and the rules of ``base``."""
    origin = f"--values {text}"
    parts = [p.strip() for p in text.split(":")]
    if len(parts) == 3:
        try:
            count = int(parts[2])
        except ValueError:
            raise ScenarioError(f"--values {text!r}: the count after the second ':' must be a whole number") from None
        if count < 1:
            raise ScenarioError(f"--values {text!r}: the count must be at least 1")
        start, stop = (_si(study, p, origin) for p in parts[:2])
        values = tuple(np.linspace(start, stop, count)) if count > 1 else (start,)
    elif len(parts) == 1:
        values = tuple(_si(study, p, origin) for p in text.split(",") if p.strip())
    else:
        raise ScenarioError(f"--values {text!r} must be START:STOP:COUNT or a comma-separated list")
    if not values:
        raise ScenarioError(f"--values {text!r} gives no values")
    base = base if isinstance(base, ParameterSet) else load_parameter_set(base)
    for v in values:  # full validation, including combinations
        base.with_values({study.parameter: float(v)}, origin=origin)
    return values


def _si(study: StudyDefinition, text: str, origin: str) -> float:
    """One grid value -> SI. Dimensioned values need their unit, as everywhere (``700mm``, not
    ``700``); the area ratio is a plain number."""
    spec = study.spec
    has_unit = any(c.isalpha() for c in text.replace("e", "").replace("E", ""))
    if spec.si_unit and not has_unit:
        u = study.unit
        raise ParameterError(f"{spec.name} = {text} has no unit (from {origin}); write {text}{u}, e.g. "
                             f"--values {study.fine_grid[0]:g}{u}:{study.fine_grid[1]:g}{u}:{study.fine_grid[2]}")
    if not spec.si_unit:
        from alpc.parameters.units import QuantityTextError, read_number

        try:
            return read_number(text)  # not float(): it reads "8_0" as 80
        except QuantityTextError as exc:
            raise ParameterError(f"{spec.name} = {text!r} {exc} (from {origin})") from None
    return to_si(text, spec, origin)


@dataclass
class StudyResult:
    """A study's table (one row per value: parameter in SI, every design metric), the SI values
    run, which of them are the paper's, and the time-series results of the curve values."""

    study: StudyDefinition
    table: object  # pandas.DataFrame
    values: tuple[float, ...]
    paper_values: tuple[float, ...]
    curves: dict = field(default_factory=dict)  # SI value -> Result
    scenario: object = None  # the Scenario every run of the study used

    def parameter_column(self) -> str:
        from alpc.studies.runner import parameter_column

        return parameter_column(self.study.parameter)


def paper_values_si(study: StudyDefinition) -> tuple[float, ...]:
    """The paper's values of ``study`` in SI."""
    factor = to_si(f"1 {study.unit}", study.spec, "") if study.unit else 1.0
    return tuple(v * factor for v in study.paper_values)


def default_values(study: StudyDefinition, fine: bool = True) -> tuple[float, ...]:
    """The values a study runs by default [SI]: the paper's, plus the fine grid if ``fine``, each
    design once (:func:`unique_values`)."""
    paper = paper_values_si(study)
    factor = paper[0] / study.paper_values[0]
    grid = tuple(np.linspace(*study.fine_grid[:2], study.fine_grid[2]) * factor) if fine else ()
    return unique_values(paper + grid, prefer=paper)


def run_study(key: str, values=None, fine: bool = True, base: ParameterSet | str = "paper",
              duration: float = STUDY_DURATION, workers=None, scheduler=None, dask_local=None,
              progress: bool = True, curve_values=None, scenario=None) -> StudyResult:
    """Run study ``key`` on ``values`` (SI; default: the paper's values plus, if ``fine``, the fine
    grid). Time curves are kept for ``curve_values`` (default: the paper's values, or the given
    values when there are at most five, else the first, middle and last of them). ``scenario`` replaces ``Scenario(duration)``: a drive
    (:class:`alpc.DriveScenario`, with a car's base set) drives each design in the car, and its
    table holds the drive's metrics (no time curves: the car's model draws none for studies)."""
    from alpc.studies.runner import run_designs

    study = STUDIES[key]
    base = base if isinstance(base, ParameterSet) else load_parameter_set(base)
    paper = paper_values_si(study)
    if values is None:
        values = default_values(study, fine)
        curve_values = paper if curve_values is None else curve_values
    else:
        values = unique_values(values, prefer=paper)
        if curve_values is None:  # every value, or the ends and the middle of a longer grid
            curve_values = values if len(values) <= 5 else (values[0], values[len(values) // 2], values[-1])
    if scenario is None:
        scenario = Scenario(duration=duration, cycles=STUDY_CYCLES)
    elif not model_of_scenario(scenario).study_curves:
        curve_values = ()
    table = run_designs(base, [{study.parameter: v} for v in values], scenario=scenario, workers=workers,
                        scheduler=scheduler, dask_local=dask_local,
                        progress=f"alpc study {key}" if progress else False)
    curves = {v: simulate(base.with_values({study.parameter: v}), scenario) for v in curve_values}
    return StudyResult(study, table, values, tuple(v for v in paper if any(np.isclose(v, values))), curves,
                       scenario)
