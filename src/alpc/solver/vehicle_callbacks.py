"""The composed car model (``model.vehicle_system``) as C callbacks for CVODE, like
``callbacks`` does for the convertor. The buffer's length depends on the drive cycle, whose
sample count sits in the parameter slot ``K_N_CYCLE``, followed by the mean-value convertor's map
(``K_N_MAP`` numbers, none for the detailed convertor)."""
import numpy as np
from numba import carray, cfunc, njit

from alpc.model import vehicle_layout as V
from alpc.model.vehicle_system import evaluate_vehicle, switch_function_vehicle
from alpc.solver import callbacks as _callbacks  # loads SUNDIALS first; shares the signatures

N_INTEGRATED = V.N_INTEGRATED


@njit(cache=True)
def whole_buffer(user_data):
    """The car's buffer behind CVODE's user data: parameters, signals, the drive cycle's arrays
    and the mean-value convertor's map, as long as the cycle's sample count in ``K_N_CYCLE`` and
    the map's length in ``K_N_MAP`` say."""
    head = carray(user_data, (V.N_PARAMS,), dtype=np.float64)
    return carray(user_data, (V.CYCLE_OFFSET + V.CYCLE_ARRAYS * int(head[V.K_N_CYCLE]) + int(head[V.K_N_MAP]),),
                  dtype=np.float64)


@cfunc(_callbacks.rhs_signature, cache=True)
def rhs(t, y, ydot, user_data):
    buf = whole_buffer(user_data)
    dy = carray(_callbacks.nv_data(ydot), (N_INTEGRATED,))
    return evaluate_vehicle(t, carray(_callbacks.nv_data(y), (N_INTEGRATED,)), buf, dy[:V.N_STATES],
                            dy[V.N_STATES:])


@cfunc(_callbacks.root_signature, cache=True)
def root(t, y, gout, user_data):
    buf = carray(user_data, (V.N_PARAMS,), dtype=np.float64)
    gout[0] = switch_function_vehicle(carray(_callbacks.nv_data(y), (N_INTEGRATED,)), buf)
    return 0
