"""Sweeps: run many designs, locally in parallel or on Dask, into one tidy, resumable table.

:func:`run_designs` validates every design first (so nothing runs when one is bad), then hands
each to :func:`evaluate_design`, the one per-design function of every path: in-process
(``workers=1``), a local ``ProcessPoolExecutor``, or Dask workers. A run that fails becomes a row
with status 'failed' and its error; the sweep goes on. With ``out_dir``, every finished row is
committed to the store (:mod:`alpc.studies.store`) at once, so ``resume=True`` continues an
interrupted sweep without repeating or losing a point; the final table is written as sweep.csv
and sweep.parquet. docs/sweeps.md has the table's columns, the metrics and the Dask set-up.

The compiled model is loaded once per worker process, never per run: :func:`warm_up` runs a
0.1 s simulation (numba loads its on-disk cache or compiles). Local workers are forked from the
warmed parent (Linux), so they start with the compiled code in memory; spawned and Dask workers
warm up in their initializer or worker plugin.
"""
from __future__ import annotations

import hashlib
import json
import math
import multiprocessing
import os
import sys
import time
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

from alpc.version import __version__
from alpc.analysis.design_metrics import METRICS, design_metrics
from alpc.errors import ParameterError, ScenarioError, SolverError
from alpc.parameters import SPECS_BY_NAME, ParameterSet, load_parameter_set
from alpc.parameters.units import format_quantity
from alpc.simulation import Scenario, simulate

RESULT_COLUMNS = ("status", "message", "wall_s")
_WARM = False


def parameter_column(name: str) -> str:
    """Table header of a swept parameter, with its SI unit: ``converter.stroke [m]``."""
    return f"{name} [{SPECS_BY_NAME[name].si_unit or '-'}]"


@dataclass(frozen=True)
class Design:
    """One validated design: its place, id, the changes to the base set [SI] and the full
    parameter set as plain data (ParameterSet holds mapping proxies, which do not pickle)."""

    position: int
    design_id: str
    changes: Mapping[str, Any]
    parameters: tuple  # (name, values, origins, source, provenance) for ParameterSet(*parameters)

    def parameter_set(self) -> ParameterSet:
        return ParameterSet(*self.parameters)


@dataclass(frozen=True)
class DesignTask:
    """What a worker gets: the design and the scenario."""

    design: Design
    scenario: Scenario


def _canonical(changes: Mapping[str, Any]) -> str:
    return json.dumps(sorted(changes.items()), allow_nan=True)


def make_design_id(position: int, changes: Mapping[str, Any], count: int) -> str:
    """``0007-3fa2c1d9``: the place in the sweep and a digest of the design's SI values, so ids are
    fixed by the spec and a stored row can be matched to its design."""
    width = max(4, len(str(max(count - 1, 0))))
    digest = hashlib.sha1(_canonical(changes).encode()).hexdigest()[:8]
    return f"{position:0{width}d}-{digest}"


def prepare_designs(base: ParameterSet, designs: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[Design]]:
    """Check every design by building its parameter set (units, ranges, consistency) before any
    run. Returns the swept parameter names (first-seen order) and the designs."""
    if not designs:
        raise ScenarioError("no designs to run")
    names: dict[str, None] = {}
    prepared = []
    for position, design in enumerate(designs):
        if not isinstance(design, Mapping) or not design:
            raise ScenarioError(f"design {position} must be a non-empty dict {{parameter name: value}}, got {design!r}")
        try:
            pset = base.with_values(dict(design), origin=f"design {position}")
        except ParameterError as exc:
            raise ParameterError(f"design {position} ({_describe(design)}): {exc}") from None
        changes = {name: pset[name] for name in design}
        names.update(dict.fromkeys(design))
        state = (pset.name, dict(pset.values), dict(pset.origins), dict(pset.source), dict(pset.provenance))
        prepared.append(Design(position, make_design_id(position, changes, len(designs)), changes, state))
    return list(names), prepared


def _describe(design: Mapping[str, Any]) -> str:
    parts = []
    for name, value in design.items():
        spec = SPECS_BY_NAME.get(name)
        shown = format_quantity(value, spec) if spec and isinstance(value, float) and spec.kind == "float" else value
        parts.append(f"{name} = {shown}")
    return ", ".join(parts)


def sweep_fingerprint(base: ParameterSet, designs: Sequence[Design], scenario: Scenario) -> str:
    """Digest of what decides the table: base values, designs, scenario and the metric schema."""
    data = {"base": sorted(base.values.items()), "designs": [[d.design_id, _canonical(d.changes)] for d in designs],
            "scenario": scenario.to_dict(), "metrics": [m[0] for m in metrics_of(scenario)]}
    return hashlib.sha256(json.dumps(data, allow_nan=True).encode()).hexdigest()


def warm_up() -> None:
    """Load (or compile) the compiled model in this process, once."""
    global _WARM
    if not _WARM:
        simulate("paper", Scenario(duration=0.1))
        _WARM = True


def metrics_of(scenario) -> tuple:
    """The metric columns of a scenario: the design metrics of the convertor, or the scenario's
    own (a drive scenario, ``alpc.vehicle.scenario``, brings ``metrics`` and ``evaluate``)."""
    return getattr(scenario, "metrics", METRICS)


def evaluate_design(task: DesignTask) -> dict[str, Any]:
    """Simulate one design and compute its metrics; the per-design function of every path.
    Never raises for a failed run: the error text goes into the outcome."""
    warm_up()
    started = time.perf_counter()
    if hasattr(task.scenario, "evaluate"):  # a composed model's scenario (the car) runs itself
        try:
            values, status, message = task.scenario.evaluate(task.design.parameter_set()), "ok", ""
        except Exception as exc:  # the run is kept as data, with its error
            values, status, message = {}, "failed", " ".join(f"{type(exc).__name__}: {exc}".split())
        return {"metrics": {k: float(v) for k, v in values.items()}, "status": status, "message": message,
                "wall_s": time.perf_counter() - started}
    try:
        result = simulate(task.design.parameter_set(), task.scenario)
        values = design_metrics(result)
        status, message = "ok", ""
        if math.isnan(values["cycle_period"]):
            message = (f"no complete cycle after the first: {len(result.reversal_times)} valve reversals in "
                       f"{task.scenario.duration:g} s; window metrics are NaN (simulate longer)")
    except Exception as exc:  # the run is kept as data, with its error
        values, status = {}, "failed"
        message = " ".join(f"{type(exc).__name__}: {exc}".split())
    return {"metrics": {k: float(v) for k, v in values.items()}, "status": status, "message": message,
            "wall_s": time.perf_counter() - started}


def _die_with_parent(parent_pid: int) -> None:
    """Local workers end when the sweep process ends, even when it is killed (Linux prctl)."""
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux
        pass
    if os.getppid() != parent_pid:
        os._exit(1)


def _init_worker(parent_pid: int) -> None:
    _die_with_parent(parent_pid)
    warm_up()


def _run_serial(pending, scenario) -> Iterator[tuple[Design, dict]]:
    warm_up()
    for design in pending:
        yield design, evaluate_design(DesignTask(design, scenario))


def _run_local(pending, scenario, workers: int) -> Iterator[tuple[Design, dict]]:
    warm_up()  # before forking: the workers inherit the loaded model
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_init_worker,
                               initargs=(os.getpid(),))
    try:
        futures = {pool.submit(evaluate_design, DesignTask(d, scenario)): d for d in pending}
        for future in as_completed(futures):
            try:
                outcome = future.result()
            except BrokenProcessPool:
                raise SolverError("a worker process died (killed or crashed outside Python); the finished "
                                  "designs are stored: run again with --resume") from None
            yield futures[future], outcome
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _worker_version() -> str:
    from alpc.version import __version__ as version

    return version


def _warm_up_plugin():
    """A Dask worker plugin that warms each worker as it joins (defined here so that importing
    alpc.studies.runner does not import distributed; cloudpickle sends the class by value)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class AlpcWarmUp(WorkerPlugin):
        def setup(self, worker):
            from alpc.studies.runner import warm_up as warm

            warm()

    return AlpcWarmUp()


def _run_dask(pending, scenario, scheduler, dask_local) -> Iterator[tuple[Design, dict]]:
    from distributed import Client, LocalCluster, as_completed as dask_completed

    cluster = None
    try:
        if dask_local:
            cluster = LocalCluster(n_workers=dask_local, threads_per_worker=1, processes=True,
                                   dashboard_address=":0")
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=30)
    except (OSError, TimeoutError, ValueError) as exc:
        if cluster is not None:
            cluster.close()
        raise ScenarioError(f"cannot reach the Dask scheduler {scheduler or '(local cluster)'}: {exc}") from None
    try:
        try:
            client.wait_for_workers(1, timeout=120)
        except TimeoutError:
            raise ScenarioError(f"the Dask scheduler {scheduler} has no workers (waited 120 s)") from None
        versions = set(client.run(_worker_version).values())
        if versions - {__version__}:
            raise ScenarioError(f"the Dask workers run alpc {', '.join(sorted(versions))}, this process "
                                f"{__version__}; install the same version on every worker")
        client.register_plugin(_warm_up_plugin(), name="alpc-warm-up")
        token = uuid.uuid4().hex[:8]
        futures = [client.submit(evaluate_design, DesignTask(d, scenario), key=f"alpc-{d.design_id}-{token}",
                                 pure=False) for d in pending]
        by_key = {future.key: d for future, d in zip(futures, pending)}
        for future in dask_completed(futures):
            try:
                outcome = future.result()
            except Exception as exc:  # e.g. KilledWorker: the design is kept as failed
                outcome = {"metrics": {}, "status": "failed", "wall_s": math.nan,
                           "message": " ".join(f"{type(exc).__name__} on Dask: {exc}".split())}
            future.release()
            yield by_key[future.key], outcome
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _metric_column(metric: str, unit: str) -> str:
    return f"{metric} [{unit}]"


def _row(design: Design, names, outcome: dict, metrics=METRICS) -> dict[str, Any]:
    pset_values = design.parameters[1]
    row: dict[str, Any] = {"design_id": design.design_id}
    row.update({parameter_column(n): pset_values[n] for n in names})
    row.update({_metric_column(m, u): outcome["metrics"].get(m, math.nan) for m, u, _ in metrics})
    row.update(status=outcome["status"], message=outcome["message"], wall_s=outcome["wall_s"])
    return row


def _check_executor(workers, scheduler, dask_local) -> int | None:
    if scheduler and dask_local:
        raise ScenarioError("give either --scheduler or --dask-local, not both")
    if (scheduler or dask_local) and workers is not None:
        raise ScenarioError("--workers is for local runs; a Dask cluster uses its own workers")
    if dask_local is not None and (isinstance(dask_local, bool) or not isinstance(dask_local, int) or dask_local < 1):
        raise ScenarioError(f"--dask-local {dask_local!r} must be a number of workers >= 1")
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ScenarioError(f"--workers {workers!r} must be an integer >= 1")
    return workers


def run_designs(base: ParameterSet | str, designs: Sequence[Mapping[str, Any]], scenario: Scenario | None = None,
                workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None,
                out_dir=None, resume: bool = False, progress: bool = True):
    """Run ``designs`` (dicts {parameter name: SI float or quantity string}) on ``base`` and return
    one tidy row per design (pandas DataFrame, spec order): design_id, each swept parameter [SI],
    every metric of :data:`alpc.analysis.design_metrics.METRICS`, status ('ok'/'failed'), message, wall_s [s].

    ``workers`` local processes (default: all cores; 1 runs in this process); ``scheduler`` (a
    Dask address) or ``dask_local`` (start a local Dask cluster of that many workers) run on
    Dask instead. ``out_dir``: store every finished row and write sweep.csv, sweep.parquet and
    sweep.json there; ``resume`` continues the store of an interrupted sweep. ``progress``: a tqdm
    bar on stderr. Raises ParameterError/ScenarioError before any run for bad input.
    """
    import pandas as pd

    base = base if isinstance(base, ParameterSet) else load_parameter_set(base)
    scenario = Scenario() if scenario is None else scenario
    workers = _check_executor(workers, scheduler, dask_local)
    names, prepared = prepare_designs(base, designs)
    columns = (["design_id"] + [parameter_column(n) for n in names]
               + [_metric_column(m, u) for m, u, _ in metrics_of(scenario)] + list(RESULT_COLUMNS))
    started = time.perf_counter()
    store, runs = None, iter(())
    if out_dir is not None:
        from alpc.studies.store import SweepStore

        store = SweepStore(out_dir, sweep_fingerprint(base, prepared, scenario), len(prepared), resume)
    try:
        rows = store.rows() if store else {}
        for design in prepared:
            if design.position in rows and rows[design.position]["design_id"] != design.design_id:
                raise ScenarioError(f"the store in {out_dir} does not match design {design.design_id}")
        pending = [d for d in prepared if d.position not in rows]
        if not pending:
            pass
        elif scheduler or dask_local:
            runs = _run_dask(pending, scenario, scheduler, dask_local)
        elif workers == 1 or len(pending) == 1:
            runs = _run_serial(pending, scenario)
        else:
            runs = _run_local(pending, scenario, min(workers, len(pending)))
        from tqdm import tqdm

        with tqdm(total=len(prepared), initial=len(prepared) - len(pending), disable=not progress,
                  file=sys.stderr, unit="design", desc="alpc sweep", dynamic_ncols=True) as bar:
            for design, outcome in runs:
                row = _row(design, names, outcome, metrics_of(scenario))
                if store:
                    store.add(design.position, row)
                rows[design.position] = row
                bar.update(1)
                if outcome["status"] != "ok":
                    bar.set_postfix_str(f"{sum(r['status'] != 'ok' for r in rows.values())} failed")
    finally:
        if hasattr(runs, "close"):
            runs.close()  # stops the workers when the sweep ends early
        if store:
            store.close()
    frame = pd.DataFrame([rows[d.position] for d in prepared], columns=columns)
    frame.attrs.update(resumed=len(prepared) - len(pending), ran=len(pending),
                       seconds=time.perf_counter() - started)
    if out_dir is not None:
        _write_tables(frame, Path(out_dir), base, scenario, names)
    return frame


def _write_tables(frame, out: Path, base: ParameterSet, scenario: Scenario, names) -> None:
    from alpc.io.outputs import write_json
    from alpc.studies.store import replace_file

    replace_file(out / "sweep.csv", lambda p: frame.to_csv(p, index=False))
    replace_file(out / "sweep.parquet", lambda p: frame.to_parquet(p, index=False))
    replace_file(out / "base-parameters.toml", lambda p: Path(p).write_text(base.to_toml(), encoding="utf-8"))
    failed = frame[frame["status"] != "ok"]
    summary = {"designs": len(frame), "ok": int((frame["status"] == "ok").sum()), "failed": len(failed),
               "swept_parameters": list(names), "base_parameter_set": base.name, "scenario": scenario.to_dict(),
               "metrics": {name: {"unit": unit, "meaning": meaning} for name, unit, meaning in metrics_of(scenario)},
               "first_failure": None if failed.empty else {"design_id": failed["design_id"].iloc[0],
                                                           "message": failed["message"].iloc[0]},
               "alpc_version": __version__}
    replace_file(out / "sweep.json", lambda p: write_json(p, summary))
