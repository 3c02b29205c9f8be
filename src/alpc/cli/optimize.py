"""``alpc optimize SPEC.toml | paper``: multi-objective design search (pymoo) on the sweep runner.

A thin shell over :mod:`alpc.studies.optimize_spec` and :func:`alpc.studies.optimize_report.optimise_to_folder`.
Bad input is rejected before any run with one line and exit code 2 (docs/optimisation.md).
"""
from __future__ import annotations

import sys

from alpc.io.progress import enabled as progress_enabled
from alpc.cli.options import add_runner_options, count, time_value


def register(subparsers) -> None:
    p = subparsers.add_parser("optimize", help="search designs for the best trade-off of design metrics (pymoo)",
                              description="Multi-objective optimisation (NSGA-II / NSGA-III, a GA for one "
                                          "objective) of an optimisation spec (docs/optimisation.md), or the "
                                          "built-in 'paper' problem; writes evaluations, the Pareto front, "
                                          "convergence, chosen.toml and a report into --out.")
    p.add_argument("spec", help="optimisation spec (TOML) or 'paper'")
    add_runner_options(p)
    p.add_argument("--out", default="alpc-optimize", help="output folder (default alpc-optimize)")
    p.add_argument("--resume", action="store_true", help="continue the interrupted optimisation stored in --out")
    p.add_argument("--duration", help="simulated time per design, overriding the spec")
    p.add_argument("--population", metavar="N", help="population size, overriding the spec")
    p.add_argument("--generations", metavar="N", help="generations, overriding the spec")
    p.add_argument("--no-progress", action="store_true", help="no progress bars (shown on a terminal; ALPC_PROGRESS=1: anywhere)")
    p.add_argument("--dry-run", action="store_true", help="check the spec, run nothing")
    p.add_argument("--verify", metavar="N", help="drive the N best designs again with the detailed convertor and "
                                                 "report the differences (a car searched with "
                                                 "convertor.fidelity = mean_value); writes verify.csv")
    p.set_defaults(func=cmd_optimize)


def cmd_optimize(args) -> int:
    from alpc.errors import ParameterError, ScenarioError
    from alpc.studies.optimize_spec import paper_spec, read_optimize_spec
    from alpc.studies.runner import check_executor

    workers, dask_local = count(args.workers, "--workers"), count(args.dask_local, "--dask-local")
    population, generations = count(args.population, "--population"), count(args.generations, "--generations")
    verify = count(args.verify, "--verify")
    duration = None if args.duration is None else time_value(args.duration, "--duration")
    paper = args.spec == "paper"
    if paper:
        spec = paper_spec(duration, population, generations)
    else:
        spec = read_optimize_spec(args.spec, duration=duration, population=population, generations=generations)
    check_executor(workers, args.scheduler, dask_local)
    if verify:
        from alpc.studies.verify import check_verify

        check_verify(spec)
    names = ", ".join(r.name for r in spec.parameters)
    objectives = ", ".join(f"{o.direction} {o.metric}" for o in spec.objectives)
    head = (f"alpc optimize {spec.origin}: {spec.method}, {spec.population} x {spec.generations} designs over "
            f"{names}; {objectives}; {spec.scenario.describe()} each")
    if args.dry_run:
        print(f"{head}; valid (dry run, nothing run)")
        return 0
    from alpc.studies.optimize_report import optimise_to_folder

    command = "alpc " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["optimize"] else f"alpc optimize {args.spec}"
    try:
        outcome = optimise_to_folder(spec, args.out, command, resume=args.resume, workers=workers,
                                     scheduler=args.scheduler, dask_local=dask_local,
                                     progress=progress_enabled(not args.no_progress), paper=paper)
    except (ParameterError, ScenarioError) as exc:
        raise type(exc)(f"{spec.origin}: {exc}") from None
    except KeyboardInterrupt:
        print(f"alpc optimize: interrupted; the finished designs are stored in {args.out}: continue with --resume",
              file=sys.stderr)
        return 130
    table = outcome.evaluations
    chosen = table.iloc[outcome.chosen]
    resumed = f", {outcome.attrs['resumed']} taken from the store" if outcome.attrs.get("resumed") else ""
    print(f"{head}: {len(table)} evaluated{resumed}, {int(outcome.feasible.sum())} feasible, "
          f"{int((table['status'] != 'ok').sum())} failed; front of {len(outcome.front)}; hypervolume "
          f"{outcome.convergence['hypervolume'].iloc[-1]:.4g}; chosen {chosen['design_id']}")
    print(f"  wrote {args.out}/evaluations.csv, pareto.csv, convergence.csv, chosen.toml, report.md, report.html")
    if verify:
        from pathlib import Path

        from alpc.studies.verify import verify_front

        checked = verify_front(spec, outcome, verify, workers=workers, scheduler=args.scheduler,
                               dask_local=dask_local, progress=progress_enabled(not args.no_progress))
        checked.to_csv(Path(args.out) / "verify.csv", index=False)
        differences = [c for c in checked.columns if c.endswith(" difference")]
        for _, row in checked.iterrows():
            print(f"  verify {row['design_id']}: " + ", ".join(
                f"{c.removesuffix(' difference')} {row[c]:+.2%}" for c in differences) + " (search / detailed - 1)")
        print(f"  wrote {args.out}/verify.csv ({len(checked)} designs driven again with the detailed convertor)")
    return 0
