"""simulate(parameters, scenario) -> Result: one pipeline for every model (PyBaMM's Simulation,
kept to one function), parameters -> packed buffer -> solver -> named signals -> statistics.

The parameter set says which model it is for (:func:`alpc.models.model_of`); the model's
declaration says everything else: how to pack its buffer, how to integrate its scenario (one
segment with input changes for the convertor; a cycle driven again and again for the car, each
repeat continuing the last), how to name its samples and what its statistics compute from them.
:func:`run` is that loop, once; :func:`simulate` keeps the samples in memory, and
:func:`simulate_blocks` hands them out block by block so memory stays flat (``alpc simulate``'s
recording).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from alpc.analysis.fine_samples import SIGNALS as FINE_SIGNALS
from alpc.models import Model, Scenario, model_of  # noqa: F401  (Scenario: re-exported, alpc.Scenario)
from alpc.models.convertor import METRIC_STEP, metric_stride  # noqa: F401  (re-exported)
from alpc.models.summary import build_summary
from alpc.parameters import ParameterSet, load_parameter_set
from alpc.results import Result
from alpc.solver import integrate
from alpc.version import __version__

#: Samples per block handed out at a time (20 s at the convertor's 1 ms step, about 8 MB).
BLOCK_SAMPLES = 20_000


def parameter_set(parameters) -> ParameterSet:
    """A ParameterSet, or the one a name or path loads."""
    return parameters if isinstance(parameters, ParameterSet) else load_parameter_set(parameters)


def model_and_scenario(parameters, scenario=None, **options) -> tuple[ParameterSet, Model, Any]:
    """(set, model, scenario) of a run: the set's model, and its scenario (``scenario``, or one made
    from ``options``, or the model's default)."""
    pset = parameter_set(parameters)
    model = model_of(pset)
    return pset, model, model.make_scenario(scenario, **options)


@dataclass
class _Run:
    """What the loop gathers beside the samples."""

    reversal_times: list = field(default_factory=list)
    trigger_times: list = field(default_factory=list)
    reversal_quadratures: list = field(default_factory=list)
    statistics: dict = field(default_factory=dict)
    quadratures: np.ndarray | None = None
    last_sample: dict | None = None
    segments: int = 0
    stopped: float | None = None


def _named(model: Model, stored, modes, signals) -> dict[str, np.ndarray]:
    """States (and stored integrals), mode signals and derived signals of a block, by name (SI)."""
    out = {slot.name: stored[:, i] for i, slot in enumerate(model.stored_slots())}
    out.update({name: values for (name, _, _), values in zip(model.mode_signals, modes)})
    out.update({slot.name: signals[:, i] for i, slot in enumerate(model.layout.signals)})
    return out


def run(pset: ParameterSet, model: Model, scenario, on_block: Callable, *, block: int = BLOCK_SAMPLES,
        on_progress=None, on_fine: Callable | None = None) -> Result:
    """Integrate ``scenario`` of ``model`` with ``pset`` and hand the samples over in order:
    ``on_block(t, signals, reversals)`` with the stored samples of each block (times [s], SI arrays
    by name, the valve reversals so far [s]; reused after the call: copy what you keep) and, when
    the run is sampled finer than it stores, ``on_fine(t, signals)`` with every sample.

    Returns the run's Result without samples (``t`` and the signals empty): its reversal times,
    running integrals, solver statistics, parameters, scenario and its summary (``summary()``),
    computed from every sample at the metric step as they came."""
    model.check(pset)
    plan = model.plan(scenario, pset)
    pset = plan.parameters
    buffer = model.pack(pset, scenario)
    y = np.asarray(model.initial_state(pset, scenario), float)
    y0 = y.copy()
    statistics = model.statistics(pset, scenario)
    grid, stride, period = plan.grid, plan.stride, float(plan.grid[-1])
    packs = [buffer.copy() if plan.changes else buffer]  # the buffer in force from each change's first sample on
    bounds = [0]
    for t_change, packed, _ in plan.changes:
        changed = buffer.copy()
        changed[:len(packed)] = packed
        packs.append(changed)
        bounds.append(int(np.searchsorted(grid, t_change, side="right")))
    state = _Run()

    def deliver(t, signals, reversals):
        statistics.add(t, signals, reversals)
        if on_fine is not None and stride > 1:
            on_fine(t, signals)
        state.last_sample = {name: float(values[-1]) for name, values in signals.items()} if len(t) else \
            state.last_sample
        take = slice(None) if stride == 1 else np.rint(t / (grid[1] - grid[0])).astype(np.int64) % stride == 0
        on_block(t[take], {name: values[take] for name, values in signals.items()}, reversals)

    for k in range(plan.segments):
        offset, held = k * period, []
        before = list(state.reversal_times)

        def flush(first, Y, direction, previous, switched, reversal_times):
            t_local = grid[first:first + len(Y)]
            derived = np.empty((len(t_local), len(model.layout.signals)))
            ends = bounds[1:] + [first + len(t_local)]
            for packed, a, b in zip(packs, bounds, ends):  # each stretch with the parameters in force there
                a, b = max(a, first) - first, min(b, first + len(t_local)) - first
                if a < b:  # (the mode of each sample comes from the mode arrays, not the buffer)
                    derived[a:b] = model.signals(t_local[a:b], Y[a:b], packed, direction[a:b], previous[a:b],
                                                 switched[a:b])
            signals = _named(model, Y, (direction,), derived)
            t = t_local + offset
            if k > 0 and first == 0:  # a repeat starts where the last ended: drop the shared sample
                t, signals = t[1:], {name: values[1:] for name, values in signals.items()}
            reversals = before + [r + offset for r in reversal_times]
            if plan.until_end:
                held.append((t.copy(), {name: values.copy() for name, values in signals.items()}, reversals))
            else:
                deliver(t, signals, reversals)

        progress = None if on_progress is None else (lambda t_now, offset=offset: on_progress(t_now + offset))
        raw = integrate(model.system, buffer, y, grid, rtol=scenario.rtol, atol_scale=scenario.atol,
                        max_steps=scenario.max_steps, changes=plan.changes if k == 0 else (), on_progress=progress,
                        chunk=block, on_chunk=flush, until_reversals=plan.until_reversals)
        state.reversal_times += [r + offset for r in raw.reversal_times]
        state.trigger_times += [r + offset for r in raw.trigger_times]
        state.reversal_quadratures += raw.reversal_quadratures
        raw.statistics["reversals"] = len(raw.reversal_times)
        for key, value in raw.statistics.items():
            state.statistics[key] = state.statistics.get(key, 0) + value
        state.quadratures, state.segments = raw.quadratures, k + 1
        if plan.until_end:
            t_end = statistics.end(held)
            for t, signals, reversals in held:
                keep = len(t) if t_end is None else int(np.searchsorted(t, t_end, side="right"))
                if keep:
                    deliver(t[:keep], {name: values[:keep] for name, values in signals.items()},
                            [r for r in reversals if t_end is None or r <= t_end])
            if t_end is not None:
                state.stopped = float(t_end)
                break
        if len(raw.t) < len(grid):  # ended at its reversals: no next segment
            break
        y = raw.final_state  # the next repeat continues from here: states, integrals and valve mode
        modes = buffer[model.layout.modes:model.layout.modes + 4]
        modes[:] = raw.final_modes
        _continue_modes(modes, period)
    return _meta(model, pset, scenario, state, y0, statistics)


def _continue_modes(modes: np.ndarray, period: float) -> None:
    """The valve mode at the end of a segment, in the local time of the next: the last switch time
    shifts back by the segment's length, and a reversal due within the dead time is made at once."""
    modes[2] -= period
    if modes[3] > 0.5:
        modes[1], modes[0], modes[2], modes[3] = modes[0], -modes[0], 0.0, 0.0


def _quadrature_values(model: Model, state: _Run) -> dict[str, float]:
    if model.system.store_quadratures and state.last_sample is not None:  # where the run was cut, too
        return {slot.name: state.last_sample[slot.name] for slot in model.layout.quadratures}
    return {slot.name: float(state.quadratures[i]) for i, slot in enumerate(model.layout.quadratures)}


def _meta(model: Model, pset, scenario, state: _Run, y0, statistics) -> Result:
    units = {name: si for name, (si, _, _) in model.signal_units().items()}
    display = {name: (unit, factor) for name, (_, unit, factor) in model.signal_units().items()}
    descriptions = {s.name: s.description for s in model.stored_slots() + model.layout.signals}
    descriptions.update({name: text for name, _, text in model.mode_signals})
    for name, note in model.notes(pset).items():
        descriptions[name] += f" ({note})"
    quadrature_names = [s.name for s in model.layout.quadratures]

    def quad(vector):
        return {name: float(vector[i]) for i, name in enumerate(quadrature_names)}

    empty = np.empty(0)
    result = Result(t=empty, signals={name: empty for name in units}, units=units, descriptions=descriptions,
                    reversal_times=state.reversal_times, trigger_times=state.trigger_times,
                    quadratures=_quadrature_values(model, state),
                    reversal_quadratures=[quad(q) for q in state.reversal_quadratures],
                    statistics=state.statistics, parameters=pset, scenario=scenario, version=__version__,
                    model=model.name, display_units=display,
                    initial_state={s.name: float(y0[i]) for i, s in enumerate(model.layout.states)},
                    run_info={"segments": state.segments, "stopped": state.stopped,
                              "kept_samples": getattr(statistics, "kept_samples", 0)})
    summary = build_summary(model, result, statistics.finish(result))
    result.computed_summary = (result.t, summary)
    return result


def simulate(parameters: ParameterSet | str = "paper", scenario=None, *, on_progress=None,
             **scenario_options) -> Result:
    """Simulate the model the parameter set is for.

    ``parameters``: a :class:`~alpc.parameters.ParameterSet` or the name/path of one (``"paper"``:
    the convertor; ``"city-car"``: the car). ``scenario``: one of that model's scenarios
    (:class:`alpc.Scenario` for the convertor, :class:`alpc.DriveScenario` for the car), or its
    fields as keywords (``duration=20``, ``cycle="nedc"``). ``on_progress(t)``: called with the
    simulated time [s] at each valve event. The summary and the design metrics are taken at the
    metric step whatever the output step (a coarser step only thins the stored samples; the
    Result keeps the few signals the metrics need at the fine step in ``fine_samples``).
    Raises ParameterError/ScenarioError for bad input and SolverError if integration fails.
    """
    pset, model, scenario = model_and_scenario(parameters, scenario, **scenario_options)
    kept, fine = [], []
    fine_names = tuple(name for name in FINE_SIGNALS if name in model.signal_units())

    def on_block(t, signals, reversals):
        kept.append((t.copy(), {name: values.copy() for name, values in signals.items()}))

    def on_fine(t, signals):
        fine.append((t.copy(), {name: np.array(signals[name]) for name in fine_names}))

    meta = run(pset, model, scenario, on_block, on_progress=on_progress, on_fine=on_fine)
    result = _filled(meta, kept)
    if fine:
        from alpc.analysis.fine_samples import FineSamples

        fine_run = _filled(meta, fine)
        result.fine_samples = FineSamples(fine_run, result.t)
    return result


def _filled(meta: Result, blocks) -> Result:
    """``meta`` with the samples of ``blocks`` (its summary stays the run's)."""
    import dataclasses

    t = np.concatenate([b[0] for b in blocks]) if blocks else np.empty(0)
    names = blocks[0][1] if blocks else meta.signals
    signals = {name: np.concatenate([b[1][name] for b in blocks]) for name in names} if blocks else {}
    result = dataclasses.replace(meta, t=t, signals=signals)
    result.computed_summary = (t, meta.computed_summary[1])
    return result


def simulate_blocks(parameters: ParameterSet | str, scenario, on_block, *, block: int = BLOCK_SAMPLES,
                    on_progress=None, **scenario_options) -> Result:
    """Simulate like :func:`simulate`, but hand the stored samples to ``on_block(t, signals,
    reversals)`` (times [s], a dict of SI arrays named as in a Result, the valve reversals so far
    [s]) ``block`` samples at a time, in order, so memory stays flat whatever the duration. The
    arrays are reused after the call: copy what you keep.

    Returns the run's Result without samples (``t`` and the signals empty): its reversal times,
    running integrals, solver statistics, parameters, scenario and summary.
    """
    pset, model, scenario = model_and_scenario(parameters, scenario, **scenario_options)
    return run(pset, model, scenario, on_block, block=block, on_progress=on_progress)
