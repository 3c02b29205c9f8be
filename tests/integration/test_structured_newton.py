"""The structured Newton solver (alpc.solver.structured, docs/solver.md#the-newton-iteration):
its premise (nothing depends on the running integrals), its linear algebra and its colour-grouped
Jacobian against plain numpy, and its answers against CVODE's own dense solver (ALPC_NEWTON=dense)."""
import ctypes
import math

import numpy as np
import pytest

from alpc import DriveScenario
from alpc.model import layout as L
from alpc.model import vehicle_layout as V
from alpc.models.car import CAR
from alpc.models.convertor import CONVERTOR, pack_buffer
from alpc.parameters import load_parameter_set
from alpc.parameters.cycles import DriveCycle, load_cycle
from alpc.simulation import simulate
from alpc.solver import integrate, newton_layout as NL, sundials

#: summary numbers of the two solvers agree within the integration's error (as in
#: tests/integration/test_baseline.py): 100 times the scenario's rtol relative (1e-4 for the
#: convertor, 1e-3 for the car), the near-zero residuals absolutely (in their summary unit: kJ,
#: %); the friction brakes' work is one: with regeneration they take about 1 % of the braking
#: (0.11 kJ of 145 kJ at the wheels; measured 1.5e-4 kJ apart, 1e-6 of the wheel work)
RTOL_FACTOR = 100
EXTREME_REL = 1e-3  # a sampled signal's minimum or maximum sits at a transient
RESIDUALS = {"wheel_balance_error": 1e-4, "supply_line_storage_loss": 0.03, "supply_line_storage_loss_per_distance": 0.02,
             "kinetic_energy_change": 1e-4, "energy_rating": 3e-3, "inertial_work_rating": 3e-3, "distance_rating": 3e-3, "brake_work": 1e-3}


def _short_drive():
    cycle = load_cycle("wltc-class1")
    keep = cycle.time <= 200.0
    return DriveScenario(DriveCycle("first-200s", cycle.time[keep], cycle.speed[keep]))


def test_nothing_depends_on_the_integrals():
    """Oracle: the solver's premise (newton_layout): every derivative, of the states and of the
    integrals, is the same bit for bit when any integral changes, at states of a convertor run
    and of a drive (every valve mode)."""
    from alpc.model.system import evaluate
    from alpc.model.vehicle_system import evaluate_vehicle

    pset = load_parameter_set("paper")
    buffer = pack_buffer(pset)
    out = integrate(CONVERTOR.system, buffer, CONVERTOR.initial_state(pset, None), np.linspace(0.0, 6.0, 61))
    P = buffer[:L.N_PARAMS].copy()
    for k in range(0, 61, 6):
        P[L.K_MODE_DIRECTION], P[L.K_MODE_PREVIOUS], P[L.K_MODE_SWITCH_TIME] = (
            out.direction[k], out.previous_direction[k], out.switch_time[k])
        y = np.concatenate([out.y[k, :L.N_STATES], np.linspace(0.1, 2.0, L.N_QUAD)])
        base = np.zeros(L.N_STATES + L.N_QUAD)
        evaluate(out.t[k], y, P, base[:L.N_STATES], base[L.N_STATES:], np.zeros(L.N_SIGNALS))
        for q in range(L.N_STATES, len(y)):
            z = y.copy()
            z[q] = 10.0 * z[q] + 1.0
            moved = np.zeros_like(base)
            evaluate(out.t[k], z, P, moved[:L.N_STATES], moved[L.N_STATES:], np.zeros(L.N_SIGNALS))
            assert np.array_equal(moved, base), f"the convertor's derivatives depend on integral {q}"

    car_pset, scenario = load_parameter_set("city-car"), _short_drive()
    B = CAR.pack(car_pset, scenario)
    t_out = np.linspace(0.0, 200.0, 31)
    drive = integrate(CAR.system, B, CAR.initial_state(car_pset, scenario), t_out, rtol=scenario.rtol, max_steps=10**7)
    for k in range(0, 31, 3):
        Bk = B.copy()
        Bk[L.K_MODE_DIRECTION], Bk[L.K_MODE_PREVIOUS], Bk[L.K_MODE_SWITCH_TIME] = (
            drive.direction[k], drive.previous_direction[k], drive.switch_time[k])
        y = drive.y[k, :V.N_INTEGRATED].copy()
        base = np.zeros(V.N_INTEGRATED)
        evaluate_vehicle(t_out[k], y, Bk, base[:V.N_STATES], base[V.N_STATES:])
        for q in range(V.N_STATES, V.N_INTEGRATED):
            z = y.copy()
            z[q] = 10.0 * z[q] + 1.0
            moved = np.zeros_like(base)
            evaluate_vehicle(t_out[k], z, Bk, moved[:V.N_STATES], moved[V.N_STATES:])
            assert np.array_equal(moved, base), f"the car's derivatives depend on integral {q}"


@pytest.mark.parametrize("fidelity", ["detailed", "mean_value"])
def test_the_cars_right_hand_side_is_a_function_of_the_state_alone(fidelity):
    """Oracle: the premise of the difference quotients and of their colouring (docs/solver.md;
    docs/theory/numerics.md, pitfall 7): at a state of a drive, the derivatives are the same to the
    last bit whatever the buffer evaluated before (here: every other sampled state of the drive,
    whose regulator outlet temperatures differ by kelvins). With the regulator's iteration started
    from the previous answer they differed in the last bits, and the car's 21 columns took 21
    colours; with the mean-value convertor they now take at most 12."""
    from alpc.model.vehicle_system import evaluate_vehicle

    pset = load_parameter_set("city-car").with_values({"convertor.fidelity": fidelity}, origin="test")
    scenario = _short_drive()
    B = CAR.pack(pset, scenario)
    t_out = np.linspace(0.0, 200.0, 21)
    drive = integrate(CAR.system, B, CAR.initial_state(pset, scenario), t_out, rtol=scenario.rtol, max_steps=10**7)
    Y = drive.y[:, :V.N_INTEGRATED]
    first, again = np.zeros(V.N_INTEGRATED), np.zeros(V.N_INTEGRATED)
    for k in range(len(t_out)):
        fresh = B.copy()
        evaluate_vehicle(t_out[k], Y[k].copy(), fresh, first[:V.N_STATES], first[V.N_STATES:])
        for j in range(len(t_out)):  # a used buffer: another state evaluated last
            evaluate_vehicle(t_out[j], Y[j].copy(), B, again[:V.N_STATES], again[V.N_STATES:])
            evaluate_vehicle(t_out[k], Y[k].copy(), B, again[:V.N_STATES], again[V.N_STATES:])
            assert np.array_equal(again, first), (t_out[k], t_out[j])
    if fidelity == "mean_value":
        from alpc.solver.integrate import Integrator

        solver = Integrator(CAR.system, CAR.pack(pset, scenario), CAR.initial_state(pset, scenario), 0.0,
                            rtol=scenario.rtol, max_steps=10**7)
        try:
            rows = len(t_out) - 1
            solver.advance(t_out[1:], np.empty((rows, CAR.system.n_stored)), np.empty(rows), np.empty(rows),
                           np.empty(rows))
            workspace = solver.solver.workspace
            assert 0 < workspace[NL.H_COLORS] <= 12 < workspace[NL.H_NC], workspace[NL.H_COLORS]
        finally:
            solver.close()


def test_linear_solver_table_is_read_off_the_library():
    """Oracle: SUNDIALS' declaration of the linear-solver operations (gettype first, then ...,
    setup, solve, ..., free last), whatever word of the object points to the table."""
    slots = sundials.linear_solver_slots()
    assert slots["gettype"] == 0
    assert slots["gettype"] < slots["setup"] < slots["solve"] < slots["free"]
    assert slots["solve"] == slots["setup"] + 1
    assert slots["ops"] in (1, 2)


def _workspace(n, nc):
    """A workspace as the solver makes it: a SUNDIALS dense matrix's data, seen by numpy."""
    libs = sundials.libraries()
    ctx = ctypes.c_void_p()
    assert libs["core"].SUNContext_Create(sundials.SUN_COMM_NULL, ctypes.byref(ctx)) == 0
    A = libs["sunmatrixdense"].SUNDenseMatrix(n, NL.columns(n, nc), ctx)
    ws = np.ctypeslib.as_array(libs["sunmatrixdense"].SUNDenseMatrix_Data(A), (n * NL.columns(n, nc),))
    ws[:] = 0.0
    ws[NL.H_N], ws[NL.H_NC], ws[NL.H_INTERVAL] = n, nc, NL.FIRST_INTERVAL
    return libs, ctx, A, ws


def test_setup_and_solve_against_numpy():
    """Oracle: numpy's LAPACK solve of M x = b with M = I - gamma J, J's integrals' columns zero
    (newton_layout); 1e-12 relative. The compiled layout matches newton_layout's."""
    from alpc.solver import callbacks, structured

    n, nc, gamma = 9, 6, 0.37
    assert structured.size(n, nc) == NL.offsets(n, nc)["size"]
    libs, ctx, A, ws = _workspace(n, nc)
    rng = np.random.default_rng(19)
    J = np.zeros((n, n))
    J[:, :nc] = rng.normal(size=(n, nc)) * 3.0  # the integrals' columns are zero
    o = NL.offsets(n, nc)
    ws[o["jacobian"]:o["jacobian"] + n * nc] = J[:, :nc].T.ravel()  # column-major
    ws[o["pattern"]:o["pattern"] + n * nc] = (J[:, :nc] != 0.0).T.ravel()  # as a complete evaluation leaves it
    structured._recolor(ws, n, nc)  # ... with the list of the integrals' non-zeros the solve uses
    structured.form_matrix(ws, n, nc, gamma)
    setup = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)(callbacks.lsetup.address)
    solve = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                             ctypes.c_double)(callbacks.lsolve.address)
    nv = libs["nvecserial"]
    x, b = nv.N_VNew_Serial(n, ctx), nv.N_VNew_Serial(n, ctx)
    try:
        assert setup(None, A) == 0
        rhs = rng.normal(size=n)
        np.ctypeslib.as_array(nv.N_VGetArrayPointer(b), (n,))[:] = rhs
        assert solve(None, A, x, b, 0.0) == 0
        got = np.ctypeslib.as_array(nv.N_VGetArrayPointer(x), (n,)).copy()
        expected = np.linalg.solve(np.eye(n) - gamma * J, rhs)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12)
        ws[o["matrix"]:o["matrix"] + n * nc] = 0.0  # a singular block: recoverable for CVODE
        assert setup(None, A) > 0
    finally:
        nv.N_VDestroy(x)
        nv.N_VDestroy(b)
        libs["sunmatrixdense"].SUNMatDestroy(A)
        libs["core"].SUNContext_Free(ctypes.byref(ctx))


def _jacobian_passes(ws, n, nc, f, y):
    """The passes of a model's linsys (callbacks.linsys) over a Python right-hand side f."""
    from alpc.solver import structured

    fy = f(y)
    again = 1
    while again:
        for k in range(structured.passes(ws)):
            structured.perturb(ws, n, nc, y, k)
            value = f(y)
            structured.restore(ws, n, nc, y, k)
            structured.store(ws, n, nc, k, value, fy)
        again = structured.finish_jacobian(ws, n, nc)
    o = NL.offsets(n, nc)
    return ws[o["jacobian"]:o["jacobian"] + n * nc].reshape(nc, n).T.copy()


def test_colour_grouped_jacobian_is_the_column_by_column_one():
    """Oracle: the difference quotients of a linear right-hand side with a sparse matrix S (six
    states, two integrals) are S's states' columns (to rounding); the first evaluation goes
    column by column and learns the sparsity, the next ones take a colour of columns at a time
    (fewer evaluations) and give the same matrix; a non-zero that appears outside the learnt
    sparsity is caught and the evaluation done again."""
    n, nc = 8, 6
    S = np.zeros((n, n))
    for i, j in [(0, 0), (0, 3), (1, 1), (2, 2), (2, 0), (3, 4), (4, 1), (5, 5), (5, 2), (1, 4), (6, 0), (7, 5)]:
        S[i, j] = 1.0 + i + 2 * j
    libs, ctx, A, ws = _workspace(n, nc)
    o = NL.offsets(n, nc)
    S = S[:, :nc]
    try:
        y = np.concatenate([np.linspace(1.0, 2.0, nc), np.zeros(n - nc)])
        ws[o["increments"]:o["increments"] + nc] = 1e-3
        ws[NL.H_FULL] = 1.0
        first = _jacobian_passes(ws, n, nc, lambda v: S @ v[:nc], y)
        assert first == pytest.approx(S, rel=1e-8, abs=1e-9)
        assert 0 < ws[NL.H_COLORS] < nc  # the sparsity allows fewer passes than columns
        evaluations = ws[NL.H_EVALS]
        ws[NL.H_FULL] = 0.0
        grouped = _jacobian_passes(ws, n, nc, lambda v: S @ v[:nc], y)
        assert grouped == pytest.approx(S, rel=1e-8, abs=1e-9)
        assert ws[NL.H_EVALS] - evaluations == ws[NL.H_COLORS]
        S2 = S.copy()
        S2[3, 0] = 7.0  # a new dependence: column 0 now reaches row 3
        ws[NL.H_FULL], ws[NL.H_MISSED] = 0.0, 0.0
        again = _jacobian_passes(ws, n, nc, lambda v: S2 @ v[:nc], y)
        assert again == pytest.approx(S2, rel=1e-8, abs=1e-9)
    finally:
        libs["sunmatrixdense"].SUNMatDestroy(A)
        libs["core"].SUNContext_Free(ctypes.byref(ctx))


def _close(a, b, key, rtol):
    rel = max(EXTREME_REL if key.endswith(("_min", "_max")) else 0.0, RTOL_FACTOR * rtol)
    return math.isclose(a, b, rel_tol=rel, abs_tol=RESIDUALS.get(key, 1e-12))


@pytest.mark.parametrize("case", ["convertor", "car"])
def test_same_answers_as_cvodes_dense_solver(case, monkeypatch):
    """Oracle: CVODE's own dense Newton solver over every column (ALPC_NEWTON=dense) in the same
    tree. Every float of the summary within 100 rtol (the residuals absolutely); the structured solver
    evaluates at most 60 % of the dense one's Jacobian right-hand sides."""
    run = (lambda: simulate("paper", duration=30.0)) if case == "convertor" else \
        (lambda: simulate("city-car", _short_drive()))
    structured = run()
    monkeypatch.setenv("ALPC_NEWTON", "dense")
    dense = run()
    a, b = structured.summary(), dense.summary()
    rtol = structured.scenario.rtol
    compared = 0
    for key, value in b.items():
        if isinstance(value, float) and math.isfinite(value):
            assert _close(a[key], value, key, rtol), f"{key}: dense {value!r}, structured {a[key]!r}"
            compared += 1
        elif isinstance(value, list) and value and isinstance(value[0], float):
            assert all(_close(x, y, key, rtol) for x, y in zip(a[key], value)), f"{key}: {value!r} {a[key]!r}"
            compared += 1
    assert compared > 10
    assert len(structured.reversal_times) == len(dense.reversal_times)
    used, before = structured.statistics, dense.statistics
    assert used["jacobian_rhs_evaluations"] <= 0.6 * before["jacobian_rhs_evaluations"]
