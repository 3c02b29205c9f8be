"""Progress on stderr for every command whose work takes more than a few seconds, one way: a bar
appears only once the work has taken :data:`AFTER_S` of wall time (short runs stay silent and never
import tqdm), says what it counts (simulated seconds, designs, generation g of G), and is shown on
a terminal (``ALPC_PROGRESS=1`` shows it anywhere, ``ALPC_PROGRESS=0`` or a command's
``--no-progress`` nowhere), so piped output and logs stay clean."""
from __future__ import annotations

import math
import os
import sys
import threading
import time

#: Work that takes longer than this [s] of wall time shows its progress.
AFTER_S = 2.0


def enabled(asked: bool = True) -> bool:
    """Whether progress is shown: ``asked`` (False for ``--no-progress``), then ``ALPC_PROGRESS``,
    else only on a terminal."""
    if not asked:
        return False
    setting = os.environ.get("ALPC_PROGRESS", "").strip()
    if setting in ("0", "1"):
        return setting == "1"
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


class TimeProgress:
    """Simulated time against a run's length [s] (``math.inf`` or NaN: not known in advance)."""

    def __init__(self, total: float, label: str, show: bool = True):
        self.total, self.label, self.show = total, label, show
        self.started, self.bar = time.perf_counter(), None

    def __call__(self, t: float) -> None:
        if not self.show:
            return
        if self.bar is None:
            if time.perf_counter() - self.started < AFTER_S:
                return
            from tqdm import tqdm

            total = round(self.total, 3) if math.isfinite(self.total) else None
            self.bar = tqdm(total=total, unit="s", file=sys.stderr, desc=self.label, dynamic_ncols=True,
                            mininterval=0.5,
                            bar_format=("{desc}: {n:.0f} of {total:.0f} s simulated |{bar}| {elapsed}<{remaining}"
                                        if total else "{desc}: {n:.0f} s simulated, {elapsed}"))
        self.bar.update(round(t, 3) - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Waiting:
    """One line on stderr when a step with no measure of its own (loading or compiling the model)
    takes longer than :data:`AFTER_S`: ``with Waiting("alpc simulate: loading ...", show): ...``;
    :attr:`said` tells whether it was shown, :attr:`seconds` how long the step took."""

    def __init__(self, text: str, show: bool = True):
        self.text, self.show, self.said, self.seconds = text, show, False, 0.0
        self._timer = None

    def _say(self):
        self.said = True
        print(self.text, file=sys.stderr, flush=True)

    def __enter__(self):
        self.started = time.perf_counter()
        if self.show:
            self._timer = threading.Timer(AFTER_S, self._say)
            self._timer.daemon = True
            self._timer.start()
        return self

    def __exit__(self, *exc):
        if self._timer is not None:
            self._timer.cancel()
        self.seconds = time.perf_counter() - self.started
        return False
