"""The docstring examples of alpc run as tests (physics/, analysis/metrics.py, results.py, ...).

Why a test module and not ``--doctest-modules``: the suite runs against the installed package
(CI installs it with pip, not in place), and pytest's doctest collector would import
``src/alpc/...`` a second time beside it and fail with an import-path mismatch. Here the
modules are found by reading the installed package's sources for ``>>>`` (collection imports
nothing), and each one is imported only by its own test.
"""
import doctest
import importlib
import io
from pathlib import Path

import pytest

import alpc

PACKAGE = Path(alpc.__file__).resolve().parent


def _module_name(path: Path) -> str:
    parts = ("alpc",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = sorted(_module_name(p) for p in PACKAGE.rglob("*.py") if ">>>" in p.read_text(encoding="utf-8"))


def test_the_physics_examples_are_collected():
    """Oracle: the issue's finding (the physics doctests never ran): they are in the list now,
    with the signal statistics' worked examples."""
    assert {"alpc.physics.gas", "alpc.physics.smooth", "alpc.analysis.metrics"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    """Oracle: the worked examples written in the docstrings (closed-form values, e.g. the choked
    air flow through 25 mm^2 from 0.7 MPa abs). Tolerance: the printed repr, exactly."""
    module = importlib.import_module(name)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report = io.StringIO()
    for test in doctest.DocTestFinder().find(module, name):
        runner.run(test, out=report.write)
    outcome = runner.summarize(verbose=False)
    assert outcome.attempted > 0, f"{name} has '>>>' in its source but no example was found"
    assert outcome.failed == 0, report.getvalue()
