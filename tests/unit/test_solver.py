"""The solver adapter (alpc.solver): loud failures that name the time, the valve mode and what
to try; CVODE's codes by name; statistics added up over the valve restarts."""
import ast
from pathlib import Path

import numpy as np
import pytest

from alpc.errors import SolverError
from alpc.model import layout as L
from alpc.model.derived import initial_state
from alpc.models.convertor import CONVERTOR, pack_buffer as pack
from alpc.parameters import load_parameter_set
from alpc.solver import integrate, sundials

MODE = r"valve direction \+1 \(supply->chamber 1, chamber 2->exhaust\)"
SOLVER_SOURCES = sorted((Path(sundials.__file__).parent).glob("*.py"))


@pytest.fixture(scope="module")
def problem():
    pset = load_parameter_set("paper")
    return pack(pset), initial_state(pset)


def _grid(duration):
    return np.linspace(0.0, duration, int(round(duration * 1000)) + 1)


def test_non_physical_state_fails_at_the_first_call(problem):
    """Oracle: CVODE's contract (the right-hand side returns 1 outside the model's domain, and a
    failure at the first call is CV_FIRST_RHSFUNC_ERR) and the project's error rule: time, mode,
    code name and advice in one line."""
    P, y0 = problem
    y = y0.copy()
    y[L.P1] = -1.0  # a negative absolute pressure
    with pytest.raises(SolverError, match=rf"at t = 0 s with {MODE}: .*first call.*CV_FIRST_RHSFUNC_ERR.*; try ") as info:
        integrate(CONVERTOR.system, P, y, _grid(0.1))
    assert "\n" not in str(info.value)


def test_non_finite_state_and_tolerances_are_refused_before_cvode(problem):
    """Oracle: the error rule. A NaN in the state names the state; a NaN tolerance says so;
    a wrong shape says the expected one."""
    P, y0 = problem
    y = y0.copy()
    y[L.T2] = np.nan
    with pytest.raises(SolverError, match=rf"cannot start at t = 0 s with {MODE}: .*not finite in air_temperature_2"):
        integrate(CONVERTOR.system, P, y, _grid(0.1))
    with pytest.raises(SolverError, match=r"tolerances are not finite \(rtol = nan\); give positive"):
        integrate(CONVERTOR.system, P, y0, _grid(0.1), rtol=float("nan"))
    with pytest.raises(SolverError, match=rf"has shape \(3,\), not \({L.N_STATES},\)"):
        integrate(CONVERTOR.system, P, y0[:3], _grid(0.1))


@pytest.mark.parametrize("options, shown", [(dict(rtol=-1e-6), r"rtol = -1e-06"),
                                            (dict(atol_scale=-1e-6), r"atol from -1 to -1e-10")])
def test_negative_tolerance_is_cvodes_illegal_input(problem, options, shown):
    """Oracle: CVodeSVtolerances returns CV_ILL_INPUT for a negative tolerance (SUNDIALS CVODE
    guide); the message names the call, the code, the tolerances and what to give instead."""
    P, y0 = problem
    with pytest.raises(SolverError, match=rf"set-up failed at t = 0 s with {MODE}: CVodeSVtolerances failed: "
                                          rf".*CV_ILL_INPUT\) \(.*{shown}.*give positive, finite tolerances"):
        integrate(CONVERTOR.system, P, y0, _grid(0.1), **options)


def test_too_much_work_names_the_time_reached(problem):
    """Oracle: CVODE's CV_TOO_MUCH_WORK after max_steps internal steps: the time in the message
    lies strictly inside the run (CVODE stopped after it made progress), not at its end."""
    P, y0 = problem
    with pytest.raises(SolverError, match=rf"failed at t = \S+ s with {MODE}: too much work.*CV_TOO_MUCH_WORK") as info:
        integrate(CONVERTOR.system, P, y0, _grid(1.0), max_steps=20)
    t_failed = float(str(info.value).split("t = ")[1].split(" s")[0])
    assert 0.0 < t_failed < 1.0


def test_statistics_are_recorded_and_added_over_restarts(problem):
    """Oracle: CVODE's counters and the adapter's bookkeeping. Each step costs at least one
    right-hand-side and one root evaluation; events are triggers plus reversals; and because
    CVodeReInit resets CVODE's counters at every reversal, only a sum over the segments makes
    a longer run (same start, three reversals more) cost more steps than a shorter one."""
    P, y0 = problem
    short, long = integrate(CONVERTOR.system, P, y0, _grid(2.0)), integrate(CONVERTOR.system, P, y0, _grid(8.0))
    expected = {"steps", "rhs_evaluations", "jacobian_rhs_evaluations", "jacobian_evaluations",
                "linear_solver_setups", "error_test_failures", "nonlinear_convergence_failures",
                "root_evaluations", "events", "reversals", "wall_time_s"}
    for out in (short, long):
        s = out.statistics
        assert set(s) == expected
        assert s["steps"] > 0 and s["rhs_evaluations"] >= s["steps"] and s["root_evaluations"] >= s["steps"]
        assert s["events"] == len(out.trigger_times) + len(out.reversal_times)
        assert s["reversals"] == len(out.reversal_times)
        assert s["wall_time_s"] > 0
    assert short.statistics["reversals"] == 0 and long.statistics["reversals"] == 3
    # the last segment alone of the 8 s run (after the reversal at 7.67 s) is far shorter than 2 s
    assert long.statistics["steps"] > 2 * short.statistics["steps"]


def test_cvode_codes_are_used_by_name():
    """Oracle: the SUNDIALS CVODE guide's constants table (CV_SUCCESS 0, CV_TSTOP_RETURN 1,
    CV_ROOT_RETURN 2, CV_BDF 2, CV_NORMAL 1, failures -1 ... -12, CV_ILL_INPUT -22). Outside
    sundials.py no solver source compares a flag with, or passes CVODE, a bare integer code."""
    assert (sundials.CV_SUCCESS, sundials.CV_TSTOP_RETURN, sundials.CV_ROOT_RETURN) == (0, 1, 2)
    assert (sundials.CV_BDF, sundials.CV_NORMAL) == (2, 1)
    assert (sundials.CV_TOO_MUCH_WORK, sundials.CV_LINIT_FAIL, sundials.CV_LSETUP_FAIL,
            sundials.CV_LSOLVE_FAIL, sundials.CV_RTFUNC_FAIL, sundials.CV_ILL_INPUT) == (-1, -5, -6, -7, -12, -22)
    assert sundials.flag_text(-6) == "the linear solver setup failed (CV_LSETUP_FAIL)"
    assert sundials.flag_text(-99) == "an unexpected failure (CVODE flag -99)"
    for path in SOLVER_SOURCES:
        if path.name == "sundials.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare) and any(isinstance(n, ast.Name) and n.id == "flag" for n in
                                                     [node.left, *node.comparators]):
                assert not any(isinstance(c, ast.Constant) for c in [node.left, *node.comparators]), \
                    f"{path.name}:{node.lineno} compares a flag with a literal"
            if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                    "CVodeCreate", "_cvode"):
                assert not any(isinstance(a, ast.Constant) and type(a.value) is int for a in node.args), \
                    f"{path.name}:{node.lineno} passes CVODE a bare constant"


def test_no_message_file_is_left_behind(tmp_path, monkeypatch):
    """CVODE's messages go to a private temporary file per run, read back and removed. Oracle:
    the temporary folder (pointed at an empty one) is empty again after a normal run, a refused
    set-up (a negative tolerance) and an Integrator that is only garbage-collected, never closed
    (as an FMU instance may be)."""
    import gc
    import tempfile

    import numpy as np

    from alpc.errors import SolverError
    from alpc.parameters import load_parameter_set
    from alpc.solver import integrate
    from alpc.solver.integrate import Integrator

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    p = load_parameter_set("paper")
    integrate(CONVERTOR.system, pack(p), initial_state(p), np.linspace(0.0, 0.2, 21))
    with pytest.raises(SolverError, match="CVodeSVtolerances failed"):
        integrate(CONVERTOR.system, pack(p), initial_state(p), np.linspace(0.0, 0.2, 21), atol_scale=-1.0)
    kept = Integrator(CONVERTOR.system, pack(p), initial_state(p))
    kept.advance_to(0.01)
    del kept
    gc.collect()
    assert list(tmp_path.iterdir()) == []


def test_sigkill_leaves_no_message_file(tmp_path):
    """A process killed with SIGKILL mid-integration runs no clean-up at all. Oracle: the child's
    TMPDIR (a fresh empty folder) holds no ``alpc-cvode-*`` file after its death, and the child
    did die by SIGKILL (return code -9) after CVODE's message file was set up (it had integrated
    to 10 ms). Before the fix the named file stayed there."""
    import os
    import subprocess
    import sys

    script = ("import os, signal\n"
              "from alpc.model.derived import initial_state\n"
              "from alpc.models.convertor import CONVERTOR, pack_buffer as pack\n"
              "from alpc.parameters import load_parameter_set\n"
              "from alpc.solver.integrate import Integrator\n"
              "p = load_parameter_set('paper')\n"
              "run = Integrator(CONVERTOR.system, pack(p), initial_state(p))\n"
              "run.advance_to(0.01)\n"
              "print('integrating', flush=True)\n"
              "os.kill(os.getpid(), signal.SIGKILL)\n")
    env = dict(os.environ, TMPDIR=str(tmp_path))
    child = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300)
    assert child.returncode == -9 and child.stdout == "integrating\n", child.stderr[-500:]
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("alpc-cvode")) == []


@pytest.mark.parametrize("proc_fd", ["/proc/self/fd", "/no/proc/here"])
def test_cvode_messages_are_read_back_with_and_without_proc(tmp_path, monkeypatch, proc_fd):
    """CVODE's messages reach SolverOutput.warnings both through the unnamed file opened via
    /proc/self/fd (Linux) and through the named-file fallback (no /proc). Oracle: CVODE's
    documented "t + h = t" warning, provoked by a first step of 1e-22 s that CVODE retakes at the
    first valve reversal (~2.3 s, float spacing there ~4e-16 s); the temporary folder is empty
    afterwards in both cases."""
    import tempfile

    import importlib

    integrate_module = importlib.import_module("alpc.solver.integrate")

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(integrate_module, "_PROC_FD", proc_fd)
    p = load_parameter_set("paper")
    out = integrate(CONVERTOR.system, pack(p), initial_state(p), np.arange(0.0, 3.0, 0.003), first_step=1e-22)
    assert out.reversal_times and any("t + h = t" in w for w in out.warnings), out.warnings[:3]
    assert list(tmp_path.iterdir()) == []


def test_a_solver_message_names_the_mean_value_convertor_not_a_valve_mode():
    """Oracle: the packed buffers themselves: the car with the mean-value convertor has a map
    (layout's held_valve slot > 0) and no valve that reverses, so its solver messages say that and
    advise the detailed convertor; the detailed car's name its valve's direction and the
    detailed model's advice (friction regularisation)."""
    from alpc.model import vehicle_layout as V
    from alpc.models.car import DriveScenario, pack
    from alpc.parameters import load_parameter_set
    from alpc.solver.integrate import _situation

    car = load_parameter_set("city-car")
    scenario = DriveScenario("constant:30km/h:20s")
    mode, advice = _situation(pack(car.with_values({"convertor.fidelity": "mean_value"}, origin="test"), scenario),
                              V.CAR)
    assert mode == "the mean-value convertor (no valve reversals)" and "convertor.fidelity = detailed" in advice
    mode, advice = _situation(pack(car, scenario), V.CAR)
    assert mode.startswith("valve direction +1") and "friction.regularisation_velocity" in advice
