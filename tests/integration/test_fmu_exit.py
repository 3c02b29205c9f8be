"""The host of the convertor FMU exits without touching freed memory (slow: two children under
valgrind, 75 s together on the 2-core machine).

Oracle: valgrind's memcheck, which reports every read or write of a freed block. pythonfmu 0.7's
Linux binary destroys its static interpreter guard in the C runtime's exit handlers and then
assigns to it again in its ELF destructor ``finalizePythonInterpreter``: with the exit fence off
(``alpc.fmu.slave.RELEASE_AT_EXIT``), memcheck reports an invalid access inside that function,
which shows that the check can see the defect; with it on, no error names the FMU's binary or a
Python object freed twice (the entry script's namespace fence, ``alpc.fmu.builder.SCRIPT``).
The host: FMPy, one instance instantiated, initialised, stepped once, terminated and freed.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from alpc.fmu import build_fmu  # noqa: E402
from alpc.fmu.slave import RELEASE_AT_EXIT  # noqa: E402

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not RELEASE_AT_EXIT, reason="the exit fence is off for this pythonfmu or platform")]

CHILD = textwrap.dedent('''
    import sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    import alpc.fmu.slave

    alpc.fmu.slave.RELEASE_AT_EXIT = sys.argv[2] == "on"
    md = read_model_description(sys.argv[1])
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="exit")
    fmu.instantiate(loggingOn=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    fmu.terminate()
    fmu.freeInstance()
    print("DONE", flush=True)
''')
ERROR = re.compile(r"^==\d+== (Invalid (read|write|free)[^\n]*\n(?:==\d+== {3,}[^\n]*\n)+)", re.M)


def _memcheck_errors(tmp_path, fmu_path, fence: str) -> list[str]:
    script = tmp_path / f"child_{fence}.py"
    script.write_text(CHILD, encoding="utf-8")
    env = dict(os.environ, PYTHONMALLOC="malloc")  # memcheck sees each Python object's own block
    done = subprocess.run(["valgrind", "--error-limit=no", "--undef-value-errors=no", sys.executable, str(script),
                           fmu_path, fence], capture_output=True, text=True, timeout=1800, cwd=tmp_path, env=env)
    assert "DONE" in done.stdout, done.stderr[-3000:]
    # ld.so's own strncmp over-reads (dl-load.c) are memcheck's known false reports, not ours
    return [e[0] for e in ERROR.findall(done.stderr) if "dl-load.c" not in e[0]]


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed (Debian package valgrind)")
def test_the_host_exits_without_touching_freed_memory(tmp_path):
    """Oracle: memcheck (module docstring). Fence off: an invalid access in
    finalizePythonInterpreter (the defect is there and memcheck sees it). Fence on: none in the
    FMU's binary, none in Python's deallocation."""
    fmu_path = str(build_fmu("paper", tmp_path / "alpc_convertor.fmu"))
    without = _memcheck_errors(tmp_path, fmu_path, "off")
    assert any("finalizePythonInterpreter" in e for e in without), without
    with_fence = _memcheck_errors(tmp_path, fmu_path, "on")
    assert with_fence == [], with_fence
