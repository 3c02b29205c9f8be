"""The compiled model as C callbacks for CVODE (numba ``cfunc``, cached on disk).

Import only after :func:`alpc.solver.sundials.libraries` has loaded SUNDIALS, because the callbacks
call ``N_VGetArrayPointer`` by symbol name. CVODE's ``user_data`` points at one float buffer:
the packed parameters (with the valve mode slots), then scratch space for the signals, so no
callback allocates.
"""
import numpy as np
from numba import carray, cfunc, types

from alpc.solver.startup import cached_loads
from alpc.solver import structured
from alpc.solver import sundials as _sundials
from alpc.solver.sundials import CV_NORMAL, CV_SUCCESS
from alpc.solver.entry_points import N_BUFFER, SIGNALS_SCRATCH
from alpc.model import layout as L
from alpc.model.system import evaluate, switch_function

_sundials.libraries()  # must precede the cfunc definitions: they link N_VGetArrayPointer
cached_loads.install()  # so do the cache loads: these cfuncs load at definition, without numba's compiler

# CVODE (unlike CVODES) has no separate quadratures: the running integrals ride along as extra
# states that nothing depends on, so they cost a few Jacobian columns and no accuracy.
N_INTEGRATED = L.N_STATES + L.N_QUAD

_nv_data = types.ExternalFunction("N_VGetArrayPointer", types.CPointer(types.double)(types.voidptr))
_rhs_sig = types.intc(types.double, types.voidptr, types.voidptr, types.voidptr)
_root_sig = types.intc(types.double, types.voidptr, types.CPointer(types.double), types.voidptr)
# public aliases for other compiled models' callbacks (solver.vehicle_callbacks)
nv_data, rhs_signature, root_signature = _nv_data, _rhs_sig, _root_sig


@cfunc(_rhs_sig, cache=True)
def rhs(t, y, ydot, user_data):
    buf = carray(user_data, (N_BUFFER,), dtype=np.float64)
    dy = carray(_nv_data(ydot), (N_INTEGRATED,))
    return evaluate(t, carray(_nv_data(y), (N_INTEGRATED,)), buf[:L.N_PARAMS], dy[:L.N_STATES],
                    dy[L.N_STATES:], buf[L.N_PARAMS:])


@cfunc(_root_sig, cache=True)
def root(t, y, gout, user_data):
    buf = carray(user_data, (N_BUFFER,), dtype=np.float64)
    gout[0] = switch_function(carray(_nv_data(y), (N_INTEGRATED,)), buf[:L.N_PARAMS])
    return 0


@cfunc(structured.linsys_signature, cache=True)
def linsys(t, y, fy, matrix, jok, jcur, gamma, user_data, tmp1, tmp2, tmp3):
    """CVODE's linear-system function (CVLsLinSysFn) for the structured Newton solver
    (:mod:`alpc.solver.newton_layout`): unless CVODE may keep the saved Jacobian (``jok``), its
    states' columns by CVODE's difference quotients (the integrals' columns are zero), then the
    states' columns of M = I - gamma J."""
    ws, n, nc = structured.workspace(matrix)
    if jok == 0:
        buf = carray(user_data, (N_BUFFER,), dtype=np.float64)
        yd = carray(_nv_data(y), (N_INTEGRATED,))
        fd = carray(_nv_data(fy), (N_INTEGRATED,))
        ft = carray(_nv_data(tmp1), (N_INTEGRATED,))
        flag = structured.begin_jacobian(ws, n, nc, yd, fd, tmp2)
        if flag != CV_SUCCESS:
            return -1
        again = 1
        while again:
            for k in range(structured.passes(ws)):
                structured.perturb(ws, n, nc, yd, k)
                flag = evaluate(t, yd, buf[:L.N_PARAMS], ft[:L.N_STATES], ft[L.N_STATES:], buf[L.N_PARAMS:])
                structured.restore(ws, n, nc, yd, k)
                if flag != CV_SUCCESS:
                    return flag
                structured.store(ws, n, nc, k, ft, fd)
            again = structured.finish_jacobian(ws, n, nc)
        jcur[0] = 1
    else:
        jcur[0] = 0
    structured.form_matrix(ws, n, nc, gamma)
    return 0


# the structured Newton solver's linear solver, compiled once for every model
lsetup, lsolve, lgettype = structured.setup, structured.solve, structured.gettype


# --- the output loop and the signals at the samples, compiled too ---------------------------
# Both are C functions over plain pointers, like rhs and root, so that Python calls them through
# ctypes whether they come from numba or from the native image (solver.startup.native_image), which
# loads these same functions' machine code (startup.compiled.FUNCTIONS) without importing numba.
_dptr = types.CPointer(types.double)
advance_signature = types.intc(types.voidptr, types.voidptr, _dptr, _dptr, types.int64, types.CPointer(types.int64),
                               _dptr, types.int64, _dptr, _dptr, _dptr, _dptr)
signals_signature = types.void(types.int64, _dptr, _dptr, types.int64, _dptr, _dptr, _dptr, _dptr, _dptr, _dptr)

_cvode = types.ExternalFunction(
    "CVode", types.intc(types.voidptr, types.double, types.voidptr, types.CPointer(types.double), types.intc))


@cfunc(advance_signature, cache=True)
def advance(mem, yv, t_return, t_out_p, n, k_io, Y_p, n_stored, direction_p, previous_p, switched_p, modes_p):
    """Call CVode for the output times t_out[k:] (``k = k_io[0]``, ``n`` times in all), storing
    the states (the first ``n_stored`` entries of CVODE's vector: the width of ``Y``, so a
    composed model with more states uses the same loop) and the valve modes (read from the four
    mode slots at ``modes_p``, so every model's buffer serves), until the end or
    until CVode returns anything but success (root, stop time or failure). Returns the flag and
    leaves the next k in ``k_io[0]`` and the time CVode stopped at in ``t_return[0]``."""
    t_out = carray(t_out_p, (n,))
    Y = carray(Y_p, (n, n_stored))
    direction = carray(direction_p, (n,))
    previous = carray(previous_p, (n,))
    switched = carray(switched_p, (n,))
    modes = carray(modes_p, (4,))  # the model's mode slots (layout.MODE_SLOTS), wherever its buffer has them
    y = carray(_nv_data(yv), (n_stored,))
    k = k_io[0]
    while k < n:
        flag = _cvode(mem, t_out[k], yv, t_return, CV_NORMAL)
        if flag != CV_SUCCESS:
            k_io[0] = k
            return flag
        for i in range(n_stored):
            Y[k, i] = y[i]
        direction[k] = modes[0]
        previous[k] = modes[1]
        switched[k] = modes[2]
        k += 1
    k_io[0] = k
    return CV_SUCCESS


@cfunc(signals_signature, cache=True)
def signals(n, t_p, Y_p, n_stored, P_p, direction_p, previous_p, switched_p, scratch_p, out_p):
    """Evaluate the model at each of the ``n`` stored samples with the valve mode that was in
    force there, writing the derived signals (layout.SIGNALS) row by row into ``out``.
    ``scratch`` holds SIGNALS_SCRATCH doubles (no allocation here)."""
    t = carray(t_p, (n,))
    Y = carray(Y_p, (n, n_stored))
    P = carray(P_p, (L.N_PARAMS,))
    direction = carray(direction_p, (n,))
    previous = carray(previous_p, (n,))
    switched = carray(switched_p, (n,))
    scratch = carray(scratch_p, (SIGNALS_SCRATCH,))
    out = carray(out_p, (n, L.N_SIGNALS))
    Pk = scratch[:L.N_PARAMS]
    dy = scratch[L.N_PARAMS:L.N_PARAMS + L.N_STATES]
    qd = scratch[L.N_PARAMS + L.N_STATES:]
    for i in range(L.N_PARAMS):
        Pk[i] = P[i]
    for k in range(n):
        Pk[L.K_MODE_DIRECTION] = direction[k]
        Pk[L.K_MODE_PREVIOUS] = previous[k]
        Pk[L.K_MODE_SWITCH_TIME] = switched[k]
        evaluate(t[k], Y[k], Pk, dy, qd, out[k])
