"""The solver: CVODE (variable-order BDF, dense Newton) with the valve's mode/event loop.

Hybrid behaviour follows MODEL.md 7.2: the valve trigger is a root of ``switch_function``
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

from alpc.solver.sundials import FLAG_TEXT
from alpc.errors import SolverError
from alpc.model import layout as L

_STAT_NAMES = {
    "steps": "CVodeGetNumSteps", "rhs_evaluations": "CVodeGetNumRhsEvals",
    "jacobian_rhs_evaluations": "CVodeGetNumLinRhsEvals", "jacobian_evaluations": "CVodeGetNumJacEvals",
    "linear_solver_setups": "CVodeGetNumLinSolvSetups", "error_test_failures": "CVodeGetNumErrTestFails",
    "nonlinear_convergence_failures": "CVodeGetNumNonlinSolvConvFails", "root_evaluations": "CVodeGetNumGEvals",
}

ADVICE = ("try a tighter tolerance (--rtol 1e-7), a larger friction.regularisation_velocity or "
          "check_valve.laminar_pressure, or check that the parameters are physical")


@dataclass
class SolverOutput:
    """Raw integration output: states at the output times and the valve history."""

    t: np.ndarray                     # [s] output times
    y: np.ndarray                     # states, shape (len(t), N_STATES), SI (then the quadratures
                                      # if the system stores them)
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


@dataclass(frozen=True)
class CompiledSystem:
    """What ``integrate`` needs to know of a compiled model: its state and quadrature slots (for
    the sizes and tolerances) and the module holding its ``rhs`` and ``root`` C callbacks. The
    valve's mode slots stay the first ``layout.N_PARAMS`` entries of the buffer."""

    states: tuple
    quadratures: tuple
    callbacks: str  # module name, imported lazily (it compiles and needs SUNDIALS)
    store_quadratures: bool = False  # also keep the running integrals at every output time
    max_step: float = 0.0  # [s] largest step (0: unlimited); a model driven by an input that can
    # start from rest (a drive cycle) needs one, or BDF steps over the input's first pulse

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_stored(self) -> int:
        return self.n_states + (len(self.quadratures) if self.store_quadratures else 0)


CONVERTOR = CompiledSystem(L.STATES, L.QUADRATURES, "alpc.solver.callbacks")


class _Cvode:
    """One CVODE instance over a given buffer; frees its C memory on close."""

    def __init__(self, y0, buffer, rtol, atol, max_steps, first_step, system=CONVERTOR):
        import importlib

        from alpc.solver import sundials as _sundials

        _callbacks = importlib.import_module(system.callbacks)
        self.libs = libs = _sundials.libraries()
        self.cv = libs["cvode"]
        self.nv = libs["nvecserial"]
        self.ctx = ctypes.c_void_p()
        if libs["core"].SUNContext_Create(0, ctypes.byref(self.ctx)) != 0:
            raise SolverError("SUNDIALS could not create its context")
        libs["core"].SUNContext_ClearErrHandlers(self.ctx)  # our own messages replace its stderr output
        self.buffer = buffer
        n = system.n_states + len(system.quadratures)
        self.y = self.nv.N_VNew_Serial(n, self.ctx)
        self.atol = self.nv.N_VNew_Serial(n, self.ctx)
        full = np.ctypeslib.as_array(self.nv.N_VGetArrayPointer(self.y), (n,))
        self.y_view, self.q_view = full[:system.n_states], full[system.n_states:]
        np.ctypeslib.as_array(self.nv.N_VGetArrayPointer(self.atol), (n,))[:] = atol
        self.y_view[:] = y0[:system.n_states]
        self.q_view[:] = y0[system.n_states:] if len(y0) == n else 0.0  # a continued run brings its integrals
        self.mem = ctypes.c_void_p(self.cv.CVodeCreate(2, self.ctx))
        self.A = libs["sunmatrixdense"].SUNDenseMatrix(n, n, self.ctx)
        self.LS = libs["sunlinsoldense"].SUNLinSol_Dense(self.y, self.A, self.ctx)
        self.first_step = first_step
        cv, mem = self.cv, self.mem
        checks = [
            cv.CVodeInit(mem, _callbacks.rhs.address, 0.0, self.y),
            cv.CVodeSVtolerances(mem, rtol, self.atol),
            cv.CVodeSetLinearSolver(mem, self.LS, self.A),
            cv.CVodeSetUserData(mem, buffer.ctypes.data),
            cv.CVodeSetMaxNumSteps(mem, max_steps),
            cv.CVodeSetInitStep(mem, first_step),
            cv.CVodeSetMaxStep(mem, system.max_step),
            cv.CVodeRootInit(mem, 1, _callbacks.root.address),
        ]
        direction = (ctypes.c_int * 1)(1)
        checks.append(cv.CVodeSetRootDirection(mem, direction))
        cv.CVodeSetNoInactiveRootWarn(mem)
        if any(c != 0 for c in checks):
            self.close()
            raise SolverError(f"CVODE set-up failed (flags {checks})")
        self.totals = dict.fromkeys(_STAT_NAMES, 0)

    def collect_statistics(self):
        """Add CVODE's counters to the running totals (CVodeReInit resets them)."""
        value = ctypes.c_long()
        for key, fn in _STAT_NAMES.items():
            if getattr(self.cv, fn)(self.mem, ctypes.byref(value)) == 0:
                self.totals[key] += value.value

    def restart(self, t):
        self.collect_statistics()
        self.cv.CVodeReInit(self.mem, t, self.y)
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
              atol_scale: float = 1e-6, max_steps: int = 200_000, first_step: float = 1e-7,
              system: CompiledSystem = CONVERTOR, buffer: np.ndarray | None = None) -> SolverOutput:
    """Integrate from t_out[0] = 0 to t_out[-1], returning the states at every t_out.

    ``atol_scale`` times each state's scale (layout.STATES) is its absolute tolerance, so one
    number means the same relative precision for pressures in Pa and positions in m.
    ``system`` and ``buffer`` serve a composed model (the car, ``model.vehicle_layout``): its
    slots and callbacks, and its whole user-data buffer (parameters first, then its own data);
    by default the convertor with a buffer made from ``packed_parameters``. A ``y0`` holding the
    quadratures too (states then quadratures) continues a previous run's integrals; the valve
    mode it continues from is the buffer's mode slots.
    """
    from alpc.solver.callbacks import N_BUFFER

    if buffer is None:
        buffer = np.zeros(N_BUFFER)
        buffer[:L.N_PARAMS] = packed_parameters
    P = buffer[:L.N_PARAMS]
    atol = np.array([atol_scale * s.scale for s in system.states + system.quadratures])
    started = _time.perf_counter()
    solver = _Cvode(np.asarray(y0, float), buffer, rtol, atol, max_steps, first_step, system)
    n_out = len(t_out)
    Y = np.zeros((n_out, system.n_stored))
    direction = np.empty(n_out)
    previous = np.empty(n_out)
    switched = np.empty(n_out)
    Y[0, :min(len(y0), system.n_stored)] = np.asarray(y0)[:system.n_stored]
    direction[0], previous[0], switched[0] = P[L.K_MODE_DIRECTION], P[L.K_MODE_PREVIOUS], P[L.K_MODE_SWITCH_TIME]
    out = SolverOutput(t_out, Y, direction, previous, switched)
    from alpc.solver.callbacks import advance

    t_return = np.zeros(1)
    k = 1
    try:
        while k < n_out:
            flag, k = advance(solver.mem.value, solver.y, t_return, t_out, k, Y, direction, previous, switched, P)
            t_now = float(t_return[0])
            if flag == 0:
                break
            if flag == 2:  # end-of-stroke trigger: the reversal follows after the dead time
                out.trigger_times.append(t_now)
                P[L.K_MODE_PENDING] = 1.0
                if P[L.K_T_D] <= 0.0:
                    _reverse(solver, P, t_now, out)
                elif solver.cv.CVodeSetStopTime(solver.mem, t_now + P[L.K_T_D]) != 0:
                    # CVODE refuses a stop time behind its internal time (a step longer than the
                    # dead time, as when a car creeps): restart at the trigger, then it is ahead
                    solver.restart(t_now)
                    solver.cv.CVodeSetStopTime(solver.mem, t_now + P[L.K_T_D])
            elif flag == 1:  # stop time reached: the valve reverses now
                _reverse(solver, P, t_now, out)
            else:
                raise SolverError(
                    f"solver failed at t = {t_now:.6g} s with {_modes_text(P)}: "
                    f"{FLAG_TEXT.get(flag, f'CVODE flag {flag}')}; {ADVICE}")
        solver.collect_statistics()
        out.quadratures = solver.q_view.copy()
    finally:
        solver.close()
    out.statistics = dict(solver.totals, events=len(out.trigger_times) + len(out.reversal_times),
                          reversals=len(out.reversal_times), wall_time_s=_time.perf_counter() - started)
    if not np.all(np.isfinite(Y)):
        raise SolverError(f"solver returned non-finite states with {_modes_text(P)}; {ADVICE}")
    return out


def _reverse(solver, P, t, out):
    """Apply a valve reversal at time t and restart the integrator from the current state."""
    P[L.K_MODE_PREVIOUS] = P[L.K_MODE_DIRECTION]
    P[L.K_MODE_DIRECTION] = -P[L.K_MODE_DIRECTION]
    P[L.K_MODE_SWITCH_TIME] = t
    P[L.K_MODE_PENDING] = 0.0
    out.reversal_times.append(t)
    solver.restart(t)
    out.reversal_quadratures.append(solver.q_view.copy())
