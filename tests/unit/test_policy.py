"""The test policy of tests/README.md, checked on the test sources themselves."""
import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]


def _raises_calls(tree):
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "raises"
                and isinstance(node.func.value, ast.Name) and node.func.value.id == "pytest"):
            yield node


def test_every_pytest_raises_says_which_error():
    """Oracle: the project's standard ('pytest.raises(..., match=...) always with a match'): an
    exception of the right class but for the wrong reason must not pass."""
    missing = [f"{path.relative_to(TESTS)}:{call.lineno}" for path in sorted(TESTS.rglob("test_*.py"))
               for call in _raises_calls(ast.parse(path.read_text()))
               if not any(k.arg == "match" for k in call.keywords)]
    assert not missing, f"pytest.raises without match= at {', '.join(missing)}"


def test_every_test_module_says_what_it_checks():
    """Every test module has a docstring saying what it checks (the per-test oracles are in the
    test docstrings; tests/README.md lists them per layer)."""
    undocumented = [str(p.relative_to(TESTS)) for p in sorted(TESTS.rglob("test_*.py"))
                    if ast.get_docstring(ast.parse(p.read_text())) is None]
    assert not undocumented, f"test modules without a docstring: {', '.join(undocumented)}"
