"""Reading measured CSV files (alpc.measured.records).

Oracles: hand conversions of the units (1 L/min = 1/60000 m^3/s, 60 r/min = 2*pi rad/s, gauge =
absolute - p_atm), hashlib for the file hash, and for every bad input the issue's contract: a
DataError whose one-line message names the file and the column or line.
"""
import hashlib
import json
import math
import re

import numpy as np
import pytest

from alpc.data import synthetic_data_path
from alpc.errors import DataError
from alpc.measured.records import parse_header, read_mapping, read_measurements, signal_for_name

EXACT = 1e-12


def write(tmp_path, text, name="run.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def table(header, rows=25, make=lambda k: [k * 0.01, 10.0 + k, 1000.0 + k, 1.0]):
    lines = [header] + [",".join(f"{v:g}" for v in make(k)) for k in range(rows)]
    return "\n".join(lines) + "\n"


GOOD_HEADER = "time [s],flow [L/min],speed [r/min],pressure [MPa gauge]"


@pytest.mark.parametrize("header, expected", [
    ("pressure [MPa gauge]", ("pressure", "MPa", "gauge")),
    ("air_pressure_1 [bar abs]", ("air_pressure_1", "bar", "absolute")),
    ("p_HP gauge [bar]", ("p_HP", "bar", "gauge")),
    ("time [ms]", ("time", "ms", None)),
    ("flow", ("flow", None, None)),
    ("speed [r/min]", ("speed", "r/min", None)),
])
def test_parse_header(header, expected):
    """Oracle: the header grammar 'name [unit reference]'. Exact."""
    assert parse_header(header) == expected


def test_names_and_aliases():
    """Oracle: the alias table and exact alpc names. Exact."""
    assert signal_for_name("flow") == "motor_flow"
    assert signal_for_name("Rotate speed") == "motor_speed"
    assert signal_for_name("delivery_flow") == "delivery_flow"
    assert signal_for_name("oil pressure a1") == "oil_pressure_A1"
    assert signal_for_name("temperature of the oil") is None


def test_shipped_synthetic_record():
    """Oracle: the generator's settings (2000 rows at 10 ms, three signals, labelled synthetic)
    and hashlib's sha256. Tolerance: exact, flow conversion to round-off."""
    path = synthetic_data_path()
    m = read_measurements(path)
    assert m.time.size == 2000 and m.sampling_step == pytest.approx(0.01, rel=1e-9)
    assert set(m.signals) == {"motor_flow", "motor_speed", "delivery_pressure"}
    assert any("SYNTHETIC" in line for line in m.comments)
    assert m.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert path.stat().st_size < 1_000_000
    raw = np.loadtxt(path, delimiter=",", comments="#", skiprows=5)
    assert np.allclose(m.signals["motor_flow"], raw[:, 1] / 6e4, rtol=EXACT, atol=0)


def test_units_are_converted_to_si(tmp_path):
    """Oracle: hand conversions: ms -> s, rpm -> rad/s, bar gauge -> Pa gauge, kPa abs -> Pa abs,
    degree-free L/s. Tolerance: round-off (1e-12 relative)."""
    header = "time [ms],Q [L/s],n [rpm],p [bar gauge],air_pressure_1 [kPa abs]"
    path = write(tmp_path, table(header, make=lambda k: [10.0 * k, 0.5, 60.0, 10.0, 500.0]))
    m = read_measurements(path)
    assert m.time[1] == pytest.approx(0.01, rel=EXACT)
    assert m.signals["motor_flow"][0] == pytest.approx(5e-4, rel=EXACT)
    assert m.signals["motor_speed"][0] == pytest.approx(2 * math.pi, rel=EXACT)
    assert m.signals["delivery_pressure"][0] == pytest.approx(1e6, rel=EXACT)
    assert m.signals["air_pressure_1"][0] == pytest.approx(5e5, rel=EXACT)
    assert m.columns["motor_speed"] == "n [rpm]"


def test_gauge_and_absolute_follow_the_model(tmp_path):
    """Oracle: oil pressures are gauge in the model and air pressures absolute, so
    delivery 1.2 MPa abs -> 1.2e6 - p_atm gauge and air 0.5 MPa gauge -> 0.5e6 + p_atm abs."""
    header = "time [s],delivery_pressure [MPa abs],air_pressure_2 [MPa gauge]"
    path = write(tmp_path, table(header, make=lambda k: [0.01 * k, 1.2, 0.5]))
    m = read_measurements(path, ambient_pressure=100e3)
    assert m.signals["delivery_pressure"][0] == pytest.approx(1.1e6, rel=EXACT)
    assert m.signals["air_pressure_2"][0] == pytest.approx(0.6e6, rel=EXACT)


def test_comments_semicolons_and_blank_lines(tmp_path):
    """Oracle: '#' lines anywhere and blank lines are skipped; the delimiter is found from the header."""
    text = "# a comment\n\ntime [s];flow [L/min]\n" + "".join(
        f"{0.01 * k:g};{k}\n" + ("# mid-file comment\n" if k == 3 else "") for k in range(25))
    m = read_measurements(write(tmp_path, text))
    assert m.time.size == 25 and m.comments == ["a comment", "mid-file comment"]


@pytest.mark.parametrize("suffix", ["toml", "json"])
def test_mapping_file(tmp_path, suffix):
    """Oracle: the mapping names the columns, units and reference; the values convert as by hand."""
    csv = write(tmp_path, table("Zeit,Durchfluss,Drehzahl [1/min],Druck",
                                make=lambda k: [k * 10.0, 6.0, 120.0, 2.0]))
    entries = {"time": {"column": "Zeit", "unit": "ms"},
               "signals": {"motor_flow": {"column": "Durchfluss", "unit": "L/min"},
                           "motor_speed": {"column": "Drehzahl", "unit": "rev/min"},
                           "delivery_pressure": {"column": "Druck", "unit": "bar", "reference": "gauge"}}}
    if suffix == "json":
        mapping = write(tmp_path, json.dumps(entries), "map.json")
    else:
        mapping = write(tmp_path, 'time = { column = "Zeit", unit = "ms" }\n[signals]\n'
                                  'motor_flow = { column = "Durchfluss", unit = "L/min" }\n'
                                  'motor_speed = { column = "Drehzahl", unit = "rev/min" }\n'
                                  'delivery_pressure = { column = "Druck", unit = "bar", reference = "gauge" }\n',
                        "map.toml")
    m = read_measurements(csv, mapping=mapping)
    assert m.time[2] == pytest.approx(0.02, rel=EXACT)
    assert m.signals["motor_flow"][0] == pytest.approx(1e-4, rel=EXACT)
    assert m.signals["motor_speed"][0] == pytest.approx(4 * math.pi, rel=EXACT)
    assert m.signals["delivery_pressure"][0] == pytest.approx(2e5, rel=EXACT)


def _rows_with(bad_line_index, bad_value, rows=25):
    lines = [GOOD_HEADER]
    for k in range(rows):
        cells = [f"{0.01 * k:.2f}", "10", "1000", "1.0"]
        if k == bad_line_index:
            cells[1] = bad_value
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


BAD_FILES = {
    "no time column": ("flow [L/min],speed [r/min]\n" + "1,2\n" * 25, ["run.csv", "no time column"]),
    "column without unit": (table("time [s],flow,speed [r/min],pressure [MPa gauge]"), ["'flow'", "no unit"]),
    "unknown unit": (table("time [s],flow [L/mn],speed [r/min],pressure [MPa gauge]"),
                     ["'flow [L/mn]'", "unknown unit"]),
    "wrong kind of unit": (table("time [s],flow [MPa],speed [r/min],pressure [MPa gauge]"),
                           ["'flow [MPa]'", "cannot be converted"]),
    "speed without angle": (table("time [s],flow [L/min],speed [1/min],pressure [MPa gauge]"),
                            ["'speed [1/min]'", "angle"]),
    "pressure without reference": (table("time [s],flow [L/min],speed [r/min],pressure [MPa]"),
                                   ["'pressure [MPa]'", "gauge or absolute"]),
    "unknown column": (table("time [s],flow [L/min],sped [r/min],pressure [MPa gauge]"),
                       ["'sped [r/min]'", "speed"]),
    "ambiguous column": (table("time [s],delivery flow [L/min],speed [r/min],pressure [MPa gauge]"),
                         ["ambiguous", "motor_flow"]),
    "two columns, one signal": (table("time [s],flow [L/min],motor_flow [L/min],pressure [MPa gauge]"),
                                ["both motor_flow"]),
    "text in data": (_rows_with(7, "abc"), ["line 9", "'flow [L/min]'", "'abc' is not a number"]),
    "NaN in data": (_rows_with(7, "nan"), ["line 9", "'flow [L/min]'", "not finite"]),
    "empty cell": (_rows_with(7, ""), ["line 9", "is empty"]),
    "ragged row": (GOOD_HEADER + "\n" + "0,1,2,3\n" * 3 + "0.5,1,2\n" + "".join(f"{k},1,2,3\n" for k in range(1, 25)),
                   ["line 5", "3 fields"]),
    "duplicated time": ("\n".join([GOOD_HEADER] + [f"{t:.2f},1,2,3" for t in [0, 0.01, 0.02, 0.02] + [
        0.03 + 0.01 * k for k in range(22)]]) + "\n", ["line 5", "repeats the time of line 4"]),
    "time going back": ("\n".join([GOOD_HEADER] + [f"{t:.2f},1,2,3" for t in [0, 0.01, 0.03, 0.02] + [
        0.04 + 0.01 * k for k in range(22)]]) + "\n", ["line 5", "goes back in time"]),
    "too few samples": (table(GOOD_HEADER, rows=5), ["5 data rows", "at least 20"]),
    "only comments": ("# nothing\n", ["no header"]),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_files_are_rejected_with_one_clear_line(tmp_path, case):
    """Oracle: the issue's Bad input list. Each error is one line naming the file and the column
    or line (checked by the expected fragments)."""
    text, fragments = BAD_FILES[case]
    path = write(tmp_path, text)
    with pytest.raises(DataError, match=re.escape(fragments[-1])) as info:
        read_measurements(path)
    message = str(info.value)
    assert "\n" not in message and "run.csv" in message
    for fragment in fragments:
        assert fragment in message, (case, message)


def test_missing_and_unreadable_files(tmp_path):
    """Oracle: the issue's 'missing or unreadable file'. One line naming the file."""
    with pytest.raises(DataError, match="does not exist"):
        read_measurements(tmp_path / "nothing.csv")
    with pytest.raises(DataError, match="is a folder"):
        read_measurements(tmp_path)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(DataError, match="binary.csv cannot be read"):
        read_measurements(binary)


def test_bad_mapping_files(tmp_path):
    """Oracle: mapping errors name the mapping file and the entry."""
    csv = write(tmp_path, table("t_ms,Q,n,p"))
    cases = {
        "missing.toml": (None, "does not exist"),
        "bad.toml": ("time = [", "not valid TOML"),
        "signal.toml": ('time = "t_ms"\n[signals]\nmotor_flo = "Q"\n', "did you mean motor_flow"),
        "column.toml": ('time = { column = "t_ms", unit = "ms" }\n[signals]\nmotor_flow = { column = "Qx", unit = "L/min" }\n',
                        "no column 'Qx'"),
        "nounit.toml": ('time = { column = "t_ms", unit = "ms" }\n[signals]\nmotor_flow = "Q"\n', "has no unit"),
    }
    for name, (text, fragment) in cases.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        with pytest.raises(DataError, match=re.escape(fragment)) as info:
            read_measurements(csv, mapping=path)
        assert fragment in str(info.value) and "\n" not in str(info.value), (name, str(info.value))
    assert read_mapping(write(tmp_path, 'time = "t_ms [ms]"\n[signals]\nmotor_flow = "Q"\n', "ok.toml"))["entries"]
