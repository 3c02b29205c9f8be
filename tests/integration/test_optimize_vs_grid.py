"""The optimiser against a dense grid on the model (benchmarks/bench_optimize.py, same code)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_optimize.py"


@pytest.mark.slow
def test_optimiser_reaches_95_percent_of_the_grid_hypervolume_with_fewer_runs():
    """Oracle: a 5 x 5 x 5 grid of area ratio, orifice and input pressure (125 runs of 15 s, as
    `alpc sweep` runs it). NSGA-II with 20 x 5 = 100 evaluations must reach at least 95 % of the
    grid front's hypervolume (both normalised by the two fronts' joint ideal and nadir, reference
    1.1) with fewer evaluations than the grid."""
    spec = importlib.util.spec_from_file_location("bench_optimize", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    result = bench.compare(points=5, population=20, generations=5, duration=15.0)
    assert result["evaluations"] < result["grid_designs"]
    assert result["hypervolume_ratio"] >= 0.95, result
