"""CVODE's own messages never reach standard output (issue 12: 11 raw `[WARNING]` lines in one
failing run). They go into the solver's error report (a failed run) or SolverOutput.warnings and
the `alpc.solver` log (a run that succeeds).

Oracle: the bytes on file descriptor 1 of a child process (C's stdout, which Python's capture
cannot see in-process) are empty, while the same runs without the routing printed CVODE's
"t + h = t" warnings there. The warnings are provoked on purpose: a first step of 1e-22 s, which
CVODE takes again at every valve reversal (restart), is below the float spacing at t ~ 2 s.
"""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import sys
import numpy as np
from alpc.errors import SolverError
from alpc.model.derived import initial_state
from alpc.models.convertor import CONVERTOR, pack_buffer as pack
from alpc.parameters import load_parameter_set
from alpc.solver import integrate

band = {"fail": 5.0, "ok": None}[sys.argv[1]]
p = load_parameter_set("paper")
if band:  # a 5 Pa check-valve band with the old cavitation guard fails after the first reversal (t = 2.5 s)
    p = p.with_values({"check_valve.opening_pressure_band": band, "hydraulics.cavitation_model": "guard"})
t = np.arange(0.0, float(sys.argv[2]), 0.003)
try:
    out = integrate(CONVERTOR.system, pack(p), initial_state(p), t, first_step=1e-22)
    print("OK", len(out.warnings), out.warnings[0] if out.warnings else "", file=sys.stderr)
except SolverError as exc:
    print("FAILED", exc, file=sys.stderr)
"""


def _run(case: str, duration: str):
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-c", SCRIPT, case, duration], capture_output=True, text=True,
                          env=env, timeout=300)


def test_a_failing_run_prints_nothing_on_stdout_and_reports_cvode():
    """A run that warns (restart at the first reversal) and then fails: stdout (fd 1) is empty,
    the SolverError holds CVODE's message."""
    run = _run("fail", "5")
    assert run.stdout == "", run.stdout[:300]
    assert run.stderr.startswith("FAILED solver failed at t = 2."), run.stderr[-500:]
    assert "CVODE warned" in run.stderr and "t + h = t" in run.stderr


def test_a_run_that_warns_and_succeeds_keeps_the_warnings_off_stdout():
    """The default set for 5 s (two reversals, each restart warns): stdout empty, the warnings in
    SolverOutput.warnings."""
    run = _run("ok", "5")
    assert run.stdout == "", run.stdout[:300]
    assert run.stderr.startswith("OK "), run.stderr[-500:]
    count = int(run.stderr.split()[1])
    assert count >= 2 and "t + h = t" in run.stderr
