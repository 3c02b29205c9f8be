"""The car's linear-system function for the structured Newton solver (:mod:`alpc.solver.structured`),
like ``callbacks.linsys`` does it for the convertor: the states' Jacobian columns by CVODE's own
difference quotients over the car's compiled right-hand side (``model.vehicle_system``,
unchanged), then the states' columns of M = I - gamma J."""
from numba import carray, cfunc

from alpc.model import vehicle_layout as V
from alpc.model.vehicle_system import evaluate_vehicle
from alpc.solver import callbacks as _callbacks  # loads SUNDIALS first; shares the linear solver
from alpc.solver import structured, vehicle_callbacks
from alpc.solver.sundials import CV_SUCCESS

N_INTEGRATED = V.N_INTEGRATED


@cfunc(structured.linsys_signature, cache=True)
def linsys(t, y, fy, matrix, jok, jcur, gamma, user_data, tmp1, tmp2, tmp3):
    ws, n, nc = structured.workspace(matrix)
    if jok == 0:
        buf = vehicle_callbacks.whole_buffer(user_data)  # the cycle's arrays too (grade included)
        yd = carray(_callbacks.nv_data(y), (N_INTEGRATED,))
        fd = carray(_callbacks.nv_data(fy), (N_INTEGRATED,))
        ft = carray(_callbacks.nv_data(tmp1), (N_INTEGRATED,))
        flag = structured.begin_jacobian(ws, n, nc, yd, fd, tmp2)
        if flag != CV_SUCCESS:
            return -1
        again = 1
        while again:
            for k in range(structured.passes(ws)):
                structured.perturb(ws, n, nc, yd, k)
                flag = evaluate_vehicle(t, yd, buf, ft[:V.N_STATES], ft[V.N_STATES:])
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


def newton() -> tuple[int, int, int, int]:
    """The addresses CVODE takes: this linsys and the shared linear solver."""
    return (linsys.address, _callbacks.lsetup.address, _callbacks.lsolve.address, _callbacks.lgettype.address)
