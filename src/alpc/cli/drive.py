"""``alpc drive`` (the car on a drive cycle: ``alpc simulate`` for a car's set) and ``alpc cycles list|show``."""
from __future__ import annotations

from alpc.cli.options import add_force_option


def register(sub) -> None:
    from alpc.cli.options import add_parameter_options
    from alpc.cli.simulate import CAR_OPTIONS, add_progress_option, add_scenario_options

    drv = sub.add_parser("drive", help="drive the car on a drive cycle: speed trace, air, energy chain, range",
                         description="The car's short form of alpc simulate: a car's parameter set (default "
                                     "city-car) on a drive cycle, written as alpc simulate writes it.")
    add_parameter_options(drv, default="city-car")
    add_scenario_options(drv, only=CAR_OPTIONS)
    drv.add_argument("--out", default="alpc-drive", help="output folder (default alpc-drive); a used one needs --force")
    add_force_option(drv)
    drv.add_argument("--no-plot", action="store_true", help="skip the figures and the report")
    add_progress_option(drv)
    drv.set_defaults(func=_cmd_drive)
    from alpc.cli import performance

    performance.register(sub)
    cyc = sub.add_parser("cycles", help="list the shipped drive cycles or show one")
    csub = cyc.add_subparsers(dest="cycles_command", required=True)
    lst = csub.add_parser("list", help="each shipped cycle's duration, distance and top speed")
    lst.add_argument("--json", action="store_true", help="one JSON list of objects")
    lst.set_defaults(func=_cmd_cycles_list)
    show = csub.add_parser("show", help="one cycle's figures and where its data came from")
    show.add_argument("name", help="a shipped cycle name, a CSV file or constant:SPEED:DURATION")
    show.add_argument("--json", action="store_true", help="one JSON object")
    show.set_defaults(func=_cmd_cycles_show)


def _row(d) -> str:
    return (f"{d['name']:<14} duration {d['duration']:7.0f} s  distance {d['distance']:7.3f} km  "
            f"max_speed {d['max_speed']:6.1f} km/h")


def _cmd_cycles_list(args) -> int:
    import json

    from alpc.parameters.cycles import list_cycles

    rows = list_cycles()
    if args.json:
        print(json.dumps(rows))
    else:
        for d in rows:
            print(_row(d))
    return 0


def _cmd_cycles_show(args) -> int:
    import json

    from alpc.parameters.cycles import load_cycle

    cycle = load_cycle(args.name)
    d = {"name": cycle.name, **cycle.figures(), "source": list(cycle.source)}
    if args.json:
        print(json.dumps(d))
    else:
        print(_row(d))
        for line in cycle.source:
            print(f"  {line}")
    return 0


def _cmd_drive(args) -> int:
    from alpc.cli.simulate import run_command

    return run_command(args, "drive", model_name="car")
