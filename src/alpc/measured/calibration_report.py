"""The calibration report: blocks for :mod:`alpc.io.report`, a JSON record, and the files a
calibration writes (calibrated.toml, calibration.md/.html/.json, figures)."""
from __future__ import annotations

from pathlib import Path

from alpc.version import __version__
from alpc.measured import validation_report
from alpc.measured.calibration import INTERVAL_METHOD, OFFSET, fit_check_text
from alpc.io.report import figure_png, write_report


def calibration_blocks(cal, figures: bool = True) -> list:
    """The calibration report as blocks for :mod:`alpc.io.report`."""
    m = cal.after.measurement
    st = cal.statistics
    blocks = [("h1", calibration_title(cal)),
              ("p", f"Data: {m.describe()}; sha256 {m.sha256}."),
              ("p", f"Fitted {', '.join(cal.labels)} to {', '.join(cal.signals)} by {st['method']}: {st['message']} "
                    f"Residuals normalised by each signal's {NORMALISED[st['normalise']]}; "
                    f"cost {st['cost_start']:.4g} -> {st['cost_final']:.4g}."),
              ("p", search_text(cal)),
              ("p", f"Sensor model: {cal.sensor.describe()}.")]
    blocks += [("warn", w) for w in cal.warnings]
    blocks += noise_blocks(cal)
    rows = []
    for f in cal.free:
        est, se = cal.estimates[f.name], cal.standard_errors[f.name]
        lo, hi = cal.confidence_intervals[f.name]
        rows.append([f.name, f.show(f.start), f.show(est), f.show(se, 3), _rel(se, est),
                     f"{f.show(lo)} .. {f.show(hi)}", f"{f.show(f.low, 4)} .. {f.show(f.high, 4)}"])
    if cal.offset_fitted:
        lo, hi = cal.confidence_intervals[OFFSET]
        rows.append([OFFSET, f"{cal.before.alignment.offset:.5g} s", f"{cal.offset:.5g} s",
                     f"{cal.standard_errors[OFFSET]:.3g} s", "-", f"{lo:.5g} .. {hi:.5g} s", "-"])
    level = f"{cal.confidence_level:.0%}"
    blocks += [("h2", "Estimates"),
               ("table", ["parameter", "start", "estimate", "standard error", "relative SE", f"{level} interval",
                          "bounds"], rows),
               ("p", f"Intervals: {INTERVAL_METHOD}. They mean what they say when the fit is consistent "
                     "with the noise (above): in tests on records made by the model, 95 % intervals held the true "
                     "values at the nominal rate (docs/validation_and_calibration.md, section 3.6). A model error "
                     "that looks like noise, or sensor errors correlated over seconds, make the true uncertainty "
                     "larger."),
               ("h2", "Correlations of the estimates"),
               ("table", [""] + cal.labels, [[a] + [float(v) for v in cal.correlation[i]]
                                              for i, a in enumerate(cal.labels)]),
               ("h2", "Fit before and after (simulated - measured)")]
    rows = []
    for name in cal.signals:
        b, a = cal.before.signals[name], cal.after.signals[name]
        rows.append([name, a.unit, b.metrics["rmse"], a.metrics["rmse"], b.metrics["nrmse"], a.metrics["nrmse"],
                     b.metrics["r2"], a.metrics["r2"], b.metrics["mean_error"], a.metrics["mean_error"]])
    blocks.append(("table", ["signal", "unit", "RMSE before", "RMSE after", "NRMSE before", "NRMSE after",
                             "R² before", "R² after", "mean error before", "mean error after"], rows))
    blocks += validation_report.cycle_blocks(cal.after)
    if cal.before.alignment_check:
        blocks += [("h2", "Time offset at the start values")]
        blocks += [("warn", w) for w in cal.before.warnings]
        blocks += validation_report.alignment_blocks(cal.before.alignment_check)[1:]
    if figures:
        for name in cal.signals:
            b, a = cal.before.signals[name], cal.after.signals[name]
            fig = validation_report.plot_overlay(cal.after.time, {"measured": a.measured, "calibrated": a.simulated,
                                                           "start": b.simulated}, name, a.unit,
                                          title=f"{validation_report.readable(name)}: measured, calibrated and start values")
            blocks.append(("img", f"figure_{name}.png", f"{name}: before and after calibration",
                           figure_png(fig)))
    return blocks


NORMALISED = {"noise": "noise level (given by --noise, else estimated from the residual)",
              "std": "measured standard deviation", "range": "measured range (max - min)"}


def search_text(cal) -> str:
    """How the fit was searched for, and what it cost, in simulations per stage."""
    st = cal.statistics
    stages = ", ".join(f"{k} {v}" for k, v in st["simulations_by_stage"].items())
    window = st["offset_window_s"]
    offset = (f"the time offset fitted within {window[0]:.4g} .. {window[1]:.4g} s ({st['offset_window_reason']})"
              if window else "the time offset given")
    return (f"Search: the start values and {st['global_points']} points of a scrambled Sobol' sequence over the "
            f"bounds (log-uniform for positive bounds), each at its best time offset, on the first "
            f"{st['global_record_s']:.3g} s of the record; least squares from the best {st['local_starts']}, then "
            f"on the whole record; {offset}. Cost: {st['simulations']} simulations ({stages}).")


def noise_blocks(cal) -> list:
    """The final residual against each signal's noise level, and the verdict."""
    from alpc.measured.sensors import unit_of
    from alpc.results import display_unit

    check = cal.statistics["fit_check"]
    rows = []
    for name, entry in check["signals"].items():
        unit, factor = display_unit(name, unit_of(name))
        rows.append([name, unit, entry["noise"] * factor, entry["noise_source"], entry["rms"] * factor,
                     entry["ratio"]])
    return [("h2", "The fit against the noise"),
            ("p", f"Fit check: {fit_check_text(check)}. Under noise alone each ratio is about 1 and the reduced "
                  f"chi-square too; above {check['limit']:g} the residual holds something the noise cannot "
                  f"explain (a local minimum, a wrong sensor model, something the model lacks), and the "
                  f"intervals below understate the uncertainty."),
            ("table", ["signal", "unit", "noise level", "noise from", "residual RMS", "RMS / noise"], rows)]


def calibration_title(cal) -> str:
    """``"Calibration of paper-experiment to synthetic_run.csv"``: the set and the data file's
    name (its full path is in the report's Data line)."""
    return f"Calibration of {cal.parameters.source.get('calibrated_from')} to {Path(cal.after.measurement.path).name}"


def _rel(se, est):
    return f"{se / abs(est):.2%}" if est else "-"


def calibration_record(cal) -> dict:
    return {"estimates": cal.estimates, "standard_errors": cal.standard_errors,
            "confidence_level": cal.confidence_level,
            "confidence_intervals": {k: list(v) for k, v in cal.confidence_intervals.items()},
            "labels": cal.labels, "correlation": cal.correlation.tolist(),
            "start": {f.name: f.start for f in cal.free}, "bounds": {f.name: [f.low, f.high] for f in cal.free},
            "time_offset_s": cal.offset, "time_offset_fitted": cal.offset_fitted,
            "signals": cal.signals, "warnings": cal.warnings, "statistics": cal.statistics,
            "before": validation_report.comparison_record(cal.before), "after": validation_report.comparison_record(cal.after),
            "data_file": cal.after.measurement.path, "data_sha256": cal.after.measurement.sha256,
            "alpc_version": __version__, "units": "SI"}


def write_calibration(cal, folder, figures: bool = True) -> list:
    """calibrated.toml, calibration.md/.html, calibration.json and figures into ``folder``."""
    from alpc.io.outputs import write_json

    folder = Path(folder)
    (folder / "calibrated.toml").write_text(cal.parameters.to_toml(), encoding="utf-8")
    written = write_report(calibration_blocks(cal, figures), folder, "calibration", f"alpc: {calibration_title(cal)}")
    write_json(folder / "calibration.json", calibration_record(cal))
    return [folder / "calibrated.toml", folder / "calibration.json"] + written
