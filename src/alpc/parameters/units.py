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
# "Nm", "N.m" and "N·m" are how torques are written on data sheets; pint reads "Nm" as its
# obscure "number_meter" ([length]/[mass]) and cannot be told otherwise without redefining a
# built-in unit, so the text is rewritten to "N*m" (with an SI prefix kept: kNm -> kN*m).
_NEWTON_METRE = re.compile(r"(?<![A-Za-z_])([kMG]?)N\s*(?:[.\u00b7\u22c5]\s*)?m(?![A-Za-z_])")

# What a value of each stored SI unit is, for the "expected ..." part of a wrong-unit message.
_KIND = {"m": "a length", "m^2": "an area", "m^3": "a volume", "Pa": "a pressure", "N": "a force",
         "N*m": "a torque", "K": "a temperature", "s": "a time", "kg": "a mass", "m/s": "a speed",
         "rad/s": "an angular speed", "kg*m^2": "a moment of inertia", "kg/m^3": "a density"}


def normalise_unit_text(text: str) -> str:
    """``"1000Nm"``, ``"1000 N.m"``, ``"1000 N·m"`` -> ``"1000 N*m"`` (newton metres); other text
    is returned unchanged."""
    return _NEWTON_METRE.sub(lambda m: f"{m.group(1)}N*m", text)


def describe_quantity(quantity) -> str:
    """``"1000 nanometer [length]"``: what pint made of a text, for error messages."""
    dims = str(quantity.dimensionality)
    dims = "dimensionless" if dims == "dimensionless" else dims
    return f"{quantity.magnitude:g} {quantity.units} [{dims.strip('[]')}]" if dims.count("[") == 1 \
        else f"{quantity.magnitude:g} {quantity.units} ({dims})"


def expected_text(spec) -> str:
    """``"a torque [N*m]"``, ``"a length [mm]"``, ``"a plain number"``: what ``spec`` wants."""
    if not spec.si_unit:
        return "a plain number"
    if spec.needs_angle:
        return f"a quantity per revolution [{spec.display_unit}]"
    return f"{_KIND.get(spec.si_unit, 'a quantity')} [{spec.display_unit}]"


@functools.lru_cache(maxsize=1)
def registry():
    """The package's pint UnitRegistry (created once)."""
    import pint

    try:  # pint keeps its parsed definitions on disk (flexcache): a later process parses none
        ureg = pint.UnitRegistry(cache_folder=":auto:")
    except OSError:  # no writable cache folder: parse the definitions each time
        ureg = pint.UnitRegistry()
    ureg.define("rev = revolution")
    ureg.define("r = revolution")
    return ureg


# The longest value text read: "0.000123456789 m^3/(s*Pa)" is 25 characters. Far longer text is
# no quantity anyone means, and pint's parser is superlinear in it (a 100,000-digit number ran
# for minutes), so it is refused before parsing; every value (files, --set, sweep specs, times) passes here.
MAX_VALUE_CHARS = 100


def check_value_text(text: str, label: str, error=ParameterError, where: str = "") -> None:
    """Refuse value text longer than :data:`MAX_VALUE_CHARS` before it reaches the parser."""
    if len(text) > MAX_VALUE_CHARS:
        raise error(f"{label} = {text[:12]!r}... is {len(text)} characters long; a value has at most "
                    f"{MAX_VALUE_CHARS}{where}")


# How a value is read: one number, then its unit. The number is read here (digits, one decimal
# point, an exponent; the minus sign U+2212 as a minus), never by pint: pint's parser evaluates
# arithmetic ("10**400 mm" overflows, "9**9**9 mm" runs for ever, "5 − 3 mm" became 15 mm) and
# skipped characters it did not know ("−800 mm" became 800 mm). The unit may hold numbers only
# as small exponents (m^3, s**-2) and as the 1 of 1/m, so no arithmetic reaches pint either.
_MINUS_SIGN = "\u2212"
_DASHES = "\u2010\u2011\u2012\u2013\u2014\u2015\ufe58\ufe63\uff0d"  # look like a minus, are not one
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)  # ASCII digits only
_NUMBER_WITH_SEPARATORS = re.compile(r"[+-]?[\d._]*\d(?:[eE][+-]?[\d_]*\d)?", re.ASCII)
_UNIT_EXPONENT = re.compile(r"(?:\^|\*\*)\s*[-+]?\d{1,2}(?:\.\d{1,2})?(?![\d.]|\s*(?:\^|\*\*))", re.ASCII)
_UNIT_PER = re.compile(r"(^|\()\s*1\s*/", re.ASCII)
_UNIT_CHARS = re.compile(r"[^\W\d]|[ */^().%\u00b0\u00b7\u22c5]")


class QuantityTextError(ValueError):
    """Text that is not one number and its unit; the message says why, in the words of the error
    rule (what the value must be), for the caller to prefix with the name and value."""


def split_quantity(text: str) -> tuple[float, str]:
    """``"900 mm"`` -> ``(900.0, "mm")``, ``"−5deg"`` -> ``(-5.0, "deg")``, ``"8"`` -> ``(8.0, "")``.

    The number is read by this function alone; the unit is returned for pint to read, checked to
    hold no arithmetic. Raises :class:`QuantityTextError` (a ValueError) for anything else: an
    underscore or a dash in the number, ``inf`` or ``nan``, a number beyond a float, a unit with
    numbers in it (``10**400 mm``, ``9**9**9 s``, ``1 h 30 min``).

    >>> split_quantity("1.5e3 m^3/(s*Pa)")
    (1500.0, 'm^3/(s*Pa)')
    >>> split_quantity("\u22125 deg")
    (-5.0, 'deg')
    """
    text = text.strip().replace(_MINUS_SIGN, "-")
    text = re.sub(r"[\u00a0\u2009\u202f]", " ", text)  # no-break and thin spaces, as typeset text has them
    if not text:
        raise QuantityTextError("must be a number with its unit, such as \"900 mm\" (it is empty)")
    if text[0] in _DASHES or (text[0] in "+-" and len(text) > 1 and text[1] in _DASHES):
        raise QuantityTextError(f"starts with a dash (U+{ord(text.lstrip('+-')[0]):04X}), not a minus sign; "
                                f"write - (or \u2212)")
    if re.match(r"[+-]?(inf|nan)", text, re.IGNORECASE):
        raise QuantityTextError("must be a finite number")
    separated = _NUMBER_WITH_SEPARATORS.match(text)
    if separated and "_" in separated.group():
        raise QuantityTextError(f"has an underscore in its number; write {separated.group().replace('_', '')} "
                                f"if that is the number meant (digits only)")
    number = _NUMBER.match(text)
    if number is None:
        raise QuantityTextError("must start with a number")
    magnitude = float(number.group())
    if not math.isfinite(magnitude):  # 1e400
        raise QuantityTextError("is too large for a number (beyond 1.8e308)")
    unit = text[number.end():].strip()
    if unit and unit[0] in _DASHES:
        raise QuantityTextError(f"has a dash (U+{ord(unit[0]):04X}) after its number: a value is one number and "
                                f"its unit")
    rest = _UNIT_PER.sub(r"\1", _UNIT_EXPONENT.sub("", unit))
    if any(not _UNIT_CHARS.fullmatch(c) for c in rest):
        bad = next(c for c in rest if not _UNIT_CHARS.fullmatch(c))
        what = "a number" if bad.isdigit() else f"{bad!r}"
        raise QuantityTextError(f"cannot be read as a quantity: it has {what} in its unit {unit!r} (a value is "
                                f"one number and its unit, with numbers in the unit only as whole exponents: m^3, s^-1)")
    return magnitude, unit


def read_number(text: str) -> float:
    """A plain number written as text (a table cell, an option): digits, a decimal point and an
    exponent, the minus sign U+2212 read as a minus; raises QuantityTextError for anything else
    (``8_0``, ``1,5``, ``inf``, ``2**10``, a number beyond a float).

    >>> read_number("\u22121.5e3"), read_number(" 80 ")
    (-1500.0, 80.0)
    """
    shown = text.strip().replace(_MINUS_SIGN, "-")
    if _NUMBER.fullmatch(shown):
        value = float(shown)
        if not math.isfinite(value):
            raise QuantityTextError("is too large for a number (beyond 1.8e308)")
        return value
    if re.fullmatch(r"[+-]?(inf|infinity|nan)", shown, re.IGNORECASE):
        raise QuantityTextError("must be a finite number")
    separated = _NUMBER_WITH_SEPARATORS.fullmatch(shown)
    if separated and "_" in shown:
        raise QuantityTextError(f"has an underscore in its number; write {shown.replace('_', '')} if that is the "
                                f"number meant (digits only)")
    raise QuantityTextError("must be a plain number such as 2.5 or 1e-6")


def parse_quantity(text: str):
    """The pint Quantity of ``text`` (read by :func:`split_quantity`), or a plain float for a bare
    number; raises QuantityTextError, or pint's errors for an unknown unit."""
    magnitude, unit = split_quantity(text)
    if not unit:
        return magnitude
    return registry().Quantity(magnitude, unit)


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
        try:
            return float(text_or_number)
        except OverflowError:  # an integer of 310 digits or more
            raise ParameterError(f"{spec.name} = {str(text_or_number)[:10]}... is too large ({len(str(text_or_number))} "
                                 f"digits){where}") from None
    if not isinstance(text_or_number, str):
        raise ParameterError(f"{spec.name} = {text_or_number!r} is not a number or a quantity string{where}")
    check_value_text(text_or_number.strip(), spec.name, ParameterError, where)
    shown = text_or_number.strip()
    text = normalise_unit_text(shown)
    try:
        magnitude, unit = split_quantity(text)
    except QuantityTextError as exc:
        example = f"; expected a value in {spec.display_unit}" if spec.si_unit else "; expected a plain number"
        raise ParameterError(f"{spec.name} = {shown!r} {exc}{example}{where}") from None
    memo_key = f"si|{text}|{spec.si_unit}|{spec.needs_angle}"  # all that decides the outcome
    if (known := unit_memo.get(memo_key)) is not None:
        return known
    import pint

    ureg = registry()
    try:
        quantity = ureg.Quantity(magnitude, unit or "dimensionless")
    except Exception as exc:  # pint raises many types (even AssertionError) on malformed text
        raise ParameterError(f"{spec.name} = {shown!r} cannot be read as a quantity ({exc}); expected "
                             f"a value in {spec.display_unit or 'no unit'}{where}") from None
    if spec.si_unit and quantity.dimensionless and not _ANGLE_WORDS.search(text):
        raise ParameterError(f"{spec.name} = {shown!r} has no unit; expected a quantity in "
                             f"{spec.display_unit}{where}")
    if spec.needs_angle and not _ANGLE_WORDS.search(text):
        raise ParameterError(f"{spec.name} = {shown!r} needs a per-revolution unit such as "
                             f"{spec.display_unit}{where}")
    target = spec.si_unit if spec.si_unit else "dimensionless"
    if spec.needs_angle:
        target = f"({spec.si_unit})/rev"
    try:
        value = float(quantity.to(target).magnitude)
    except pint.errors.DimensionalityError:
        raise ParameterError(f"{spec.name} = {shown!r} has the wrong unit: it was read as "
                             f"{describe_quantity(quantity)}; expected {expected_text(spec)}{where}") from None
    except (ArithmeticError, ValueError) as exc:  # a unit of extreme exponents: (((m^99)^99)^99)
        raise ParameterError(f"{spec.name} = {shown!r} cannot be converted to {spec.display_unit or 'a number'} "
                             f"({exc}){where}") from None
    if not math.isfinite(value):  # 1e308 km
        raise ParameterError(f"{spec.name} = {shown!r} is too large: it is beyond a float in "
                             f"{spec.si_unit or 'a plain number'}{where}")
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


def format_quantity(value: float, spec, exact: bool = False) -> str:
    """``"900 mm"``-style text of ``value`` [SI] in the display unit, 10 significant digits.

    ``exact=True`` (files that are read back: ``parameters.toml``, ``summary.json``) returns text
    that :func:`to_si` reads back to the very same float: the 10-digit text if it does, else the
    shortest round-trip text of the display value, else the SI value itself (``0.0025 m``),
    whose conversion factor is one and so cannot lose a bit."""
    if spec.kind == "bool":
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    shown = from_si(value, spec)
    unit = f" {spec.display_unit}" if spec.display_unit else ""
    text = f"{shown:.10g}{unit}"
    if not exact or not math.isfinite(value):
        return text
    for candidate in (text, f"{shown!r}{unit}"):
        if _reads_back(candidate, value, spec):
            return candidate
    return f"{value!r} ({spec.si_unit})/rev" if spec.needs_angle else f"{value!r} {spec.si_unit}".strip()


def _reads_back(text: str, value: float, spec) -> bool:
    try:
        return to_si(text, spec, "") == value
    except ParameterError:
        return False


def to_seconds(value, label: str, error=ParameterError) -> float:
    """A time given with its unit, ``"20 s"`` or ``"500ms"`` -> seconds [s].

    The rule is the parameters' rule: a dimensioned value always says its unit, so a bare
    ``20`` (or ``"20"``) is refused rather than taken as seconds. Zero alone may stay bare
    (``--smoothing 0``): it is zero in every time unit. ``label`` names the option or key in the
    message (``--duration``); ``error`` is the exception raised."""
    shown = str(value).strip()
    if isinstance(value, bool):
        raise error(f"{label} = {value!r} must be a time such as 20s or 500ms")
    if shown in ("0", "0.0", "0.", "-0", "+0") or (isinstance(value, (int, float)) and value == 0):
        return 0.0
    if isinstance(value, (int, float)):
        check_value_text(shown, label, error)  # a 310-digit integer: no float, no :g
        raise error(f"{label} = {value!r} has no unit; write \"{value:g} s\" (a time such as 20s or 500ms)")
    check_value_text(shown, label, error)
    try:
        magnitude, unit = split_quantity(shown)
    except QuantityTextError as exc:
        if str(exc).startswith("must start"):
            raise error(f"{label} = {shown!r} must be a time such as 20s or 500ms") from None
        raise error(f"{label} = {shown!r} {exc}; expected a time such as 20s or 500ms") from None
    memo_key = f"seconds|{shown}"
    if (known := unit_memo.get(memo_key)) is not None:
        return known
    if not unit:  # a bare number
        raise error(f"{label} = {shown} has no unit; write {shown}s (a time such as 20s or 500ms)")
    try:
        quantity = registry().Quantity(magnitude, unit)
    except Exception:
        raise error(f"{label} = {shown!r} must be a time such as 20s or 500ms") from None
    if quantity.dimensionless:
        raise error(f"{label} = {shown} has no unit; write {shown}s (a time such as 20s or 500ms)")
    import pint

    try:
        seconds = float(quantity.to("s").magnitude)
    except pint.errors.DimensionalityError:
        raise error(f"{label} = {shown!r} must be a time such as 20s or 500ms; it was read as "
                    f"{describe_quantity(quantity)}") from None
    except (ArithmeticError, ValueError) as exc:
        raise error(f"{label} = {shown!r} cannot be converted to seconds ({exc})") from None
    if not math.isfinite(seconds):
        raise error(f"{label} = {shown!r} is too large: it is beyond a float in seconds")
    unit_memo.put(memo_key, seconds)
    return seconds
