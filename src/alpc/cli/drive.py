"""``alpc drive`` (the car on a drive cycle) and ``alpc cycles list|show``."""
from __future__ import annotations

from alpc.cli.options import add_force_option


TIMESERIES = (  # (signal, unit shown, factor from SI, offset) of timeseries.csv
    ("distance", "km", 1e-3, 0.0), ("vehicle_speed", "km/h", 3.6, 0.0), ("reference_speed", "km/h", 3.6, 0.0),
    ("driver_command", "-", 1.0, 0.0), ("set_pressure", "MPa gauge", 1e-6, 0.0),
    ("supply_pressure", "MPa abs", 1e-6, 0.0), ("delivery_pressure", "MPa gauge", 1e-6, 0.0),
    ("tank_pressure", "MPa abs", 1e-6, 0.0), ("tank_temperature", "K", 1.0, 0.0), ("tank_air_mass", "kg", 1.0, 0.0),
    ("regulator_mass_flow", "g/s", 1e3, 0.0), ("supply_mass_flow", "g/s", 1e3, 0.0),
    ("wheel_force", "N", 1.0, 0.0), ("brake_force", "N", 1.0, 0.0), ("road_load_force", "N", 1.0, 0.0),
    ("shaft_torque", "N m", 1.0, 0.0), ("piston_position", "mm", 1e3, 0.0), ("valve_direction", "-", 1.0, 0.0),
)


def register(sub) -> None:
    drv = sub.add_parser("drive", help="drive the car on a drive cycle: speed trace, air, energy chain, range")
    from alpc.cli.options import add_parameter_options

    add_parameter_options(drv)
    drv.set_defaults(params="city-car")
    drv.add_argument("--cycle", default="wltc-class1",
                     help="shipped cycle (alpc cycles list), a CSV file, or constant:50km/h:600s (default wltc-class1)")
    drv.add_argument("--repeat", default="1", help="N times, or until-empty (range run; default 1)")
    drv.add_argument("--output-step", default="0.1s", help="time between stored samples (default 0.1s)")
    drv.add_argument("--rtol", default="1e-5", help="relative tolerance (default 1e-5)")
    drv.add_argument("--out", default="alpc-drive", help="output folder (default alpc-drive); a used one needs --force")
    add_force_option(drv)
    drv.add_argument("--no-plot", action="store_true", help="skip the figures and the report")
    drv.add_argument("--report", action="store_true", help="write report.md/.html also without until-empty")
    drv.set_defaults(func=_cmd_drive)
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


def _cmd_drive(args) -> int:
    import pandas as pd

    from alpc.cli.options import load_parameters, number, time_value
    from alpc.io.outputs import check_output_folder, staged_output, write_json, write_table_csv
    from alpc.vehicle.cycles import load_cycle
    from alpc.vehicle.range import drive_scenario, parse_repeat
    from alpc.vehicle.summary import drive_summary

    check_output_folder(args.out, force=args.force)  # before the drive, not after it
    pset = load_parameters(args)
    cycle = load_cycle(args.cycle)
    repeat = parse_repeat(args.repeat)
    step = time_value(args.output_step, "--output-step")
    rtol = number(args.rtol, "--rtol")
    from alpc.vehicle.drive import check_drive_parameters

    check_drive_parameters(pset)
    result, reason, cycles = drive_scenario(pset, cycle, repeat, output_step=step, rtol=rtol)
    summary = drive_summary(result, reason, cycles, range_run=repeat == "until-empty")
    frame = pd.DataFrame({"time [s]": result.t, **{f"{name} [{unit}]": result[name] * factor + offset
                                                    for name, unit, factor, offset in TIMESERIES}})
    with staged_output(args.out, force=args.force) as stage:
        write_table_csv(frame, stage / "timeseries.csv")
        write_json(stage / "summary.json", summary)
        (stage / "parameters.toml").write_text(pset.to_toml(), encoding="utf-8")
        written = ["timeseries.csv", "summary.json", "parameters.toml"]
        if not args.no_plot:
            from alpc.io.report import write_report
            from alpc.vehicle.figures import drive_figures
            from alpc.vehicle.report import drive_report_blocks

            figures = drive_figures(result, summary)
            for name, png in figures.items():
                (stage / name).write_bytes(png)
            written += list(figures)
            if repeat == "until-empty" or args.report:
                write_report(drive_report_blocks(summary, figures),
                             stage, "report", f"alpc drive: {summary['cycle']}")
                written += ["report.md", "report.html"]
    s = summary
    print(f"alpc drive: '{pset.name}' on {cycle.name}: {s['distance_km']:.3f} km in {s['duration_s']:.0f} s "
          f"({s['cycles_completed']:.3g} cycles, end: {s['end_reason']}); wall {s['solver']['wall_time_s']:.1f} s")
    if s["range_km"] is not None:
        print(f"  range {s['range_km']:.2f} km")
    print(f"  air {s['air_used_kg']:.3f} kg ({s['air_per_km_g']:.0f} g/km), tank {s['tank_pressure_end_MPa']:.2f} MPa "
          f"gauge at the end; {s['Wh_per_km']:.0f} Wh/km of tank exergy, {s['wheel_Wh_per_km']:.0f} Wh/km at the wheels")
    print(f"  trace: RMSSE {s['rmsse_kmh']:.2f} km/h, {s['time_outside_band_s']:.1f} s outside the band")
    print(f"  wrote {args.out}/" + ", ".join(written))
    return 0
