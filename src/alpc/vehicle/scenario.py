"""Drive scenarios for sweeps and studies: a sweep spec's ``[drive]`` table (docs/drive.md#sweeps)
makes every design a drive, and its row the drive's metrics (``range_km``, ``Wh_per_km``, ...)
instead of the convertor's. The study runner uses it through ``metrics``, ``evaluate`` and
``to_dict``, without importing this package."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from alpc.errors import ScenarioError

DRIVE_METRICS: tuple[tuple[str, str, str], ...] = (
    ("range_km", "km", "distance at the end of a --repeat until-empty run (NaN otherwise)"),
    ("distance_km", "km", "distance driven"),
    ("cycles_completed", "-", "cycles driven (fractional at the end of a range run)"),
    ("Wh_per_km", "Wh/km", "tank exergy used per km"),
    ("wheel_Wh_per_km", "Wh/km", "traction work at the wheels per km"),
    ("air_per_km_g", "g/km", "air taken from the tank per km"),
    ("air_used_kg", "kg", "air taken from the tank"),
    ("tank_pressure_end_MPa", "MPa", "tank pressure at the end, gauge"),
    ("wheel_work_per_tank_exergy_used", "-", "efficiency of the whole chain"),
    ("rmsse_kmh", "km/h", "root-mean-square speed error (SAE J2951)"),
    ("time_outside_band_s", "s", "time outside the +-3.2 km/h / +-1 s band"),
)
_KEYS = ("cycle", "repeat", "output_step", "rtol")
END_REASONS = ("cycle_done", "trace_lost", "tank_empty")


@dataclass(frozen=True)
class DriveScenario:
    """What each design drives: ``cycle`` (a shipped name, CSV path or constant:...), ``repeat``
    (a whole number or "until-empty"), ``output_step`` [s], ``rtol``."""

    cycle: str = "wltc-class1"
    repeat: int | str = 1
    output_step: float = 0.1
    rtol: float = 1e-5

    metrics = DRIVE_METRICS

    @property
    def duration(self) -> float:
        """[s] of the cycles driven (NaN until empty: it depends on the design)."""
        from alpc.vehicle.cycles import load_cycle

        return math.nan if self.repeat == "until-empty" else load_cycle(self.cycle).duration * int(self.repeat)

    def to_dict(self) -> dict:
        return {"kind": "drive", **asdict(self)}

    def evaluate(self, pset) -> dict[str, float]:
        """Drive ``pset`` and return the metrics of :data:`DRIVE_METRICS` (NaN where undefined)."""
        from alpc.vehicle.range import drive_scenario
        from alpc.vehicle.summary import drive_summary

        result, reason, cycles = drive_scenario(pset, self.cycle, self.repeat, output_step=self.output_step,
                                                rtol=self.rtol)
        s = drive_summary(result, reason, cycles, range_run=self.repeat == "until-empty")
        s["wheel_work_per_tank_exergy_used"] = s["efficiencies"]["wheel_work_per_tank_exergy_used"]
        return {name: (math.nan if s[name] is None else float(s[name])) for name, _, _ in DRIVE_METRICS}


def parse_drive_table(table, origin: str) -> DriveScenario:
    """A sweep spec's ``[drive]`` table -> :class:`DriveScenario`, checked before any run."""
    from alpc.parameters.units import to_seconds
    from alpc.vehicle.cycles import load_cycle
    from alpc.vehicle.range import parse_repeat

    if not isinstance(table, dict):
        raise ScenarioError(f"[drive] in {origin} must be a table")
    for key in table:
        if key not in _KEYS:
            import difflib

            close = difflib.get_close_matches(key, _KEYS, n=1)
            raise ScenarioError(f"{origin} [drive] has an unknown key {key!r}; expected {', '.join(_KEYS)}"
                                + (f"; did you mean {close[0]}?" if close else ""))
    cycle = str(table.get("cycle", "wltc-class1"))
    load_cycle(cycle)
    repeat = parse_repeat(table.get("repeat", 1))
    step = to_seconds(table.get("output_step", "0.1 s"), f"{origin} [drive] output_step", ScenarioError)
    rtol = table.get("rtol", 1e-5)
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 1e-10 <= rtol <= 1e-2:
        raise ScenarioError(f"{origin} [drive] rtol = {rtol!r} must be a number between 1e-10 and 1e-2")
    if not 0.0 < step <= 10.0:
        raise ScenarioError(f"{origin} [drive] output_step = {step:g} s must be > 0 s and <= 10 s")
    return DriveScenario(cycle, repeat, step, float(rtol))
