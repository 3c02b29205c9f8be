"""Figures of a drive: draw, never decide (each takes an optional ``ax`` and returns it)."""
from __future__ import annotations

import numpy as np

from alpc.analysis.trace import tolerance_band


def _ax(ax, size=(9, 3.5)):
    if ax is None:
        from alpc.io.figures import pyplot

        fig, ax = pyplot().subplots(figsize=size, constrained_layout=True)
    return ax


def plot_speed_trace(result, ax=None, cycle: str = ""):
    """Driven speed against the cycle ``cycle`` (its name, for the title) with the +-3.2 km/h /
    +-1 s tolerance band [km/h]."""
    ax = _ax(ax)
    t, v, ref = result.t, result["vehicle_speed"] * 3.6, result["reference_speed"] * 3.6
    lower, upper = tolerance_band(result.t, result["reference_speed"])
    ax.fill_between(t, lower * 3.6, upper * 3.6, color="0.85", label="tolerance band")
    ax.plot(t, ref, "k-", lw=0.8, label="cycle")
    ax.plot(t, v, "C0-", lw=0.9, label="car")
    ax.set(xlabel="time [s]", ylabel="speed [km/h]", title=f"speed on {cycle}")
    ax.legend(loc="upper right", fontsize=8)
    return ax


def plot_tank(result, ax=None):
    """Tank pressure [MPa gauge] and the gas, wall and supplied air temperatures [K] against
    distance [km], with the tank's rated minimum temperature."""
    ax = _ax(ax)
    s = result["distance"] / 1e3
    p = (result["tank_pressure_abs"] - result.parameters["ambient.pressure"]) / 1e6  # gauge
    ax.plot(s, p, "C0-")
    ax.set(xlabel="distance [km]", ylabel="tank pressure [MPa gauge]", title="tank")
    twin = ax.twinx()
    twin.plot(s, result["tank_temperature"], "C3-", label="gas")
    twin.plot(s, result["tank_wall_temperature"], "C1--", lw=0.8, label="wall")
    twin.plot(s, result["supply_temperature"], "C9:", lw=0.8, label="air into the convertor")
    twin.axhline(result.parameters["tank.min_temperature"], color="C3", lw=0.5, ls="-.", label="rated minimum")
    twin.set_ylabel("temperature [K]", color="C3")
    twin.legend(loc="upper right", fontsize=8)
    return ax


def plot_pressures(result, ax=None):
    """Supply and delivery pressure [MPa gauge], the regeneration accumulator's (when the car has
    one) and the driver's command [-] against time; one legend for both axes, below the plot so
    that it covers no data."""
    ax = _ax(ax, size=(9, 4))
    p_atm = result.parameters["ambient.pressure"]
    lines = ax.plot(result.t, (result["supply_pressure_abs"] - p_atm) / 1e6, "C0-", lw=0.8, label="supply (gauge)")
    lines += ax.plot(result.t, result["delivery_pressure"] / 1e6, "C1-", lw=0.6, label="delivery (gauge)")
    lines += ax.plot(result.t, result["set_pressure"] / 1e6, "C2--", lw=0.8, label="set pressure (gauge)")
    if result.parameters["regeneration.enabled"]:
        lines += ax.plot(result.t, result["regeneration_pressure"] / 1e6, "C4-", lw=0.8,
                         label="regeneration accumulator (gauge)")
    ax.set(xlabel="time [s]", ylabel="pressure [MPa gauge]", title="supply, delivery and the driver's command")
    twin = ax.twinx()
    lines += twin.plot(result.t, result["driver_command"], "k:", lw=0.6, label="driver command u (right axis)")
    twin.set_ylabel("driver command u [-]")
    twin.set_ylim(-1.05, 1.05)
    ax.legend(lines, [line.get_label() for line in lines], loc="upper center", bbox_to_anchor=(0.5, -0.16),
              ncol=3, fontsize=8, frameon=False)
    return ax


def plot_motor_map(result, ax=None):
    """The motor's total efficiency [-] over speed [r/min] and pressure [MPa] (its loss model,
    :func:`alpc.physics.motor_losses.efficiency_map`) with the drive's motoring points on it."""
    from alpc.physics.motor_losses import efficiency_map

    ax = _ax(ax, size=(7, 4.5))
    pset = result.parameters
    rpm = 60.0 / (2.0 * np.pi)
    motoring = result["shaft_torque"] > 0.0
    w_max = max(float(np.max(result["motor_speed"], initial=0.0)) * 1.1, 2000.0 / rpm)
    p_max = max(float(np.max(result["delivery_pressure"], initial=0.0)) * 1.1, 1e6)
    speeds, pressures = np.linspace(w_max / 60.0, w_max, 60), np.linspace(p_max / 60.0, p_max, 60)
    _, _, total = efficiency_map(pset, speeds, pressures)
    levels = [0.1, 0.3, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95]
    filled = ax.contourf(speeds * rpm, pressures / 1e6, total.T, levels=[0.0] + levels + [1.0], cmap="viridis")
    lines = ax.contour(speeds * rpm, pressures / 1e6, total.T, levels=levels, colors="k", linewidths=0.5)
    ax.clabel(lines, fmt="%.2f", fontsize=7)
    ax.figure.colorbar(filled, ax=ax, label="total efficiency [-]")
    ax.plot(result["motor_speed"][motoring] * rpm, result["delivery_pressure"][motoring] / 1e6, ".", color="C3",
            ms=1.0, alpha=0.3, label="the drive, motoring")
    ax.set(xlabel="motor speed [r/min]", ylabel="pressure across the motor [MPa]",
           title=f"motor efficiency map ({pset['motor.loss_model']} losses)")
    ax.legend(loc="upper right", fontsize=8)
    return ax


def plot_energy_chain(summary: dict, ax=None):
    """Waterfall from the tank's exergy to the wheel work [kJ]: each bar a stage, each drop a loss."""
    ax = _ax(ax, size=(9, 4))
    stages = [("tank exergy", "tank_exergy_used"), ("after regulator", "supply_air_exergy"),
              ("into convertor", "convertor_air_exergy"), ("hydraulic", "hydraulic_work"),
              ("motor shaft", "motoring_shaft_work"), ("wheels", "wheel_work")]
    regen = summary.get("regenerated_energy_used") or 0.0
    values = [summary[key] for _, key in stages]
    x = np.arange(len(values))
    ax.bar(x, values, color="C0", width=0.6)
    if regen > 0.0:  # the regeneration accumulator's oil joins the convertor's at the motor
        ax.bar(x[3], regen, bottom=values[3], color="C2", width=0.6, label="from the regeneration accumulator")
        ax.legend(loc="upper right", fontsize=8)
    for i in range(1, len(values)):
        top = values[i - 1] + (regen if i == 4 else 0.0)
        ax.bar(x[i], top - values[i], bottom=values[i], color="C3", alpha=0.35, width=0.6)
        ax.text(x[i], top, f"-{max(top - values[i], 0.0):.0f}", ha="center", va="bottom", fontsize=8)
    for i, v in enumerate(values):
        ax.text(x[i], v / 2, f"{v:.0f}", ha="center", color="white", fontsize=8)
    wheel = summary["wheel_work"]
    ax.text(len(values) - 0.5, wheel, f"road {summary['road_load_work']:.0f}\nbrakes {summary['brake_work']:.0f}"
            + (f"\nregenerated {summary['regenerated_energy']:.0f}" if regen > 0.0 else ""), fontsize=8, va="bottom")
    ax.set_xticks(x, [name for name, _ in stages])
    ax.set(ylabel="energy [kJ]", title="where the tank's exergy goes (red: lost between stages)")
    return ax


def drive_figures(result, summary) -> dict:
    """{file name: png bytes} of the five figures."""
    from alpc.io.report import figure_png

    out = {}
    for name, fn in (("speed.png", lambda: plot_speed_trace(result, cycle=summary["cycle"])),
                     ("tank.png", lambda: plot_tank(result)),
                     ("pressures.png", lambda: plot_pressures(result)),
                     ("energy_chain.png", lambda: plot_energy_chain(summary)),
                     ("motor_map.png", lambda: plot_motor_map(result))):
        out[name] = figure_png(fn().figure)
    return out


def draw_drive(result, folder, summary, tail=None, prepared=None) -> list[str]:
    """The car's figures in ``folder`` (its model's ``draw``): speed.png, tank.png, pressures.png,
    energy_chain.png and motor_map.png; ``tail`` and ``prepared`` are not used."""
    from pathlib import Path

    figures = drive_figures(result, summary)
    for name, png in figures.items():
        (Path(folder) / name).write_bytes(png)
    return list(figures)


def plot_performance(results: dict, ax=None):
    """The performance tests (alpc performance): the speed with the driver's demand at its maximum,
    the 0-30 and 0-50 km/h times and the minute the top speed is held; beside it the speed holding
    20 km/h on the steepest grade held and on the next steeper one tried. ``results``:
    ``alpc.cli.performance.run_tests``."""
    from alpc.io.figures import pyplot

    if ax is None:
        fig, (ax, right) = pyplot().subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    else:
        right = ax.twinx()
    full = results["drives"]["full command"]
    ax.plot(full.t, full["vehicle_speed"] * 3.6, "C0-", lw=1.0, label="speed at full command")
    for target in (30, 50):
        t = results.get(f"acceleration_time_{target}")
        if t is not None:
            ax.plot([t], [target], "ko", ms=4)
            ax.annotate(f"0-{target} km/h: {t:.1f} s", (t, target), textcoords="offset points", xytext=(8, -12),
                        fontsize=8)
    a, b = results["top_speed_window"]
    ax.hlines(results["top_speed"], a, b, colors="C3", lw=2.0, label=f"held 60 s: {results['top_speed']:.1f} km/h")
    ax.set(xlabel="time [s]", ylabel="speed [km/h]", title="acceleration and top speed (flat, full tank)")
    ax.legend(loc="lower right", fontsize=8)
    grade, steeper = results.get("gradeability"), results.get("steeper_grade")
    for value, style, words in ((grade, "C2-", "held"), (steeper, "C3--", "not held")):
        if value is not None and value in results["drives"]:
            r = results["drives"][value]
            right.plot(r.t, r["vehicle_speed"] * 3.6, style, lw=1.0, label=f"{value:.2f} % ({words})")
    right.axhline(20.0 - 3.2, color="0.5", lw=0.6, ls=":", label="lower band (20 - 3.2 km/h)")
    right.set(xlabel="time [s]", ylabel="speed [km/h]", title="gradeability: 20 km/h held for 60 s")
    right.legend(loc="lower left", fontsize=8)
    return ax
