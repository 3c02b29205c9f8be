"""The model declaration: everything alpc knows of a model, in one object.

A model is its compiled system (layout, packing, callbacks, for the solver), its scenario (what
one run of it is), its metric catalogue (every number its summary and tables report, with unit
and meaning: one name per quantity on every surface), the statistics that compute those numbers
from its samples as they arrive, its figures and its console lines. :func:`alpc.simulate`,
:class:`alpc.Result`, the summary, ``alpc simulate``'s streamed recording, the sweep runner and
the front ends all ask the declaration and never test what kind of model they have, so the
convertor (:mod:`alpc.models.convertor`) and the car (:mod:`alpc.models.car`) run through the
same code, and a third model is one more declaration (docs/architecture.md, "Adding a model").

Why a frozen dataclass of functions rather than a base class to subclass: a model has no state of
its own (a run's state lives in its scenario, buffer and statistics), and every field is named,
typed and checked once here, so a declaration that lacks something fails when it is made.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from alpc.analysis.catalogue import Metric  # noqa: F401  (declared with the metrics, re-exported)

@dataclass(frozen=True)
class RunPlan:
    """How one scenario of a model is integrated: ``grid`` the output times of one segment [s]
    from 0 (finer than the stored samples by ``stride``, so the statistics see every metric-step
    sample); ``segments`` integrations, each continuing the last from its end (states, integrals
    and valve mode; a car's repeated cycle), at times ``k * grid[-1]`` on; ``changes`` the input
    changes of the first segment ``(t [s], packed parameters, {state index: value})``; ``until_end``
    makes the run end at the statistics' end of run (a range run), checked after each segment;
    ``until_reversals`` ends it at the first sample at or after that many valve reversals (a number
    of complete cycles); ``parameters`` the set in force at t = 0."""

    grid: np.ndarray
    parameters: Any
    segments: int = 1
    stride: int = 1
    changes: tuple = ()
    until_end: bool = False
    until_reversals: int | None = None


@dataclass(frozen=True)
class Model:
    """A model, declared once (module docstring). Each callable's arguments:

    - ``check(pset)``: consistency the model needs beyond each parameter's range (raises
      ParameterError naming the parameter);
    - ``scenario``: the class of its runs; ``scenario(**options)`` makes one, ``default_scenario()``
      the default, and ``plan(scenario, pset) -> RunPlan`` says how to integrate it;
    - ``pack(pset, scenario) -> buffer`` (the solver's whole user data) and
      ``initial_state(pset, scenario) -> y0`` (states, or states and integrals);
    - ``signals(t, Y, buffer, direction, previous, switched) -> (len(t), len(layout.signals))``:
      the derived signals at stored samples with the valve mode in force;
    - ``statistics(pset, scenario)``: a fresh reducer with ``add(t, signals, reversals)`` (one
      block of samples [s, SI by name], and the valve reversals so far [s]), ``end()`` (for
      ``until_end`` runs: the time [s] the run ends at, or None) and ``finish(result) -> dict``
      (every summary metric of the catalogue by name, and the run's facts in ``result.run_info``);
    - ``row(result) -> {metric: float}``: every tabular metric of a run held in memory (sweeps);
    - ``draw(result, folder, summary, tail, prepared=None) -> [file names]``: its figures, written
      into ``folder`` (``result`` may hold only a min/max envelope of a long run, and ``tail`` its
      full-resolution end); a function of :mod:`alpc.plotting`, so that the figure's process
      (:class:`alpc.io.figure_process.FigureProcess`) unpickles it without loading the model;
    - ``console(summary) -> [lines]``: what ``alpc simulate`` prints after the first line.
    """

    name: str
    title: str
    default_set: str
    system: Any  # solver.CompiledSystem: layout, callbacks, tolerances' scales, maximum step
    scenario: type
    default_scenario: Callable[[], Any]
    plan: Callable[..., RunPlan]
    pack: Callable[..., np.ndarray]
    initial_state: Callable[..., np.ndarray]
    signals: Callable[..., np.ndarray]
    metrics: tuple
    statistics: Callable[..., Any]
    row: Callable[[Any], dict]
    draw: Callable[..., list]
    console: Callable[[dict], list]
    check: Callable[[Any], None] = lambda pset: None
    #: ``report(summary, figures) -> blocks`` (:mod:`alpc.io.report`'s block list) of a run's
    #: report, from its summary and its figures ({file name: PNG bytes}); None: the model has none
    report: Callable[[dict, dict], list] | None = None
    #: the table of a sweep, optimisation or sensitivity spec that holds this model's scenario
    #: ("scenario" or "drive"), read by ``parse_table(table, origin, duration) -> scenario``
    #: (``duration`` [s]: the ``--duration`` option, or None)
    scenario_table: str = "scenario"
    parse_table: Callable[..., Any] | None = None
    #: a tiny scenario run once per worker process, so that its compiled code is loaded before
    #: the designs come (a sweep's workers fork from a warmed parent)
    warm_up: Callable[[], Any] | None = None
    #: what a run of it is called in reports: "30 s simulated", "drive nedc x 1 driven"
    verb: str = "simulated"
    #: studies draw time curves (torque and speed) of its designs; a drive's are drawn by simulate
    study_curves: bool = True
    #: the files ``draw`` writes (what an error in drawing them names)
    figure_files: tuple = ()
    #: the metrics ``alpc simulate`` and the explorer show first, in order
    headline: tuple = ()
    #: signals named in the run but computed by the solver's event loop, not the model
    mode_signals: tuple = (("valve_direction", "", "+1: supply->chamber 1 (piston moves to +x); "
                                                    "-1: supply->chamber 2"),)
    #: notes added to a signal's description for a parameter set (pset -> {signal: note})
    notes: Callable[[Any], dict] = lambda pset: {}

    def __post_init__(self):
        names = [m.name for m in self.metrics]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"model {self.name}: metric names declared twice: {', '.join(twice)}")
        unknown = [n for n in self.headline if n not in names]
        if unknown:
            raise ValueError(f"model {self.name}: headline metrics not in the catalogue: {', '.join(unknown)}")
        slots = self.layout.slots
        # a metric may take a signal's name only as that signal's value at the end of the run, in its unit
        clash = sorted(n for n in set(slots) & set(names) if self.catalogue[n].unit != slots[n].display_unit)
        if clash:
            raise ValueError(f"model {self.name}: names used by a signal and a metric of another unit: "
                             f"{', '.join(clash)}")

    def __repr__(self) -> str:
        return f"<model {self.name}: {self.title}>"

    @property
    def layout(self):
        """The arrays (model.layout.Layout): states, quadratures, signals, packed parameters."""
        return self.system.layout

    @property
    def catalogue(self) -> dict[str, Metric]:
        """{name: Metric} in declaration order."""
        return {m.name: m for m in self.metrics}

    def metric_units(self, tabular_only: bool = True) -> dict[str, str]:
        """{metric: unit} of the metrics in a sweep's table (or of all of them)."""
        return {m.name: m.unit for m in self.metrics if m.tabular or not tabular_only}

    def tabular_metrics(self) -> tuple:
        """The metrics of a sweep's row, in table order."""
        return tuple(m for m in self.metrics if m.tabular)

    def stored_slots(self) -> tuple:
        """The slots of the stored samples, in the order of the solver's rows: the states, then the
        integrals when the model stores them at every sample."""
        layout = self.layout
        return layout.states + (layout.quadratures if self.system.store_quadratures else ())

    def signal_units(self) -> dict[str, tuple[str, str, float]]:
        """{signal: (SI unit, display unit, factor from SI)} of every named signal of a run, in
        the order of the time series' columns: stored states (and integrals), the mode signals,
        the derived signals."""
        out = {s.name: (s.unit, s.display_unit, s.display_factor) for s in self.stored_slots()}
        out.update({name: (unit, unit, 1.0) for name, unit, _ in self.mode_signals})
        out.update({s.name: (s.unit, s.display_unit, s.display_factor) for s in self.layout.signals})
        return out

    def make_scenario(self, scenario=None, **options):
        """``scenario`` if it is one of this model's, else one made from ``options``; refuses a
        scenario of another model, naming both."""
        from alpc.errors import ScenarioError

        if scenario is None:
            return self.scenario(**options) if options else self.default_scenario()
        if options:
            raise ScenarioError("give either a scenario or its fields as keywords, not both")
        if not isinstance(scenario, self.scenario):
            raise ScenarioError(f"a {type(scenario).__name__} cannot run the {self.name} model; its scenarios are "
                                f"{self.scenario.__name__}s (the parameter set says which model it is for)")
        return scenario

    def replace(self, **changes) -> "Model":
        """A copy with some fields changed (a test's variant, a model built on another)."""
        return dataclasses.replace(self, **changes)
