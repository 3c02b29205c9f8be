"""Exception hierarchy: every error alpc raises on purpose is an :class:`AlpcError`.

The CLI maps :class:`ParameterError`, :class:`ScenarioError`, :class:`DataError`,
:class:`OutputError` and :class:`FigureError` to exit code 2 and :class:`SolverError` to exit
code 3, printing the message without a traceback.
"""


class AlpcError(Exception):
    """Base class of all deliberate alpc errors."""


class ParameterError(AlpcError, ValueError):
    """A parameter is unknown, has a wrong unit, or a non-physical or inconsistent value."""


class ScenarioError(AlpcError, ValueError):
    """The scenario (duration, output step, tolerances) is not valid.

    Made by :meth:`invalid`, it remembers the scenario field and what the value must be, so that
    the command line or a spec reader can say it again about the option or key the user wrote
    (:meth:`as_written`): ``--rtol = 0 must be ...``, not ``scenario rtol = 0.0 must be ...``."""

    def __init__(self, message: str = "", *, field: str | None = None, requirement: str | None = None):
        super().__init__(message)
        self.field, self.requirement = field, requirement

    @classmethod
    def invalid(cls, prefix: str, field: str, value, requirement: str) -> "ScenarioError":
        """``{prefix} {field} = {value!r} {requirement}``, e.g. "scenario rtol = 0.0 must be ..."."""
        return cls(f"{prefix} {field} = {value!r} {requirement}", field=field, requirement=requirement)

    def as_written(self, name: str, text, origin: str = "") -> "ScenarioError":
        """The same refusal about ``name = text``, the option or key and the value as the user wrote
        them; itself when it carries no requirement."""
        if not self.requirement:
            return self
        where = f" (from {origin})" if origin else ""
        return ScenarioError(f"{name} = {text} {self.requirement}{where}", field=self.field,
                             requirement=self.requirement)


class DataError(AlpcError, ValueError):
    """A measured data file or table cannot be used."""


class OutputError(AlpcError, ValueError):
    """An output folder cannot be used: it is a file, it holds an earlier run (and --force was not
    given), or it cannot be created."""


class SolverError(AlpcError, RuntimeError):
    """The integrator failed; the message says the time, the valve mode and what to try."""


class WorkerDiedError(SolverError):
    """A worker process of a sweep died (killed, or crashed outside Python) while running a
    design; the message names the design and says that ``--resume`` continues (exit code 3)."""


class FigureError(AlpcError):
    """A figure could not be drawn (its drawing failed, or the process drawing it died); the run's
    other files are then not put in place either (exit code 2)."""
