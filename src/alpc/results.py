"""Self-describing simulation results: named signals with units, the valve history, running
integrals, solver statistics, and the parameters, scenario and version that made them.

Signals are stored in SI; :data:`DISPLAY` converts them for tables and plots (MPa, L/min,
r/min, mm), saying gauge or absolute for every pressure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from alpc import metrics

LPM_PER_M3S = 6e4  # (m^3/s) -> (L/min)
RPM_PER_RADS = 60.0 / (2.0 * math.pi)  # (rad/s) -> (r/min)

# SI unit -> (display unit, factor); pressures get their reference from the signal name
_BY_UNIT = {"N*m": ("N m", 1.0), "m": ("mm", 1e3), "m^3/s": ("L/min", LPM_PER_M3S), "rad/s": ("r/min", RPM_PER_RADS), "kg": ("g", 1e3),
            "kg/s": ("g/s", 1e3), "m^3": ("L", 1e3), "Pa": ("MPa", 1e-6)}


def display_unit(name: str, si_unit: str) -> tuple[str, float]:
    """The unit a signal is shown in, with 'abs' or 'gauge' for pressures, and the factor."""
    unit, factor = _BY_UNIT.get(si_unit, (si_unit, 1.0))
    if si_unit == "Pa":
        unit += " abs" if name.startswith("air_pressure") else " gauge"
    if name == "motor_angle":
        unit, factor = "rev", 1.0 / (2.0 * math.pi)
    return unit, factor


@dataclass
class Result:
    """What one simulation produced.

    ``t`` [s]; ``signals`` maps snake_case names to SI arrays, ``units`` to their SI units,
    ``descriptions`` to one line each. ``reversal_times`` [s] are valve reversals (trigger +
    dead time); ``quadratures`` the running integrals at the end (layout.QUADRATURES, SI).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    descriptions: dict[str, str]
    reversal_times: list[float]
    trigger_times: list[float]
    quadratures: dict[str, float]
    reversal_quadratures: list[dict[str, float]]
    statistics: dict[str, Any]
    parameters: Any
    scenario: Any
    version: str
    initial_quadratures: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals are {', '.join(self.signals)}") from None

    def display(self, name: str) -> tuple[np.ndarray, str]:
        """Signal ``name`` in its display unit, and that unit."""
        unit, factor = display_unit(name, self.units[name])
        return self.signals[name] * factor, unit

    def to_dataframe(self, display_units: bool = True):
        """All signals as a pandas DataFrame; column headers carry the unit (``motor_speed [r/min]``)."""
        import pandas as pd

        columns = {"time [s]": self.t}
        for name in self.signals:
            if display_units:
                values, unit = self.display(name)
            else:
                values, unit = self.signals[name], self.units[name]
            columns[f"{name} [{unit or '-'}]"] = values
        return pd.DataFrame(columns)

    def summary(self) -> dict[str, Any]:
        """Per-cycle averages and variances (MODEL.md 4), counts, peaks, air use, solver data."""
        return summarize(self)

    def plot(self, path=None):
        """The overview figure (torque and speed, pressures, piston, valve); see :mod:`alpc.plotting`."""
        from alpc.plotting import plot_overview

        return plot_overview(self, path=path)


_SUMMARY_TAGS = {"torque": "Nm", "speed": "rpm", "flow": "lpm", "pressure": "MPa"}  # mean_torque_Nm, ...


def summarize(result: Result) -> dict[str, Any]:
    """The summary of ``result``: time-weighted means and population variances over the
    complete cycles after the first (MODEL.md 4), in display units, with counts and provenance.
    The statistics are :mod:`alpc.design_metrics`' (one implementation for runs and sweeps)."""
    from alpc import design_metrics as dm

    rev = dm.reversals(result)
    counts = metrics.count_strokes_and_cycles(rev, float(result.t[-1])) if rev else None
    out: dict[str, Any] = {
        "strokes": counts.strokes if counts else 0,
        "cycles": counts.cycles if counts else 0,
        "reversal_times_s": [round(r, 6) for r in rev],
    }
    windows = dm.window_cycles(result)
    if windows:
        out["metric_window_s"] = [windows[0][0], windows[-1][1]]
        out["metric_cycles"] = len(windows)
        out["cycle_period_s"] = float(np.mean([b - a for a, b in windows]))
        for s in dm.SIGNALS:
            whole, per_cycle = dm.window_statistics(result, s.key), dm.cycle_statistics(result, s.key)
            out[f"mean_{s.key}_{_SUMMARY_TAGS[s.key]}"] = whole["mean"]
            out[f"variance_{s.key}"] = whole["variance"]
            out[f"cycle_means_{s.key}"] = per_cycle["mean"]
            out[f"cycle_variances_{s.key}"] = per_cycle["variance"]
        out["peak_pressure_MPa"] = dm.window_statistics(result, "pressure")["max"]
        out["air_mass_per_cycle_kg"] = dm.air_mass_per_cycle(result)
        out["efficiency_shaft_over_air_exergy"] = dm.efficiency_load_over_air_exergy(result)
    else:
        out["note"] = (f"no complete working cycle after the first one: {len(rev)} valve reversals in "
                       f"{result.t[-1]:g} s; averages need at least 5 (simulate longer, e.g. --duration 30s)")
        for key, tag in _SUMMARY_TAGS.items():
            out[f"mean_{key}_{tag}"] = None
            out[f"variance_{key}"] = None
        out["peak_pressure_MPa"] = None
        out["cycle_period_s"] = None
    out["peak_pressure_whole_run_MPa"] = float(result.signals["delivery_pressure"].max() * 1e-6)
    out["air_mass_used_kg"] = result.quadratures["regulator_air_mass"]
    out["variance_units"] = {"torque": "(N*m)^2", "speed": "(r/min)^2", "flow": "(L/min)^2",
                             "pressure": "MPa^2"}
    out["solver"] = dict(result.statistics)
    out["scenario"] = result.scenario.to_dict()
    out["parameter_set"] = result.parameters.name
    out["parameter_source"] = dict(result.parameters.source)
    out["parameters"] = result.parameters.to_dict()
    out["alpc_version"] = result.version
    return out
