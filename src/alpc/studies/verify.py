"""``alpc optimize --verify N``: the N best designs of a search made with the mean-value convertor
(docs/theory/mean_value.md) driven again with the detailed one, and the differences of every
objective and constraint reported (docs/optimisation.md#checking-the-front-in-detail).

The N best: the chosen (knee) design first, then the rest of the front in the order of its first
objective. A search made with the detailed convertor may be verified too (the differences are
then zero to the solver's tolerance: the check of the check).
"""
from __future__ import annotations

import math

from alpc.errors import ScenarioError
from alpc.studies.designs import parameter_column


def best_designs(outcome, n: int) -> list[int]:
    """Row indices of the ``n`` best designs of ``outcome``: the chosen one, then the front by its
    first objective."""
    front = sorted((int(i) for i in outcome.front if int(i) != outcome.chosen),
                   key=lambda i: outcome.F[i, 0])  # F is minimised (a max objective negated)
    return ([outcome.chosen] + front)[:n]


def relative_difference(searched: float, checked: float) -> float:
    """searched / checked - 1, 0 where both are the same number (0 s outside the band in both),
    NaN where the reference is zero or undefined and the search is not."""
    if searched == checked:
        return 0.0
    return searched / checked - 1.0 if checked and math.isfinite(checked) else math.nan


def check_verify(spec) -> None:
    """Refuse ``--verify`` for a spec whose base set is not a car's (before any run)."""
    from alpc.models import CAR, model_of

    if model_of(spec.base) is not CAR:
        raise ScenarioError(f"--verify drives the best designs again with the detailed convertor; base set "
                            f"{spec.base.label!r} is for the {model_of(spec.base).name} model, which has no other "
                            f"fidelity; did you mean a car's set (such as city-car) with convertor.fidelity = "
                            f"mean_value?")


def verify_front(spec, outcome, n: int, workers=None, scheduler=None, dask_local=None, progress=True):
    """A table (pandas DataFrame), one row per verified design: design_id, each searched parameter
    [SI], then for every objective and constraint metric its value in the search, with the detailed
    convertor, and their relative difference (detailed as the reference)."""
    import pandas as pd

    from alpc.studies.runner import run_designs

    check_verify(spec)
    table = outcome.evaluations
    rows = best_designs(outcome, n)
    designs = [{r.name: float(table.iloc[i][parameter_column(r.name)]) for r in spec.parameters} for i in rows]
    detailed = spec.base.with_values({"convertor.fidelity": "detailed"}, origin="alpc optimize --verify")
    again = run_designs(detailed, designs, spec.scenario.at_default_tolerance(), workers=workers, scheduler=scheduler,
                        dask_local=dask_local, progress="alpc: --verify, the detailed convertor" if progress else False)
    metrics = list(dict.fromkeys([o.metric for o in spec.objectives] + [c.metric for c in spec.constraints]))
    out = []
    for k, i in enumerate(rows):
        row = {"design_id": table.iloc[i]["design_id"]}
        row.update({parameter_column(r.name): designs[k][r.name] for r in spec.parameters})
        for m in metrics:
            column = spec.column(m)
            searched, checked = float(table.iloc[i][column]), float(again.iloc[k][column])
            row[f"{column} search"] = searched
            row[f"{column} detailed"] = checked
            row[f"{m} difference"] = relative_difference(searched, checked)
        row["detailed status"] = again.iloc[k]["status"]
        out.append(row)
    return pd.DataFrame(out)
