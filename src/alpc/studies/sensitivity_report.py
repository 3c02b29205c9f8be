"""Tables, bar charts and the report of a sensitivity analysis (docs/sensitivity.md); for the
built-in ``paper`` problem the report compares the indices with the paper's one-at-a-time studies."""
from __future__ import annotations

import math

import numpy as np

from alpc.io.report import fmt
from alpc.studies.spec import scenario_text

MATTERS = 0.05  # a parameter "matters" for a metric when its total index is at least this


def _quantity(name: str, value: float) -> str:
    from alpc.parameters import SPECS_BY_NAME
    from alpc.parameters.units import format_quantity

    return format_quantity(float(value), SPECS_BY_NAME[name]) if name in SPECS_BY_NAME else fmt(value)


def plot_bars(spec, indices, metric: str):
    """S1 and ST (Sobol') or mu* (Morris) per parameter with their 95 % bootstrap intervals."""
    from alpc.io.figures import pyplot

    plt = pyplot()
    rows = indices[indices["metric"] == metric]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(max(5, 1.4 * len(rows)), 3.6))
    if spec.method == "sobol":
        ax.bar(x - 0.18, rows["S1"], 0.36, yerr=rows["S1_conf"], capsize=3, label="S1 (first order)")
        ax.bar(x + 0.18, rows["ST"], 0.36, yerr=rows["ST_conf"], capsize=3, label="ST (total)")
        ax.set_ylabel("Sobol' index")
    else:
        ax.bar(x, rows["mu_star"], 0.5, yerr=rows["mu_star_conf"], capsize=3, label="mu*")
        ax.set_ylabel(f"mu* [{spec.units[metric]}]")
    ax.set_xticks(x, rows["parameter"], fontsize=7, rotation=25, ha="right")  # dotted names are long
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    ax.set_title(f"{metric}: sensitivity (95 % intervals)", fontsize=9)
    fig.tight_layout()
    return fig


def one_at_a_time(spec, references):
    """Relative effect of each parameter in the paper's one-at-a-time studies: the range of the
    metric over the paper's three values divided by the base value (NaN where not available)."""
    from alpc.studies.optimize import one_at_a_time_labels
    from alpc.studies.paper import STUDIES

    ref = references.set_index("label")
    effects = {}
    for key, study in STUDIES.items():
        if study.parameter not in [r.name for r in spec.parameters]:
            continue
        labels = [k for k in one_at_a_time_labels(spec, key) if k in ref.index]
        for m in spec.metrics:
            values = np.array([ref.loc[k, spec.column(m)] for k in labels], dtype=float)
            base = ref.loc["base", spec.column(m)]
            effects[(m, study.parameter)] = (float(np.ptp(values) / abs(base)) if len(values) == 3 and
                                              np.all(np.isfinite(values)) and base else math.nan)
    return effects


def report_blocks(outcome, command: str, references=None) -> list:
    from alpc.io.report import figure_png
    from alpc.version import __version__

    spec = outcome.spec
    sample = outcome.sample
    n = len(sample)
    what = (f"Sobol' (Saltelli sampling, N = {spec.samples} base points, {n} runs; bootstrap of {spec.resamples} "
            f"resamples, 95 % intervals{'; second order' if spec.second_order else ''})" if spec.method == "sobol"
            else f"Morris ({spec.samples} trajectories, {spec.levels} levels, {n} runs)")
    blocks = [("h1", f"alpc sensitivity: {spec.origin}"),
              ("p", f"alpc {__version__}; `{command}`. {what}; seed {spec.seed}; base set '{spec.base.name}', "
                    f"{scenario_text(spec.scenario)} per design. Parameters: "
                    + "; ".join(f"{r.name} in [{_quantity(r.name, r.low)}, {_quantity(r.name, r.high)}]"
                                f"{' (log-uniform)' if r.scale == 'log' else ''}" for r in spec.parameters) + ".")]
    for note in outcome.warnings:
        blocks.append(("warn", note))
    key = "ST" if spec.method == "sobol" else "mu_star"
    blocks.append(("h2", "Which parameters matter"))
    lines = []
    for m in spec.metrics:
        rows = outcome.indices[outcome.indices["metric"] == m].sort_values(key, ascending=False)
        if spec.method == "sobol":
            top = [f"{r.parameter} (ST {r.ST:.2f})" for r in rows.itertuples() if r.ST >= MATTERS]
            interaction = float(rows["ST"].sum() - rows["S1"].sum())
            lines.append(f"{m}: {', '.join(top) or 'no parameter reaches ST >= 0.05'}; sum ST - sum S1 = "
                         f"{interaction:.2f} (interactions).")
        else:
            lines.append(f"{m}: by mu*, " + ", ".join(f"{r.parameter} ({r.mu_star:.3g}, sigma {r.sigma:.3g})"
                                                      for r in rows.itertuples()) + ".")
    blocks.append(("p", " ".join(lines)))
    blocks.append(("p", "A parameter matters for a metric when its total index ST is at least 0.05: it carries at "
                        "least 5 % of the metric's variance over the ranges, alone or with others."
                   if spec.method == "sobol" else
                   "mu* is the mean absolute elementary effect (the change of the metric over a step of 1/(levels-1) "
                   "of the range, in the metric's unit); sigma large against mu* means non-linear or interacting."))
    cols = (["metric", "parameter", "S1", "S1_conf", "ST", "ST_conf"] if spec.method == "sobol"
            else ["metric", "parameter", "mu_star", "mu_star_conf", "sigma"])
    blocks += [("h2", "Indices (indices.csv)"), ("table", cols, outcome.indices[cols].values.tolist())]
    if references is not None:
        effects = one_at_a_time(spec, references)
        if effects:
            blocks.append(("h2", "Against the paper's one-at-a-time studies"))
            rows, agree = [], []
            for m in spec.metrics:
                sub = outcome.indices[outcome.indices["metric"] == m].set_index("parameter")
                names = [r.name for r in spec.parameters if (m, r.name) in effects]
                oat = {p: effects[(m, p)] for p in names}
                for p in names:
                    rows.append([m, p, oat[p], sub.loc[p, key]])
                if all(math.isfinite(v) for v in oat.values()):
                    a = max(oat, key=oat.get)
                    b = sub.loc[names, key].idxmax()
                    agree.append(f"{m}: one at a time ranks {a} first, {key} ranks {b} first"
                                 f"{' (same)' if a == b else ' (different)'}")
            blocks.append(("table", ["metric", "parameter", "one-at-a-time range / base value", key], rows))
            blocks.append(("p", "One at a time, each parameter takes the paper's three values with the others at the "
                                "base set. " + "; ".join(agree) + "."))
    blocks.append(("h2", "Convergence check"))
    conv = outcome.convergence
    ccols = ["metric", "parameter", "N"] + (["S1", "ST"] if spec.method == "sobol" else ["mu_star"])
    blocks.append(("table", ccols, conv[ccols].values.tolist()))
    blocks.append(("p", f"Indices at N/4, N/2 and N; an index that moves by more than {0.05:g} "
                        f"{'(absolute)' if spec.method == 'sobol' else '(of the largest mu*)'} between N/2 and N is "
                        f"flagged above as not settled."))
    for m in spec.metrics:
        blocks.append(("img", f"figures/{m}.png", f"{m}: indices with 95 % intervals",
                       figure_png(plot_bars(spec, outcome.indices, m))))
    return blocks


def sensitivity_to_folder(spec, out_dir, command: str, resume=False, workers=None, scheduler=None,
                          dask_local=None, progress=True, paper=False):
    """Run the sample on the model, analyse and write indices, the sample table, convergence and
    the report (staged). On failed designs (Sobol') writes sample.csv and failures.csv, then
    raises :class:`~alpc.studies.sensitivity.SampleFailure`."""
    from pathlib import Path

    from alpc.io.outputs import staged_output, write_json
    from alpc.io.report import write_report
    from alpc.studies.optimize import evaluate_references, shared_cluster
    from alpc.studies.sensitivity import SampleFailure, model_evaluator, run_sensitivity

    with shared_cluster(scheduler, dask_local, workers) as (scheduler, dask_local):
        evaluate = model_evaluator(spec, out_dir, resume, workers, scheduler, dask_local, progress)
        try:
            outcome = run_sensitivity(spec, evaluate, spec.column)
        except SampleFailure as exc:
            frame = exc.sample
            with staged_output(out_dir, into_store=True) as stage:
                frame.to_csv(stage / "sample.csv", index=False)
                frame[frame["status"] != "ok"].to_csv(stage / "failures.csv", index=False)
            raise SampleFailure(f"{exc} (in {Path(out_dir) / 'failures.csv'})") from None
        references = None
        if paper:
            references = evaluate_references(spec, out_dir, resume, dict(workers=workers, scheduler=scheduler,
                                                                         dask_local=dask_local), progress)
    with staged_output(out_dir, into_store=True) as stage:
        outcome.indices.to_csv(stage / "indices.csv", index=False)
        outcome.indices.to_parquet(stage / "indices.parquet", index=False)
        outcome.sample.to_csv(stage / "sample.csv", index=False)
        outcome.sample.to_parquet(stage / "sample.parquet", index=False)
        outcome.convergence.to_csv(stage / "convergence.csv", index=False)
        if outcome.second_order is not None:
            outcome.second_order.to_csv(stage / "indices_second_order.csv", index=False)
        if references is not None:
            references.to_csv(stage / "reference-designs.csv", index=False)
        write_json(stage / "sensitivity.json", {"spec": spec.origin, "command": command, "method": spec.method,
                                                "samples": spec.samples, "runs": len(outcome.sample),
                                                "seed": spec.seed, "metrics": list(spec.metrics),
                                                "dropped_trajectories": outcome.dropped, "warnings": outcome.warnings})
        write_report(report_blocks(outcome, command, references), stage, "report", f"alpc sensitivity {spec.origin}")
    return outcome
