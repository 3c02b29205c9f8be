"""The structured Newton solver's compiled parts (numba ``cfunc``s and helpers, cached on disk):
a SUNDIALS linear solver (``gettype``, ``setup``, ``solve``) for CVODE's block lower-triangular
Newton matrix, and the steps of each model's linear-system function (``linsys``, in
:mod:`alpc.solver.callbacks` and :mod:`alpc.solver.vehicle_jacobian`), which computes the
states' columns of the Jacobian by CVODE's own difference quotients, a colour of columns at a
time, and forms the matrix.

The algebra and the layout of the numbers: :mod:`alpc.solver.newton_layout`. Import only after
:func:`alpc.solver.sundials.libraries` has loaded SUNDIALS (the helpers call it by symbol name).
"""
import math

import numpy as np
from numba import carray, cfunc, njit, types

from alpc.solver import sundials as _sundials
from alpc.solver.sundials import CV_SUCCESS
from alpc.solver.newton_layout import (FIRST_INTERVAL, H_CHANGED, H_COLORS, H_EVALS, H_FULL, H_FULL_EVALS,
                                       H_INTERVAL, H_MEM, H_MISSED, H_N, H_NC, H_QNNZ, H_STEP, H_UNTIL_FULL, HEADER,
                                       MAX_INTERVAL)
from alpc.solver.startup import cached_loads

_sundials.libraries()  # must precede the definitions: they link SUNDIALS symbols by name
cached_loads.install()

_UROUND = np.finfo(np.float64).eps  # CVODE's unit roundoff (double precision)
_SRUR = math.sqrt(_UROUND)
_MIN_INC_MULT = 1000.0  # cvode_ls.c, cvLsDenseDQJac
SUNLINEARSOLVER_DIRECT = 0
SUNLS_LUFACT_FAIL = 808  # a singular block: recoverable, CVODE retries with a smaller step

_dense_data = types.ExternalFunction("SUNDenseMatrix_Data", types.voidptr(types.voidptr))
_error_weights = types.ExternalFunction("CVodeGetErrWeights", types.intc(types.int64, types.voidptr))
_current_step = types.ExternalFunction("CVodeGetCurrentStep", types.intc(types.int64, types.int64))
_nv_data = types.ExternalFunction("N_VGetArrayPointer", types.CPointer(types.double)(types.voidptr))

# CVLsLinSysFn: (t, y, fy, M, jok, *jcur, gamma, user_data, tmp1, tmp2, tmp3) -> int
linsys_signature = types.intc(types.double, types.voidptr, types.voidptr, types.voidptr, types.intc,
                              types.CPointer(types.intc), types.double, types.voidptr, types.voidptr,
                              types.voidptr, types.voidptr)
_gettype_sig = types.intc(types.voidptr)
_setup_sig = types.intc(types.voidptr, types.voidptr)
_solve_sig = types.intc(types.voidptr, types.voidptr, types.voidptr, types.voidptr, types.double)


@njit(cache=True)
def _jacobian(n, nc):
    return HEADER + n * nc


@njit(cache=True)
def _pattern(n, nc):
    return HEADER + 2 * n * nc


@njit(cache=True)
def _pivots(n, nc):
    return HEADER + 3 * n * nc


@njit(cache=True)
def _increments(n, nc):
    return HEADER + 3 * n * nc + nc


@njit(cache=True)
def _colors(n, nc):
    return HEADER + 3 * n * nc + 2 * nc


@njit(cache=True)
def _saved(n, nc):
    return HEADER + 3 * n * nc + 3 * nc


@njit(cache=True)
def _nonzeros(n, nc):
    return HEADER + 3 * n * nc + 4 * nc


@njit(cache=True)
def size(n, nc):
    """Doubles of the workspace (newton_layout.offsets(n, nc)["size"])."""
    return HEADER + 3 * n * nc + 4 * nc + 2 * (n - nc) * nc


@njit(cache=True)
def workspace(matrix):
    """The block of doubles behind the solver's dense matrix, and its n and n_s."""
    data = _dense_data(matrix)
    head = carray(data, (HEADER,), dtype=np.float64)
    n, nc = int(head[H_N]), int(head[H_NC])
    return carray(data, (size(n, nc),), dtype=np.float64), n, nc


@njit(cache=True)
def begin_jacobian(ws, n, nc, y, fy, weights_vector):
    """Start a Jacobian: CVODE's difference-quotient increments for the states' columns
    (cvLsDenseDQJac: the same error weights, step, norm and formula, so each column is the one
    CVODE computes), and whether this evaluation goes column by column (the first, and then every
    H_INTERVAL-th) or by colours. Returns CVODE's flag for reading its weights and step."""
    mem = ws[H_MEM:H_MEM + 1].view(np.int64)[0]
    flag = _error_weights(mem, weights_vector)
    if flag != CV_SUCCESS:
        return flag
    flag = _current_step(mem, ws[H_STEP:].ctypes.data)
    if flag != CV_SUCCESS:
        return flag
    ewt = carray(_nv_data(weights_vector), (n,))
    total = 0.0
    for i in range(n):  # N_VWrmsNorm, in its order
        product = fy[i] * ewt[i]
        total += product * product
    fnorm = math.sqrt(total / n)
    min_inc = _MIN_INC_MULT * abs(ws[H_STEP]) * _UROUND * float(n) * fnorm if fnorm != 0.0 else 1.0
    inc = _increments(n, nc)
    for j in range(nc):
        ws[inc + j] = max(_SRUR * abs(y[j]), min_inc / ewt[j])
    ws[H_MISSED] = 0.0
    ws[H_CHANGED] = 0.0
    ws[H_FULL] = 1.0 if ws[H_COLORS] == 0.0 or ws[H_UNTIL_FULL] <= 0.0 else 0.0
    return 0


@njit(cache=True)
def passes(ws):
    """Right-hand sides this Jacobian takes: one per column, or one per colour."""
    return int(ws[H_NC]) if ws[H_FULL] > 0.0 else int(ws[H_COLORS])


@njit(cache=True)
def _in_pass(ws, n, nc, j, k):
    if ws[H_FULL] > 0.0:
        return j == k
    return int(ws[_colors(n, nc) + j]) == k


@njit(cache=True)
def perturb(ws, n, nc, y, k):
    """Add their increments to the states of pass k (one column, or a colour's columns)."""
    inc, saved = _increments(n, nc), _saved(n, nc)
    for j in range(nc):
        if _in_pass(ws, n, nc, j, k):
            ws[saved + j] = y[j]
            y[j] += ws[inc + j]


@njit(cache=True)
def restore(ws, n, nc, y, k):
    saved = _saved(n, nc)
    for j in range(nc):
        if _in_pass(ws, n, nc, j, k):
            y[j] = ws[saved + j]


@njit(cache=True)
def store(ws, n, nc, k, f_perturbed, fy):
    """The columns of pass k, (f(y + inc e_j) - f(y)) / inc as CVODE writes them, in every row
    (the states' and the integrals'). Column by column, every change is kept and marks the
    sparsity; by colours, each row's change belongs to the one column of the colour that reaches
    it, and a change in a row that no column of the colour is known to reach marks the
    evaluation as missed (to be done again column by column)."""
    ws[H_EVALS] += 1.0
    jac, pattern, inc = _jacobian(n, nc), _pattern(n, nc), _increments(n, nc)
    if ws[H_FULL] > 0.0:
        inc_inv = 1.0 / ws[inc + k]
        for i in range(n):
            value = inc_inv * (f_perturbed[i] - fy[i])
            ws[jac + k * n + i] = value
            if value != 0.0 and ws[pattern + k * n + i] == 0.0:
                ws[pattern + k * n + i] = 1.0
                ws[H_CHANGED] = 1.0
        return
    colors = _colors(n, nc)
    for i in range(n):
        owner = -1
        for j in range(nc):
            if int(ws[colors + j]) == k:
                if ws[pattern + j * n + i] > 0.0:
                    owner = j
                ws[jac + j * n + i] = 0.0
        if owner >= 0:
            ws[jac + owner * n + i] = (1.0 / ws[inc + owner]) * (f_perturbed[i] - fy[i])
        elif f_perturbed[i] != fy[i]:
            ws[H_MISSED] = 1.0


@njit(cache=True)
def _recolor(ws, n, nc):
    """Greedy colouring of the columns: two columns share a colour only if no row is reached by
    both."""
    pattern, colors = _pattern(n, nc), _colors(n, nc)
    count = 0
    for j in range(nc):
        ws[colors + j] = -1.0
    for j in range(nc):
        color = 0
        while True:
            clash = False
            for other in range(j):
                if int(ws[colors + other]) == color:
                    for i in range(n):
                        if ws[pattern + j * n + i] > 0.0 and ws[pattern + other * n + i] > 0.0:
                            clash = True
                            break
                if clash:
                    break
            if not clash:
                break
            color += 1
        ws[colors + j] = color
        count = max(count, color + 1)
    ws[H_COLORS] = count
    nonzeros, found = _nonzeros(n, nc), 0  # the integrals' rows the solve has to update
    for j in range(nc):
        for i in range(nc, n):
            if ws[pattern + j * n + i] > 0.0:
                ws[nonzeros + 2 * found] = i
                ws[nonzeros + 2 * found + 1] = j
                found += 1
    ws[H_QNNZ] = found


@njit(cache=True)
def finish_jacobian(ws, n, nc):
    """After the passes: 1 if the evaluation must be done again column by column (a grouped one
    saw a change outside the known sparsity), else 0, with the schedule of complete evaluations
    updated (the interval doubles while complete evaluations find nothing new)."""
    if ws[H_FULL] > 0.0:
        ws[H_FULL_EVALS] += 1.0
        if ws[H_CHANGED] > 0.0 or ws[H_COLORS] == 0.0:
            _recolor(ws, n, nc)
            ws[H_INTERVAL] = FIRST_INTERVAL
        else:
            ws[H_INTERVAL] = min(2.0 * ws[H_INTERVAL], MAX_INTERVAL)
        ws[H_UNTIL_FULL] = ws[H_INTERVAL]
        return 0
    if ws[H_MISSED] > 0.0:
        ws[H_FULL] = 1.0
        return 1
    ws[H_UNTIL_FULL] -= 1.0
    return 0


@njit(cache=True)
def form_matrix(ws, n, nc, gamma):
    """The states' columns of M = I - gamma J from the saved J (as SUNMatScaleAddI forms them)."""
    c = -gamma
    jac = _jacobian(n, nc)
    for j in range(nc):
        for i in range(n):
            ws[HEADER + j * n + i] = ws[jac + j * n + i] * c
        ws[HEADER + j * n + j] += 1.0


@cfunc(_gettype_sig, cache=True)
def gettype(solver):
    return SUNLINEARSOLVER_DIRECT


@njit(cache=True, inline="always")
def _u(i):
    """An index known to be >= 0, as unsigned: numba then indexes without its negative-index check."""
    return np.uint64(i)


@cfunc(_setup_sig, cache=True)
def setup(solver, matrix):
    """LU factors of M's states' block in place (partial pivoting, as SUNDlsMat_denseGETRF); the
    integrals' rows below it keep -gamma J_qs. (Columns are taken as views and indexed by range
    variables, so that the compiled loops carry no negative-index checks.)"""
    ws, n, nc = workspace(matrix)
    m = ws[HEADER:HEADER + n * nc]
    piv = ws[_pivots(n, nc):_pivots(n, nc) + nc]
    for k in range(nc):
        col_k = m[k * n:k * n + nc]
        pivot = k
        for i in range(k + 1, nc):
            if abs(col_k[_u(i)]) > abs(col_k[_u(pivot)]):
                pivot = i
        piv[k] = pivot
        if col_k[pivot] == 0.0:
            return SUNLS_LUFACT_FAIL
        if pivot != k:
            for c in range(nc):
                col = m[c * n:c * n + nc]
                temp = col[pivot]
                col[pivot] = col[k]
                col[k] = temp
        mult = 1.0 / col_k[k]
        for i in range(k + 1, nc):
            col_k[_u(i)] *= mult
        for c in range(k + 1, nc):
            col = m[c * n:c * n + nc]
            a_kj = col[k]
            if a_kj != 0.0:
                for i in range(k + 1, nc):
                    col[_u(i)] -= a_kj * col_k[_u(i)]
    return 0


@cfunc(_solve_sig, cache=True)
def solve(solver, matrix, x_vector, b_vector, tolerance):
    """x = M^-1 b: the states by the LU factors (as SUNDlsMat_denseGETRS), then the integrals,
    x_q = b_q - M_qs x_s over M_qs's known non-zeros (outside them J's entries are exact zeros:
    a colour's evaluation stores only known ones, a complete one updates the sparsity and the
    list before the matrix is formed)."""
    ws, n, nc = workspace(matrix)
    x = carray(_nv_data(x_vector), (n,))
    b = carray(_nv_data(b_vector), (n,))
    for i in range(n):
        x[i] = b[i]
    m = ws[HEADER:HEADER + n * nc]
    piv = ws[_pivots(n, nc):_pivots(n, nc) + nc]
    for k in range(nc):
        p = int(piv[k])
        if p != k:
            temp = x[k]
            x[k] = x[p]
            x[p] = temp
    for k in range(nc - 1):
        col = m[k * n:k * n + nc]
        xk = x[k]
        for i in range(k + 1, nc):
            x[_u(i)] -= col[_u(i)] * xk
    for kk in range(nc):
        k = nc - 1 - kk
        col = m[k * n:k * n + nc]
        x[k] /= col[k]
        xk = x[k]
        for i in range(k):
            x[i] -= col[i] * xk
    nonzeros = ws[_nonzeros(n, nc):_nonzeros(n, nc) + 2 * int(ws[H_QNNZ])]
    for e in range(int(ws[H_QNNZ])):
        i = int(nonzeros[2 * e])
        j = int(nonzeros[2 * e + 1])
        x[_u(i)] -= m[_u(j * n + i)] * x[_u(j)]
    return 0
