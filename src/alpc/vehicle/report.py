"""The drive report (Markdown and one self-contained HTML page) from the summary and figures."""
from __future__ import annotations

from alpc.io.report import fmt

CHAIN_ROWS = (("tank exergy used (isothermal, removed air)", "tank_exergy_used_kJ"),
              ("tank exergy change (closed tank, incl. cooling)", "tank_exergy_change_kJ"),
              ("supply line, after the regulator", "supply_exergy_kJ"),
              ("air into the convertor", "convertor_air_exergy_kJ"),
              ("hydraulic work at the motor", "hydraulic_work_kJ"),
              ("motor shaft work", "shaft_work_kJ"),
              ("wheel work (traction)", "wheel_work_kJ"),
              ("brake work", "brake_work_kJ"),
              ("road-load work", "road_load_work_kJ"))


def drive_report_blocks(summary: dict, figures: dict) -> list:
    s = summary
    distance = s["distance_km"]
    title = f"Drive of '{s['parameter_set']}' on {s['cycle']}"
    headline = (f"{distance:.3g} km in {s['duration_s']:.0f} s ({s['cycles_completed']:.3g} cycles), "
                f"end: {s['end_reason']}; air used {s['air_used_kg']:.3g} kg of {s['tank_initial_air_kg']:.3g} kg "
                f"({fmt(s['air_per_km_g'])} g/km), tank at {s['tank_pressure_end_MPa']:.3g} MPa gauge at the end.")
    blocks = [("h1", title), ("p", headline)]
    if s.get("range_km") is not None:
        blocks.append(("p", f"Range: {s['range_km']:.3g} km ({s['end_reason']}). {s['Wh_per_km']:.4g} Wh/km of tank "
                            f"exergy against {s['wheel_Wh_per_km']:.4g} Wh/km at the wheels."))
    per_km = (lambda kJ: kJ / 3.6 / distance) if distance > 0 else (lambda kJ: float("nan"))
    blocks += [("h2", "Energy chain"), ("table", ["stage", "kJ", "Wh/km"],
                                           [[name, s[key], per_km(s[key])] for name, key in CHAIN_ROWS])]
    losses = sorted(s["losses_kJ"].items(), key=lambda kv: -kv[1])
    blocks += [("p", "Losses between stages, largest first:"),
               ("table", ["loss", "kJ", "Wh/km"], [[k.replace("_", " "), v, per_km(v)] for k, v in losses]),
               ("table", ["efficiency", "value"], [[k.replace("_", " "), v] for k, v in s["efficiencies"].items()])]
    blocks += [("h2", "Trace following (SAE J2951)"),
               ("table", ["metric", "value"], [[k, s[k]] for k in ("rmsse_kmh", "time_outside_band_s",
                                                                   "energy_rating_pct", "distance_rating_pct",
                                                                   "inertial_work_rating_pct")])]
    captions = {"speed.png": "speed against the cycle with the tolerance band",
                "tank.png": "tank pressure and temperature against distance",
                "pressures.png": "supply and delivery pressures and the driver's command",
                "energy_chain.png": "the energy chain from tank exergy to wheel work"}
    blocks.append(("h2", "Figures"))
    for name, png in figures.items():
        blocks.append(("img", name, captions.get(name, name), png))
    return blocks
