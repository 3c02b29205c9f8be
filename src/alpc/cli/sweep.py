"""``alpc sweep SPEC.toml``: a grid, Latin hypercube or list of designs, locally or on Dask.

A thin shell over :func:`alpc.studies.spec.read_sweep_spec` and :func:`alpc.studies.runner.run_designs`.
Bad input (spec, options) is rejected before any run with one line and exit code 2.
"""
from __future__ import annotations

from alpc.cli.options import time_value

import shutil
import sys
from pathlib import Path

from alpc.errors import ParameterError, ScenarioError


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="run a grid, Latin hypercube or list of designs from a TOML spec",
                              description="Run every design of a sweep spec (docs/sweeps.md) and write one "
                                          "tidy table: sweep.csv and sweep.parquet in --out.")
    p.add_argument("spec", help="sweep spec (TOML): [sweep] method, base, samples, seed; [parameters] ranges")
    p.add_argument("--workers", metavar="N", help="local worker processes (default: all cores; 1: in this process)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask scheduler")
    p.add_argument("--dask-local", metavar="N", help="start a local Dask cluster of N worker processes")
    p.add_argument("--out", default="alpc-sweep", help="output folder with the store and tables (default alpc-sweep)")
    p.add_argument("--resume", action="store_true", help="continue the interrupted sweep stored in --out")
    p.add_argument("--duration", help="simulated time per design, overriding the spec (default 30s)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--dry-run", action="store_true", help="check the spec and every design, run nothing")
    p.set_defaults(func=cmd_sweep)


def _count(text, option: str) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise ScenarioError(f"{option} {text!r} must be a whole number") from None
    if value < 1:
        raise ScenarioError(f"{option} {text!r} must be >= 1")
    return value


def cmd_sweep(args) -> int:
    from alpc.studies.runner import prepare_designs, run_designs
    from alpc.studies.spec import read_sweep_spec

    workers, dask_local = _count(args.workers, "--workers"), _count(args.dask_local, "--dask-local")
    duration = None if args.duration is None else time_value(args.duration, "--duration")
    from alpc.vehicle.scenario import parse_drive_table

    spec = read_sweep_spec(args.spec, duration=duration, drive_parser=parse_drive_table)
    how = f"{spec.method}" + (f", {spec.samples} samples, seed {spec.seed}" if spec.method == "lhs" else "")
    names = ", ".join(r.name for r in spec.parameters)
    if args.dry_run:
        try:
            prepare_designs(spec.base, spec.designs)
        except (ParameterError, ScenarioError) as exc:
            raise type(exc)(f"{spec.origin}: {exc}") from None
        print(f"alpc sweep {spec.origin}: {len(spec.designs)} designs ({how}) over {names}; base set "
              f"'{spec.base.name}', {spec.scenario.duration:g} s each; all valid (dry run, nothing run)")
        return 0
    try:
        frame = run_designs(spec.base, list(spec.designs), spec.scenario, workers=workers, scheduler=args.scheduler,
                            dask_local=dask_local, out_dir=args.out, resume=args.resume,
                            progress=not args.no_progress)
    except (ParameterError, ScenarioError) as exc:
        raise type(exc)(f"{spec.origin}: {exc}") from None
    except KeyboardInterrupt:
        from alpc.studies.store import read_store

        done = len(read_store(args.out))
        print(f"alpc sweep: interrupted; {done} of {len(spec.designs)} designs are stored in {args.out}: "
              f"continue with --resume", file=sys.stderr)
        return 130
    shutil.copyfile(args.spec, Path(args.out) / "sweep-spec.toml")
    ok = int((frame["status"] == "ok").sum())
    failed = frame[frame["status"] != "ok"]
    attrs = frame.attrs
    resumed = f", {attrs['resumed']} taken from the store" if attrs.get("resumed") else ""
    print(f"alpc sweep {spec.origin}: {len(frame)} designs ({how}) over {names}: {ok} ok, {len(failed)} failed"
          f"{resumed}; {attrs['ran']} run in {attrs['seconds']:.1f} s")
    if len(failed):
        first = failed.iloc[0]
        print(f"  first failure: design {first['design_id']}: {first['message']}", file=sys.stderr)
    print(f"  wrote {args.out}/sweep.csv, sweep.parquet, sweep.json")
    return 0
