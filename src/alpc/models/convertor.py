"""The convertor alone, declared (:data:`CONVERTOR`): the paper's test station, an ideal or
regulated air supply, the ALPC and its oil circuit, the motor and its load.

Its scenario (:class:`Scenario`) is a duration with an optional input schedule; its summary the
per-cycle statistics of :mod:`alpc.analysis.summary`; its figure the overview of
:mod:`alpc.plotting.overview`.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from alpc.analysis.design_metrics import METRICS, design_metrics
from alpc.analysis.summary import ConvertorStatistics
from alpc.errors import ScenarioError
from alpc.io.report import count_text
from alpc.model import layout as L
from alpc.model.derived import initial_state, input_states, pack
from alpc.models.declaration import Model, RunPlan
from alpc.parameters.schedule import normalise_schedule
from alpc.plotting.overview import draw_overview
from alpc.solver.integrate import CompiledSystem

#: [s] the coarsest sample step the summary and the design metrics are taken at: a coarser output
#: step only thins the stored samples (the metrics need >= 1 kHz, docs/theory/outputs_and_metrics.md)
METRIC_STEP = 1e-3

#: the buffer CVODE passes to the convertor's callbacks: packed parameters, then signal scratch
N_BUFFER = L.N_PARAMS + L.N_SIGNALS


def metric_stride(step: float) -> int:
    """The smallest whole k for which ``step / k`` [s] is at most :data:`METRIC_STEP`."""
    return max(1, math.ceil(step / METRIC_STEP - 1e-9))


@dataclass(frozen=True)
class Scenario:
    """What is run. ``duration`` [s]; ``output_step`` [s] between stored samples (1 ms resolves
    the valve reversals; metrics need >= 1 kHz, docs/theory/outputs_and_metrics.md#metrics, so a
    coarser step only thins the samples: the summary and design metrics are still taken at
    :data:`METRIC_STEP`); ``rtol`` and ``atol`` (relative to each state's scale) are the
    integrator tolerances. ``inputs``: an input schedule, ``(time [s], {"supply_pressure_gauge":
    Pa, "load_torque": N m})`` rows whose values hold from their time on
    (:mod:`alpc.parameters.schedule`; ``alpc simulate --input FILE.csv``); the sample at a
    change's time still shows the values before it; the result's parameters are those in force at
    t = 0. ``cycles``: end the run once that many complete cycles after the first (start-up) one
    are done (the averaging window, docs/theory/outputs_and_metrics.md), at the first sample after
    the reversal that closes the last; ``duration`` is then the time limit, and a design that has
    fewer cycles by then says so in its summary's ``note``."""

    duration: float = 30.0
    output_step: float = 1e-3
    rtol: float = 1e-6
    atol: float = 1e-6
    max_steps: int = 200_000
    inputs: tuple = ()
    cycles: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "inputs", normalise_schedule(self.inputs))
        if self.cycles is not None and (isinstance(self.cycles, bool) or not isinstance(self.cycles, int)
                                        or not 1 <= self.cycles <= 10_000):
            raise ScenarioError(f"scenario cycles = {self.cycles!r} must be a whole number from 1 to 10000 (the "
                                f"complete cycles after start-up to end at), or absent (end at the duration)")

        def bad(name, value, expected):
            raise ScenarioError.invalid("scenario", name, value, f"must be {expected}")

        for name in ("duration", "output_step", "rtol", "atol"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                bad(name, value, "a finite number")
        if not 0.0 < self.duration <= 3600.0:
            bad("duration", self.duration, "> 0 s and <= 3600 s")
        if not 0.0 < self.output_step <= self.duration:
            bad("output_step", self.output_step, f"> 0 s and <= the duration ({self.duration:g} s)")
        if self.duration / self.output_step > 5e6:
            bad("output_step", self.output_step, "large enough for at most 5 million samples")
        if not 1e-12 <= self.rtol <= 1e-2:
            bad("rtol", self.rtol, "between 1e-12 and 1e-2")
        if not 1e-14 <= self.atol <= 1e-2:
            bad("atol", self.atol, "between 1e-14 and 1e-2")
        if self.inputs and self.inputs[-1][0] >= self.duration:
            requirement = (f"has a change at t = {self.inputs[-1][0]:g} s, which must be earlier than the duration "
                           f"({self.duration:g} s)")
            raise ScenarioError(f"scenario inputs {requirement}", field="inputs", requirement=requirement)

    def to_dict(self) -> dict:
        return {"kind": "convertor", **asdict(self)}

    def describe(self) -> str:
        """What one run is, for a console line: "30 s", or "3 cycles (at most 120 s)"."""
        if self.cycles is not None:
            return f"{count_text(self.cycles, 'cycle')} after start-up (at most {self.duration:g} s)"
        return f"{self.duration:g} s"

    def command_options(self) -> list[str]:
        """The ``alpc simulate`` options that run this scenario again (those not at their default)."""
        default = Scenario()
        options = []
        if self.duration != default.duration:
            options.append(f"--duration {self.duration:g}s")
        if self.output_step != default.output_step:
            options.append(f"--output-step {self.output_step:g}s")
        if self.cycles is not None:
            options.append(f"--cycles {self.cycles}")
        return options

    @property
    def stored_step(self) -> float:
        """[s] between stored samples."""
        return self.output_step


TABLE_KEYS = ("duration", "output_step", "rtol", "atol", "max_steps", "cycles")


def parse_table(table, origin: str, duration: float | None = None) -> Scenario:
    """A spec's ``[scenario]`` table (duration and output_step as times; rtol, atol, max_steps) ->
    :class:`Scenario`; ``duration`` [s], when given, overrides the file's (the ``--duration``
    option)."""
    import difflib

    from alpc.parameters.units import to_seconds

    if not isinstance(table, dict):
        raise ScenarioError(f"[scenario] in {origin} must be a table")
    fields = {}
    for key, raw in table.items():
        where = f"{origin} [scenario] {key}"
        if key not in TABLE_KEYS:
            close = difflib.get_close_matches(key, TABLE_KEYS, n=2, cutoff=0.6)
            hint = f"; did you mean {', '.join(close)}?" if close else f"; expected {', '.join(TABLE_KEYS)}"
            raise ScenarioError(f"unknown key {key!r} in {origin} [scenario]{hint}")
        if key in ("duration", "output_step"):
            fields[key] = to_seconds(raw, where, ScenarioError)
        elif key in ("max_steps", "cycles"):
            if isinstance(raw, bool) or not isinstance(raw, int) or raw < 1:
                raise ScenarioError(f"{where} = {raw!r} must be an integer >= 1")
            fields[key] = raw
        elif isinstance(raw, (int, float)) and not isinstance(raw, bool):
            fields[key] = float(raw)
        else:
            raise ScenarioError(f"{where} = {raw!r} must be a number")
    if duration is not None:
        fields["duration"] = duration
    try:
        return Scenario(**fields)
    except ScenarioError as exc:  # said again about the key (or --duration) as written
        if exc.field == "duration" and duration is not None:
            raise exc.as_written("--duration", f"{duration:g} s") from None
        if exc.field in table:
            raise exc.as_written(f"{origin} [scenario] {exc.field}", repr(table[exc.field])) from None
        raise


def plan(scenario: Scenario, pset) -> RunPlan:
    """One integration over the duration, sampled at the output step or finer (at most
    :data:`METRIC_STEP`), with the input schedule's changes."""
    n_out = int(round(scenario.duration / scenario.output_step)) + 1
    stride = metric_stride(scenario.duration / max(n_out - 1, 1))
    grid = np.linspace(0.0, scenario.duration, (n_out - 1) * stride + 1)
    changes, current = [], pset
    for t_change, values in scenario.inputs:
        current = current.with_values(dict(values), origin=f"scenario inputs at t = {t_change:g} s")
        if t_change == 0.0:
            pset = current  # the values at the start are the run's parameters
        else:
            changes.append((t_change, pack(current), input_states(current)))
    until = None if scenario.cycles is None else 2 * scenario.cycles + 3  # r_0 .. r_2N+2 closes the Nth
    return RunPlan(grid=grid, parameters=pset, stride=stride, changes=tuple(changes), until_reversals=until)


def check(pset) -> None:
    """The convertor alone runs only the detailed convertor: the mean-value one is a car's."""
    from alpc.errors import ParameterError

    if pset["convertor.fidelity"] != "detailed":
        origin = pset.origins.get("convertor.fidelity", "")
        raise ParameterError(f"convertor.fidelity = {pset['convertor.fidelity']} must be detailed for the convertor "
                             f"alone" + (f" (from {origin})" if origin else "") + "; the mean-value convertor is a "
                             f"car's (docs/theory/mean_value.md): did you mean a car's set, such as city-car?")


def pack_buffer(pset, scenario=None) -> np.ndarray:
    """The convertor's whole buffer: the packed parameters (:func:`alpc.model.derived.pack`), then
    scratch for the signals."""
    buffer = np.zeros(N_BUFFER)
    buffer[:L.N_PARAMS] = pack(pset)
    return buffer


def _initial_state(pset, scenario=None) -> np.ndarray:
    return initial_state(pset)


def _callbacks() -> tuple[int, int]:
    """The convertor's rhs and root from the native image or numba (:mod:`alpc.solver.startup.compiled`)."""
    from alpc.solver.startup.compiled import convertor

    compiled = convertor()
    return compiled.rhs, compiled.root


def _newton() -> tuple[int, int, int, int]:
    """The convertor's structured Newton solver (:mod:`alpc.solver.structured`), loaded with the rest."""
    from alpc.solver.startup.compiled import convertor

    return convertor().newton


def _signals(t, Y, buffer, direction, previous, switched) -> np.ndarray:
    from alpc.solver.startup.compiled import convertor

    return convertor().signals(t, Y, buffer[:L.N_PARAMS], direction, previous, switched)


def console(summary: dict) -> list[str]:
    """The lines ``alpc simulate`` prints after its first."""
    s = summary
    inputs = s["scenario"].get("inputs") or ()
    schedule = []
    if inputs:
        from alpc.parameters import SPECS_BY_NAME
        from alpc.parameters.units import format_quantity

        schedule = ["  input schedule: " + "; ".join(
            f"from t = {t:g} s " + ", ".join(f"{name} = {format_quantity(value, SPECS_BY_NAME[name])}"
                                             for name, value in values) for t, values in inputs)]
    if s.get("torque_mean") is None:
        return schedule + [f"  {s['note']}"]
    return schedule + [f"  over {count_text(s['metric_cycles'], 'cycle')} after start-up (period {s['cycle_period']:.3f} s):",
            f"  torque {s['torque_mean']:.4g} N m (variance {s['torque_variance']:.4g} (N m)^2)",
            f"  speed  {s['speed_mean']:.5g} r/min (variance {s['speed_variance']:.4g} (r/min)^2)",
            f"  flow   {s['flow_mean']:.4g} L/min (variance {s['flow_variance']:.4g} (L/min)^2)",
            f"  peak delivery pressure {s['pressure_max']:.4g} MPa gauge; air used {s['air_mass_used']:.4g} kg"] + (
                [f"  note: {s['note']}"] if s.get("note") else [])


def _notes(pset) -> dict:
    if pset["accumulator.enabled"]:
        return {}
    return {name: "accumulator disabled: zero"
            for name in ("accumulator_oil_volume", "accumulator_flow", "accumulator_gas_pressure")}


CONVERTOR = Model(
    name="convertor",
    title="the air-liquid pressurization convertor on its test station",
    default_set="paper",
    system=CompiledSystem(L.CONVERTOR, _callbacks, min_buffer=N_BUFFER, newton=_newton),
    scenario=Scenario,
    default_scenario=Scenario,
    plan=plan,
    pack=pack_buffer,
    initial_state=_initial_state,
    signals=_signals,
    metrics=METRICS,
    statistics=ConvertorStatistics,
    row=design_metrics,
    draw=draw_overview,
    console=console,
    check=check,
    headline=("torque_mean", "torque_variance", "speed_mean", "speed_variance", "flow_mean", "flow_variance",
              "cycle_period", "pressure_max", "air_mass_per_cycle", "efficiency_shaft_over_air_exergy",
              "metric_cycles"),
    notes=_notes,
    scenario_table="scenario",
    parse_table=parse_table,
    warm_up=lambda: Scenario(duration=0.1),
    verb="simulated",
    figure_files=("overview.png",),
)
