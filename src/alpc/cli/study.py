"""``alpc study``: the paper's four studies and report, or one study on any grid."""
from __future__ import annotations

import argparse
from pathlib import Path

from alpc.cli.options import add_force_option, count, time_value
from alpc.io.progress import enabled as progress_enabled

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
    p.add_argument("--workers", default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    p.add_argument("--dask-local", default=None, metavar="N", help="start a local Dask cluster of N workers")
    p.add_argument("--drive", metavar="CYCLE", help="drive each design in the car instead: a shipped cycle "
                                                    "(alpc cycles list), a CSV file or constant:SPEED:DURATION "
                                                    "(docs/drive.md#studies)")
    p.add_argument("--repeat", default=None, help="with --drive: N cycles, or until-empty (range; default 1)")
    p.add_argument("--params", default=None, help="with --drive: the car's parameter set (default city-car)")
    p.add_argument("--out", default="alpc-study", help="output folder (default alpc-study); a used one needs --force")
    add_force_option(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bars (shown on a terminal; "
                                                              "ALPC_PROGRESS=1: anywhere)")
    p.add_argument("--quiet", action="store_true", dest="no_progress", help=argparse.SUPPRESS)  # read until 0.3
    p.set_defaults(func=_cmd_study)


def _cmd_study(args) -> int:
    if args.drive is not None:
        return _cmd_drive_study(args)
    for option in ("repeat", "params"):
        if getattr(args, option) is not None:
            from alpc.errors import ScenarioError

            raise ScenarioError(f"--{option} goes with --drive (a study driven in the car); the paper's "
                                f"studies run the 'paper' set on its test bench")
    from alpc.errors import ScenarioError
    from alpc.io.outputs import staged_output, write_json
    from alpc.studies.paper import STUDIES, STUDY_DURATION, paper_values_si, parse_values, run_study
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
                                     workers=count(args.workers, "--workers"), scheduler=args.scheduler,
                                     dask_local=count(args.dask_local, "--dask-local"),
                                     progress=progress_enabled(not args.no_progress))
        for key, res in results.items():
            write_study_tables(res, stage / f"study_{key}")
        verdicts, missing = [], {}
        for key in keys:  # a study's verdict needs the paper's three values among those run
            res = results[key]
            if len(res.paper_values) == len(paper_values_si(res.study)):
                verdicts.append(VERDICTS[key](res))
            else:
                missing[key] = res.study
        if args.which == "paper":
            base_curve = results["stroke"].curves.get(0.9) or next(iter(results["stroke"].curves.values()))
            verdicts.append(verdict_waveform(base_curve))
        write_report(report_blocks(results, verdicts), stage, "report", "alpc: the paper's parameter studies")
        write_json(stage / "verdicts.json", [v.__dict__ for v in verdicts])
    for v in verdicts:
        print(f"{v.status:>18}: {v.claim}")
    for key, study in missing.items():
        shown = "/".join(f"{v:g}" for v in study.paper_values)
        print(f"{'no verdict':>18}: study {key}: the paper's values ({shown} {study.unit}) are not all among the "
              f"values run; add them to --values for the verdict of its claim")
    print(f"wrote {Path(args.out) / 'report.md'}, report.html and per-study tables and figures")
    return 0


def _cmd_drive_study(args) -> int:
    """``alpc study KEY --drive CYCLE``: each value of the study is one drive of the car."""
    import sys

    from alpc.errors import ScenarioError
    from alpc.io.outputs import staged_output
    from alpc.io.report import write_report
    from alpc.parameters import load_parameter_set
    from alpc.studies.drive_study import DRIVE_STUDIES, check_drive_study, drive_report_blocks
    from alpc.studies.paper import STUDIES, parse_values, run_study
    from alpc.models import CAR, model_of
    from alpc.studies.paper_report import write_study_tables

    if args.duration is not None:
        raise ScenarioError("--duration does not apply with --drive: a drive runs whole cycles (use --repeat)")
    if args.which == "paper" and args.values:
        raise ScenarioError("--values goes with one study (alpc study stroke --drive nedc --values 500mm:1500mm:6), "
                            "not with 'paper'")
    keys = list(DRIVE_STUDIES) if args.which == "paper" else [args.which]
    for key in keys:
        check_drive_study(key)
    from alpc.models.car import DriveScenario, parse_repeat

    repeat = parse_repeat(args.repeat if args.repeat is not None else 1, "--repeat")
    scenario = DriveScenario(args.drive, repeat)  # checked before any run
    base = load_parameter_set(args.params or CAR.default_set)
    if model_of(base) is not CAR:
        raise ScenarioError(f"--drive drives a car, but parameter set {base.label!r} is for the {model_of(base).name} "
                            f"model; give a car's set with --params (default {CAR.default_set})")
    values = {k: parse_values(STUDIES[k], args.values, base) if args.values else None for k in keys}
    command = "alpc " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["study"] else f"alpc study {args.which}"
    with staged_output(args.out, force=args.force) as stage:  # refuses a used folder before any run
        results = {key: run_study(key, values=values[key], fine=not args.no_fine, base=base,
                                  workers=count(args.workers, "--workers"), scheduler=args.scheduler,
                                  dask_local=count(args.dask_local, "--dask-local"), progress=progress_enabled(not args.no_progress),
                                  scenario=scenario) for key in keys}
        for key, res in results.items():
            write_study_tables(res, stage / f"study_{key}")
        write_report(drive_report_blocks(results, base.label, command), stage, "report",
                     "alpc: the paper's studies driven in the car")
    for key, res in results.items():
        ok = int((res.table["status"] == "ok").sum())
        print(f"{res.study.title}: {ok} of {len(res.table)} drives of {scenario.cycle} x {scenario.repeat} done")
    print(f"wrote {Path(args.out) / 'report.md'}, report.html and per-study tables and figures")
    return 0
