"""Every runtime dependency declared in pyproject.toml is imported somewhere in src/alpc, so no
package is installed for nothing (lmfit was, while the calibration calls scipy directly).
Oracle: the declared list (read with tomllib) against the imports found by parsing every module
(ast; a ``find_spec("name")`` call counts as a use, since the solver locates the SUNDIALS
libraries in the sksundae package without importing it), through the distribution-name ->
import-name map below."""
import ast
import re
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "alpc"

#: distribution name -> the module the code imports, where they differ
IMPORT_NAME = {"scikit-sundae": "sksundae"}


def declared() -> list[str]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return [re.match(r"[A-Za-z0-9_.\-]+", req).group(0).lower() for req in data["project"]["dependencies"]]


def imported_top_level() -> set[str]:
    names = set()
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
            elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "find_spec"
                  and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
                names.add(node.args[0].value.split(".")[0])
    return names


def unused(distributions, found) -> list[str]:
    return [d for d in distributions if IMPORT_NAME.get(d, d.replace("-", "_")) not in found]


def test_every_declared_dependency_is_imported():
    missing = unused(declared(), imported_top_level())
    assert not missing, f"declared in pyproject.toml but imported nowhere in src/alpc: {missing}"


def test_the_check_sees_the_known_imports_and_reports_an_unused_one():
    """Oracle: modules known to import them (solver/sundials.py sksundae by find_spec, io/outputs.py pyarrow,
    io/files.py tomli on Python < 3.11), and lmfit, which nothing imports, reported as unused."""
    found = imported_top_level()
    assert {"sksundae", "pyarrow", "tomli", "numpy", "distributed"} <= found
    assert unused(["scikit-sundae", "lmfit", "numpy"], found) == ["lmfit"]
    assert "lmfit" not in declared()
