"""Figures, tables and the report of the paper's studies: does the model reproduce the paper's
five conclusions? Each verdict is computed from the study tables with the criterion written
next to it, on the paper's three values and on the finer grid, and says why where it fails.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from alpc.analysis.design_metrics import column_name
from alpc.io.columns import column

MEAN = {k: column_name(f"{k}_mean") for k in ("torque", "speed", "flow", "pressure")}
VAR = {k: column_name(f"{k}_variance") for k in ("torque", "speed", "flow", "pressure")}
PERIOD = column_name("cycle_period")
SHARP = column_name("torque_sharp_points_per_cycle")
EFFICIENCY = column_name("efficiency_shaft_over_air_exergy")


@dataclass
class Verdict:
    claim: str
    status: str  # "reproduced", "partly reproduced", "not reproduced"
    evidence: str


def _values(res, display=True):
    col = res.table[res.parameter_column()].to_numpy(float)
    factor = _display_factor(res)
    return col / factor if display else col


def _display_factor(res):
    from alpc.parameters.units import to_si

    st = res.study
    return to_si(f"1 {st.unit}", st.spec, "") if st.unit else 1.0


def _at(res, column, si_values):
    x = res.table[res.parameter_column()].to_numpy(float)
    y = res.table[column].to_numpy(float)
    return np.array([y[np.argmin(np.abs(x - v))] for v in si_values])


def _fmt(values, digits=4):
    return " / ".join(f"{v:.{digits}g}" for v in values)


def _ok(res):
    return res.table[res.table["status"] == "ok"]


def verdict_stroke(res) -> Verdict:
    """Claim 1: longer stroke -> higher average torque and speed with a diminishing rate;
    variances fall."""
    p = res.paper_values
    t, n = _at(res, MEAN["torque"], p), _at(res, MEAN["speed"], p)
    vt, vn = _at(res, VAR["torque"], p), _at(res, VAR["speed"], p)
    rising = np.all(np.diff(t) > 0) and np.all(np.diff(n) > 0)
    diminishing = rising and (t[2] - t[1]) < (t[1] - t[0])
    falling_var = np.all(np.diff(vt) < 0) and np.all(np.diff(vn) < 0)
    rel = (t[2] - t[0]) / t[1]
    weak = abs(rel) < 0.02  # the paper's figures show a visible rise; under 2 % is direction only
    status = "reproduced" if rising and diminishing and falling_var and not weak else (
        "partly reproduced" if rising or falling_var else "not reproduced")
    why = ("" if status == "reproduced" else
           f" The trends have the paper's direction{' but are weak (under 2 % over the range)' if weak else ''}."
           " Physical reason: each reversal costs a fixed overhead (dead time, re-pressurising the dead "
           "volumes, motor breakout) that is short against the 2-4 s stroke, while the exhaust blow-down "
           "of the larger chamber grows with L, so the duty factor barely changes with L (docs/theory/expected_trends.md#physical-arguments).")
    return Verdict("1. A longer stroke gives higher average torque and speed, at a diminishing rate, "
                   "and lower variances.", status,
                   f"L = 700/900/1100 mm: mean torque {_fmt(t)} N m (change {rel:+.1%} over the range), "
                   f"mean speed {_fmt(n)} r/min, torque variance {_fmt(vt)} (N m)^2, speed variance "
                   f"{_fmt(vn)} (r/min)^2. Averages rising: {'yes' if rising else 'no'}; diminishing: "
                   f"{'yes' if diminishing else 'no'}; variances falling: {'yes' if falling_var else 'no'}.{why}")


def verdict_area_ratio(res) -> Verdict:
    """Claim 2: averages peak and variances dip at n = 8; sharp points at 8 vanish at higher n."""
    p = res.paper_values
    t, vt = _at(res, MEAN["torque"], p), _at(res, VAR["torque"], p)
    sharp = _at(res, SHARP, p)
    ok = _ok(res)
    x = ok[res.parameter_column()].to_numpy(float)
    peak_at = x[np.nanargmax(ok[MEAN["torque"]].to_numpy(float))]
    var_min_at = x[np.nanargmin(ok[VAR["torque"]].to_numpy(float))]
    peak8 = t[1] > t[0] and t[1] > t[2]
    dip8 = vt[1] < vt[0] and vt[1] < vt[2]
    sharp_ok = sharp[1] > 0 and sharp[2] < sharp[1]
    n_ok = sum([peak8, dip8, sharp_ok])
    status = "reproduced" if n_ok == 3 else ("partly reproduced" if peak8 or dip8 else "not reproduced")
    why = ""
    if not dip8:
        why += (" The variance has no first-principles reason to dip at n = 8 (docs/theory/expected_trends.md#physical-arguments): in this model "
                "it follows the size of the intra-stroke ramp, which is largest where the flow is largest.")
    if not sharp_ok:
        why += (" The sharp points' presence depends on details (motor breakout, check-valve chatter) the "
                "paper does not give.")
    return Verdict("2. The area ratio matters more than the stroke; averages peak and variances are lowest "
                   "at n = 8; sharp points appear at n = 8 and vanish at higher n.", status,
                   f"n = 6/8/10: mean torque {_fmt(t)} N m (peak at 8: {'yes' if peak8 else 'no'}); torque "
                   f"variance {_fmt(vt)} (N m)^2 (minimum at 8: {'yes' if dip8 else 'no'}); torque sharp "
                   f"points per cycle {_fmt(sharp, 3)}. On the fine grid the mean torque peaks at n = "
                   f"{peak_at:g} and the torque variance is lowest at n = {var_min_at:g}.{why}")


def verdict_orifice(res) -> Verdict:
    """Claim 3: larger orifice -> much higher flow, speed and torque, faster cycling; the gain
    saturates (too large an orifice loses the throttling pressure build-up)."""
    p = res.paper_values
    q, n, period = _at(res, MEAN["flow"], p), _at(res, MEAN["speed"], p), _at(res, PERIOD, p)
    rising = np.all(np.diff(q) > 0) and np.all(np.diff(n) > 0)
    faster = np.all(np.diff(period) < 0)
    ok = _ok(res)
    qf = ok[MEAN["flow"]].to_numpy(float)
    gains = np.diff(qf)
    saturating = len(gains) >= 3 and gains[-1] < gains[0]
    status = "reproduced" if rising and faster and saturating else (
        "partly reproduced" if rising else "not reproduced")
    return Verdict("3. A larger orifice greatly raises flow, speed and torque and speeds up the cycle, "
                   "with diminishing returns beyond about 3.5 mm.", status,
                   f"orifice d_or = 2.5/3.0/3.5 mm: mean flow {_fmt(q)} L/min, mean speed {_fmt(n)} r/min, cycle "
                   f"period {_fmt(period)} s. On the fine grid (2.0-4.5 mm) the flow gain per step falls "
                   f"from {gains[0]:.3g} to {gains[-1]:.3g} L/min (saturating: {'yes' if saturating else 'no'}).")


def verdict_input_pressure(res) -> Verdict:
    """Claim 4: averages rise modestly with p_in; variances basically unchanged (criterion: the
    torque and speed variances change by less than 10 % of their value at 0.6 MPa)."""
    p = res.paper_values
    t, vt, vn = _at(res, MEAN["torque"], p), _at(res, VAR["torque"], p), _at(res, VAR["speed"], p)
    rising = np.all(np.diff(t) > 0)
    change_t, change_n = np.ptp(vt) / vt[1], np.ptp(vn) / vn[1]
    unchanged = change_t < 0.10 and change_n < 0.10
    status = "reproduced" if rising and unchanged else ("partly reproduced" if rising else "not reproduced")
    why = ("" if unchanged else
           " With the accumulator and relief off (the paper-parametric set) nothing caps the pressure peaks, "
           "so the ramp of each stroke, and with it the variance, grows with p_in; the prototype (docs/theory/expected_trends.md#prototype-reference-numbers) found the "
           "variance flat only with the relief valve on (1.56 MPa).")
    return Verdict("4. A higher input pressure raises the averages modestly and leaves the variances "
                   "basically unchanged.", status,
                   f"p_in = 0.5/0.6/0.7 MPa: mean torque {_fmt(t)} N m; torque variance {_fmt(vt)} (N m)^2 "
                   f"(range {change_t:.1%} of the 0.6 MPa value), speed variance {_fmt(vn)} (r/min)^2 "
                   f"(range {change_n:.1%}).{why}")


def verdict_waveform(result) -> Verdict:
    """Claim 5: in each working process torque rises, then declines sharply after a top; at the start
    the pressure rises until the motor breaks out, then drops. Criteria: in every window stroke the
    torque maximum lies in the second half of the stroke and the torque falls from its maximum to
    half of it within 5 % of the stroke time; the start-up pressure peak exceeds the breakout
    pressure and the pressure then drops by at least 20 %."""
    from alpc.analysis.windows import window_strokes
    from alpc.model.derived import derived_quantities

    t, torque = result.t, result["output_torque"]
    late, sharp = [], []
    for a, b in window_strokes(result):
        inside = (t >= a) & (t < b)
        ts, ys = t[inside], torque[inside]
        k = int(np.argmax(ys))
        late.append((ts[k] - a) / (b - a) > 0.5)
        after = np.flatnonzero((t > ts[k]) & (torque < 0.5 * ys[k]))
        sharp.append(after.size > 0 and (t[after[0]] - ts[k]) < 0.05 * (b - a))
    first = t < (result.trigger_times[0] if result.trigger_times else t[-1])  # start-up, before the first stroke end
    p_first = result["delivery_pressure"][first]
    breakout = derived_quantities(result.parameters)["breakout_pressure"]
    k = int(np.argmax(p_first))
    start_ok = p_first[k] > breakout and p_first[k:].min() < 0.8 * p_first[k]
    status = "reproduced" if all(late) and all(sharp) and start_ok else (
        "partly reproduced" if any(late) else "not reproduced")
    return Verdict("5. In each working process the torque and speed rise, then decline sharply after a top "
                   "(pulse-like flow); at start-up the pressure rises to the motor breakout and then drops.",
                   status, f"{sum(late)} of {len(late)} strokes peak in their second half, {sum(sharp)} of "
                   f"{len(sharp)} fall to half their peak within 5 % of the stroke; start-up pressure peak "
                   f"{p_first[k] * 1e-6:.3g} MPa against a breakout pressure of {breakout * 1e-6:.3g} MPa, "
                   f"then down to {p_first[k:].min() * 1e-6:.3g} MPa.")


VERDICTS = {"stroke": verdict_stroke, "area_ratio": verdict_area_ratio, "orifice": verdict_orifice,
            "input_pressure": verdict_input_pressure}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


CURVE_CYCLES = 2  # cycles shown per design after the start-up cycle, as in the paper's time figures


def curve_label(res, value: float) -> str:
    """``"p_in = 0.5 MPa (gauge)"``, ``"n = 8"``: the study symbol, the value in the study's unit
    and the pressure reference where there is one."""
    st = res.study
    text = f"{st.symbol} = {value / _display_factor(res):g} {st.unit}".strip()
    return f"{text} ({st.spec.pressure_reference})" if st.spec.pressure_reference else text


def curve_window(result, cycles: int = CURVE_CYCLES) -> tuple[float, float]:
    """The time span [s] drawn for one design: ``cycles`` complete cycles after the start-up
    cycle (the averaging window's first ones), or the whole run when it has none."""
    from alpc.analysis.design_metrics import window_cycles

    windows = window_cycles(result)
    if not windows:
        return float(result.t[0]), float(result.t[-1])
    return windows[0][0], windows[min(cycles, len(windows)) - 1][1]


def plot_curves(res):
    """Torque and speed over time, one row per curve value (as the paper's time-curve figures):
    each row shows a few cycles after start-up, on axes shared down each column and scaled to
    those cycles, so the start-up spike (stated in the panel) does not flatten the working cycles."""
    plt = _pyplot()
    items = sorted(res.curves.items())
    fig, axes = plt.subplots(len(items), 2, figsize=(11, 2.3 * len(items) + 1.0), squeeze=False,
                             sharey="col")
    spans, peaks = {}, []
    for row, (value, result) in enumerate(items):
        a, b = spans[value] = curve_window(result)
        inside = (result.t >= a) & (result.t <= b)
        for col, (name, unit) in enumerate((("output_torque", "N m"), ("motor_speed", "r/min"))):
            y = result.display(name)[0]
            ax = axes[row, col]
            ax.plot(result.t[inside], y[inside], lw=0.9, color=f"C{row}")
            ax.set_xlim(a, b)
            ax.set_title(f"{curve_label(res, value)}: {'output torque' if col == 0 else 'motor speed'}",
                         fontsize=9, loc="left")
            ax.set_ylabel(f"[{unit}]")
            ax.grid(alpha=0.3)
            before = y[result.t < a]
            if before.size:
                k = int(np.argmax(before))
                peaks.append((ax, col, before[k], unit, result.t[k]))
    for col in range(2):  # shared y range: the shown cycles of every design, with a margin
        lows, highs = [], []
        for value, result in items:
            a, b = spans[value]
            y = result.display(("output_torque", "motor_speed")[col])[0][(result.t >= a) & (result.t <= b)]
            lows.append(y.min())
            highs.append(y.max())
        low, high = min(lows), max(highs)
        pad = 0.06 * (high - low or abs(high) or 1.0)
        axes[0, col].set_ylim(min(0.0, low - pad), high + pad)
        axes[-1, col].set_xlabel("time [s]")
    for ax, col, peak, unit, when in peaks:  # the start-up spike is off the scale: say how high it was
        if peak > axes[0, col].get_ylim()[1]:
            ax.set_title(f"start-up peak {peak:.4g} {unit} at {when:.2g} s (off scale)", loc="right",
                         fontsize=7, color="0.35")
    fig.suptitle(f"{res.study.title}: torque and speed over {CURVE_CYCLES} cycles after start-up "
                 f"({res.study.figures_curves} of the paper)", fontsize=10)
    fig.tight_layout()
    return fig


def _honest_axis(ax, values) -> None:
    """A trend's y axis from zero when its values are of one sign, so that a change of a few
    per cent looks like one; the panel says how large the change is against the largest value."""
    values = values[np.isfinite(values)]
    if not len(values):
        return
    low, high = float(values.min()), float(values.max())
    if low >= 0.0:
        ax.set_ylim(0.0, high * 1.08 if high > 0 else 1.0)
    elif high <= 0.0:
        ax.set_ylim(low * 1.08, 0.0)
    scale = max(abs(low), abs(high))
    if scale > 0:
        ax.text(0.02, 0.04, f"axis from 0; range {100 * (high - low) / scale:.2g} % of the largest", fontsize=7,
                transform=ax.transAxes, color="0.35")


def trend_figure(res, panels, title: str, line_label: str = "fine grid"):
    """Four table columns against the study parameter (``panels``: (column, axis label) pairs),
    every value run as a line and the paper's values as markers, as the paper's trend figures."""
    plt = _pyplot()
    ok = _ok(res)
    factor = _display_factor(res)
    x = ok[res.parameter_column()].to_numpy(float) / factor
    xp = np.array(res.paper_values) / factor
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, (header, label) in zip(axes.flat, panels):
        ax.plot(x, ok[header], "-", color="tab:blue", lw=1, label=line_label)
        ax.plot(xp, _at(res, header, res.paper_values), "o", color="tab:red", label="paper's values")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        _honest_axis(ax, ok[header].to_numpy(float))
    for ax in axes[1]:
        ax.set_xlabel(column(res.study.title, res.study.unit))
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_trends(res):
    """Averages and variances of torque and speed against the study parameter."""
    panels = [(header, header) for header in (MEAN["torque"], MEAN["speed"], VAR["torque"], VAR["speed"])]
    return trend_figure(res, panels, f"{res.study.title}: averages and variances ({res.study.figures_trends} "
                                     f"of the paper)")


def write_study_tables(res, folder: Path) -> None:
    """table.csv and table.parquet of one study into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    res.table.to_csv(folder / "table.csv", index=False)
    res.table.to_parquet(folder / "table.parquet", index=False)


def _table_block(res):
    factor = _display_factor(res)
    metrics = (MEAN["torque"], VAR["torque"], MEAN["speed"], VAR["speed"], MEAN["flow"], PERIOD, SHARP, EFFICIENCY)
    headers = [column(res.study.title, res.study.unit), *metrics, "status"]
    rows = []
    for _, row in res.table.iterrows():
        x = row[res.parameter_column()]
        mark = " (paper)" if np.any(np.isclose(x, res.paper_values)) else ""
        rows.append([f"{x / factor:g}{mark}"] + [row.get(c, math.nan) for c in metrics] + [row["status"]])
    return ("table", headers, rows)


def provenance_text(results: dict) -> str:
    """When and how the studies were run, and what the verdicts can and cannot say: the paper's
    figures are not available here, so magnitudes are not compared, only directions and shapes."""
    from datetime import datetime, timezone

    scenarios = {repr(r.scenario): r.scenario for r in results.values() if r.scenario is not None}
    if len(scenarios) == 1:
        sc = next(iter(scenarios.values()))
        scenario = (f"every run {sc.duration:g} s simulated, output step {sc.output_step * 1e3:g} ms, "
                    f"rtol {sc.rtol:g}, atol {sc.atol:g}")
    else:
        scenario = "scenarios: " + "; ".join(f"{k} {r.scenario.duration:g} s" for k, r in results.items()
                                             if r.scenario is not None)
    return (f"Run on {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC; {scenario}; studies: "
            f"{', '.join(r.study.title for r in results.values())}. The paper's figures (their data) are "
            "not available to this project, so the magnitudes of torque, speed and their variances are not "
            "compared with the paper's: each verdict checks the direction and shape of a trend the paper "
            "states in words, and the numbers in this report are this model's.")


def report_blocks(results: dict, verdicts: list[Verdict]) -> list:
    """The studies' report as blocks (alpc.io.report): verdicts with their numbers, then per study
    a table and its figures."""
    from alpc.version import __version__
    from alpc.io.report import figure_png

    blocks = [("h1", "alpc: the paper's parameter studies"),
              ("p", f"alpc {__version__}; parameter set 'paper' (accumulator and relief off, docs/theory/provenance.md#scenarios); every "
                    "run simulated for the same duration, statistics over the complete cycles after the first. "
                    "Nothing was tuned per study. Criteria: docs/studies.md.")]
    blocks.append(("p", provenance_text(results)))
    if verdicts:
        blocks += [("h2", "The paper's conclusions"), ("table", ["claim", "verdict"], [[v.claim, v.status] for v in verdicts])]
        for v in verdicts:
            blocks += [("h3", v.claim), ("p", f"Verdict: {v.status}. {v.evidence}")]
    for key, res in results.items():
        blocks += [("h2", f"Study: {res.study.title}"), _table_block(res)]
        if res.curves:
            blocks.append(("img", f"study_{key}/curves.png", f"{res.study.title}: torque and speed over time "
                                                            f"({res.study.figures_curves})", figure_png(plot_curves(res))))
        if len(_ok(res)) >= 2:
            blocks.append(("img", f"study_{key}/trends.png", f"{res.study.title}: averages and variances "
                                                            f"({res.study.figures_trends})", figure_png(plot_trends(res))))
    return blocks
