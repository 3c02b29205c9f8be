"""``alpc performance``: the car's standard performance tests (alpc.analysis.performance) on a full
tank: 0-30 and 0-50 km/h times, the top speed held for 60 s and the steepest grade held at
20 km/h, written as ``performance.json``, ``performance.png`` and ``parameters.toml``."""
from __future__ import annotations

import json
import math
import sys

from alpc.cli.options import add_force_option, add_parameter_options


def register(sub) -> None:
    perf = sub.add_parser("performance", help="the car's performance tests: 0-50 km/h, top speed, gradeability",
                          description="Drive a car's parameter set (default city-car) through the standard "
                                      "performance tests on a full tank: the time from rest to 30 and 50 km/h at full "
                                      "command, the top speed held for 60 s on the flat, and the steepest grade held "
                                      "at 20 km/h for 60 s (bisection to 0.25 %%).")
    add_parameter_options(perf, default="city-car")
    perf.add_argument("--out", default="alpc-performance",
                      help="output folder (default alpc-performance); a used one needs --force")
    add_force_option(perf)
    perf.add_argument("--no-plot", action="store_true", help="skip the figure")
    perf.set_defaults(func=_cmd_performance)


def run_tests(pset, on_drive=None) -> dict:
    """Every metric of alpc.analysis.performance.METRICS for ``pset`` (a car's parameter set), and
    the drives behind them (``"drives"``: {name: Result}); ``on_drive(name)`` before each drive."""
    from alpc.analysis import performance as P
    from alpc.models.car import DriveScenario
    from alpc.simulation import simulate
    from alpc.studies.acceleration import full_command_drive

    def drive(name, cycle, stops, initial_speed=0.0):
        if on_drive is not None:
            on_drive(name)
        return simulate(pset, DriveScenario(cycle, 1, output_step=P.FULL_COMMAND_STEP, stops=stops,
                                            initial_speed=initial_speed))

    if on_drive is not None:
        on_drive("full command")
    full, out = full_command_drive(pset)  # the acceleration drive of a sweep with [drive] acceleration = true
    top_start, _ = out.pop("top_speed_window")
    drives = {"full command": full}

    def holds(grade):  # within the lower band for the whole hold (SAE J2951's band, as a range run ends)
        from alpc.analysis.trace import trace_lost_time

        result = drive(f"{P.GRADE_SPEED:g} km/h on {grade:g} %", P.hold_cycle(grade), False, P.GRADE_SPEED * P.KMH)
        drives[grade] = result
        return (trace_lost_time(result.t, result["vehicle_speed"], result["reference_speed"]) is None
                and result.summary()["end_reason"] == "cycle_done")

    lo, hi = 0.0, P.MAX_GRADE_PERCENT
    if not holds(lo):
        grade = None
    elif holds(hi):
        grade = hi
    else:
        while hi - lo > P.GRADE_RESOLUTION:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if holds(mid) else (lo, mid)
        grade = lo
    out["gradeability"] = grade
    out["gradeability_angle"] = None if grade is None else math.degrees(math.atan(grade / 100.0))
    out["drives"] = drives
    out["top_speed_window"] = (top_start, top_start + P.HOLD_TIME)
    out["steeper_grade"] = None if grade is None or grade >= P.MAX_GRADE_PERCENT else hi
    return out


def _cmd_performance(args) -> int:
    from pathlib import Path

    from alpc.analysis.performance import METRICS
    from alpc.cli.options import load_parameters
    from alpc.errors import ParameterError
    from alpc.io.outputs import staged_output
    from alpc.models import model_of
    from alpc.version import __version__

    pset = load_parameters(args)
    if model_of(pset).name != "car":
        raise ParameterError(f"parameter set {pset.label!r} is for the {model_of(pset).name} model; alpc performance "
                             f"tests a car's set (such as city-car)")
    with staged_output(args.out, force=args.force) as stage:
        results = run_tests(pset, on_drive=lambda name: print(f"alpc performance: {name}", file=sys.stderr))
        summary = {m.name: results[m.name] for m in METRICS}
        summary.update(units={m.name: m.unit for m in METRICS}, parameter_set=pset.label, alpc_version=__version__,
                       hold_time=60.0, grade_speed=20.0)
        (Path(stage) / "performance.json").write_text(json.dumps(summary, indent=2) + "\n")
        (Path(stage) / "parameters.toml").write_text(pset.to_toml())
        files = ["performance.json", "parameters.toml"]
        if not args.no_plot:
            from alpc.io.report import figure_png
            from alpc.plotting.drive import plot_performance

            (Path(stage) / "performance.png").write_bytes(figure_png(plot_performance(results).figure))
            files.append("performance.png")

    def g(value, spec):
        return "-" if value is None else format(value, spec)

    print(f"alpc {__version__}: performance of '{pset.label}' (full tank)")
    print(f"  0-30 km/h {g(summary['acceleration_time_30'], '.1f')} s, 0-50 km/h {g(summary['acceleration_time_50'], '.1f')}"
          f" s; top speed held for 60 s {summary['top_speed']:.1f} km/h; steepest grade held at 20 km/h "
          f"{g(summary['gradeability'], '.2f')} % ({g(summary['gradeability_angle'], '.1f')} deg)")
    print(f"  wrote {args.out}/" + ", ".join(files))
    return 0
