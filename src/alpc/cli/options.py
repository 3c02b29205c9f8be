"""Option parsing shared by every command group: times with units, numbers, and the parameter
set named by ``--params`` with its ``--set`` changes. Imports stay inside the functions so that
building the parser costs nothing."""
from __future__ import annotations


def time_value(text: str, option: str) -> float:
    """'20s', '500 ms', '20' (seconds) -> seconds."""
    from alpc.errors import ScenarioError
    from alpc.parameters.units import to_seconds

    return to_seconds(text, option, ScenarioError)


def number(text: str, option: str) -> float:
    """A plain finite number given to ``option`` (``1e-6``; not ``1_0``, ``inf`` or ``2**-20``)."""
    from alpc.errors import ScenarioError
    from alpc.parameters.units import QuantityTextError, check_value_text, read_number

    check_value_text(str(text).strip(), option, ScenarioError)
    try:
        return read_number(str(text))
    except QuantityTextError as exc:
        raise ScenarioError(f"{option} = {text!r} {exc}") from None


def add_parameter_options(parser, positional: bool = False, default: str = "paper") -> None:
    """``--params SET|FILE`` (or a positional one) and repeatable ``--set NAME=VALUE``."""
    text = f"built-in set name or TOML file (default: {default})"
    if positional:
        parser.add_argument("params", nargs="?", default=default, help=text)
    else:
        parser.add_argument("--params", default=default, help=text)
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="override a parameter, with units: --set convertor.stroke=1100mm (repeatable)")


def load_parameters(args):
    """The parameter set of ``args.params`` with the ``args.set`` changes applied."""
    from alpc.parameters import load_parameter_set, parse_assignment

    pset = load_parameter_set(args.params)
    changes = dict(parse_assignment(a) for a in args.set or [])
    if changes:
        pset = pset.with_values(changes, origin="--set", numbers_are_si=False)
    return pset


def check_out(args) -> None:
    """Refuse an empty ``--out`` (it would write into the current folder) for every command that
    has the option; called once by :func:`alpc.cli.main` after parsing."""
    from alpc.errors import ScenarioError

    if isinstance(getattr(args, "out", None), str) and not args.out.strip():
        raise ScenarioError("--out is empty; name an output folder (use --out . to write into the current folder)")


def add_force_option(parser, resumable: bool = False) -> None:
    """``--force``: the one rule of output folders (alpc.io.outputs.check_output_folder)."""
    extra = "; --resume continues it instead" if resumable else ""
    parser.add_argument("--force", action="store_true",
                        help=f"replace the content of a used --out folder (default: refuse it{extra})")


def add_runner_options(parser) -> None:
    """Where the designs run (the sweep runner): ``--workers``, ``--scheduler``, ``--dask-local``."""
    parser.add_argument("--workers", metavar="N", help="local worker processes (default: all cores; 1: in this process)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask scheduler")
    parser.add_argument("--dask-local", metavar="N", help="start a local Dask cluster of N worker processes")


def count(text, option: str, minimum: int = 1) -> int | None:
    """A whole number >= ``minimum`` given to ``option``, or None when the option is absent."""
    from alpc.errors import ScenarioError

    if text is None:
        return None
    shown = str(text).strip()
    if "_" in shown and shown.replace("_", "").isascii() and shown.replace("_", "").isdigit():
        raise ScenarioError(f"{option} = {text!r} has an underscore in its number; write {shown.replace('_', '')} "
                            f"if that is the count meant (digits only)")
    if not (shown.isascii() and shown.isdigit()) or len(shown) > 12:  # int() reads "1_0" as 10
        raise ScenarioError(f"{option} = {text!r} must be a whole number >= {minimum}")
    value = int(shown)
    if value < minimum:
        raise ScenarioError(f"{option} = {text!r} must be >= {minimum}")
    return value
