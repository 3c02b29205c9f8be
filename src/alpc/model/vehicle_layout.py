"""The composed model's layout (docs/theory/vehicle.md#states): the convertor's states, quadratures,
parameters and signals first, unchanged (``layout``), then the car's own entries after them, so the
convertor's ``evaluate`` works on its slice of every array and nobody renumbers it.

Integrated vector: [convertor states | car states | convertor quadratures | car quadratures].
Buffer (CVODE user data): [convertor parameters | car parameters | convertor signals | car signals |
cycle time samples | cycle speed samples | cycle acceleration samples | cycle grade samples |
the mean-value convertor's map (K_N_MAP numbers; none for the detailed convertor)].
"""
from __future__ import annotations

from alpc.model import layout as L
from alpc.model.layout import ABSOLUTE, GAUGE, Slot

# --- the car's continuous states, after the convertor's ----------------------------------------
CAR_STATES = (
    Slot("tank_air_mass", "kg", 1e1, "air mass in the tank", display=("kg", 1.0)),
    Slot("tank_temperature", "K", 3e2, "air temperature in the tank"),
    Slot("driver_integral", "m", 1e1, "driver's integral of the speed error, z", display=("m", 1.0)),
    Slot("distance", "m", 1e3, "distance driven, s", display=("km", 1e-3)),
    Slot("tank_wall_temperature", "K", 3e2, "temperature of the tank's wall (ambient with tank.wall_model = ambient)"),
    Slot("regeneration_oil_volume", "m^3", 1e-3, "oil in the regeneration accumulator", display=("L", 1e3)),
)
STATES = L.STATES + CAR_STATES
N_STATES = len(STATES)
MT, TT, Z, DIST, TW, VR = range(L.N_STATES, N_STATES)

# --- the car's quadratures, after the convertor's ----------------------------------------------
CAR_QUADRATURES = (
    Slot("tank_exergy_used", "J", 1e5, "q_reg R T_a ln(p_t/p_atm) integrated: exergy of the removed air"),
    Slot("tank_heat", "J", 1e5, "heat from the tank wall into the tank air"),
    Slot("convertor_air_exergy", "J", 1e5, "q_valve R T_a ln(p_s/p_atm) integrated: air exergy into the convertor"),
    Slot("motoring_shaft_work", "J", 1e5, "positive motor shaft work, max(T_sh, 0) omega"),
    Slot("wheel_work", "J", 1e5, "positive traction work at the wheels, max(F_w, 0) v"),
    Slot("wheel_drag_work", "J", 1e5, "work of the car dragging the motor, max(-F_w, 0) v"),
    Slot("brake_work", "J", 1e5, "friction brake work, F_brake v"),
    Slot("road_load_work", "J", 1e5, "rolling, aerodynamic and grade work, F_road v"),
    Slot("floor_work", "J", 1e2, "work of the smooth v >= 0 floor (should stay ~0)"),
    Slot("heat_exchanger_heat", "J", 1e5, "heat from the ambient air into the regulated air in the heat exchanger"),
    Slot("tank_wall_outer_heat", "J", 1e5, "heat from the ambient air into the tank's wall (lumped wall model)"),
    Slot("regenerated_energy", "J", 1e5, "hydraulic work pumped into the regeneration accumulator, p_r q_in"),
    Slot("regenerated_energy_used", "J", 1e5, "hydraulic work the regeneration accumulator gave the motor, p_r q_out"),
)
QUADRATURES = L.QUADRATURES + CAR_QUADRATURES
N_QUAD = len(QUADRATURES)
N_INTEGRATED = N_STATES + N_QUAD

# --- the car's derived signals, after the convertor's --------------------------------------------
CAR_SIGNALS = (
    Slot("vehicle_speed", "m/s", 1e1, "vehicle speed v = omega r_w / i_g", display=("km/h", 3.6)),
    Slot("reference_speed", "m/s", 1e1, "speed of the drive cycle", display=("km/h", 3.6)),
    Slot("tank_pressure_abs", "Pa", 1e6, "tank pressure, absolute", ABSOLUTE),
    Slot("regulator_mass_flow", "kg/s", 1e-2, "air mass flow through the tank regulator"),
    Slot("regulator_area", "m^2", 1e-5, "effective regulator opening", display=("mm^2", 1e6)),
    Slot("set_pressure", "Pa", 1e5, "regulator set pressure commanded by the driver (less what the regeneration "
         "accumulator gives), gauge", GAUGE),
    Slot("driver_command", "", 1.0, "driver command u in [-1, 1] (negative: brake)"),
    Slot("wheel_force", "N", 1e2, "traction force at the wheels"),
    Slot("brake_force", "N", 1e2, "friction brake force"),
    Slot("road_load_force", "N", 1e2, "rolling + aerodynamic + grade force"),
    Slot("tank_heat_flow", "W", 1e2, "heat flow from the wall into the tank air"),
    Slot("regulator_outlet_temperature", "K", 3e2, "air temperature after the tank regulator, before the heat "
         "exchanger (isenthalpic throttling of the tank's state)"),
    Slot("supply_temperature", "K", 3e2, "air temperature into the supply line and the convertor"),
    Slot("heat_exchanger_heat_flow", "W", 1e3, "heat flow from the ambient air into the regulated air"),
    Slot("tank_wall_outer_heat_flow", "W", 1e2, "heat flow from the ambient air into the tank's wall"),
    Slot("road_grade", "rad", 1e-1, "road grade angle (uphill positive): the cycle's plus vehicle.grade",
         display=("deg", 57.29577951308232)),
    Slot("regeneration_pressure", "Pa", 1e6, "gas pressure of the regeneration accumulator, gauge", GAUGE),
    Slot("regeneration_flow", "m^3/s", 1e-4, "oil flow into the regeneration accumulator (negative: out to the motor)"),
    Slot("regeneration_brake_force", "N", 1e2, "wheel force of the motor pumping into the regeneration accumulator"),
)
SIGNALS = L.SIGNALS + CAR_SIGNALS
N_SIGNALS = len(SIGNALS)

# --- the car's packed parameters, after the convertor's --------------------------------------------
CAR_PARAMETERS = (
    "V_t", "hA_t", "real_gas", "S_reg_max", "dp_band", "p_set_max", "p_set_min",
    "m_v", "m_eq", "CdA", "C_rr", "r_w", "grade", "i_g", "eta_g", "rho_air", "g_n",
    "F_brake_max", "K_p", "K_i", "K_ff", "F_max", "v_floor", "u_band", "drive_on",
    "isenthalpic", "eps_hx", "wall_lumped", "C_wall", "D_t", "A_t", "f_in", "f_out",
    "loss_md", "slip_m", "visc_m", "coul_m", "mu_oil",
    "regen_on", "p_r0", "V_r0", "p_r_max", "n_r", "dp_rv", "p_band_r", "v_regen", "V_r_min",
    "n_cycle", "n_map",
)
N_CAR_PARAMS = len(CAR_PARAMETERS)
N_PARAMS = L.N_PARAMS + N_CAR_PARAMS
CYCLE_OFFSET = N_PARAMS + N_SIGNALS  # first cycle sample in the buffer
CYCLE_ARRAYS = 4  # time, speed, acceleration and grade, n samples each
# index constants, written out so a reader can grep them (tests/unit/test_layout.py checks them
# against the declared order above)
K_V_T = 85
K_HA_T = 86
K_REAL_GAS = 87
K_S_REG_MAX = 88
K_DP_BAND = 89
K_P_SET_MAX = 90
K_P_SET_MIN = 91
K_M_V = 92
K_M_EQ = 93
K_CDA = 94
K_C_RR = 95
K_R_W = 96
K_GRADE = 97
K_I_G = 98
K_ETA_G = 99
K_RHO_AIR = 100
K_G_N = 101
K_F_BRAKE_MAX = 102
K_K_P = 103
K_K_I = 104
K_K_FF = 105
K_F_MAX = 106
K_V_FLOOR = 107
K_U_BAND = 108
K_DRIVE_ON = 109
K_ISENTHALPIC = 110
K_EPS_HX = 111
K_WALL_LUMPED = 112
K_C_WALL = 113
K_D_T = 114
K_A_T = 115
K_F_IN = 116
K_F_OUT = 117
K_LOSS_MD = 118
K_SLIP_M = 119
K_VISC_M = 120
K_COUL_M = 121
K_MU_OIL = 122
K_REGEN_ON = 123
K_P_R0 = 124
K_V_R0 = 125
K_P_R_MAX = 126
K_N_R = 127
K_DP_RV = 128
K_P_BAND_R = 129
K_V_REGEN = 130
K_V_R_MIN = 131
K_N_CYCLE = 132
K_N_MAP = 133  # length of the mean-value convertor's map after the cycle arrays (0: the detailed convertor)
Q_TANK_EXERGY_USED = 19
Q_TANK_HEAT = 20
Q_CONVERTOR_AIR_EXERGY = 21
Q_MOTORING_SHAFT_WORK = 22
Q_WHEEL_WORK = 23
Q_WHEEL_DRAG_WORK = 24
Q_BRAKE_WORK = 25
Q_ROAD_LOAD_WORK = 26
Q_FLOOR_WORK = 27
Q_HEAT_EXCHANGER_HEAT = 28
Q_TANK_WALL_OUTER_HEAT = 29
Q_REGENERATED_ENERGY = 30
Q_REGENERATED_ENERGY_USED = 31
O_VEHICLE_SPEED = 31
O_REFERENCE_SPEED = 32
O_TANK_PRESSURE_ABS = 33
O_REGULATOR_MASS_FLOW = 34
O_REGULATOR_AREA = 35
O_SET_PRESSURE = 36
O_DRIVER_COMMAND = 37
O_WHEEL_FORCE = 38
O_BRAKE_FORCE = 39
O_ROAD_LOAD_FORCE = 40
O_TANK_HEAT_FLOW = 41
O_REGULATOR_OUTLET_TEMPERATURE = 42
O_SUPPLY_TEMPERATURE = 43
O_HEAT_EXCHANGER_HEAT_FLOW = 44
O_TANK_WALL_OUTER_HEAT_FLOW = 45
O_ROAD_GRADE = 46
O_REGENERATION_PRESSURE = 47
O_REGENERATION_FLOW = 48
O_REGENERATION_BRAKE_FORCE = 49
assert not set(f"K_{n.upper()}" for n in CAR_PARAMETERS) & set(vars(L)), "car names must not shadow the convertor's"

#: the car's arrays; its valve is the convertor's (mode slots and dead time at the convertor's indices)
CAR = L.Layout(STATES, QUADRATURES, SIGNALS, L.PARAMETERS + CAR_PARAMETERS, modes=L.K_MODE_DIRECTION,
               dead_time=L.K_T_D, held_valve=K_N_MAP)
