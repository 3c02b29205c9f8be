"""The one place that fixes array layouts: states, quadratures, the packed parameter vector and
the derived signals. Everything else uses these names; nobody writes ``y[3]`` by hand.

Every entry is declared once, as a :class:`Slot` (states, quadratures, signals) or a name
(parameters), in the order of the arrays. The index constants below each declaration (``X``,
``K_L``, ``Q_SHAFT_WORK``, ``O_OUTPUT_TORQUE``) are written out so that a reader can grep them and
numba folds them into the compiled model; ``tests/unit/test_layout.py`` checks that they equal
the declared order, so neither can drift from the other.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from alpc.parameters.units import LPM_PER_M3S, RPM_PER_RADS

GAUGE = "gauge"        # pressure above the ambient pressure [Pa]
ABSOLUTE = "absolute"  # pressure above vacuum [Pa]

# How a value in an SI unit is shown in tables, CSV headers and plots: (display unit, factor),
# display value = factor * SI value. Pressures add their reference ("MPa abs", "MPa gauge").
DISPLAY = {"m": ("mm", 1e3), "m^3/s": ("L/min", LPM_PER_M3S), "rad/s": ("r/min", RPM_PER_RADS),
           "rad": ("rev", 1.0 / (2.0 * math.pi)), "kg": ("g", 1e3), "kg/s": ("g/s", 1e3), "m^3": ("L", 1e3),
           "Pa": ("MPa", 1e-6), "N*m": ("N m", 1.0), "J": ("kJ", 1e-3)}
REFERENCE_WORD = {GAUGE: "gauge", ABSOLUTE: "abs"}  # as written after a pressure unit


@dataclass(frozen=True)
class Slot:
    """One named entry of a layout.

    ``unit`` is the SI unit of the stored value, ``scale`` its typical magnitude [unit] (it sets
    the absolute tolerance), ``reference`` GAUGE or ABSOLUTE for a pressure (and None for
    anything else), ``symbol`` the name of its index constant where that is not the upper-cased
    name (the states' short names). ``display_unit`` and ``display_factor`` follow from
    :data:`DISPLAY` and the reference, or from ``display`` (unit, factor from SI) where the
    default does not suit the quantity (a car's distance in km, not mm).
    """

    name: str
    unit: str
    scale: float
    description: str
    reference: str | None = None
    symbol: str = ""
    display: tuple[str, float] | None = None
    display_unit: str = field(init=False)
    display_factor: float = field(init=False)

    def __post_init__(self):
        unit, factor = self.display or DISPLAY.get(self.unit, (self.unit, 1.0))
        if self.unit == "Pa":
            if self.reference not in REFERENCE_WORD:
                raise ValueError(f"pressure {self.name} needs reference GAUGE or ABSOLUTE, not {self.reference!r}")
            unit = f"{unit} {REFERENCE_WORD[self.reference]}"
        elif self.reference is not None:
            raise ValueError(f"{self.name} [{self.unit}] is not a pressure and takes no reference")
        object.__setattr__(self, "display_unit", unit)
        object.__setattr__(self, "display_factor", factor)


def _index(slots):
    return {s.name: i for i, s in enumerate(slots)}


# --- continuous states (docs/theory/nomenclature.md#states-and-signals) -----------------------
STATES = (
    Slot("piston_position", "m", 1e-1, "piston-rod position x, 0 at the side-1 end", symbol="X"),
    Slot("piston_velocity", "m/s", 1e-1, "piston velocity u = dx/dt", symbol="U"),
    Slot("air_pressure_1", "Pa", 1e5, "air chamber 1 pressure, absolute", ABSOLUTE, "P1"),
    Slot("air_temperature_1", "K", 3e2, "air chamber 1 temperature", symbol="T1"),
    Slot("air_pressure_2", "Pa", 1e5, "air chamber 2 pressure, absolute", ABSOLUTE, "P2"),
    Slot("air_temperature_2", "K", 3e2, "air chamber 2 temperature", symbol="T2"),
    Slot("oil_pressure_A1", "Pa", 1e6, "oil chamber A1 pressure, gauge", GAUGE, "PA1"),
    Slot("oil_pressure_A2", "Pa", 1e6, "oil chamber A2 pressure, gauge", GAUGE, "PA2"),
    Slot("oil_pressure_B1", "Pa", 1e6, "oil chamber B1 pressure, gauge", GAUGE, "PB1"),
    Slot("oil_pressure_B2", "Pa", 1e6, "oil chamber B2 pressure, gauge", GAUGE, "PB2"),
    Slot("delivery_pressure", "Pa", 1e6, "HP line (motor inlet) pressure, gauge", GAUGE, "PU"),
    Slot("motor_speed", "rad/s", 1e2, "motor and load speed", symbol="W"),
    Slot("motor_angle", "rad", 1e2, "motor angle (acts only through the load spring)", symbol="TH"),
    Slot("accumulator_oil_volume", "m^3", 1e-4, "oil volume in the accumulator", symbol="VACC"),
    Slot("supply_pressure_abs", "Pa", 1e5, "supply line pressure after the regulator, absolute (constant if ideal)",
         ABSOLUTE, "PS"),
)
S = _index(STATES)
N_STATES = len(STATES)
X = 0
U = 1
P1 = 2
T1 = 3
P2 = 4
T2 = 5
PA1 = 6
PA2 = 7
PB1 = 8
PB2 = 9
PU = 10
W = 11
TH = 12
VACC = 13
PS = 14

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
    Slot("shaft_work", "J", 1e4, "work delivered to the load: (D_m p_u - T_fm) omega"),
    Slot("supply_air_exergy", "J", 1e4, "q_regulator R T_a ln(p_set/p_atm) integrated (isothermal air energy)"),
    Slot("swept_oil_volume", "m^3", 1e-3, "sum over chambers of -dV_j/dt where positive (displacement)"),
)
Q = _index(QUADRATURES)
N_QUAD = len(QUADRATURES)
Q_SUPPLIED_AIR_MASS = 0
Q_REGULATOR_AIR_MASS = 1
Q_EXHAUSTED_AIR_MASS = 2
Q_NET_AIR_MASS_IN_1 = 3
Q_NET_AIR_MASS_IN_2 = 4
Q_NET_ENERGY_IN_1 = 5
Q_NET_ENERGY_IN_2 = 6
Q_HEAT_TO_AIR_1 = 7
Q_HEAT_TO_AIR_2 = 8
Q_DELIVERED_OIL_VOLUME = 9
Q_SUCKED_OIL_VOLUME = 10
Q_MOTOR_OIL_VOLUME = 11
Q_MOTOR_LEAKAGE_VOLUME = 12
Q_RELIEF_OIL_VOLUME = 13
Q_MAKEUP_OIL_VOLUME = 14
Q_HYDRAULIC_WORK = 15
Q_SHAFT_WORK = 16
Q_SUPPLY_AIR_EXERGY = 17
Q_SWEPT_OIL_VOLUME = 18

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
    Slot("accumulator_gas_pressure", "Pa", 1e6, "accumulator gas pressure, gauge", GAUGE),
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
O_AIR_MASS_1 = 0
O_AIR_MASS_2 = 1
O_SUPPLY_MASS_FLOW = 2
O_EXHAUST_MASS_FLOW = 3
O_AIR_MASS_FLOW_1 = 4
O_AIR_MASS_FLOW_2 = 5
O_SUCTION_FLOW_A1 = 6
O_SUCTION_FLOW_A2 = 7
O_SUCTION_FLOW_B1 = 8
O_SUCTION_FLOW_B2 = 9
O_DELIVERY_FLOW_A1 = 10
O_DELIVERY_FLOW_A2 = 11
O_DELIVERY_FLOW_B1 = 12
O_DELIVERY_FLOW_B2 = 13
O_DELIVERY_FLOW = 14
O_RELIEF_FLOW = 15
O_MAKEUP_FLOW = 16
O_ACCUMULATOR_FLOW = 17
O_ACCUMULATOR_GAS_PRESSURE = 18
O_MOTOR_FLOW = 19
O_MOTOR_LEAKAGE_FLOW = 20
O_OUTPUT_TORQUE = 21
O_SHAFT_TORQUE = 22
O_FRICTION_FORCE = 23
O_END_STOP_FORCE = 24
O_SUPPLY_AIR_POWER = 25
O_HEAT_FLOW_1 = 26
O_HEAT_FLOW_2 = 27
O_NET_ENERGY_FLOW_1 = 28
O_NET_ENERGY_FLOW_2 = 29
O_SWEPT_FLOW = 30

# --- the packed parameter vector (SI) ------------------------------------------------------
PARAMETERS = (
    "p_atm", "T_a", "T_s", "p_s", "R", "kappa", "c_v", "c_p",
    "S_sup", "S_exh", "r_lam", "t_d", "tau_v", "delta_sw",
    "A_p", "A_h", "D_p", "L", "M_p", "V_p0", "V_h0", "h", "paper_energy",
    "A_p1", "A_p2", "A_h1", "A_h2", "F_g", "reg_on", "S_reg", "V_sup",
    "F_s", "F_c", "C_visc", "v_s", "v_c", "k_st", "c_st",
    "A_or", "A_s", "C_d", "beta", "rho", "p_guard", "beta_floor",
    "cav_air", "alpha_air", "n_air", "p_vap",  # entrained-air cavitation model (hydraulic_chamber.md)
    "p_cr_d", "p_cr_s", "dp_open", "dp_lam", "leak_frac", "V_u",
    "D_m", "C_im", "C_em", "T_sm", "T_cm", "w_s", "w_c",
    "J", "B", "G", "T_L",
    "acc_on", "p_0", "V_a0", "n_p", "G_a", "k_hs", "acc_min_frac",
    "rv_on", "p_rv", "K_rv", "eps_rv", "mk_on", "A_mk",
    # mode slots: written by the solver at events, read by the model
    "mode_direction", "mode_previous", "mode_switch_time", "mode_pending",
    "cutoff", "w_cut",  # the supply cut-off (directional_valve.md#expansion-the-supply-cut-off)
)
PI = {name: i for i, name in enumerate(PARAMETERS)}
N_PARAMS = len(PARAMETERS)
K_P_ATM = 0
K_T_A = 1
K_T_S = 2
K_P_S = 3
K_R = 4
K_KAPPA = 5
K_C_V = 6
K_C_P = 7
K_S_SUP = 8
K_S_EXH = 9
K_R_LAM = 10
K_T_D = 11
K_TAU_V = 12
K_DELTA_SW = 13
K_A_P = 14
K_A_H = 15
K_D_P = 16
K_L = 17
K_M_P = 18
K_V_P0 = 19
K_V_H0 = 20
K_H = 21
K_PAPER_ENERGY = 22
K_A_P1 = 23
K_A_P2 = 24
K_A_H1 = 25
K_A_H2 = 26
K_F_G = 27
K_REG_ON = 28
K_S_REG = 29
K_V_SUP = 30
K_F_S = 31
K_F_C = 32
K_C_VISC = 33
K_V_S = 34
K_V_C = 35
K_K_ST = 36
K_C_ST = 37
K_A_OR = 38
K_A_S = 39
K_C_D = 40
K_BETA = 41
K_RHO = 42
K_P_GUARD = 43
K_BETA_FLOOR = 44
K_CAV_AIR = 45
K_ALPHA_AIR = 46
K_N_AIR = 47
K_P_VAP = 48
K_P_CR_D = 49
K_P_CR_S = 50
K_DP_OPEN = 51
K_DP_LAM = 52
K_LEAK_FRAC = 53
K_V_U = 54
K_D_M = 55
K_C_IM = 56
K_C_EM = 57
K_T_SM = 58
K_T_CM = 59
K_W_S = 60
K_W_C = 61
K_J = 62
K_B = 63
K_G = 64
K_T_L = 65
K_ACC_ON = 66
K_P_0 = 67
K_V_A0 = 68
K_N_P = 69
K_G_A = 70
K_K_HS = 71
K_ACC_MIN_FRAC = 72
K_RV_ON = 73
K_P_RV = 74
K_K_RV = 75
K_EPS_RV = 76
K_MK_ON = 77
K_A_MK = 78
K_MODE_DIRECTION = 79
K_MODE_PREVIOUS = 80
K_MODE_SWITCH_TIME = 81
K_MODE_PENDING = 82
K_CUTOFF = 83
K_W_CUT = 84

# every named slot of the result (states and signals; quadratures have names of their own)
SLOTS = {s.name: s for s in STATES + SIGNALS}

#: the valve's four mode slots (direction, previous direction, switch time, reversal pending),
#: in this order in every model's buffer, written by the solver at events and read by the model
MODE_SLOTS = ("mode_direction", "mode_previous", "mode_switch_time", "mode_pending")


@dataclass(frozen=True)
class Layout:
    """The arrays of one compiled model, declared once: its continuous ``states``, its running
    integrals (``quadratures``, integrated after the states), its derived ``signals`` and the
    names of its packed parameters (the head of the buffer CVODE passes to the callbacks).
    ``modes`` is the buffer index of the first valve mode slot (:data:`MODE_SLOTS`, four in a
    row) and ``dead_time`` that of the valve's dead time [s]: the solver's event loop needs only
    these (and ``held_valve`` for its messages). A composed model appends to a base model's arrays, so the base's indices hold in it."""

    states: tuple
    quadratures: tuple
    signals: tuple
    parameters: tuple
    modes: int
    dead_time: int
    #: buffer index of a number > 0 when the model's valve is held (the car with the mean-value
    #: convertor: no reversals), so that a solver message names that and not a valve mode
    held_valve: int | None = None

    @property
    def slots(self) -> dict:
        """Every named slot: states, quadratures and signals, by name."""
        return {s.name: s for s in self.states + self.quadratures + self.signals}


CONVERTOR = Layout(STATES, QUADRATURES, SIGNALS, PARAMETERS, modes=K_MODE_DIRECTION, dead_time=K_T_D)
assert PARAMETERS[K_MODE_DIRECTION:K_MODE_DIRECTION + 4] == tuple(MODE_SLOTS)
