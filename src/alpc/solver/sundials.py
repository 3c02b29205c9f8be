"""Bindings to SUNDIALS CVODE through ctypes, using the shared libraries that the
scikit-sundae wheel ships (so users install a wheel, never a Fortran or C toolchain).

Why not scikit-sundae's Python API: it calls the right-hand side through Python at every
evaluation (measured 1.2-1.4 s per 20 s run, ``../shared/design/SOLVERS.md``). Here the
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

CV_BDF = 2
CV_NORMAL = 1
CV_SUCCESS, CV_TSTOP_RETURN, CV_ROOT_RETURN = 0, 1, 2

FLAG_TEXT = {
    -1: "too much work: more internal steps than allowed before the next output time",
    -2: "too much accuracy requested for the machine precision",
    -3: "error test failed repeatedly or the step size fell to its minimum",
    -4: "Newton iteration failed to converge repeatedly",
    -5: "the linear solver setup failed",
    -6: "the linear solve failed",
    -8: "the right-hand side failed in an unrecoverable way",
    -9: "the right-hand side failed at the first call (non-physical initial state)",
    -10: "the right-hand side failed repeatedly (state left the physical domain)",
    -11: "the right-hand side failed unrecoverably",
    -12: "the root function failed",
}


def _library_dirs() -> list[str]:
    import importlib.util

    # find_spec locates the package without importing it (importing sksundae costs 0.4 s)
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


@functools.lru_cache(maxsize=1)
def libraries():
    """Load the SUNDIALS libraries once and declare the C signatures used."""
    mode = getattr(ctypes, "RTLD_GLOBAL", 0)
    libs = {name: ctypes.CDLL(_find(name), mode=mode)
            for name in ("core", "nvecserial", "sunmatrixdense", "sunlinsoldense", "cvode")}
    import llvmlite.binding as llvm

    for name in ("nvecserial", "cvode"):  # compiled code calls N_VGetArrayPointer and CVode by name
        llvm.load_library_permanently(_find(name))
    core, nv, mat, ls, cv = (libs[k] for k in ("core", "nvecserial", "sunmatrixdense", "sunlinsoldense", "cvode"))

    def sig(fn, res, *args):
        fn.restype, fn.argtypes = res, list(args)

    sig(core.SUNContext_Create, c_int, c_int, ctypes.POINTER(vp))
    sig(core.SUNContext_Free, c_int, ctypes.POINTER(vp))
    sig(core.SUNContext_ClearErrHandlers, c_int, vp)
    sig(nv.N_VNew_Serial, vp, c_int64, vp)
    sig(nv.N_VDestroy, None, vp)
    sig(nv.N_VGetArrayPointer, ctypes.POINTER(c_double), vp)
    sig(mat.SUNDenseMatrix, vp, c_int64, c_int64, vp)
    sig(mat.SUNMatDestroy, None, vp)
    sig(ls.SUNLinSol_Dense, vp, vp, vp, vp)
    sig(ls.SUNLinSolFree, c_int, vp)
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
