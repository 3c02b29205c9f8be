"""The car's standard performance tests (docs/drive.md#performance-tests), as FASTSim and the
vehicle test codes report them, each a drive of the car on a full tank:

- acceleration: from rest with the driver's demand at its maximum; the time to 50 km/h (and to
  30 km/h);
- top speed: the same drive on the flat; the highest speed the car holds for a minute (the
  largest minimum of the speed over any :data:`HOLD_TIME` of the run);
- gradeability: the steepest grade on which the car holds 20 km/h for a minute, starting at that
  speed (within the SAE J2951 lower band, 3.2 km/h below), found by bisection to 0.25 %.

Every number of :data:`METRICS` is in ``performance.json``; a speed is in km/h, a grade in % (100
rise/run), a time in s. The drives themselves are run by ``alpc performance``
(:mod:`alpc.cli.performance`); this module holds their cycles and reads their speed traces. The
full-command drive's numbers (:data:`ACCELERATION_METRICS`, read by :func:`full_command_metrics`)
are also the columns of a car's sweep with ``[drive] acceleration = true``
(:mod:`alpc.studies.acceleration`, docs/drive.md#optimising-a-car).
"""
from __future__ import annotations

import math

import numpy as np

from alpc.analysis.catalogue import Metric

KMH = 1.0 / 3.6
ACCELERATION_TARGETS = (30.0, 50.0)  # [km/h]
FULL_COMMAND_SPEED = 250.0           # [km/h] a reference no car of this kind reaches: the driver's command saturates
FULL_COMMAND_DURATION = 240.0        # [s]
HOLD_TIME = 60.0                     # [s]
GRADE_SPEED = 20.0                   # [km/h]
GRADE_RESOLUTION = 0.25              # [%]
MAX_GRADE_PERCENT = 30.0             # [%] the steepest grade a cycle may carry (parameters.cycles.MAX_GRADE)
FULL_COMMAND_STEP = 0.1              # [s] between the full-command drive's stored samples

METRICS: tuple[Metric, ...] = (
    Metric("acceleration_time_30", "s", "time from rest to 30 km/h at full command, flat road, full tank"),
    Metric("acceleration_time_50", "s", "time from rest to 50 km/h at full command, flat road, full tank"),
    Metric("top_speed", "km/h", "highest speed held for 60 s at full command on the flat, full tank"),
    Metric("gradeability", "%", "steepest grade (100 rise/run) on which the car holds 20 km/h for 60 s, full tank"),
    Metric("gradeability_angle", "deg", "the same grade as an angle"),
)
#: The numbers of the full-command drive alone: a car sweep's extra columns with ``[drive]
#: acceleration = true`` (NaN there where this module's value is None: a speed never reached).
ACCELERATION_METRICS: tuple[Metric, ...] = tuple(m for m in METRICS if m.name in (
    "acceleration_time_30", "acceleration_time_50", "top_speed"))


def full_command_cycle():
    from alpc.parameters.cycles import DriveCycle

    v = FULL_COMMAND_SPEED * KMH
    return DriveCycle("full command", np.array([0.0, 0.5, FULL_COMMAND_DURATION]), np.array([0.0, v, v]),
                      (f"a reference of {FULL_COMMAND_SPEED:g} km/h from 0.5 s on: the driver's command is full",))


def full_command_metrics(t, v) -> dict:
    """The numbers of :data:`ACCELERATION_METRICS` from the full-command drive's time [s] and
    speed [m/s]: ``acceleration_time_30``, ``acceleration_time_50`` [s] (None when the speed is
    never reached) and ``top_speed`` [km/h]; and ``top_speed_window`` (start, end) [s]."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    out: dict = {f"acceleration_time_{int(s)}": time_to(t, v, s * KMH) for s in ACCELERATION_TARGETS}
    top, top_start = held_speed(t, v)
    out["top_speed"] = top / KMH
    out["top_speed_window"] = (top_start, top_start + HOLD_TIME)
    return out


def hold_cycle(grade_percent: float):
    from alpc.parameters.cycles import DriveCycle

    v, theta = GRADE_SPEED * KMH, math.atan(grade_percent / 100.0)
    return DriveCycle(f"{GRADE_SPEED:g} km/h on {grade_percent:g} %", np.array([0.0, HOLD_TIME]), np.array([v, v]),
                      (f"{GRADE_SPEED:g} km/h held from that speed on a {grade_percent:g} % grade",),
                      np.array([theta, theta]))


def time_to(t, v, target):
    """[s] the first time the speed ``v`` [m/s] reaches ``target`` [m/s], linear between samples,
    or None."""
    above = np.nonzero(v >= target)[0]
    if not len(above):
        return None
    k = above[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (target - v[k - 1]) * (t[k] - t[k - 1]) / (v[k] - v[k - 1]))


def held_speed(t, v, hold=HOLD_TIME):
    """(speed [m/s], window start [s]): the largest minimum of ``v`` over any ``hold`` seconds."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    best, start = -math.inf, math.nan
    hi = 0
    for lo in range(len(t)):
        while hi < len(t) and t[hi] - t[lo] <= hold + 1e-9:
            hi += 1
        if t[hi - 1] - t[lo] < hold - 1e-9:
            break
        low = float(np.min(v[lo:hi]))
        if low > best:
            best, start = low, float(t[lo])
    return best, start
