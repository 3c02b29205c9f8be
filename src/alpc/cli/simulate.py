"""``alpc simulate``: one run of the model the parameter set is for, written as time series,
summary, parameters and figures (the convertor's overview, the car's drive figures)."""
from __future__ import annotations

import dataclasses
import math
import sys

from alpc.cli.options import add_force_option, add_parameter_options, load_parameters, number, time_value
from alpc.io.progress import AFTER_S, TimeProgress, Waiting, enabled as progress_enabled

#: The scenario options: (option, scenario field, how its text is read). A model's scenario takes
#: those whose field it has; the others are refused, naming the model.
SCENARIO_OPTIONS = (("--duration", "duration", "time"), ("--output-step", "output_step", "time"),
                    ("--rtol", "rtol", "number"), ("--atol", "atol", "number"), ("--input", "inputs", "schedule"),
                    ("--cycles", "cycles", "count"),
                    ("--cycle", "cycle", "text"), ("--repeat", "repeat", "repeat"))


#: The options of one run, for every model: (flag, keyword arguments of argparse).
OPTIONS = (
    ("--duration", dict(help="convertor: simulated time, up to 1h (default 30s: 10 strokes); with --cycles, the "
                             "time limit")),
    ("--cycles", dict(help="convertor: end once this many complete cycles after start-up are done (the averaging "
                           "window), at the latest at --duration")),
    ("--output-step", dict(help="time between stored samples, the rows of timeseries.csv (default: the convertor "
                                "1ms, the car 0.1s); the convertor's summary and figure are taken at 1ms or finer "
                                "whatever this step, and the solver's steps are adaptive and independent of it")),
    ("--rtol", dict(help="relative tolerance (default: the convertor 1e-6, the car 1e-5)")),
    ("--atol", dict(help="absolute tolerance relative to each state's scale (default 1e-6)")),
    ("--input", dict(metavar="FILE.csv", help="convertor: input schedule, step changes of supply_pressure_gauge and "
                                              "load_torque, columns 'time [s], supply_pressure_gauge [MPa], "
                                              "load_torque [N*m]'")),
    ("--cycle", dict(help="car: a shipped cycle (alpc cycles list), a CSV file or constant:50km/h:600s "
                          "(default wltc-class1)")),
    ("--repeat", dict(help="car: the cycle N times, or until-empty (a range run, with its report; default 1)")),
    ("--report", dict(action="store_true", help="car: write report.md/.html also without until-empty")),
)
#: the options of ``alpc drive``, the car's command
CAR_OPTIONS = ("--output-step", "--rtol", "--atol", "--cycle", "--repeat", "--report")


def add_scenario_options(parser, only=None) -> None:
    """The options of one run (each model takes those of its scenario); ``only``: the flags of one
    command (``alpc drive``: the car's)."""
    for flag, options in OPTIONS:
        if only is None or flag in only:
            parser.add_argument(flag, **options)


def register(sub) -> None:
    sim = sub.add_parser("simulate", help="simulate one design and write time series, summary and figures",
                         description="Simulate the model the parameter set is for (the convertor for paper, the car "
                                     "for city-car) and write timeseries.csv (every stored sample), summary.json, "
                                     "parameters.toml and its figures into --out. The run is streamed to disk in "
                                     "blocks, so memory does not grow with its length.")
    add_parameter_options(sim)
    add_scenario_options(sim)
    sim.add_argument("--out", default="alpc-out", help="output folder (default alpc-out); a used one needs --force")
    add_force_option(sim)
    sim.add_argument("--no-plot", action="store_true", help="skip the figures (and the report)")
    add_progress_option(sim)
    sim.set_defaults(func=_cmd_simulate)


def add_progress_option(parser) -> None:
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress on stderr (shown on a terminal for work of more than a few seconds; "
                             "ALPC_PROGRESS=1: anywhere)")


def scenario_from_args(model, args, pset):
    """The model's scenario from the options given (the model's defaults for the others); an
    option its scenario has no field for is refused, naming the model and its options."""
    from alpc.errors import ScenarioError

    fields = {f.name for f in dataclasses.fields(model.scenario) if f.init}
    given = {option: (field, kind, getattr(args, option[2:].replace("-", "_"), None))
             for option, field, kind in SCENARIO_OPTIONS}
    values = {}
    for option, (field, kind, text) in given.items():
        if text is None:
            continue
        if field not in fields:
            own = ", ".join(o for o, f, _ in SCENARIO_OPTIONS if f in fields)
            raise ScenarioError(f"{option} does not apply to parameter set {pset.label!r}: it is for the "
                                f"{model.name} model, whose options are {own}")
        values[field] = _read(text, kind, option)
    if getattr(args, "report", False) and model.report is None:
        raise ScenarioError(f"--report does not apply to parameter set {pset.label!r}: the {model.name} model has "
                            f"no report")
    try:
        return model.make_scenario(None, **values) if values else model.default_scenario()
    except ScenarioError as exc:  # said again about the option and the value as the user wrote them
        for option, (field, _, text) in given.items():
            if field == exc.field and text is not None:
                raise exc.as_written(option, text) from None
        raise


def _read(text, kind: str, option: str):
    if kind == "time":
        return time_value(text, option)
    if kind == "number":
        return number(text, option)
    if kind == "count":
        from alpc.cli.options import count

        return count(text, option)
    if kind == "schedule":
        from alpc.parameters.schedule import read_input_schedule

        return read_input_schedule(text)
    if kind == "repeat":
        from alpc.models.car import parse_repeat

        return parse_repeat(text, option)
    return text


def _cmd_simulate(args) -> int:
    return run_command(args, "simulate")


def run_command(args, command: str, model_name: str | None = None) -> int:
    """``alpc simulate`` (any model) and ``alpc drive`` (``model_name="car"``): fork the figure's
    process, load the set, run and record it."""
    from contextlib import nullcontext

    from alpc.errors import FigureError
    from alpc.io.figure_process import FigureProcess

    # first of all: the figure's process imports matplotlib on the other core while this one
    # loads the parameters and numba and simulates (docs/architecture.md, "Start-up")
    drawing = ("alpc.plotting", "alpc.results")  # what the job unpickles and runs
    if not args.no_plot:  # both processes need numpy: imported once, before the fork
        import numpy  # noqa: F401
    with (nullcontext() if args.no_plot else FigureProcess(preload=drawing)) as figure:
        car = model_name == "car" or getattr(args, "cycle", None) or getattr(args, "repeat", None)
        ahead = None if figure is None or car else _figure_ahead(args)
        if ahead is not None:  # after the fork: the child imports meanwhile
            figure.prepare(*ahead)
        try:
            return _simulate(args, figure, command, model_name)
        except FigureError as exc:
            raise FigureError(f"{exc}; nothing was written (--no-plot writes the run without the figures)") from None


def _figure_ahead(args):
    """What the figure's process makes before the data comes (FigureProcess.prepare's arguments):
    the convertor's overview skeleton, whose layout depends only on the duration (a long run has
    the whole run on top); None if --duration is not valid (the run stops at it, with its error in
    its turn). A car's figures take no skeleton (they ignore it)."""
    from alpc.errors import AlpcError
    from alpc.plotting import LONG_RUN_S, overview_skeleton

    try:
        duration = time_value(args.duration or "30s", "--duration")
    except AlpcError:
        return None
    return overview_skeleton, duration > LONG_RUN_S


def _simulate(args, figure, command: str, model_name: str | None) -> int:
    from alpc.errors import ParameterError
    from alpc.io.outputs import staged_output
    from alpc.models import model_of
    from alpc.recording import record

    pset = load_parameters(args)
    model = model_of(pset)
    if model_name is not None and model.name != model_name:
        raise ParameterError(f"parameter set {pset.label!r} is for the {model.name} model; alpc {command} runs a "
                             f"{model_name}'s set (such as {model_of_name(model_name).default_set}, or a file with "
                             f"[source] model = \"{model_name}\"); alpc simulate runs any")
    scenario = scenario_from_args(model, args, pset)
    report = bool(getattr(args, "report", False)) or getattr(scenario, "repeat", None) == "until-empty"
    show = progress_enabled(not args.no_progress)
    with Waiting(f"alpc {command}: loading the compiled {model.name} model (its first run compiles it, once, "
                 f"which takes a minute or two)", show) as loading:
        model.system.callbacks()
    progress = TimeProgress(getattr(scenario, "duration", math.nan), f"alpc {command}", show)
    try:
        with staged_output(args.out, force=args.force) as stage:
            run = record(pset, scenario, stage, plot=not args.no_plot, on_progress=progress, figure=figure,
                         report=report and model.report is not None)
    finally:
        progress.close()
    s = run.summary
    solver = s["solver"]
    print(f"alpc {run.result.version}: parameter set '{pset.label}' ({model.name}), {scenario.describe()} simulated "
          f"in {solver['wall_time_s']:.3f} s ({solver['steps']} steps, {solver['reversals']} reversals)")
    if loading.seconds > AFTER_S:
        print(f"  (loading the compiled model took {loading.seconds:.1f} s more: it was compiled once and is cached "
              f"for the next runs)")
    for line in model.console(s):
        print(line)
    print(f"  wrote {args.out}/" + ", ".join(run.files))
    return 0


def model_of_name(name: str):
    from alpc.models import MODELS

    return MODELS[name]
