"""``alpc simulate``: one design, written as time series, summary, parameters and figure."""
from __future__ import annotations

from alpc.cli.options import add_parameter_options, load_parameters, number, time_value


def register(sub) -> None:
    sim = sub.add_parser("simulate", help="simulate one design and write time series, summary and plot")
    add_parameter_options(sim)
    sim.add_argument("--duration", default="30s", help="simulated time (default 30s: 10 strokes)")
    sim.add_argument("--output-step", default="1ms", help="time between stored samples (default 1ms)")
    sim.add_argument("--rtol", default="1e-6", help="relative tolerance (default 1e-6)")
    sim.add_argument("--atol", default="1e-6", help="absolute tolerance relative to each state's scale")
    sim.add_argument("--input", metavar="FILE.csv", help="input schedule: step changes of supply_pressure and "
                     "load_torque, columns 'time [s], supply_pressure [MPa], load_torque [N*m]'")
    sim.add_argument("--out", default="alpc-out", help="output folder (default alpc-out)")
    sim.add_argument("--no-plot", action="store_true", help="skip overview.png")
    sim.set_defaults(func=_cmd_simulate)


def _cmd_simulate(args) -> int:
    from alpc.io.outputs import staged_output, write_result
    from alpc.parameters.schedule import read_input_schedule
    from alpc.simulation import Scenario, simulate

    pset = load_parameters(args)
    scenario = Scenario(duration=time_value(args.duration, "--duration"),
                        output_step=time_value(args.output_step, "--output-step"),
                        rtol=number(args.rtol, "--rtol"), atol=number(args.atol, "--atol"),
                        inputs=read_input_schedule(args.input) if args.input else ())
    result = simulate(pset, scenario)
    with staged_output(args.out) as stage:
        write_result(result, stage, plot=not args.no_plot)
    s = result.summary()
    print(f"alpc {result.version}: parameter set '{pset.label}', {scenario.duration:g} s simulated in "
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
