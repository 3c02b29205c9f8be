"""``build_fmu``: the convertor with one parameter set as an FMI 2.0 co-simulation FMU.

pythonfmu packs a small Python entry script (:data:`SCRIPT`), the parameter set as TOML
(``resources/parameters.toml``) and its C wrapper into the FMU; the model itself is the alpc
installed where the FMU runs. The entry script checks that alpc is importable and gives numba a
writable cache before it loads the compiled model (:mod:`alpc.fmu.runtime`).
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from alpc.errors import ParameterError
from alpc.fmu.slave import PARAMETER_FILE
from alpc.version import __version__

MODEL_NAME = "AlpcConvertor"  # the FMI model identifier (the binary's name inside the FMU)

SCRIPT = '''"""Entry point of the alpc convertor FMU (written by `alpc fmu`, alpc {version}).

The model is the alpc Python package installed where this FMU runs; this file only checks that
it is there and hands over to alpc.fmu.slave.ConvertorSlave."""
import ctypes
import importlib.util
import os
import sys

from pythonfmu import Fmi2Slave

# pythonfmu's loader (0.7) runs this file again at every instantiation, with locals of its own, and
# releases this module's namespace once more than it holds it (the second instance in a process
# found a freed namespace: "module ... has no attribute {name}"). One reference that nothing owns,
# per such run, is the one it releases; a list holding them instead pointed at a freed namespace
# when the host exited.
if locals() is not globals():
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))

_spec = importlib.util.find_spec("alpc")
if _spec is None:
    class {name}(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            message = ("the alpc convertor FMU runs the alpc Python package, which is not importable by the "
                       "Python that loaded the FMU (" + sys.executable + "); install it there with "
                       "pip install 'alpc-sim[fmu]' (the FMU needs Python with alpc installed where it runs)")
            print("alpc FMU: " + message, file=sys.stderr)
            raise ImportError(message)

        def do_step(self, current_time, step_size):
            return False
else:
    from alpc.fmu.runtime import prepare_numba_cache

    prepare_numba_cache(os.path.dirname(_spec.origin))
    from alpc.fmu.slave import ConvertorSlave

    class {name}(ConvertorSlave):
        """The ALPC convertor; built with alpc {version}."""

        built_with = "{version}"
'''


def build_fmu(parameters="paper", out="alpc_convertor.fmu", force: bool = True) -> Path:
    """Write the FMU of ``parameters`` (a ParameterSet, a built-in set name or a TOML path) to
    ``out`` (a ``.fmu`` path) and return its path. The file is built beside ``out`` and renamed
    into place, so a failure or Ctrl-C leaves either the old file or none; ``force=False`` (the
    command line without ``--force``) refuses to replace an existing file."""
    import os
    import shutil

    from pythonfmu import FmuBuilder

    from alpc.errors import OutputError
    from alpc.parameters import ParameterSet, load_parameter_set

    out = Path(out)
    if out.suffix != ".fmu":
        raise ParameterError(f"--out = {str(out)!r} must be a file name ending in .fmu (e.g. alpc_convertor.fmu)")
    if out.is_dir():
        raise OutputError(f"--out {out} is a folder; name the .fmu file to write")
    if out.exists() and not force:
        raise OutputError(f"--out {out} exists; pass --force to replace it, or choose another name")
    pset = parameters if isinstance(parameters, ParameterSet) else load_parameter_set(parameters)
    from alpc.models import CONVERTOR, model_of

    if model_of(pset) is not CONVERTOR:  # the FMU's ports are the convertor's inputs and outputs
        raise ParameterError(f"parameter set {pset.label!r} is for the {model_of(pset).name} model; the FMU packs "
                             f"the convertor (give a convertor's set, such as paper)")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=".alpc-stage-", dir=parent))
    except OSError as exc:
        raise OutputError(f"--out {out}: the folder cannot be written ({exc.strerror})") from None
    try:
        with tempfile.TemporaryDirectory(prefix="alpc-fmu-") as work:
            work = Path(work)
            script = work / "alpc_convertor.py"
            script.write_text(SCRIPT.format(name=MODEL_NAME, version=__version__), encoding="utf-8")
            (work / PARAMETER_FILE).write_text(pset.to_toml(), encoding="utf-8")
            FmuBuilder.build_FMU(script, dest=stage / out.name, project_files=[work / PARAMETER_FILE],
                                 needsExecutionTool=True, canHandleVariableCommunicationStepSize=True)
        os.replace(stage / out.name, out)  # one rename: the FMU is complete or absent
    except OSError as exc:  # a full disk or a read-only folder while building: one line
        from alpc.io.outputs import write_failure

        raise write_failure(exc, stage, out) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return out
