"""Parameter files that would break the loader (issue 12): `extends` cycles, absurdly deep TOML,
relative `extends` paths and unknown `[source]` keys. Oracles: the docs' rules for parameter
files (a relative path is resolved against the folder of the file that names it, as a sweep
spec's `base` is) and the error contract (one ParameterError naming the problem, no traceback)."""
from pathlib import Path

import pytest

from alpc import cli
from alpc.errors import ParameterError
from alpc.parameters import load_parameter_set


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_a_file_that_extends_itself_names_the_chain(tmp_path):
    """Oracle: the chain a.toml -> a.toml is a cycle; the error names it."""
    a = _write(tmp_path / "a.toml", '[source]\nextends = "a.toml"\n')
    with pytest.raises(ParameterError, match=r"cycle: .*a\.toml -> .*a\.toml"):
        load_parameter_set(a)


def test_a_two_file_cycle_names_the_chain(tmp_path):
    """Oracle: a -> b -> a is a cycle of two files; the message lists a, b, a in order."""
    a = _write(tmp_path / "a.toml", '[source]\nextends = "b.toml"\n')
    _write(tmp_path / "b.toml", '[source]\nextends = "a.toml"\n')
    with pytest.raises(ParameterError, match=r"cycle: .*a\.toml -> .*b\.toml -> .*a\.toml"):
        load_parameter_set(a)


@pytest.mark.parametrize("kind", ["tables", "inline tables", "arrays"])
def test_a_5000_deep_file_is_one_line(tmp_path, capsys, kind):
    """Oracle: the error contract: exit 2, one line saying the file is nested too deeply (a
    RecursionError traceback before)."""
    body = {"tables": "[" + ".".join(["a"] * 5000) + "]\nx = 1\n",
            "inline tables": "x = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n",
            "arrays": "x = " + "[" * 5000 + "]" * 5000 + "\n"}[kind]
    path = _write(tmp_path / "deep.toml", '[source]\nextends = "paper"\n' + body)
    assert cli.main(["params", "show", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nested" in err and str(path) in err, err


def test_relative_extends_is_resolved_against_the_files_folder(tmp_path, monkeypatch):
    """Oracle: docs: a relative path is resolved against the folder of the file that names it.
    designs/long.toml extends "base.toml", which is designs/base.toml (stroke 1.2 m), not a
    base.toml in the current folder (stroke 0.7 m)."""
    _write(tmp_path / "designs" / "base.toml", '[source]\nextends = "paper"\n[convertor]\nstroke = "1.2 m"\n')
    _write(tmp_path / "base.toml", '[source]\nextends = "paper"\n[convertor]\nstroke = "0.7 m"\n')
    long = _write(tmp_path / "designs" / "long.toml", '[source]\nextends = "base.toml"\n[supply]\npressure = "0.6 MPa"\n')
    monkeypatch.chdir(tmp_path)
    pset = load_parameter_set(long)
    assert pset["convertor.stroke"] == 1.2
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)  # nothing there: the result must not depend on the current folder
    assert load_parameter_set(long)["convertor.stroke"] == 1.2


def test_unknown_source_key_is_refused_with_close_matches(tmp_path):
    """Oracle: [source] keys are extends, name, title, citation, notes, reconstruction (and those a
    calibration writes); "extend" (a typo of extends) was silently ignored, so the file was read
    without its base."""
    path = _write(tmp_path / "x.toml", '[source]\nextend = "paper"\n[convertor]\nstroke = "1 m"\n')
    with pytest.raises(ParameterError, match=r"unknown key 'extend' in \[source\].*did you mean extends"):
        load_parameter_set(path)


def test_calibrated_set_source_keys_still_read_back(tmp_path):
    """Oracle: a set's own TOML (to_toml) reads back; the calibration keys are allowed."""
    base = load_parameter_set("paper")
    from alpc.parameters import ParameterSet

    calibrated = ParameterSet("c", base.values, base.origins,
                              dict(base.source, calibrated_from="paper", calibration_cost=1.5), base.provenance)
    path = _write(tmp_path / "c.toml", calibrated.to_toml())
    assert load_parameter_set(path).source["calibrated_from"] == "paper"


def test_a_file_that_extends_a_set_with_changed_values_is_not_that_set(tmp_path):
    """Oracle: the set's own values against its base's (the paper set's 900 mm stroke): a file that
    extends paper and changes the stroke is "paper + 1 change" with that change (its value, its
    origin), and the parameters.toml written from it says so in its name; it was reported as
    'paper' with no changes, and written back as name = "paper". A value equal to the base's is no
    change; a file with a name of its own is that set; a file extending such a file adds its own."""
    paper = load_parameter_set("paper")
    mine = _write(tmp_path / "mine.toml", '[source]\nextends = "paper"\n[convertor]\nstroke = "1100 mm"\n'
                                          'area_ratio = 8\n')
    pset = load_parameter_set(mine)
    assert paper["convertor.area_ratio"] == 8.0 and paper["convertor.stroke"] == pytest.approx(0.9)
    assert pset.label == "paper + 1 change" and pset.changes == ("convertor.stroke",)
    assert pset.changes_text() == f"convertor.stroke = 1100 mm (from {mine})"
    written = pset.to_toml()
    assert 'name = "paper + 1 change"' in written and 'name = "paper"\n' not in written
    again = load_parameter_set(_write(tmp_path / "again.toml", written))
    assert again.values == pset.values and again.label == "paper + 1 change"
    same = _write(tmp_path / "same.toml", '[source]\nextends = "paper"\n[convertor]\nstroke = "900 mm"\n')
    assert load_parameter_set(same).label == "paper"
    named = _write(tmp_path / "named.toml", '[source]\nextends = "paper"\nname = "long-stroke"\n'
                                            '[convertor]\nstroke = "1100 mm"\n')
    assert load_parameter_set(named).label == "long-stroke"
    on_top = _write(tmp_path / "on_top.toml", '[source]\nextends = "mine.toml"\n[supply]\npressure = "0.5 MPa"\n')
    assert load_parameter_set(on_top).changes == ("convertor.stroke", "supply.pressure")


@pytest.mark.parametrize("how", ["--params", "extends"])
def test_an_endless_file_is_read_only_up_to_the_limit(tmp_path, capsys, how):
    """Oracle: the error contract; /dev/zero never ends, so a reader without a bound reads until
    MemoryError: it is refused after CONFIG_FILE_BYTES (16 MB), one line naming it and, for extends,
    the file that named it."""
    from alpc.io.files import CONFIG_FILE_BYTES

    target = "/dev/zero"
    if how == "extends":
        target = str(_write(tmp_path / "ext.toml", '[source]\nextends = "/dev/zero"\n'))
    assert cli.main(["params", "show", target]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"parameter file /dev/zero" in err
    assert f"is larger than {CONFIG_FILE_BYTES // 2**20} MB" in err
    if how == "extends":
        assert f"(from [source] extends in {target})" in err


def test_a_symbolic_link_loop_and_a_huge_name_are_one_line(tmp_path, capsys):
    """Oracle: the OS's words for a link loop (ELOOP, "Too many levels of symbolic links"; a
    RuntimeError traceback before) and the error contract for a 120 kB set name (an OSError
    traceback before, ENAMETOOLONG): one short line each."""
    (tmp_path / "a.toml").symlink_to(tmp_path / "b.toml")
    (tmp_path / "b.toml").symlink_to(tmp_path / "a.toml")
    assert cli.main(["params", "show", str(tmp_path / "a.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "cannot be read: Too many levels of symbolic links" in err
    assert cli.main(["params", "show", "a" * 120_000]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and len(err) < 400 and "is 120000 characters long" in err
