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
    """The scenario (duration, output step, tolerances) is not valid."""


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
