"""``alpc sweep SPEC.toml``: a grid, Latin hypercube or list of designs, locally or on Dask.

A thin shell over :func:`alpc.studies.spec.read_sweep_spec` and :func:`alpc.studies.runner.run_designs`.
Bad input (spec, options) is rejected before any run with one line and exit code 2.
"""
from __future__ import annotations

from alpc.io.progress import enabled as progress_enabled
from alpc.cli.options import add_force_option, add_runner_options, count, time_value

import shutil
import sys
from pathlib import Path

from alpc.errors import ParameterError, ScenarioError, WorkerDiedError


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="run a grid, Latin hypercube or list of designs from a TOML spec",
                              description="Run every design of a sweep spec (docs/sweeps.md) and write one "
                                          "tidy table: sweep.csv and sweep.parquet in --out.")
    p.add_argument("spec", help="sweep spec (TOML): [sweep] method, base, samples, seed; [parameters] ranges")
    add_runner_options(p)
    p.add_argument("--out", default="alpc-sweep", help="output folder with the store and tables (default alpc-sweep)")
    p.add_argument("--resume", action="store_true", help="continue the interrupted sweep stored in --out")
    add_force_option(p, resumable=True)
    p.add_argument("--duration", help="simulated time per design, overriding the spec (default 30s)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (shown on a terminal; ALPC_PROGRESS=1: anywhere)")
    p.add_argument("--strict", action="store_true", help="refuse the sweep when a design breaks a rule between "
                   "parameters (default: keep it as a row with status invalid)")
    p.add_argument("--dry-run", action="store_true", help="check the spec and every design, run nothing")
    p.set_defaults(func=cmd_sweep)


def _check_before_clearing(spec, args, workers, dask_local) -> None:
    """Everything the sweep checks before its store exists, done before ``--force`` removes the
    old sweep: the designs (with ``--strict``), the executor options, the scheduler (reached and
    left again) and the folder not in use by a running sweep. Nothing is removed before all pass."""
    from alpc.studies.runner import check_executor, connect_scheduler, prepare_designs
    from alpc.studies.store import check_not_running

    try:
        prepare_designs(spec.base, spec.designs, strict=args.strict)  # every design valid
    except (ParameterError, ScenarioError) as exc:
        raise type(exc)(f"{spec.origin}: {exc}") from None
    check_executor(workers, args.scheduler, dask_local)
    if args.scheduler:
        connect_scheduler(args.scheduler).close()
    check_not_running(args.out)


def cmd_sweep(args) -> int:
    from alpc.studies.runner import prepare_designs, run_designs
    from alpc.studies.spec import read_sweep_spec

    workers, dask_local = count(args.workers, "--workers"), count(args.dask_local, "--dask-local")
    duration = None if args.duration is None else time_value(args.duration, "--duration")

    spec = read_sweep_spec(args.spec, duration=duration)
    how = f"{spec.method}" + (f", {spec.samples} samples, seed {spec.seed}" if spec.method == "lhs" else "")
    names = ", ".join(r.name for r in spec.parameters)
    if args.dry_run:
        try:
            _, prepared = prepare_designs(spec.base, spec.designs, strict=args.strict)
        except (ParameterError, ScenarioError) as exc:
            raise type(exc)(f"{spec.origin}: {exc}") from None
        invalid = [d for d in prepared if d.invalid]
        verdict = "all valid" if not invalid else (f"{len(invalid)} invalid (they break a rule between parameters and "
                                                   f"will be rows with status invalid; first: design {invalid[0].position})")
        print(f"alpc sweep {spec.origin}: {len(spec.designs)} designs ({how}) over {names}; base set "
              f"'{spec.base.label}', {spec.scenario.describe()} each; {verdict} (dry run, nothing run)")
        return 0
    if args.force and args.resume:
        raise ScenarioError("--force replaces the sweep stored in --out and --resume continues it: give one")
    from alpc.io.outputs import check_output_folder, clear_output_folder

    check_output_folder(args.out, force=args.force, resume=args.resume, resumable=True)
    if args.force:  # the store is written as designs finish (for --resume), so it cannot be staged
        _check_before_clearing(spec, args, workers, dask_local)
        clear_output_folder(args.out)
    try:
        frame = run_designs(spec.base, list(spec.designs), spec.scenario, workers=workers, scheduler=args.scheduler,
                            dask_local=dask_local, out_dir=args.out, resume=args.resume,
                            progress=progress_enabled(not args.no_progress), strict=args.strict)
    except (ParameterError, ScenarioError) as exc:
        raise type(exc)(f"{spec.origin}: {exc}") from None
    except WorkerDiedError as exc:  # not the solver's fault: say what happened (exit 3, as a failed run)
        print(f"alpc: worker died: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        from alpc.studies.store import read_store

        done = len(read_store(args.out))
        print(f"alpc sweep: interrupted; {done} of {len(spec.designs)} designs are stored in {args.out}: "
              f"continue with --resume", file=sys.stderr)
        return 130
    try:
        shutil.copyfile(args.spec, Path(args.out) / "sweep-spec.toml")
    except OSError as exc:
        raise ScenarioError(f"cannot copy the spec into {args.out}: {exc.strerror or exc}; the tables are "
                            f"written") from None
    ok = int((frame["status"] == "ok").sum())
    failed = frame[frame["status"] != "ok"]
    invalid = int((frame["status"] == "invalid").sum())
    attrs = frame.attrs
    resumed = f", {attrs['resumed']} taken from the store" if attrs.get("resumed") else ""
    print(f"alpc sweep {spec.origin}: {len(frame)} designs ({how}) over {names}: {ok} ok, "
          f"{len(failed) - invalid} failed, {invalid} invalid{resumed}; {attrs['ran']} run in {attrs['seconds']:.1f} s")
    if len(failed):
        first = failed.iloc[0]
        what = "first invalid design" if first["status"] == "invalid" else "first failure"
        print(f"  {what}: design {first['design_id']}: {first['message']}", file=sys.stderr)
    print(f"  wrote {args.out}/sweep.csv, sweep.parquet, sweep.json")
    return 0
