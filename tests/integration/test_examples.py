"""Examples run as tests (PyBaMM habit): they must keep working as the API changes."""
import runpy
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_simulate_paper_example(tmp_path):
    """Oracle: the paper's claim 1 direction (a longer stroke does not lower the mean torque;
    the prototype, docs/theory/expected_trends.md#prototype-reference-numbers, found +1 %) and the cycle period growing with the stroke."""
    module = runpy.run_path(str(EXAMPLES / "simulate_paper.py"))
    rows = module["main"](tmp_path)
    (_, t900, _, _, c900), (_, t1100, _, _, c1100) = rows
    assert t1100 >= t900 * 0.995
    assert c1100 > c900
    assert (tmp_path / "overview_1100mm.png").stat().st_size > 10_000
