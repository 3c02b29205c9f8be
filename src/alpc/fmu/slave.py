"""The convertor as an FMI 2.0 co-simulation slave (pythonfmu's ``Fmi2Slave``).

``do_step`` advances the same compiled model and CVODE integrator as ``alpc simulate``
(:class:`alpc.solver.Integrator`): the integrator and its state live from one step to the
next, valve reversals are handled inside a step, and an input change restarts CVODE at the step
boundary, exactly as an input schedule does in ``alpc simulate``. A failure returns an error
status with the solver's (or the parameter's) message in the FMU log; no value is made up.

A refused call (an input out of range or NaN, a NaN or negative step, a step back in time, a step
after ``terminate``) raises here, which pythonfmu's C wrapper returns as ``fmi2Fatal`` (its only
error status for a Python exception; docs/fmu.md "Failures"), and the instance survives every
later call: ``doStep`` fails again with the same message, ``getReal`` gives the last good values,
``reset`` starts the run afresh and ``freeInstance`` frees it. That needs a fence around
pythonfmu (up to 0.7): its wrapper releases the instance, its class and its log queue when a call
raises, but keeps using them and releases them once more when the instance is reset or freed, so
the next call or ``freeInstance`` crashed the host (SIGSEGV). :func:`_survives_the_wrapper` gives
each of them one more reference for every exception it lets through, owned by nobody: the wrapper's
extra release takes it back, so the counts balance and the slave is freed when the wrapper frees it.
(Holding them in a Python list instead left that list pointing at freed objects, which corrupted the
heap at the host's exit.)

A second fence is for pythonfmu's Linux binary at the host's exit: the C runtime destroys its static
interpreter guard (a ``std::shared_ptr``) and then the binary's ELF destructor,
``finalizePythonInterpreter``, assigns to it again and releases the freed block once more, which
now and then ends the host with glibc's "corrupted double-linked list" after its last call.
:func:`_release_wrapper_state_at_exit` calls that exported function from Python's own exit, so
both later steps find the guard empty.
"""
from __future__ import annotations

import atexit
import ctypes
import functools
import math
import os
import sys
import threading
from pathlib import Path

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status
from pythonfmu.default_experiment import DefaultExperiment

from alpc.errors import AlpcError, ScenarioError
from alpc.fmu.variables import INPUT_PORTS, OUTPUT_PORTS, PARAMETER_PORTS, UNITS
from alpc.model import layout as L
from alpc.model.derived import initial_state, input_states, pack
from alpc.models import CONVERTOR
from alpc.model.system import evaluate
from alpc.parameters import load_parameter_set
from alpc.version import __version__

PARAMETER_FILE = "parameters.toml"  # the baked-in set, in the FMU's resources folder
STEP_TIME_TOLERANCE = 1e-9  # [s] a step must start where the last one ended
_STATE_OUTPUTS = tuple((p.name, p.state) for p in OUTPUT_PORTS if p.state >= 0)
_SIGNAL_OUTPUTS = tuple((p.name, p.signal) for p in OUTPUT_PORTS if p.signal >= 0)
_SETS: dict = {}  # parameter-file text -> ParameterSet: instances of one FMU parse it once


def _wrapper_releases_on_exception() -> bool:
    """True for the pythonfmu versions whose C wrapper (``PySlaveInstance::handle_py_exception``
    calls ``cleanPyObject``) drops its references to the slave, its class and its log queue when a
    call raises, without forgetting the pointers: 0.7.0 and before. A later version is assumed the
    same until checked (``tests/integration/test_fmu_survives.py`` shows the crash without this)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        major, minor = (int(part) for part in version("pythonfmu").split(".")[:2])
    except (PackageNotFoundError, ValueError):
        return True
    return (major, minor) < (0, 8)


#: The fence: one reference more per exception (see the module docstring); a test child turns it
#: off to show the crash it prevents.
HOLD_AFTER_EXCEPTION = _wrapper_releases_on_exception()


#: The exit fence (module docstring); a test child turns it off to show what it prevents.
RELEASE_AT_EXIT = HOLD_AFTER_EXCEPTION and sys.platform.startswith("linux")
_LOADED_BINARIES: dict = {}  # the FMU binary's path -> a ctypes handle to it (held until exit)


def _release_wrapper_state_at_exit(resources) -> None:
    """Remember the pythonfmu binary that loaded this FMU (``binaries/linux64/*.so`` beside its
    ``resources`` folder), if it is loaded and exports ``finalizePythonInterpreter``, so that
    :func:`_release_at_exit` calls it once when Python exits. A slave made directly in Python (no
    binary loaded) has nothing to release."""
    if not RELEASE_AT_EXIT or not resources:
        return
    for path in sorted((Path(resources).parent / "binaries" / "linux64").glob("*.so")):
        key = str(path.resolve())
        if key in _LOADED_BINARIES:
            continue
        try:  # RTLD_NOLOAD: a handle only to a binary the host has loaded, never a second copy
            library = ctypes.CDLL(key, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:
            continue
        if hasattr(library, "finalizePythonInterpreter"):
            if not _LOADED_BINARIES:
                atexit.register(_release_at_exit)
            _LOADED_BINARIES[key] = library


def _release_at_exit() -> None:
    """Empty each loaded binary's interpreter guard before the C runtime's exit handlers run. Only
    in a host whose Python runs on the process's main thread (a Python host, where the guard does
    not own the interpreter); where the binary started Python itself, Python exits inside that
    guard's own destructor, on its worker thread, and must be left to it."""
    if not RELEASE_AT_EXIT or threading.get_native_id() != os.getpid():
        return
    for library in _LOADED_BINARIES.values():
        library.finalizePythonInterpreter()


def _give_the_wrapper_a_reference(obj) -> None:
    """One strong reference to ``obj`` that no Python object owns (``Py_IncRef``, CPython's public
    C API): the one that pythonfmu's wrapper releases in ``handle_py_exception`` without owning it."""
    if obj is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def _survives_the_wrapper(method):
    """Every call pythonfmu's wrapper makes on a slave goes through this: an exception passes on
    (the wrapper turns it into an error status) after each object the wrapper will release for it
    (the slave, its class, its log queue) has one reference more, so they stay valid for the
    wrapper's later calls and are freed by its last release (the integrator's memory is freed at
    once when a run fails, :meth:`ConvertorSlave._fail`)."""
    @functools.wraps(method)
    def call(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except BaseException:
            if HOLD_AFTER_EXCEPTION:
                for obj in (self, type(self), getattr(self, "log_queue", None)):
                    _give_the_wrapper_a_reference(obj)
            raise

    return call


def _baked_set(path: Path):
    """The FMU's parameter set, read once per process for each file content (sets are immutable)."""
    text = path.read_text(encoding="utf-8")
    if text not in _SETS:
        _SETS[text] = load_parameter_set(path)
    return _SETS[text]


class UnitReal(Real):
    """pythonfmu's Real with the FMI ``unit`` attribute (pythonfmu 0.7 writes none)."""

    def __init__(self, name: str, unit: str = "", **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        if self.unit:
            node.find("Real").set("unit", self.unit)
        return node


class ConvertorSlave(Fmi2Slave):
    """The ALPC convertor with the parameter set in ``resources/parameters.toml``."""

    author = "alpc"
    description = (f"Air-liquid pressurization convertor (alpc {__version__}): pneumatic piston, 5/2 valve, "
                   f"hydraulic pistons, motor and load. Needs Python with alpc installed where it runs "
                   f"(pip install 'alpc-sim[fmu]').")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3, tolerance=1e-6)
    built_with = __version__

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = Path(self.resources or ".")
        _release_wrapper_state_at_exit(self.resources)
        self._base = _baked_set(resources / PARAMETER_FILE)
        self._values = {p.name: float(self._base[p.parameter]) for p in PARAMETER_PORTS + INPUT_PORTS}
        self._integrator = None
        self._scratch = (np.empty(L.N_SIGNALS), np.empty(L.N_STATES), np.empty(L.N_QUAD))
        self._failed = ""
        self._terminated = False
        self._rtol = type(self).default_experiment.tolerance
        self._t_start = 0.0
        y0 = initial_state(self._base)
        self._outputs = {p.name: float(y0[p.state]) if p.state >= 0 else 0.0 for p in OUTPUT_PORTS}
        self._outputs["valve_direction"] = 1
        for port in PARAMETER_PORTS:
            self.register_variable(self._real(port, causality=Fmi2Causality.parameter,
                                              variability=Fmi2Variability.fixed), nested=False)
        for port in INPUT_PORTS:
            self.register_variable(self._real(port, causality=Fmi2Causality.input,
                                              variability=Fmi2Variability.continuous), nested=False)
        for port in OUTPUT_PORTS:
            getter = (lambda name=port.name: self._outputs[name])
            if port.name == "valve_direction":
                variable = Integer(port.name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                   description=port.description, getter=getter)
            else:
                variable = UnitReal(port.name, unit=port.unit, causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous, description=port.description,
                                    getter=getter)
            self.register_variable(variable, nested=False)
        if self.built_with != __version__:
            self.log(f"this FMU was built with alpc {self.built_with}; running with alpc {__version__}",
                     Fmi2Status.warning)

    def _real(self, port, **kwargs) -> UnitReal:
        def setter(value, name=port.name):
            self._values[name] = float(value)

        return UnitReal(port.name, unit=port.unit, description=port.description,
                        getter=lambda name=port.name: self._values[name], setter=setter, **kwargs)

    def to_xml(self, model_options=dict()):
        """The model description, with the units of the variables defined (FMI 2 UnitDefinitions
        come right after CoSimulation)."""
        from xml.etree.ElementTree import Element, SubElement

        root = super().to_xml(model_options)
        units = Element("UnitDefinitions")
        for name, exponents in UNITS.items():
            SubElement(SubElement(units, "Unit", name=name), "BaseUnit", {k: str(v) for k, v in exponents.items()})
        position = [child.tag for child in root].index("CoSimulation") + 1
        root.insert(position, units)
        # the outputs are calculated at initialisation, so FMI 2 wants them as initial unknowns too
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                SubElement(initial, "Unknown", index=unknown.get("index"))
        return root

    # --- FMI calls ------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t_start = float(start_time or 0.0)
        if tolerance:
            self._rtol = float(tolerance)

    def exit_initialization_mode(self):
        """Build the run's parameter set (the importer's values, validated as alpc validates any
        set) and start the integrator; a bad value is refused here with the parameter's message."""
        try:
            pset = self._parameter_set(f"FMU parameters of {self.instance_name}")
            from alpc.simulation import Scenario
            from alpc.solver import Integrator

            scenario = Scenario(duration=1.0, rtol=self._rtol)  # validates the tolerance like alpc simulate
            self._applied = {p.name: self._values[p.name] for p in INPUT_PORTS}
            self._pset = pset
            self._integrator = Integrator(CONVERTOR.system, CONVERTOR.pack(pset, scenario), initial_state(pset),
                                          self._t_start, rtol=scenario.rtol, atol_scale=scenario.atol,
                                          max_steps=scenario.max_steps)
            self._update_outputs(self._t_start)
        except AlpcError as exc:
            self._fail(f"initialisation refused: {exc}")
            raise

    def do_step(self, current_time, step_size):
        """Advance from ``current_time`` by ``step_size`` [s]. A failure logs the message at error
        status and raises, which pythonfmu returns as an error status (fmi2Fatal) that the
        master cannot overlook; returning False would give fmi2Discard, which FMPy treats as a
        quiet early end of the run."""
        if self._failed or self._integrator is None:
            message = self._failed or ("do_step after terminate: the run has ended; reset the instance "
                                       "(fmi2Reset) to run again" if self._terminated else
                                       "do_step called before initialisation")
            self.log(message, Fmi2Status.error)
            raise ScenarioError(message)
        try:
            if not (math.isfinite(current_time) and math.isfinite(step_size)) or step_size <= 0.0:
                raise ScenarioError("the time and the step must be finite numbers, the step > 0 s")
            if abs(current_time - self._integrator.t) > STEP_TIME_TOLERANCE * max(1.0, abs(current_time)):
                raise ScenarioError(f"the FMU is at t = {self._integrator.t:.9g} s (it cannot go back or skip)")
            self._apply_inputs(current_time)
            t_end = current_time + step_size
            self._integrator.advance_to(t_end)
            self._update_outputs(t_end)
            return True
        except AlpcError as exc:
            self._fail(f"do_step from t = {current_time:.9g} s by {step_size:.9g} s failed: {exc}")
            raise

    def terminate(self):
        self._terminated = True
        if self._integrator is not None:
            self._integrator.close()
            self._integrator = None

    def _get_fmu_state(self):
        raise ScenarioError("the alpc convertor FMU cannot get or set its state (canGetAndSetFMUstate = false)")

    def _set_fmu_state(self, state):
        raise ScenarioError("the alpc convertor FMU cannot get or set its state (canGetAndSetFMUstate = false)")

    # --- helpers --------------------------------------------------------------------------
    def _parameter_set(self, origin: str):
        changes = {p.parameter: self._values[p.name] for p in PARAMETER_PORTS + INPUT_PORTS
                   if self._values[p.name] != self._base[p.parameter]}
        return self._base.with_values(changes, origin=origin) if changes else self._base

    def _apply_inputs(self, t):
        """An input that changed since the last step takes effect now: new packed parameters,
        CVODE restarted at ``t`` (alpc.solver.Integrator.change_parameters)."""
        now = {p.name: self._values[p.name] for p in INPUT_PORTS}
        if now == self._applied:
            return
        changes = {p.parameter: now[p.name] for p in INPUT_PORTS}
        self._pset = self._pset.with_values(changes, origin=f"FMU inputs at t = {t:.9g} s")
        self._integrator.change_parameters(pack(self._pset), input_states(self._pset))
        self._applied = now

    def _update_outputs(self, t):
        y = self._integrator.y
        P = self._integrator.buffer[:L.N_PARAMS]
        signals, dy, dq = self._scratch
        evaluate(t, y, P, dy, dq, signals)
        outputs = self._outputs
        for name, index in _STATE_OUTPUTS:
            outputs[name] = float(y[index])
        for name, index in _SIGNAL_OUTPUTS:
            outputs[name] = float(signals[index])
        outputs["valve_direction"] = int(self._integrator.modes[0])

    # pythonfmu's get_real/get_integer check every variable's class per call (an ABC isinstance);
    # the types are fixed at registration, so look the getters up once (same errors as pythonfmu)
    def get_real(self, vrs):
        getters = self._getters(Real)
        try:
            return [float(getters[vr]()) for vr in vrs]
        except KeyError as exc:
            raise TypeError(f"Variable with valueReference={exc.args[0]} is not of type Real!") from None

    def get_integer(self, vrs):
        getters = self._getters(Integer)
        try:
            return [int(getters[vr]()) for vr in vrs]
        except KeyError as exc:
            raise TypeError(f"Variable with valueReference={exc.args[0]} is not of type Integer!") from None

    def _getters(self, kind):
        cache = self.__dict__.setdefault("_getter_cache", {})
        if kind not in cache:
            cache[kind] = {vr: v.getter for vr, v in self.vars.items() if isinstance(v, kind)}
        return cache[kind]

    def _fail(self, message: str):
        self._failed = message
        self.log(message, Fmi2Status.error)
        if self._integrator is not None:  # the run cannot go on: free CVODE's memory now
            self._integrator.close()
            self._integrator = None


#: Every method pythonfmu's C wrapper calls on a slave (PySlaveInstance.cpp), each made safe.
_WRAPPER_CALLS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
                  "terminate", "get_real", "get_integer", "get_boolean", "get_string", "set_real", "set_integer",
                  "set_boolean", "set_string", "_get_fmu_state", "_set_fmu_state")
for _name in _WRAPPER_CALLS:
    setattr(ConvertorSlave, _name, _survives_the_wrapper(getattr(ConvertorSlave, _name)))
