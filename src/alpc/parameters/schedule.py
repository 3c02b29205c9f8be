"""Input schedules: the convertor's two external inputs, the supply pressure and the load torque,
as step changes at given times.

A schedule is a table: a time column, then one column per input, each row giving the values
that hold from its time on (an empty cell keeps the value before). In a CSV file the headers
carry the units, ``time [s], supply_pressure_gauge [MPa], load_torque [N*m]``, read like any parameter
value, so a number is never taken in the wrong unit. The same inputs are the FMU's inputs
(:mod:`alpc.fmu`), so an FMU run with step changes can be repeated with ``alpc simulate --input``.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from alpc.errors import ScenarioError
from alpc.io.columns import split_column
from alpc.parameters.renames import input_name

# input name (CSV column, FMU input) -> the parameter it sets
INPUTS = {"supply_pressure_gauge": "supply.pressure", "load_torque": "load.external_torque"}



def normalise_schedule(rows, origin: str = "scenario inputs") -> tuple:
    """``[(time [s], {parameter or input name: SI value}), ...]`` -> a tuple of
    ``(time, ((parameter, value), ...))`` with strictly increasing times >= 0, names as
    parameter names (``supply.pressure``, ``load.external_torque``). Raises ScenarioError."""
    out, last = [], -math.inf
    for row in rows:
        try:
            t, values = row
            t = float(t)
            items = dict(values).items()
        except (TypeError, ValueError):
            raise ScenarioError(f"{origin}: row {row!r} must be (time in s, {{input: value}})") from None
        if not math.isfinite(t) or t < 0.0:
            raise ScenarioError(f"{origin}: time = {t!r} must be a finite number >= 0 s")
        if t <= last:
            raise ScenarioError(f"{origin}: time = {t:g} s must be later than the row before ({last:g} s)")
        last = t
        named = []
        for name, value in items:
            name = input_name(name, origin)
            parameter = INPUTS.get(name, name)
            if parameter not in INPUTS.values():
                raise ScenarioError(f"{origin}: {name!r} is not an input; the inputs are "
                                    f"{', '.join(INPUTS)} (or {', '.join(INPUTS.values())})")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ScenarioError(f"{origin}: {name} = {value!r} at t = {t:g} s must be a finite number (SI)")
            named.append((parameter, float(value)))
        out.append((t, tuple(sorted(named))))
    return tuple(out)


def read_input_schedule(path) -> tuple:
    """The schedule in the CSV file ``path`` (see the module docstring), normalised."""
    from alpc.parameters.specs import SPECS_BY_NAME
    from alpc.parameters.units import to_seconds, to_si

    import io

    from alpc.io.files import read_text
    from alpc.parameters.units import MAX_VALUE_CHARS, QuantityTextError, read_number

    path = Path(path)
    origin = f"input file {path}"
    text = read_text(path, f"{origin} (from --input)", ScenarioError)
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        table = [row for row in reader if any(cell.strip() for cell in row)]
    except csv.Error as exc:  # a cell beyond the csv module's field limit (128 kB), a stray quote
        raise ScenarioError(f"{origin} line {reader.line_num}: {exc}; a cell holds one number of at most "
                            f"{MAX_VALUE_CHARS} characters") from None
    if len(table) < 2:
        raise ScenarioError(f"{origin} needs a header (time [s], then {', '.join(INPUTS)}) and at least one row")
    columns = []
    for cell in table[0]:
        parts = split_column(cell)
        if parts is None or not parts[0].isidentifier():
            raise ScenarioError(f"{origin}: column {cell!r} must look like 'name [unit]'")
        columns.append((input_name(parts[0], origin), parts[1]))
    if columns[0][0] != "time":
        raise ScenarioError(f"{origin}: the first column must be 'time [s]', not {table[0][0]!r}")
    for name, _ in columns[1:]:
        if name not in INPUTS:
            raise ScenarioError(f"{origin}: column {name!r} is not an input; the inputs are {', '.join(INPUTS)}")
    rows = []
    for number, row in enumerate(table[1:], start=2):
        if len(row) != len(columns):
            raise ScenarioError(f"{origin} line {number}: {len(row)} cells, expected {len(columns)}")
        time_unit = columns[0][1] or "s"
        t = to_seconds(f"{row[0].strip()} {time_unit}", f"{origin} line {number} time", ScenarioError)
        values = {}
        for (name, unit), cell in zip(columns[1:], row[1:]):
            if cell.strip():
                if len(cell.strip()) > MAX_VALUE_CHARS:
                    raise ScenarioError(f"{origin} line {number}: {name} = {cell.strip()[:12]!r}... is "
                                        f"{len(cell.strip())} characters long; a value has at most {MAX_VALUE_CHARS}")
                try:
                    magnitude = read_number(cell)
                except QuantityTextError as exc:
                    reason = "is not a number" if str(exc).startswith("must be a plain") else str(exc)
                    raise ScenarioError(f"{origin} line {number}: {name} = {cell.strip()!r} {reason}") from None
                raw = f"{magnitude!r} {unit}" if unit else magnitude  # no unit: refused unless dimensionless
                values[name] = to_si(raw, SPECS_BY_NAME[INPUTS[name]], f"{origin} line {number}")
        rows.append((t, values))
    return normalise_schedule(rows, origin)
