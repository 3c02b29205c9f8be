"""The car's report (Markdown and one self-contained HTML page) from a drive's summary and figures
(the car's declaration names it; ``alpc drive --report`` and range runs write it)."""
from __future__ import annotations

from alpc.analysis.energy import LOSSES
from alpc.io.report import fmt

EFFICIENCIES = tuple(f"{b}_per_{a}" for _, a, b in LOSSES) + ("wheel_work_per_tank_exergy_used",)

CHAIN_ROWS = (("tank exergy used (isothermal, removed air)", "tank_exergy_used"),
              ("tank exergy change (closed tank, incl. cooling)", "tank_exergy_change"),
              ("supply line, after the regulator", "supply_air_exergy"),
              ("air into the convertor", "convertor_air_exergy"),
              ("hydraulic work at the motor", "hydraulic_work"),
              ("motor shaft work", "motoring_shaft_work"),
              ("wheel work (traction)", "wheel_work"),
              ("brake work (friction brakes)", "brake_work"),
              ("regenerated: pumped into the accumulator when braking", "regenerated_energy"),
              ("regenerated: given back to the motor", "regenerated_energy_used"),
              ("road-load work", "road_load_work"),
              ("heat exchanger: heat from the ambient air (not exergy)", "heat_exchanger_heat"))


def drive_report_blocks(summary: dict, figures: dict) -> list:
    s = summary
    distance = s["distance_driven"]
    title = f"Drive of '{s['parameter_set']}' on {s['cycle']}"
    headline = (f"{distance:.3g} km in {s['duration']:.0f} s ({s['cycles_completed']:.3g} cycles driven), "
                f"end: {s['end_reason']}; air used {s['air_mass_used']:.3g} kg of {s['tank_initial_air_mass']:.3g} kg "
                f"({fmt(s['air_mass_per_distance'])} g/km), tank at {s['tank_pressure_end_gauge']:.3g} MPa gauge at "
                f"the end.")
    blocks = [("h1", title), ("p", headline)]
    if s.get("range") is not None:
        blocks.append(("p", f"Range: {s['range']:.3g} km ({s['end_reason']}). {s['tank_exergy_per_distance']:.4g} "
                            f"Wh/km of tank exergy against {s['wheel_work_per_distance']:.4g} Wh/km at the wheels."))
    per_km = (lambda kJ: kJ / 3.6 / distance) if distance > 0 else (lambda kJ: float("nan"))
    blocks += [("h2", "Energy chain"), ("table", ["stage", "kJ", "Wh/km"],
                                           [[name, s[key], per_km(s[key])] for name, key in CHAIN_ROWS])]
    losses = sorted(((name, s[f"{name}_loss"]) for name, _, _ in LOSSES), key=lambda kv: -kv[1])
    blocks += [("p", "Losses between stages, largest first:"),
               ("table", ["loss", "kJ", "Wh/km"], [[k.replace("_", " "), v, per_km(v)] for k, v in losses]),
               ("table", ["efficiency", "value"], [[k.replace("_", " "), s[k]] for k in EFFICIENCIES])]
    blocks += _plug_blocks(s)
    blocks += [("h2", "Trace following (SAE J2951)"),
               ("table", ["metric", "value"], [[f"{k} [{s['units'][k]}]", s[k]] for k in (
                   "rmsse", "time_outside_band", "energy_rating", "distance_rating", "inertial_work_rating")])]
    captions = {"speed.png": "speed against the cycle with the tolerance band",
                "tank.png": "tank pressure and the gas, wall and supplied air temperatures against distance",
                "pressures.png": "supply and delivery pressures and the driver's command",
                "energy_chain.png": "the energy chain from tank exergy to wheel work",
                "motor_map.png": "the motor's efficiency over speed and pressure, with the drive's motoring points"}
    blocks.append(("h2", "Figures"))
    for name, png in figures.items():
        blocks.append(("img", name, captions.get(name, name), png))
    return blocks


def _plug_blocks(s: dict) -> list:
    """The energy at the plug per 100 km: refilling the air used (intercooled compression), beside
    the same car as a battery-electric one on the same drive (docs/vehicle_validation.md)."""
    air, ev = s.get("plug_energy_per_distance"), s.get("electric_car_plug_energy_per_distance")
    if air is None or ev is None:
        return []
    return [("h2", "Energy at the plug"),
            ("p", f"Refilling the {s['air_mass_used']:.3g} kg of air used takes {s['refill_plug_energy']:.3g} kWh at the "
                  f"plug (intercooled compression, refuelling.*): {air / 10:.3g} kWh per 100 km. The same car as a "
                  f"battery-electric one (electric.*) on the same drive: {ev / 10:.3g} kWh per 100 km, "
                  f"{air / ev if ev > 0 else float('nan'):.3g} times less."),
            ("table", ["", "kWh/100 km"], [["compressed air, refilled at the plug", air / 10],
                                           ["battery-electric, charged at the plug", ev / 10]])]
