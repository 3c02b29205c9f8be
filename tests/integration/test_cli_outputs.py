"""Output folders, Ctrl-C and long runs of the command line (issue 7, sections 3 and 4).

Oracles: the documented output-folder rule (docs/outputs.md "Output folders"): a used folder is
refused with one line and exit code 2 before anything runs, ``--force`` replaces its content
whole; the exit code 130 contract of Ctrl-C with nothing written; the in-memory pipeline
(``alpc.simulation.simulate`` and ``Result.summary``) as the reference of the streamed one.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from alpc import cli

SRC = Path(__file__).resolve().parents[2] / "src"
DATA = "alpc.data"


def _never(*args, **kwargs):
    raise AssertionError("the command ran its work although the output folder was refused")


def _used(tmp_path) -> Path:
    out = tmp_path / "used"
    out.mkdir()
    (out / "old.txt").write_text("an earlier run")
    return out


def _synthetic() -> str:
    from alpc.data import synthetic_data_path

    return str(synthetic_data_path())


COMMANDS = {
    "simulate": (["simulate"], "alpc.recording.run"),
    "study": (["study", "stroke", "--values", "700mm,900mm", "--no-fine", "--workers", "1", "--no-progress"],
              "alpc.studies.paper.run_study"),
    "sweep": (["sweep", "examples/sweep_lhs.toml", "--workers", "1", "--no-progress"], "alpc.studies.runner.run_designs"),
    "validate": (["validate", "--data", "{data}"], "alpc.measured.validation.validate"),
    "calibrate": (["calibrate", "--data", "{data}", "--free", "load.damping"], "alpc.measured.calibration.calibrate"),
    "drive": (["drive", "--params", "city-car", "--cycle", "constant:20km/h:20s"], "alpc.recording.run"),
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_refuses_a_used_folder_before_running(command, tmp_path, capsys, monkeypatch):
    """Rule: a folder holding files is refused unless --force: exit 2, one line naming --force,
    the folder untouched, and the work (simulation, study, sweep, fit) never started."""
    argv, work = COMMANDS[command]
    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    monkeypatch.setattr(work, _never)
    out = _used(tmp_path)
    argv = [a.replace("{data}", _synthetic()) for a in argv]
    code = cli.main(argv + ["--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "--force" in err and "old.txt" in err, err
    assert "Traceback" not in err
    assert [p.name for p in out.iterdir()] == ["old.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["used"]  # no staging folder left


def test_force_replaces_the_whole_folder(tmp_path, capsys):
    """--force leaves exactly the new run's files: the earlier overview.png (and any other
    file) cannot survive beside data of another design (the defect of issue 7)."""
    out = tmp_path / "run"
    assert cli.main(["simulate", "--duration", "3s", "--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    assert (out / "overview.png").exists()
    assert cli.main(["simulate", "--duration", "3s", "--no-plot", "--out", str(out),
                     "--set", "convertor.stroke=1100mm"]) == 2
    assert cli.main(["simulate", "--duration", "3s", "--no-plot", "--force", "--out", str(out),
                     "--set", "convertor.stroke=1100mm"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["parameters.toml", "summary.json", "timeseries.csv"]
    assert json.loads((out / "summary.json").read_text())["parameters"]["convertor.stroke"] == "1100 mm"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging or old folder left
    capsys.readouterr()


def test_new_and_empty_folders_receive_the_files_directly(tmp_path, capsys):
    """A new --out (nested) and an existing empty one get the files themselves, no subfolder."""
    new, empty = tmp_path / "a" / "b", tmp_path / "empty"
    empty.mkdir()
    for out in (new, empty):
        assert cli.main(["simulate", "--duration", "2s", "--no-plot", "--out", str(out)]) == 0
        assert (out / "timeseries.csv").is_file() and (out / "summary.json").is_file()
    capsys.readouterr()


def test_out_naming_a_file_exits_2_before_simulating(tmp_path, capsys, monkeypatch):
    """--out naming an existing file: one line, exit 2, the file unchanged, nothing simulated."""
    monkeypatch.setattr("alpc.recording.run", _never)
    target = tmp_path / "results.txt"
    target.write_text("keep me")
    code = cli.main(["simulate", "--out", str(target)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "is an existing file" in err
    assert target.read_text() == "keep me" and sorted(p.name for p in tmp_path.iterdir()) == ["results.txt"]
    code = cli.main(["simulate", "--out", str(target / "sub")])
    err = capsys.readouterr().err
    assert code == 2 and "is a file" in err and len(err.strip().splitlines()) == 1


def _interrupt(argv, tmp_path, settle: float):
    """Start ``alpc argv`` as a process, wait until it is working (its staging folder exists),
    send SIGINT after ``settle`` s, and return (exit code, stderr)."""
    env = dict(os.environ, PYTHONPATH=str(SRC))
    proc = subprocess.Popen([sys.executable, "-m", "alpc.cli", *argv], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120  # only so a command that never starts fails instead of hanging
    while not list(tmp_path.glob(".alpc-stage-*")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the command never started its work"
        time.sleep(0.05)
    time.sleep(settle)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


@pytest.mark.parametrize("argv, settle", [
    (["simulate", "--duration", "1h", "--out", "run"], 1.0),
    (["study", "stroke", "--values", "500mm:1500mm:101", "--no-fine", "--workers", "2", "--no-progress", "--out", "run"], 2.5),
])
def test_ctrl_c_exits_130_with_nothing_written(argv, settle, tmp_path):
    """A real SIGINT mid-run (the study's once its worker pool runs designs): exit 130, the last
    stderr line says so, no traceback, and neither the output folder nor a staging folder is
    left (workers and stage cleaned up)."""
    code, err = _interrupt(argv, tmp_path, settle=settle)
    assert code == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "alpc: interrupted; nothing was written"
    assert list(tmp_path.iterdir()) == []


def test_streamed_run_equals_the_in_memory_run(tmp_path):
    """The streamed pipeline (blocks of 3000 samples) against the in-memory one: every CSV value
    identical to Result.to_dataframe (bit for bit: values are written round-trippable) and every
    summary statistic equal within 1e-10 relative (exact combination of per-cycle integrals)."""
    import pandas as pd

    from alpc.recording import record
    from alpc.simulation import Scenario, simulate

    scenario = Scenario(duration=30.0)
    run = record("paper", scenario, tmp_path, plot=False, block=3000)
    reference = simulate("paper", scenario)
    frame, written = reference.to_dataframe(), pd.read_csv(tmp_path / "timeseries.csv")
    assert list(written.columns) == list(frame.columns)
    for column in frame.columns:
        np.testing.assert_array_equal(written[column].to_numpy(), frame[column].to_numpy(), err_msg=column)
    expected = reference.summary()
    assert run.blocks == 11
    for key, value in expected.items():
        if key == "solver":
            continue
        if isinstance(value, float):
            assert run.summary[key] == pytest.approx(value, rel=1e-10, abs=0.0), key
        elif isinstance(value, list) and value and isinstance(value[0], float):
            np.testing.assert_allclose(run.summary[key], value, rtol=1e-10, err_msg=key)
        else:
            assert run.summary[key] == value, key


def test_memory_is_flat_in_the_duration(tmp_path):
    """120 s against 30 s (4x the samples) in blocks of 5000: the samples held at once stay within
    25 % and the Python-heap peak (tracemalloc, numpy arrays included) grows by less than two
    blocks of all 48 columns (3.8 MB; the background CSV writer may hold one block more or less),
    where an in-memory run grows by the 90 000 extra samples x 48 columns x 8 bytes = 35 MB."""
    import tracemalloc

    from alpc.recording import record
    from alpc.simulation import Scenario

    peaks, held = {}, {}
    for duration in (30.0, 120.0):
        folder = tmp_path / f"d{duration:g}"
        folder.mkdir()
        tracemalloc.start()
        run = record("paper", Scenario(duration=duration), folder, plot=False, block=5000)
        peaks[duration] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        held[duration] = run.peak_samples
        rows = sum(1 for _ in open(folder / "timeseries.csv")) - 1
        assert rows == int(duration * 1000) + 1
    assert held[120.0] <= 1.25 * held[30.0], held
    assert peaks[120.0] - peaks[30.0] < 2 * 5000 * 48 * 8, peaks


def test_long_run_figure_has_whole_run_and_detail_panels(tmp_path):
    """A 90 s run (> LONG_RUN_S): the figure has the whole run on top (x from 0 to 90 s) and a
    detail panel spanning the last two cycles (4 strokes of about 2.8 s, so 10-13 s wide)."""
    from alpc.plotting import LONG_RUN_S, last_cycles, plot_overview
    from alpc.recording import record
    from alpc.simulation import Scenario

    assert LONG_RUN_S < 90.0
    run = record("paper", Scenario(duration=90.0), tmp_path, plot=True)
    assert (tmp_path / "overview.png").stat().st_size > 10_000
    fig = plot_overview(run.result, summary=run.summary, detail=last_cycles(run.tail))
    titles = {ax.get_title(): ax for ax in fig.axes if ax.get_title()}
    whole = next(ax for t, ax in titles.items() if t.startswith("whole run"))
    detail = next(ax for t, ax in titles.items() if t.startswith("detail: the last cycles"))
    assert whole.get_xlim() == pytest.approx((0.0, 90.0), abs=0.01)
    trend = next(line for line in whole.get_lines() if line.get_label() == "mean of each cycle")
    np.testing.assert_allclose(trend.get_ydata(), run.summary["torque_cycle_means"], rtol=1e-12)
    lo, hi = detail.get_xlim()
    assert hi == pytest.approx(90.0, abs=0.01) and 10.0 < hi - lo < 13.0
    # a short run keeps the five-panel figure
    (tmp_path / "s").mkdir()
    short = plot_overview(record("paper", Scenario(duration=10.0), tmp_path / "s", plot=False).result)
    assert not any(ax.get_title().startswith("detail") for ax in short.axes)


def test_progress_is_shown_for_slow_runs(tmp_path, capsys, monkeypatch):
    """With the delay set to 0 the progress line appears on stderr and ends at the duration;
    stdout keeps only the report."""
    import alpc.io.progress as progress

    monkeypatch.setattr(progress, "AFTER_S", 0.0)
    monkeypatch.setenv("ALPC_PROGRESS", "1")  # capsys is no terminal
    assert cli.main(["simulate", "--duration", "20s", "--no-plot", "--out", str(tmp_path / "o")]) == 0
    captured = capsys.readouterr()
    assert "20 of 20 s simulated" in captured.err
    assert "simulated |" not in captured.out


def test_solver_reports_progress_at_events():
    """integrate's progress hook: called at every valve event, in increasing simulated time, up to
    the duration (the compiled loop returns to Python only there)."""
    from alpc.simulation import simulate

    seen = []
    result = simulate("paper", duration=12.0, on_progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == pytest.approx(12.0)
    assert len(seen) >= len(result.reversal_times) + len(result.trigger_times)


def test_sweep_force_replaces_and_resume_continues(tmp_path, capsys, monkeypatch):
    """The sweep's form of the rule: a used folder is refused naming --resume and --force;
    --force empties it (the old file is gone) and runs; --force with --resume is refused."""
    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nmethod = "list"\nbase = "paper"\n[scenario]\nduration = "2 s"\n'
                    '[parameters]\n"convertor.stroke" = { values = ["800 mm", "900 mm"] }\n')
    out = _used(tmp_path)
    argv = ["sweep", str(spec), "--workers", "1", "--no-progress", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "--resume" in err and "--force" in err
    assert cli.main(argv + ["--force", "--resume"]) == 2
    assert "give one" in capsys.readouterr().err
    assert cli.main(argv + ["--force"]) == 0, capsys.readouterr().err
    assert not (out / "old.txt").exists() and (out / "sweep.csv").exists()
    capsys.readouterr()


def test_a_swallowed_ctrl_c_still_puts_nothing_in_place(tmp_path):
    """A Ctrl-C whose KeyboardInterrupt was swallowed in a C callback (numba's LLVM) is still
    noted: the staged folder is not renamed into place, and the interrupt surfaces there."""
    from alpc.io import outputs

    outputs.note_interrupt()
    raised = False
    try:
        with outputs.staged_output(tmp_path / "out") as stage:
            (stage / "timeseries.csv").write_text("complete, but interrupted")
    except KeyboardInterrupt:
        raised = True
    finally:
        outputs.clear_interrupt()
    assert raised and list(tmp_path.iterdir()) == []


def test_a_second_run_into_the_same_folder_is_refused_not_lost(tmp_path):
    """Two runs into one --out at the same time (issue 12: both exited 0 and one run was lost
    silently). Oracle: the folder's files. The first run to finish owns the folder; the other,
    which checked the folder while it was still empty, finds it filled when it puts its files in
    place, gets one line with exit 2, and neither run's files are mixed or lost."""
    import os
    import subprocess
    import sys

    from alpc.errors import OutputError
    from alpc.io.outputs import staged_output

    out = tmp_path / "run"
    with pytest.raises(OutputError, match="was filled by another run while this one ran"):
        with staged_output(out) as stage:  # this run checked: out does not exist yet
            (stage / "mine.txt").write_text("second")
            with staged_output(out) as other:  # the other run, started and finished meanwhile
                (other / "theirs.txt").write_text("first")
    assert sorted(p.name for p in out.iterdir()) == ["theirs.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging folder left
    # the same through the command line: two real processes started together
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"))
    both = tmp_path / "both"
    runs = [subprocess.Popen([sys.executable, "-m", "alpc.cli", "simulate", "--duration", "5s", "--no-plot",
                              "--out", str(both)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
            for _ in range(2)]
    results = [(r.wait(120), r.stderr.read()) for r in runs]
    assert sorted(code for code, _ in results) == [0, 2], results  # never both 0: one run would be lost
    loser = next(err for code, err in results if code == 2)  # refused at the start or at the end
    assert len(loser.strip().splitlines()) == 1 and str(both) in loser, loser
    assert sorted(p.name for p in both.iterdir()) == ["parameters.toml", "summary.json", "timeseries.csv"]
