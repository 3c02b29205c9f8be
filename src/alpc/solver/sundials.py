"""Bindings to SUNDIALS CVODE through ctypes, using the shared libraries that the
scikit-sundae wheel ships (so users install a wheel, never a Fortran or C toolchain).

Why not scikit-sundae's Python API: it calls the right-hand side through Python at every
evaluation, which made it several times slower than this path (``docs/solver.md``). Here the
right-hand side, the quadratures and the root function are numba ``cfunc`` pointers that CVODE
calls directly, so Python is crossed only at output times and events.

Only this module and :mod:`alpc.solver` touch the integrator.
"""
from __future__ import annotations

import ctypes
import functools
import glob
import os

from alpc.errors import SolverError

c_double, c_int, c_long, c_int64, vp = ctypes.c_double, ctypes.c_int, ctypes.c_long, ctypes.c_int64, ctypes.c_void_p

SUN_SUCCESS = 0    # return code of the SUNDIALS core functions (SUNContext_Create, ...)
SUN_COMM_NULL = 0  # "no MPI communicator", for a serial SUNContext
# CVODE's constants (cvode/cvode.h; the SUNDIALS CVODE guide, "CVODE Constants").
CV_ADAMS, CV_BDF = 1, 2               # linear multistep method for CVodeCreate
CV_NORMAL, CV_ONE_STEP = 1, 2         # task for CVode: return at the output time, or after one step
CV_SUCCESS, CV_TSTOP_RETURN, CV_ROOT_RETURN = 0, 1, 2
CV_TOO_MUCH_WORK = -1
CV_TOO_MUCH_ACC = -2
CV_ERR_FAILURE = -3
CV_CONV_FAILURE = -4
CV_LINIT_FAIL = -5
CV_LSETUP_FAIL = -6
CV_LSOLVE_FAIL = -7
CV_RHSFUNC_FAIL = -8
CV_FIRST_RHSFUNC_ERR = -9
CV_REPTD_RHSFUNC_ERR = -10
CV_UNREC_RHSFUNC_ERR = -11
CV_RTFUNC_FAIL = -12
CV_MEM_FAIL = -20
CV_MEM_NULL = -21
CV_ILL_INPUT = -22
CV_TOO_CLOSE = -27

# What each failure means for the user, by name.
FLAG_TEXT = {
    CV_TOO_MUCH_WORK: "too much work: more internal steps than allowed before the next output time",
    CV_TOO_MUCH_ACC: "too much accuracy requested for the machine precision",
    CV_ERR_FAILURE: "error test failed repeatedly or the step size fell to its minimum",
    CV_CONV_FAILURE: "Newton iteration failed to converge repeatedly",
    CV_LINIT_FAIL: "the linear solver's initialisation failed",
    CV_LSETUP_FAIL: "the linear solver setup failed",
    CV_LSOLVE_FAIL: "the linear solve failed",
    CV_RHSFUNC_FAIL: "the right-hand side failed in an unrecoverable way",
    CV_FIRST_RHSFUNC_ERR: "the right-hand side failed at the first call (non-physical initial state)",
    CV_REPTD_RHSFUNC_ERR: "the right-hand side failed repeatedly (state left the physical domain)",
    CV_UNREC_RHSFUNC_ERR: "the right-hand side failed unrecoverably",
    CV_RTFUNC_FAIL: "the root function failed",
    CV_MEM_FAIL: "a memory allocation failed",
    CV_MEM_NULL: "the CVODE memory block is missing",
    CV_ILL_INPUT: "an input was illegal (for example a negative tolerance or a non-finite value)",
    CV_TOO_CLOSE: "the output time is too close to the start time",
}


# The failure codes' names, read off the constants above so they cannot disagree.
FLAG_NAMES = {value: name for name, value in list(globals().items())
              if name.startswith("CV_") and isinstance(value, int) and value < 0}


def flag_text(flag: int) -> str:
    """One phrase for a CVODE return code: its meaning and its name.

    >>> flag_text(CV_TOO_MUCH_WORK)
    'too much work: more internal steps than allowed before the next output time (CV_TOO_MUCH_WORK)'
    """
    return f"{FLAG_TEXT.get(flag, 'an unexpected failure')} ({FLAG_NAMES.get(flag, f'CVODE flag {flag}')})"


def _library_dirs() -> list[str]:
    import importlib.util

    # find_spec locates the package without importing it (importing sksundae is slow)
    spec = importlib.util.find_spec("sksundae")
    if spec is None or spec.origin is None:
        raise SolverError("scikit-sundae is not installed; install it with 'pip install scikit-sundae'")
    pkg = os.path.dirname(spec.origin)
    site = os.path.dirname(pkg)
    return [os.path.join(site, "scikit_sundae.libs"), os.path.join(pkg, ".dylibs"), pkg, site]


def _find(name: str) -> str:
    for folder in _library_dirs():
        for pattern in (f"libsundials_{name}*.so*", f"libsundials_{name}*.dylib", f"sundials_{name}*.dll"):
            hits = sorted(glob.glob(os.path.join(folder, pattern)))
            if hits:
                return hits[0]
    raise SolverError(f"the SUNDIALS library 'sundials_{name}' was not found next to scikit-sundae "
                      f"(looked in {', '.join(_library_dirs())}); reinstall with 'pip install scikit-sundae'")


#: the libraries whose functions compiled code calls by symbol name
LINKED = ("nvecserial", "cvode", "sunmatrixdense")


@functools.lru_cache(maxsize=1)
def libraries():
    """Load the SUNDIALS libraries once and declare the C signatures used."""
    mode = getattr(ctypes, "RTLD_GLOBAL", 0)
    libs = {name: ctypes.CDLL(_find(name), mode=mode)
            for name in ("core", "nvecserial", "sunmatrixdense", "sunlinsoldense", "cvode")}
    import llvmlite.binding as llvm

    for name in LINKED:  # compiled code calls N_VGetArrayPointer, CVode, SUNDenseMatrix_Data by name
        llvm.load_library_permanently(_find(name))
    core, nv, mat, ls, cv = (libs[k] for k in ("core", "nvecserial", "sunmatrixdense", "sunlinsoldense", "cvode"))

    def sig(fn, res, *args):
        fn.restype, fn.argtypes = res, list(args)

    sig(core.SUNContext_Create, c_int, c_int, ctypes.POINTER(vp))
    sig(core.SUNContext_Free, c_int, ctypes.POINTER(vp))
    sig(core.SUNContext_ClearErrHandlers, c_int, vp)
    # CVODE's warnings ("t + h = t ...") and logged errors go through the context's SUNLogger,
    # which writes them to stdout by default; they are sent to a file instead (integrate.py)
    sig(core.SUNContext_GetLogger, c_int, vp, ctypes.POINTER(vp))
    sig(core.SUNLogger_SetWarningFilename, c_int, vp, ctypes.c_char_p)
    sig(core.SUNLogger_SetErrorFilename, c_int, vp, ctypes.c_char_p)
    sig(core.SUNLogger_SetInfoFilename, c_int, vp, ctypes.c_char_p)
    sig(core.SUNLogger_SetDebugFilename, c_int, vp, ctypes.c_char_p)
    sig(nv.N_VNew_Serial, vp, c_int64, vp)
    sig(nv.N_VDestroy, None, vp)
    sig(nv.N_VGetArrayPointer, ctypes.POINTER(c_double), vp)
    sig(nv.N_VEnableFusedOps_Serial, c_int, vp, c_int)
    sig(mat.SUNDenseMatrix, vp, c_int64, c_int64, vp)
    sig(mat.SUNMatDestroy, None, vp)
    sig(mat.SUNDenseMatrix_Data, ctypes.POINTER(c_double), vp)
    sig(ls.SUNLinSol_Dense, vp, vp, vp, vp)
    sig(ls.SUNLinSolFree, c_int, vp)
    sig(core.SUNLinSolNewEmpty, vp, vp)
    sig(core.SUNLinSolFree, c_int, vp)
    sig(cv.CVodeSetLinSysFn, c_int, vp, vp)
    sig(cv.CVodeCreate, vp, c_int, vp)
    sig(cv.CVodeInit, c_int, vp, vp, c_double, vp)
    sig(cv.CVodeReInit, c_int, vp, c_double, vp)
    sig(cv.CVodeSVtolerances, c_int, vp, c_double, vp)
    sig(cv.CVodeSetLinearSolver, c_int, vp, vp, vp)
    sig(cv.CVodeSetUserData, c_int, vp, vp)
    sig(cv.CVodeSetMaxNumSteps, c_int, vp, c_long)
    sig(cv.CVodeSetInitStep, c_int, vp, c_double)
    sig(cv.CVodeSetMaxStep, c_int, vp, c_double)
    sig(cv.CVodeSetStopTime, c_int, vp, c_double)
    sig(cv.CVodeRootInit, c_int, vp, c_int, vp)
    sig(cv.CVodeSetRootDirection, c_int, vp, ctypes.POINTER(c_int))
    sig(cv.CVodeSetNoInactiveRootWarn, c_int, vp)
    sig(cv.CVode, c_int, vp, c_double, vp, ctypes.POINTER(c_double), c_int)
    sig(cv.CVodeFree, None, ctypes.POINTER(vp))
    for name in ("CVodeGetNumSteps", "CVodeGetNumRhsEvals", "CVodeGetNumLinSolvSetups", "CVodeGetNumErrTestFails",
                 "CVodeGetNumNonlinSolvConvFails", "CVodeGetNumJacEvals", "CVodeGetNumLinRhsEvals",
                 "CVodeGetNumGEvals"):
        sig(getattr(cv, name), c_int, vp, ctypes.POINTER(c_long))
    return libs


@functools.lru_cache(maxsize=1)
def linear_solver_slots() -> dict[str, int]:
    """Where a SUNLinearSolver keeps its table of operations (``ops``: the word of the object
    that points to it) and where ``gettype``, ``setup``, ``solve`` and ``free`` sit in that table
    (``struct _generic_SUNLinearSolver_Ops``), read off the installed library itself: a dense
    solver it makes points to a table holding the addresses of its exported ``SUNLinSol*_Dense``
    functions. (SUNDIALS 7.5 declares the object as {content, ops, sunctx}; the 7.9 that
    scikit-sundae ships has one more word before ``ops``.) So a custom solver (SUNLinSolNewEmpty,
    then its operations set) follows whatever layout this SUNDIALS has."""
    libs = libraries()
    core, mat, ls, nv = libs["core"], libs["sunmatrixdense"], libs["sunlinsoldense"], libs["nvecserial"]
    wanted = {"gettype": "SUNLinSolGetType_Dense", "setup": "SUNLinSolSetup_Dense",
              "solve": "SUNLinSolSolve_Dense", "free": "SUNLinSolFree_Dense"}
    addresses = {ctypes.cast(getattr(ls, symbol), vp).value: name for name, symbol in wanted.items()}
    gettype = ctypes.cast(ls.SUNLinSolGetType_Dense, vp).value
    ctx = vp()
    if core.SUNContext_Create(SUN_COMM_NULL, ctypes.byref(ctx)) != SUN_SUCCESS:
        raise SolverError("SUNDIALS could not create its context; reinstall with 'pip install scikit-sundae'")
    y = nv.N_VNew_Serial(2, ctx)
    A = mat.SUNDenseMatrix(2, 2, ctx)
    solver = ls.SUNLinSol_Dense(y, A, ctx)
    slots = {}
    try:
        words = ctypes.cast(solver, ctypes.POINTER(vp))
        for word in range(4):  # the pointer whose first entry is gettype (every layout starts with it)
            if words[word] and ctypes.cast(words[word], ctypes.POINTER(vp))[0] == gettype:
                slots["ops"] = word
                break
        if "ops" in slots:
            table = ctypes.cast(words[slots["ops"]], ctypes.POINTER(vp))
            for index in range(32):  # the table ends with free
                name = addresses.get(table[index])
                if name is not None:
                    slots[name] = index
                if name == "free":
                    break
    finally:
        ls.SUNLinSolFree(solver)
        mat.SUNMatDestroy(A)
        nv.N_VDestroy(y)
        core.SUNContext_Free(ctypes.byref(ctx))
    if set(slots) != set(wanted) | {"ops"}:
        raise SolverError(f"this SUNDIALS's linear-solver object was not understood (found {sorted(slots)}); "
                          f"reinstall with 'pip install scikit-sundae'")
    return slots
