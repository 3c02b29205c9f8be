"""The convertor FMU survives every refused call: run in FMPy in a child process, so a crash of the
host (SIGSEGV) fails the test instead of killing pytest.

Oracles: the FMI 2.0 standard's status codes (fmi2OK = 0, fmi2Error = 3, fmi2Fatal = 4; a master
may still call fmi2Reset and fmi2FreeInstance after an error) and pythonfmu's C wrapper, read in its
source (``PySlaveInstance.cpp``: a Python exception becomes ``pythonfmu::fatal_error``, returned as
fmi2Fatal, the only error status its Python API can give; docs/fmu.md "Failures"); the parameter
catalogue's range messages. A deadline on each child only keeps a hung child from hanging the run.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from alpc.fmu import build_fmu  # noqa: E402
from alpc.fmu.slave import HOLD_AFTER_EXCEPTION  # noqa: E402

FMI2_OK, FMI2_ERROR, FMI2_FATAL = 0, 3, 4
CHILD_DEADLINE_S = 600  # only against a hung child

CHILD = textwrap.dedent('''
    import gc, json, math, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    import alpc.fmu.slave

    path, fence, cases = sys.argv[1], sys.argv[2] == "on", sys.argv[3].split(",")
    alpc.fmu.slave.HOLD_AFTER_EXCEPTION = fence
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(path)
    STEP = 1e-3

    def status(call):
        try:
            call()
            return 0
        except FMICallException as exc:
            return exc.status

    def start(fmu, parameter=None):
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if parameter:
            fmu.setReal([vr[parameter[0]]], [parameter[1]])
        return status(fmu.exitInitializationMode)

    for case in cases:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=case)
        fmu.instantiate(loggingOn=True)
        out = {"case": case}
        if case == "parameter":  # out of range at initialisation
            out["refused"] = start(fmu, ("convertor.stroke", 30.0))
            out["again"] = status(lambda: fmu.doStep(0.0, STEP))
        else:
            start(fmu)
            fmu.doStep(0.0, STEP)
            out["good"] = fmu.getReal([vr["motor_speed"]])[0]
            if case in ("input", "nan_input"):
                fmu.setReal([vr["load_torque"]], [-1.0 if case == "input" else math.nan])
            if case == "after_terminate":
                fmu.terminate()
            step = {"nan_step": (STEP, math.nan), "zero_step": (STEP, 0.0), "back": (0.0, STEP)}.get(case, (STEP, STEP))
            out["refused"] = status(lambda: fmu.doStep(*step))
            out["again"] = status(lambda: fmu.doStep(*step))
            out["kept"] = fmu.getReal([vr["motor_speed"]])[0]
        print("step done", case, flush=True)
        out["reset"] = status(fmu.reset)  # then a new run from t = 0 on the same instance
        out["restart"] = start(fmu)
        out["step_after_reset"] = status(lambda: fmu.doStep(0.0, STEP))
        out["after_reset"] = fmu.getReal([vr["motor_speed"]])[0]
        out["terminate"] = status(fmu.terminate)
        fmu.freeInstance()
        gc.collect()
        out["alive"] = sum(type(o).__name__ == "ConvertorSlave" for o in gc.get_objects())
        print("RESULT " + json.dumps(out), flush=True)
    print("SURVIVED", flush=True)
''')

CASES = ("input", "nan_input", "nan_step", "zero_step", "back", "after_terminate", "parameter")
MESSAGES = {
    "input": "do_step from t = 0.001 s by 0.001 s failed: load.external_torque = -1 N*m must be >= 0 N*m",
    "nan_input": "load.external_torque = nan N*m must be a finite number",
    "nan_step": "by nan s failed: the time and the step must be finite numbers, the step > 0 s",
    "zero_step": "by 0 s failed: the time and the step must be finite numbers, the step > 0 s",
    "back": "do_step from t = 0 s by 0.001 s failed: the FMU is at t = 0.001 s (it cannot go back or skip)",
    "after_terminate": "do_step after terminate: the run has ended; reset the instance (fmi2Reset) to run again",
    "parameter": "convertor.stroke = 30000 mm must be > 0 mm and <= 20000 mm",
}


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory):
    return str(build_fmu("paper", tmp_path_factory.mktemp("fmu") / "alpc_convertor.fmu"))


def _child(tmp_path, fmu_path, fence: str, cases) -> subprocess.CompletedProcess:
    script = tmp_path / "child.py"
    script.write_text(CHILD, encoding="utf-8")
    return subprocess.run([sys.executable, str(script), fmu_path, fence, ",".join(cases)], capture_output=True,
                          text=True, timeout=CHILD_DEADLINE_S, cwd=tmp_path)


def test_every_refused_call_is_an_error_status_and_the_instance_survives(fmu_path, tmp_path):
    """Oracle: the FMI status codes and pythonfmu's mapping (module docstring). Each refused call
    (an input out of range or NaN, a NaN or zero step, a step back in time, a step after terminate,
    a parameter out of range at initialisation) returns an error status, twice in a row, with the
    reason logged at error status each time; the outputs keep the last good value; then fmi2Reset,
    a new initialisation and a step succeed, and terminate and freeInstance end the child normally
    (exit code 0, not a signal). Oracle for the fence's count, reference counting: after
    freeInstance no slave is left alive, so the references it adds are exactly the ones the
    wrapper releases (one too few crashes the host, one too many keeps the slave)."""
    done = _child(tmp_path, fmu_path, "on", CASES)
    assert done.returncode == 0, f"the host died ({done.returncode}): {done.stdout[-2000:]} {done.stderr[-2000:]}"
    assert "SURVIVED" in done.stdout
    results = {r["case"]: r for r in (json.loads(line[7:]) for line in done.stdout.splitlines()
                                       if line.startswith("RESULT "))}
    assert set(results) == set(CASES)
    # pythonfmu's Python API has no fmi2Error: an exception is fmi2Fatal (docs/fmu.md "Failures")
    expected = FMI2_FATAL if HOLD_AFTER_EXCEPTION else (FMI2_ERROR, FMI2_FATAL)
    log = done.stdout.splitlines()
    for case, r in results.items():
        assert r["refused"] in (expected if isinstance(expected, tuple) else (expected,)), (case, r)
        assert r["again"] == r["refused"], (case, r)
        if "kept" in r:
            assert r["kept"] == r["good"], (case, r)  # no value is made up after a failure
        assert (r["reset"], r["restart"], r["step_after_reset"], r["terminate"]) == (FMI2_OK,) * 4, (case, r)
        assert r["after_reset"] == r.get("good", r["after_reset"]), (case, r)  # the same first step again
        assert r["alive"] == 0, (case, r)
        errors = [line for line in log if line.startswith("[ERROR]") and MESSAGES[case] in line]
        assert len(errors) >= 2, (case, [line for line in log if line.startswith("[ERROR]")])


@pytest.mark.skipif(not HOLD_AFTER_EXCEPTION, reason="the fence is off for this pythonfmu")
def test_without_the_fence_pythonfmu_kills_the_host(fmu_path, tmp_path):
    """Oracle: pythonfmu's wrapper source (``handle_py_exception`` releases the slave, its class and
    its log queue and keeps the pointers): with the fence off, the call after a refused doStep
    crashes the child. When this fails, the installed pythonfmu no longer needs the fence
    (alpc.fmu.slave._wrapper_releases_on_exception): lift it for that version."""
    done = _child(tmp_path, fmu_path, "off", ["input"])
    assert done.returncode in (-signal.SIGSEGV, -signal.SIGABRT, -signal.SIGBUS), (done.returncode, done.stdout[-1000:])
    assert "SURVIVED" not in done.stdout
