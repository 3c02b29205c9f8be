"""The ``alpc`` command: a thin shell over the Python API.

Exit codes: 0 success; 2 bad input (parameters, scenario, files), with one line on stderr and
nothing written; 3 solver failure, with the time, valve mode and advice, and nothing written.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from alpc.errors import AlpcError, SolverError

EXIT_BAD_INPUT, EXIT_SOLVER = 2, 3

# Further sub-commands live in their own modules, each with register(subparsers); every
# sub-command's function returns an exit code and raises AlpcError subclasses for bad input.
_COMMAND_MODULES = ("alpc.cli_sweep", "alpc.cli_study", "alpc.cli_data")


def _time_value(text: str, option: str) -> float:
    """'20s', '500 ms', '20' (seconds) -> seconds."""
    from alpc.errors import ScenarioError
    from alpc.parameters.units import to_seconds

    return to_seconds(text, option, ScenarioError)


def _float(text: str, option: str) -> float:
    from alpc.errors import ScenarioError

    try:
        return float(text)
    except ValueError:
        raise ScenarioError(f"{option} {text!r} must be a number") from None


def _load(args):
    from alpc.parameters import load_parameter_set, parse_assignment

    pset = load_parameter_set(args.params)
    changes = dict(parse_assignment(a) for a in args.set or [])
    if changes:
        pset = pset.with_values(changes, origin="--set", numbers_are_si=False)
    return pset


def _cmd_simulate(args) -> int:
    from alpc.io.outputs import staged_output, write_result
    from alpc.simulation import Scenario, simulate

    pset = _load(args)
    scenario = Scenario(duration=_time_value(args.duration, "--duration"),
                        output_step=_time_value(args.output_step, "--output-step"),
                        rtol=_float(args.rtol, "--rtol"), atol=_float(args.atol, "--atol"))
    result = simulate(pset, scenario)
    with staged_output(args.out) as stage:
        write_result(result, stage, plot=not args.no_plot)
    s = result.summary()
    print(f"alpc {result.version}: parameter set '{pset.name}', {scenario.duration:g} s simulated in "
          f"{s['solver']['wall_time_s']:.3f} s ({s['solver']['steps']} steps, {s['solver']['reversals']} reversals)")
    if s.get("mean_torque_Nm") is not None:
        print(f"  over {s['metric_cycles']} cycles after start-up (period {s['cycle_period_s']:.3f} s):")
        print(f"  torque {s['mean_torque_Nm']:.4g} N m (variance {s['variance_torque']:.4g} (N m)^2)")
        print(f"  speed  {s['mean_speed_rpm']:.5g} r/min (variance {s['variance_speed']:.4g} (r/min)^2)")
        print(f"  flow   {s['mean_flow_lpm']:.4g} L/min (variance {s['variance_flow']:.4g} (L/min)^2)")
        print(f"  peak delivery pressure {s['peak_pressure_MPa']:.4g} MPa gauge; air used {s['air_mass_used_kg']:.4g} kg")
    else:
        print(f"  {s['note']}")
    print(f"  wrote {args.out}/timeseries.csv, summary.json, parameters.toml" + ("" if args.no_plot else ", overview.png"))
    return 0


def _cmd_params_list(args) -> int:
    from alpc.parameters import builtin_set_names, load_parameter_set

    for name in builtin_set_names():
        pset = load_parameter_set(name)
        print(f"{name:20s} {pset.source.get('title', '')}")
    return 0


def _cmd_params_show(args) -> int:
    pset = _load(args)
    rows = pset.rows()
    print(f"# parameter set '{pset.name}': {pset.source.get('title', '')}")
    if pset.source.get("citation"):
        print(f"# source: {pset.source['citation']}")
    widths = [max(len(r[k]) for r in rows) for k in ("name", "value", "unit", "range")]
    header = ("name", "value", "unit", "allowed range", "source / meaning")
    print("  ".join(h.ljust(w) for h, w in zip(header, widths + [0])).rstrip())
    for r in rows:
        cells = [r["name"], r["value"], r["unit"], r["range"]]
        print("  ".join(c.ljust(w) for c, w in zip(cells, widths)) + f"  {r['source']}: {r['description']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from alpc import __version__

    parser = argparse.ArgumentParser(prog="alpc", description="Simulate a compressed-air power system "
                                     "with an air-liquid pressurization convertor (ALPC).")
    parser.add_argument("--version", action="version", version=f"alpc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def add_params(p, positional=False):
        if positional:
            p.add_argument("params", nargs="?", default="paper", help="built-in set name or TOML file (default: paper)")
        else:
            p.add_argument("--params", default="paper", help="built-in set name or TOML file (default: paper)")
        p.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="override a parameter, with units: --set converter.stroke=1100mm (repeatable)")

    sim = sub.add_parser("simulate", help="simulate one design and write time series, summary and plot")
    add_params(sim)
    sim.add_argument("--duration", default="30s", help="simulated time (default 30s: 10 strokes)")
    sim.add_argument("--output-step", default="1ms", help="time between stored samples (default 1ms)")
    sim.add_argument("--rtol", default="1e-6", help="relative tolerance (default 1e-6)")
    sim.add_argument("--atol", default="1e-6", help="absolute tolerance relative to each state's scale")
    sim.add_argument("--out", default="alpc-out", help="output folder (default alpc-out)")
    sim.add_argument("--no-plot", action="store_true", help="skip overview.png")
    sim.set_defaults(func=_cmd_simulate)

    params = sub.add_parser("params", help="list or show parameter sets")
    psub = params.add_subparsers(dest="params_command", required=True)
    psub.add_parser("list", help="list the built-in parameter sets").set_defaults(func=_cmd_params_list)
    show = psub.add_parser("show", help="every parameter with value, unit, range and source")
    add_params(show, positional=True)
    show.set_defaults(func=_cmd_params_show)
    for module_name in _COMMAND_MODULES:
        if importlib.util.find_spec(module_name) is not None:
            importlib.import_module(module_name).register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SolverError as exc:
        print(f"alpc: solver error: {exc}", file=sys.stderr)
        return EXIT_SOLVER
    except AlpcError as exc:
        print(f"alpc: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
