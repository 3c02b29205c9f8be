"""The ``alpc`` command: a thin shell over the Python API, one module per command group.

Exit codes: 0 success; 2 bad input (parameters, scenario, files), with one line on stderr and
nothing written; 3 solver failure, with the time, valve mode and advice, and nothing written;
130 interrupted (Ctrl-C), with nothing half-written.

Each command module has ``register(subparsers)`` and imports nothing heavy at module level, so
building the parser (``alpc --help``) costs no numba, pint or pandas.
"""
from __future__ import annotations

import argparse
import sys

from alpc.cli import data, drive, params, simulate, study, sweep
from alpc.errors import AlpcError, SolverError

EXIT_BAD_INPUT, EXIT_SOLVER, EXIT_INTERRUPTED = 2, 3, 130

COMMANDS = (simulate, params, study, sweep, data, drive)  # the order of `alpc --help`


def build_parser() -> argparse.ArgumentParser:
    from alpc.version import __version__

    parser = argparse.ArgumentParser(prog="alpc", description="Simulate a compressed-air power system "
                                     "with an air-liquid pressurization convertor (ALPC).")
    parser.add_argument("--version", action="version", version=f"alpc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SolverError as exc:
        print(f"alpc: solver error: {exc}", file=sys.stderr)
        return EXIT_SOLVER
    except AlpcError as exc:
        print(f"alpc: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("alpc: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
