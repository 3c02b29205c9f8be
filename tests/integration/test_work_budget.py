"""The work budget of the default scenario: a change that makes CVODE work much harder (a
stiffer or rougher right-hand side, a lost Jacobian, a broken restart) fails here even when the
results stay right and the wall time hides it on a fast machine."""
import pytest

from alpc.simulation import Scenario

# Measured on the default scenario (set `paper`, 30 s, rtol 1e-6, atol 1e-6, 1 ms output), alpc
# 0.2.0, SUNDIALS 7.9 from scikit-sundae 1.2.0, with `alpc simulate --no-plot` (summary.json, solver):
#   steps 15035, rhs_evaluations 20741, jacobian_rhs_evaluations 3530, jacobian_evaluations 417,
#   root_evaluations 45139, 10 reversals, with issue 19's structured Newton solver (the states'
#   Jacobian columns only, a colour of columns at a time: 8.5 right-hand sides per Jacobian
#   instead of 34). Before it (CVODE's dense solver, every column; ALPC_NEWTON=dense): 15126 / 20990 /
#   14314 / 421 / 45249 (the earlier cavitation guard needed 16172 / 23391 / 19890 / 585 / 46291).
# The budget is 1.5 times each: doubling the work fails, round-off differences between machines
# and compilers (a few per cent) do not. A change that lowers the work should lower the budget.
MEASURED = {"steps": 15035, "rhs_evaluations": 20741, "jacobian_rhs_evaluations": 3530,
            "jacobian_evaluations": 417, "root_evaluations": 45139}
BUDGET = {name: int(1.5 * value) for name, value in MEASURED.items()}


def test_default_scenario_is_the_measured_one(paper_run):
    """The budget is only meaningful for the scenario it was measured on."""
    assert paper_run.scenario == Scenario()
    assert paper_run.parameters.name == "paper"
    assert paper_run.statistics["reversals"] == 10


@pytest.mark.parametrize("counter", sorted(MEASURED))
def test_cvode_work_within_budget(paper_run, counter):
    """Oracle: the measured counts above. Budget: 1.5 x measured (steps <= 22552, right-hand-side
    evaluations <= 31111, Jacobian right-hand-side evaluations <= 5295, Jacobians <= 625, root
    evaluations <= 67708); and at least half of the measured work, since a run that suddenly needs
    far fewer steps at the same tolerance has most likely stopped resolving something."""
    used = paper_run.statistics[counter]
    assert used <= BUDGET[counter], f"{counter}: {used} > budget {BUDGET[counter]} (measured {MEASURED[counter]})"
    assert used >= MEASURED[counter] / 2, f"{counter}: {used} < half of the measured {MEASURED[counter]}"
