"""`alpc validate` and `alpc calibrate` end to end, in-process through alpc.cli.main.

Oracles: the issue's file contract (reports in Markdown and self-contained HTML, metrics,
calibrated parameter file with provenance), the shipped record's known truth, and for bad input
exit code 2 with one stderr line naming the file, column, line or parameter, no traceback,
nothing written, and no simulation started.
"""
import json
import re

import pandas as pd
import pytest

from alpc import cli, simulation
from alpc.data import synthetic_data_path
from alpc.parameters import load_parameter_set

DATA = str(synthetic_data_path())
SENSORS = ["--encoder-pulses", "60", "--encoder-gate", "10ms", "--flow-lag", "50ms"]


def test_validate_on_the_shipped_record(tmp_path, capsys, monkeypatch):
    """Oracle: the file contract; the paper-experiment set (damping 0.008, not the record's 0.0095)
    runs faster than the synthetic rig, so its mean speed is higher (as in the paper's Figure 6).
    No progress on stderr, which is no terminal here."""
    monkeypatch.delenv("ALPC_PROGRESS", raising=False)
    out = tmp_path / "val"
    assert cli.main(["validate", "--data", DATA, *SENSORS, "--out", str(out)]) == 0
    files = {p.name for p in out.iterdir()}
    assert {"report.md", "report.html", "metrics.json", "aligned.csv", "figure_motor_flow.png",
            "figure_motor_speed.png", "figure_delivery_pressure.png"} <= files
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["signals"]) == {"motor_flow", "motor_speed", "delivery_pressure"}
    speed = metrics["signals"]["motor_speed"]
    assert {"rmse", "nrmse", "r2", "mean_error", "measured_cycles", "simulated_cycles"} <= set(speed)
    # mean error: its definition, mean(simulated - measured) over the aligned samples, recomputed from
    # aligned.csv (rel 1e-9, abs 1e-6 r/min for the CSV's digits); and its sign from the physics: all
    # three rig values of data/README.md (more damping, smaller C_d, more Coulomb friction) slow the
    # rig against the set, so the simulation runs faster (measured +161 r/min)
    aligned = pd.read_csv(out / "aligned.csv")
    error = aligned["simulated_motor_speed [r/min]"] - aligned["measured_motor_speed [r/min]"]
    assert speed["mean_error"] == pytest.approx(error.mean(), rel=1e-9, abs=1e-6)
    assert speed["mean_error"] > 0
    assert speed["measured_cycles"]["n_cycles"] >= 2
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 3 and ".png\"" not in html
    md = (out / "report.md").read_text()
    assert "| motor_speed | r/min |" in md and "Per-cycle averages and variances" in md
    captured = capsys.readouterr()
    assert "time offset" in captured.out
    assert "alpc validate" not in captured.err  # progress only on a terminal (or ALPC_PROGRESS=1)


def test_validate_shows_its_progress(tmp_path, capsys, monkeypatch):
    """Oracle: the house progress bar (alpc.io.progress, delay set to 0, shown anywhere): the
    one simulation's progress, labelled, on stderr, and --no-progress silences it."""
    import alpc.io.progress as progress

    monkeypatch.setattr(progress, "AFTER_S", 0.0)
    monkeypatch.setenv("ALPC_PROGRESS", "1")
    argv = ["validate", "--data", DATA, *SENSORS, "--no-plot", "--out"]
    assert cli.main([*argv, str(tmp_path / "a")]) == 0
    captured = capsys.readouterr()
    assert "alpc validate: " in captured.err and " s simulated" in captured.err
    assert "s simulated" not in captured.out
    assert cli.main([*argv, str(tmp_path / "b"), "--no-progress"]) == 0
    assert "s simulated" not in capsys.readouterr().err


def test_validate_reversal_alignment_with_the_true_parameters(tmp_path):
    """Oracle: with the record's own parameters (data/README.md) and sensors, the model matches
    the record to its noise: R² > 0.97 for every signal and the offset within 15 ms of 0.25 s."""
    out = tmp_path / "val"
    code = cli.main(["validate", "--data", DATA, *SENSORS, "--align", "reversals", "--out", str(out), "--no-plot",
                     "--set", "load.damping=0.0095 N*m*s/rad", "--set", "hydraulics.orifice_discharge_coefficient=0.58",
                     "--set", "friction.coulomb=120N"])
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["alignment"]["time_offset_s"] == pytest.approx(0.25, abs=0.015)
    assert all(s["r2"] > 0.97 for s in metrics["signals"].values())


def test_quick_calibrate_on_the_shipped_record(tmp_path, capsys, monkeypatch):
    """Oracle: the shipped record's truth (damping 0.0095 N m s/rad, C_d 0.58 with Coulomb
    120 N). Fitting two of the three leaves Coulomb friction at 100 N, so the estimates absorb
    it: tolerance 3 %. The calibrated file must load and fit better than the start. Progress
    (the house bar with its delay set to 0, shown anywhere): each stage labelled on stderr, the
    global stage against its known total, nothing of it on stdout."""
    import alpc.io.progress as progress

    monkeypatch.setattr(progress, "AFTER_S", 0.0)
    monkeypatch.setenv("ALPC_PROGRESS", "1")  # capsys is no terminal
    out = tmp_path / "cal"
    code = cli.main(["calibrate", "--data", DATA, *SENSORS, "--out", str(out), "--no-plot",
                     "--free", "load.damping,hydraulics.orifice_discharge_coefficient", "--signals", "flow,speed",
                     "--bounds", "load.damping=0.004:0.02 N*m*s/rad", "--max-evaluations", "40"])
    assert code == 0, capsys.readouterr().err
    pset = load_parameter_set(out / "calibrated.toml")
    assert pset["load.damping"] == pytest.approx(0.0095, rel=0.03)
    assert pset["hydraulics.orifice_discharge_coefficient"] == pytest.approx(0.58, rel=0.03)
    assert pset.source["calibration_signals"] == "motor_flow, motor_speed"
    record = json.loads((out / "calibration.json").read_text())
    for name in ("motor_flow", "motor_speed"):
        assert record["after"]["signals"][name]["r2"] > record["before"]["signals"][name]["r2"]
    assert record["bounds"]["load.damping"] == [0.004, 0.02]
    captured = capsys.readouterr()
    text = captured.out
    assert "load.damping =" in text and "+-" in text
    # the global stage's work is known in advance (the start and 16 Sobol' points on the first
    # quarter): its bar ends at its total
    ends = re.findall(r"alpc calibrate: global stage: (\d+) of (\d+) s simulated", captured.err)
    assert ends and ends[-1][0] == ends[-1][1], captured.err
    for stage in ("least squares", "noise weighting", "uncertainty"):
        assert f"alpc calibrate: {stage}: " in captured.err, stage
    assert "simulated" not in text


def _csv(tmp_path, text, name="run.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _rows(header="time [s],flow [L/min],speed [r/min]", n=30, time=lambda k: 0.01 * k, cell="1"):
    return header + "\n" + "".join(f"{time(k):.3f},{cell if k == 12 else '1'},2\n" for k in range(n))


BAD = {
    "missing file": (lambda p: ["--data", str(p / "nope.csv")], ["nope.csv", "does not exist"]),
    "unreadable file": (lambda p: ["--data", str(p)], ["is a folder"]),
    "no time column": (lambda p: ["--data", _csv(p, "flow [L/min],speed [r/min]\n" + "1,2\n" * 30)],
                       ["run.csv", "no time column"]),
    "non-monotonic times": (lambda p: ["--data", _csv(p, _rows(time=lambda k: 0.01 * k if k != 9 else 0.05))],
                            ["run.csv", "line 11", "goes back in time"]),
    "duplicated times": (lambda p: ["--data", _csv(p, _rows(time=lambda k: 0.01 * (k - (k == 9))))],
                         ["run.csv", "line 11", "repeats"]),
    "column without unit": (lambda p: ["--data", _csv(p, _rows(header="time [s],flow,speed [r/min]"))],
                            ["run.csv", "'flow'", "no unit"]),
    "unknown unit": (lambda p: ["--data", _csv(p, _rows(header="time [s],flow [lits/min],speed [r/min]"))],
                     ["run.csv", "'flow [lits/min]'", "unknown unit"]),
    "NaN in data": (lambda p: ["--data", _csv(p, _rows(cell="NaN"))], ["run.csv", "line 14", "'flow [L/min]'", "finite"]),
    "text in data": (lambda p: ["--data", _csv(p, _rows(cell="n/a"))], ["run.csv", "line 14", "not a number"]),
    "too few samples": (lambda p: ["--data", _csv(p, _rows(n=4))], ["run.csv", "4 data rows"]),
    "unknown free parameter": (lambda p: ["--data", DATA, "--free", "load.dampin"],
                               ["load.dampin", "did you mean load.damping"]),
    "free parameter without bounds": (lambda p: ["--data", DATA, "--free", "load.stiffness"],
                                      ["load.stiffness", "no default bounds"]),
    "bounds without units": (lambda p: ["--data", DATA, "--free", "friction.coulomb", "--bounds",
                                        "friction.coulomb=50:140"], ["friction.coulomb", "no unit"]),
    # an auto value is named with what it comes to, in its unit (A_p 10 mm + 20 cm^3, by hand)
    "free auto parameter without a start": (lambda p: ["--data", DATA, "--free", "convertor.air_dead_volume"],
                                            ["convertor.air_dead_volume = auto (= 98.53981634 cm^3)",
                                             "--start convertor.air_dead_volume=VALUE"]),
    "unknown signal": (lambda p: ["--data", DATA, "--free", "load.damping", "--signals", "flow,torq"],
                       ["--signals", "'torq'"]),
    "missing mapping file": (lambda p: ["--data", DATA, "--free", "load.damping", "--mapping", str(p / "m.toml")],
                             ["m.toml", "does not exist"]),
    "bad sensor option": (lambda p: ["--data", DATA, "--free", "load.damping", "--flow-lag", "fast"],
                          ["--flow-lag", "fast"]),
    "bare sensor time": (lambda p: ["--data", DATA, "--free", "load.damping", "--flow-lag", "50"],
                         ["--flow-lag", "no unit"]),  # 50 is not 50 s: a time says its unit
    # whole numbers are read strictly (int() would take 1_0 as 10 and argparse's type=int a traceback-free
    # but unnamed error): the option and the value as typed
    "seed with an underscore": (lambda p: ["--data", DATA, "--seed", "1_0"],
                                ["--seed = '1_0' has an underscore in its number; write 10"]),
    "encoder pulses with an underscore": (lambda p: ["--data", DATA, "--encoder-pulses", "6_0"],
                                          ["--encoder-pulses = '6_0' has an underscore in its number; write 60"]),
    "evaluations with a Unicode minus": (lambda p: ["--data", DATA, "--free", "load.damping",
                                                    "--max-evaluations", "\u22125"],
                                         ["--max-evaluations = '\u22125' must be a whole number >= 1"]),
    "no stages": (lambda p: ["--data", DATA, "--free", "load.damping", "--stages", "0"],
                  ["--stages = '0' must be >= 1"]),
    "negative starts": (lambda p: ["--data", DATA, "--free", "load.damping", "--starts", "-1"],
                        ["--starts = '-1' must be a whole number >= 0"]),
}


CALIBRATE_ONLY = {"unknown free parameter", "free parameter without bounds", "bounds without units",
                  "free auto parameter without a start", "evaluations with a Unicode minus", "no stages",
                  "negative starts"}
RUNS = [("calibrate", case) for case in sorted(BAD)] + [("validate", c) for c in sorted(BAD) if c not in CALIBRATE_ONLY]


@pytest.mark.parametrize("command, case", RUNS)
def test_bad_input_is_one_line_and_exit_2_before_any_simulation(tmp_path, capsys, monkeypatch, case, command):
    """Oracle: the issue's Bad input section: exit 2, one stderr line naming the culprit, no
    traceback, nothing written, and simulate() never called."""
    arguments, fragments = BAD[case]
    args = arguments(tmp_path)
    if command == "validate" and "--free" in args:
        i = args.index("--free")
        del args[i:i + 2]
    elif command == "calibrate" and "--free" not in args:
        args += ["--free", "load.damping"]

    def no_simulation(*a, **k):
        raise AssertionError("a simulation ran before the input was checked")

    monkeypatch.setattr(simulation, "simulate", no_simulation)
    out = tmp_path / "out"
    code = cli.main([command, *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("alpc: error:") and "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], (case, lines[0])
    assert not out.exists()
