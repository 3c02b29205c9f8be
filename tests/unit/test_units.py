"""Units at the edges: one rule for every dimensioned input (a unit is always required, for times
too), torques written Nm / N.m / N·m, and wrong-unit messages that say what the text was read as.
Oracles: the SI definitions (1 N m = 1 kg m^2 s^-2, 1 kN m = 1000 N m, 1 ms = 1e-3 s, exact to
1e-12 relative) and the error contract (name, value, what was expected, an example)."""
import pytest

from alpc.cli import attach_negative_values
from alpc.errors import ParameterError, ScenarioError
from alpc.parameters import SPECS_BY_NAME
from alpc.parameters.units import to_seconds, to_si

TORQUE = SPECS_BY_NAME["load.external_torque"]


@pytest.mark.parametrize("text, newton_metres", [
    ("1000Nm", 1000.0), ("1000 Nm", 1000.0), ("1000 N.m", 1000.0), ("1000 N·m", 1000.0),
    ("1000 N*m", 1000.0), ("2.5 kNm", 2500.0), ("12 N m", 12.0),
])
def test_torque_spellings_are_newton_metres(text, newton_metres):
    """Oracle: the definition of the newton metre (and the SI prefix k = 1e3); pint alone reads
    "Nm" as number_meter [length]/[mass], which this would refuse."""
    assert to_si(text, TORQUE, "test") == pytest.approx(newton_metres, rel=1e-12)


def test_nm_in_a_compound_unit_is_a_newton_metre():
    """Oracle: 1 N m s/rad damping = 1 kg m^2/s per radian; "Nm*s/rad" must mean the same."""
    damping = SPECS_BY_NAME["load.damping"]
    assert to_si("0.02 Nm*s/rad", damping, "test") == pytest.approx(to_si("0.02 N*m*s/rad", damping, "test"))


@pytest.mark.parametrize("name, text, fragments", [
    ("load.external_torque", "1000 kg", ["load.external_torque = '1000 kg' has the wrong unit",
                                         "read as 1000 kilogram [mass]", "expected a torque [N*m]"]),
    ("convertor.stroke", "900 kg", ["read as 900 kilogram [mass]", "expected a length [mm]"]),
    ("supply.pressure", "0.6 m", ["read as 0.6 meter [length]", "expected a pressure [MPa]"]),
])
def test_wrong_dimension_says_what_it_was_read_as(name, text, fragments):
    """Oracle: the error contract: the value, what pint read it as (magnitude, unit, dimension)
    and the expected kind with its display unit."""
    with pytest.raises(ParameterError, match="has the wrong unit") as info:
        to_si(text, SPECS_BY_NAME[name], "--set")
    for fragment in fragments:
        assert fragment in str(info.value)


@pytest.mark.parametrize("value, fragment", [
    ("20", "--duration = 20 has no unit; write 20s"),
    (20, "--duration = 20 has no unit; write \"20 s\""),
    ("1.5", "--duration = 1.5 has no unit; write 1.5s"),
    ("5 kg", "read as 5 kilogram [mass]"),
    ("abc", "must be a time such as 20s"),
])
def test_a_time_needs_a_unit_like_every_dimensioned_value(value, fragment):
    """Oracle: the rule of to_si (a dimensioned value without unit is refused) applied to times."""
    with pytest.raises(ScenarioError, match="--duration") as info:
        to_seconds(value, "--duration", ScenarioError)
    assert fragment in str(info.value)


@pytest.mark.parametrize("text, seconds", [("20s", 20.0), ("500 ms", 0.5), ("-5s", -5.0), ("2 min", 120.0),
                                           ("0", 0.0), (0, 0.0)])
def test_times_with_units(text, seconds):
    """Oracle: 1 ms = 1e-3 s, 1 min = 60 s; the sign is kept (the range check refuses it later);
    zero is zero in every unit, so "--smoothing 0" may stay bare."""
    assert to_seconds(text, "--duration", ScenarioError) == pytest.approx(seconds, rel=1e-12)


def test_negative_values_are_attached_to_their_option():
    """Oracle: argparse's documented "--opt=value" form; tokens that are not negative values,
    and options already carrying "=", are left alone."""
    argv = ["simulate", "--duration", "-5s", "--set", "x=1", "--output-step", "-.5ms", "--out", "run",
            "--rtol=1e-6", "-h"]
    assert attach_negative_values(argv) == ["simulate", "--duration=-5s", "--set", "x=1",
                                            "--output-step=-.5ms", "--out", "run", "--rtol=1e-6", "-h"]


@pytest.mark.parametrize("name, text, si", [
    ("convertor.stroke", "\u2212800 mm", -0.8), ("vehicle.grade", "\u22125deg", -5 * 3.141592653589793 / 180),
    ("convertor.stroke", "1e\u22123 m", 1e-3), ("hydraulics.vapour_pressure", "\u22120 kPa", 0.0),
])
def test_the_unicode_minus_sign_is_read_as_a_minus(name, text, si):
    """Oracle: U+2212 is the minus sign of Unicode (typeset text, word processors): "−800 mm" is
    -0.8 m, not the 800 mm pint made of it by skipping the character (the range check then
    refuses a negative stroke in its turn)."""
    assert to_si(text, SPECS_BY_NAME[name], "--set") == pytest.approx(si, rel=1e-12, abs=0.0)
    assert to_seconds("\u22125s", "--duration", ScenarioError) == -5.0


@pytest.mark.parametrize("name, text, fragment", [
    ("convertor.area_ratio", "8_0", "'8_0' has an underscore in its number; write 80 if that is the number meant"),
    ("convertor.stroke", "1_000 mm", "write 1000 if that is the number meant"),
    ("convertor.stroke", "10**400 mm", "it has a number in its unit '**400 mm'"),
    ("convertor.stroke", "9**9**9 mm", "it has a number in its unit '**9**9 mm'"),
    ("convertor.stroke", "5 \u2212 3 mm", "it has '-' in its unit '- 3 mm'"),
    ("convertor.stroke", "2*450 mm", "it has a number in its unit '*450 mm'"),
    ("convertor.stroke", "1 m + 1 m", "it has '+' in its unit"),
    ("convertor.stroke", "1e400 mm", "is too large for a number (beyond 1.8e308)"),
    ("convertor.stroke", "inf mm", "'inf mm' must be a finite number"),
    ("convertor.area_ratio", "nan", "'nan' must be a finite number"),
    ("convertor.stroke", "\u20135 mm", "starts with a dash (U+2013), not a minus sign"),
    ("convertor.stroke", "\uff19\uff10\uff10 mm", "must start with a number"),
    ("convertor.stroke", "mm", "'mm' must start with a number; expected a value in mm"),
    ("supply.pressure", "0.6 MPa^9^9", "it has a number in its unit"),
])
def test_a_value_is_one_number_and_its_unit_and_arithmetic_never_reaches_pint(monkeypatch, name, text, fragment):
    """Oracle: the error contract (name, value as written, why, origin) and the rule of
    alpc.parameters.units.split_quantity: the number is read by alpc (ASCII digits, one point, an
    exponent), the unit holds numbers only as whole exponents. pint's parser evaluates what it is
    given ("10**400 mm" overflowed, "9**9**9 mm" ran for ever, "5 − 3 mm" became 15 mm): the text
    is refused before pint sees any of it (its registry raises here if called)."""
    from alpc.parameters import units

    def no_pint():
        raise AssertionError("pint was asked to read a refused value")

    monkeypatch.setattr(units, "registry", no_pint)
    monkeypatch.setattr(units.unit_memo, "get", lambda key: None)
    with pytest.raises(ParameterError, match=r" \(from --set\)$") as info:
        to_si(text, SPECS_BY_NAME[name], "--set")
    message = str(info.value)
    assert message.startswith(f"{name} = {text!r} ") and "\n" not in message
    assert fragment in message


def test_a_value_beyond_a_float_in_si_is_refused():
    """Oracle: 1e308 km = 1e311 m, beyond the largest float (1.8e308): refused, not stored as inf."""
    with pytest.raises(ParameterError, match=r"convertor.stroke = '1e308 km' is too large: it is beyond a float in m"):
        to_si("1e308 km", SPECS_BY_NAME["convertor.stroke"], "--set")


@pytest.mark.parametrize("text", ["1_0s", "9**9**9 s", "inf s", "nan s", "1e400s", "1e308 h", "2*10 s"])
def test_a_time_is_one_number_and_its_unit(text):
    """Oracle: the same rule for times (--duration, --max-offset, spec keys): one line naming the
    option and the text; no infinite or arithmetic time reaches a run (validate --max-offset "inf s"
    ended in an OverflowError)."""
    with pytest.raises(ScenarioError, match=r"^--max-offset = ") as info:
        to_seconds(text, "--max-offset", ScenarioError)
    assert text in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("text, value", [("1.5", 1.5), ("\u22121.5e3", -1500.0), (" 80 ", 80.0), (".5", 0.5)])
def test_plain_numbers(text, value):
    """Oracle: decimal notation as Python's float() reads it, with U+2212 as a minus."""
    from alpc.parameters.units import read_number

    assert read_number(text) == value


@pytest.mark.parametrize("text, fragment", [("8_0", "write 80"), ("1,5", "must be a plain number"),
                                            ("inf", "finite"), ("2**10", "must be a plain number"),
                                            ("\u0663", "must be a plain number"), ("1e999", "too large")])
def test_plain_numbers_refused(text, fragment):
    """Oracle: float() accepts "8_0" (80), "inf" and non-ASCII digits; a number alpc reads does not."""
    from alpc.parameters.units import QuantityTextError, read_number

    with pytest.raises(QuantityTextError, match=fragment):
        read_number(text)
