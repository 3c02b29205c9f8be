"""One job at a time, the latest request winning: the explorer's rule for slider events.

A slider dragged across its range sends many values while one simulation runs. Queueing them
would replay every stale design; dropping new ones would lose the last. :class:`LatestOnly`
keeps at most one waiting request, replaced by each newer one, and runs it when the running job
ends, in one worker thread per page session.
"""
from __future__ import annotations

import threading
from typing import Any, Callable


class LatestOnly:
    """Run ``job(request)`` for submitted requests, one at a time, in a background thread; a request
    submitted while a job runs replaces any request still waiting. ``deliver(request, outcome, error)``
    gets each job's return value (or the exception it raised) in the worker thread."""

    def __init__(self, job: Callable[[Any], Any], deliver: Callable[[Any, Any, BaseException | None], None]):
        self._job, self._deliver = job, deliver
        self._lock = threading.Lock()
        self._waiting: list[Any] = []  # zero or one request
        self._worker: threading.Thread | None = None
        self._idle = threading.Event()
        self._idle.set()

    def submit(self, request: Any) -> None:
        """Ask for ``request`` to be run; replaces any request not yet started."""
        with self._lock:
            self._waiting[:] = [request]
            if self._worker is None:
                self._idle.clear()
                self._worker = threading.Thread(target=self._drain, name="alpc-explore-run", daemon=True)
                self._worker.start()

    def _drain(self) -> None:
        while True:
            with self._lock:
                if not self._waiting:
                    self._worker = None
                    self._idle.set()
                    return
                request = self._waiting.pop()
            try:
                outcome, error = self._job(request), None
            except Exception as exc:  # the page shows it; the worker must go on
                outcome, error = None, exc
            self._deliver(request, outcome, error)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until no job runs or waits; False on timeout."""
        return self._idle.wait(timeout)

    @property
    def busy(self) -> bool:
        return not self._idle.is_set()
