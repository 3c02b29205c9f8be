"""Parameter sets: validated, immutable mappings from dotted names to SI values, with provenance.

A set is loaded from TOML data (the built-in ``paper`` set, a user file, or a set that
``extends`` another), changed only through :meth:`ParameterSet.with_values`, and validated as a
whole every time it is made, so no invalid set can exist.
"""
from __future__ import annotations

import difflib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from alpc.errors import ParameterError
from alpc.io.files import CONFIG_FILE_BYTES, read_config
from alpc.parameters import auto
from alpc.parameters.renames import parameter_name
from alpc.parameters.specs import SPECS, SPECS_BY_NAME, ParameterSpec
from alpc.parameters.units import format_quantity, to_si


SETS_DIR = Path(__file__).with_name("sets")


def builtin_set_names() -> list[str]:
    """Names of the parameter sets shipped with alpc."""
    return sorted(p.stem for p in SETS_DIR.glob("*.toml"))


def suggest_parameter(name: str) -> str:
    """"; did you mean ..." for an unknown parameter name, or "" when nothing is close."""
    close = difflib.get_close_matches(name, list(SPECS_BY_NAME), n=3, cutoff=0.6)
    if not close:  # try the last part alone ("stroke" -> "convertor.stroke")
        tail = name.rsplit(".", 1)[-1]
        close = [n for n in SPECS_BY_NAME if n.rsplit(".", 1)[-1] == tail][:3]
    return f"; did you mean {', '.join(close)}?" if close else ""


def suggest_set(name: str) -> str:
    """"; did you mean paper-experiment?" for a mistyped built-in set name, or ""."""
    names = builtin_set_names()
    wanted = name.strip().lower().replace("_", "-").replace(" ", "-")
    close = [n for n in names if n == wanted] or difflib.get_close_matches(wanted, names, n=2, cutoff=0.6)
    return f"; did you mean {' or '.join(close)}?" if close else ""


def _unknown(name: str, origin: str) -> ParameterError:
    where = f" (from {origin})" if origin else ""
    return ParameterError(f"unknown parameter {name!r}{where}{suggest_parameter(name)}")


def _convert(spec: ParameterSpec, raw: Any, origin: str, numbers_are_si: bool):
    """One raw value (TOML/CLI/Python) -> its stored form (SI float, bool or choice string)."""
    where = f" (from {origin})" if origin else ""
    if spec.kind == "bool":
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, str) and raw.strip().lower() in ("true", "false", "on", "off", "yes", "no"):
            return raw.strip().lower() in ("true", "on", "yes")
        raise ParameterError(f"{spec.name} = {raw!r} must be true or false{where}")
    if spec.kind == "choice":
        if isinstance(raw, str) and raw.strip() in spec.choices:
            return raw.strip()
        raise ParameterError(f"{spec.name} = {raw!r} must be one of {', '.join(spec.choices)}{where}")
    if spec.kind == "float_or_auto" and isinstance(raw, str) and raw.strip().lower() == "auto":
        return "auto"
    if numbers_are_si and isinstance(raw, (int, float)) and not isinstance(raw, bool):
        return float(raw)
    if hasattr(raw, "to") and hasattr(raw, "magnitude"):  # a pint Quantity from Python
        raw = f"{raw:~}" if not raw.dimensionless else float(raw.magnitude)
        if isinstance(raw, float) and spec.si_unit:
            raise ParameterError(f"{spec.name} = {raw!r} has no unit{where}")
    return to_si(raw, spec, origin)


def _check_range(spec: ParameterSpec, value, origin: str) -> None:
    if spec.kind not in ("float", "float_or_auto") or value == "auto":
        return
    finite = math.isfinite(value)
    low_ok = value > spec.low or (spec.low_inclusive and value == spec.low)
    high_ok = value < spec.high or (spec.high_inclusive and value == spec.high)
    if finite and low_ok and high_ok:
        return  # the message (pint formatting) is built only on failure: validation is on sweeps' path
    where = f" (from {origin})" if origin else ""
    shown = format_quantity(value, spec)
    if not finite:
        raise ParameterError(f"{spec.name} = {shown} must be a finite number{where}")
    raise ParameterError(f"{spec.name} = {shown} must be {spec.range_text()}{where}")


def check_value(name: str, raw: Any, origin: str = "", numbers_are_si: bool = True):
    """One value of parameter ``name`` -> its stored form, checked against the parameter's own
    unit and allowed range only (not against the rules between parameters, which need a whole
    set): what a sweep range is checked with before its designs are built."""
    name = parameter_name(name, origin)
    spec = SPECS_BY_NAME.get(name)
    if spec is None:
        raise _unknown(name, origin)
    value = _convert(spec, raw, origin, numbers_are_si)
    _check_range(spec, value, origin)
    return value


MAX_DEPTH = 8  # tables in a parameter file: [convertor] stroke is depth 2; "a.b.c..." 5,000 deep is not a file
# [source] keys: the provenance a set carries and the model it is for (alpc.models; the convertor
# if absent, inherited through extends); a calibration adds calibrated_from and calibration_*, an
# optimisation (chosen.toml) optimisation and base_set
SOURCE_KEYS = ("extends", "name", "title", "citation", "notes", "reconstruction", "calibrated_from", "optimisation",
               "base_set", "model")


def _flatten(data: Mapping, origin: str, prefix: str = "", depth: int = 1) -> dict[str, Any]:
    if depth > MAX_DEPTH:
        raise ParameterError(f"parameter file {origin} is nested too deeply at {prefix[:60]}...: parameters are "
                             f"[table] key = value, at most {MAX_DEPTH} levels")
    flat = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, origin, prefix=f"{name}.", depth=depth + 1))
        else:
            flat[name] = value
    return flat


@dataclass(frozen=True)
class ParameterSet:
    """An immutable, validated set of every model parameter.

    ``values`` maps dotted names to SI floats (or bools, choice strings, "auto");
    ``origins`` says where each value came from (a file, ``--set``, Python);
    ``source`` is the set's provenance table (name, title, citation, notes);
    ``changes`` names the parameters changed by :meth:`with_values` since the set was loaded
    (its base set ``name``), so a modified set never passes for its base (:attr:`label`).
    Index with ``pset["convertor.stroke"]`` to get the SI value [m].
    """

    name: str
    values: Mapping[str, Any]
    origins: Mapping[str, str]
    source: Mapping[str, Any] = field(default_factory=dict)
    provenance: Mapping[str, str] = field(default_factory=dict)
    changes: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "changes", tuple(self.changes))
        object.__setattr__(self, "values", MappingProxyType(dict(self.values)))
        object.__setattr__(self, "origins", MappingProxyType(dict(self.origins)))
        object.__setattr__(self, "source", MappingProxyType(dict(self.source)))
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))
        _validate(self)

    def __getitem__(self, name: str):
        try:
            return self.values[name]
        except KeyError:
            if parameter_name(name) in self.values:  # an old name, read for one more release
                return self.values[parameter_name(name)]
            raise _unknown(name, "") from None

    def with_values(self, changes: Mapping[str, Any], origin: str = "python",
                    numbers_are_si: bool = True) -> "ParameterSet":
        """A new set with ``changes`` applied. Strings carry units (``"1100 mm"``); plain numbers
        are SI when ``numbers_are_si`` (the Python API), rejected for dimensional parameters
        otherwise (files and the command line)."""
        values, origins, provenance = dict(self.values), dict(self.origins), dict(self.provenance)
        changed = list(self.changes)
        for name, raw in changes.items():
            name = parameter_name(name, origin)
            spec = SPECS_BY_NAME.get(name)
            if spec is None:
                raise _unknown(name, origin)
            value = _convert(spec, raw, origin, numbers_are_si)
            if value == values[name] and name not in changed:
                continue  # the same value again: no change, the base's origin and evidence stand
            values[name] = value
            origins[name] = origin
            provenance.pop(name, None)
            if name not in changed:
                changed.append(name)
        return ParameterSet(self.name, values, origins, self.source, provenance, tuple(changed))

    @property
    def label(self) -> str:
        """``"paper"``, or ``"paper + 2 changes"`` for a set changed by :meth:`with_values`: the
        name to print and title figures with."""
        n = len(self.changes)
        return self.name if n == 0 else f"{self.name} + {n} change{'s' if n > 1 else ''}"

    def changes_text(self) -> str:
        """``"convertor.stroke = 1100 mm (from --set), ..."``: the changes with their values."""
        return ", ".join(f"{n} = {self.quantity_text(n)}" + (f" (from {self.origins[n]})" if self.origins.get(n) else "")
                         for n in self.changes)

    def quantity_text(self, name: str) -> str:
        """The value of ``name`` as text with its display unit (``"900 mm"``); an ``auto`` value
        with the value it takes in this set (``"auto (= 98.54 cm^3)"``)."""
        spec = SPECS_BY_NAME[name]
        if self[name] == "auto":
            return f"auto (= {format_quantity(auto.resolve(self.values, name), spec)})"
        return format_quantity(self[name], spec)

    def auto_values(self) -> dict[str, str]:
        """The parameters set to ``auto`` and the value each takes here, as text in its display
        unit, 10 significant digits (``{"convertor.air_dead_volume": "98.53981634 cm^3"}``)."""
        return {name: format_quantity(value, SPECS_BY_NAME[name])
                for name, value in auto.resolved_auto(self.values).items()}

    def source_of(self, name: str) -> str:
        """Where the value of ``name`` came from: the file or option, and the evidence tag."""
        origin = self.origins.get(name, "")
        tag = self.provenance.get(name)
        return f"{origin} [{tag}]" if tag else origin

    def rows(self) -> list[dict[str, str]]:
        """One row per parameter: name, value, unit, allowed range, symbol, meaning, source."""
        rows = []
        for spec in SPECS:
            value = self.values[spec.name]
            text = format_quantity(value, spec)
            number, _, unit = text.partition(" ") if spec.kind in ("float", "float_or_auto") else (text, "", "")
            if value == "auto":  # the value it takes here, with its unit
                number, unit = self.quantity_text(spec.name), spec.display_unit
            rows.append(dict(name=spec.name, value=number, unit=unit, range=spec.range_text(),
                             symbol=spec.symbol, description=spec.description,
                             pressure=spec.pressure_reference, source=self.source_of(spec.name)))
        return rows

    def to_toml(self) -> str:
        """The whole set as a TOML parameter file that :func:`load_parameter_file` reads back."""
        lines = ["[source]"]
        source = dict(self.source)
        if self.changes:  # read back, this file is its own base: its name and notes say what changed
            source["name"] = self.label
            note = f"{self.name} with {self.changes_text()}"
            source["notes"] = f"{str(source['notes']).rstrip('. ')}; {note}" if source.get("notes") else note
        for key, value in source.items():
            if key != "extends":
                lines.append(f"{key} = {_toml_value(value)}")
        section = None
        for spec in SPECS:
            head, key = spec.name.rsplit(".", 1)
            if head != section:
                lines += ["", f"[{head}]"]
                section = head
            value = self.values[spec.name]
            text = format_quantity(value, spec, exact=True)  # read back bit for bit
            rendered = ("true" if value else "false") if spec.kind == "bool" else _toml_value(
                float(text) if spec.kind == "float" and not spec.display_unit else text)
            if value == "auto":  # a comment: the file still reads back as "auto", rules and all
                rendered += f"  # = {format_quantity(auto.resolve(self.values, spec.name), spec)} in this set"
            lines.append(f"{key} = {rendered}")
        if self.provenance:
            lines += ["", "[provenance]"]
            lines += [f"{_toml_value(k)} = {_toml_value(v)}" for k, v in self.provenance.items()]
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict[str, Any]:
        """Values as display-unit text, for JSON summaries."""
        return {spec.name: format_quantity(self.values[spec.name], spec, exact=True) for spec in SPECS}


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    # A TOML basic string is a JSON string for these purposes (\n, \t, \", \\, \uXXXX escapes); a
    # multi-line note (the city-car set's sizing rule) must not break the file. DEL is escaped too.
    return json.dumps(str(value), ensure_ascii=False).replace("\x7f", "\\u007f")


def _validate(pset: ParameterSet) -> None:
    values = pset.values
    missing = [s.name for s in SPECS if s.name not in values]
    if missing:
        raise ParameterError(f"parameter set {pset.name!r} is missing {', '.join(missing)}")
    for spec in SPECS:
        _check_range(spec, values[spec.name], pset.origins.get(spec.name, ""))

    def fail(name, message, *others):
        # blame where the rule was broken: the origin of a parameter changed from the base
        # (a --set, a sweep design), not the base set that only supplied the other value
        origin = pset.origins.get(name, "")
        if name not in pset.changes:
            origin = next((pset.origins.get(o, "") for o in others if o in pset.changes), origin)
        where = f" (from {origin})" if origin else ""
        raise ParameterError(f"{name} = {pset.quantity_text(name)} {message}{where}")

    if values["friction.coulomb"] > values["friction.static"]:
        fail("friction.coulomb", f"must not exceed friction.static = {pset.quantity_text('friction.static')}",
             "friction.static")
    if values["motor.coulomb_torque"] > values["motor.breakout_torque"]:
        fail("motor.coulomb_torque",
             f"must not exceed motor.breakout_torque = {pset.quantity_text('motor.breakout_torque')}",
             "motor.breakout_torque")
    if values["valve.switch_margin"] >= 0.5 * values["convertor.stroke"]:
        fail("valve.switch_margin", f"must be less than half of convertor.stroke = "
                                    f"{pset.quantity_text('convertor.stroke')}", "convertor.stroke")
    if values["hydraulics.vapour_pressure"] >= values["ambient.pressure"]:
        fail("hydraulics.vapour_pressure", f"must be below ambient.pressure = {pset.quantity_text('ambient.pressure')}"
                                           " (the entrained air is measured from it)")
    if values["convertor.area_ratio_definition"] == "per_piston" and values["convertor.area_ratio"] <= 2.0:
        fail("convertor.area_ratio", "must be > 2 with area_ratio_definition = per_piston "
                                     "(the static intensification n/2 must exceed 1)",
             "convertor.area_ratio_definition")
    from alpc.parameters.geometry import bore_areas, effective_areas

    A_p, A_h = bore_areas(values)
    for name, area in effective_areas(values).items():
        bore, rod = ("air", A_p) if name.startswith("A_p") else ("oil", A_h)
        if area <= 0.05 * rod:
            side = name[-1]
            fail(f"convertor.{bore}_rod_diameter_{side}",
                 f"leaves {area / rod:.0%} of the {bore} bore area; the rod must be thinner than the bore "
                 f"({math.sqrt(4 * rod / math.pi) * 1e3:.4g} mm)",
                 f"convertor.{bore}_bore", "convertor.area_ratio", "convertor.area_ratio_mode",
                 "convertor.area_ratio_definition")


def _read_toml(path: Path, origin: str) -> dict:
    return read_config(path, f"parameter file {origin}", ParameterError, limit=CONFIG_FILE_BYTES)


def _check_source_keys(source: dict, origin: str) -> None:
    for key in source:
        if key in SOURCE_KEYS or str(key).startswith("calibration_"):
            continue
        close = difflib.get_close_matches(str(key), SOURCE_KEYS, n=2, cutoff=0.6)
        hint = f"; did you mean {', '.join(close)}?" if close else f"; expected {', '.join(SOURCE_KEYS)}"
        raise ParameterError(f"unknown key {key!r} in [source] of {origin}{hint}")


def _resolve_extends(extends, folder: Path | None, origin: str) -> str:
    """The set named by ``extends``: a built-in name as it is, a relative file path against
    ``folder``, the folder of the file that names it (not the current folder)."""
    if not isinstance(extends, str) or not extends.strip():
        raise ParameterError(f"[source] extends = {extends!r} in {origin} must be a parameter set name or a .toml file")
    if _is_builtin(extends):
        return extends
    path = Path(extends)
    if not path.is_absolute() and folder is not None:
        path = folder / path
    return str(path)


def _identity(name_or_path: str) -> str:
    """What a set is, for cycle detection: a built-in name or a file's resolved path."""
    text = str(name_or_path)
    if _is_builtin(text):
        return f"built-in:{text}"
    try:
        return str(Path(text).resolve())
    except (OSError, RuntimeError):  # a symbolic link loop: read_config names it when it is opened
        return str(Path(text).absolute())


MAX_NAME_CHARS = 1024  # a set name or file path; the OS refuses longer paths anyway (ENAMETOOLONG)


def _shown(text: str) -> str:
    return repr(text) if len(text) <= 80 else f"{text[:40]!r}... ({len(text)} characters)"


def _is_builtin(text: str) -> bool:
    return not text.endswith(".toml") and text in builtin_set_names()


def _from_data(data: dict, origin: str, default_name: str, _seen: tuple = (),
               folder: Path | None = None) -> ParameterSet:
    source = dict(data.pop("source", {}) or {})
    provenance = data.pop("provenance", {}) or {}
    if not isinstance(source, dict) or not isinstance(provenance, dict):
        raise ParameterError(f"[source] and [provenance] in {origin} must be tables")
    _check_source_keys(source, origin)
    provenance = {parameter_name(name, f"{origin} [provenance]"): value for name, value in provenance.items()}
    for name in provenance:
        if name not in SPECS_BY_NAME:
            raise _unknown(name, f"{origin} [provenance]")
    extends = source.get("extends")
    flat = {parameter_name(name, origin): value for name, value in _flatten(data, origin).items()}
    for name in flat:
        if name not in SPECS_BY_NAME:
            raise _unknown(name, origin)
    own_name = source.get("name")
    base = None
    if extends is None:
        base_values, base_origins, base_provenance = {}, {}, {}
    else:
        base = load_parameter_set(_resolve_extends(extends, folder, origin), _seen=_seen,
                                  _via=f" (from [source] extends in {origin})")
        base_values, base_origins, base_provenance = dict(base.values), dict(base.origins), dict(base.provenance)
        merged_source = dict(base.source)
        merged_source.update(source)
        source = merged_source
    values, origins = base_values, base_origins
    changed = []  # the file's values that differ from its base's
    for name, raw in flat.items():
        spec = SPECS_BY_NAME[name]
        value = _convert(spec, raw, origin, numbers_are_si=False)
        if base is not None and value != base.values[name]:
            changed.append(name)
        values[name] = value
        origins[name] = origin
        base_provenance.pop(name, None)
    base_provenance.update({k: str(v) for k, v in provenance.items()})
    missing = [s.name for s in SPECS if s.name not in values]
    if missing:
        raise ParameterError(f"parameter file {origin} is missing {', '.join(missing[:5])}"
                             f"{' ...' if len(missing) > 5 else ''}; add [source] extends = \"paper\" "
                             f"to start from the built-in set")
    changes: tuple = ()
    if base is not None and (own_name is None or str(own_name) == base.name):
        # a file that extends a set without a name of its own is that set with the file's changes
        # ("paper + 2 changes"), never the set itself: its label, summary and parameters.toml say so
        name = base.name
        changes = tuple(dict.fromkeys(list(base.changes) + changed))
    else:
        name = str(own_name if own_name is not None else default_name)
    source["name"] = name
    return ParameterSet(name, values, origins, source, base_provenance, changes)


def load_parameter_set(name_or_path: str | Path = "paper", _seen: tuple = (), _via: str = "") -> ParameterSet:
    """Load a built-in set by name (``"paper"``, ``"paper-experiment"``) or a TOML file by path.

    A file may start from another set with ``[source] extends = "paper"`` and then list only
    what differs; a user file without ``extends`` must give every parameter.
    """
    text = str(name_or_path)
    if len(text) > MAX_NAME_CHARS or "\0" in text:
        what = "has a NUL character" if "\0" in text else f"is {len(text)} characters long"
        raise ParameterError(f"parameter set {text[:40]!r}... {what}; give a built-in set name "
                             f"({', '.join(builtin_set_names())}) or the path of a .toml file")
    # _seen: the chain of (identity, shown name) being loaded through `extends`, for cycles
    identity = _identity(text)
    if any(i == identity for i, _ in _seen):
        chain = " -> ".join([shown for _, shown in _seen] + [text])
        raise ParameterError(f"parameter files extend each other in a cycle: {chain}; one of them must "
                             f"extend a built-in set (extends = \"paper\") instead")
    _seen = _seen + ((identity, text),)
    builtin = SETS_DIR / f"{text}.toml"
    if _is_builtin(text):
        return _from_data(_read_toml(builtin, f"built-in set {text}"), f"built-in set {text}", text, _seen, SETS_DIR)
    path = Path(text)
    try:
        exists = path.exists()
    except OSError as exc:  # a path component too long for the file system
        raise ParameterError(f"parameter set {_shown(text)} cannot be read: {exc.strerror}") from None
    if not text.endswith(".toml") and not exists and not path.is_symlink():
        raise ParameterError(f"{_shown(text)} is neither a built-in parameter set ({', '.join(builtin_set_names())}) "
                             f"nor an existing .toml file{suggest_set(text)}")
    return _from_data(_read_toml(path, f"{path}{_via}"), str(path), path.stem, _seen, path.parent)


def parse_assignment(text: str, option: str = "--set") -> tuple[str, str]:
    """``"convertor.stroke=1100mm"`` -> ``("convertor.stroke", "1100mm")`` for ``--set`` and the
    other NAME=VALUE options."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        example = " e.g. convertor.stroke=1100mm" if option == "--set" else ""
        raise ParameterError(f"{option} {text!r} must look like NAME=VALUE{',' if example else ''}{example}")
    if "=" in value:  # "convertor.stroke=900mm=1": not a value (it was read as 900 mm)
        raise ParameterError(f"{option} {text!r} has more than one '='; give one NAME=VALUE per {option}")
    return name.strip(), value.strip()
