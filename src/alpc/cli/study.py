"""``alpc study``: the paper's four studies and report, or one study on any grid."""
from __future__ import annotations

from pathlib import Path

from alpc.cli.options import add_force_option, time_value

#: The keys of alpc.studies.paper.STUDIES, spelled here so that building the parser imports no
#: simulation (a unit test keeps the two equal).
STUDY_NAMES = ("stroke", "area_ratio", "orifice", "input_pressure")


def register(sub) -> None:
    p = sub.add_parser("study", help="the paper's parameter studies (Figures 7-22) with a report")
    p.add_argument("which", choices=["paper", *STUDY_NAMES], help="'paper' runs all four studies and the report")
    p.add_argument("--values", help="grid of one study: START:STOP:COUNT with units, e.g. "
                                    "500mm:1500mm:11, or a list, e.g. 700mm,900mm (area_ratio: plain numbers)")
    p.add_argument("--no-fine", action="store_true", help="only the paper's three values (no finer grid)")
    p.add_argument("--duration", default=None, help="simulated time per run (default 60s)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    p.add_argument("--dask-local", type=int, default=None, metavar="N", help="start a local Dask cluster of N workers")
    p.add_argument("--out", default="alpc-study", help="output folder (default alpc-study); a used one needs --force")
    add_force_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_cmd_study)


def _cmd_study(args) -> int:
    from alpc.errors import ScenarioError
    from alpc.io.outputs import staged_output, write_json
    from alpc.studies.paper import STUDIES, STUDY_DURATION, parse_values, run_study
    from alpc.io.report import write_report
    from alpc.studies.paper_report import VERDICTS, report_blocks, verdict_waveform, write_study_tables

    duration = time_value(args.duration, "--duration") if args.duration else STUDY_DURATION
    if args.which == "paper" and args.values:
        raise ScenarioError("--values goes with one study (alpc study stroke --values 500mm:1500mm:11), not with 'paper'")
    keys = list(STUDIES) if args.which == "paper" else [args.which]
    values = {k: parse_values(STUDIES[k], args.values) if args.values else None for k in keys}  # checked first
    with staged_output(args.out, force=args.force) as stage:  # refuses a used folder before any run
        results = {}
        for key in keys:
            results[key] = run_study(key, values=values[key], fine=not args.no_fine, duration=duration,
                                     workers=args.workers, scheduler=args.scheduler, dask_local=args.dask_local,
                                     progress=not args.quiet)
        for key, res in results.items():
            write_study_tables(res, stage / f"study_{key}")
        verdicts = []
        if args.which == "paper":
            verdicts = [VERDICTS[k](results[k]) for k in keys]
            base_curve = results["stroke"].curves.get(0.9) or next(iter(results["stroke"].curves.values()))
            verdicts.append(verdict_waveform(base_curve))
        write_report(report_blocks(results, verdicts), stage, "report", "alpc: the paper's parameter studies")
        write_json(stage / "verdicts.json", [v.__dict__ for v in verdicts])
    for v in verdicts:
        print(f"{v.status:>18}: {v.claim}")
    print(f"wrote {Path(args.out) / 'report.md'}, report.html and per-study tables and figures")
    return 0
