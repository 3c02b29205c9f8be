"""Matplotlib, loaded on first use and headless unless a display is there: every figure in
alpc (plots, reports) is drawn through :func:`pyplot`, so nothing pops up a window in a batch
run and nothing imports matplotlib before it is needed (it costs about 0.3 s)."""
from __future__ import annotations

import os


def pyplot():
    """``matplotlib.pyplot`` with the Agg backend unless a display is available."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo") and not has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def has_display() -> bool:
    """True when an X11 or Wayland display is set."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
