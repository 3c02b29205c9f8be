"""The car, declared (:data:`CAR`): the convertor (unchanged, on its slice of every array) fed by
a real-gas tank through a regulator that a driver sets, driving the wheels through the motor and
a gearbox (docs/theory/vehicle.md).

Its convertor is the detailed one or, with ``convertor.fidelity = "mean_value"``, the
cycle-averaged one (docs/theory/mean_value.md). One declaration serves both: the fidelity is a
parameter of the car, read when its buffer is packed, and the mean-value car keeps the detailed
car's arrays (the convertor's piston and chamber states held at their start), so every signal,
metric, figure, study and optimisation of a car runs either fidelity by name, unchanged.

Its scenario (:class:`DriveScenario`) is a drive cycle driven a number of times or until the car
cannot go on (a range run); its summary the distance, air, energy accounts and trace metrics of
:mod:`alpc.analysis.drive`; its figures those of :mod:`alpc.plotting.drive`.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from alpc.analysis.drive import METRICS, DriveStatistics
from alpc.errors import ParameterError, ScenarioError
from alpc.model import vehicle_layout as V
from alpc.models.car_report import drive_report_blocks
from alpc.models.declaration import Model, RunPlan
from alpc.parameters.cycles import DriveCycle, load_cycle
from alpc.plotting.drive import draw_drive
from alpc.solver.integrate import CompiledSystem

MAX_REPEATS = 200
MAX_SAMPLES = 5_000_000  # stored samples per cycle (as the convertor's scenario allows per run)
MAX_STEP = 0.25  # [s] below the cycles' 1 s sampling, so no speed pulse is stepped over


def parse_repeat(text, origin: str = "--repeat") -> int | str:
    """A whole number from 1 to :data:`MAX_REPEATS`, or ``until-empty`` (a range run)."""
    if str(text).strip() == "until-empty":
        return "until-empty"
    if isinstance(text, str) and "_" in text and text.replace("_", "").strip().isdigit():
        raise ScenarioError(f"{origin} = {text!r} has an underscore in its number; write {text.replace('_', '').strip()} "
                            f"if that is the count meant (digits only)")
    n = 0
    if isinstance(text, int) and not isinstance(text, bool):
        n = text
    elif isinstance(text, str) and text.strip().isascii() and text.strip().isdigit():  # "10", not "1_0" or "١٠"
        n = int(text.strip())
    if not 1 <= n <= MAX_REPEATS:
        raise ScenarioError(f"{origin} = {text!r} must be a whole number from 1 to {MAX_REPEATS} or until-empty")
    return n


@dataclass(frozen=True)
class DriveScenario:
    """What a drive is: ``cycle`` (a shipped name, a CSV path or ``constant:50km/h:600s``, or a
    :class:`~alpc.parameters.cycles.DriveCycle`), ``repeat`` (a whole number or "until-empty": a
    range run, ended where the car loses the trace or the tank cannot feed the regulator),
    ``output_step`` [s] between stored samples, ``rtol`` and ``atol`` (relative to each state's
    scale), ``max_steps`` per cycle; ``drive_on = False`` shuts the regulator and the brakes (a
    coast-down from ``initial_speed`` [m/s]); ``stops = False`` drives the cycles to their end even
    where the car cannot follow (the performance tests' full-command drives); ``acceleration = True``
    makes each design of a sweep (optimisation, sensitivity study) of this scenario also drive the
    performance tests' full-command drive on a full tank, its row gaining
    ``acceleration_time_30``, ``acceleration_time_50`` and ``top_speed``
    (:mod:`alpc.studies.acceleration`); :func:`alpc.simulate` runs the drive alone."""

    cycle: str | DriveCycle = "wltc-class1"
    repeat: int | str = 1
    output_step: float = 0.1
    rtol: float = 1e-5
    atol: float = 1e-6
    max_steps: int = 5_000_000
    drive_on: bool = True
    initial_speed: float = 0.0
    stops: bool = True
    acceleration: bool = False
    loaded_cycle: DriveCycle = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        loaded = self.cycle if isinstance(self.cycle, DriveCycle) else load_cycle(self.cycle)
        object.__setattr__(self, "loaded_cycle", loaded)
        object.__setattr__(self, "cycle", loaded.name if isinstance(self.cycle, DriveCycle) else str(self.cycle))
        object.__setattr__(self, "repeat", parse_repeat(self.repeat, "repeat"))
        for name, low, high in (("output_step", 0.0, 10.0), ("rtol", 1e-10, 1e-2), ("atol", 1e-14, 1e-2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not low < value <= high:
                unit = " s" if name == "output_step" else ""
                raise ScenarioError.invalid("drive", name, value, f"must be a number > {low:g}{unit} and "
                                                                  f"<= {high:g}{unit}")
        if self.output_step >= loaded.duration:
            raise ScenarioError.invalid("drive", "output_step", self.output_step,
                                        f"must be shorter than the cycle ({loaded.duration:g} s)")
        if loaded.duration / self.output_step > MAX_SAMPLES:  # the stored grid of each cycle
            raise ScenarioError.invalid("drive", "output_step", self.output_step,
                                        f"must be large enough for at most {MAX_SAMPLES:,} samples per cycle (the "
                                        f"cycle lasts {loaded.duration:g} s: at least "
                                        f"{loaded.duration / MAX_SAMPLES:.3g} s)")
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, int) or self.max_steps < 1:
            raise ScenarioError(f"drive max_steps = {self.max_steps!r} must be a whole number >= 1")
        if not (isinstance(self.initial_speed, (int, float)) and math.isfinite(self.initial_speed)
                and 0.0 <= self.initial_speed <= 100.0):
            raise ScenarioError(f"drive initial_speed = {self.initial_speed!r} must be from 0 to 100 m/s")
        if not isinstance(self.acceleration, bool):
            raise ScenarioError.invalid("drive", "acceleration", self.acceleration, "must be true or false (a TOML "
                                        "boolean, unquoted): true drives every design's acceleration test too")

    @property
    def duration(self) -> float:
        """[s] of the cycles driven (NaN for a range run: it depends on the design)."""
        return math.nan if self.repeat == "until-empty" else self.loaded_cycle.duration * int(self.repeat)

    def at_default_tolerance(self) -> "DriveScenario":
        """This drive at the default ``rtol`` if it loosened it (a search's speed-up), else itself:
        the reference a search is checked against, and the retry of a loosened drive that failed."""
        default = next(f.default for f in fields(DriveScenario) if f.name == "rtol")
        if self.rtol <= default:
            return self
        return replace(self, cycle=self.loaded_cycle, rtol=default)  # the cycle as loaded, not re-read

    def to_dict(self) -> dict:
        """The scenario's fields (a sweep's fingerprint); ``acceleration`` only when on, so the
        fingerprint of a sweep without it is the one it had before the key existed."""
        out = {"kind": "drive", "cycle": self.cycle, "repeat": self.repeat, "output_step": self.output_step,
               "rtol": self.rtol, "atol": self.atol, "max_steps": self.max_steps, "drive_on": self.drive_on,
               "initial_speed": self.initial_speed, "stops": self.stops}
        if self.acceleration:
            out["acceleration"] = True
        return out

    def describe(self) -> str:
        """What one run is, for a console line: "drive wltc-class1 x 1" (and "+ the acceleration
        test" with ``acceleration``)."""
        return f"drive {self.cycle} x {self.repeat}" + (" + the acceleration test" if self.acceleration else "")

    def command_options(self) -> list[str]:
        """The ``alpc simulate`` options that run this scenario again."""
        return [f"--cycle {self.cycle}", f"--repeat {self.repeat}"]

    @property
    def stored_step(self) -> float:
        """[s] between stored samples."""
        return self.output_step

    def __reduce__(self):  # pickled by its fields (the loaded cycle travels with it, arrays and all)
        return (_drive_scenario, (self.loaded_cycle if self.cycle == self.loaded_cycle.name else self.cycle,
                                  self.repeat, self.output_step, self.rtol, self.atol, self.max_steps, self.drive_on,
                                  self.initial_speed, self.stops, self.acceleration))


def _drive_scenario(*fields):
    return DriveScenario(*fields)


TABLE_KEYS = ("cycle", "repeat", "output_step", "rtol", "acceleration")


def parse_table(table, origin: str, duration: float | None = None) -> DriveScenario:
    """A spec's ``[drive]`` table -> :class:`DriveScenario`, checked before any run; a relative
    cycle file is read as the spec writes it, from where the command runs."""
    from alpc.parameters.units import to_seconds

    if not isinstance(table, dict):
        raise ScenarioError(f"[drive] in {origin} must be a table")
    if duration is not None:
        raise ScenarioError(f"--duration does not apply to {origin}: its [drive] table runs whole cycles "
                            f"(set [drive] cycle and repeat instead)")
    for key in table:
        if key not in TABLE_KEYS:
            close = difflib.get_close_matches(key, TABLE_KEYS, n=1)
            raise ScenarioError(f"{origin} [drive] has an unknown key {key!r}; expected {', '.join(TABLE_KEYS)}"
                                + (f"; did you mean {close[0]}?" if close else ""))
    step = to_seconds(table.get("output_step", "0.1 s"), f"{origin} [drive] output_step", ScenarioError)
    rtol = table.get("rtol", 1e-5)
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 1e-10 <= rtol <= 1e-2:
        raise ScenarioError(f"{origin} [drive] rtol = {rtol!r} must be a number between 1e-10 and 1e-2")
    if not 0.0 < step <= 10.0:
        raise ScenarioError(f"{origin} [drive] output_step = {step:g} s must be > 0 s and <= 10 s")
    repeat = parse_repeat(table.get("repeat", 1), f"{origin} [drive] repeat")
    cycle = str(table.get("cycle", "wltc-class1"))
    load_cycle(cycle, f"{origin} [drive] cycle")  # refused naming the spec's key, before the scenario
    try:
        return DriveScenario(cycle, repeat, step, float(rtol), acceleration=table.get("acceleration", False))
    except ScenarioError as exc:  # said again about the key as written
        if exc.field in table:
            raise exc.as_written(f"{origin} [drive] {exc.field}", repr(table[exc.field])) from None
        raise


def check(pset) -> None:
    """Consistency the car needs beyond each parameter's range (one clear error each)."""
    def fail(name, message):
        origin = pset.origins.get(name, "")
        raise ParameterError(f"{name} = {pset.quantity_text(name)} {message}" + (f" (from {origin})" if origin else ""))

    p_max = pset["regulator.max_set_pressure"]
    if p_max + pset["regulator.band"] >= pset["tank.initial_pressure"]:
        fail("regulator.max_set_pressure", f"must be below tank.initial_pressure = "
             f"{pset.quantity_text('tank.initial_pressure')} less regulator.band")
    if pset["regulator.min_set_pressure"] >= p_max:
        fail("regulator.min_set_pressure",
             f"must be below regulator.max_set_pressure = {pset.quantity_text('regulator.max_set_pressure')}")
    if pset["supply.regulator"] != "dynamic":
        fail("supply.regulator", "must be dynamic for a car (the tank regulator fills the supply line)")


def plan(scenario: DriveScenario, pset) -> RunPlan:
    """The cycle at the output step, driven ``repeat`` times (each continuing the last), or until
    the car cannot go on, at most :data:`MAX_REPEATS` times."""
    base = scenario.loaded_cycle
    n_out = int(math.floor(base.duration / scenario.output_step + 1e-9)) + 1
    grid = np.linspace(0.0, (n_out - 1) * scenario.output_step, n_out)
    range_run = scenario.repeat == "until-empty"
    # every drive ends where the car cannot go on (a lost trace, an empty or a cold tank), a range run
    # only there: the statistics' end is checked after each repeat
    return RunPlan(grid=grid, parameters=pset, segments=MAX_REPEATS if range_run else int(scenario.repeat),
                   until_end=range_run or scenario.stops)


def pack(pset, scenario: DriveScenario) -> np.ndarray:
    """The car's buffer; with ``convertor.fidelity = "mean_value"`` the convertor's map goes with
    it (:func:`alpc.models.mean_value_map.convertor_map`: from the cache, or built once from
    detailed runs), and the mean-value convertor stands in for the detailed one."""
    from alpc.model.vehicle_derived import pack_vehicle

    cycle = scenario.loaded_cycle
    table = None
    if pset["convertor.fidelity"] == "mean_value":
        from alpc.models.mean_value_map import convertor_map

        table = convertor_map(pset).packed()
    return pack_vehicle(pset, cycle.time, cycle.speed, drive_on=scenario.drive_on, cycle_grade=cycle.grade,
                        convertor_map=table)


def initial_state(pset, scenario: DriveScenario) -> np.ndarray:
    from alpc.model.vehicle_derived import initial_vehicle_state

    return initial_vehicle_state(pset, speed=scenario.initial_speed)


def _callbacks() -> tuple[int, int]:
    from alpc.solver import vehicle_callbacks

    return vehicle_callbacks.rhs.address, vehicle_callbacks.root.address


def _newton() -> tuple[int, int, int, int]:
    from alpc.solver import vehicle_jacobian

    return vehicle_jacobian.newton()


def _signals(t, Y, buffer, direction, previous, switched) -> np.ndarray:
    from alpc.model.vehicle_system import signals_on_samples

    return signals_on_samples(t, Y, buffer, direction, previous, switched)


#: what each end reason means, after it on the console
END_WORDS = {"trace_lost": ": the car could not follow the cycle",
             "tank_empty": ": the tank could not feed the regulator its set pressure",
             "tank_cold": ": the tank gas reached its rated minimum temperature or the air came close to liquefying"}


def row(result) -> dict[str, float]:
    """Every tabular metric of a drive (its summary's numbers; None becomes NaN)."""
    summary = result.summary()
    return {m.name: (math.nan if summary[m.name] is None else float(summary[m.name]))
            for m in METRICS if m.tabular}


def console(summary: dict) -> list[str]:
    """The lines ``alpc simulate`` and ``alpc drive`` print after their first."""
    s = summary

    def g(value, spec):
        return "-" if value is None else format(value, spec)

    cycles = s["cycles_completed"]
    lines = [f"  {max(s['distance_driven'], 0.0):.3f} km in {s['duration']:.0f} s ({cycles:.3g} "
             f"cycle{'' if cycles == 1 else 's'} of "
             f"{s['cycle']}, end: {s['end_reason']}{END_WORDS.get(s['end_reason'], '')})"]
    if s["range"] is not None:
        lines.append(f"  range {s['range']:.2f} km")
    elif s.get("trace_lost_time") is not None and s["end_reason"] == "cycle_done":
        lines.append(f"  the car fell behind the cycle (below the band for 2 s) at {s['trace_lost_time']:.0f} s, "
                     f"and drove on")
    lines += [f"  air {s['air_mass_used']:.3f} kg ({g(s['air_mass_per_distance'], '.0f')} g/km), tank "
              f"{s['tank_pressure_end_gauge']:.2f} MPa gauge at the end; {g(s['tank_exergy_per_distance'], '.0f')} "
              f"Wh/km of tank exergy, {g(s['wheel_work_per_distance'], '.0f')} Wh/km at the wheels",
              f"  trace: RMSSE {s['rmsse']:.2f} km/h, {s['time_outside_band']:.1f} s outside the band"]
    return lines


CAR = Model(
    name="car",
    title="a compressed-air car: tank, regulator, driver, the convertor, motor, gearbox and road",
    default_set="city-car",
    system=CompiledSystem(V.CAR, _callbacks, min_buffer=V.CYCLE_OFFSET + V.CYCLE_ARRAYS * 2, store_quadratures=True,
                          max_step=MAX_STEP, newton=_newton),
    scenario=DriveScenario,
    default_scenario=DriveScenario,
    plan=plan,
    pack=pack,
    initial_state=initial_state,
    signals=_signals,
    metrics=METRICS,
    statistics=DriveStatistics,
    row=row,
    draw=draw_drive,
    console=console,
    check=check,
    report=drive_report_blocks,
    scenario_table="drive",
    parse_table=parse_table,
    warm_up=lambda: DriveScenario("constant:10km/h:11s"),
    verb="driven",
    study_curves=False,
    figure_files=("speed.png", "tank.png", "pressures.png", "energy_chain.png", "motor_map.png"),
    headline=("distance_driven", "range", "air_mass_per_distance", "tank_exergy_per_distance",
              "wheel_work_per_distance", "wheel_work_per_tank_exergy_used", "rmsse", "time_outside_band"),
)
