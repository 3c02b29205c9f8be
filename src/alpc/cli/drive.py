"""``alpc drive`` (the car on a drive cycle) and ``alpc cycles list|show``."""
from __future__ import annotations


def register(sub) -> None:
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
    return (f"{d['name']:<14} duration_s {d['duration_s']:7.0f}  distance_km {d['distance_km']:7.3f}  "
            f"max_speed_kmh {d['max_speed_kmh']:6.1f}")


def _cmd_cycles_list(args) -> int:
    import json

    from alpc.vehicle.cycles import list_cycles

    rows = list_cycles()
    if args.json:
        print(json.dumps(rows))
    else:
        for d in rows:
            print(_row(d))
    return 0


def _cmd_cycles_show(args) -> int:
    import json

    from alpc.vehicle.cycles import load_cycle

    cycle = load_cycle(args.name)
    d = {"name": cycle.name, **cycle.figures(), "source": list(cycle.source)}
    if args.json:
        print(json.dumps(d))
    else:
        print(_row(d))
        for line in cycle.source:
            print(f"  {line}")
    return 0
