"""The report of a comparison (:class:`alpc.measured.validation.Comparison`): overlay figures of
measured and simulated signals (the paper's Figures 5-6), fit metrics and per-cycle statistics as
Markdown and HTML, metrics.json and the aligned samples as CSV."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from alpc.io.report import figure_png, write_report
from alpc.measured.validation import Comparison
from alpc.io.columns import column

FIGURE_OF = {"motor_flow": "Figure 5 (flow)", "motor_speed": "Figure 6 (rotate speed)"}


def readable(name: str) -> str:
    """``"motor_speed"`` -> ``"motor speed"``: a signal name as an axis label."""
    return name.replace("_", " ")


def plot_overlay(time, traces: Mapping[str, np.ndarray], name: str, unit: str, path=None, title=None):
    """Measured and simulated traces of one signal over time, a residual panel below (the
    paper's Figures 5-6 style). ``traces``: label -> values; the first is the measurement, drawn
    last and thinner so that a close fit never hides it."""
    from alpc.io.figures import pyplot as _pyplot

    plt = _pyplot()
    fig, (ax, ax_r) = plt.subplots(2, 1, figsize=(10, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    labels = list(traces)
    reference = traces[labels[0]]
    styles = [dict(color="black", lw=0.6, zorder=3), dict(color="tab:blue", lw=1.6, zorder=2),
              dict(color="tab:orange", lw=1.0, ls="--", zorder=1)]
    for label, style in zip(labels, styles):
        ax.plot(time, traces[label], label=label, **style)
        if label != labels[0]:
            ax_r.plot(time, traces[label] - reference, label=f"{label} - {labels[0]}", **style)
    ax.set_ylabel(f"{readable(name)} [{unit}]")
    ax_r.set_ylabel(f"error [{unit}]")
    ax_r.set_xlabel("measured time [s]")
    for a in (ax, ax_r):
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"{readable(name)}: measured and simulated", fontsize=10)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
        plt.close(fig)
    return fig


def comparison_blocks(comparison: Comparison, figures: bool = True, heading: str = "Validation") -> list:
    """The report of a :class:`Comparison` as blocks for :mod:`alpc.io.report`."""
    m, r = comparison.measurement, comparison.result
    blocks = [("h1", f"{heading}: {r.parameters.label} against {Path(m.path).name}"),
              ("p", f"Data: {m.describe()}; sha256 {m.sha256}."),
              ("p", f"Model: parameter set '{r.parameters.label}', alpc {r.version}; simulated "
                    f"{r.scenario.duration:g} s at {r.scenario.output_step * 1e3:.3g} ms output step."),
              ("p", f"Sensor model: {comparison.sensor.describe()}."),
              ("p", f"Alignment: time offset (measured - simulated) {comparison.alignment.offset:.4f} s by "
                    f"{comparison.alignment.method}{'; ' + comparison.alignment.detail if comparison.alignment.detail else ''}.")]
    blocks += [("warn", w) for w in comparison.warnings]
    blocks += alignment_blocks(comparison.alignment_check)
    blocks += [("h2", "Fit metrics (simulated - measured)"),
              ("table", ["signal", "unit", "RMSE", "NRMSE (of range)", "R²", "mean error", "measured mean",
                         "simulated mean"],
               [[row["signal"], row["unit"], row["rmse"], row["nrmse"], row["r2"], row["mean_error"],
                 row["measured_mean"], row["simulated_mean"]] for row in comparison.metrics_table()])]
    blocks += cycle_blocks(comparison)
    for note in comparison.notes:
        blocks.append(("warn", note))
    if figures:
        for name, c in comparison.signals.items():
            fig = plot_overlay(comparison.time, {"measured": c.measured, "simulated": c.simulated}, name, c.unit,
                               title=f"{readable(name)}: measured and simulated" +
                                     (f" (cf. the paper's {FIGURE_OF[name]})" if name in FIGURE_OF else ""))
            blocks.append(("img", f"figure_{name}.png", f"{name}: measured vs simulated", figure_png(fig)))
    return blocks


def alignment_blocks(check: Mapping) -> list:
    """The cross-check of the two alignment methods as a table (nothing when the offset was given)."""
    if not check:
        return []
    reversals = check["reversals_s"]
    rows = [["cross-correlation", check["xcorr_s"], "best overlay of every signal"],
            ["stroke reversals", "-" if reversals is None else reversals, check["reversals_detail"] or ""]]
    cycle = check["measured_cycle_s"]
    return [("h2", "Time offset: the two methods"),
            ("p", f"Searched {check['search_centre_s']:g} +- {check['search_half_width_s']:.3g} s "
                  f"({check['search_limit']}); measured cycle "
                  f"{'unknown' if cycle is None else f'{cycle:.4g} s'}; the methods "
                  f"{'agree' if check['agree'] else 'DISAGREE'} (limit: 5 % of the cycle)."),
            ("table", ["method", "time offset [s]", "detail"], rows)]


def cycle_blocks(comparison: Comparison) -> list:
    """Per-cycle averages and variances side by side (cycles from the stroke events)."""
    rows = []
    for c in comparison.signals.values():
        if c.measured_cycles is None or c.simulated_cycles is None:
            continue
        mc, sc = c.measured_cycles, c.simulated_cycles
        for k in range(max(mc["n_cycles"], sc["n_cycles"])):
            def pick(stats, key):
                return stats[key][k] if k < stats["n_cycles"] else None
            rows.append([c.name, c.unit, k + 1, pick(mc, "cycle_means"), pick(sc, "cycle_means"),
                         pick(mc, "cycle_variances"), pick(sc, "cycle_variances")])
        rows.append([c.name, c.unit, "all", mc["mean"], sc["mean"], mc["variance"], sc["variance"]])
    if not rows:
        return []
    c0 = next(c for c in comparison.signals.values() if c.measured_cycles and c.simulated_cycles)
    period = [float(np.mean([b - a for a, b in s["cycle_windows"]])) for s in (c0.measured_cycles, c0.simulated_cycles)]
    return [("h2", "Per-cycle averages and variances (measured | simulated)"),
            ("p", f"Cycles run from one stroke event (dip of {comparison.event_signal}) to the second next; the "
                  f"first cycle is skipped (start-up). Cycle period: measured {period[0]:.4g} s, simulated "
                  f"{period[1]:.4g} s. Variances are time-weighted, in the unit squared."),
            ("table", ["signal", "unit", "cycle", "mean measured", "mean simulated", "variance measured",
                       "variance simulated"], rows)]


def comparison_record(comparison: Comparison) -> dict:
    """JSON-ready metrics, alignment and cycle statistics of a comparison."""
    out = {"data_file": comparison.measurement.path, "data_sha256": comparison.measurement.sha256,
           "parameter_set": comparison.result.parameters.label, "alpc_version": comparison.result.version,
           "sensor_model": comparison.sensor.describe(),
           "alignment": {"time_offset_s": comparison.alignment.offset, "method": comparison.alignment.method,
                         "score": comparison.alignment.score, "detail": comparison.alignment.detail,
                         "cross_check": comparison.alignment_check},
           "signals": {}, "notes": comparison.notes, "warnings": comparison.warnings}
    for name, c in comparison.signals.items():
        entry = {"unit": c.unit, **c.metrics}
        for side, stats in (("measured", c.measured_cycles), ("simulated", c.simulated_cycles)):
            if stats is not None:
                entry[f"{side}_cycles"] = {k: stats[k] for k in ("cycle_means", "cycle_variances", "mean", "variance",
                                                                 "n_cycles", "cycle_windows")}
        out["signals"][name] = entry
    return out


def write_comparison(comparison: Comparison, folder, figures: bool = True) -> list:
    """report.md, report.html, metrics.json, aligned.csv and figure_<signal>.png into ``folder``."""
    import pandas as pd

    from alpc.io.outputs import write_json

    written = write_report(comparison_blocks(comparison, figures), folder, "report",
                           f"alpc validation: {comparison.result.parameters.label} against "
                           f"{Path(comparison.measurement.path).name}")
    write_json(folder / "metrics.json", comparison_record(comparison))
    columns = {"time [s]": comparison.time}
    for name, c in comparison.signals.items():
        columns[column(f"measured_{name}", c.unit)] = c.measured
        columns[column(f"simulated_{name}", c.unit)] = c.simulated
    pd.DataFrame(columns).to_csv(folder / "aligned.csv", index=False)
    return written + [folder / "metrics.json", folder / "aligned.csv"]
