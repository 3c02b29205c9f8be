"""The compiled model as C callbacks for CVODE (numba ``cfunc``, cached on disk).

Import only after :func:`alpc._sundials.libraries` has loaded SUNDIALS, because the callbacks
call ``N_VGetArrayPointer`` by symbol name. CVODE's ``user_data`` points at one float buffer:
the packed parameters (with the valve mode slots), then scratch space for the signals, so no
callback allocates.
"""
import numpy as np
from numba import carray, cfunc, types

from alpc import _sundials
from alpc.model import layout as L
from alpc.model.system import evaluate, switch_function

_sundials.libraries()  # must precede the cfunc definitions: they link N_VGetArrayPointer

# CVODE (unlike CVODES) has no separate quadratures: the running integrals ride along as extra
# states that nothing depends on, so they cost a few Jacobian columns and no accuracy.
N_INTEGRATED = L.N_STATES + L.N_QUAD
N_BUFFER = L.N_PARAMS + L.N_SIGNALS

_nv_data = types.ExternalFunction("N_VGetArrayPointer", types.CPointer(types.double)(types.voidptr))
_rhs_sig = types.intc(types.double, types.voidptr, types.voidptr, types.voidptr)
_root_sig = types.intc(types.double, types.voidptr, types.CPointer(types.double), types.voidptr)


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
