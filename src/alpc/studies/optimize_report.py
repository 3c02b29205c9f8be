"""Tables, figures and the report of an optimisation (docs/optimisation.md): the front (2-D or
pairwise) with the base and the paper's designs, parallel coordinates of the front, hypervolume
convergence, and the chosen design's torque and speed beside the base design's (for a drive
scenario, the command that drives it). For the built-in ``paper`` problem the report also answers
the paper's four choices with numbers from the run. Metric units and columns come from the spec
(``spec.units``, ``spec.column``), so a drive's ``tank_exergy_per_distance [Wh/km]`` is handled like
``torque_mean [N m]``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from alpc.analysis.design_metrics import column_name
from alpc.io.report import fmt
from alpc.studies.optimize import REFERENCE, normalise, objective_matrix, one_at_a_time_labels
from alpc.studies.runner import parameter_column
from alpc.models import model_of_scenario
from alpc.studies.spec import scenario_text


def _label(spec, metric: str) -> str:
    return spec.column(metric)


def sweep_columns(frame) -> list[str]:
    """The sweep table's columns of an evaluations table (no generation, feasibility)."""
    return [c for c in frame.columns if c not in ("generation", "feasible", "violation", "label")]


def write_tables(stage: Path, outcome) -> None:
    """evaluations.csv/.parquet, pareto.csv/.parquet (sweep-table columns) and convergence.csv."""
    table = outcome.evaluations
    table.to_csv(stage / "evaluations.csv", index=False)
    table.to_parquet(stage / "evaluations.parquet", index=False)
    pareto = table.iloc[outcome.front][sweep_columns(table)]
    pareto.to_csv(stage / "pareto.csv", index=False)
    pareto.to_parquet(stage / "pareto.parquet", index=False)
    outcome.convergence.to_csv(stage / "convergence.csv", index=False)


def _values(spec, frame):
    return objective_matrix({o.metric: frame[spec.column(o.metric)].to_numpy(float) for o in spec.objectives},
                            spec.objectives)


def _panel_grid(count: int):
    """A figure of ``count`` panels, at most three to a row (the unused ones blank)."""
    from alpc.io.figures import pyplot

    cols = min(count, 3)
    rows = math.ceil(count / cols)
    fig, axes = pyplot().subplots(rows, cols, figsize=(5.2 * cols, 4.4 * rows), squeeze=False)
    for ax in list(axes.flat)[count:]:
        ax.axis("off")
    return fig, list(axes.flat)[:count]


def _finish(fig, axes, title: str):
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_front(spec, outcome, references):
    """All feasible designs (grey), the front (blue), the knee (star), base and paper's designs;
    with one objective there is no front to draw, so the objective against each parameter."""
    if len(spec.objectives) == 1:
        return plot_single_objective(spec, outcome, references)
    objectives = spec.objectives
    table = outcome.evaluations
    n = len(objectives)
    pairs = [(0, 1)] if n == 2 else [(i, j) for i in range(n) for j in range(i + 1, n)]
    fig, axes = _panel_grid(len(pairs))
    ok = table[table["feasible"]]
    front = table.iloc[outcome.front]
    chosen = table.iloc[[outcome.chosen]]
    ref_ok = references[references["status"] == "ok"] if references is not None else None
    for ax, (i, j) in zip(axes, pairs):
        xi, yj = spec.column(objectives[i].metric), spec.column(objectives[j].metric)
        ax.plot(ok[xi], ok[yj], ".", color="0.75", ms=4, label="feasible designs")
        ax.plot(front[xi], front[yj], "o", color="tab:blue", ms=5, label="Pareto front")
        ax.plot(chosen[xi], chosen[yj], "*", color="tab:orange", ms=16, mec="k", label="chosen (knee)")
        if ref_ok is not None and len(ref_ok):
            base = ref_ok[ref_ok["label"] == "base"]
            paper = ref_ok[ref_ok["label"] != "base"]
            ax.plot(base[xi], base[yj], "s", color="tab:red", ms=9, mec="k", label="base design")
            if len(paper):
                ax.plot(paper[xi], paper[yj], "^", color="tab:green", ms=7, mec="k", label="paper's designs")
        ax.set_xlabel(f"{_label(spec, objectives[i].metric)} ({objectives[i].direction})")
        ax.set_ylabel(f"{_label(spec, objectives[j].metric)} ({objectives[j].direction})")
        ax.grid(alpha=0.3)
    return _finish(fig, axes, "Pareto front" + (" (pairwise projections)" if n > 2 else ""))


def plot_single_objective(spec, outcome, references):
    """One objective: every feasible design's value against each searched parameter (grey), the
    infeasible ones (red crosses), the best design (star) and the base design (square), so the
    optimum's position in its range and the flatness of the objective around it can be read."""
    from alpc.parameters import SPECS_BY_NAME
    from alpc.parameters.units import from_si

    objective = spec.objectives[0]
    table = outcome.evaluations
    ok, chosen = table[table["feasible"]], table.iloc[[outcome.chosen]]
    broken = table[~table["feasible"] & (table["status"] == "ok")]  # simulated, outside a constraint
    y = spec.column(objective.metric)
    ranges = list(spec.parameters)
    fig, axes = _panel_grid(len(ranges))
    ref_ok = references[references["status"] == "ok"] if references is not None else None
    for ax, r in zip(axes, ranges):
        x, p = parameter_column(r.name), SPECS_BY_NAME[r.name]
        shown = lambda frame: [from_si(float(v), p) for v in frame[x]]  # noqa: E731 (the display unit)
        ax.plot(shown(ok), ok[y], ".", color="0.6", ms=5, label="feasible designs")
        if len(broken):
            ax.plot(shown(broken), broken[y], "x", color="tab:red", ms=5, alpha=0.6, label="infeasible (constraints)")
        ax.plot(shown(chosen), chosen[y], "*", color="tab:orange", ms=16, mec="k", label="best design")
        if ref_ok is not None and len(ref_ok) and x in ref_ok:
            base = ref_ok[ref_ok["label"] == "base"]
            ax.plot(shown(base), base[y], "s", color="tab:red", ms=9, mec="k", label="base design")
        ax.set_xlabel(f"{r.name} [{p.display_unit or '-'}]")
        ax.set_ylabel(f"{_label(spec, objective.metric)} ({objective.direction})")
        ax.grid(alpha=0.3)
    return _finish(fig, axes, "The objective against each parameter")


def _wrapped(name: str, width: int = 18) -> str:
    """A long snake_case name on lines of about ``width`` characters, broken after underscores."""
    lines, line = [], ""
    for part in name.split("_"):
        piece = part if not line else f"_{part}"
        if line and len(line) + len(piece) > width:
            lines.append(line + "_")
            line = part
        else:
            line += piece
    return "\n".join(lines + [line])


def plot_parallel(spec, outcome):
    """Parallel coordinates of the front: parameters scaled to their search ranges, objectives to
    the front's range (1 = best); the chosen design in orange."""
    from alpc.io.figures import pyplot
    from alpc.studies.optimize import to_unit

    plt = pyplot()
    front = outcome.evaluations.iloc[outcome.front]
    axes_names, columns = [], []
    for r in spec.parameters:  # each axis from the range's low end (0) to its high end (1), with units
        if r.values is not None:  # a catalogue: its values at the centres of equal bins
            axes_names.append(f"{r.name}\n{len(r.values)} values:\n{_quantity(r.name, r.low)} .. {_quantity(r.name, r.high)}")
        else:
            axes_names.append(f"{r.name}\n0: {_quantity(r.name, r.low)}\n1: {_quantity(r.name, r.high)}")
        columns.append(np.array([to_unit(r, v) for v in front[parameter_column(r.name)]]))
    F = outcome.F[outcome.front]
    scaled = 1.0 - normalise(F, F.min(axis=0), F.max(axis=0))
    for j, o in enumerate(spec.objectives):  # from the front's worst (0) to its best (1) value
        values = front[spec.column(o.metric)].to_numpy(float)
        worst, best = (values.min(), values.max()) if o.direction == "max" else (values.max(), values.min())
        unit = spec.units[o.metric]
        axes_names.append(f"{_wrapped(o.metric)} ({o.direction})\n0: {fmt(worst)} {unit}\n1: {fmt(best)} {unit}")
        columns.append(scaled[:, j])
    data = np.column_stack(columns)
    chosen = list(outcome.front).index(outcome.chosen)
    fig, ax = plt.subplots(figsize=(max(8, 1.6 * len(axes_names)), 4.8))
    x = np.arange(len(axes_names))
    for k, line in enumerate(data):
        if k != chosen:
            ax.plot(x, line, color="tab:blue", alpha=0.35, lw=0.9)
    ax.plot(x, data[chosen], color="tab:orange", lw=2.5, label="chosen (knee)")
    ax.set_xticks(x, axes_names, fontsize=7)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("scaled value (see each axis)")
    ax.axvline(len(spec.parameters) - 0.5, color="k", lw=0.8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Parallel coordinates of the Pareto front", fontsize=10)
    fig.tight_layout()
    return fig


def plot_convergence(outcome):
    from alpc.io.figures import pyplot

    plt = pyplot()
    c = outcome.convergence
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(c["evaluations"], c["hypervolume"], "o-", ms=3)
    ax.set_xlabel("evaluations")
    ax.set_ylabel(f"hypervolume (normalised, reference {REFERENCE:g})")
    ax.grid(alpha=0.3)
    ax.set_title("Convergence of the front's hypervolume", fontsize=10)
    fig.tight_layout()
    return fig


def plot_curves(chosen_result, base_result):
    from alpc.io.figures import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for result, label, color in ((base_result, "base design", "tab:red"), (chosen_result, "chosen design", "tab:blue")):
        axes[0].plot(result.t, result["output_torque"], lw=0.8, color=color, label=label)
        axes[1].plot(result.t, result.display("motor_speed")[0], lw=0.8, color=color, label=label)
    axes[0].set_ylabel("output torque [N m]")
    axes[1].set_ylabel("motor speed [r/min]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("Chosen design against the base design", fontsize=10)
    fig.tight_layout()
    return fig


def _complete(rows, columns) -> bool:
    return len(rows) == 3 and all(r["status"] == "ok" and all(math.isfinite(r[c]) for c in columns) for r in rows)


def _dominated_by(front_F, point):
    """How many front points dominate ``point`` (all minimised); None if it is undefined."""
    if not np.all(np.isfinite(point)):
        return None
    return int(np.sum(np.all(front_F <= point, axis=1) & np.any(front_F < point, axis=1)))


def _spearman(x, y) -> float:
    from scipy.stats import spearmanr

    ok = np.isfinite(x) & np.isfinite(y)
    return float(spearmanr(x[ok], y[ok]).statistic) if ok.sum() > 2 else math.nan


def _shown(count) -> str:
    return "(undefined: no complete cycles)" if count is None else str(count)


def _base_text(spec) -> str:
    return ", ".join(f"{r.name} = {spec.base.quantity_text(r.name)}" for r in spec.parameters)


def _quantity(name: str, value: float) -> str:
    from alpc.parameters import SPECS_BY_NAME
    from alpc.parameters.units import format_quantity

    return format_quantity(float(value), SPECS_BY_NAME[name]) if math.isfinite(value) else "-"


def rerun_command(scenario) -> str:
    """How a user runs the chosen design again, in the scenario the optimiser used."""
    return " ".join(["alpc simulate --params chosen.toml", *scenario.command_options()])


def _references_title(references) -> str:
    """"Base and paper's designs", or "The base design" when the base is not the paper's set."""
    return "The base design" if references is None or len(references) == 1 else "Base and paper's designs"


def references_block(spec, outcome, references):
    """A table of the base and paper's designs: their objectives and how many front designs dominate them."""
    if references is None:
        return []
    front_F = outcome.F[outcome.front]
    F = _values(spec, references)
    headers = ["design"] + [_label(spec, o.metric) for o in spec.objectives] + ["front designs dominating it", "status"]
    rows = []
    for k, (_, row) in enumerate(references.iterrows()):
        dominated = _dominated_by(front_F, F[k]) if row["status"] == "ok" else None
        rows.append([row["label"]] + [row[spec.column(o.metric)] for o in spec.objectives]
                    + [_shown(dominated), row["status"]])
    return [("h2", f"{_references_title(references)} against the front"), ("table", headers, rows),
            ("p", "0 front designs dominating it means the design is itself on (or beside) the front: no searched "
                  "design is at least as good on every objective and better on one.")]


def paper_answers(spec, outcome, references) -> list:
    """The paper's choices answered from this run (built-in ``paper`` problem)."""
    table = outcome.evaluations
    front = table.iloc[outcome.front]
    ok = table[table["feasible"]]
    front_F = outcome.F[outcome.front]
    ref = references.set_index("label")
    torque, air = column_name("torque_mean"), column_name("air_mass_per_cycle")
    eff, var = column_name("efficiency_shaft_over_air_exergy"), column_name("torque_cycle_variance")
    col = {k: parameter_column(n) for k, n in (("n", "convertor.area_ratio"), ("p", "supply.pressure"),
                                             ("d_or", "hydraulics.orifice_diameter"), ("L", "convertor.stroke"))}
    answers = [("h2", "The paper's choices, answered from this run")]

    def reference_dominated(label):
        if label not in ref.index or ref.loc[label, "status"] != "ok":
            return None
        return _dominated_by(front_F, _values(spec, ref.loc[[label]])[0])

    n = front[col["n"]].to_numpy(float)
    base_dom = reference_dominated("base")
    answers.append(("h3", "Is the area ratio n = 8 on the front?"))
    verdict = ("Answer: unknown (the base design has undefined metrics). " if base_dom is None else
               "Answer: yes, the paper's design is on the front. " if base_dom == 0 else
               f"Answer: no, the paper's design is dominated by {base_dom} front designs. ")
    answers.append(("p", verdict + f"The front's {len(front)} designs span n = {n.min():.3g} to {n.max():.3g} (median "
                         f"{np.median(n):.3g}); {int(np.sum(np.abs(n - 8) <= 0.5))} of them have n within 8 +- 0.5. "
                         f"The base design ({_base_text(spec)}) is dominated by "
                         f"{_shown(base_dom)} front designs"
                         f"{' (it is on the front)' if base_dom == 0 else ''}. Along the front, n correlates with "
                         f"mean torque at Spearman rho = {_spearman(n, front[torque].to_numpy(float)):+.2f} and "
                         f"with efficiency at rho = {_spearman(n, front[eff].to_numpy(float)):+.2f}."))
    p = front[col["p"]].to_numpy(float) / 1e6
    dom65 = reference_dominated("paper choice 0.65 MPa")
    answers.append(("h3", "Where is the input pressure 0.65 MPa?"))
    verdict = ("Answer: unknown (undefined metrics). " if dom65 is None else
               "Answer: the 0.65 MPa design is on the front. " if dom65 == 0 else
               f"Answer: the 0.65 MPa design is off the front (dominated by {dom65} front designs). ")
    answers.append(("p", verdict + f"Front designs use {p.min():.3g} to {p.max():.3g} MPa (median {np.median(p):.3g} MPa; "
                         f"{int(np.sum(np.abs(p - 0.65) <= 0.025))} within 0.65 +- 0.025 MPa); the knee design uses "
                         f"{table.iloc[outcome.chosen][col['p']] / 1e6:.3g} MPa. The paper's design at 0.65 MPa is "
                         f"dominated by {_shown(dom65)} front designs. Along the front, pressure "
                         f"correlates with mean torque at rho = {_spearman(p, front[torque].to_numpy(float)):+.2f} and "
                         f"with efficiency at rho = {_spearman(p, front[eff].to_numpy(float)):+.2f}."))
    d_or = ok[col["d_or"]].to_numpy(float) * 1e3  # orifice diameters [mm], feasible designs
    d_or_front = front[col["d_or"]].to_numpy(float) * 1e3
    one = [ref.loc[k] for k in one_at_a_time_labels(spec, "orifice") if k in ref.index]
    trend = ""
    if _complete(one, (torque, var, eff)):
        trend = (f" One at a time (2.5 / 3 / 3.5 mm, the rest at the paper's values): mean torque "
                 f"{' / '.join(fmt(r[torque]) for r in one)} N m, torque variance per cycle "
                 f"{' / '.join(fmt(r[var]) for r in one)} (N m)^2, efficiency {' / '.join(fmt(r[eff]) for r in one)}.")
    rho = {"mean torque": _spearman(d_or, ok[torque].to_numpy(float)),
           "torque variance": -_spearman(d_or, ok[var].to_numpy(float)),
           "efficiency": _spearman(d_or, ok[eff].to_numpy(float))}  # sign: > 0 is better
    worse = [k for k, v in rho.items() if v < 0]
    at_limit = np.mean(d_or_front >= 4.4)
    verdict = ("Answer: yes, every objective improves with it and most of the front sits at the limit. "
               if not worse and at_limit > 0.5 else
               f"Answer: no, a bigger orifice worsens the {' and the '.join(worse)}. " if worse else
               f"Answer: not always: every objective improves with it on average, but only {at_limit:.0%} of the "
               f"front sits at the 4.5 mm limit. ")
    answers.append(("h3", "Is a bigger orifice always better?"))
    answers.append(("p", verdict + f"Over all {len(ok)} feasible designs the orifice correlates with mean torque at rho = "
                         f"{_spearman(d_or, ok[torque].to_numpy(float)):+.2f}, with torque variance at rho = "
                         f"{_spearman(d_or, ok[var].to_numpy(float)):+.2f} and with efficiency at rho = "
                         f"{_spearman(d_or, ok[eff].to_numpy(float)):+.2f}. The front uses {d_or_front.min():.3g} to {d_or_front.max():.3g} mm "
                         f"(median {np.median(d_or_front):.3g} mm; {int(np.sum(d_or_front >= 4.4))} of {len(d_or_front)} at the 4.5 mm limit)."
                         + trend + " 'Always better' holds only if every correlation has the better sign and the "
                         "front sits at the upper limit."))
    L = front[col["L"]].to_numpy(float)
    Lall = ok[col["L"]].to_numpy(float)
    one = [ref.loc[k] for k in one_at_a_time_labels(spec, "stroke") if k in ref.index]
    cost, verdict = "", ""
    if _complete(one, (torque, air, eff)):
        gain, spent = one[2][torque] / one[0][torque] - 1, one[2][air] / one[0][air] - 1
        verdict = (f"Answer: hardly: one at a time, 0.7 -> 1.1 m gives {gain:+.1%} mean torque for {spent:+.1%} air "
                   f"per cycle. " if abs(gain) < 0.02 else
                   f"Answer: it pays {gain:+.1%} mean torque for {spent:+.1%} air per cycle (0.7 -> 1.1 m, one at a "
                   f"time). ")
        cost = (f" One at a time (0.7 / 0.9 / 1.1 m): mean torque {' / '.join(fmt(r[torque]) for r in one)} N m "
                f"({(one[2][torque] / one[0][torque] - 1):+.1%} from 0.7 to 1.1 m) for air per cycle "
                f"{' / '.join(fmt(r[air] * 1e3) for r in one)} g ({(one[2][air] / one[0][air] - 1):+.1%}), "
                f"efficiency {' / '.join(fmt(r[eff]) for r in one)}.")
    answers.append(("h3", "Does a longer stroke pay, and at what cost in air per cycle?"))
    answers.append(("p", verdict + f"Over all feasible designs the stroke correlates with mean torque at rho = "
                         f"{_spearman(Lall, ok[torque].to_numpy(float)):+.2f}, with air per cycle at rho = "
                         f"{_spearman(Lall, ok[air].to_numpy(float)):+.2f} and with efficiency at rho = "
                         f"{_spearman(Lall, ok[eff].to_numpy(float)):+.2f}. The front uses L = {L.min():.3g} to "
                         f"{L.max():.3g} m (median {np.median(L):.3g} m)." + cost))
    return answers


def report_blocks(spec, outcome, references, curves, command: str, paper: bool = False) -> list:
    from alpc.io.report import figure_png
    from alpc.version import __version__

    table = outcome.evaluations
    chosen = table.iloc[outcome.chosen]
    failed = int((table["status"] != "ok").sum())
    short_rows = short_designs(table)
    short, short_front = int(short_rows.sum()), int(short_rows.iloc[outcome.front].sum())
    objectives = ", ".join(f"{o.direction} {spec.column(o.metric)}" for o in spec.objectives)
    constraints = "; ".join(f"{c.metric} {c.text}" for c in spec.constraints) or "none"
    last = outcome.convergence.iloc[-1]
    blocks = [("h1", f"alpc optimize: {spec.origin}"),
              ("p", f"alpc {__version__}; `{command}`. Method {spec.method} (pymoo), population {spec.population}, "
                    f"{spec.generations} generations, seed {spec.seed}; base set '{spec.base.name}', "
                    f"{scenario_text(spec.scenario)} per design. Objectives: {objectives}. Constraints: "
                    f"{constraints}."),
              ("p", f"{len(table)} designs evaluated, {int(table['feasible'].sum())} feasible, {failed} failed to "
                    f"simulate (kept in evaluations.csv as infeasible), {short} ran but with fewer complete "
                    f"cycles than asked for (their message says how many; with none they have no averages and "
                    f"are infeasible); {len(outcome.front)} on the Pareto front"
                    + (f", {short_front} of them with fewer cycles." if short_front else ".")),
              ("p", f"Hypervolume: objectives minimised (max objectives negated) and normalised so that 0 is the "
                    f"best and 1 the worst value on the final front; reference point ({', '.join([f'{REFERENCE:g}'] * len(spec.objectives))}). "
                    f"Final hypervolume {last['hypervolume']:.4g}."),
              ("h2", "Chosen design" + (" (knee point of the front)" if len(spec.objectives) > 1 else "")),
              ("table", ["quantity", "chosen", "base"],
               [[r.name, _quantity(r.name, chosen[parameter_column(r.name)]), spec.base.quantity_text(r.name)]
                for r in spec.parameters]
               + ([[_label(spec, o.metric), chosen[spec.column(o.metric)],
                    references.iloc[0][spec.column(o.metric)]] for o in spec.objectives] if references is not None else [])),
              ("p", f"chosen.toml holds it as a parameter file: {rerun_command(spec.scenario)}.")]
    if paper:
        blocks += paper_answers(spec, outcome, references)
    blocks += references_block(spec, outcome, references)
    blocks.append(("img", "figures/front.png", f"The Pareto front with {_references_title(references)[0].lower()}{_references_title(references)[1:]}",
                   figure_png(plot_front(spec, outcome, references))))
    if len(spec.objectives) > 1:
        blocks.append(("img", "figures/parallel.png", "Parallel coordinates of the front",
                       figure_png(plot_parallel(spec, outcome))))
    blocks.append(("img", "figures/convergence.png", "Hypervolume convergence", figure_png(plot_convergence(outcome))))
    if curves is not None:
        blocks.append(("img", "figures/chosen_vs_base.png", "Torque and speed of the chosen and the base design",
                       figure_png(plot_curves(*curves))))
    front = table.iloc[outcome.front]
    headers = ["design"] + [r.name for r in spec.parameters] + [_label(spec, o.metric) for o in spec.objectives]
    rows = [[row["design_id"]] + [_quantity(r.name, row[parameter_column(r.name)]) for r in spec.parameters]
            + [row[spec.column(o.metric)] for o in spec.objectives] for _, row in front.iterrows()]
    blocks += [("h2", "The front (pareto.csv)"), ("table", headers, rows)]
    if failed:
        first = table[table["status"] != "ok"].iloc[0]
        blocks.append(("warn", f"{failed} designs failed to simulate; the first, {first['design_id']}: {first['message']}"))
    if short:
        first = table[short_rows].iloc[0]
        blocks.append(("warn", f"{short} designs have fewer complete cycles than the scenario asks for"
                               f"{f' ({short_front} on the front)' if short_front else ''}; the first, "
                               f"{first['design_id']}: {first['message']}"))
    if short_rows.iloc[outcome.chosen]:
        blocks.append(("warn", f"the chosen design has fewer cycles than asked for: {chosen['message']}"))
    return blocks


def short_designs(table):
    """The rows that ran but rest on fewer complete cycles than asked for (or none): status ok with
    a message (the summary's note)."""
    return (table["status"] == "ok") & (table["message"].fillna("").astype(str) != "")


def optimise_to_folder(spec, out_dir, command: str, resume: bool = False, workers=None, scheduler=None,
                       dask_local=None, progress: bool = True, paper: bool = False):
    """Run ``spec`` on the model (generation stores in ``out_dir``), then write the tables,
    chosen.toml, optimize.json and the report atomically (staged_output). Returns the outcome."""
    from alpc.io.outputs import staged_output, write_json
    from alpc.io.report import write_report
    from alpc.simulation import simulate
    from alpc.studies.optimize import (ModelEvaluator, Problem, chosen_parameter_set, evaluate_references, optimise,
                                       shared_cluster)
    from alpc.version import __version__

    with shared_cluster(scheduler, dask_local, workers) as (scheduler, dask_local):
        evaluator = ModelEvaluator(spec, out_dir, resume=resume, workers=workers, scheduler=scheduler,
                                   dask_local=dask_local, progress=progress)
        evaluator.check_out()
        outcome = optimise(Problem.from_spec(spec), evaluator, metric_column=spec.column)
        executor = dict(workers=workers, scheduler=scheduler, dask_local=dask_local)
        references = evaluate_references(spec, out_dir, resume, executor, progress)
    chosen = chosen_parameter_set(spec, outcome, command)
    # A drive's trace is drawn by alpc drive (the report gives the command); the convertor's curves here.
    curves = ((simulate(chosen, spec.scenario), simulate(spec.base, spec.scenario))
              if model_of_scenario(spec.scenario).study_curves else None)
    outcome.attrs.update(resumed=evaluator.resumed, seconds=evaluator.seconds)
    with staged_output(out_dir, into_store=True) as stage:
        write_tables(stage, outcome)
        references.to_csv(stage / "reference-designs.csv", index=False)
        (stage / "chosen.toml").write_text(chosen.to_toml(), encoding="utf-8")
        row = outcome.evaluations.iloc[outcome.chosen]
        write_json(stage / "optimize.json", {
            "spec": spec.origin, "command": command, "method": spec.method, "population": spec.population,
            "generations": spec.generations, "seed": spec.seed, "evaluations": len(outcome.evaluations),
            "feasible": int(outcome.feasible.sum()), "failed": int((outcome.evaluations["status"] != "ok").sum()),
            "too_few_cycles": int(short_designs(outcome.evaluations).sum()),
            "front_size": len(outcome.front), "chosen_design": row["design_id"],
            "objectives": [{"metric": o.metric, "direction": o.direction, "unit": spec.units[o.metric]}
                           for o in spec.objectives],
            "constraints": [{"metric": c.metric, "bound": c.text} for c in spec.constraints],
            "scenario": spec.scenario.to_dict(),
            "hypervolume": {"final": float(outcome.convergence["hypervolume"].iloc[-1]),
                            "reference_point": [REFERENCE] * len(spec.objectives),
                            "space": "objectives minimised (max negated), 0 = ideal and 1 = nadir of the final front",
                            "ideal": outcome.ideal.tolist(), "nadir": outcome.nadir.tolist()},
            "resumed_designs": evaluator.resumed, "alpc_version": __version__})
        write_report(report_blocks(spec, outcome, references, curves, command, paper=paper), stage, "report",
                     f"alpc optimize {spec.origin}")
    return outcome
