"""Reading the project's small input files (parameter sets, sweep specs, mapping files) with one
error contract: a missing, unreadable or malformed file gives one line naming it."""
from __future__ import annotations

import json
from pathlib import Path

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib


#: The largest input file read [bytes]: a parameter file or spec is a few kB, a drive cycle or
#: input schedule a few MB. Anything larger (``/dev/zero``, a wrong file) is refused after reading
#: this much, never read until memory runs out.
MAX_FILE_BYTES = 64 * 2**20
CONFIG_FILE_BYTES = 16 * 2**20  # a parameter file, spec or mapping


def read_text(path, what: str, error: type[Exception], limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of ``path`` (a BOM dropped), at most ``limit`` bytes; a missing, unreadable,
    too large or non-UTF-8 file is one ``error`` naming it as ``what``."""
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except FileNotFoundError:
        raise error(f"{what} does not exist") from None
    except OSError as exc:
        raise error(f"{what} cannot be read: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise error(f"{what} is larger than {limit // 2**20} MB; it is not a file alpc reads (is it the "
                    f"right file?)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} is not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x}); save it "
                    f"as UTF-8") from None


def read_config(path, what: str, error: type[Exception], limit: int = CONFIG_FILE_BYTES) -> dict:
    """Parse the TOML (or, for a .json name, JSON) file ``path``; ``what`` names it in messages
    ("parameter file x.toml"), ``error`` is the exception class raised."""
    path = Path(path)
    text = read_text(path, what, error, limit)
    is_json = path.suffix.lower() == ".json"
    try:
        return json.loads(text) if is_json else tomllib.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        raise error(f"{what} is not valid {'JSON' if is_json else 'TOML'}: {exc}") from None
    except RecursionError:  # the parsers recurse per nested [ or {: thousands of them exhaust the stack
        raise error(f"{what} is nested too deeply (thousands of levels of arrays or inline tables); "
                    f"a parameter file or spec needs no more than a few") from None
