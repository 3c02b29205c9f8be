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
import logging
import os
import re
import tempfile
import time as _time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from alpc.solver.sundials import (CV_BDF, CV_ROOT_RETURN, CV_SUCCESS, CV_TSTOP_RETURN, SUN_COMM_NULL,
                                  SUN_SUCCESS, flag_text)
from alpc.errors import SolverError
from alpc.model.layout import Layout

_STAT_NAMES = {
    "steps": "CVodeGetNumSteps", "rhs_evaluations": "CVodeGetNumRhsEvals",
    "jacobian_rhs_evaluations": "CVodeGetNumLinRhsEvals", "jacobian_evaluations": "CVodeGetNumJacEvals",
    "linear_solver_setups": "CVodeGetNumLinSolvSetups", "error_test_failures": "CVodeGetNumErrTestFails",
    "nonlinear_convergence_failures": "CVodeGetNumNonlinSolvConvFails", "root_evaluations": "CVodeGetNumGEvals",
}

ADVICE = ("try a tighter tolerance (--rtol 1e-7), a larger friction.regularisation_velocity or "
          "check_valve.laminar_pressure, or check that the parameters are physical")

TOLERANCE_ADVICE = "give positive, finite tolerances (scenario rtol and atol, e.g. 1e-6)"

_LOG = logging.getLogger("alpc.solver")
_UROUND = float(np.finfo(float).eps)  # CVODE's unit roundoff in double precision
# "[WARNING][rank 0][/path/cvode.c:1516][CVode] Internal t = ..." -> ("WARNING", "CVode", "Internal t = ...")
_SUNDIALS_LINE = re.compile(r"^\[(\w+)\]\[rank \d+\]\[[^\]]*\]\[(\w+)\] (.*)$")
_PROC_FD = "/proc/self/fd"  # Linux: a descriptor's path, so SUNDIALS can open a file that has no name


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
    quadratures: np.ndarray = None    # final quadratures (the layout's)
    final_state: np.ndarray = None    # states then quadratures at t_out[-1]: where a next run continues
    final_modes: np.ndarray = None    # the four valve mode slots at t_out[-1] (layout.MODE_SLOTS)
    statistics: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)   # CVODE's own messages (never printed on stdout)


#: what to try when the mean-value convertor's car fails (it has no valve, piston or check valves)
MEAN_VALUE_ADVICE = ("try a tighter tolerance (--rtol 1e-6) or the detailed convertor (convertor.fidelity = "
                     "detailed), or check that the parameters are physical")


def _situation(buffer, layout) -> tuple[str, str]:
    """(the mode in words, what to try) for a solver message: the valve's mode and the detailed
    advice, or, for a model whose valve is held (``layout.held_valve``: the mean-value
    convertor's car), that and its own advice."""
    if layout.held_valve is not None and buffer[layout.held_valve] > 0.0:
        return "the mean-value convertor (no valve reversals)", MEAN_VALUE_ADVICE
    return _modes_text(buffer[layout.modes:layout.modes + 4]), ADVICE


def _modes_text(modes) -> str:
    """The valve mode in words, from the model's four mode slots (layout.MODE_SLOTS)."""
    d = modes[0]
    path = "supply->chamber 1, chamber 2->exhaust" if d > 0 else "supply->chamber 2, chamber 1->exhaust"
    pending = ", reversal pending" if modes[3] > 0.5 else ""
    return f"valve direction {int(d):+d} ({path}{pending})"


@dataclass(frozen=True)
class CompiledSystem:
    """What the solver needs of a compiled model, as the model's declaration (:mod:`alpc.models`)
    gives it: its ``layout`` (sizes, each entry's scale for the tolerances, where the valve's mode
    slots and dead time sit in the buffer) and ``callbacks``, a function that loads its compiled
    ``rhs`` and ``root`` once and returns their C addresses (CVODE's callback signatures,
    ``solver.callbacks``)."""

    layout: Layout
    callbacks: Callable[[], tuple[int, int]]
    #: the fewest doubles the callbacks read and write in the buffer (parameters and their scratch):
    #: a shorter buffer would be read past its end by compiled code, so it is refused
    min_buffer: int = 0
    store_quadratures: bool = False  # also keep the running integrals at every output time
    max_step: float = 0.0  # [s] largest step (0: unlimited); a model driven by an input that can
    # start from rest (a drive cycle) needs one, or BDF steps over the input's first pulse
    #: loads the model's structured Newton solver once and returns the C addresses of its
    #: ``linsys`` (the states' Jacobian block and M), ``setup``, ``solve`` and ``gettype``
    #: (:mod:`alpc.solver.structured`); None (or ALPC_NEWTON=dense in the environment): CVODE's
    #: own dense solver over every column
    newton: Callable[[], tuple[int, int, int, int]] | None = None

    @property
    def states(self) -> tuple:
        return self.layout.states

    @property
    def quadratures(self) -> tuple:
        return self.layout.quadratures

    @property
    def n_states(self) -> int:
        return len(self.layout.states)

    @property
    def n_stored(self) -> int:
        return self.n_states + (len(self.layout.quadratures) if self.store_quadratures else 0)


class _Cvode:
    """One CVODE instance over a given buffer; frees its C memory on close."""

    def __init__(self, y0, buffer, rtol, atol, max_steps, first_step, t0, system):
        from alpc.solver import sundials as _sundials

        _sundials.libraries()  # the callbacks link SUNDIALS symbols: loaded before them
        rhs, root = system.callbacks()
        self.modes = buffer[system.layout.modes:system.layout.modes + 4]
        self.libs = libs = _sundials.libraries()
        self.cv = libs["cvode"]
        self.nv = libs["nvecserial"]
        self.ctx = ctypes.c_void_p()
        if libs["core"].SUNContext_Create(SUN_COMM_NULL, ctypes.byref(self.ctx)) != SUN_SUCCESS:
            raise SolverError("SUNDIALS could not create its context; reinstall with 'pip install scikit-sundae'")
        libs["core"].SUNContext_ClearErrHandlers(self.ctx)  # our own messages replace its stderr output
        self._route_messages()
        self.buffer, self.layout = buffer, system.layout
        n = system.n_states + len(system.quadratures)
        self.y = self.nv.N_VNew_Serial(n, self.ctx)
        # one loop per linear combination (CVodeGetDky at every output time, the step rescaling)
        # instead of a scale and a sum per term; CVODE's clones of y inherit it
        self.nv.N_VEnableFusedOps_Serial(self.y, 1)
        self.atol = self.nv.N_VNew_Serial(n, self.ctx)
        full = np.ctypeslib.as_array(self.nv.N_VGetArrayPointer(self.y), (n,))
        self.y_view, self.q_view = full[:system.n_states], full[system.n_states:]
        np.ctypeslib.as_array(self.nv.N_VGetArrayPointer(self.atol), (n,))[:] = atol
        self.y_view[:] = y0[:system.n_states]
        self.q_view[:] = y0[system.n_states:] if len(y0) == n else 0.0  # a continued run brings its integrals
        self.mem = ctypes.c_void_p(self.cv.CVodeCreate(CV_BDF, self.ctx))
        self.workspace = None  # the structured solver's numbers (newton_layout), a view
        self.first_step = first_step
        cv, mem = self.cv, self.mem
        structured = system.newton is not None and os.environ.get("ALPC_NEWTON", "structured") != "dense"
        if structured:
            linsys, setup, solve, gettype = system.newton()
            self.A, self.LS = self._structured_solver(n, system.n_states, setup, solve, gettype)
        else:
            self.A = libs["sunmatrixdense"].SUNDenseMatrix(n, n, self.ctx)
            self.LS = libs["sunlinsoldense"].SUNLinSol_Dense(self.y, self.A, self.ctx)
        direction = (ctypes.c_int * 1)(1)  # the trigger counts only when rising through zero
        checks = [
            ("CVodeInit", cv.CVodeInit(mem, rhs, t0, self.y)),
            ("CVodeSVtolerances", cv.CVodeSVtolerances(mem, rtol, self.atol)),
            ("CVodeSetLinearSolver", cv.CVodeSetLinearSolver(mem, self.LS, self.A)),
        ]
        if structured:
            checks.append(("CVodeSetLinSysFn", cv.CVodeSetLinSysFn(mem, linsys)))
        checks += [
            ("CVodeSetUserData", cv.CVodeSetUserData(mem, buffer.ctypes.data)),
            ("CVodeSetMaxNumSteps", cv.CVodeSetMaxNumSteps(mem, max_steps)),
            ("CVodeSetInitStep", cv.CVodeSetInitStep(mem, first_step)),
            ("CVodeSetMaxStep", cv.CVodeSetMaxStep(mem, system.max_step)),
            ("CVodeRootInit", cv.CVodeRootInit(mem, 1, root)),
            ("CVodeSetRootDirection", cv.CVodeSetRootDirection(mem, direction)),
        ]
        cv.CVodeSetNoInactiveRootWarn(mem)
        failed = [(call, flag) for call, flag in checks if flag != CV_SUCCESS]
        if failed:
            self.close()
            self.messages()  # reads and removes the message file
            call, flag = failed[0]
            # CVodeSetLinearSolver returns CVLS codes, which reuse CVODE's numbers for other meanings
            what = f"flag {flag}" if call == "CVodeSetLinearSolver" else flag_text(flag)
            mode, advice = _situation(buffer, system.layout)
            advice = TOLERANCE_ADVICE if call == "CVodeSVtolerances" else advice
            raise SolverError(f"solver set-up failed at t = {t0:g} s with {mode}: {call} failed: "
                              f"{what} (rtol = {rtol:g}, atol from {float(np.min(atol)):g} to "
                              f"{float(np.max(atol)):g}); {advice}")
        self.totals = dict.fromkeys(_STAT_NAMES, 0)

    def _structured_solver(self, n, n_states, setup, solve, gettype):
        """The structured Newton solver (:mod:`alpc.solver.newton_layout`): a dense matrix that
        holds its numbers, and a SUNLinearSolver made empty by SUNDIALS whose operations are the
        compiled ``gettype``, ``setup`` and ``solve``."""
        from alpc.solver import newton_layout as NL
        from alpc.solver.sundials import linear_solver_slots

        libs = self.libs
        slots = linear_solver_slots()
        columns = NL.columns(n, n_states)  # the matrix is only a container for the numbers
        A = libs["sunmatrixdense"].SUNDenseMatrix(n, columns, self.ctx)
        LS = libs["core"].SUNLinSolNewEmpty(self.ctx)
        if not A or not LS:
            raise SolverError("SUNDIALS could not allocate the solver's matrix; reinstall with "
                              "'pip install scikit-sundae'")
        words = ctypes.cast(LS, ctypes.POINTER(ctypes.c_void_p))
        table = ctypes.cast(words[slots["ops"]], ctypes.POINTER(ctypes.c_void_p))
        table[slots["gettype"]], table[slots["setup"]], table[slots["solve"]] = gettype, setup, solve
        data = libs["sunmatrixdense"].SUNDenseMatrix_Data(A)
        self.workspace = np.ctypeslib.as_array(data, (n * columns,))
        self.workspace[NL.H_N], self.workspace[NL.H_NC] = n, n_states
        self.workspace[NL.H_INTERVAL] = NL.FIRST_INTERVAL
        self.workspace[NL.H_MEM:NL.H_MEM + 1].view(np.int64)[0] = self.mem.value
        return A, LS

    def _jacobian_evaluations(self, reset: bool) -> int:
        """Right-hand sides the structured solver evaluated for Jacobians (CVODE does not count
        them) since the last restart."""
        from alpc.solver.newton_layout import H_EVALS

        if self.workspace is None:
            return 0
        count = int(self.workspace[H_EVALS])
        if reset:
            self.workspace[H_EVALS] = 0.0
        return count

    def _route_messages(self):
        """Send the context's SUNLogger output (stdout by default) to a private file, read back
        by :meth:`messages` into the error report or the log.

        On Linux the file has no name from the start (``O_TMPFILE``, or created and unlinked at
        once) and SUNDIALS opens it through ``/proc/self/fd/N``, so a process killed with SIGKILL
        leaves nothing behind; without ``/proc`` a named file is removed after reading."""
        self.log_path, self._log_file, self._messages = None, None, None
        logger = ctypes.c_void_p()
        core = self.libs["core"]
        if core.SUNContext_GetLogger(self.ctx, ctypes.byref(logger)) != 0 or not logger.value:
            return
        path = os.devnull  # no writable temporary folder: drop the messages rather than print them
        try:
            if os.path.isdir(_PROC_FD):
                self._log_file = tempfile.TemporaryFile(prefix="alpc-cvode-", suffix=".log")
                path = f"{_PROC_FD}/{self._log_file.fileno()}"
            else:
                fd, path = tempfile.mkstemp(prefix="alpc-cvode-", suffix=".log")
                os.close(fd)
                self.log_path = path
        except OSError:
            pass
        name = path.encode()
        for setter in ("SUNLogger_SetWarningFilename", "SUNLogger_SetErrorFilename",
                       "SUNLogger_SetInfoFilename", "SUNLogger_SetDebugFilename"):
            getattr(core, setter)(logger, name)

    def messages(self) -> list[str]:
        """CVODE's messages of this run ("CVode WARNING: Internal t = ..."), once the context is
        freed (which flushes and closes SUNDIALS' own handle on the file)."""
        if self._messages is None:
            lines = []
            try:
                if self._log_file is not None:
                    self._log_file.seek(0)  # our descriptor; SUNDIALS wrote through its own
                    text = self._log_file.read().decode("utf-8", errors="replace")
                    lines = [line for line in text.splitlines() if line.strip()]
                elif self.log_path:
                    with open(self.log_path, encoding="utf-8", errors="replace") as handle:
                        lines = [line.rstrip("\n") for line in handle if line.strip()]
            except OSError:
                pass
            finally:
                self._close_log_file()
            self._messages = []
            for line in lines:
                match = _SUNDIALS_LINE.match(line)
                self._messages.append(f"{match.group(2)} {match.group(1)}: {match.group(3)}" if match else line)
        return self._messages

    def _close_log_file(self):
        if self._log_file is not None:
            self._log_file.close()
            self._log_file = None
        if self.log_path:
            try:
                os.unlink(self.log_path)
            except OSError:
                pass
            self.log_path = None

    def counters(self) -> dict:
        """CVODE's counters since the last (re)start."""
        value, found = ctypes.c_long(), dict.fromkeys(_STAT_NAMES, 0)
        for key, fn in _STAT_NAMES.items():
            if getattr(self.cv, fn)(self.mem, ctypes.byref(value)) == CV_SUCCESS:
                found[key] = value.value
        found["jacobian_rhs_evaluations"] += self._jacobian_evaluations(reset=False)
        return found

    def collect_statistics(self):
        """Add CVODE's counters to the running totals (CVodeReInit resets them)."""
        for key, value in self.counters().items():
            self.totals[key] += value
        self._jacobian_evaluations(reset=True)

    def restart(self, t):
        self.collect_statistics()
        flag = self.cv.CVodeReInit(self.mem, t, self.y)
        if flag != CV_SUCCESS:
            mode, advice = _situation(self.buffer, self.layout)
            raise SolverError(f"solver restart failed at t = {t:.6g} s with {mode}: "
                              f"CVodeReInit returned {flag_text(flag)}; {advice}")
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
            self.libs["core"].SUNLinSolFree(self.LS)  # the dense solver's own free, or the empty one's
            self.LS = None
            self.workspace = None
        if getattr(self, "A", None):
            self.libs["sunmatrixdense"].SUNMatDestroy(self.A)
            self.A = None
        if getattr(self, "ctx", None) is not None and self.ctx.value:
            self.libs["core"].SUNContext_Free(ctypes.byref(self.ctx))
            self.ctx = None


class Integrator:
    """One CVODE integration kept alive between calls, with the valve's mode/event loop.

    ``advance(t_out, ...)`` integrates to each time of ``t_out`` in turn (increasing, after the
    current time), storing the states and valve modes there; :func:`integrate` calls it once
    for a whole run and the FMU (:mod:`alpc.fmu`) once per communication step, so both follow
    the same internal steps. ``change_parameters(packed, states)`` replaces the packed
    parameters (an input step: supply pressure, load torque) at the current time ``t`` and
    restarts CVODE there, as a valve reversal does. ``close()`` frees the C memory (also on garbage collection).

    ``system`` is the model's :class:`CompiledSystem` and ``buffer`` its whole user data (the
    packed parameters first, the valve's mode slots among them, then whatever else the model
    reads), as the model's declaration packs it; the integrator works on its own copy
    (``self.buffer``), of which the solver changes only the mode slots (``self.modes``).
    """

    def __init__(self, system: CompiledSystem, buffer: np.ndarray, y0: np.ndarray, t0: float = 0.0,
                 rtol: float = 1e-6, atol_scale: float = 1e-6, max_steps: int = 200_000, first_step: float = 1e-7):
        need = max(len(system.layout.parameters), system.min_buffer)
        if not (isinstance(buffer, np.ndarray) and buffer.dtype == np.float64 and buffer.ndim == 1
                and buffer.flags.c_contiguous and len(buffer) >= need):
            raise SolverError(f"solver cannot start at t = {t0:g} s: the buffer must be a contiguous float64 array "
                              f"of at least {need} values (the model's packed parameters and scratch), not "
                              f"{getattr(buffer, 'shape', type(buffer).__name__)}; make it with the model's pack")
        self.buffer, self.system = buffer.copy(), system  # the caller's stays as it was
        self.modes = self.buffer[system.layout.modes:system.layout.modes + 4]  # a view: written at events
        atol = np.array([atol_scale * s.scale for s in system.states + system.quadratures])
        y0 = np.asarray(y0, float)
        problem = _input_problem(y0, rtol, atol, system)
        if problem:
            raise SolverError(f"solver cannot start at t = {t0:g} s with {_situation(self.buffer, system.layout)[0]}: "
                              f"{problem}")
        self.started = _time.perf_counter()
        self.solver = _Cvode(y0, self.buffer, rtol, atol, max_steps, first_step, t0, system)
        self.t = float(t0)
        self.trigger_times: list = []
        self.reversal_times: list = []
        self.reversal_quadratures: list = []
        self.on_progress = None  # on_progress(t [s]) at each return of the compiled loop
        #: end the run at the first output time at or after this many valve reversals (None: never)
        self.until_reversals: int | None = None
        self.ended = False  # the run has ended there: ``filled`` rows of the last ``advance`` hold samples
        self.filled = 0
        self._t_return = np.zeros(1)
        self._one = (np.empty(1), np.empty((1, system.n_stored)), np.empty(1), np.empty(1), np.empty(1))

    @property
    def y(self) -> np.ndarray:
        """The current states (a view of CVODE's vector; copy before keeping) [SI]."""
        return self.solver.y_view

    @property
    def quadratures(self) -> np.ndarray:
        """The running integrals at the current time (a view) [SI]."""
        return self.solver.q_view

    def advance(self, t_out, Y, direction, previous, switched) -> None:
        """Integrate to every time of ``t_out``, writing states and valve modes into row k of
        ``Y``, ``direction``, ``previous`` and ``switched``; raises SolverError on failure."""
        from alpc.solver.startup.compiled import convertor

        advance = convertor().advance  # the output loop is the same machine code for every model
        solver, modes, n_out, k = self.solver, self.modes, len(t_out), 0
        dead_time = float(self.buffer[self.system.layout.dead_time])
        if self.ended:
            raise SolverError(f"advance called at t = {self.t:.6g} s after the run ended at its "
                              f"{self.until_reversals}th valve reversal")
        while k < n_out:
            # an event on an output time (to rounding): after the restart there CVODE refuses an
            # output time within 2 roundoffs of its start (CV_TOO_CLOSE); the state there is the current one
            while k < n_out and t_out[k] - self.t <= 4.0 * _UROUND * max(abs(t_out[k]), abs(self.t)):
                self._store(k, Y, direction, previous, switched)
                k += 1
            if k == n_out:
                break
            flag, k = advance(solver.mem.value, solver.y, self._t_return, t_out, k, Y, direction, previous,
                              switched, modes)
            t_now = float(self._t_return[0])
            self.t = t_now
            if self.on_progress is not None:
                self.on_progress(t_now)
            if flag == CV_SUCCESS:
                break
            if flag == CV_ROOT_RETURN:  # end-of-stroke trigger: the reversal follows after the dead time
                self.trigger_times.append(t_now)
                modes[3] = 1.0
                if dead_time <= 0.0:
                    self._reverse(t_now)
                    if self.until_reversals is not None and len(self.reversal_times) >= self.until_reversals:
                        n_out = min(n_out, k + int(np.searchsorted(t_out[k:], t_now, side="left")) + 1)
                        self.ended = True
                elif solver.cv.CVodeSetStopTime(solver.mem, t_now + dead_time) != CV_SUCCESS:
                    # CVODE refuses a stop time behind its internal time (a step longer than the
                    # dead time, as when a car creeps): restart at the trigger, then it is ahead
                    solver.restart(t_now)
                    solver.cv.CVodeSetStopTime(solver.mem, t_now + dead_time)
            elif flag == CV_TSTOP_RETURN:  # stop time reached: the valve reverses now
                self._reverse(t_now)
                if self.until_reversals is not None and len(self.reversal_times) >= self.until_reversals:
                    # the run ends at the first output time at or after this reversal
                    n_out = min(n_out, k + int(np.searchsorted(t_out[k:], t_now, side="left")) + 1)
                    self.ended = True
            else:
                mode, advice = _situation(self.buffer, self.system.layout)
                raise SolverError(f"solver failed at t = {t_now:.6g} s with {mode}: {flag_text(flag)}; {advice}")
        self.filled = n_out
        if n_out:
            self.t = float(t_out[n_out - 1])
        if not np.all(np.isfinite(self.solver.y_view)):
            mode, advice = _situation(self.buffer, self.system.layout)
            raise SolverError(f"solver returned non-finite states at t = {self.t:.6g} s with {mode}; {advice}")

    def _store(self, k, Y, direction, previous, switched) -> None:
        """Row ``k`` of the output from the current state and mode."""
        n_states = self.system.n_states
        Y[k, :n_states] = self.solver.y_view
        Y[k, n_states:] = self.solver.q_view[:Y.shape[1] - n_states]
        direction[k], previous[k], switched[k] = self.modes[0], self.modes[1], self.modes[2]

    def advance_to(self, t: float) -> np.ndarray:
        """Integrate to time ``t`` [s] (one output time); returns the states there (a view)."""
        t_out, Y, direction, previous, switched = self._one  # reused: one call per FMU step
        t_out[0] = t
        self.advance(t_out, Y, direction, previous, switched)
        return self.solver.y_view

    def change_parameters(self, packed_parameters: np.ndarray, states: dict | None = None) -> None:
        """Replace the packed parameters (the valve mode slots are kept) and optionally some
        states (``{index: value}``) at the current time, and restart CVODE there: the
        right-hand side jumps, like at a valve reversal. A reversal already pending keeps its
        time."""
        kept = self.modes.copy()
        self.buffer[:len(packed_parameters)] = packed_parameters
        self.modes[:] = kept
        for index, value in (states or {}).items():
            self.solver.y_view[index] = value
        self.solver.restart(self.t)
        if self.modes[3] > 0.5 and self.trigger_times:
            dead_time = float(self.buffer[self.system.layout.dead_time])
            self.solver.cv.CVodeSetStopTime(self.solver.mem, self.trigger_times[-1] + dead_time)

    def statistics(self) -> dict:
        """CVODE's counters so far, the event counts and the wall time [s]."""
        since_restart = self.solver.counters()
        totals = {key: value + since_restart[key] for key, value in self.solver.totals.items()}
        return dict(totals, events=len(self.trigger_times) + len(self.reversal_times),
                    reversals=len(self.reversal_times), wall_time_s=_time.perf_counter() - self.started)

    def close(self) -> None:
        self.solver.close()
        self.solver.messages()  # reads and removes the message file (kept in solver.messages())

    def __del__(self):
        if getattr(self, "solver", None) is not None:
            self.close()  # also removes CVODE's message file (an FMU instance may never be closed)

    def _reverse(self, t):
        """Apply a valve reversal at time t and restart the integrator from the current state."""
        modes = self.modes
        modes[1] = modes[0]
        modes[0] = -modes[0]
        modes[2] = t
        modes[3] = 0.0
        self.reversal_times.append(t)
        self.solver.restart(t)
        self.reversal_quadratures.append(self.solver.q_view.copy())


def integrate(system: CompiledSystem, buffer: np.ndarray, y0: np.ndarray, t_out: np.ndarray, rtol: float = 1e-6,
              atol_scale: float = 1e-6, max_steps: int = 200_000, first_step: float = 1e-7,
              changes=(), on_progress=None, chunk: int | None = None, on_chunk=None,
              until_reversals: int | None = None) -> SolverOutput:
    """Integrate from t_out[0] = 0 to t_out[-1], returning the states at every t_out.

    ``system`` and ``buffer`` are the model's (:class:`Integrator`).
    ``atol_scale`` times each state's scale (the layout's slots) is its absolute tolerance, so one
    number means the same relative precision for pressures in Pa and positions in m.
    ``changes``: ``(time, packed parameters, {state index: value})`` triples, increasing in
    time: from each time on the run uses those parameters (an input schedule; the sample at
    that time still shows the old ones).

    ``on_progress(t)`` [s] is called whenever the compiled loop returns to Python (each valve
    event and each block). With ``chunk`` and ``on_chunk``, the output is kept ``chunk`` samples
    at a time: ``on_chunk(first_index, y, direction, previous_direction, switch_time,
    reversal_times)`` receives each full (and the last, partial) block, views into buffers that
    are reused, so memory does not grow with the duration; the returned output then holds the
    last block only. The samples are the same as without blocks (CVODE steps the same way), and
    the reported wall time leaves out the time spent in ``on_chunk``.

    A ``y0`` holding the quadratures too (states then quadratures) continues a previous run's
    integrals; the valve mode it continues from is the buffer's mode slots. ``until_reversals``:
    the run ends at the first output time at or after that many valve reversals (the outputs, and
    ``out.t``, stop there), or at ``t_out[-1]`` if they do not come.
    """
    integrator = Integrator(system, buffer, y0, float(t_out[0]), rtol, atol_scale, max_steps, first_step)
    integrator.on_progress = on_progress
    integrator.until_reversals = until_reversals
    modes = integrator.modes
    n_total = len(t_out)
    chunked = chunk is not None and on_chunk is not None
    n_buf = max(2, min(int(chunk), n_total)) if chunked else n_total
    Y = np.zeros((n_buf, system.n_stored))
    direction = np.empty(n_buf)
    previous = np.empty(n_buf)
    switched = np.empty(n_buf)
    Y[0, :min(len(y0), system.n_stored)] = np.asarray(y0)[:system.n_stored]
    direction[0], previous[0], switched[0] = modes[0], modes[1], modes[2]
    out = SolverOutput(t_out, Y, direction, previous, switched)
    pending = [(t_change, packed, states, int(np.searchsorted(t_out, t_change, side="right")))
               for t_change, packed, states in changes if t_out[0] < t_change < t_out[-1]]
    outside = 0.0  # [s] spent in on_chunk
    try:
        g, first = 1, 0  # next global sample to fill; global index of the buffer's row 0
        while g < n_total:
            end = min(first + n_buf, n_total)  # the buffer holds global samples [first, end)
            change = pending.pop(0) if pending and pending[0][3] <= end else None
            stop = change[3] if change else end  # samples up to and at a change's time
            a, b = g - first, stop - first
            integrator.advance(t_out[g:stop], Y[a:b], direction[a:b], previous[a:b], switched[a:b])
            if integrator.ended:  # the reversals asked for: the samples end here
                g = n_total = g + integrator.filled
                change, end = None, g
            else:
                g = stop
            if change is not None:
                t_change, packed, states, _ = change
                if integrator.t < t_change:  # between two samples: integrate to the change itself
                    integrator.advance_to(t_change)
                integrator.change_parameters(packed, states)
            if chunked and g == end:
                handed = _time.perf_counter()
                on_chunk(first, Y[:g - first], direction[:g - first], previous[:g - first], switched[:g - first],
                         integrator.reversal_times)
                outside += _time.perf_counter() - handed  # the caller's time is not the solver's
                first = g
        out.t = t_out[:n_total]
        if not chunked:
            out.y, out.direction = Y[:n_total], direction[:n_total]
            out.previous_direction, out.switch_time = previous[:n_total], switched[:n_total]
        out.statistics = integrator.statistics()
        out.statistics["wall_time_s"] -= outside
        out.quadratures = integrator.quadratures.copy()
        out.final_state = np.concatenate([integrator.y, integrator.quadratures])
        out.final_modes = integrator.modes.copy()
    except SolverError as exc:
        integrator.close()
        raise SolverError(f"{exc}{_cvode_said(integrator.solver.messages())}") from None
    finally:
        integrator.close()
    out.warnings = integrator.solver.messages()
    for message in out.warnings:
        _LOG.info("%s", message)
    out.trigger_times = integrator.trigger_times
    out.reversal_times = integrator.reversal_times
    out.reversal_quadratures = integrator.reversal_quadratures
    if not chunked and not np.all(np.isfinite(Y)):
        mode, advice = _situation(integrator.buffer, system.layout)
        raise SolverError(f"solver returned non-finite states with {mode}; {advice}{_cvode_said(out.warnings)}")
    return out


def _input_problem(y0, rtol, atol, system) -> str:
    """What is wrong with the initial state or the tolerances, with advice ('' if nothing)."""
    sizes = (system.n_states, system.n_states + len(system.quadratures))  # states, or states + integrals
    if y0.shape not in [(n,) for n in sizes]:
        return (f"the initial state has shape {y0.shape}, not ({sizes[0]},) or ({sizes[1]},); build it with "
                f"model.derived.initial_state")
    bad = [s.name for s, value in zip(system.states + system.quadratures, y0) if not np.isfinite(value)]
    if bad:
        return f"the initial state is not finite in {', '.join(bad)}; {ADVICE}"
    if not (np.isfinite(rtol) and np.all(np.isfinite(atol))):
        return f"the tolerances are not finite (rtol = {rtol!r}); {TOLERANCE_ADVICE}"
    return ""


def _cvode_said(messages: list[str]) -> str:
    """"; CVODE warned 5 times, last: ..." for an error report, or ""."""
    if not messages:
        return ""
    return f"; CVODE warned {len(messages)} time{'s' if len(messages) > 1 else ''}, last: {messages[-1]}"
