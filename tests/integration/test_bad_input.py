"""Bad input that used to get through (a hostile trial: tracebacks, hangs, silent changes), each
class now one line on stderr with exit code 2 and nothing written, or read as meant.

Oracle: the error contract of docs/reliability.md (exit 2; one line ``alpc: error: NAME = VALUE
must be ... (from ORIGIN)`` naming the option or the file key the user wrote; no traceback; no
output folder), and for the sweep ``--force`` case the old folder's bytes before and after. Cases
that once hung run in a child process, whose deadline only keeps a hang from hanging the run;
the assertion is on its exit code and message.
"""
from __future__ import annotations

import subprocess
import sys

import pytest

from alpc import cli

FILES = {
    "long.csv": "time [s],speed [km/h]\n0,0\n1e9,50\n",
    "nonutf8.csv": b"time [s],speed [km/h]\n0,0\n10,\xff\xfe5\n",
    "bigcell.csv": "time [s],supply_pressure_gauge [MPa]\n0," + "1" * 140_000 + "\n",
    "underscore.csv": "time [s],speed [km/h]\n0,0\n1_0,50\n",
    "grid.toml": '[sweep]\nmethod = "grid"\n[parameters]\n'
                 '"convertor.stroke" = { min = "500 mm", max = "1500 mm", points = 1000 }\n'
                 '"convertor.area_ratio" = { min = 5, max = 12, points = 1000 }\n',
    "points.toml": '[sweep]\nmethod = "grid"\n[parameters]\n'
                   '"convertor.stroke" = { min = "500 mm", max = "1500 mm", points = 1000000000000 }\n',
    "minus.toml": '[sweep]\nmethod = "list"\n[parameters]\n"convertor.stroke" = { values = ["\u2212800 mm"] }\n',
    "rtol.toml": '[sweep]\nmethod = "list"\n[scenario]\nrtol = 0\n[parameters]\n'
                 '"convertor.stroke" = { values = ["800 mm"] }\n',
    "drive_step.toml": '[sweep]\nmethod = "list"\nbase = "city-car"\n[drive]\ncycle = "constant:50km/h:600s"\n'
                       'output_step = "1e-9 s"\n[parameters]\n"vehicle.mass" = { values = ["800 kg"] }\n',
}
OPTIMIZE = ('[optimize]\nbase = "paper"\npopulation = {population}\ngenerations = {generations}\n[scenario]\n'
            'duration = "1 s"\n[parameters]\n"convertor.area_ratio" = {{ min = 4, max = 14 }}\n'
            '[objectives]\ntorque_mean = "max"\n[constraints]\npressure_max = "{bound}"\n')
FILES["population.toml"] = OPTIMIZE.format(population=1_000_000_000, generations=1, bound="<= 8 MPa")
FILES["generations.toml"] = OPTIMIZE.format(population=4, generations=1_000_000_000, bound="<= 8 MPa")
FILES["nan_bound.toml"] = OPTIMIZE.format(population=4, generations=1, bound="<= nan MPa")
SENSITIVITY = ('[sensitivity]\nmethod = "{method}"\nbase = "paper"\nsamples = 4\n{key}\n[scenario]\nduration = "1 s"\n'
               '[parameters]\n"convertor.area_ratio" = {{ min = 6, max = 10 }}\n'
               '"supply.pressure" = {{ min = "0.5 MPa", max = "0.7 MPa" }}\n[metrics]\nnames = ["torque_mean"]\n')
FILES["levels_sobol.toml"] = SENSITIVITY.format(method="sobol", key="levels = 4")
FILES["second_morris.toml"] = SENSITIVITY.format(method="morris", key="second_order = true")


@pytest.fixture
def files(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    for name, body in FILES.items():
        (folder / name).write_bytes(body if isinstance(body, bytes) else body.encode("utf-8"))
    return folder


CASES = {
    # alpc drive: constant: cycles, cycle files, output step, tolerances (tracebacks or hangs before)
    "constant inf": (["drive", "--cycle", "constant:inf:600s"], "the speed 'inf' must be a finite number"),
    "constant 1e400": (["drive", "--cycle", "constant:1e400km/h:600s"], "is too large for a number"),
    "constant 5000 digits": (["drive", "--cycle", "constant:" + "1" * 5000 + "km/h:600s"],
                             "the speed is 5004 characters long; a value has at most 100 (from --cycle)"),
    "constant 1e30 km/h": (["drive", "--cycle", "constant:1e30km/h:600s"],
                           "must have a speed > 0 km/h and <= 400 km/h (it is 1e+30 km/h) (from --cycle)"),
    "constant 1e9 s": (["drive", "--cycle", "constant:50km/h:1e9s"],
                       "must have a duration > 10 s and <= 86400 s (24 h) (it is 1e+09 s) (from --cycle)"),
    "cycle over 1e9 s": (["drive", "--cycle", "{in}/long.csv"], "is more than 86400 s (24 h) after the first row"),
    "cycle not UTF-8": (["drive", "--cycle", "{in}/nonutf8.csv"], "is not UTF-8 text (byte 29 is 0xff)"),
    "cycle cell 1_0": (["drive", "--cycle", "{in}/underscore.csv"], "'1_0' has an underscore in its number; write 10"),
    "drive output step 1e-9 s": (["drive", "--output-step", "1e-9s"],
                                 "--output-step = 1e-9s must be large enough for at most 5,000,000 samples"),
    "drive rtol 0": (["drive", "--rtol", "0"], "--rtol = 0 must be a number > 1e-10 and <= 0.01"),
    "drive repeat 1_0": (["drive", "--repeat", "1_0"], "--repeat = '1_0' has an underscore in its number; write 10"),
    "simulate rtol 0": (["simulate", "--rtol", "0"], "--rtol = 0 must be between 1e-12 and 1e-2"),
    "simulate output step": (["simulate", "--output-step", "1e-9s"], "--output-step = 1e-9s must be large enough"),
    "simulate duration": (["simulate", "--duration", "5000s"], "--duration = 5000s must be > 0 s and <= 3600 s"),
    "simulate rtol nan": (["simulate", "--rtol", "nan"], "--rtol = 'nan' must be a finite number"),
    "simulate rtol 1_0": (["simulate", "--atol", "1_0e-6"], "--atol = '1_0e-6' has an underscore in its number"),
    # quantities
    "10**400 mm": (["simulate", "--set", "convertor.stroke=10**400 mm"],
                   "convertor.stroke = '10**400 mm' cannot be read as a quantity: it has a number in its unit"),
    "8_0": (["simulate", "--set", "convertor.area_ratio=8_0"],
            "convertor.area_ratio = '8_0' has an underscore in its number; write 80"),
    "minus stroke": (["simulate", "--set", "convertor.stroke=\u2212800 mm"], "convertor.stroke = -800 mm must be > 0 mm"),
    "input cell over 128 kB": (["simulate", "--input", "{in}/bigcell.csv"],
                               "line 2: field larger than field limit (131072); a cell holds one number"),
    "max offset inf": (["validate", "--data", "{data}", "--max-offset", "inf s"],
                       "--max-offset = 'inf s' must be a finite number"),
    # studies
    "grid of 1e6 designs": (["sweep", "{in}/grid.toml", "--dry-run"],
                            "the grid has 1000 x 1000 = 1000000 designs, more than 100000"),
    "grid of 1e12 points": (["sweep", "{in}/points.toml", "--dry-run"],
                            "[parameters] convertor.stroke points = 1000000000000 must be an integer from 2 to 100000"),
    "sweep minus value": (["sweep", "{in}/minus.toml", "--dry-run"], "convertor.stroke = -800 mm must be > 0 mm"),
    "sweep rtol 0": (["sweep", "{in}/rtol.toml", "--dry-run"], "rtol.toml [scenario] rtol = 0 must be between"),
    "drive sweep output step": (["sweep", "{in}/drive_step.toml", "--dry-run"],
                                "drive_step.toml [drive] output_step = '1e-9 s' must be large enough"),
    "population 1e9": (["optimize", "{in}/population.toml", "--dry-run"],
                       "[optimize] population = 1000000000 must be an integer from 4 to 10000"),
    "generations 1e9": (["optimize", "{in}/generations.toml", "--dry-run"],
                        "[optimize] generations = 1000000000 must be an integer from 1 to 10000"),
    "--generations 1e9": (["optimize", "paper", "--generations", "1000000000", "--dry-run"],
                          "--generations = 1000000000 must be an integer from 1 to 10000"),
    "constraint nan": (["optimize", "{in}/nan_bound.toml", "--dry-run"],
                       "pressure_max = '<= nan MPa': 'nan MPa' must be a finite number"),
    "levels with Sobol'": (["sensitivity", "{in}/levels_sobol.toml", "--dry-run"],
                           "[sensitivity] levels is for method = \"morris\" (Morris), not 'sobol'"),
    "second_order with Morris": (["sensitivity", "{in}/second_morris.toml", "--dry-run"],
                                 "[sensitivity] second_order is for method = \"sobol\" (Sobol'), not 'morris'"),
    "--samples not a power of two": (["sensitivity", "paper", "--samples", "100", "--dry-run"],
                                     "--samples = 100 must be a power of two"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_exit_2_and_nothing_written(case, files, tmp_path, capsys, monkeypatch):
    """Each class of the trial (module docstring): exit 2, one line with the fragment, which names
    the option or key as written; no traceback and no output folder."""
    from importlib import resources

    argv, fragment = CASES[case]
    data = str(resources.files("alpc.data") / "paper_experiment_synthetic.csv")
    argv = [a.replace("{in}", str(files)).replace("{data}", data) for a in argv]
    out = tmp_path / "out"
    if argv[0] in ("simulate", "drive", "validate"):
        argv += ["--no-plot"]
    monkeypatch.chdir(tmp_path)
    assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("alpc: error: ") and "\n" not in err and "Traceback" not in err, err
    assert fragment in err, err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]  # no stage left either


def test_the_unicode_minus_is_read_as_a_minus(capsys):
    """Oracle: U+2212 is the minus sign: ``--set vehicle.grade=−5deg`` shows -5 deg (it ran at +5°)."""
    assert cli.main(["params", "show", "city-car", "--set", "vehicle.grade=\u22125deg"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("vehicle.grade "))
    assert line.split()[1:3] == ["-5", "deg"]


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "--set", "convertor.stroke=9**9**9 mm", "--no-plot"], "it has a number in its unit '**9**9 mm'"),
    (["simulate", "--duration", "9**9**9 s", "--no-plot"], "--duration = '9**9**9 s' cannot be read"),
    (["drive", "--cycle", "constant:50km/h:9**9**9 s", "--no-plot"], "the duration '9**9**9 s' cannot be read"),
])
def test_what_hung_is_refused_in_a_child(tmp_path, argv, fragment):
    """``9**9**9`` ran for ever in pint's parser (it evaluates the power): now one line, exit 2,
    in a child process whose deadline only keeps a regression from hanging the run."""
    done = subprocess.run([sys.executable, "-m", "alpc.cli", *argv, "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 2, done.stderr[-2000:]
    assert done.stderr.count("\n") == 1 and fragment in done.stderr, done.stderr
    assert not (tmp_path / "out").exists()


SWEEP = '[sweep]\nmethod = "list"\n[scenario]\nduration = "1 s"\n[parameters]\n"convertor.stroke" = { values = ["800 mm"] }\n'


@pytest.mark.parametrize("extra, fragment", [
    (["--scheduler", "tcp://127.0.0.1:1"], "cannot reach the Dask scheduler tcp://127.0.0.1:1"),
    (["--scheduler", "junk://x"], "cannot reach the Dask scheduler junk://x"),
    (["--workers", "0"], "--workers = '0' must be >= 1"),
    (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--workers is for local runs"),
    ("running", "another sweep is running in"),
])
def test_sweep_force_removes_nothing_before_every_check_passed(tmp_path, capsys, extra, fragment):
    """Oracle: the old folder's bytes before and after. ``--force`` emptied the old sweep, its
    store included, before the scheduler was checked; now every check (designs, executor options,
    the scheduler, a sweep running there) comes first, and a refused sweep leaves it whole."""
    import fcntl

    spec = tmp_path / "spec.toml"
    spec.write_text(SWEEP, encoding="utf-8")
    old = tmp_path / "old"
    old.mkdir()
    before = {"sweep.csv": b"design_id\n0000-x\n", "sweep-store.sqlite": b"not really a store",
              "sweep-store.lock": b""}
    for name, body in before.items():
        (old / name).write_bytes(body)
    holder = None
    if extra == "running":  # another sweep holds the store's lock
        holder = open(old / "sweep-store.lock", "a")
        fcntl.flock(holder, fcntl.LOCK_EX | fcntl.LOCK_NB)
        extra = ["--workers", "1"]
    try:
        assert cli.main(["sweep", str(spec), "--out", str(old), "--force", "--no-progress", *extra]) == 2
    finally:
        if holder is not None:
            holder.close()
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and fragment in err, err
    assert {p.name: p.read_bytes() for p in old.iterdir()} == before


def test_fmu_into_a_missing_folder_writes_the_fmu(tmp_path, capsys, monkeypatch):
    """Oracle: FMPy's reader of the model description: ``alpc fmu --out no/such/x.fmu`` makes the
    folders and writes a complete FMU there (it exited 0 and wrote none), and says where."""
    pytest.importorskip("pythonfmu")
    fmpy = pytest.importorskip("fmpy")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["fmu", "--out", "no/such/x.fmu"]) == 0
    assert "wrote no/such/x.fmu" in capsys.readouterr().out
    md = fmpy.read_model_description(str(tmp_path / "no" / "such" / "x.fmu"))
    assert md.coSimulation.modelIdentifier == "AlpcConvertor"
    assert sorted(p.name for p in (tmp_path / "no" / "such").iterdir()) == ["x.fmu"]
