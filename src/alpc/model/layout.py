"""The one place that fixes array layouts: states, quadratures, the packed parameter vector and
the derived signals. Everything else uses these names; nobody writes ``y[3]`` by hand.

Indices are module-level integer constants so numba folds them into the compiled model.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Slot:
    """One named entry of a layout: its SI unit and a magnitude scale (for tolerances)."""

    name: str
    unit: str
    scale: float
    description: str


def _index(slots):
    return {s.name: i for i, s in enumerate(slots)}


# --- continuous states (docs/theory/nomenclature.md#states-and-signals) -----------------------
STATES = (
    Slot("piston_position", "m", 1e-1, "piston-rod position x, 0 at the side-1 end"),
    Slot("piston_velocity", "m/s", 1e-1, "piston velocity u = dx/dt"),
    Slot("air_pressure_1", "Pa", 1e5, "air chamber 1 pressure, absolute"),
    Slot("air_temperature_1", "K", 3e2, "air chamber 1 temperature"),
    Slot("air_pressure_2", "Pa", 1e5, "air chamber 2 pressure, absolute"),
    Slot("air_temperature_2", "K", 3e2, "air chamber 2 temperature"),
    Slot("oil_pressure_A1", "Pa", 1e6, "oil chamber A1 pressure, gauge"),
    Slot("oil_pressure_A2", "Pa", 1e6, "oil chamber A2 pressure, gauge"),
    Slot("oil_pressure_B1", "Pa", 1e6, "oil chamber B1 pressure, gauge"),
    Slot("oil_pressure_B2", "Pa", 1e6, "oil chamber B2 pressure, gauge"),
    Slot("delivery_pressure", "Pa", 1e6, "HP line (motor inlet) pressure, gauge"),
    Slot("motor_speed", "rad/s", 1e2, "motor and load speed"),
    Slot("motor_angle", "rad", 1e2, "motor angle (acts only through the load spring)"),
    Slot("accumulator_oil_volume", "m^3", 1e-4, "oil volume in the accumulator"),
    Slot("supply_pressure", "Pa", 1e5, "supply line pressure after the regulator, absolute (constant if ideal)"),
)
S = _index(STATES)
X, U, P1, T1, P2, T2, PA1, PA2, PB1, PB2, PU, W, TH, VACC, PS = range(len(STATES))
N_STATES = len(STATES)

# --- quadratures: running integrals for balances and efficiency --------------------------------
QUADRATURES = (
    Slot("supplied_air_mass", "kg", 1e-1, "air mass through the valve's supply paths into the chambers"),
    Slot("regulator_air_mass", "kg", 1e-1, "air mass through the regulator (= supplied_air_mass if ideal)"),
    Slot("exhausted_air_mass", "kg", 1e-1, "air mass sent to the exhaust (net of backflow)"),
    Slot("net_air_mass_in_1", "kg", 1e-1, "net air mass into chamber 1"),
    Slot("net_air_mass_in_2", "kg", 1e-1, "net air mass into chamber 2"),
    Slot("net_energy_in_1", "J", 1e4, "enthalpy in - enthalpy out + heat - p dV work, chamber 1"),
    Slot("net_energy_in_2", "J", 1e4, "same for chamber 2"),
    Slot("heat_to_air_1", "J", 1e4, "heat from the wall into chamber 1"),
    Slot("heat_to_air_2", "J", 1e4, "heat from the wall into chamber 2"),
    Slot("delivered_oil_volume", "m^3", 1e-3, "oil through the four delivery valves into the HP line"),
    Slot("sucked_oil_volume", "m^3", 1e-3, "oil through the four suction valves"),
    Slot("motor_oil_volume", "m^3", 1e-3, "oil through the motor including leakage"),
    Slot("motor_leakage_volume", "m^3", 1e-3, "motor internal plus external leakage"),
    Slot("relief_oil_volume", "m^3", 1e-3, "oil through the relief valve"),
    Slot("makeup_oil_volume", "m^3", 1e-3, "oil through the make-up valve from the tank into the line"),
    Slot("hydraulic_work", "J", 1e4, "D_m p_u omega integrated: work of the oil on the motor"),
    Slot("load_work", "J", 1e4, "work delivered to the load: (D_m p_u - T_fm) omega"),
    Slot("supply_air_exergy", "J", 1e4, "q_regulator R T_a ln(p_set/p_atm) integrated (isothermal air energy)"),
    Slot("swept_oil_volume", "m^3", 1e-3, "sum over chambers of -dV_j/dt where positive (displacement)"),
)
Q = _index(QUADRATURES)
N_QUAD = len(QUADRATURES)

# --- derived signals written by the model at every evaluation --------------------------------
SIGNALS = (
    Slot("air_mass_1", "kg", 1e-2, "air mass in chamber 1"),
    Slot("air_mass_2", "kg", 1e-2, "air mass in chamber 2"),
    Slot("supply_mass_flow", "kg/s", 1e-2, "air mass flow from the supply (both paths)"),
    Slot("exhaust_mass_flow", "kg/s", 1e-2, "air mass flow to the exhaust (both paths)"),
    Slot("air_mass_flow_1", "kg/s", 1e-2, "net air mass flow into chamber 1"),
    Slot("air_mass_flow_2", "kg/s", 1e-2, "net air mass flow into chamber 2"),
    Slot("suction_flow_A1", "m^3/s", 1e-4, "suction check-valve flow into A1"),
    Slot("suction_flow_A2", "m^3/s", 1e-4, "suction check-valve flow into A2"),
    Slot("suction_flow_B1", "m^3/s", 1e-4, "suction check-valve flow into B1"),
    Slot("suction_flow_B2", "m^3/s", 1e-4, "suction check-valve flow into B2"),
    Slot("delivery_flow_A1", "m^3/s", 1e-4, "delivery check-valve + orifice flow out of A1"),
    Slot("delivery_flow_A2", "m^3/s", 1e-4, "delivery check-valve + orifice flow out of A2"),
    Slot("delivery_flow_B1", "m^3/s", 1e-4, "delivery check-valve + orifice flow out of B1"),
    Slot("delivery_flow_B2", "m^3/s", 1e-4, "delivery check-valve + orifice flow out of B2"),
    Slot("delivery_flow", "m^3/s", 1e-4, "total convertor delivery into the HP line"),
    Slot("relief_flow", "m^3/s", 1e-4, "relief valve flow to tank"),
    Slot("makeup_flow", "m^3/s", 1e-4, "make-up (anti-cavitation) valve flow from the tank into the line"),
    Slot("accumulator_flow", "m^3/s", 1e-4, "flow into the accumulator"),
    Slot("accumulator_gas_pressure", "Pa", 1e6, "accumulator gas pressure, gauge"),
    Slot("motor_flow", "m^3/s", 1e-4, "flow through the motor including leakage"),
    Slot("motor_leakage_flow", "m^3/s", 1e-4, "motor internal plus external leakage"),
    Slot("output_torque", "N*m", 1.0, "hydraulic torque D_m p_u on the shaft"),
    Slot("shaft_torque", "N*m", 1.0, "torque after motor friction, D_m p_u - T_fm"),
    Slot("friction_force", "N", 1e2, "piston friction force"),
    Slot("end_stop_force", "N", 1e3, "end-stop force on the piston"),
    Slot("supply_air_power", "W", 1e3, "isothermal exergy rate of the supplied air"),
    Slot("heat_flow_1", "W", 1e2, "wall heat flow into chamber 1"),
    Slot("heat_flow_2", "W", 1e2, "wall heat flow into chamber 2"),
    Slot("net_energy_flow_1", "W", 1e3, "enthalpy + heat - p dV/dt into chamber 1"),
    Slot("net_energy_flow_2", "W", 1e3, "enthalpy + heat - p dV/dt into chamber 2"),
    Slot("swept_flow", "m^3/s", 1e-4, "oil displaced by the plungers"),
)
O = _index(SIGNALS)
N_SIGNALS = len(SIGNALS)

# --- the packed parameter vector (SI) ------------------------------------------------------
PARAMETERS = (
    "p_atm", "T_a", "T_s", "p_s", "R", "kappa", "c_v", "c_p",
    "S_sup", "S_exh", "r_lam", "t_d", "tau_v", "delta_sw",
    "A_p", "A_h", "D_p", "L", "M_p", "V_p0", "V_h0", "h", "paper_energy",
    "A_p1", "A_p2", "A_h1", "A_h2", "F_g", "reg_on", "S_reg", "V_sup",
    "F_s", "F_c", "C_visc", "v_s", "v_c", "k_st", "c_st",
    "A_R", "A_s", "C_d", "beta", "rho", "p_guard", "beta_floor",
    "cav_air", "alpha_air", "n_air", "p_vap",  # entrained-air cavitation model (hydraulic_chamber.md)
    "p_cr_d", "p_cr_s", "dp_open", "dp_lam", "leak_frac", "V_u",
    "D_m", "C_im", "C_em", "T_sm", "T_cm", "w_s", "w_c",
    "J", "B", "G", "T_L",
    "acc_on", "p_0", "V_a0", "n_p", "G_a", "k_hs", "acc_min_frac",
    "rv_on", "p_rv", "K_rv", "eps_rv", "mk_on", "A_mk",
    # mode slots: written by the solver at events, read by the model
    "mode_direction", "mode_previous", "mode_switch_time", "mode_pending",
)
PI = {name: i for i, name in enumerate(PARAMETERS)}
N_PARAMS = len(PARAMETERS)
_K = {f"K_{name.upper()}": i for name, i in PI.items()}
assert len(_K) == N_PARAMS, "parameter names must stay distinct when upper-cased"
globals().update(_K)
globals().update({f"Q_{s.name.upper()}": i for i, s in enumerate(QUADRATURES)})
globals().update({f"O_{s.name.upper()}": i for i, s in enumerate(SIGNALS)})
