"""Figures. Plotting draws but never decides: functions take an optional ``ax``/``path``,
return what they drew, read labels and units from the result, and never call ``show()``."""
from __future__ import annotations

from alpc.io.figures import pyplot as _pyplot


def plot_signals(result, names, ax=None, label_prefix=""):
    """Plot the named signals of ``result`` in display units on one axis; returns the lines."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots()
    lines, units = [], set()
    for name in names:
        values, unit = result.display(name)
        units.add(unit)
        lines += ax.plot(result.t, values, label=f"{label_prefix}{name}", lw=0.9)
    ax.set_ylabel(" / ".join(sorted(u for u in units if u)) or "-")
    return lines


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
    if s.get("mean_torque_Nm") is not None:
        title += (f" - mean torque {s['mean_torque_Nm']:.3g} N m, speed {s['mean_speed_rpm']:.4g} r/min, "
                  f"flow {s['mean_flow_lpm']:.3g} L/min over {s['metric_cycles']} cycles")
    return title


def _detail_axes(result, axes, reversals):
    """The five panels of the overview (torque, speed, oil and air pressures, piston and valve)."""
    plot_signals(result, ["output_torque"], ax=axes[0])
    axes[0].set_ylabel("output torque [N m]")
    plot_signals(result, ["motor_speed"], ax=axes[1])
    axes[1].set_ylabel("motor speed [r/min]")
    plot_signals(result, ["oil_pressure_A1", "oil_pressure_A2", "delivery_pressure"], ax=axes[2])
    axes[2].set_ylabel("oil pressure [MPa gauge]")
    plot_signals(result, ["air_pressure_1", "air_pressure_2"], ax=axes[3])
    axes[3].set_ylabel("air pressure [MPa abs]")
    ax_x = axes[4]
    plot_signals(result, ["piston_position"], ax=ax_x)
    ax_x.set_ylabel("piston position [mm]")
    ax_v = ax_x.twinx()
    ax_v.step(result.t, result.signals["valve_direction"], where="post", color="tab:red", lw=0.8,
              label="valve_direction")
    ax_v.set_ylabel("valve direction [-]")
    ax_v.set_ylim(-1.5, 1.5)
    span = (float(result.t[0]), float(result.t[-1]))
    for ax in axes:
        ax.grid(alpha=0.3)
        if len(ax.get_lines()) > 1:
            ax.legend(loc="upper right", fontsize=8)
        if reversals:
            for r in result.reversal_times:
                if span[0] <= r <= span[1]:
                    ax.axvline(r, color="0.6", lw=0.5, ls=":")
        ax.set_xlim(*span)
    axes[-1].set_xlabel("time [s]")


def plot_overview(result, path=None, reversals=True, summary=None, detail=None):
    """Torque and speed over time (as the paper's Figures 7-8), chamber pressures, piston position
    and valve direction, stacked on a shared time axis. Saves to ``path`` if given; returns the figure.

    Lines are drawn from a min/max envelope (:func:`for_display`), which looks the same as every
    sample at the figure's resolution. A run longer than :data:`LONG_RUN_S` gets torque and speed
    of the whole run on top and the five panels for its last two cycles below (``detail``: a
    full-resolution Result of that part, when ``result`` holds only an envelope). ``summary``:
    the run's summary for the title (default ``result.summary()``).
    """
    plt = _pyplot()
    title = _title(result, summary)
    long_run = float(result.t[-1] - result.t[0]) > LONG_RUN_S
    if not long_run:
        fig, axes = plt.subplots(5, 1, figsize=(11, 12), sharex=True)
        _detail_axes(for_display(result), axes, reversals)
    else:
        fig = plt.figure(figsize=(11, 16))
        grid = fig.add_gridspec(8, 1, height_ratios=[1, 1, 0.25, 1, 1, 1, 1, 1])
        whole = for_display(result)
        top = [fig.add_subplot(grid[0])]
        top.append(fig.add_subplot(grid[1], sharex=top[0]))
        stats = result.summary() if summary is None else summary
        rev = [r for r in result.reversal_times if r <= float(result.t[-1])]
        centres = [0.5 * (rev[2 * j] + rev[2 * j + 2]) for j in range(1, (len(rev) - 1) // 2)]
        for ax, name, key, label in zip(top, ["output_torque", "motor_speed"], ["torque", "speed"],
                                        ["output torque [N m]", "motor speed [r/min]"]):
            plot_signals(whole, [name], ax=ax, label_prefix="")
            means = stats.get(f"cycle_means_{key}") or []
            if means and len(means) == len(centres):  # the trend a band of cycles hides
                ax.plot(centres, means, color="tab:orange", lw=1.2, label="mean of each cycle")
                ax.legend(loc="upper right", fontsize=8)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.set_xlim(float(whole.t[0]), float(whole.t[-1]))
        top[0].set_title(f"whole run, {float(result.t[-1]):g} s", fontsize=9)
        top[1].set_xlabel("time [s]")
        part = for_display(detail if detail is not None else last_cycles(result))
        axes = [fig.add_subplot(grid[3])]
        axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in range(4, 8)]
        axes[0].set_title(f"detail: the last cycles, {float(part.t[0]):.4g}-{float(part.t[-1]):.4g} s", fontsize=9)
        _detail_axes(part, axes, reversals)
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
        top[0].tick_params(labelbottom=False)
    fig.suptitle(title, fontsize=10)
    # fixed margins instead of tight_layout, which draws the figure once more (0.15-0.3 s)
    fig.subplots_adjust(left=0.08, right=0.93, bottom=0.045 if not long_run else 0.035,
                        top=0.955 if not long_run else 0.945, hspace=0.12 if not long_run else 0.25)
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
