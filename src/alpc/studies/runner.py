"""Sweeps: run many designs, locally in parallel or on Dask, into one tidy, resumable table.

:func:`run_designs` validates every design first (so nothing runs when one is bad), then hands
each to :func:`evaluate_design`, the one per-design function of every path: in-process
(``workers=1``), a local ``ProcessPoolExecutor``, or Dask workers. A run that fails becomes a row
with status 'failed' and its error; the sweep goes on. With ``out_dir``, every finished row is
committed to the store (:mod:`alpc.studies.store`) at once, so ``resume=True`` continues an
interrupted sweep without repeating or losing a point; the final table is written as sweep.csv
and sweep.parquet. docs/sweeps.md has the table's columns, the metrics and the Dask set-up.

The designs are checked and named in :mod:`alpc.studies.designs`, and run where the options say
by :mod:`alpc.studies.executors`; this module puts their rows into one table, stored as they come.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from alpc.errors import ScenarioError
from alpc.models import model_of
from alpc.parameters import ParameterSet, load_parameter_set
from alpc.studies.designs import Design, DesignTask, parameter_column, prepare_designs, sweep_fingerprint  # noqa: F401
from alpc.studies.executors import (_run_dask, _run_local, _run_serial, check_executor, connect_scheduler,  # noqa: F401
                                    evaluate_design, shared_pool, warm_up)
from alpc.studies.spec import metrics_of
from alpc.version import __version__
from alpc.io.columns import column

RESULT_COLUMNS = ("status", "message", "wall_s")


def _metric_column(metric: str, unit: str) -> str:
    return column(metric, unit)


def _row(design: Design, names, outcome: dict, metrics) -> dict[str, Any]:
    pset_values = design.parameters[1] if design.parameters else design.changes
    row: dict[str, Any] = {"design_id": design.design_id}
    row.update({parameter_column(n): pset_values[n] for n in names})
    row.update({_metric_column(m, u): outcome["metrics"].get(m, math.nan) for m, u, _ in metrics})
    row.update(status=outcome["status"], message=outcome["message"], wall_s=outcome["wall_s"])
    return row


def run_designs(base: ParameterSet | str, designs: Sequence[Mapping[str, Any]], scenario=None,
                workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None,
                out_dir=None, resume: bool = False, progress: bool = True, write_tables: bool = True,
                strict: bool = False):
    """Run ``designs`` (dicts {parameter name: SI float or quantity string}) on ``base`` and return
    one tidy row per design (pandas DataFrame, spec order): design_id, each swept parameter [SI],
    every tabular metric of the base set's model's catalogue, status ('ok'/'failed'/'invalid'),
    message, wall_s [s]. A design breaking a rule between parameters is an 'invalid' row with the
    rule's message (``strict``: refused before any run instead).

    ``workers`` local processes (default: all cores; 1 runs in this process); ``scheduler`` (a
    Dask address) or ``dask_local`` (start a local Dask cluster of that many workers) run on
    Dask instead. ``out_dir``: store every finished row and write sweep.csv, sweep.parquet and
    sweep.json there (``write_tables=False``: the store only); ``resume`` continues the store of an
    interrupted sweep. ``progress``: a tqdm bar on stderr (a text: the bar's label, e.g. which generation). Raises ParameterError/ScenarioError before any run for bad input.
    """
    import pandas as pd

    base = base if isinstance(base, ParameterSet) else load_parameter_set(base)
    scenario = model_of(base).make_scenario(scenario)  # the base set's model's: refuses another's
    workers = check_executor(workers, scheduler, dask_local)
    names, prepared = prepare_designs(base, designs, strict=strict)
    columns = (["design_id"] + [parameter_column(n) for n in names]
               + [_metric_column(m, u) for m, u, _ in metrics_of(scenario)] + list(RESULT_COLUMNS))
    started = time.perf_counter()
    store, runs, client = None, iter(()), None
    if scheduler:  # before the store: an unreachable scheduler must leave nothing behind
        client = connect_scheduler(scheduler)
    if out_dir is not None:
        from alpc.studies.store import SweepStore

        try:
            store = SweepStore(out_dir, sweep_fingerprint(base, prepared, scenario), len(prepared), resume)
        except BaseException:
            if client is not None:
                client.close()
            raise
    try:
        rows = store.rows() if store else {}
        resumed = len(rows)
        for design in prepared:
            if design.position in rows and rows[design.position]["design_id"] != design.design_id:
                raise ScenarioError(f"the store in {out_dir} does not match design {design.design_id}")
        for design in prepared:  # never run: their row is known now
            if design.invalid and design.position not in rows:
                row = _row(design, names, {"metrics": {}, "status": "invalid", "message": design.invalid,
                                           "wall_s": math.nan}, metrics_of(scenario))
                if store:
                    store.add(design.position, row)
                rows[design.position] = row
        pending = [d for d in prepared if d.position not in rows]
        if not pending:
            pass
        elif scheduler or dask_local:
            runs, client = _run_dask(pending, scenario, scheduler, dask_local, client), None
        elif workers == 1 or len(pending) == 1:
            runs = _run_serial(pending, scenario)
        else:
            runs = _run_local(pending, scenario, min(workers, len(pending)))
        from tqdm import tqdm

        label = progress if isinstance(progress, str) else "alpc sweep"
        with tqdm(total=len(prepared), initial=len(prepared) - len(pending), disable=not progress,
                  file=sys.stderr, unit="design", desc=label, dynamic_ncols=True) as bar:
            for design, outcome in runs:
                row = _row(design, names, outcome, metrics_of(scenario))
                if store:
                    store.add(design.position, row)
                rows[design.position] = row
                bar.update(1)
                if outcome["status"] != "ok":
                    bar.set_postfix_str(f"{sum(r['status'] == 'failed' for r in rows.values())} failed")
    finally:
        if hasattr(runs, "close"):
            runs.close()  # stops the workers when the sweep ends early
        if client is not None:  # connected but not handed to _run_dask (nothing pending)
            client.close()
        if store:
            store.close()
    frame = pd.DataFrame([rows[d.position] for d in prepared], columns=columns)
    frame.attrs.update(resumed=resumed, ran=len(pending),
                       seconds=time.perf_counter() - started)
    if out_dir is not None and write_tables:
        try:
            _write_tables(frame, Path(out_dir), base, scenario, names)
        except OSError as exc:  # each table is replaced atomically: the old one or none stays
            reason = f"{exc.strerror} ({exc.filename})" if exc.strerror else str(exc)
            raise ScenarioError(f"cannot write the sweep tables in {out_dir}: {reason}; every design is stored: "
                                f"run the same command with --resume to write them") from None
    return frame


def _write_tables(frame, out: Path, base: ParameterSet, scenario, names) -> None:
    from alpc.io.outputs import write_json
    from alpc.studies.store import replace_file

    replace_file(out / "sweep.csv", lambda p: frame.to_csv(p, index=False))
    replace_file(out / "sweep.parquet", lambda p: frame.to_parquet(p, index=False))
    replace_file(out / "base-parameters.toml", lambda p: Path(p).write_text(base.to_toml(), encoding="utf-8"))
    failed = frame[frame["status"] != "ok"]
    summary = {"designs": len(frame), "ok": int((frame["status"] == "ok").sum()),
               "failed": int((frame["status"] == "failed").sum()), "invalid": int((frame["status"] == "invalid").sum()),
               "swept_parameters": list(names), "base_parameter_set": base.name, "scenario": scenario.to_dict(),
               "metrics": {name: {"unit": unit, "meaning": meaning} for name, unit, meaning in metrics_of(scenario)},
               "first_failure": None if failed.empty else {"design_id": failed["design_id"].iloc[0],
                                                           "message": failed["message"].iloc[0]},
               "alpc_version": __version__}
    replace_file(out / "sweep.json", lambda p: write_json(p, summary))
