"""Where a sweep's designs run: in this process, in a pool of local worker processes, or on Dask
workers, all through :func:`evaluate_design`, the one per-design function.

The compiled model is loaded once per worker process, never per run: :func:`warm_up` runs the
model's tiny warm-up scenario (numba loads its on-disk cache or compiles). Local workers are
forked from the warmed parent (Linux), so they start with the compiled code in memory; spawned and
Dask workers warm up in their initializer or worker plugin. A local worker that dies names the
design it was running (a shared array of slots), and ends with the sweep even when the sweep's
process is killed.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import time
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any, Iterator

from alpc.errors import ScenarioError, WorkerDiedError
from alpc.models import CONVERTOR, model_of_scenario
from alpc.simulation import simulate
from alpc.studies.designs import Design, DesignTask, describe
from alpc.version import __version__

_WARM: set = set()  # the models whose compiled code this process has loaded


def warm_up(model=CONVERTOR) -> None:
    """Load (or compile) ``model``'s compiled code in this process, once: its warm-up scenario on
    its default set."""
    if model.name not in _WARM:
        simulate(model.default_set, model.warm_up())
        _WARM.add(model.name)


def evaluate_design(task: DesignTask) -> dict[str, Any]:
    """Simulate one design (the model its scenario is for) and compute its metric row; the
    per-design function of every path. Never raises for a failed run: the error text goes into the
    outcome, and a run whose summary has a ``note`` (a convertor without a complete cycle: a
    stalled motor, or a run too short) says it in the message. A drive with ``acceleration``
    (``[drive] acceleration = true``) is followed by the design's full-command drive
    (:func:`alpc.studies.acceleration.acceleration_metrics`), whose numbers join the row; if that
    drive fails, the design is failed with the drive's metrics kept."""
    warm_up(model_of_scenario(task.scenario))
    started = time.perf_counter()
    values: dict = {}
    stage = ""
    try:
        pset = task.design.parameter_set()
        result, retried = _simulate(pset, task.scenario)
        values = result.metrics()
        status, message = "ok", retried
        note = result.summary().get("note")
        if note:
            message = "; ".join(filter(None, (retried, note + "; window metrics are NaN")))
        if getattr(task.scenario, "acceleration", False):
            from alpc.studies.acceleration import acceleration_metrics

            stage = "the acceleration test: "
            values = {**values, **acceleration_metrics(pset)}
    except Exception as exc:  # the run is kept as data, with its error
        status = "failed"
        message = stage + " ".join(f"{type(exc).__name__}: {exc}".split())
    return {"metrics": {k: float(v) for k, v in values.items()}, "status": status, "message": message,
            "wall_s": time.perf_counter() - started}


def _simulate(pset, scenario):
    """(result, note): the run, and a drive whose loosened ``rtol`` (a search's speed-up) made
    CVODE fail driven again at the default one, said in the note, so that no design is lost to
    the speed-up."""
    from alpc.errors import SolverError

    try:
        return simulate(pset, scenario), ""
    except SolverError as exc:
        tight = scenario.at_default_tolerance() if hasattr(scenario, "at_default_tolerance") else scenario
        if tight is scenario:
            raise
        first = " ".join(str(exc).split()).split(";")[0]
        return simulate(pset, tight), f"driven at rtol {tight.rtol:g}: at rtol {scenario.rtol:g} the {first}"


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


# Which design each local worker is running: a shared array, one slot per worker, holding the
# design's position (-1 when idle). A worker that dies abruptly leaves its slot set; the others,
# ended by the broken pool with SIGTERM, clear theirs first. So the parent can name the design
# that was in the dead worker (the pool itself cannot tell).
_SLOTS = None
_SLOT = -1


def _init_worker(parent_pid: int, slots=None, counter=None, model=None) -> None:
    global _SLOTS, _SLOT
    if slots is not None:
        import signal

        with counter.get_lock():
            _SLOT, counter.value = counter.value, counter.value + 1
        _SLOTS = slots

        def _clear_and_exit(signum, frame):
            _SLOTS[_SLOT] = -1
            os._exit(128 + signum)

        signal.signal(signal.SIGTERM, _clear_and_exit)
    _die_with_parent(parent_pid)
    warm_up(model or CONVERTOR)


def _evaluate_tracked(task: DesignTask) -> dict[str, Any]:
    """:func:`evaluate_design` with this worker's slot set to the design while it runs."""
    if _SLOTS is not None:
        _SLOTS[_SLOT] = task.design.position
    try:
        return evaluate_design(task)
    finally:
        if _SLOTS is not None:
            _SLOTS[_SLOT] = -1


def _run_serial(pending, scenario) -> Iterator[tuple[Design, dict]]:
    warm_up(model_of_scenario(scenario))
    for design in pending:
        yield design, evaluate_design(DesignTask(design, scenario))


def _worker_died(pool, slots, pending) -> WorkerDiedError:
    pool.shutdown(wait=True, cancel_futures=True)  # the other workers are ended (and clear their slots)
    by_position = {d.position: d for d in pending}
    lost = [by_position[p] for p in slots[:] if p in by_position]
    if lost:
        named = "; ".join(f"design {d.design_id} ({describe(d.changes)})" for d in lost)
        what = f"while running {named}"
    else:
        what = "(the design it ran is unknown)"
    return WorkerDiedError(f"a worker process died (killed, or crashed outside Python, e.g. out of memory) {what}; "
                           f"the designs finished before are stored: run the same command with --resume to "
                           f"continue from there")


def _new_pool(workers: int, model=CONVERTOR):
    warm_up(model)  # before forking: the workers inherit the loaded model
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    slots, counter = context.Array("q", [-1] * workers, lock=False), context.Value("i", 0)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_init_worker,
                               initargs=(os.getpid(), slots, counter, model))
    return pool, slots


_SHARED_POOL: list = []  # [(pool, slots, workers, model)] while a shared_pool() block runs


@contextmanager
def shared_pool(workers=None, model=CONVERTOR):
    """One local process pool for a run of many sweeps of ``model`` (the generations of an
    optimisation, the sample and references of a sensitivity study), so that the pool is started
    and its workers warmed once, not per sweep. Inside the block, local sweeps of that model with
    at most that many workers use it; outside, each sweep has its own pool as before."""
    count = _check_executor(workers, None, None)
    if count is None or count <= 1:
        yield
        return
    pool, slots = _new_pool(count, model)
    _SHARED_POOL.append((pool, slots, count, model))
    try:
        yield
    finally:
        _SHARED_POOL.pop()
        pool.shutdown(wait=True, cancel_futures=True)


def _run_local(pending, scenario, workers: int) -> Iterator[tuple[Design, dict]]:
    model = model_of_scenario(scenario)
    shared = bool(_SHARED_POOL) and _SHARED_POOL[-1][2] >= workers and _SHARED_POOL[-1][3] is model
    pool, slots = _SHARED_POOL[-1][:2] if shared else _new_pool(workers, model)
    futures = {}
    try:
        futures = {pool.submit(_evaluate_tracked, DesignTask(d, scenario)): d for d in pending}
        for future in as_completed(futures):
            try:
                outcome = future.result()
            except BrokenProcessPool:
                raise _worker_died(pool, slots, pending) from None
            yield futures[future], outcome
    except BaseException:
        if shared:
            for future in futures:
                future.cancel()
        else:
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    if not shared:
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
            from alpc.studies.executors import warm_up as warm

            warm()

    return AlpcWarmUp()


CONNECT_TIMEOUT_S = 10.0  # reaching a scheduler; a live one answers in well under a second


def connect_scheduler(scheduler: str):
    """A ``distributed.Client`` of the scheduler at ``scheduler``, or one-line ScenarioError (exit 2)
    within a few seconds when it cannot be reached: called before the store is created, so an
    unreachable address leaves nothing behind."""
    import socket
    from urllib.parse import urlsplit

    from distributed import Client

    where = urlsplit(scheduler if "://" in scheduler else f"tcp://{scheduler}")
    if where.scheme in ("tcp", "tls") and where.hostname:
        try:  # a closed port or an unknown host is known at once, without Dask's retry loop
            socket.create_connection((where.hostname, where.port or 8786), timeout=CONNECT_TIMEOUT_S).close()
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"cannot reach the Dask scheduler {scheduler}: {exc}; start it (dask scheduler) "
                                f"or check --scheduler") from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScenarioError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None


def _run_dask(pending, scenario, scheduler, dask_local, client=None) -> Iterator[tuple[Design, dict]]:
    from distributed import Client, LocalCluster, as_completed as dask_completed

    cluster = None
    try:
        if client is not None:
            pass
        elif dask_local:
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


def check_executor(workers=None, scheduler=None, dask_local=None) -> int | None:
    """Check the executor options (``--workers``, ``--scheduler``, ``--dask-local``) before any run;
    returns the local worker count."""
    return _check_executor(workers, scheduler, dask_local)
