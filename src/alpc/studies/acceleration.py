"""The full-command drive of the car's performance tests (:mod:`alpc.analysis.performance`), run
for one parameter set: ``alpc performance``'s acceleration and top-speed drive, and the extra
drive of every design of a car's sweep, optimisation or sensitivity study with ``[drive]
acceleration = true`` (docs/drive.md#optimising-a-car). One function runs it for both, so the
sweep's ``acceleration_time_50`` is the performance test's, to the last bit.

The drive is from rest on the flat with a full tank (the set's ``tank.initial_pressure``), the
driver's demand at its maximum (a reference of 250 km/h), driven to its end even where the car
cannot follow (``stops = False``). Its samples are stored every 0.1 s. The set's fidelity
(``convertor.fidelity``) applies, as to every drive of the set.
"""
from __future__ import annotations

import math

from alpc.analysis import performance as P
from alpc.analysis.performance import ACCELERATION_METRICS, full_command_metrics
from alpc.models import DriveScenario
from alpc.simulation import simulate

#: the names of the extra columns, in table order
ACCELERATION_NAMES: tuple[str, ...] = tuple(m.name for m in ACCELERATION_METRICS)


def full_command_scenario() -> DriveScenario:
    """The full-command drive of the performance tests."""
    return DriveScenario(P.full_command_cycle(), 1, output_step=P.FULL_COMMAND_STEP, stops=False)


def full_command_drive(pset):
    """(the drive's Result, :func:`alpc.analysis.performance.full_command_metrics` of it) for a
    car's parameter set ``pset``."""
    result = simulate(pset, full_command_scenario())
    return result, full_command_metrics(result.t, result["vehicle_speed"])


def acceleration_metrics(pset) -> dict[str, float]:
    """The sweep row's columns of the full-command drive of ``pset``: {name of
    :data:`ACCELERATION_NAMES`: float}, NaN where a target speed is never reached."""
    _, numbers = full_command_drive(pset)
    return {name: math.nan if numbers[name] is None else float(numbers[name]) for name in ACCELERATION_NAMES}
