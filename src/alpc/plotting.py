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


def plot_overview(result, path=None, reversals=True):
    """Torque and speed over time (as the paper's Figures 7-8), chamber pressures, piston position
    and valve direction, stacked on a shared time axis. Saves to ``path`` if given; returns the figure."""
    plt = _pyplot()
    fig, axes = plt.subplots(5, 1, figsize=(11, 12), sharex=True)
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
    for ax in axes:
        ax.grid(alpha=0.3)
        if len(ax.get_lines()) > 1:
            ax.legend(loc="upper right", fontsize=8)
        if reversals:
            for r in result.reversal_times:
                ax.axvline(r, color="0.6", lw=0.5, ls=":")
    axes[-1].set_xlabel("time [s]")
    s = result.summary()
    title = f"alpc: parameter set '{result.parameters.label}'"
    if s.get("mean_torque_Nm") is not None:
        title += (f" - mean torque {s['mean_torque_Nm']:.3g} N m, speed {s['mean_speed_rpm']:.4g} r/min, "
                  f"flow {s['mean_flow_lpm']:.3g} L/min over {s['metric_cycles']} cycles")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
