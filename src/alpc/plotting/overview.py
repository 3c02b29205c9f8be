"""Figures. Plotting draws but never decides: functions take an optional ``ax``/``path``,
return what they drew, read labels and units from the result, and never call ``show()``."""
from __future__ import annotations

from alpc.io.figures import pyplot as _pyplot
from alpc.io.columns import column
from alpc.io.report import count_text


#: Buckets per signal when a figure is drawn from many samples: each keeps its minimum and
#: maximum, so at the figure's 1210 pixels width every pixel column still spans the same range
#: (the figure looks the same) while far fewer points are drawn.
DISPLAY_BUCKETS = 2500

#: Runs longer than this [s] get the overview of the whole run on top and the last cycles below.
LONG_RUN_S = 60.0


class Envelope:
    """Min/max decimation for display, fed block by block: every ``bucket`` consecutive samples
    become two, at the bucket's first and last time, carrying each signal's minimum and maximum
    in the order they occurred. Memory is two samples per bucket, whatever the duration."""

    def __init__(self, bucket: int):
        import numpy as np

        self.np = np
        self.bucket = max(int(bucket), 1)
        self.pending_t, self.pending = np.empty(0), None
        self.t, self.signals = [], None

    def add(self, t, signals) -> None:
        np = self.np
        if self.pending is None:
            self.pending = {k: np.empty(0) for k in signals}
            self.signals = {k: [] for k in signals}
        t = np.concatenate([self.pending_t, t])
        cols = {k: np.concatenate([self.pending[k], np.asarray(v, float)]) for k, v in signals.items()}
        full = len(t) // self.bucket * self.bucket
        self._emit(t[:full], {k: v[:full] for k, v in cols.items()})
        self.pending_t, self.pending = t[full:].copy(), {k: v[full:].copy() for k, v in cols.items()}

    def _emit(self, t, cols) -> None:
        np = self.np
        if not len(t):
            return
        if self.bucket == 1:
            self.t.append(t.copy())
            for k, v in cols.items():
                self.signals[k].append(v.copy())
            return
        b = self.bucket
        n = len(t) // b
        self.t.append(np.column_stack([t[0::b][:n], t[b - 1::b][:n]]).ravel())
        for k, v in cols.items():
            v = v[:n * b].reshape(n, b)
            lo, hi = v.argmin(axis=1), v.argmax(axis=1)
            rows = np.arange(n)
            first = np.where(lo <= hi, v[rows, lo], v[rows, hi])
            last = np.where(lo <= hi, v[rows, hi], v[rows, lo])
            self.signals[k].append(np.column_stack([first, last]).ravel())

    def result(self):
        """(t, signals) decimated: the buckets, then the remainder as it is."""
        np = self.np
        if self.pending is not None and len(self.pending_t):
            self.t.append(self.pending_t)
            for k, v in self.pending.items():
                self.signals[k].append(v)
            self.pending_t = np.empty(0)
            self.pending = {k: np.empty(0) for k in self.pending}
        return np.concatenate(self.t), {k: np.concatenate(v) for k, v in self.signals.items()}


def for_display(result, buckets: int = DISPLAY_BUCKETS):
    """``result`` with at most about ``2 * buckets`` samples (min/max per bucket), for figures."""
    import dataclasses

    n = len(result.t)
    if n <= 2 * buckets:
        return result
    env = Envelope(-(-n // buckets))
    env.add(result.t, result.signals)
    t, signals = env.result()
    return dataclasses.replace(result, t=t, signals=signals)


def last_cycles(result, cycles: int = 2):
    """The part of ``result`` from the reversal ``2 * cycles`` reversals before the last one (or
    from its first sample) to its end: the detail of a long run."""
    import dataclasses

    import numpy as np

    rev = [r for r in result.reversal_times if result.t[0] <= r <= result.t[-1]]
    start = rev[-1 - 2 * cycles] if len(rev) > 2 * cycles else float(result.t[0])
    i = max(int(np.searchsorted(result.t, start)) - 1, 0)
    return dataclasses.replace(result, t=result.t[i:], signals={k: v[i:] for k, v in result.signals.items()})


def _title(result, summary) -> str:
    s = result.summary() if summary is None else summary
    title = f"alpc: parameter set '{result.parameters.label}'"
    if s.get("torque_mean") is not None:
        title += (f" - mean torque {s['torque_mean']:.3g} N m, speed {s['speed_mean']:.4g} r/min, "
                  f"flow {s['flow_mean']:.3g} L/min over {count_text(s['metric_cycles'], 'cycle')}")
    return title


def _panel(label: str, *names: str) -> tuple[str, tuple[str, ...]]:
    """(y label with the display unit of the signals' slot, signals)."""
    from alpc.model.layout import SLOTS

    units = {SLOTS[name].display_unit for name in names}
    assert len(units) == 1, f"one panel, one unit: {names} are in {units}"
    return column(label, units.pop()), names


#: The convertor's five panels (here and in the explorer): y label and the signals each draws (in
#: display units, from their layout slots), top to bottom.
PANELS = (_panel("output torque", "output_torque"), _panel("motor speed", "motor_speed"),
          _panel("oil pressure", "oil_pressure_A1", "oil_pressure_A2", "delivery_pressure"),
          _panel("air pressure", "air_pressure_1", "air_pressure_2"),
          _panel("piston position", "piston_position"))

#: Resolution of a saved overview [dots per inch]: 11 x 12 in become 1210 x 1320 pixels.
SAVE_DPI = 110

#: zlib level of the saved PNG: level 1 takes half the time of the default 6 for a file about
#: the same size (the figure is opaque, so it is saved as RGB, without an alpha channel)
PNG_COMPRESSION = 1

#: Ticks made per visible axis before the data is known (the overview's axes show 5 to 10).
TICKS_AHEAD = 10


class OverviewSkeleton:
    """The overview figure without its data: axes, labels, grids, legends, empty lines, margins.

    None of it depends on the run except the layout (``long_run``: whole run on top and detail
    below), so the figure's process builds it while the run is simulated (and :meth:`warm` makes
    its ticks); :meth:`fill` then only puts the data in. Every
    overview is drawn this way, so one built ahead and one built on the spot give the same PNG."""

    def __init__(self, long_run: bool, dpi: float | None = None):
        plt = _pyplot()
        self.long_run, self.filled, self.top = bool(long_run), False, []
        if not long_run:
            fig, axes = plt.subplots(5, 1, figsize=(11, 12), sharex=True, dpi=dpi)
            axes = list(axes)
        else:
            fig = plt.figure(figsize=(11, 16), dpi=dpi)
            grid = fig.add_gridspec(8, 1, height_ratios=[1, 1, 0.25, 1, 1, 1, 1, 1])
            top = [fig.add_subplot(grid[0])]
            top.append(fig.add_subplot(grid[1], sharex=top[0]))
            for ax, name, label in zip(top, ["output_torque", "motor_speed"],
                                       ["output torque [N m]", "motor speed [r/min]"]):
                self.top.append((ax, ax.plot([], [], label=name, lw=0.9)[0]))
                ax.set_ylabel(label)
                ax.grid(alpha=0.3)
            top[0].set_title(" ", fontsize=9)
            top[1].set_xlabel("time [s]")
            top[0].tick_params(labelbottom=False)
            axes = [fig.add_subplot(grid[3])]
            axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in range(4, 8)]
            axes[0].set_title(" ", fontsize=9)
            for ax in axes[:-1]:
                ax.tick_params(labelbottom=False)
        self.fig, self.panels = fig, []
        for ax, (label, names) in zip(axes, PANELS):
            self.panels.append((ax, {name: ax.plot([], [], label=name, lw=0.9)[0] for name in names}))
            ax.set_ylabel(label)
        ax_v = axes[4].twinx()
        self.valve = ax_v.step([], [], where="post", color="tab:red", lw=0.8, label="valve_direction")[0]
        ax_v.set_ylabel("valve direction [-]")
        ax_v.set_ylim(-1.5, 1.5)
        for ax, lines in self.panels:
            ax.grid(alpha=0.3)
            if len(lines) > 1:
                ax.legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(" ", fontsize=10)
        # fixed margins instead of tight_layout, which draws the whole figure once more
        fig.subplots_adjust(left=0.08, right=0.93, bottom=0.045 if not long_run else 0.035,
                            top=0.955 if not long_run else 0.945, hspace=0.12 if not long_run else 0.25)

    def warm(self, until=None) -> bool:
        """Make each visible axis's ticks, which the draw after :meth:`fill` then finds made (most
        of the draw's time goes to them; the few made here and never shown cost little). ``until``:
        a callable; once it returns true the rest is left out (the data has come: what is left is
        done by the draw). True if it all was done. Ticks are copies of their axis's first tick
        whenever they are made, so this changes no pixel. (A whole layout of the empty figure, with
        ``draw_without_rendering``, costs more than it saves the draw: its tick labels are not the
        data's.)"""
        for ax in self.fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                if until is not None and until():
                    return False
                if axis.get_visible():
                    axis.get_major_ticks(TICKS_AHEAD)
        return True

    def fill(self, result, summary=None, detail=None, reversals=True):
        """Put the run in (see :func:`plot_overview`); returns the figure. Only once."""
        if self.filled:
            raise RuntimeError("an OverviewSkeleton is filled only once")
        self.filled = True
        if not self.long_run:
            self._fill_panels(for_display(result), reversals)
        else:
            whole = for_display(result)
            stats = result.summary() if summary is None else summary
            rev = [r for r in result.reversal_times if r <= float(result.t[-1])]
            centres = [0.5 * (rev[2 * j] + rev[2 * j + 2]) for j in range(1, (len(rev) - 1) // 2)]
            for (ax, line), key in zip(self.top, ["torque", "speed"]):
                line.set_data(whole.t, whole.display(line.get_label())[0])
                means = stats.get(f"{key}_cycle_means") or []
                if means and len(means) == len(centres):  # the trend a band of cycles hides
                    ax.plot(centres, means, color="tab:orange", lw=1.2, label="mean of each cycle")
                    ax.legend(loc="upper right", fontsize=8)
                ax.relim()
                ax.autoscale_view(scalex=False)
                ax.set_xlim(float(whole.t[0]), float(whole.t[-1]))
            self.top[0][0].set_title(f"whole run, {float(result.t[-1]):g} s", fontsize=9)
            part = for_display(detail if detail is not None else last_cycles(result))
            self.panels[0][0].set_title(f"detail: the last cycles, {float(part.t[0]):.4g}-{float(part.t[-1]):.4g} s",
                                        fontsize=9)
            self._fill_panels(part, reversals)
        self.fig.suptitle(_title(result, summary), fontsize=10)
        return self.fig

    def _fill_panels(self, result, reversals):
        from matplotlib.collections import LineCollection

        for _, lines in self.panels:
            for name, line in lines.items():
                line.set_data(result.t, result.display(name)[0])
        self.valve.set_data(result.t, result.signals["valve_direction"])
        span = (float(result.t[0]), float(result.t[-1]))
        marks = [r for r in result.reversal_times if span[0] <= r <= span[1]] if reversals else []
        for ax, _ in self.panels:
            ax.relim()
            ax.autoscale_view(scalex=False)
            if marks:  # one collection per panel, not a line per reversal: the same dotted lines
                ax.add_collection(LineCollection([[(r, 0.0), (r, 1.0)] for r in marks], colors="0.6",
                                                 linewidths=0.5, linestyles=":", transform=ax.get_xaxis_transform()),
                                  autolim=False)
            ax.set_xlim(*span)


def overview_skeleton(long_run: bool, dpi: float | None = SAVE_DPI, until=None) -> OverviewSkeleton:
    """An :class:`OverviewSkeleton` built ahead of its data (for :func:`plot_overview`'s ``prepared``)
    and warmed up until ``until()`` is true (see :meth:`OverviewSkeleton.warm`)."""
    skeleton = OverviewSkeleton(long_run, dpi=dpi)
    skeleton.warm(until)
    return skeleton


def save_png(fig, path) -> None:
    """``fig`` as a PNG at :data:`SAVE_DPI`: the pixels matplotlib's ``savefig`` gives with the
    figure's own colours, compressed at :data:`PNG_COMPRESSION`, as RGB when the figure is opaque
    (its alpha 255 everywhere: a quarter less to compress), else as RGBA."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image, PngImagePlugin

    if fig.dpi != SAVE_DPI:
        fig.set_dpi(SAVE_DPI)
    canvas = FigureCanvasAgg(fig) if not isinstance(fig.canvas, FigureCanvasAgg) else fig.canvas
    canvas.draw()
    rgba = canvas.buffer_rgba()
    image = Image.frombuffer("RGBA", canvas.get_width_height(), rgba, "raw", "RGBA", 0, 1)
    if np.asarray(rgba)[..., 3].min() == 255:
        image = image.convert("RGB")
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{_matplotlib_version()}, https://matplotlib.org/")
    image.save(path, format="png", compress_level=PNG_COMPRESSION, pnginfo=info, dpi=(SAVE_DPI, SAVE_DPI))


def _matplotlib_version() -> str:
    import matplotlib

    return matplotlib.__version__


def plot_overview(result, path=None, reversals=True, summary=None, detail=None, prepared=None):
    """Torque and speed over time (as the paper's Figures 7-8), chamber pressures, piston position
    and valve direction, stacked on a shared time axis. Saves to ``path`` if given; returns the figure.

    Lines are drawn from a min/max envelope (:func:`for_display`), which looks the same as every
    sample at the figure's resolution. A run longer than :data:`LONG_RUN_S` gets torque and speed
    of the whole run on top and the five panels for its last two cycles below (``detail``: a
    full-resolution Result of that part, when ``result`` holds only an envelope). ``summary``:
    the run's summary for the title (default ``result.summary()``). ``prepared``: an
    :class:`OverviewSkeleton` built ahead (the figure's process does); one of the other layout,
    or used already, is set aside and a new one built.
    """
    plt = _pyplot()
    long_run = float(result.t[-1] - result.t[0]) > LONG_RUN_S
    skeleton = prepared
    if skeleton is None or skeleton.long_run != long_run or skeleton.filled:
        if skeleton is not None and not skeleton.filled:
            plt.close(skeleton.fig)
        skeleton = OverviewSkeleton(long_run, dpi=SAVE_DPI if path is not None else None)
    fig = skeleton.fill(result, summary=summary, detail=detail, reversals=reversals)
    if path is not None:
        save_png(fig, path)
        plt.close(fig)
    return fig


def draw_overview(result, folder, summary, tail=None, prepared=None) -> list[str]:
    """The convertor's figure, ``overview.png`` in ``folder`` (its model's ``draw``): a long run
    gets the detail of its last cycles from ``tail``, the full-resolution end of the run when
    ``result`` holds only an envelope."""
    from pathlib import Path

    long_run = float(result.t[-1] - result.t[0]) > LONG_RUN_S
    detail = last_cycles(tail) if long_run and tail is not None else None
    plot_overview(result, Path(folder) / "overview.png", summary=summary, detail=detail, prepared=prepared)
    return ["overview.png"]
