"""Drive cycles: speed against time, shipped (``alpc/data/cycles/*.csv``), from a user CSV, or a
constant speed (docs/theory/vehicle.md#drive-cycles).

A cycle file has ``#`` comment lines (provenance), then a header ``time [s],speed [km/h]`` whose
brackets give the units (any pint time and speed unit), then one row per sample with strictly
increasing time and non-negative speed. An optional third column ``grade [%]`` (or ``[deg]``,
``[rad]``) gives the road's grade, uphill positive (a grade in % is 100 rise/run). Speeds and
grades between samples are linear.
"""
from __future__ import annotations

import difflib
import functools
import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from alpc.errors import DataError
from alpc.io.columns import split_column

SHIPPED = ("wltc-class1", "wltc-class3b", "nedc", "udds", "hwfet")
_CONSTANT = re.compile(r"^constant:([^:]+):([^:]+?)(?::grade=([^:]+))?$")
MAX_GRADE = 0.3  # [rad] steepest road grade a cycle may carry (about 31 %), as vehicle.grade


@dataclass(frozen=True)
class DriveCycle:
    """A speed trace. ``time`` [s] from 0, strictly increasing; ``speed`` [m/s] >= 0;
    ``source``: the provenance lines of its file (or how it was made); ``grade`` [rad] the road's
    grade angle at each sample (uphill positive), None for a flat road."""

    name: str
    time: np.ndarray
    speed: np.ndarray
    source: tuple[str, ...] = ()
    grade: np.ndarray | None = None

    @property
    def duration(self) -> float:
        """[s]"""
        return float(self.time[-1] - self.time[0])

    @property
    def distance(self) -> float:
        """[m], exact for the linear interpolation (trapezoid)."""
        return float(np.trapezoid(self.speed, self.time))

    def figures(self) -> dict:
        """The cycle's figures: ``duration`` [s], ``distance`` [km], ``max_speed`` [km/h]."""
        return {"duration": self.duration, "distance": self.distance / 1e3,
                "max_speed": float(self.speed.max()) * 3.6}

    @property
    def grade_angle(self) -> np.ndarray:
        """[rad] the grade at each sample (zeros for a flat cycle)."""
        return np.zeros_like(self.time) if self.grade is None else self.grade

    def speed_at(self, t):
        """Reference speed [m/s] at time(s) ``t`` [s], linear; 0 outside the cycle."""
        return np.interp(t, self.time, self.speed, left=0.0, right=0.0)

    def repeated(self, n: int) -> "DriveCycle":
        """The cycle driven ``n`` times back to back (the join shares its end sample)."""
        t, v, g = [self.time], [self.speed], [self.grade_angle]
        for k in range(1, n):
            t.append(self.time[1:] + k * self.duration)
            v.append(self.speed[1:])
            g.append(self.grade_angle[1:])
        return DriveCycle(f"{self.name} x{n}", np.concatenate(t), np.concatenate(v), self.source,
                          None if self.grade is None else np.concatenate(g))


def shipped_cycle_path(name: str) -> Path:
    return Path(str(resources.files("alpc.data") / "cycles" / f"{name}.csv"))


def load_cycle(spec: str, origin: str = "--cycle") -> DriveCycle:
    """A shipped cycle by name, a CSV file (``*.csv``) or ``constant:SPEED:DURATION`` (with an
    optional ``:grade=8%``); ``origin`` names where the text came from in messages (the option or
    spec key)."""
    spec = str(spec).strip()
    match = _CONSTANT.match(spec)
    if match:
        return constant_cycle(*match.groups()[:2], grade_text=match.group(3), origin=origin)
    if spec in SHIPPED:
        return _shipped_cycle(spec)
    if len(spec) > _MAX_SPEC_CHARS:
        raise DataError(f"cycle = {spec[:40]!r}... is {len(spec)} characters long; a cycle is a shipped name, a "
                        f".csv file or constant:SPEED:DURATION (from {origin})")
    if spec.lower().endswith(".csv") or _is_file(spec):
        return read_cycle_csv(spec, origin=origin)
    close = difflib.get_close_matches(spec, SHIPPED, n=3, cutoff=0.5)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise DataError(f"cycle = {spec!r} must be one of {', '.join(SHIPPED)}, a .csv file or "
                    f"constant:SPEED:DURATION (from {origin}){hint}")


@functools.lru_cache(maxsize=None)
def _shipped_cycle(name: str) -> DriveCycle:
    """A shipped cycle, read once per process: its file is package data, and a design search
    drives the same cycle thousands of times. Its arrays are read-only, so no caller can change
    the copy the next one gets."""
    cycle = read_cycle_csv(shipped_cycle_path(name), name=name, origin=f"the shipped cycle {name}")
    for values in (cycle.time, cycle.speed, cycle.grade):
        if values is not None:
            values.setflags(write=False)
    return cycle


_MAX_SPEC_CHARS = 1024
#: A cycle's bounds: a car's speed [m/s] (400 km/h) and a cycle's length [s] (a day; the shipped
#: cycles last 10 to 30 min), and at most this many samples in a cycle file.
MAX_SPEED = 400.0 / 3.6
MAX_DURATION = 86400.0
MAX_SAMPLES = 1_000_000


def _is_file(spec: str) -> bool:
    try:
        return Path(spec).is_file()
    except OSError:  # a name too long for the file system
        return False


def _quantity(text: str, target: str, what: str, spec: str, origin: str) -> float:
    """One part of ``constant:SPEED:DURATION`` in ``target`` units (m/s or s), read by the units
    module's reader (one number and its unit, no arithmetic)."""
    import pint

    from alpc.parameters.units import MAX_VALUE_CHARS, QuantityTextError, normalise_unit_text, parse_quantity

    example = "write it such as constant:50km/h:600s"
    if len(text.strip()) > MAX_VALUE_CHARS:  # checked before the text is read, as every value is
        raise DataError(f"cycle = {spec!r}: the {what} is {len(text.strip())} characters long; a value has at most "
                        f"{MAX_VALUE_CHARS} (from {origin})")
    try:
        quantity = parse_quantity(normalise_unit_text(text))
        if not hasattr(quantity, "to"):
            raise DataError(f"cycle = {spec!r}: the {what} {text!r} has no unit; write it with one, {example} "
                            f"(from {origin})")
        value = float(quantity.to(target).magnitude)
    except QuantityTextError as exc:
        raise DataError(f"cycle = {spec!r}: the {what} {text!r} {exc}; {example} (from {origin})") from None
    except pint.errors.DimensionalityError:
        raise DataError(f"cycle = {spec!r}: the {what} {text!r} is not a {what}; {example} (from {origin})") from None
    except DataError:
        raise
    except Exception as exc:  # an unknown unit (pint raises several types)
        raise DataError(f"cycle = {spec!r}: the {what} {text!r} cannot be read ({exc}); {example} "
                        f"(from {origin})") from None
    return value


def constant_cycle(speed_text: str, duration_text: str, grade_text: str | None = None,
                   origin: str = "--cycle") -> DriveCycle:
    """``constant:50km/h:600s``: a 5 s ramp from rest to the speed, then the speed held; with
    ``grade_text`` (``8%``, ``4.6deg``) on a road of that grade throughout."""
    spec = f"constant:{speed_text}:{duration_text}"
    shown = spec if len(spec) <= 80 else f"{spec[:40]}..."
    v = _quantity(speed_text, "m/s", "speed", shown, origin)
    T = _quantity(duration_text, "s", "duration", shown, origin)
    if not (math.isfinite(v) and 0.0 < v <= MAX_SPEED):
        raise DataError(f"cycle = {shown!r} must have a speed > 0 km/h and <= {MAX_SPEED * 3.6:g} km/h "
                        f"(it is {v * 3.6:.4g} km/h) (from {origin})")
    if not (math.isfinite(T) and 10.0 < T <= MAX_DURATION):
        raise DataError(f"cycle = {shown!r} must have a duration > 10 s and <= {MAX_DURATION:g} s (24 h) "
                        f"(it is {T:.4g} s) (from {origin})")
    ramp = max(5.0, v / 1.5)  # gentle start at <= 1.5 m/s^2
    times = np.array([0.0, ramp, max(T, ramp + 1.0)])
    name, source = f"constant {speed_text} {duration_text}", (f"constant speed {speed_text} for {duration_text}, "
                                                               f"reached by a {ramp:g} s linear ramp",)
    if grade_text is None:
        return DriveCycle(name, times, np.array([0.0, v, v]), source)
    theta = grade_angle(grade_text, f"cycle = '{shown}:grade={grade_text}' (from {origin})")
    return DriveCycle(f"{name} grade {grade_text}", times, np.array([0.0, v, v]),
                      source + (f"on a grade of {grade_text}",), np.full(3, theta))


def grade_angle(text: str, origin: str) -> float:
    """[rad] a grade written with its unit: ``8%`` (100 rise/run), ``4.6deg``, ``0.08rad``; within
    +-:data:`MAX_GRADE`."""
    compact = str(text).strip().replace(" ", "")
    wrong = f"{origin}: grade {text!r} must be a number with % (100 rise/run), deg or rad, such as 8%"
    for suffix, kind in (("%", "percent"), ("percent", "percent"), ("deg", "deg"), ("°", "deg"), ("rad", "rad")):
        if compact.endswith(suffix):
            number = compact[:-len(suffix)]
            break
    else:
        raise DataError(wrong)
    from alpc.parameters.units import QuantityTextError, read_number

    try:
        x = read_number(number)  # one number, as every value: no underscore, inf or arithmetic
    except QuantityTextError:
        raise DataError(wrong) from None
    theta = math.atan(x / 100.0) if kind == "percent" else math.radians(x) if kind == "deg" else x
    if not (math.isfinite(theta) and abs(theta) <= MAX_GRADE):
        raise DataError(f"{origin}: grade {text!r} must be within +-{math.degrees(MAX_GRADE):.1f} deg "
                        f"({100 * math.tan(MAX_GRADE):.0f} %)")
    return theta


def _ureg():
    from alpc.parameters.units import registry

    return registry()


def _unit_factor(unit: str, target: str, column: str, path, row: int) -> float:
    from alpc.parameters.units import normalise_unit_text, parse_quantity

    try:
        quantity = parse_quantity(normalise_unit_text(f"1 {unit}"))
        return float(quantity.to(target).magnitude)
    except Exception:  # pint's errors, or a unit with arithmetic in it (QuantityTextError)
        raise DataError(f"{path}: row {row}, column {column!r}: unit [{unit}] must be a "
                        f"{'time' if target == 's' else 'speed'} unit such as "
                        f"[{'s' if target == 's' else 'km/h'}]") from None


def read_cycle_csv(path, name: str | None = None, origin: str = "--cycle") -> DriveCycle:
    """Read a cycle CSV (module docstring); every fault names the row (1-based line) and column."""
    from alpc.io.files import read_text
    from alpc.parameters.units import QuantityTextError, read_number

    path = Path(path)
    lines = read_text(path, f"cycle file {str(path)!r} (from {origin})", DataError).splitlines()
    source, row = [], 0
    while row < len(lines) and (lines[row].startswith("#") or not lines[row].strip()):
        if lines[row].startswith("#"):
            source.append(lines[row][1:].strip())
        row += 1
    if row == len(lines):
        raise DataError(f"{path}: no header row; expected 'time [s],speed [km/h]'")
    header = [h.strip() for h in lines[row].split(",")]
    columns = {}
    for h in header:
        parts = split_column(h)
        if parts is not None and parts[0].isidentifier() and parts[1]:
            columns[parts[0].lower()] = (h, parts[1])
    for need, target in (("time", "s"), ("speed", "km/h")):
        if need not in columns:
            raise DataError(f"{path}: row {row + 1}: missing column {need!r}; expected a header like "
                            f"'time [s],speed [km/h]' (found {','.join(header)!r})")
    i_t = header.index(columns["time"][0])
    i_v = header.index(columns["speed"][0])
    i_g = header.index(columns["grade"][0]) if "grade" in columns else None
    grade_kind = None
    if i_g is not None:
        grade_unit = columns["grade"][1].strip()
        grade_kind = {"%": "percent", "percent": "percent", "deg": "deg", "degree": "deg", "rad": "rad"}.get(grade_unit)
        if grade_kind is None:
            raise DataError(f"{path}: row {row + 1}, column {columns['grade'][0]!r}: unit [{grade_unit}] must be "
                            f"[%] (100 rise/run), [deg] or [rad]")
    f_t = _unit_factor(columns["time"][1], "s", columns["time"][0], path, row + 1)
    f_v = _unit_factor(columns["speed"][1], "m/s", columns["speed"][0], path, row + 1)
    t, v, g = [], [], []
    for k in range(row + 1, len(lines)):
        if not lines[k].strip() or lines[k].startswith("#"):
            continue
        cells = lines[k].split(",")
        values = []
        for i, col in ((i_t, columns["time"][0]), (i_v, columns["speed"][0])):
            cell = cells[i].strip() if i < len(cells) else ""
            try:
                values.append(read_number(cell))
            except QuantityTextError as exc:
                reason = "is not a number" if str(exc).startswith("must be a plain") else str(exc)
                raise DataError(f"{path}: row {k + 1}, column {col!r}: {cell[:40]!r} {reason}") from None
        tk, vk = values[0] * f_t, values[1] * f_v
        if i_g is not None:
            try:
                gk = read_number(cells[i_g].strip())
            except (IndexError, QuantityTextError):
                raise DataError(f"{path}: row {k + 1}, column {columns['grade'][0]!r}: "
                                f"{(cells[i_g].strip() if i_g < len(cells) else '')!r} is not a number") from None
            theta = math.atan(gk / 100.0) if grade_kind == "percent" else math.radians(gk) if grade_kind == "deg" \
                else gk
            if not (math.isfinite(theta) and abs(theta) <= MAX_GRADE):
                raise DataError(f"{path}: row {k + 1}, column {columns['grade'][0]!r}: grade {gk:g} must be within "
                                f"+-{math.degrees(MAX_GRADE):.1f} deg ({100 * math.tan(MAX_GRADE):.0f} %)")
            g.append(theta)
        if not (np.isfinite(tk) and np.isfinite(vk)):
            raise DataError(f"{path}: row {k + 1}: time and speed must be finite")
        if vk < 0.0:
            raise DataError(f"{path}: row {k + 1}, column {columns['speed'][0]!r}: speed {values[1]:g} "
                            f"must be >= 0 (the car does not reverse)")
        if t and tk <= t[-1]:
            raise DataError(f"{path}: row {k + 1}, column {columns['time'][0]!r}: time {values[0]:g} must "
                            f"be greater than the previous row's")
        if vk > MAX_SPEED:
            raise DataError(f"{path}: row {k + 1}, column {columns['speed'][0]!r}: speed {values[1]:g} must be "
                            f"<= {MAX_SPEED * 3.6:g} km/h")
        if t and tk - t[0] > MAX_DURATION:
            raise DataError(f"{path}: row {k + 1}, column {columns['time'][0]!r}: time {values[0]:g} is more than "
                            f"{MAX_DURATION:g} s (24 h) after the first row; a cycle lasts at most a day")
        if len(t) >= MAX_SAMPLES:
            raise DataError(f"{path}: more than {MAX_SAMPLES} rows; a cycle has at most {MAX_SAMPLES} samples")
        t.append(tk)
        v.append(vk)
    if len(t) < 2:
        raise DataError(f"{path}: needs at least two rows of time and speed")
    time = np.array(t) - t[0]
    return DriveCycle(name or path.stem, time, np.array(v), tuple(source), np.array(g) if i_g is not None else None)


def list_cycles() -> list[dict]:
    """One dict per shipped cycle: name, duration [s], distance [km], max_speed [km/h]."""
    return [{"name": n, **load_cycle(n).figures()} for n in SHIPPED]
