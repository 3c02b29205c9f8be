"""Reading the project's small input files (parameter sets, sweep specs, mapping files) with one
error contract: a missing, unreadable or malformed file gives one line naming it."""
from __future__ import annotations

import json
from pathlib import Path

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib


def read_config(path, what: str, error: type[Exception]) -> dict:
    """Parse the TOML (or, for a .json name, JSON) file ``path``; ``what`` names it in messages
    ("parameter file x.toml"), ``error`` is the exception class raised."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{what} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{what} cannot be read: {exc}") from None
    is_json = path.suffix.lower() == ".json"
    try:
        return json.loads(text) if is_json else tomllib.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        raise error(f"{what} is not valid {'JSON' if is_json else 'TOML'}: {exc}") from None
    except RecursionError:  # the parsers recurse per nested [ or {: thousands of them exhaust the stack
        raise error(f"{what} is nested too deeply (thousands of levels of arrays or inline tables); "
                    f"a parameter file or spec needs no more than a few") from None
