"""The two start-up mechanisms of ``alpc simulate`` (issue 7, section 3), each against what it
must keep: the same outputs, and one line with nothing written when it fails.

Oracles: byte equality of the files against a run without the mechanism (numba refreshed fully
before anything loads; the figure drawn in this process), exact; the modules a process has loaded
(``sys.modules``); the output-folder and Ctrl-C contracts of the CLI (exit codes 2 and 130, one
stderr line, no output or staging folder left, no process left running).
"""
from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from alpc import cli
from alpc.errors import FigureError
from alpc.io.figure_process import FigureProcess
from alpc.solver.startup import versions

SRC = Path(__file__).resolve().parents[2] / "src"
ENV = dict(os.environ, PYTHONPATH=str(SRC))
RUN = "import sys; from alpc.cli import main; code = main(sys.argv[1:]); {after}; sys.exit(code)"
NOT_NEEDED = ("numba.np.arraymath", "numba.np.linalg", "numba.typed.typeddict", "scipy.linalg")


def _python(code: str, *argv, cwd=None, env=None):
    return subprocess.run([sys.executable, "-c", code, *map(str, argv)], env=env or ENV, cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_cached_code_loads_without_numbas_compiler_and_gives_the_same_files(tmp_path):
    """solver.startup.cached_loads (the numba path, ALPC_NATIVE_IMAGE=0): a warm ``alpc simulate
    --no-plot`` loads none of numba's compiler registries (nor scipy.linalg, which its BLAS check
    imports), and writes timeseries.csv and summary.json byte for byte as a process that
    refreshed numba's CPU target in full before loading anything (numba's own way; the solver's
    wall time left out of the comparison)."""
    argv = ["simulate", "--duration", "10s", "--no-plot", "--out"]
    show = f"print('loaded:', ','.join(m for m in {NOT_NEEDED!r} if m in sys.modules), file=sys.stderr)"
    numba_path = dict(ENV, ALPC_NATIVE_IMAGE="0")  # the numba path, which the native image otherwise spares
    _python(RUN.format(after="pass"), *argv, tmp_path / "warm", env=numba_path)  # fills the cache if a test changed it
    lean = _python(RUN.format(after=show), *argv, tmp_path / "lean", env=numba_path)
    assert lean.returncode == 0, lean.stderr
    assert lean.stderr.strip().splitlines()[-1] == "loaded:", lean.stderr
    full = _python("from numba.core.registry import cpu_target; cpu_target.target_context.refresh(); "
                   + RUN.format(after=show), *argv, tmp_path / "full", env=numba_path)
    assert full.returncode == 0, full.stderr
    assert "numba.np.arraymath" in full.stderr  # the oracle run did take numba's full path
    assert (tmp_path / "lean" / "timeseries.csv").read_bytes() == (tmp_path / "full" / "timeseries.csv").read_bytes()
    summaries = [json.loads((tmp_path / name / "summary.json").read_text()) for name in ("lean", "full")]
    for summary in summaries:
        summary["solver"].pop("wall_time_s")
    assert summaries[0] == summaries[1]


FAST = versions.tested(*versions.installed()) or os.environ.get("ALPC_FAST_START") == "untested"
FAST_START = pytest.mark.skipif(not FAST, reason="the installed numba is not in startup.versions.TESTED: cached_loads "
                                                 "is not installed (ALPC_FAST_START=untested runs it)")

INJECTED = """
import sys
from numba.core import caching
from alpc.solver.startup import cached_loads

calls = []
own = caching.Cache.load_overload


def counted(self, sig, target_context):  # numba's own loader, counted (cached_loads falls back to it)
    calls.append(self._py_func.__module__ + "." + self._py_func.__name__)
    return own(self, sig, target_context)


def broken(*args):
    raise RuntimeError("injected failure")


caching.Cache.load_overload = counted
cached_loads._lean_load = broken
from alpc.cli import main
code = main(sys.argv[1:])
print("own loads:", ",".join(sorted(c for c in calls if c.startswith("alpc."))))
sys.exit(code)
"""


@FAST_START
def test_cached_loads_falls_back_to_numbas_loader_on_any_error(tmp_path):
    """A failure injected into cached_loads' lean load (``_lean_load`` raises): every cached
    function of alpc's is then loaded by numba's own ``load_overload`` (counted: the convertor's
    cfuncs, the structured Newton solver's among them, each once), the run writes the files of the lean run byte for byte, and stderr
    holds exactly one ``alpc: note:`` line naming the error."""
    argv = ["simulate", "--duration", "10s", "--no-plot", "--out"]
    numba_path = dict(ENV, ALPC_NATIVE_IMAGE="0")
    lean = _python(RUN.format(after="pass"), *argv, tmp_path / "lean", env=numba_path)
    assert lean.returncode == 0, lean.stderr
    broken = _python(INJECTED, *argv, tmp_path / "broken", env=numba_path)
    assert broken.returncode == 0, broken.stderr
    assert broken.stdout.strip().splitlines()[-1] == ("own loads: " + ",".join(
        [f"alpc.solver.callbacks.{name}" for name in ("advance", "linsys", "rhs", "root", "signals")]
        + [f"alpc.solver.structured.{name}" for name in ("gettype", "setup", "solve")])), broken.stdout
    notes = [line for line in broken.stderr.splitlines()
             if line.strip() and not line.startswith("alpc simulate: ")]  # not the progress bar
    assert len(notes) == 1 and notes[0].startswith("alpc: note: loading alpc.solver."), notes
    assert "the fast way failed (RuntimeError: injected failure); numba's own loader is used" in notes[0], notes
    assert (tmp_path / "lean" / "timeseries.csv").read_bytes() == (tmp_path / "broken" / "timeseries.csv").read_bytes()


def _callbacks_cache(name: str, suffix: str) -> Path:
    """numba's cache file of ``alpc.solver.callbacks.<name>`` beside the tree's sources."""
    found = sorted((SRC / "alpc" / "solver" / "__pycache__").glob(f"callbacks.{name}-*{suffix}"))
    assert len(found) == 1, found
    return found[0]


@pytest.mark.parametrize("fast_start", ["1", "0"])
def test_damaged_numba_cache_files_of_alpc_are_rebuilt_and_the_run_is_the_same(fast_start, tmp_path):
    """numba's own loader raises on a junk index (``.nbi``), a cut-short data file (``.nbc``) or an
    index of another shape: with the callbacks' rhs index junk, root's index a whole pickle of
    ``[]``, and signals' data cut in half, ``alpc simulate`` (numba path, ALPC_NATIVE_IMAGE=0)
    still succeeds, writes the files of the undamaged run byte for byte, says so in one
    ``alpc: note:`` line, and leaves whole cache files that the next run loads without a note;
    with the fast start on (cached_loads; then also advance's index holding ``[]`` for its
    entries, which only cached_loads' last resort catches) and off (numba's own path,
    ALPC_FAST_START=0)."""
    import pickle

    import numba

    argv = ["simulate", "--duration", "10s", "--no-plot", "--out"]
    setting = "untested" if fast_start == "1" and os.environ.get("ALPC_FAST_START") == "untested" else fast_start
    env = dict(ENV, ALPC_NATIVE_IMAGE="0", ALPC_FAST_START=setting)
    whole = _python(RUN.format(after="pass"), *argv, tmp_path / "whole", env=env)
    assert whole.returncode == 0, whole.stderr
    _callbacks_cache("rhs", ".nbi").write_bytes(b"junk, not a pickle" * 10)
    _callbacks_cache("root", ".nbi").write_bytes(pickle.dumps(numba.__version__) + pickle.dumps([]))
    signals = _callbacks_cache("signals", ".nbc")
    signals.write_bytes(signals.read_bytes()[: signals.stat().st_size // 2])
    if fast_start == "1" and FAST:
        index = _callbacks_cache("advance", ".nbi")
        with open(index, "rb") as handle:
            version = pickle.load(handle)
            stamp, _ = pickle.loads(handle.read())
        index.write_bytes(pickle.dumps(version) + pickle.dumps((stamp, [])))
    damaged = _python(RUN.format(after="pass"), *argv, tmp_path / "damaged", env=env)
    assert damaged.returncode == 0, damaged.stderr
    notes = [line for line in damaged.stderr.splitlines() if line.strip() and not line.startswith("alpc simulate: ")]
    assert len(notes) == 1 and notes[0].startswith("alpc: note: numba's cache file callbacks."), notes
    assert ((tmp_path / "whole" / "timeseries.csv").read_bytes()
            == (tmp_path / "damaged" / "timeseries.csv").read_bytes())
    again = _python(RUN.format(after="pass"), *argv, tmp_path / "again", env=env)
    assert again.returncode == 0 and again.stderr == "", again.stderr  # whole again: nothing to remove or rebuild


def _checked_overview(result, path, prepared=None, **kwargs):
    """plot_overview in the child, after checking the skeleton it was given (the test's oracle for
    "built ahead, with the run's layout"): a failure here is the parent's FigureError."""
    from alpc.plotting import LONG_RUN_S, OverviewSkeleton, plot_overview

    long_run = float(result.t[-1] - result.t[0]) > LONG_RUN_S
    if not isinstance(prepared, OverviewSkeleton) or prepared.filled or prepared.long_run != long_run:
        raise ValueError(f"prepared = {prepared!r} must be an unused skeleton with long_run = {long_run}")
    if len(prepared.fig.axes) != (8 if long_run else 6):  # (2 whole-run +) 5 panels + the valve's twin
        raise ValueError(f"the skeleton has {len(prepared.fig.axes)} axes")
    return plot_overview(result, path, prepared=prepared, **kwargs)


@pytest.mark.parametrize("duration", [10.0, 70.0])
def test_the_figure_drawn_by_the_child_is_the_one_drawn_here(duration, tmp_path, monkeypatch):
    """recording.record with the command's FigureProcess (matplotlib in a forked child, which
    builds the overview's skeleton from simulate._figure_ahead and warms it until the data comes,
    the data pickled to it) against record drawing in this process (the skeleton built on the
    spot, never warmed): the same overview.png byte for byte, for a short run and a long one
    (> plotting.LONG_RUN_S, whole run and detail panels); the other files too. The child's job
    first checks it was given an unused skeleton of the run's layout (_checked_overview)."""
    from types import SimpleNamespace

    from alpc.cli.simulate import _figure_ahead
    from alpc.recording import record
    from alpc.simulation import Scenario

    here, child = tmp_path / "here", tmp_path / "child"
    here.mkdir()
    child.mkdir()
    record("paper", Scenario(duration=duration), here, plot=True)
    monkeypatch.setattr("alpc.plotting.overview.plot_overview", _checked_overview)  # the child is a fork: it has it
    prepare = _figure_ahead(SimpleNamespace(duration=f"{duration:g}s"))
    assert prepare[1:] == (duration > 60.0,)
    with FigureProcess(fork=True, preload=("alpc.plotting",)) as figure:
        assert figure.forked
        figure.prepare(*prepare)
        record("paper", Scenario(duration=duration), child, plot=True, figure=figure)
    png = (here / "overview.png").read_bytes()
    assert len(png) > 10_000 and png == (child / "overview.png").read_bytes()
    assert (here / "timeseries.csv").read_bytes() == (child / "timeseries.csv").read_bytes()


def _made_ahead(marker, until):
    """A prepare function: says it started, then waits for the job (at most 30 s)."""
    before = until()
    Path(marker).write_text("started")
    deadline = time.monotonic() + 30
    while not until() and time.monotonic() < deadline:
        time.sleep(0.01)
    return {"arrived_at_start": before, "arrived_at_end": until()}


def _broken_ahead(marker, until):
    raise ValueError("the skeleton broke")


def _note_prepared(path, **kwargs):
    Path(path).write_text(repr(kwargs))


@pytest.mark.parametrize("fork", [True, False])
def test_prepare_runs_in_the_child_while_it_waits_and_is_given_to_the_job(fork, tmp_path):
    """FigureProcess.prepare: in the child, the function runs before the job is sent (it started,
    and ``until()`` was false, before submit), ``until()`` turns true once the job has been
    sent, and the job gets what it returned as ``prepared``; a prepare that raises gives the job
    ``prepared=None``; without prepare, or without a child, the job gets no ``prepared`` at all
    (oracle: the keywords the job wrote down). A prepare after the job is refused."""
    marker, seen = tmp_path / "started", tmp_path / "seen"
    expected = {True: "{'prepared': {'arrived_at_start': False, 'arrived_at_end': True}}", False: "{}"}[fork]
    with FigureProcess(fork=fork) as figure:
        figure.prepare(_made_ahead, str(marker))
        deadline = time.monotonic() + 60
        while fork and not marker.exists():
            assert time.monotonic() < deadline, "prepare never started"
            time.sleep(0.01)
        figure.submit(_note_prepared, str(seen))
        with pytest.raises(RuntimeError, match=r"^FigureProcess.prepare\(\) after submit\(\)$"):
            figure.prepare(_made_ahead, str(marker))
        figure.wait()
    assert seen.read_text() == expected
    for prepare, wanted in ((_broken_ahead, "{'prepared': None}"), (None, "{}")):
        with FigureProcess(fork=fork) as figure:
            if prepare is not None:
                figure.prepare(prepare, str(marker))
            figure.submit(_note_prepared, str(seen))
            figure.wait()
        assert seen.read_text() == (wanted if fork else "{}")


def test_no_skeleton_ahead_for_a_bad_duration(tmp_path, capsys):
    """simulate._figure_ahead gives nothing to prepare when --duration is not a time, and the command
    still refuses it with its one line of the error rule (exit 2), nothing written."""
    from types import SimpleNamespace

    from alpc.cli.simulate import _figure_ahead

    assert _figure_ahead(SimpleNamespace(duration="ten")) is None
    code = cli.main(["simulate", "--duration", "ten", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == "alpc: error: --duration = 'ten' must be a time such as 20s or 500ms", err
    assert list(tmp_path.iterdir()) == []


def _broken_figure(result, path, **kwargs):
    Path(path).write_bytes(b"half a PNG")  # what a drawing that fails midway may leave
    raise ValueError("the figure broke\non two lines")


TEST_PROCESS = os.getpid()


def _killed_figure(result, path, **kwargs):
    Path(path).write_bytes(b"half a PNG")
    if os.getpid() == TEST_PROCESS:  # never kill the test run itself
        raise AssertionError("the figure was drawn in the test's own process, not in a child")
    os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.parametrize("job, says", [(_broken_figure, "(ValueError: the figure broke on two lines)"),
                                       (_killed_figure, "(its process was killed by SIGKILL)")])
def test_a_failed_figure_gives_one_line_exit_2_and_nothing_written(job, says, tmp_path, capsys, monkeypatch):
    """The figure's process raises, or dies, after writing part of overview.png: ``alpc simulate``
    exits 2 with one stderr line naming overview.png, what happened and --no-plot, no traceback,
    and neither the output folder nor its staging folder remains. (The child is forced: the
    command forks only from a process without other Python threads, and a test run may have some.)"""
    monkeypatch.setattr("alpc.plotting.overview.plot_overview", job)  # the child is a fork: it has the patch
    monkeypatch.setattr("alpc.io.figure_process._fork_pays", lambda: True)
    code = cli.main(["simulate", "--duration", "2s", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("alpc: error: overview.png could not be drawn " + says), err
    assert "nothing was written (--no-plot writes the run without the figures)" in err, err
    assert list(tmp_path.iterdir()) == []


def _full_disk_figure(result, path, **kwargs):
    Path(path).write_bytes(b"half a PNG")
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


def test_a_full_disk_in_the_figures_process_is_reported_as_for_any_file(tmp_path, capsys, monkeypatch):
    """The figure's write fails with ENOSPC in the child: the parent raises that OSError again,
    so the output rule of io.outputs.write_failure gives its line (exit 2, naming --out, the file
    and the OS's text) as for a CSV that does not fit, and nothing is left."""
    monkeypatch.setattr("alpc.plotting.overview.plot_overview", _full_disk_figure)
    monkeypatch.setattr("alpc.io.figure_process._fork_pays", lambda: True)
    out = tmp_path / "run"
    code = cli.main(["simulate", "--duration", "2s", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.strip() == (f"alpc: error: --out {out}: writing the output failed (overview.png): "
                           f"{os.strerror(errno.ENOSPC)}; nothing was written there"), err
    assert list(tmp_path.iterdir()) == []


def test_the_figure_error_is_the_same_without_a_child(tmp_path):
    """FigureProcess without fork (another platform, one core) runs the job in this process
    with the same one-line FigureError."""
    figure = FigureProcess(fork=False)
    assert not figure.forked
    figure.submit(_broken_figure, None, tmp_path / "overview.png", name="overview.png")
    with pytest.raises(FigureError, match=r"^overview.png could not be drawn \(ValueError: the figure broke on two "
                                          r"lines\)$"):
        figure.wait()


def test_an_unused_figure_process_ends_at_once():
    """A command that fails before it has a figure to draw (bad input) closes the child it forked:
    it is gone (reaped) within a second, whether or not matplotlib was imported yet."""
    figure = FigureProcess(fork=True)
    pid = figure.pid
    started = time.monotonic()
    figure.close()
    assert time.monotonic() - started < 1.0
    with pytest.raises(ChildProcessError, match="No child processes"):
        os.waitpid(pid, os.WNOHANG)


SLOW_FIGURE = """
import os, sys, time
from pathlib import Path
import alpc.recording

def slow_figure(result, path, **kwargs):  # pickled by name: the forked child has this __main__
    Path(path).write_bytes(b"half a PNG")
    Path(sys.argv[1]).write_text(str(os.getpid()))
    time.sleep(60)

alpc.plotting.overview.plot_overview = slow_figure
from alpc.cli import main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("whole_group", [False, True])
def test_ctrl_c_while_the_child_draws_exits_130_and_leaves_nothing(whole_group, tmp_path):
    """SIGINT to the command (or, as a terminal's Ctrl-C does, to its whole process group) while
    the figure's child is drawing: exit 130, the last line says nothing was written, no
    traceback from either process, no output or staging folder, and the child no longer runs."""
    marker = tmp_path / "drawing.pid"
    proc = subprocess.Popen([sys.executable, "-c", SLOW_FIGURE, str(marker), "simulate", "--duration", "2s",
                             "--out", "run"], cwd=tmp_path, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (marker.exists() and marker.read_text()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the figure was never started"
        time.sleep(0.05)
    child = int(marker.read_text())
    if whole_group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines() == ["alpc: interrupted; nothing was written"], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drawing.pid"]
    with pytest.raises(ProcessLookupError, match="No such process"):
        os.kill(child, 0)


def test_no_fork_from_a_process_with_other_python_threads():
    """The automatic choice forks only without other Python threads (one might hold a lock the
    child needs): with a thread alive, FigureProcess() draws in this process; without, on Linux
    with two cores, it forks."""
    import threading

    release = threading.Event()
    thread = threading.Thread(target=release.wait)
    thread.start()
    try:
        with FigureProcess() as figure:
            assert not figure.forked
    finally:
        release.set()
        thread.join()
    if threading.active_count() == 1 and sys.platform.startswith("linux") and len(os.sched_getaffinity(0)) > 1:
        with FigureProcess() as figure:
            assert figure.forked


def test_simulate_run_as_the_program_freezes_the_collector_before_shutdown(tmp_path):
    """cli.main: run as the program (no argv), ``alpc simulate`` leaves with the collector frozen
    (gc.get_freeze_count() > 0 in an atexit hook, which runs after main), so the shutdown does
    not walk numba's objects; called with argv (the Python API, tests) or for another command,
    the collector is left as it was."""
    hook = "import atexit, gc, sys; atexit.register(lambda: print('frozen:', gc.get_freeze_count() > 0)); "
    cases = {"program": "sys.argv = ['alpc', 'simulate', '--duration', '1s', '--no-plot', '--out', {out!r}]; "
                        "from alpc.cli import main; main()",
             "api": "from alpc.cli import main; main(['simulate', '--duration', '1s', '--no-plot', '--out', {out!r}])",
             "other": "sys.argv = ['alpc', 'params', 'show']; from alpc.cli import main; main()"}
    seen = {}
    for name, code in cases.items():
        done = _python(hook + code.format(out=str(tmp_path / name)))
        assert done.returncode == 0, done.stderr
        seen[name] = done.stdout.strip().splitlines()[-1]
    assert seen == {"program": "frozen: True", "api": "frozen: False", "other": "frozen: False"}
