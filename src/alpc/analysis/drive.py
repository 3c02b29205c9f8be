"""The car's metric catalogue (:data:`METRICS`) and the statistics that compute it from a drive's
samples as they arrive (:class:`DriveStatistics`): distance, air, the energy accounts from the
tank's exergy to the wheels (:mod:`alpc.analysis.energy`), how well the car followed its cycle
(:mod:`alpc.analysis.trace`) and where a range run ends (docs/theory/vehicle.md#range).

A drive is sampled at 0.1 s, so the statistics keep the few signals the trace metrics need (the
driven and the cycle's speed, the tank pressure: 3 numbers a sample, 24 bytes a tenth of a second)
and, of everything else, only the extremes and the last sample: memory does not grow with the
number of signals, and a range run of many cycles stays small.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from alpc.analysis.catalogue import Metric
from alpc.analysis.energy import LOSSES, STAGES, electric_plug_energy, energy_accounts, refill_plug_energy
from alpc.analysis.trace import j2951_ratings, time_outside_band, trace_lost_time

END_REASONS = ("cycle_done", "trace_lost", "tank_empty", "tank_cold")
#: [K] how close to air's dew line the tank gas or the regulated air may come (tank_cold) [A]
DEW_MARGIN = 5.0

_STAGE_MEANING = {
    "tank_exergy_used": "isothermal exergy of the air taken from the tank, q R T_a ln(p_t/p_atm) integrated",
    "tank_exergy_change": "closed-system exergy of the tank air at the start less at the end (cooling included)",
    "supply_air_exergy": "isothermal exergy of the air after the regulator",
    "convertor_air_exergy": "isothermal exergy of the air into the convertor's valve",
    "hydraulic_work": "work of the oil on the motor, D_m p_u omega integrated",
    "motoring_shaft_work": "positive work of the motor shaft, max(T_sh, 0) omega integrated",
    "wheel_work": "positive traction work at the wheels",
    "wheel_drag_work": "work of the car dragging the motor (negative traction)",
    "brake_work": "work of the friction brakes",
    "road_load_work": "work against rolling resistance, drag and grade",
    "kinetic_energy_change": "kinetic energy of the car (rotating parts included) at the end less at the start",
    "regenerated_energy": "hydraulic work the braking motor pumped into the regeneration accumulator",
    "regenerated_energy_used": "hydraulic work the regeneration accumulator gave back to the motor",
    "heat_exchanger_heat": "heat from the ambient air into the regulated air (the heat exchanger)",
}


def _chain_metrics():
    rows = [Metric(name, "kJ", meaning, name.replace("_", " ")) for name, meaning in
            ((n, _STAGE_MEANING[n]) for n in STAGES)]
    rows += [Metric(f"{name}_loss", "kJ", f"exergy lost between {a} and {b}", f"{name.replace('_', ' ')} loss")
             for name, a, b in LOSSES]
    rows += [Metric(f"{name}_loss_per_distance", "Wh/km", f"{name}_loss per km driven") for name, _, _ in LOSSES]
    rows += [Metric(f"{b}_per_{a}", "-", f"efficiency of the stage from {a} to {b}") for _, a, b in LOSSES]
    return rows


#: Every number a drive reports, in summary order (all are in summary.json; the numbers are
#: the columns of a drive sweep's table).
METRICS: tuple[Metric, ...] = (
    Metric("cycle", "", "the cycle driven, with its repeats ('wltc-class1 x3')", kind="text"),
    Metric("end_reason", "", "cycle_done, trace_lost (the car could not follow: in a range run 2 s below the lower "
           "band, in a drive of a number of cycles stalled there), tank_empty (the regulator "
           "could not hold its set pressure) or tank_cold (the tank gas below tank.min_temperature, or the tank gas or "
           "the regulated air within 5 K of air's dew line)", kind="text"),
    Metric("distance_driven", "km", "distance driven", "distance"),
    Metric("duration", "s", "time driven"),
    Metric("cycles_completed", "-", "cycles driven (fractional where the drive ended before its cycles did)",
           "cycles driven"),
    Metric("range", "km", "distance at the end of a range run (repeat until-empty; None otherwise)", "range"),
    Metric("tank_initial_air_mass", "kg", "air in the full tank"),
    Metric("air_mass_used", "kg", "air mass taken from the tank", "air used"),
    Metric("air_mass_per_distance", "g/km", "air taken from the tank per km", "air per km"),
    Metric("tank_pressure_end_gauge", "MPa gauge", "tank pressure at the end", "tank pressure at the end"),
    Metric("delivery_pressure_max", "MPa gauge", "highest pressure of the HP line (motor inlet), gauge: what the "
           "line, the motor and the relief valve are rated for"),
    Metric("tank_temperature_min", "K", "lowest temperature of the tank air"),
    Metric("tank_wall_temperature_min", "K", "lowest temperature of the tank's wall"),
    Metric("regulator_outlet_temperature_min", "K", "lowest temperature of the air after the regulator"),
    Metric("supply_temperature_min", "K", "lowest temperature of the air into the convertor (after the heat "
           "exchanger)"),
    *_chain_metrics(),
    Metric("wheel_work_per_tank_exergy_used", "-", "efficiency of the whole chain, tank to wheels",
           "tank-to-wheel efficiency"),
    Metric("wheel_balance_error", "-", "(net traction - road load - brakes - kinetic energy change) / net traction: "
           "the integration's energy balance at the wheels"),
    Metric("tank_exergy_per_distance", "Wh/km", "tank exergy used per km", "tank exergy per km"),
    Metric("wheel_work_per_distance", "Wh/km", "traction work at the wheels per km", "wheel work per km"),
    Metric("regenerated_energy_per_braking_energy", "-", "regenerated_energy / (regenerated_energy + brake_work): "
           "the share of the braking energy the accumulator took"),
    Metric("refill_plug_energy", "kWh", "electric energy at the plug to put the air used back into the tank "
           "(intercooled compression, refuelling.*)"),
    Metric("plug_energy_per_distance", "Wh/km", "refill_plug_energy per km driven", "plug energy per km"),
    Metric("electric_car_plug_energy_per_distance", "Wh/km", "the same car as a battery-electric one on the same "
           "drive, at the plug (electric.*)", "battery-electric plug energy per km"),
    Metric("time_outside_band", "s", "time outside the +-3.2 km/h / +-1 s tolerance band"),
    Metric("trace_lost_time", "s", "first time the car had been below the lower band for more than 2 s (None if it "
           "never was); a drive of a number of cycles goes on unless the car stalled there"),
    Metric("rmsse", "km/h", "root-mean-square speed error (SAE J2951)", "RMSSE"),
    Metric("energy_rating", "%", "SAE J2951 energy rating ER: driven against cycle tractive energy"),
    Metric("distance_rating", "%", "SAE J2951 distance rating DR"),
    Metric("inertial_work_rating", "%", "SAE J2951 inertial work rating IWR"),
)


def tank_limit_pressure(pset) -> float:
    """[Pa abs] the tank pressure below which the regulator cannot hold its maximum set pressure."""
    return pset["ambient.pressure"] + pset["regulator.max_set_pressure"] + pset["regulator.band"]


def cold_time(t, tank_temperature, tank_pressure_abs, outlet_temperature, supply_pressure_abs, pset):
    """[s] the first time the tank gas is below tank.min_temperature, or the tank gas or the
    regulated air is within :data:`DEW_MARGIN` of air's dew line, or None."""
    from alpc.physics.tank_wall import dew_temperatures as dew

    tank_temperature = np.asarray(tank_temperature, float)
    cold = (tank_temperature < pset["tank.min_temperature"]) \
        | (tank_temperature < dew(np.ascontiguousarray(tank_pressure_abs, float)) + DEW_MARGIN) \
        | (np.asarray(outlet_temperature, float) < dew(np.ascontiguousarray(supply_pressure_abs, float)) + DEW_MARGIN)
    hits = np.nonzero(cold)[0]
    return float(t[hits[0]]) if len(hits) else None


def end_of_drive(t, kept, pset, range_run: bool = True):
    """(time [s] or None, reason): the first end of the drive, from the kept signals by name
    (DriveStatistics.KEPT). Trace lost: below the lower band for longer than
    :data:`alpc.analysis.trace.LOST_AFTER` (in a drive of a number of cycles only where the car has
    stalled, see :func:`alpc.analysis.trace.trace_lost_time`). Tank empty: the tank pressure below
    :func:`tank_limit_pressure`. The third end: :func:`cold_time`."""
    t_lost = trace_lost_time(t, kept["vehicle_speed"], kept["reference_speed"], stalled=not range_run)
    below = np.nonzero(np.asarray(kept["tank_pressure_abs"]) < tank_limit_pressure(pset))[0]
    t_empty = float(t[below[0]]) if len(below) else None
    t_cold = cold_time(t, kept["tank_temperature"], kept["tank_pressure_abs"], kept["regulator_outlet_temperature"],
                       kept["supply_pressure_abs"], pset)
    candidates = [(tt, r) for tt, r in ((t_empty, "tank_empty"), (t_cold, "tank_cold"), (t_lost, "trace_lost"))
                  if tt is not None]
    if not candidates:
        return None, "cycle_done"
    return min(candidates)


class DriveStatistics:
    """Feed blocks with :meth:`add`; :meth:`end` for a range run, :meth:`finish` at the end."""

    #: the signals kept whole (the trace metrics and the end of a drive need all of them)
    KEPT = ("vehicle_speed", "reference_speed", "tank_pressure_abs", "tank_temperature", "regulator_outlet_temperature",
            "supply_pressure_abs", "road_grade")
    #: the signals whose lowest value the summary reports (as ``<name>_min``)
    MINIMA = ("tank_temperature", "tank_wall_temperature", "regulator_outlet_temperature", "supply_temperature")
    #: the signals whose highest value the summary reports (as ``<name>_max``, in MPa gauge)
    MAXIMA = ("delivery_pressure",)

    def __init__(self, pset, scenario):
        self.pset, self.scenario = pset, scenario
        self.t: list[np.ndarray] = []
        self.kept: dict[str, list[np.ndarray]] = {name: [] for name in self.KEPT}
        self.first: dict[str, float] = {}
        self.last: dict[str, float] = {}
        self.minima = {name: math.inf for name in self.MINIMA}
        self.maxima = {name: -math.inf for name in self.MAXIMA}
        self.kept_samples = 0
        self.reason = "cycle_done"

    def add(self, t, signals, reversal_times=()) -> None:
        """One block: times [s], the SI signals by name (the reversals are not used)."""
        if not len(t):
            return
        self.t.append(np.array(t, float))
        for name in self.KEPT:
            self.kept[name].append(np.array(signals[name], float))
        if not self.first:
            self.first = {name: float(values[0]) for name, values in signals.items()}
        self.last = {name: float(values[-1]) for name, values in signals.items()}
        for name in self.MINIMA:
            self.minima[name] = min(self.minima[name], float(np.min(signals[name])))
        for name in self.MAXIMA:
            self.maxima[name] = max(self.maxima[name], float(np.max(signals[name])))
        self.kept_samples = sum(len(a) for a in self.t)

    def _arrays(self, extra=()):
        t = np.concatenate(self.t + [b[0] for b in extra]) if self.t or extra else np.empty(0)
        kept = {name: np.concatenate(self.kept[name] + [b[1][name] for b in extra]) for name in self.KEPT}
        return t, kept

    def end(self, held=()):
        """The time [s] a drive ends at (the first of a lost trace, an empty and a cold tank), with
        the samples ``held`` (blocks ``(t, signals)`` not yet added) counted, or None; remembers
        the reason."""
        t, kept = self._arrays(held)
        if not len(t):
            return None
        t_end, self.reason = end_of_drive(t, kept, self.pset, self.scenario.repeat == "until-empty")
        return t_end

    def finish(self, result) -> dict[str, Any]:
        """Every metric of :data:`METRICS` by name (None where undefined). ``result`` brings the
        end integrals, the initial state and ``run_info`` (``segments`` driven, ``stopped``)."""
        from alpc.model.vehicle_derived import equivalent_mass
        from alpc.model.vehicle_system import road_load_python

        pset, scenario, info = self.pset, self.scenario, result.run_info
        base = scenario.loaded_cycle
        t, kept = self._arrays()
        v, v_ref = kept["vehicle_speed"], kept["reference_speed"]
        if info.get("stopped") is not None:  # the drive ended where it was cut (its samples end there too)
            reason, cycles = self.reason, float(info["stopped"] / base.duration)
        else:
            reason, cycles = "cycle_done", float(info["segments"])
        distance = self.last["distance"] / 1e3
        m0, T0 = result.initial_state["tank_air_mass"], result.initial_state["tank_temperature"]
        m1, T1 = self.last["tank_air_mass"], self.last["tank_temperature"]
        acc = energy_accounts(result.quadratures, pset, (m0, T0), (m1, T1),
                              (self.first["vehicle_speed"], self.last["vehicle_speed"]))
        per_km = (lambda joules: joules / 3600.0 / distance) if distance > 0 else (lambda joules: math.nan)
        air_used = m0 - m1
        range_run = scenario.repeat == "until-empty"
        out: dict[str, Any] = {
            "cycle": f"{base.name} until-empty" if range_run else f"{base.name} x{scenario.repeat}",
            "end_reason": reason,
            "distance_driven": distance,
            "duration": float(t[-1] - t[0]),
            "cycles_completed": cycles,
            "range": distance if range_run else None,
            "tank_initial_air_mass": m0,
            "air_mass_used": air_used,
            "air_mass_per_distance": air_used * 1e3 / distance if distance > 0 else None,
            "tank_pressure_end_gauge": (self.last["tank_pressure_abs"] - pset["ambient.pressure"]) / 1e6,
            **{f"{name}_max": value / 1e6 for name, value in self.maxima.items()},
            **{f"{name}_min": value for name, value in self.minima.items()},
        }
        out.update({name: value / 1e3 for name, value in acc["stages"].items()})
        out.update({f"{name}_loss": value / 1e3 for name, value in acc["losses"].items()})
        out.update({f"{name}_loss_per_distance": per_km(value) for name, value in acc["losses"].items()})
        out.update(acc["efficiencies"])
        out["wheel_balance_error"] = acc["wheel_balance_error"]
        out["tank_exergy_per_distance"] = per_km(acc["stages"]["tank_exergy_used"])
        out["wheel_work_per_distance"] = per_km(acc["stages"]["wheel_work"])
        stages = acc["stages"]
        braking = stages["regenerated_energy"] + stages["brake_work"]
        out["regenerated_energy_per_braking_energy"] = stages["regenerated_energy"] / braking if braking > 0 else None
        plug = refill_plug_energy(air_used, pset)
        out["refill_plug_energy"] = plug / 3.6e6
        out["plug_energy_per_distance"] = per_km(plug) if distance > 0 else None
        out["electric_car_plug_energy_per_distance"] = per_km(electric_plug_energy(stages, pset)) if distance > 0 \
            else None
        out["time_outside_band"] = time_outside_band(t, v, v_ref)
        out["trace_lost_time"] = trace_lost_time(t, v, v_ref)
        grade = kept["road_grade"] - pset["vehicle.grade"]  # the cycle's part (road_load_python adds vehicle.grade)
        ratings = j2951_ratings(t, v, v_ref, equivalent_mass(pset), lambda s: road_load_python(s, pset, grade))
        out.update(rmsse=ratings["rmsse"], energy_rating=ratings["energy_rating"],
                   distance_rating=ratings["distance_rating"], inertial_work_rating=ratings["inertial_work_rating"])
        return out
