"""From a validated parameter set to SI quantities the equations use, and the packed vector.

The derivations follow docs/theory/nomenclature.md#derived-quantities (area ratio, dead volumes, stop
stiffness); keeping them here, once, is what lets the CLI, the summary and the compiled model
agree.
"""
from __future__ import annotations

import math

import numpy as np

from alpc.model import layout
from alpc.parameters import auto
from alpc.parameters.geometry import bore_areas, effective_areas


def derived_quantities(pset) -> dict[str, float]:
    """Areas, volumes and constants derived from ``pset`` [SI]."""
    A_p, A_h = bore_areas(pset.values)
    areas = effective_areas(pset.values)
    gravity = {"horizontal": 0.0, "vertical_down": 1.0, "vertical_up": -1.0}[pset["convertor.orientation"]]
    D_p = math.sqrt(4.0 * A_p / math.pi)
    V_p0 = auto.resolve(pset.values, "convertor.air_dead_volume")
    V_h0 = auto.resolve(pset.values, "convertor.oil_dead_volume")
    d_or = pset["hydraulics.orifice_diameter"]  # the orifice size: a diameter, or a radius if orifice_size_is says so
    A_or = math.pi * d_or ** 2 / 4.0 if pset["hydraulics.orifice_size_is"] == "diameter" else math.pi * d_or ** 2
    k_hs = auto.resolve(pset.values, "accumulator.stop_stiffness")
    kappa, R = pset["gas.heat_capacity_ratio"], pset["gas.gas_constant"]
    p_atm = pset["ambient.pressure"]
    D_m = pset["motor.displacement"] / (2.0 * math.pi)
    static_friction = pset["friction.static"]
    return dict(
        **areas, F_g=gravity * 9.80665 * pset["convertor.piston_mass"],
        A_p=A_p, A_h=A_h, D_p=D_p, V_p0=V_p0, V_h0=V_h0, A_or=A_or,
        A_s=math.pi * pset["hydraulics.suction_port_diameter"] ** 2 / 4.0,
        k_hs=k_hs, c_v=R / (kappa - 1.0), c_p=kappa * R / (kappa - 1.0), D_m=D_m,
        p_s=p_atm + pset["supply.pressure"],
        # docs/theory/numerics.md#analytic-checks item 1: static intensification less static friction [Pa gauge], stroke to +x
        stall_pressure=(pset["supply.pressure"] * areas["A_p1"] - static_friction) / (2.0 * areas["A_h2"]),
        oil_per_stroke=(areas["A_h1"] + areas["A_h2"]) * pset["convertor.stroke"],
        breakout_pressure=(pset["motor.breakout_torque"] + pset["load.external_torque"]) / D_m,
    )


def pack(pset) -> np.ndarray:
    """The flat float vector the compiled model reads (layout.PARAMETERS), modes initialised to
    direction +1 (supply -> chamber 1) with no switch pending."""
    d = derived_quantities(pset)
    v = dict(
        p_atm=pset["ambient.pressure"], T_a=pset["ambient.temperature"], T_s=pset["supply.temperature"],
        p_s=d["p_s"], R=pset["gas.gas_constant"], kappa=pset["gas.heat_capacity_ratio"],
        c_v=d["c_v"], c_p=d["c_p"],
        S_sup=pset["valve.effective_area_supply"], S_exh=pset["valve.effective_area_exhaust"],
        r_lam=pset["valve.laminar_pressure_ratio"], t_d=pset["valve.dead_time"],
        tau_v=pset["valve.transition_time"], delta_sw=pset["valve.switch_margin"],
        A_p=d["A_p"], A_h=d["A_h"], D_p=d["D_p"], L=pset["convertor.stroke"],
        A_p1=d["A_p1"], A_p2=d["A_p2"], A_h1=d["A_h1"], A_h2=d["A_h2"], F_g=d["F_g"],
        reg_on=1.0 if pset["supply.regulator"] == "dynamic" else 0.0, S_reg=pset["supply.regulator_area"],
        V_sup=pset["supply.line_volume"],
        M_p=pset["convertor.piston_mass"], V_p0=d["V_p0"], V_h0=d["V_h0"],
        h=pset["convertor.heat_transfer_coefficient"],
        paper_energy=1.0 if pset["convertor.energy_form"] == "paper" else 0.0,
        F_s=pset["friction.static"], F_c=pset["friction.coulomb"], C_visc=pset["friction.viscous"],
        v_s=pset["friction.stribeck_velocity"], v_c=pset["friction.regularisation_velocity"],
        k_st=pset["end_stop.stiffness"], c_st=pset["end_stop.damping"],
        A_or=d["A_or"], A_s=d["A_s"], C_d=pset["hydraulics.orifice_discharge_coefficient"],
        beta=pset["hydraulics.bulk_modulus"], rho=pset["hydraulics.oil_density"],
        p_guard=pset["hydraulics.cavitation_pressure"], beta_floor=pset["hydraulics.bulk_modulus_floor"],
        cav_air=1.0 if pset["hydraulics.cavitation_model"] == "entrained_air" else 0.0,
        alpha_air=pset["hydraulics.entrained_air_fraction"], n_air=pset["hydraulics.air_polytropic_index"],
        p_vap=pset["hydraulics.vapour_pressure"],
        p_cr_d=pset["check_valve.cracking_pressure_delivery"],
        p_cr_s=pset["check_valve.cracking_pressure_suction"],
        dp_open=pset["check_valve.opening_pressure_band"], dp_lam=pset["check_valve.laminar_pressure"],
        leak_frac=pset["check_valve.leakage_area_fraction"], V_u=pset["line.volume"],
        D_m=d["D_m"], C_im=pset["motor.internal_leakage"], C_em=pset["motor.external_leakage"],
        T_sm=pset["motor.breakout_torque"], T_cm=pset["motor.coulomb_torque"],
        w_s=pset["motor.stribeck_speed"], w_c=pset["motor.regularisation_speed"],
        J=pset["load.inertia"], B=pset["load.damping"], G=pset["load.stiffness"],
        T_L=pset["load.external_torque"],
        acc_on=1.0 if pset["accumulator.enabled"] else 0.0, p_0=pset["accumulator.precharge"],
        V_a0=pset["accumulator.gas_volume"], n_p=pset["accumulator.polytropic_exponent"],
        G_a=pset["accumulator.conductance"], k_hs=d["k_hs"],
        acc_min_frac=pset["accumulator.minimum_gas_fraction"],
        rv_on=1.0 if pset["relief_valve.enabled"] else 0.0, p_rv=pset["relief_valve.cracking_pressure"],
        K_rv=pset["relief_valve.gain"], eps_rv=pset["relief_valve.smoothing_pressure"],
        mk_on=1.0 if pset["line.makeup_valve"] else 0.0,
        A_mk=math.pi * pset["line.makeup_valve_diameter"] ** 2 / 4.0,
        mode_direction=1.0, mode_previous=1.0, mode_switch_time=-1e9, mode_pending=0.0,
        cutoff=pset["valve.cutoff"], w_cut=pset["valve.cutoff_width"],
    )
    return np.array([float(v[name]) for name in layout.PARAMETERS])


def initial_state(pset) -> np.ndarray:
    """Start of every run: piston at x = 0, both air chambers at ambient, oil at tank pressure,
    motor at rest, accumulator empty (docs/theory/line_and_accumulator.md#accumulator, docs/theory/numerics.md#implementation-pitfalls item 6)."""
    y = np.zeros(layout.N_STATES)
    y[layout.P1] = y[layout.P2] = pset["ambient.pressure"]
    y[layout.T1] = y[layout.T2] = pset["ambient.temperature"]
    y[layout.PS] = pset["ambient.pressure"] + pset["supply.pressure"]  # the line is charged at the start
    return y


def input_states(pset) -> dict[int, float]:
    """States an input change sets at once (``{state index: value}``): with the ideal regulator
    the supply line is the set-point itself, so a new supply pressure holds there at once."""
    if pset["supply.regulator"] == "ideal":
        return {layout.PS: pset["ambient.pressure"] + pset["supply.pressure"]}
    return {}
