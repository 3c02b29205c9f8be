"""numba's machine code for the convertor, loaded at start-up without importing numba.

Why: once numba's cache holds the convertor's machine code, running it needs only LLVM's loader
(llvmlite, which the SUNDIALS bindings load anyway) and the few C helpers the code links
against: numba's ``_helperlib``, ``_dynfunc`` and NRT extension modules, which load on their own
without the numba package. Importing numba and having it load the cached functions costs more
than a default simulation (docs/architecture.md, "Start-up", has the numbers). (A shared library
built by a system linker would spare llvmlite too, but would need a C toolchain on every machine.)

How:

- :func:`save`, after numba has compiled or loaded the functions: copies their object code
  (numba's cache entry holds it) into one image file (an :mod:`alpc.caches` file) with a key of
  everything that decides the machine code: alpc's compiled sources, the numba, llvmlite, Python
  and SUNDIALS installs (paths, sizes, modification times), the ``NUMBA_*`` settings and the
  host CPU. The file is put in place (atomically) only after a child process has loaded it
  without numba and evaluated the model at the default set's initial state equal, bit for bit,
  to numba's code: a symbol the loader could not resolve would end that child, never a user's
  run. A refused image is remembered (a file with the key and no code), so the check does not
  run at every start.
- :func:`load`: an image whose key matches is loaded into an LLVM MCJIT engine with the symbols
  numba gives its own code (the helpers' addresses, the built-in exceptions); no image or
  another key returns None quietly, and the caller uses numba (which then writes a fresh image);
  a damaged or refused image, or a load that fails, returns None with one ``alpc: note:`` line.
- Only on Linux and where the fast start is allowed (:mod:`alpc.solver.startup.versions`: a tested
  numba and llvmlite); ``ALPC_NATIVE_IMAGE=0`` turns the image off: numba is always used and no
  image is written.
"""
from __future__ import annotations

import importlib.machinery
import importlib.util
import json
import logging
import os
import subprocess
import sys
from pathlib import Path

from alpc import caches

FORMAT = 2
KIND = "native-image"
_LOG = logging.getLogger("alpc.solver")
_ROOT = caches.PACKAGE
_ENGINES: list = []  # loaded engines own their code: kept for the life of the process


def enabled() -> bool:
    """Whether images are loaded and written: not with ``ALPC_NATIVE_IMAGE=0``, only on Linux (the
    object code is ELF), and only where the fast start is allowed (a tested numba:
    :func:`alpc.solver.startup.versions.allowed`)."""
    from alpc.solver.startup import versions

    return (os.environ.get("ALPC_NATIVE_IMAGE", "1") != "0" and sys.platform.startswith("linux")
            and versions.allowed())


def locations() -> list[Path]:
    """Where the image is kept: beside the package's numba cache, or (read-only install) in the
    user's cache folder, keyed by the package's location (:func:`alpc.caches.places`)."""
    return caches.places("solver/__pycache__", "convertor-image.alpc-cache")


def _package_folder(name: str) -> Path | None:
    spec = importlib.util.find_spec(name)  # finds the package without importing it
    return Path(spec.submodule_search_locations[0]) if spec and spec.submodule_search_locations else None


def _extension(package: Path, relative: str) -> Path | None:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = package / f"{relative}{suffix}"
        if candidate.exists():
            return candidate
    return None


def _install_files() -> list[Path]:
    """The files whose change could change the machine code or what it links against."""
    from alpc.solver import sundials

    numba, llvmlite = _package_folder("numba"), _package_folder("llvmlite")
    if numba is None or llvmlite is None:
        raise FileNotFoundError("numba or llvmlite is not installed")
    files = [numba / "__init__.py", llvmlite / "__init__.py"]
    files += sorted((llvmlite / "binding").glob("*llvmlite*"))
    files += [_extension(numba, name) for name in _HELPER_MODULES.values()]
    files += [Path(sundials._find(name)) for name in ("core",) + sundials.LINKED]
    if None in files:
        raise FileNotFoundError("a numba helper module is missing")
    return files


def key(llvm) -> str:
    """The hash that an image must carry to be loaded here (``llvm``: llvmlite.binding)."""
    from alpc.numba_cache import sources_digest

    return caches.key({
        "format": FORMAT, "sources": sources_digest(), "python": sys.version, "machine": os.uname().machine,
        "files": [caches.file_stamp(p) for p in _install_files()],
        "numba_settings": sorted((k, v) for k, v in os.environ.items()
                                 if k.startswith("NUMBA_") and k != "NUMBA_CACHE_DIR"),
        "cpu": llvm.get_host_cpu_name(), "features": llvm.get_host_cpu_features().flatten(),
    })


# --- loading ------------------------------------------------------------------------------------
_HELPER_MODULES = {"helperlib": "_helperlib", "dynfunc": "_dynfunc", "nrt": "core/runtime/_nrt_python"}


def _helpers() -> dict:
    """numba's C helper modules, loaded by file without importing the numba package: their
    ``c_helpers`` tables (name -> address) are what numba registers for its code."""
    numba = _package_folder("numba")
    tables = {}
    for short, relative in _HELPER_MODULES.items():
        path = _extension(numba, relative)
        name = "numba." + relative.replace("/", ".")
        module = sys.modules.get(name)
        if module is None:
            spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        tables[short] = module.c_helpers
    return tables


def _register_symbols(llvm, tables: dict, math: list[str]) -> None:
    """The symbols as numba registers them (numba.core.base._load_global_helpers,
    numba.core.externals, numba.core.runtime.nrt): C helpers as ``numba_<name>``, C math under
    its own name, NRT as ``NRT_<name>``, Py_None and the built-in exceptions by address."""
    import builtins

    llvm.add_symbol("_Py_NoneStruct", id(None))
    for table in (tables["helperlib"], tables["dynfunc"]):
        for name, address in table.items():
            llvm.add_symbol("numba_" + name, address)
    for name in math:
        if name in tables["helperlib"]:
            llvm.add_symbol(name, tables["helperlib"][name])
    for name, address in tables["nrt"].items():
        llvm.add_symbol(name if name.startswith("_") else "NRT_" + name, address)
    for value in vars(builtins).values():
        if isinstance(value, type) and issubclass(value, BaseException):
            llvm.add_symbol(f"PyExc_{value.__name__}", id(value))


def _damaged(path: Path, reason: str) -> None:
    caches.notice(f"the native image {path} was damaged ({reason}) and is removed; numba loads the model "
                  f"this time and writes a new one, about {_cost()} more for this start")


def _cost() -> str:
    from alpc.solver.startup.versions import IMAGE_COST

    return IMAGE_COST


def _contents(path: Path, expected_key: str):
    """(header, object blobs) of the image at ``path``, or None if there is none with this key
    (a damaged or foreign file is removed by :func:`alpc.caches.read`; damage is said once)."""
    content = caches.read(path, KIND, expected_key, on_damage=_damaged)
    if content is None:
        return None
    try:
        line, _, rest = content.partition(b"\n")
        header = json.loads(line)
        blobs, offset = [], 0
        for function in header["functions"]:
            blobs.append(rest[offset:offset + function["size"]])
            offset += function["size"]
        if offset != len(rest) or header.get("format") != FORMAT:
            raise ValueError("its table of functions does not match its code")
    except (ValueError, KeyError, TypeError) as exc:  # whole by its checksum, yet not an image of ours
        caches.drop(path)
        _damaged(path, str(exc))
        return None
    return header, blobs


def load(names, path: Path | None = None) -> dict | None:
    """The addresses of the functions ``names`` from a matching image (``path``, or the first
    of :func:`locations` that matches), or None."""
    if not enabled():
        return None
    try:
        import llvmlite.binding as llvm

        expected = key(llvm)
        found = None
        for candidate in [path] if path is not None else locations():
            found = _contents(candidate, expected)
            if found is not None:
                break
        if found is None:
            return None
        header, blobs = found
        symbols = {function["name"]: function["symbol"] for function in header["functions"]}
        if header.get("refused"):
            caches.notice(f"the native image of this installation failed its check against numba's code "
                          f"and is not used: numba loads the model, about {_cost()} more per start")
            return None
        if not set(names) <= set(symbols):
            return None
        _register_symbols(llvm, _helpers(), header["math"])
        llvm.initialize_native_target()
        llvm.initialize_native_asmprinter()
        machine = llvm.Target.from_default_triple().create_target_machine()
        engine = llvm.create_mcjit_compiler(llvm.parse_assembly(""), machine)
        for blob in blobs:
            engine.add_object_file(llvm.ObjectFileRef.from_data(blob))
        engine.finalize_object()
        addresses = {name: engine.get_function_address(symbols[name]) for name in names}
    except Exception as exc:  # noqa: BLE001 - any trouble: numba loads the same code its own way
        caches.notice(f"the native image could not be loaded ({type(exc).__name__}: {exc}); numba loads the "
                      f"model, about {_cost()} more for this start")
        return None
    if not all(addresses.values()):
        caches.notice(f"the native image lacks a function's address; numba loads the model, about {_cost()} "
                      f"more for this start")
        return None
    _ENGINES.append(engine)
    return addresses


# --- saving -------------------------------------------------------------------------------------
def _object_code(function) -> tuple[bytes, str]:
    """The object code and C symbol of a numba ``cfunc``, from numba's cache entry for it."""
    cache = function._cache
    entry = cache._cache_file.load(cache._index_key(function._sig, function._targetdescr.target_context.codegen()))
    if entry is None:
        raise LookupError(f"{function.__name__} is not in numba's cache")
    _, kind, payload = entry[0]  # CompileResult._reduce: (library, ...); library: (name, kind, data)
    if kind != "object":
        raise LookupError(f"numba cached {function.__name__} as {kind!r}, not object code")
    symbol = function.native_name
    if symbol.encode() not in payload[0]:
        # numba's mangled name holds a per-process counter (the "v25" of "...4rootB3v25B52..."): an
        # entry another process compiled from the same source names the same function with its own
        import re

        parts = re.match(r"^(.*?)B\d+v\d+(B.*)$", symbol)
        found = set() if parts is None else set(re.findall(
            re.escape(parts.group(1).encode()) + rb"B\d+v\d+" + re.escape(parts.group(2).encode()), payload[0]))
        if len(found) != 1:
            raise LookupError(f"the object code of {function.__name__} does not define {symbol}")
        symbol = found.pop().decode()
    return payload[0], symbol


def _sample():
    """One evaluation point: the default set's initial state and packed parameters."""
    import numpy as np

    from alpc.model import layout as L
    from alpc.model.derived import initial_state, pack
    from alpc.parameters import load_parameter_set

    pset = load_parameter_set("paper")
    P = pack(pset)
    modes = np.array([P[L.K_MODE_DIRECTION], P[L.K_MODE_PREVIOUS], P[L.K_MODE_SWITCH_TIME]])
    return np.array([0.05]), initial_state(pset)[None, :].copy(), P, modes


def _evaluate(signals_address: int, sample) -> bytes:
    """The ``signals`` function at ``sample``, as bytes (for a bit-for-bit comparison)."""
    from alpc.solver.entry_points import Compiled

    t, y, P, modes = sample
    return Compiled(0, 0, 0, signals_address, origin="check").signals(t, y, P, modes[:1], modes[1:2], modes[2:]).tobytes()


def save(functions: dict, targets: list[Path] | None = None) -> Path | None:
    """Write the image of ``functions`` (name -> numba cfunc, already compiled) to the first
    writable of ``targets`` (default :func:`locations`); returns where, or None if it was not
    written (disabled, no cache entry, no writable folder, or the check failed: said once).
    Never raises: without an image the next start uses numba again."""
    if not enabled():
        return None
    targets = list(targets or locations())
    try:
        import llvmlite.binding as llvm
        from numba.core import intrinsics

        image_key = key(llvm)
        header = {"format": FORMAT, "math": sorted(intrinsics.INTR_MATH), "functions": []}
        blobs = []
        for name, function in functions.items():
            blob, symbol = _object_code(function)
            header["functions"].append({"name": name, "symbol": symbol, "size": len(blob)})
            blobs.append(blob)
        if any(_refused(target, image_key) for target in targets):
            return None  # checked and refused before: numba it is, without a check at every start
        data = _encode(image_key, header, blobs)
        sample = _sample()
        expected = _evaluate(functions["signals"].address, sample)
    except Exception as exc:  # noqa: BLE001
        caches.notice(f"the native image could not be made ({type(exc).__name__}: {exc}); numba loads the "
                      f"model at each start, about {_cost()} more per start")
        return None
    for target in targets:
        try:
            with caches.Staged(target, data) as staged:
                verdict = _checked_in_child(staged.path, sample, expected)
                if verdict:
                    return staged.commit()
                if verdict is None:  # the check could not run (a busy machine's timeout): try again next time
                    return None
            caches.write([target], _encode(image_key, dict(header, functions=[], refused=True), []))
            caches.notice(f"the native image failed its check against numba's code and is not used: numba "
                          f"loads the model at each start, about {_cost()} more per start")
            return None
        except OSError:
            continue
    caches.notice(f"no folder for the native image could be written ({', '.join(str(t.parent) for t in targets)}); "
                  f"numba loads the model at each start, about {_cost()} more per start")
    return None


def _encode(image_key: str, header: dict, blobs: list[bytes]) -> bytes:
    return caches.envelope(KIND, image_key, json.dumps(header).encode() + b"\n" + b"".join(blobs))


def _refused(target: Path, expected_key: str) -> bool:
    found = _contents(target, expected_key)
    return found is not None and bool(found[0].get("refused"))


_CHECK = ("import sys; from alpc.solver.startup.native_image import _child_check; "
          "sys.stdout.buffer.write(_child_check(sys.argv[1], sys.stdin.buffer.read()))")


def _checked_in_child(path: Path, sample, expected: bytes) -> bool | None:
    """Load the staged image in a fresh process (without numba) and compare its model
    evaluation with numba's: True only if both are the same bytes, None if the process could
    not be run to its end."""
    import numpy as np

    payload = b"".join(np.asarray(a, dtype=np.float64).tobytes() for a in sample)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(_ROOT.parent), os.environ.get("PYTHONPATH", "")]))
    try:
        done = subprocess.run([sys.executable, "-c", _CHECK, str(path)], input=payload, capture_output=True,
                              timeout=120, env=env)
    except (OSError, subprocess.SubprocessError) as exc:
        _LOG.debug("native image check could not run: %s", exc)
        return None
    if done.returncode != 0 or done.stdout != expected:
        _LOG.debug("native image check failed (exit %s): %s", done.returncode, done.stderr.decode(errors="replace"))
        return False
    return True


def _child_check(path: str, payload: bytes) -> bytes:
    """In the checking child: load the image at ``path`` and evaluate ``signals`` at the sample."""
    import numpy as np

    from alpc.model import layout as L
    from alpc.solver import sundials

    sundials.libraries()
    addresses = load(["signals"], Path(path))
    if addresses is None or "numba" in sys.modules:
        raise SystemExit("the image did not load without numba")
    values = np.frombuffer(payload, dtype=np.float64)
    n_y = L.N_STATES
    sample = (values[:1], values[1:1 + n_y][None, :].copy(), values[1 + n_y:-3].copy(), values[-3:].copy())
    return _evaluate(addresses["signals"], sample)
