"""The compiled model as C callbacks for CVODE (numba ``cfunc``, cached on disk).

Import only after :func:`alpc.solver.sundials.libraries` has loaded SUNDIALS, because the callbacks
call ``N_VGetArrayPointer`` by symbol name. CVODE's ``user_data`` points at one float buffer:
the packed parameters (with the valve mode slots), then scratch space for the signals, so no
callback allocates.
"""
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic

from alpc.solver import cached_loads
from alpc.solver import sundials as _sundials
from alpc.solver.sundials import CV_NORMAL, CV_SUCCESS
from alpc.model import layout as L
from alpc.model.system import evaluate, switch_function

_sundials.libraries()  # must precede the cfunc definitions: they link N_VGetArrayPointer
cached_loads.install()  # so do the cache loads: these cfuncs load at definition (0.5 s less start-up)

# CVODE (unlike CVODES) has no separate quadratures: the running integrals ride along as extra
# states that nothing depends on, so they cost a few Jacobian columns and no accuracy.
N_INTEGRATED = L.N_STATES + L.N_QUAD
N_BUFFER = L.N_PARAMS + L.N_SIGNALS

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


# --- the output loop, compiled too: Python is crossed only at valve events -----------------
@intrinsic
def _voidptr(typingctx, address):
    """An integer address as a void pointer."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.IntType(8).as_pointer())
    return types.voidptr(types.uintp), codegen


@intrinsic
def _doubleptr(typingctx, address):
    """An integer address as a pointer to double."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())
    return types.CPointer(types.double)(types.uintp), codegen


_cvode = types.ExternalFunction(
    "CVode", types.intc(types.voidptr, types.double, types.voidptr, types.CPointer(types.double), types.intc))


@njit(cache=True)
def advance(mem_address, y_address, t_return, t_out, k, Y, direction, previous, switched, P):
    """Call CVode for the output times t_out[k:], storing states and valve modes, until the end
    or until CVode returns anything but success (root, stop time or failure).
    Returns (flag, next k); the time CVode stopped at is left in t_return[0]. The number of
    states stored is Y's width, so a composed model with more states uses the same loop."""
    mem = _voidptr(mem_address)
    yv = _voidptr(y_address)
    n_states = Y.shape[1]
    y = carray(_nv_data(yv), (n_states,))
    tp = _doubleptr(t_return.ctypes.data)
    n = t_out.shape[0]
    while k < n:
        flag = _cvode(mem, t_out[k], yv, tp, CV_NORMAL)
        if flag != CV_SUCCESS:
            return flag, k
        for i in range(n_states):
            Y[k, i] = y[i]
        direction[k] = P[L.K_MODE_DIRECTION]
        previous[k] = P[L.K_MODE_PREVIOUS]
        switched[k] = P[L.K_MODE_SWITCH_TIME]
        k += 1
    return CV_SUCCESS, k
