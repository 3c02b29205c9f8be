"""simulate(parameters, scenario) -> Result: the pipeline parameters -> packed model -> solver ->
named signals (PyBaMM's Simulation, kept to one function)."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from alpc.version import __version__
from alpc.errors import ScenarioError
from alpc.model import layout as L
from alpc.model.derived import initial_state, input_states, pack
from alpc.model.system import evaluate
from alpc.parameters import ParameterSet, load_parameter_set
from alpc.parameters.schedule import normalise_schedule
from alpc.results import Result
from alpc.solver import integrate


@dataclass(frozen=True)
class Scenario:
    """What is run. ``duration`` [s]; ``output_step`` [s] between stored samples (1 ms resolves
    the valve reversals; metrics need >= 1 kHz, docs/theory/outputs_and_metrics.md#metrics); ``rtol`` and ``atol`` (relative to
    each state's scale, layout.STATES) are the integrator tolerances. ``inputs``: an input
    schedule, ``(time [s], {"supply_pressure": Pa gauge, "load_torque": N m})`` rows whose values
    hold from their time on (:mod:`alpc.parameters.schedule`; ``alpc simulate --input FILE.csv``);
    the sample at a change's time still shows the values before it; the result's parameters are
    those in force at t = 0."""

    duration: float = 30.0
    output_step: float = 1e-3
    rtol: float = 1e-6
    atol: float = 1e-6
    max_steps: int = 200_000
    inputs: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "inputs", normalise_schedule(self.inputs))

        def bad(name, value, expected):
            raise ScenarioError(f"scenario {name} = {value!r} must be {expected}")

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
            raise ScenarioError(f"scenario inputs: the change at t = {self.inputs[-1][0]:g} s must be earlier "
                                f"than the duration ({self.duration:g} s)")

    def to_dict(self) -> dict:
        return asdict(self)


@njit(cache=True)
def _signals_on_samples(t, Y, P, direction, previous, switched):
    """Evaluate the model at every stored sample with the valve mode that was in force."""
    n = t.shape[0]
    sig = np.empty((n, L.N_SIGNALS))
    dy = np.empty(L.N_STATES)
    qd = np.empty(L.N_QUAD)
    Pk = P.copy()
    for k in range(n):
        Pk[L.K_MODE_DIRECTION] = direction[k]
        Pk[L.K_MODE_PREVIOUS] = previous[k]
        Pk[L.K_MODE_SWITCH_TIME] = switched[k]
        evaluate(t[k], Y[k], Pk, dy, qd, sig[k])
    return sig


def simulate(parameters: ParameterSet | str = "paper", scenario: Scenario | None = None, **scenario_options) -> Result:
    """Simulate the complete model.

    ``parameters``: a :class:`~alpc.parameters.ParameterSet` or the name/path of one.
    ``scenario``: a :class:`Scenario`, or its fields as keywords (``duration=20``).
    Raises ParameterError/ScenarioError for bad input and SolverError if integration fails.
    """
    pset = parameters if isinstance(parameters, ParameterSet) else load_parameter_set(parameters)
    if scenario is None:
        scenario = Scenario(**scenario_options)
    elif scenario_options:
        raise ScenarioError("give either a Scenario or its fields as keywords, not both")
    n_out = int(round(scenario.duration / scenario.output_step)) + 1
    t = np.linspace(0.0, scenario.duration, n_out)
    changes, current = [], pset
    for t_change, values in scenario.inputs:  # each row: a set with the new inputs, validated
        current = current.with_values(dict(values), origin=f"scenario inputs at t = {t_change:g} s")
        if t_change == 0.0:
            pset = current  # the values at the start are the run's parameters
        else:
            changes.append((t_change, pack(current), input_states(current)))
    P = pack(pset)
    y0 = initial_state(pset)
    raw = integrate(P, y0, t, rtol=scenario.rtol, atol_scale=scenario.atol, max_steps=scenario.max_steps,
                    changes=changes)
    sig = np.empty((n_out, L.N_SIGNALS))
    segments = [0] + [int(np.searchsorted(t, tc, side="right")) for tc, _, _ in changes] + [n_out]
    for P_k, a, b in zip([P] + [c[1] for c in changes], segments[:-1], segments[1:]):
        sig[a:b] = _signals_on_samples(t[a:b], raw.y[a:b], P_k, raw.direction[a:b], raw.previous_direction[a:b],
                                       raw.switch_time[a:b])

    signals, units, descriptions = {}, {}, {}
    for i, slot in enumerate(L.STATES):
        signals[slot.name], units[slot.name], descriptions[slot.name] = raw.y[:, i], slot.unit, slot.description
    signals["valve_direction"], units["valve_direction"] = raw.direction.copy(), ""
    descriptions["valve_direction"] = "+1: supply->chamber 1 (piston moves to +x); -1: supply->chamber 2"
    for i, slot in enumerate(L.SIGNALS):
        signals[slot.name], units[slot.name], descriptions[slot.name] = sig[:, i], slot.unit, slot.description
    if not pset["accumulator.enabled"]:
        for name in ("accumulator_oil_volume", "accumulator_flow", "accumulator_gas_pressure"):
            descriptions[name] += " (accumulator disabled: zero)"

    def quad(vector):
        return {slot.name: float(vector[i]) for i, slot in enumerate(L.QUADRATURES)}

    return Result(t=t, signals=signals, units=units, descriptions=descriptions,
                  reversal_times=list(raw.reversal_times), trigger_times=list(raw.trigger_times),
                  quadratures=quad(raw.quadratures),
                  reversal_quadratures=[quad(q) for q in raw.reversal_quadratures],
                  statistics=raw.statistics, parameters=pset, scenario=scenario, version=__version__)
