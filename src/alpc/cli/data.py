"""``alpc validate`` and ``alpc calibrate``: measured data against the model.

Every input (options, parameter set, data file, free parameters and bounds) is checked before the
first simulation runs; a problem is an AlpcError, which the CLI prints as one line with exit code 2.
"""
from __future__ import annotations

from alpc.cli.options import add_force_option, count, load_parameters, time_value
from alpc.errors import DataError


def _pairs(items, option):
    from alpc.parameters import parse_assignment

    return dict(parse_assignment(item, option) for item in items or [])


def _signal(name, option):
    from alpc.measured.records import MEASURABLE, signal_for_name

    signal = signal_for_name(name)
    if signal is None:
        raise DataError(f"{option}: {name!r} is not a signal (use flow, speed, pressure, torque, position or one "
                        f"of {', '.join(sorted(MEASURABLE))})")
    return signal


def _sensor(args):
    from alpc.measured.records import unit_converter
    from alpc.measured.sensors import SensorModel

    noise = {}
    for name, text in _pairs(args.noise, "--noise").items():
        signal = _signal(name, "--noise")
        from alpc.parameters.units import parse_quantity

        try:
            quantity = parse_quantity(text)  # one number and its unit: no arithmetic reaches pint
            number, unit = (float(quantity), "") if isinstance(quantity, float) else (float(quantity.magnitude),
                                                                                       f"{quantity.units:~}")
        except Exception:
            raise DataError(f"--noise {name}={text!r} must be a standard deviation with a unit, e.g. 0.2L/min") from None
        if not unit:
            raise DataError(f"--noise {name}={text!r} has no unit; e.g. 0.2L/min, 20r/min, 5kPa")
        convert = unit_converter(unit, signal, f"--noise {name}")
        noise[signal] = float(convert([number])[0] - convert([0.0])[0])
    pulses = count(args.encoder_pulses, "--encoder-pulses")  # int() would read 1_0 as 10
    return SensorModel(encoder_pulses=pulses,
                       encoder_gate=time_value(args.encoder_gate, "--encoder-gate") if args.encoder_gate else None,
                       flow_time_constant=time_value(args.flow_lag, "--flow-lag") if args.flow_lag else 0.0,
                       pressure_time_constant=time_value(args.pressure_lag, "--pressure-lag") if args.pressure_lag else 0.0,
                       noise=noise, seed=count(args.seed, "--seed", minimum=0))


def _inputs(args):
    """Parameter set, sensor model, measurement and signal list, all checked."""
    from alpc.measured.records import read_measurements

    sensor = _sensor(args)
    pset = load_parameters(args)
    measurement = read_measurements(args.data, mapping=args.mapping, ambient_pressure=pset["ambient.pressure"])
    names = None
    if args.signals:
        names = [_signal(n.strip(), "--signals") for n in args.signals.split(",") if n.strip()]
        missing = [n for n in names if n not in measurement.signals]
        if missing:
            raise DataError(f"{args.data} has no column for {', '.join(missing)} (--signals)")
    for name in sensor.noise:
        if name not in measurement.signals:
            raise DataError(f"--noise {name}: {args.data} has no such signal")
    offset = time_value(args.offset, "--offset") if args.offset is not None else None
    max_offset = time_value(args.max_offset, "--max-offset")
    if not max_offset > 0:
        raise DataError(f"--max-offset {args.max_offset!r} must be > 0")
    return pset, sensor, measurement, names, offset, max_offset


class _StageProgress:
    """The house progress bar (alpc.io.progress.TimeProgress) for each stage of a calibration in
    turn, labelled "alpc calibrate: STAGE": calibrate's ``progress(stage, seconds, total)``."""

    def __init__(self, show: bool):
        self.show, self.stage, self.bar = show, None, None

    def __call__(self, stage: str, seconds: float, total: float) -> None:
        from alpc.io.progress import TimeProgress

        if stage != self.stage:
            self.close()
            self.stage, self.bar = stage, TimeProgress(total, f"alpc calibrate: {stage}", self.show)
        self.bar(seconds)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _cmd_validate(args) -> int:
    from alpc.io.outputs import staged_output
    from alpc.io.progress import TimeProgress, enabled
    from alpc.measured.validation import validate, validation_scenario
    from alpc.measured.validation_report import write_comparison

    pset, sensor, measurement, names, offset, max_offset = _inputs(args)
    progress = TimeProgress(validation_scenario(measurement, offset, max_offset).duration, "alpc validate",
                            enabled(not args.no_progress))
    try:
        with staged_output(args.out, force=args.force) as stage:  # refuses a used folder before any run
            comparison = validate(measurement, pset, sensor, align=args.align, offset=offset, max_offset=max_offset,
                                  names=names, on_progress=progress)
            write_comparison(comparison, stage, figures=not args.no_plot)
    finally:
        progress.close()
    print(f"alpc validate: {measurement.describe()}")
    print(f"  parameter set '{pset.label}'; time offset {comparison.alignment.offset:.4f} s "
          f"({comparison.alignment.method}); sensors: {sensor.describe()}")
    print(f"  {'signal':18s} {'unit':12s} {'RMSE':>10s} {'NRMSE':>8s} {'R2':>8s} {'mean error':>11s}")
    for row in comparison.metrics_table():
        print(f"  {row['signal']:18s} {row['unit']:12s} {row['rmse']:10.4g} {row['nrmse']:8.4f} {row['r2']:8.4f} "
              f"{row['mean_error']:11.4g}")
    for note in comparison.notes:
        print(f"  note: {note}")
    for warning in comparison.warnings:
        print(f"  WARNING: {warning}")
    print(f"  wrote {args.out}/report.md, report.html, metrics.json, aligned.csv"
          + ("" if args.no_plot else ", figure_*.png"))
    return 0


def _cmd_calibrate(args) -> int:
    from alpc.measured.calibration import calibrate, fit_check_text, resolve_free_parameters
    from alpc.measured.calibration_report import write_calibration
    from alpc.io.outputs import staged_output
    from alpc.io.progress import enabled

    pset, sensor, measurement, names, offset, max_offset = _inputs(args)
    free = resolve_free_parameters(pset, args.free.split(","), _pairs(args.bounds, "--bounds"),
                                   _pairs(args.start, "--start"), sensor)
    weights = {}
    for name, text in _pairs(args.weights, "--weights").items():
        try:
            weights[_signal(name, "--weights")] = float(text)
        except ValueError:
            raise DataError(f"--weights {name}={text!r} must be a number") from None
    if any(not w >= 0 for w in weights.values()):
        raise DataError("--weights must be >= 0")
    smoothing = time_value(args.smoothing, "--smoothing")
    max_evaluations, stages = count(args.max_evaluations, "--max-evaluations"), count(args.stages, "--stages")
    starts = count(args.starts, "--starts", minimum=0)
    fitted = names or list(measurement.signals)
    for name in sensor.noise:
        if name not in fitted:
            raise DataError(f"--noise {name} must name a fitted signal ({', '.join(fitted)}) (from --noise)")
    progress = _StageProgress(enabled(not args.no_progress))
    try:
        with staged_output(args.out, force=args.force) as stage:  # refuses a used folder before any run
            print(f"alpc calibrate: {measurement.describe()}", flush=True)  # before the bars on stderr
            print("  free: " + "; ".join(f"{f.name} from {f.show(f.start)} in [{f.show(f.low, 4)}, "
                                         f"{f.show(f.high, 4)}]" for f in free), flush=True)
            cal = calibrate(measurement, pset, free, sensor, names=names, weights=weights, normalise=args.normalise,
                            offset=offset, max_offset=max_offset, max_evaluations=max_evaluations,
                            smoothing=smoothing, stages=stages, starts=starts, seed=sensor.seed,
                            noise=sensor.noise, progress=progress)
            write_calibration(cal, stage, figures=not args.no_plot)
    finally:
        progress.close()
    st = cal.statistics
    stages = ", ".join(f"{k} {v}" for k, v in st["simulations_by_stage"].items())
    print(f"  {st['message']} ({st['simulations']} simulations: {stages}); cost {st['cost_start']:.4g} -> "
          f"{st['cost_final']:.4g}")
    level = f"{cal.confidence_level:.0%}"
    for f in cal.free:
        est, se = cal.estimates[f.name], cal.standard_errors[f.name]
        low, high = cal.confidence_intervals[f.name]
        print(f"  {f.name} = {f.show(est)} +- {f.show(se, 3)}, {level} interval {f.show(low)} .. {f.show(high)} "
              f"(start {f.show(f.start)})")
    if cal.offset_fitted:
        low, high = cal.confidence_intervals["time_offset"]
        print(f"  time offset = {cal.offset:.5f} +- {cal.standard_errors['time_offset']:.2g} s, {level} interval "
              f"{low:.5f} .. {high:.5f} s")
    print(f"  fit check: {fit_check_text(st['fit_check'])}")
    for name in cal.signals:
        b, a = cal.before.signals[name].metrics, cal.after.signals[name].metrics
        print(f"  {name}: NRMSE {b['nrmse']:.4f} -> {a['nrmse']:.4f}, R2 {b['r2']:.4f} -> {a['r2']:.4f}")
    for warning in cal.warnings:
        print(f"  WARNING: {warning}")
    print(f"  wrote {args.out}/calibrated.toml, calibration.md, calibration.html, calibration.json")
    return 0


def _common(p, out_default):
    from alpc.cli.simulate import add_progress_option

    p.add_argument("--data", required=True, help="measured CSV: a time column and signals, units in the headers")
    p.add_argument("--mapping", help="TOML/JSON file mapping other column names to alpc signals")
    p.add_argument("--params", default="paper-experiment", help="built-in set or TOML file (default: paper-experiment)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter, with units (repeatable)")
    p.add_argument("--signals", help="comma-separated signals to compare (default: every signal in the file)")
    p.add_argument("--align", choices=("xcorr", "reversals", "none"), default="xcorr",
                   help="time alignment: cross-correlation (default), stroke reversals, or none")
    p.add_argument("--offset", help="fix the time offset (measured - simulated), e.g. 0.25s")
    p.add_argument("--max-offset", default="2s", help="search range of the offset around the record start (2s)")
    p.add_argument("--encoder-pulses", help="speed from an encoder with this many pulses per revolution")
    p.add_argument("--encoder-gate", help="encoder counting time (default: the sampling step), e.g. 10ms")
    p.add_argument("--flow-lag", help="first-order time constant of the flow sensor, e.g. 50ms")
    p.add_argument("--pressure-lag", help="first-order time constant of the pressure/torque sensors, e.g. 5ms")
    p.add_argument("--noise", action="append", metavar="SIGNAL=STD",
                   help="sensor noise (standard deviation), e.g. flow=0.2L/min: validate adds it to the simulated "
                        "signal; calibrate takes it as the measured signal's known noise level (the weights and the "
                        "fit check; default: estimated from the residual)")
    p.add_argument("--seed", default="0",
                   help="seed of the noise, the encoder phase and calibrate's global stage (default 0)")
    p.add_argument("--out", default=out_default, help=f"output folder (default {out_default}); a used one needs --force")
    add_force_option(p)
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    add_progress_option(p)


def register(subparsers) -> None:
    val = subparsers.add_parser("validate", help="compare measured data with a simulation: metrics, figures, report")
    _common(val, "alpc-validation")
    val.set_defaults(func=_cmd_validate)
    cal = subparsers.add_parser("calibrate", help="fit parameters to measured data by weighted least squares")
    _common(cal, "alpc-calibration")
    cal.add_argument("--free", required=True, help="comma-separated parameters to fit, e.g. load.damping,friction.coulomb")
    cal.add_argument("--bounds", action="append", metavar="NAME=LOW:HIGH",
                     help="bounds with units, e.g. friction.coulomb=50:200N (default start/3..3*start within the "
                          "allowed range)")
    cal.add_argument("--start", action="append", metavar="NAME=VALUE", help="start value with units (default: the set's)")
    cal.add_argument("--weights", action="append", metavar="SIGNAL=W", help="relative weight of a signal (default 1)")
    cal.add_argument("--normalise", choices=("noise", "std", "range"), default="noise",
                     help="scale of each signal's residuals: its noise level (default; given by --noise or "
                          "estimated from the residual), or its measured std or range")
    cal.add_argument("--smoothing", default="20ms", help="Gaussian smoothing of both signals in the fit (20ms; 0 off)")
    cal.add_argument("--max-evaluations", default="100",
                     help="maximum function evaluations of each least-squares run (default 100)")
    cal.add_argument("--stages", default="2",
                     help="fit the first quarter of the record, then all of it (2, default); 1: all at once")
    cal.add_argument("--starts", default=None,
                     help="points of the global stage, a Sobol' sequence over the bounds (default 8 per free "
                          "parameter, rounded up to a power of 2; 0: the start values only)")
    cal.set_defaults(func=_cmd_calibrate)
