"""The solver: CVODE (variable-order BDF, dense Newton) with the valve's mode/event loop.

Hybrid behaviour follows docs/theory/numerics.md#discontinuities-and-events: the valve trigger is a root of ``switch_function``
(direction: rising), the dead time is a stop time, and each reversal changes the mode slots
in the parameter buffer and restarts the integrator (``CVodeReInit``), because the right-hand
side jumps there. Between events the problem is smooth.

Failures raise :class:`~alpc.errors.SolverError` with the time, the valve mode and advice;
no partial result is returned.
"""
from __future__ import annotations

import ctypes
import time as _time
from dataclasses import dataclass, field

import numpy as np

from alpc.solver.sundials import (CV_BDF, CV_ROOT_RETURN, CV_SUCCESS, CV_TSTOP_RETURN, SUN_COMM_NULL,
                                  SUN_SUCCESS, flag_text)
from alpc.errors import SolverError
from alpc.model import layout as L

_STAT_NAMES = {
    "steps": "CVodeGetNumSteps", "rhs_evaluations": "CVodeGetNumRhsEvals",
    "jacobian_rhs_evaluations": "CVodeGetNumLinRhsEvals", "jacobian_evaluations": "CVodeGetNumJacEvals",
    "linear_solver_setups": "CVodeGetNumLinSolvSetups", "error_test_failures": "CVodeGetNumErrTestFails",
    "nonlinear_convergence_failures": "CVodeGetNumNonlinSolvConvFails", "root_evaluations": "CVodeGetNumGEvals",
}

TOLERANCE_ADVICE = "give positive, finite tolerances (scenario rtol and atol, e.g. 1e-6)"
ADVICE = ("try a tighter tolerance (--rtol 1e-7), a larger friction.regularisation_velocity or "
          "check_valve.laminar_pressure, or check that the parameters are physical")


@dataclass
class SolverOutput:
    """Raw integration output: states at the output times and the valve history."""

    t: np.ndarray                     # [s] output times
    y: np.ndarray                     # states, shape (len(t), N_STATES), SI
    direction: np.ndarray             # valve direction in force at each output time (+1/-1)
    previous_direction: np.ndarray    # direction before the last reversal (for the transition)
    switch_time: np.ndarray           # time of the last reversal at each output time [s]
    trigger_times: list = field(default_factory=list)    # end-of-stroke triggers [s]
    reversal_times: list = field(default_factory=list)   # valve reversals (trigger + dead time) [s]
    reversal_quadratures: list = field(default_factory=list)  # quadratures at each reversal
    quadratures: np.ndarray = None    # final quadratures (layout.QUADRATURES)
    statistics: dict = field(default_factory=dict)


def _modes_text(P) -> str:
    d = P[L.K_MODE_DIRECTION]
    path = "supply->chamber 1, chamber 2->exhaust" if d > 0 else "supply->chamber 2, chamber 1->exhaust"
    pending = ", reversal pending" if P[L.K_MODE_PENDING] > 0.5 else ""
    return f"valve direction {int(d):+d} ({path}{pending})"


class _Cvode:
    """One CVODE instance over a given buffer; frees its C memory on close."""

    def __init__(self, y0, buffer, rtol, atol, max_steps, first_step):
        from alpc.solver import callbacks as _callbacks
        from alpc.solver import sundials as _sundials

        self.libs = libs = _sundials.libraries()
        self.cv = libs["cvode"]
        self.nv = libs["nvecserial"]
        self.ctx = ctypes.c_void_p()
        if libs["core"].SUNContext_Create(SUN_COMM_NULL, ctypes.byref(self.ctx)) != SUN_SUCCESS:
            raise SolverError("SUNDIALS could not create its context; reinstall with 'pip install scikit-sundae'")
        libs["core"].SUNContext_ClearErrHandlers(self.ctx)  # our own messages replace its stderr output
        self.buffer = buffer
        n = _callbacks.N_INTEGRATED
        self.y = self.nv.N_VNew_Serial(n, self.ctx)
        self.atol = self.nv.N_VNew_Serial(n, self.ctx)
        full = np.ctypeslib.as_array(self.nv.N_VGetArrayPointer(self.y), (n,))
        self.y_view, self.q_view = full[:L.N_STATES], full[L.N_STATES:]
        np.ctypeslib.as_array(self.nv.N_VGetArrayPointer(self.atol), (n,))[:] = atol
        self.y_view[:] = y0
        self.q_view[:] = 0.0
        self.mem = ctypes.c_void_p(self.cv.CVodeCreate(CV_BDF, self.ctx))
        self.A = libs["sunmatrixdense"].SUNDenseMatrix(n, n, self.ctx)
        self.LS = libs["sunlinsoldense"].SUNLinSol_Dense(self.y, self.A, self.ctx)
        self.first_step = first_step
        cv, mem = self.cv, self.mem
        direction = (ctypes.c_int * 1)(1)  # the trigger counts only when rising through zero
        checks = [
            ("CVodeInit", cv.CVodeInit(mem, _callbacks.rhs.address, 0.0, self.y)),
            ("CVodeSVtolerances", cv.CVodeSVtolerances(mem, rtol, self.atol)),
            ("CVodeSetLinearSolver", cv.CVodeSetLinearSolver(mem, self.LS, self.A)),
            ("CVodeSetUserData", cv.CVodeSetUserData(mem, buffer.ctypes.data)),
            ("CVodeSetMaxNumSteps", cv.CVodeSetMaxNumSteps(mem, max_steps)),
            ("CVodeSetInitStep", cv.CVodeSetInitStep(mem, first_step)),
            ("CVodeRootInit", cv.CVodeRootInit(mem, 1, _callbacks.root.address)),
            ("CVodeSetRootDirection", cv.CVodeSetRootDirection(mem, direction)),
        ]
        cv.CVodeSetNoInactiveRootWarn(mem)
        failed = [(call, flag) for call, flag in checks if flag != CV_SUCCESS]
        if failed:
            self.close()
            call, flag = failed[0]
            # CVodeSetLinearSolver returns CVLS codes, which reuse CVODE's numbers for other meanings
            what = f"flag {flag}" if call == "CVodeSetLinearSolver" else flag_text(flag)
            advice = TOLERANCE_ADVICE if call == "CVodeSVtolerances" else ADVICE
            raise SolverError(f"solver set-up failed at t = 0 s with {_modes_text(buffer)}: {call} failed: "
                              f"{what} (rtol = {rtol:g}, atol from {float(np.min(atol)):g} to "
                              f"{float(np.max(atol)):g}); {advice}")
        self.totals = dict.fromkeys(_STAT_NAMES, 0)

    def collect_statistics(self):
        """Add CVODE's counters to the running totals (CVodeReInit resets them)."""
        value = ctypes.c_long()
        for key, fn in _STAT_NAMES.items():
            if getattr(self.cv, fn)(self.mem, ctypes.byref(value)) == CV_SUCCESS:
                self.totals[key] += value.value

    def restart(self, t):
        self.collect_statistics()
        flag = self.cv.CVodeReInit(self.mem, t, self.y)
        if flag != CV_SUCCESS:
            raise SolverError(f"solver restart failed at t = {t:.6g} s with {_modes_text(self.buffer)}: "
                              f"CVodeReInit returned {flag_text(flag)}; {ADVICE}")
        self.cv.CVodeSetInitStep(self.mem, self.first_step)

    def close(self):
        if getattr(self, "mem", None) is not None:
            self.cv.CVodeFree(ctypes.byref(self.mem))
            self.mem = None
        for attr in ("y", "atol"):
            if getattr(self, attr, None):
                self.nv.N_VDestroy(getattr(self, attr))
                setattr(self, attr, None)
        if getattr(self, "LS", None):
            self.libs["sunlinsoldense"].SUNLinSolFree(self.LS)
            self.LS = None
        if getattr(self, "A", None):
            self.libs["sunmatrixdense"].SUNMatDestroy(self.A)
            self.A = None
        if getattr(self, "ctx", None) is not None and self.ctx.value:
            self.libs["core"].SUNContext_Free(ctypes.byref(self.ctx))
            self.ctx = None


def integrate(packed_parameters: np.ndarray, y0: np.ndarray, t_out: np.ndarray, rtol: float = 1e-6,
              atol_scale: float = 1e-6, max_steps: int = 200_000, first_step: float = 1e-7) -> SolverOutput:
    """Integrate from t_out[0] = 0 to t_out[-1], returning the states at every t_out.

    ``atol_scale`` times each state's scale (layout.STATES) is its absolute tolerance, so one
    number means the same relative precision for pressures in Pa and positions in m.
    """
    from alpc.solver.callbacks import N_BUFFER

    buffer = np.zeros(N_BUFFER)
    buffer[:L.N_PARAMS] = packed_parameters
    P = buffer[:L.N_PARAMS]
    atol = np.array([atol_scale * s.scale for s in L.STATES + L.QUADRATURES])
    y0 = np.asarray(y0, float)
    problem = _input_problem(y0, rtol, atol)
    if problem:
        raise SolverError(f"solver cannot start at t = 0 s with {_modes_text(P)}: {problem}")
    started = _time.perf_counter()
    solver = _Cvode(y0, buffer, rtol, atol, max_steps, first_step)
    n_out = len(t_out)
    Y = np.empty((n_out, L.N_STATES))
    direction = np.empty(n_out)
    previous = np.empty(n_out)
    switched = np.empty(n_out)
    Y[0] = y0
    direction[0], previous[0], switched[0] = P[L.K_MODE_DIRECTION], P[L.K_MODE_PREVIOUS], P[L.K_MODE_SWITCH_TIME]
    out = SolverOutput(t_out, Y, direction, previous, switched)
    from alpc.solver.callbacks import advance

    t_return = np.zeros(1)
    k = 1
    try:
        while k < n_out:
            flag, k = advance(solver.mem.value, solver.y, t_return, t_out, k, Y, direction, previous, switched, P)
            t_now = float(t_return[0])
            if flag == CV_SUCCESS:
                break
            if flag == CV_ROOT_RETURN:  # end-of-stroke trigger: the reversal follows after the dead time
                out.trigger_times.append(t_now)
                P[L.K_MODE_PENDING] = 1.0
                if P[L.K_T_D] <= 0.0:
                    _reverse(solver, P, t_now, out)
                else:
                    solver.cv.CVodeSetStopTime(solver.mem, t_now + P[L.K_T_D])
            elif flag == CV_TSTOP_RETURN:  # stop time reached: the valve reverses now
                _reverse(solver, P, t_now, out)
            else:
                raise SolverError(
                    f"solver failed at t = {t_now:.6g} s with {_modes_text(P)}: "
                    f"{flag_text(flag)}; {ADVICE}")
        solver.collect_statistics()
        out.quadratures = solver.q_view.copy()
    finally:
        solver.close()
    out.statistics = dict(solver.totals, events=len(out.trigger_times) + len(out.reversal_times),
                          reversals=len(out.reversal_times), wall_time_s=_time.perf_counter() - started)
    if not np.all(np.isfinite(Y)):
        raise SolverError(f"solver returned non-finite states with {_modes_text(P)}; {ADVICE}")
    return out


def _input_problem(y0, rtol, atol) -> str:
    """What is wrong with the initial state or the tolerances, with advice ('' if nothing)."""
    if y0.shape != (L.N_STATES,):
        return f"the initial state has shape {y0.shape}, not ({L.N_STATES},); build it with model.derived.initial_state"
    bad = [s.name for s, value in zip(L.STATES, y0) if not np.isfinite(value)]
    if bad:
        return f"the initial state is not finite in {', '.join(bad)}; {ADVICE}"
    if not (np.isfinite(rtol) and np.all(np.isfinite(atol))):
        return f"the tolerances are not finite (rtol = {rtol!r}); {TOLERANCE_ADVICE}"
    return ""


def _reverse(solver, P, t, out):
    """Apply a valve reversal at time t and restart the integrator from the current state."""
    P[L.K_MODE_PREVIOUS] = P[L.K_MODE_DIRECTION]
    P[L.K_MODE_DIRECTION] = -P[L.K_MODE_DIRECTION]
    P[L.K_MODE_SWITCH_TIME] = t
    P[L.K_MODE_PENDING] = 0.0
    out.reversal_times.append(t)
    solver.restart(t)
    out.reversal_quadratures.append(solver.q_view.copy())
