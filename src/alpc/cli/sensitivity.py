"""``alpc sensitivity SPEC.toml | paper``: Sobol' or Morris indices (SALib) of design metrics.

A thin shell over :mod:`alpc.studies.sensitivity` and :mod:`alpc.studies.sensitivity_report`. Bad
input: one line, exit 2, nothing run; failed designs in a Sobol' sample: exit 3 (docs/sensitivity.md).
"""
from __future__ import annotations

import sys

from alpc.io.progress import enabled as progress_enabled
from alpc.cli.options import add_runner_options, count, time_value


def register(subparsers) -> None:
    p = subparsers.add_parser("sensitivity", help="global sensitivity (Sobol', Morris) of design metrics",
                              description="Sobol' or Morris sensitivity indices (SALib) of design metrics over "
                                          "parameter ranges (docs/sensitivity.md), or the built-in 'paper' "
                                          "problem; writes indices, the sample table, a convergence check and a "
                                          "report into --out.")
    p.add_argument("spec", help="sensitivity spec (TOML) or 'paper'")
    add_runner_options(p)
    p.add_argument("--out", default="alpc-sensitivity", help="output folder (default alpc-sensitivity)")
    p.add_argument("--resume", action="store_true", help="continue the interrupted sample stored in --out")
    p.add_argument("--duration", help="simulated time per design, overriding the spec")
    p.add_argument("--samples", metavar="N", help="Sobol' base sample (power of two) or Morris trajectories")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (shown on a terminal; ALPC_PROGRESS=1: anywhere)")
    p.add_argument("--dry-run", action="store_true", help="check the spec, run nothing")
    p.set_defaults(func=cmd_sensitivity)


def cmd_sensitivity(args) -> int:
    from alpc.errors import ParameterError, ScenarioError
    from alpc.studies.runner import check_executor
    from alpc.studies.sensitivity import model_sample_size, paper_spec, read_sensitivity_spec

    workers, dask_local = count(args.workers, "--workers"), count(args.dask_local, "--dask-local")
    samples = count(args.samples, "--samples")
    duration = None if args.duration is None else time_value(args.duration, "--duration")
    paper = args.spec == "paper"
    if paper:
        spec = paper_spec(duration, samples)
    else:
        spec = read_sensitivity_spec(args.spec, duration, samples)
    check_executor(workers, args.scheduler, dask_local)
    head = (f"alpc sensitivity {spec.origin}: {spec.method}, {model_sample_size(spec)} runs over "
            f"{', '.join(r.name for r in spec.parameters)}; {spec.scenario.describe()} each")
    if args.dry_run:
        print(f"{head}; valid (dry run, nothing run)")
        return 0
    from alpc.studies.sensitivity_report import sensitivity_to_folder

    command = "alpc " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["sensitivity"] else f"alpc sensitivity {args.spec}"
    try:
        outcome = sensitivity_to_folder(spec, args.out, command, resume=args.resume, workers=workers,
                                        scheduler=args.scheduler, dask_local=dask_local,
                                        progress=progress_enabled(not args.no_progress), paper=paper)
    except (ParameterError, ScenarioError) as exc:
        raise type(exc)(f"{spec.origin}: {exc}") from None
    except KeyboardInterrupt:
        print(f"alpc sensitivity: interrupted; the finished designs are stored in {args.out}: continue with --resume",
              file=sys.stderr)
        return 130
    print(f"{head}: done")
    for note in outcome.warnings:
        print(f"  warning: {note}", file=sys.stderr)
    print(f"  wrote {args.out}/indices.csv, indices.parquet, sample.csv, convergence.csv, report.md, report.html")
    return 0
