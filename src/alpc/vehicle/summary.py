"""The summary of a drive (``summary.json``): distance, air, energy accounts, trace metrics."""
from __future__ import annotations

from alpc.vehicle.energy import energy_accounts
from alpc.vehicle.trace import j2951_ratings, time_outside_band


def drive_summary(result, end_reason: str = "cycle_done", cycles_completed: float | None = None,
                  range_run: bool = False) -> dict:
    """One flat dict of the issue's keys (units in the names) plus the loss chain."""
    from alpc.model.vehicle_derived import equivalent_mass
    from alpc.version import __version__

    pset = result.parameters
    t, v, v_ref = result.t, result["vehicle_speed"], result["reference_speed"]
    distance_km = float(result["distance"][-1]) / 1e3
    m0 = result.initial_state["tank_air_mass"]
    air_used = m0 - float(result["tank_air_mass"][-1])
    acc = energy_accounts(result)
    kJ = {f"{k}_kJ": val / 1e3 for k, val in acc["stages"].items()}
    per_km = (lambda joules: joules / 3600.0 / distance_km) if distance_km > 0 else (lambda joules: float("nan"))
    from alpc.model.vehicle_system import road_load_python

    summary = {
        "cycle": result.cycle.name,
        "distance_km": distance_km,
        "duration_s": float(t[-1] - t[0]),
        "cycles_completed": cycles_completed if cycles_completed is not None else 1,
        "end_reason": end_reason,
        "range_km": distance_km if range_run else None,
        "tank_initial_air_kg": m0,
        "air_used_kg": air_used,
        "air_per_km_g": air_used * 1e3 / distance_km if distance_km > 0 else None,
        "tank_pressure_end_MPa": (float(result["tank_pressure"][-1]) - pset["ambient.pressure"]) / 1e6,
        "tank_temperature_min_K": float(result["tank_temperature"].min()),
        **kJ,
        "losses_kJ": {k: val / 1e3 for k, val in acc["losses"].items()},
        "losses_Wh_per_km": {k: per_km(val) for k, val in acc["losses"].items()},
        "efficiencies": acc["efficiencies"],
        "wheel_balance_error": acc["wheel_balance_error"],
        "Wh_per_km": per_km(acc["stages"]["tank_exergy_used"]),
        "wheel_Wh_per_km": per_km(acc["stages"]["wheel_work"]),
        "time_outside_band_s": time_outside_band(t, v, v_ref),
        **j2951_ratings(t, v, v_ref, equivalent_mass(pset), lambda s: road_load_python(s, pset)),
        "solver": {k: result.statistics.get(k) for k in ("steps", "rhs_evaluations", "reversals", "wall_time_s")},
        "parameter_set": pset.name,
        "parameters": pset.to_dict(),
        "auto_parameters": pset.auto_values(),  # what the "auto" entries came to, with units
        "alpc_version": __version__,
    }
    return summary
