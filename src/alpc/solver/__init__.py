"""The only importer of the integrator: SUNDIALS CVODE bindings (:mod:`.sundials`), the compiled
right-hand side, root and output-loop callbacks (:mod:`.callbacks`), and the thin adapter that
runs the valve's mode/event loop and fails loudly (:mod:`.integrate`: ``integrate`` for a
whole run, ``Integrator`` kept alive between calls for stepping, as the FMU does)."""
from alpc.solver.integrate import ADVICE, Integrator, SolverOutput, integrate

__all__ = ["ADVICE", "Integrator", "SolverOutput", "integrate"]
