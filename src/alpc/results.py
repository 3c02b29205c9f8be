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


from alpc.parameters.units import LPM_PER_M3S, RPM_PER_RADS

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

    def __repr__(self) -> str:
        # short: the dataclass default would print every array in full
        label = getattr(self.parameters, "label", getattr(self.parameters, "name", "?"))
        return (f"<Result of {label!r}: {float(self.t[-1]) if len(self.t) else 0.0:g} s, {len(self.t)} samples, "
                f"{len(self.reversal_times)} reversals, {len(self.signals)} signals, alpc {self.version}>")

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
        """Per-cycle averages and variances (docs/theory/outputs_and_metrics.md#metrics), counts, peaks, air use, solver data."""
        from alpc.analysis.summary import summarize

        return summarize(self)

    def plot(self, path=None):
        """The overview figure (torque and speed, pressures, piston, valve); see :mod:`alpc.plotting`."""
        from alpc.plotting import plot_overview

        return plot_overview(self, path=path)
