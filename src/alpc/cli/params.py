"""``alpc params list|show``: the built-in sets, and every parameter of one with its value, unit,
allowed range and source."""
from __future__ import annotations

from alpc.cli.options import add_parameter_options, load_parameters


def register(sub) -> None:
    params = sub.add_parser("params", help="list or show parameter sets")
    # `alpc params` alone lists the sets (and says how to see one) instead of an argparse error
    params.set_defaults(func=_cmd_params_list, hint=True)
    psub = params.add_subparsers(dest="params_command", metavar="{list,show}")
    psub.add_parser("list", help="list the built-in parameter sets").set_defaults(func=_cmd_params_list, hint=False)
    show = psub.add_parser("show", help="every parameter with value, unit, range and source")
    add_parameter_options(show, positional=True)
    show.set_defaults(func=_cmd_params_show)


def _cmd_params_list(args) -> int:
    from alpc.parameters import builtin_set_names, load_parameter_set

    for name in builtin_set_names():
        pset = load_parameter_set(name)
        print(f"{name:20s} {pset.source.get('title', '')}")
    if getattr(args, "hint", False):
        print("(alpc params show NAME|FILE [--set NAME=VALUE] lists every parameter of a set)")
    return 0


def _cmd_params_show(args) -> int:
    pset = load_parameters(args)
    rows = pset.rows()
    print(f"# parameter set '{pset.label}': {pset.source.get('title', '')}")
    if pset.source.get("citation"):
        print(f"# source: {pset.source['citation']}")
    widths = [max(len(r[k]) for r in rows) for k in ("name", "value", "unit", "range")]
    header = ("name", "value", "unit", "allowed range", "source / meaning")
    print("  ".join(h.ljust(w) for h, w in zip(header, widths + [0])).rstrip())
    for r in rows:
        cells = [r["name"], r["value"], r["unit"], r["range"]]
        print("  ".join(c.ljust(w) for c, w in zip(cells, widths)) + f"  {r['source']}: {r['description']}")
    return 0
