"""Self-describing simulation results: named signals with units, the valve history, running
integrals, solver statistics, and the parameters, scenario and version that made them.

Signals are stored in SI; :func:`display_unit` gives the unit each is shown in (MPa, L/min,
r/min, mm), saying gauge or absolute for every pressure, from its slot in :mod:`alpc.model.layout`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from alpc.model import layout


def display_unit(name: str, si_unit: str | None = None) -> tuple[str, float]:
    """The unit signal ``name`` is shown in and the factor from SI, as its slot in
    :mod:`alpc.model.layout` declares them (every pressure says ``abs`` or ``gauge``).

    A name outside the layout (``valve_direction``) is shown in ``si_unit`` with factor 1; a
    layout name given with another SI unit than its slot's is an error, not a silent mix-up.

    >>> display_unit("supply_pressure")
    ('MPa abs', 1e-06)
    """
    slot = layout.SLOTS.get(name)
    if slot is None:
        return si_unit or "", 1.0
    if si_unit is not None and si_unit != slot.unit:
        raise ValueError(f"signal {name} is stored in {slot.unit}, not {si_unit}")
    return slot.display_unit, slot.display_factor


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
    #: the run at the metric step when ``t`` was thinned to a coarser output step
    #: (:class:`alpc.analysis.fine_samples.FineSamples`); the summary and design metrics come from it
    fine_samples: Any = field(default=None, repr=False, compare=False)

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
        """Per-cycle averages and variances (docs/theory/outputs_and_metrics.md#metrics), counts, peaks, air use, solver data.

        Taken at the metric step (1 ms or finer) whatever the output step: from ``fine_samples``
        when the samples were thinned."""
        from alpc.analysis.summary import summarize

        if self.fine_samples is not None and self.fine_samples.applies_to(self):
            return self.fine_samples.summary()

        return summarize(self)

    def plot(self, path=None):
        """The overview figure (torque and speed, pressures, piston, valve); see :mod:`alpc.plotting`."""
        from alpc.plotting import plot_overview

        return plot_overview(self, path=path)
