"""drive(parameters, cycle) -> DriveResult: the composed car model on a drive cycle
(docs/theory/vehicle.md). The pipeline is the convertor's: parameters -> packed buffer -> solver
-> named signals, with the car's layout (``model.vehicle_layout``)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from alpc.errors import ParameterError, ScenarioError
from alpc.model import layout as L
from alpc.model import vehicle_layout as V
from alpc.parameters import ParameterSet, load_parameter_set
from alpc.vehicle.cycles import DriveCycle, load_cycle

SYSTEM_CALLBACKS = "alpc.solver.vehicle_callbacks"
MAX_STEP = 0.25  # [s] below the cycles' 1 s sampling, so no speed pulse is stepped over


@dataclass
class DriveResult:
    """One drive: ``t`` [s]; ``signals`` (states, quadratures and derived signals by name, SI, see
    ``units``); ``quadratures`` at the end; the parameters, the cycle and solver statistics."""

    t: np.ndarray
    signals: dict
    units: dict
    quadratures: dict
    parameters: ParameterSet
    cycle: DriveCycle
    statistics: dict = field(default_factory=dict)
    initial_state: dict = field(default_factory=dict)

    def __getitem__(self, name):
        return self.signals[name]

    def truncated(self, t_end: float) -> "DriveResult":
        """The drive up to ``t_end`` [s] (the end of a range run); quadratures taken there."""
        k = int(np.searchsorted(self.t, t_end, side="right"))
        signals = {n: s[:k] for n, s in self.signals.items()}
        quads = {s.name: float(signals[s.name][-1]) for s in V.QUADRATURES}
        return DriveResult(self.t[:k], signals, self.units, quads, self.parameters, self.cycle,
                           self.statistics, self.initial_state)


def check_drive_parameters(pset) -> None:
    """Consistency the car needs beyond each parameter's range (one clear error each)."""
    def fail(name, message):
        origin = pset.origins.get(name, "")
        raise ParameterError(f"{name} = {pset.quantity_text(name)} {message}" + (f" (from {origin})" if origin else ""))

    p_max = pset["regulator.max_set_pressure"]
    if p_max + pset["regulator.band"] >= pset["tank.initial_pressure"]:
        fail("regulator.max_set_pressure", f"must be below tank.initial_pressure = "
             f"{pset.quantity_text('tank.initial_pressure')} less regulator.band")
    if pset["regulator.min_set_pressure"] >= p_max:
        fail("regulator.min_set_pressure", f"must be below regulator.max_set_pressure = {pset.quantity_text('regulator.max_set_pressure')}")
    if pset["supply.regulator"] != "dynamic":
        fail("supply.regulator", "must be dynamic for a car (the tank regulator fills the supply line)")


def drive(parameters: ParameterSet | str = "city-car", cycle: DriveCycle | str = "wltc-class1",
          repeat: int = 1, output_step: float = 0.1, rtol: float = 1e-5, atol: float = 1e-6,
          drive_on: bool = True, initial_speed: float = 0.0, max_steps: int = 5_000_000,
          stop=None) -> DriveResult:
    """Drive ``cycle`` ``repeat`` times with the car of ``parameters``.

    ``output_step`` [s] between stored samples; ``rtol``/``atol`` as in ``simulate``;
    ``drive_on = False`` shuts the regulator and the brakes (a coast-down from ``initial_speed``
    [m/s]). Each repeat is one integration continued from the last (states, integrals and valve
    mode); ``stop(result)`` (optional) is asked after each repeat and ends the drive when true.
    Raises ParameterError/ScenarioError/DataError for bad input, SolverError on failure.
    """
    from alpc.model.vehicle_derived import initial_vehicle_state, pack_vehicle
    from alpc.model.vehicle_system import signals_on_samples
    from alpc.solver.integrate import CompiledSystem, integrate

    pset = parameters if isinstance(parameters, ParameterSet) else load_parameter_set(parameters)
    check_drive_parameters(pset)
    base = cycle if isinstance(cycle, DriveCycle) else load_cycle(cycle)
    if not (isinstance(repeat, int) and repeat >= 1):
        raise ScenarioError(f"repeat = {repeat!r} must be a whole number >= 1")
    if not (0.0 < output_step <= 10.0 and math.isfinite(output_step)):
        raise ScenarioError(f"output_step = {output_step!r} must be > 0 s and <= 10 s")
    n_out = int(math.floor(base.duration / output_step + 1e-9)) + 1
    t_local = np.linspace(0.0, (n_out - 1) * output_step, n_out)
    buffer = pack_vehicle(pset, base.time, base.speed, drive_on=drive_on)
    y0 = initial_vehicle_state(pset, speed=initial_speed)
    system = CompiledSystem(V.STATES, V.QUADRATURES, SYSTEM_CALLBACKS, store_quadratures=True,
                            max_step=MAX_STEP)
    times, rows, sigs, directions = [], [], [], []
    totals: dict = {}
    y_start = y0
    result = None
    for k in range(repeat):
        raw = integrate(None, y_start, t_local, rtol=rtol, atol_scale=atol, max_steps=max_steps,
                        system=system, buffer=buffer)
        sig = signals_on_samples(t_local, raw.y, buffer, raw.direction, raw.previous_direction, raw.switch_time)
        first = 0 if k == 0 else 1  # a repeat starts where the last ended: drop the shared sample
        times.append(t_local[first:] + k * (t_local[-1]))
        rows.append(raw.y[first:])
        sigs.append(sig[first:])
        directions.append(raw.direction[first:])
        raw.statistics["reversals"] = len(raw.reversal_times)
        for key, value in raw.statistics.items():
            totals[key] = totals.get(key, 0) + value
        # continue from here: states and integrals, and the valve mode in local time of the next repeat
        y_start = raw.y[-1].copy()
        buffer[L.K_MODE_DIRECTION] = raw.direction[-1]
        buffer[L.K_MODE_PREVIOUS] = raw.previous_direction[-1]
        buffer[L.K_MODE_SWITCH_TIME] = raw.switch_time[-1] - t_local[-1]
        if buffer[L.K_MODE_PENDING] > 0.5:  # a reversal due within the dead time: made at the restart
            buffer[L.K_MODE_PREVIOUS] = buffer[L.K_MODE_DIRECTION]
            buffer[L.K_MODE_DIRECTION] = -buffer[L.K_MODE_DIRECTION]
            buffer[L.K_MODE_SWITCH_TIME] = 0.0
            buffer[L.K_MODE_PENDING] = 0.0
        result = _assemble(pset, base.repeated(k + 1), times, rows, sigs, directions, totals, y0)
        if stop is not None and stop(result):
            break
    return result


def _assemble(pset, cycle, times, rows, sigs, directions, totals, y0) -> DriveResult:
    t = np.concatenate(times)
    Y = np.concatenate(rows)
    S = np.concatenate(sigs)
    signals, units = {}, {}
    for i, slot in enumerate(V.STATES + V.QUADRATURES):
        signals[slot.name], units[slot.name] = Y[:, i], slot.unit
    for i, slot in enumerate(V.SIGNALS):
        signals[slot.name], units[slot.name] = S[:, i], slot.unit
    signals["valve_direction"], units["valve_direction"] = np.concatenate(directions), ""
    quads = {s.name: float(Y[-1, V.N_STATES + i]) for i, s in enumerate(V.QUADRATURES)}
    return DriveResult(t, signals, units, quads, pset, cycle, dict(totals),
                       {s.name: float(y0[i]) for i, s in enumerate(V.STATES)})
