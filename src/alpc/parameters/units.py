"""Units at the edges: parse ``"900 mm"`` into SI floats and back, with pint.

One cached registry serves the whole package. ``rev`` and ``r`` (as in ``r/min``) are defined
as revolutions because the paper and this trade write speeds in r/min and displacements in
cm^3/rev.
"""
from __future__ import annotations

import functools
import math
import re

from alpc.errors import ParameterError
from alpc.parameters import unit_memo

_ANGLE_WORDS = re.compile(r"(rev|revolution|turn|rad|radian|deg|degree|cycle)\b|\br\b")


@functools.lru_cache(maxsize=1)
def registry():
    """The package's pint UnitRegistry (created once)."""
    import pint

    try:  # pint keeps its parsed definitions on disk (flexcache): 0.15 s -> 0.07 s per process
        ureg = pint.UnitRegistry(cache_folder=":auto:")
    except OSError:  # no writable cache folder: parse the definitions each time
        ureg = pint.UnitRegistry()
    ureg.define("rev = revolution")
    ureg.define("r = revolution")
    return ureg


LPM_PER_M3S = 6e4  # (m^3/s) -> (L/min)
RPM_PER_RADS = 60.0 / (2.0 * math.pi)  # (rad/s) -> (r/min)

def to_si(text_or_number, spec, origin: str) -> float:
    """Convert a parameter value (string with units or bare number) to the SI float of ``spec``.

    Bare numbers are accepted only for dimensionless parameters; everything else must say its
    unit, so a value is never silently read in the wrong one.
    """
    where = f" (from {origin})" if origin else ""
    if isinstance(text_or_number, bool):
        raise ParameterError(f"{spec.name} = {text_or_number!r} is a boolean; expected a quantity in "
                             f"{spec.display_unit or 'no unit'}{where}")
    if isinstance(text_or_number, (int, float)):
        if spec.si_unit:
            raise ParameterError(
                f"{spec.name} = {text_or_number!r} has no unit; expected a quantity like "
                f"\"{text_or_number} {spec.display_unit}\"{where}")
        return float(text_or_number)
    if not isinstance(text_or_number, str):
        raise ParameterError(f"{spec.name} = {text_or_number!r} is not a number or a quantity string{where}")
    text = text_or_number.strip()
    memo_key = f"si|{text}|{spec.si_unit}|{spec.needs_angle}"  # all that decides the outcome
    if (known := unit_memo.get(memo_key)) is not None:
        return known
    import pint

    ureg = registry()
    try:
        quantity = ureg.Quantity(text)
    except Exception as exc:  # pint raises many types (even AssertionError) on malformed text
        raise ParameterError(f"{spec.name} = {text!r} cannot be read as a quantity ({exc}); expected "
                             f"a value in {spec.display_unit or 'no unit'}{where}") from None
    if not isinstance(quantity, ureg.Quantity):  # a bare number parsed from a string
        quantity = ureg.Quantity(float(quantity))
    if spec.si_unit and quantity.dimensionless and not _ANGLE_WORDS.search(text):
        raise ParameterError(f"{spec.name} = {text!r} has no unit; expected a quantity in "
                             f"{spec.display_unit}{where}")
    if spec.needs_angle and not _ANGLE_WORDS.search(text):
        raise ParameterError(f"{spec.name} = {text!r} needs a per-revolution unit such as "
                             f"{spec.display_unit}{where}")
    target = spec.si_unit if spec.si_unit else "dimensionless"
    if spec.needs_angle:
        target = f"({spec.si_unit})/rev"
    try:
        value = float(quantity.to(target).magnitude)
    except pint.errors.DimensionalityError:
        raise ParameterError(f"{spec.name} = {text!r} has the wrong unit; expected a quantity in "
                             f"{spec.display_unit or 'no unit'}{where}") from None
    unit_memo.put(memo_key, value)
    return value


def from_si(value: float, spec) -> float:
    """The SI value of ``spec`` expressed in its display unit."""
    if not spec.si_unit or spec.display_unit == spec.si_unit:
        return value
    memo_key = f"factor|{spec.si_unit}|{spec.display_unit}|{spec.needs_angle}"
    if (factor := unit_memo.get(memo_key)) is not None:
        return value * factor
    ureg = registry()
    source = f"({spec.si_unit})/rev" if spec.needs_angle else spec.si_unit

    def convert(x):
        return float(ureg.Quantity(x, source).to(spec.display_unit).magnitude)

    if convert(0.0) == 0.0:  # a pure factor (no offset, as degC has): remember it
        unit_memo.put(memo_key, convert(1.0))
    return convert(value)


def format_quantity(value: float, spec) -> str:
    """``"900 mm"``-style text that :func:`to_si` reads back to the same value."""
    if spec.kind == "bool":
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    shown = from_si(value, spec)
    return f"{shown:.10g} {spec.display_unit}".strip() if spec.display_unit else f"{shown:.10g}"


def to_seconds(value, label: str, error=ParameterError) -> float:
    """A time given as ``"20 s"``, ``"500ms"``, ``"20"`` or a number (seconds) -> seconds.
    ``label`` names the option or key in the message; ``error`` is the exception raised."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    memo_key = f"seconds|{str(value).strip()}"
    if (known := unit_memo.get(memo_key)) is not None:
        return known
    try:
        quantity = registry().Quantity(str(value).strip())
        if not hasattr(quantity, "to") or quantity.dimensionless:  # a bare number: seconds
            seconds = float(getattr(quantity, "magnitude", quantity))
        else:
            seconds = float(quantity.to("s").magnitude)
    except Exception:
        raise error(f"{label} {value!r} must be a time such as 20 s or 500 ms") from None
    unit_memo.put(memo_key, seconds)
    return seconds
