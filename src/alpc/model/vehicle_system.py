"""The composed model, the car (docs/theory/vehicle.md): tank -> regulator -> [the convertor's
``system.evaluate``, unchanged] -> motor shaft -> gearbox -> wheels -> vehicle, with the driver.

``evaluate_vehicle`` calls the convertor's ``evaluate`` on its slice of the state, parameters,
derivatives, quadratures and signals, then adds what the car changes:
- the supply line is filled by the tank regulator instead of the convertor's ideal source (the
  convertor's own regulator area is packed as zero, so its line equation keeps only the valve's
  draw and this model adds the regulator's inflow);
- the motor speed is tied to the vehicle, omega = i_g v / r_w: the convertor's load equation is
  replaced by the vehicle's m_eq dv/dt = F_w - F_brake - F_road;
- tank mass and temperature, the driver's integral and the distance are new states.
"""
import math

import numpy as np

from numba import njit

from alpc.model import layout as L
from alpc.model import vehicle_layout as V
from alpc.model.mean_value_line import line_pressure
from alpc.model.mean_value_system import evaluate_mean_value, supply_pace
from alpc.model.system import _oil_bulk_modulus, evaluate, switch_function
from alpc.physics.gas import restriction_mass_flow
from alpc.physics.motor_losses import motor_losses
from alpc.physics.real_gas import gas_state, throttle_temperature
from alpc.physics.smooth import smoothstep
from alpc.physics.tank import tank_rates_with_heat
from alpc.physics.tank_wall import massless_wall_temperature, wall_heat_flows

MASSLESS_WALL_LAG = 1e-3  # [s] a wall without heat capacity follows its balance temperature this fast [A]


@njit(cache=True)
def cycle_lookup(t, cycle, n):
    """(v_ref [m/s], a_ref [m/s^2], grade [rad]) at time t: speed and grade linear between samples,
    acceleration (for the feed-forward) linear between the samples' central differences, so all
    are continuous."""
    times = cycle[:n]
    if t <= times[0]:
        return cycle[n], cycle[2 * n], cycle[3 * n]
    if t >= times[n - 1]:
        return cycle[2 * n - 1], 0.0, cycle[4 * n - 1]
    lo = np.searchsorted(times, t, side="right") - 1  # times[lo] <= t < times[lo + 1]
    hi = lo + 1
    w = (t - times[lo]) / (times[hi] - times[lo])
    v = cycle[n + lo] + w * (cycle[n + hi] - cycle[n + lo])
    a = cycle[2 * n + lo] + w * (cycle[2 * n + hi] - cycle[2 * n + lo])
    grade = cycle[3 * n + lo] + w * (cycle[3 * n + hi] - cycle[3 * n + lo])
    return v, a, grade


@njit(cache=True)
def road_load(v, P, theta):
    """F_road [N]: rolling resistance (faded in below ~0.1 m/s), drag and grade ``theta`` [rad]."""
    m, g = P[V.K_M_V], P[V.K_G_N]
    rolling = P[V.K_C_RR] * m * g * math.cos(theta) * math.tanh(v / P[V.K_V_FLOOR])
    return rolling + 0.5 * P[V.K_RHO_AIR] * P[V.K_CDA] * v * abs(v) + m * g * math.sin(theta)


@njit(cache=True)
def driver_command(t, v, z, P, cycle):
    """(u, de/dt of the integral, v_ref, grade): PI with feed-forward and anti-windup, u in
    [-1, 1]; the grade [rad] is the cycle's plus vehicle.grade."""
    n = int(P[V.K_N_CYCLE])
    v_ref, a_ref, grade = cycle_lookup(t, cycle, n)
    theta = grade + P[V.K_GRADE]
    e = v_ref - v
    F_req = road_load(v_ref, P, theta) + P[V.K_M_EQ] * a_ref
    u_raw = P[V.K_K_FF] * F_req / P[V.K_F_MAX] + P[V.K_K_P] * e + P[V.K_K_I] * z
    u = min(1.0, max(-1.0, u_raw))
    dz = e
    if (u_raw >= 1.0 and e > 0.0) or (u_raw <= -1.0 and e < 0.0):
        dz = 0.0  # at a limit, integrate only back inside
    return u, dz, v_ref, theta


@njit(cache=True)
def regeneration_pressure(oil_volume, P):
    """[Pa gauge] the regeneration accumulator's gas pressure with ``oil_volume`` [m^3] in it:
    polytropic from its precharge, (p_r0 + p_atm) (V_r0/(V_r0 - V))^n - p_atm; below empty the
    tangent at V = 0 continues (the discharge has faded out before), and the curve is capped at
    99 % of the gas volume."""
    p0, pa, V0, n = P[V.K_P_R0], P[L.K_P_ATM], P[V.K_V_R0], P[V.K_N_R]
    if oil_volume < 0.0:
        return p0 + (p0 + pa) * n * oil_volume / V0
    vol = min(oil_volume, 0.99 * V0)
    return (p0 + pa) * (V0 / (V0 - vol)) ** n - pa


def regeneration_energy(oil_volume, pset) -> float:
    """[J] the work stored in the regeneration accumulator's gas with ``oil_volume`` [m^3] in it
    (gauge pressure times oil volume, integrated from empty): (p_r0 + p_atm) V_r0/(n - 1)
    ((V_r0/(V_r0 - V))^(n - 1) - 1) - p_atm V (V_r0 (p_r0 + p_atm) ln(V_r0/(V_r0 - V)) - p_atm V
    for n = 1)."""
    p0, pa = pset["regeneration.precharge"], pset["ambient.pressure"]
    V0, n, V = pset["regeneration.gas_volume"], pset["regeneration.polytropic_exponent"], oil_volume
    if abs(n - 1.0) < 1e-12:
        return (p0 + pa) * V0 * math.log(V0 / (V0 - V)) - pa * V
    return (p0 + pa) * V0 / (n - 1.0) * ((V0 / (V0 - V)) ** (n - 1.0) - 1.0) - pa * V


@njit(cache=True)
def evaluate_vehicle(t, y, B, dy, qd):
    """Fill ``dy`` and ``qd`` from buffer ``B`` (vehicle_layout); signals go to B's signal part.
    Returns 0, or 1 outside the model's domain (the integrator retries a smaller step)."""
    return _evaluate_vehicle(t, y, B, dy, qd)[0]


@njit(cache=True)
def _evaluate_vehicle(t, y, B, dy, qd):
    """``evaluate_vehicle``, and the HP line's pressure: its state, or the mean-value car's
    quasi-static pressure."""
    P = B[:V.N_PARAMS]
    sig = B[V.N_PARAMS:V.N_PARAMS + V.N_SIGNALS]
    cycle = B[V.CYCLE_OFFSET:]
    m_t, T_t = y[V.MT], y[V.TT]
    if m_t <= 0.0 or T_t <= 0.0 or y[L.PS] <= 0.0:
        return 1, y[L.PU]
    p_atm, T_a, R, c_v = P[L.K_P_ATM], P[L.K_T_A], P[L.K_R], P[L.K_C_V]
    real = P[V.K_REAL_GAS]
    rho_t = m_t / P[V.K_V_T]
    p_s = y[L.PS]

    # --- the air after the regulator (docs/theory/vehicle.md#regulator-outlet-temperature): isenthalpic
    # throttling of the tank's state to the line pressure, then the heat exchanger to ambient; the
    # convertor takes its supply air at that temperature (its T_s slot, set here at every evaluation)
    if P[V.K_ISENTHALPIC] > 0.5:
        T_out = throttle_temperature(rho_t, T_t, p_s, R, c_v, real)
        P[L.K_T_S] = T_out + P[V.K_EPS_HX] * (T_a - T_out)
    else:
        T_out = P[L.K_T_S]
    T_s = P[L.K_T_S]

    i_g, r_w, eta = P[V.K_I_G], P[V.K_R_W], P[V.K_ETA_G]
    w = y[L.W]
    v = w * r_w / i_g

    # --- driver: command -> set pressure (u >= 0) or brake (u < 0), joined smoothly at u = 0
    u, dz, v_ref, theta = driver_command(t, v, y[V.Z], P, cycle)
    u = u * P[V.K_DRIVE_ON] - (1.0 - P[V.K_DRIVE_ON])  # drive off (a coast-down): regulator shut, no brake
    drive = max(u, 0.0)
    brake = max(-u, 0.0) * P[V.K_DRIVE_ON]
    p_set = (P[V.K_P_SET_MIN] * smoothstep(drive / P[V.K_U_BAND])
             + drive * (P[V.K_P_SET_MAX] - P[V.K_P_SET_MIN])) * P[V.K_DRIVE_ON]
    F_req = brake * P[V.K_F_BRAKE_MAX]  # the brake force the driver asks for

    # --- regeneration (docs/theory/vehicle.md#regenerative-braking): switching valves connect the
    # motor to its accumulator a share d_r of the time (time-averaged); braking it pumps into it
    # (sigma = -1), driving the accumulator feeds it first (sigma = +1) while the convertor rests
    D_m = P[L.K_D_M]
    d_r, sigma, a_hand, p_r, p_eff = 0.0, 0.0, 0.0, 0.0, 0.0
    F_regen = 0.0
    if P[V.K_REGEN_ON] > 0.5:
        p_r = regeneration_pressure(y[V.VR], P)
        band = P[V.K_P_BAND_R]
        if brake > 0.0:
            p_eff = p_r + P[V.K_DP_RV]
            T_req = F_req * eta * r_w / i_g
            room = 1.0 - smoothstep((p_r - (P[V.K_P_R_MAX] - band)) / band)
            d_r = min(1.0, T_req / (D_m * p_eff)) * room * smoothstep(v / P[V.K_V_REGEN])
            sigma = -1.0
            F_regen = d_r * D_m * p_eff * i_g / (eta * r_w)
        elif drive > 0.0:
            p_eff = p_r - P[V.K_DP_RV]
            p_dem = max(0.0, (p_set * P[L.K_A_P1] - P[L.K_F_S]) / (2.0 * P[L.K_A_H2]))
            if p_eff > 0.0:
                a_hand = (smoothstep((p_eff - p_dem) / band) * smoothstep(y[V.VR] / P[V.K_V_R_MIN])
                          * smoothstep(drive / P[V.K_U_BAND]))
                d_r = a_hand * p_dem / p_eff
            sigma = 1.0
    d_l = 1.0 - (a_hand if sigma > 0.0 else d_r)  # the motor's share on the convertor's HP line
    p_set_line = p_set * (1.0 - a_hand)

    # --- the convertor: the mean-value one (docs/theory/mean_value.md), its map after the cycle, on a
    # quasi-static line (its pressure where the line's flows balance), or the detailed one
    n_map = int(P[V.K_N_MAP])
    if n_map > 0:
        start = V.CYCLE_ARRAYS * int(P[V.K_N_CYCLE])
        M = cycle[start:start + n_map]
        pace = supply_pace(T_s, M)
        pu = line_pressure(p_s - p_atm, w, d_l, P, M, pace)
        flag = evaluate_mean_value(t, y, P[:L.N_PARAMS], dy[:L.N_STATES], qd[:L.N_QUAD], sig[:L.N_SIGNALS], M, pu,
                                   pace)
    else:
        pu = y[L.PU]
        flag = evaluate(t, y, P[:L.N_PARAMS], dy[:L.N_STATES], qd[:L.N_QUAD], sig[:L.N_SIGNALS])
    if flag != 0:
        return flag, pu

    # --- tank and regulator: proportional reducing valve with droop, tank (p_t, T_t) -> line p_s
    opening = min(1.0, max(0.0, (p_set_line + p_atm - p_s) / P[V.K_DP_BAND]))
    S_reg = P[V.K_S_REG_MAX] * smoothstep(opening)
    p_t = gas_state(rho_t, T_t, R, c_v, real)[0]
    q_reg = restriction_mass_flow(p_t, T_t, p_s, T_s, S_reg, P[L.K_KAPPA], R, P[L.K_R_LAM])
    T_w = y[V.TW]
    if P[V.K_WALL_LUMPED] > 0.5:  # docs/theory/vehicle.md#tank-wall
        heat, heat_outer = wall_heat_flows(rho_t, T_t, T_w, T_a, p_atm, P[V.K_D_T], P[V.K_A_T], P[V.K_A_T],
                                           P[V.K_F_IN], P[V.K_F_OUT], R, c_v, real)
        if P[V.K_C_WALL] > 0.0:
            dy[V.TW] = (heat_outer - heat) / P[V.K_C_WALL]
        else:  # a wall without heat capacity: its balance temperature, followed within MASSLESS_WALL_LAG
            T_eq = massless_wall_temperature(rho_t, T_t, T_a, p_atm, P[V.K_D_T], P[V.K_A_T], P[V.K_A_T],
                                             P[V.K_F_IN], P[V.K_F_OUT], R, c_v, real)
            dy[V.TW] = (T_eq - T_w) / MASSLESS_WALL_LAG
    else:
        heat, heat_outer = P[V.K_HA_T] * (T_a - T_t), 0.0
        dy[V.TW] = 0.0
    dm, dT, p_t = tank_rates_with_heat(m_t, T_t, q_reg, P[V.K_V_T], heat, R, c_v, real)
    dy[V.MT] = dm
    dy[V.TT] = dT
    dy[L.PS] += R * T_s / P[L.K_V_SUP] * q_reg  # the convertor's line equation has the valve's draw

    # --- the motor: its losses (docs/theory/vehicle.md#motor-losses) and its shares of line and accumulator
    T_sh = sig[L.O_SHAFT_TORQUE]
    q_r = 0.0
    if P[V.K_LOSS_MD] > 0.5 or P[V.K_REGEN_ON] > 0.5:
        md, mu, c_paper = P[V.K_LOSS_MD], P[V.K_MU_OIL], P[L.K_C_IM] + P[L.K_C_EM]
        args = (D_m, mu, P[V.K_SLIP_M], P[V.K_VISC_M], P[V.K_COUL_M], c_paper, P[L.K_T_SM], P[L.K_T_CM], P[L.K_W_S],
                P[L.K_W_C], md)
        leak_line = d_l * motor_losses(w, pu, *args)[0]
        leak_r = d_r * motor_losses(w, p_eff, *args)[0]
        T_fm = motor_losses(w, d_l * pu + d_r * p_eff, *args)[1]
        torque = D_m * (d_l * pu + sigma * d_r * p_eff)
        T_sh = torque - T_fm
        q_line = d_l * D_m * w + leak_line
        if n_map == 0:  # (the quasi-static line's balance has the motor's law already)
            dy[L.PU] += _oil_bulk_modulus(pu, P) / P[L.K_V_U] * (sig[L.O_MOTOR_FLOW] - q_line)
        q_r = -(sigma * d_r * D_m * w + leak_r)  # into the accumulator
        sig[L.O_OUTPUT_TORQUE] = torque
        sig[L.O_SHAFT_TORQUE] = T_sh
        sig[L.O_MOTOR_FLOW] = q_line
        sig[L.O_MOTOR_LEAKAGE_FLOW] = leak_line
        qd[L.Q_MOTOR_OIL_VOLUME] = q_line
        qd[L.Q_MOTOR_LEAKAGE_VOLUME] = leak_line
        qd[L.Q_HYDRAULIC_WORK] = d_l * D_m * pu * w
        qd[L.Q_SHAFT_WORK] = T_sh * w
    dy[V.VR] = q_r

    # --- drivetrain and vehicle (the convertor's load equation is replaced)
    F_w = eta * i_g * T_sh / r_w if T_sh >= 0.0 else i_g * T_sh / (eta * r_w)
    F_brake = max(F_req - F_regen, 0.0) * math.tanh(v / P[V.K_V_FLOOR])
    F_road = road_load(v, P, theta)
    m_eq = P[V.K_M_EQ]
    floor = m_eq * max(-v, 0.0) / 0.05  # v >= 0: a smooth floor (restores within ~50 ms), not a clamp
    dv = (F_w - F_brake - F_road + floor) / m_eq
    dy[L.W] = dv * i_g / r_w
    dy[V.Z] = dz * P[V.K_DRIVE_ON]
    dy[V.DIST] = v

    # --- bookkeeping
    q_valve = sig[L.O_SUPPLY_MASS_FLOW]
    qd[L.Q_REGULATOR_AIR_MASS] = q_reg
    qd[L.Q_SUPPLY_AIR_EXERGY] = q_reg * R * T_a * math.log(p_s / p_atm)
    sig[L.O_SUPPLY_AIR_POWER] = qd[L.Q_SUPPLY_AIR_EXERGY]
    qd[V.Q_TANK_EXERGY_USED] = q_reg * R * T_a * math.log(p_t / p_atm)
    qd[V.Q_TANK_HEAT] = heat
    qd[V.Q_CONVERTOR_AIR_EXERGY] = q_valve * R * T_a * math.log(p_s / p_atm)
    qd[V.Q_MOTORING_SHAFT_WORK] = max(T_sh, 0.0) * w
    qd[V.Q_WHEEL_WORK] = max(F_w, 0.0) * v
    qd[V.Q_WHEEL_DRAG_WORK] = max(-F_w, 0.0) * v
    qd[V.Q_BRAKE_WORK] = F_brake * v
    qd[V.Q_ROAD_LOAD_WORK] = F_road * v
    qd[V.Q_FLOOR_WORK] = floor * v
    heat_hx = q_reg * P[L.K_C_P] * (T_s - T_out)
    qd[V.Q_HEAT_EXCHANGER_HEAT] = heat_hx
    qd[V.Q_TANK_WALL_OUTER_HEAT] = heat_outer
    qd[V.Q_REGENERATED_ENERGY] = p_r * max(q_r, 0.0)
    qd[V.Q_REGENERATED_ENERGY_USED] = p_r * max(-q_r, 0.0)
    sig[V.O_VEHICLE_SPEED] = v
    sig[V.O_REFERENCE_SPEED] = v_ref
    sig[V.O_TANK_PRESSURE_ABS] = p_t
    sig[V.O_REGULATOR_MASS_FLOW] = q_reg
    sig[V.O_REGULATOR_AREA] = S_reg
    sig[V.O_SET_PRESSURE] = p_set_line
    sig[V.O_DRIVER_COMMAND] = u
    sig[V.O_WHEEL_FORCE] = F_w
    sig[V.O_BRAKE_FORCE] = F_brake
    sig[V.O_ROAD_LOAD_FORCE] = F_road
    sig[V.O_TANK_HEAT_FLOW] = heat
    sig[V.O_REGULATOR_OUTLET_TEMPERATURE] = T_out
    sig[V.O_SUPPLY_TEMPERATURE] = T_s
    sig[V.O_HEAT_EXCHANGER_HEAT_FLOW] = heat_hx
    sig[V.O_TANK_WALL_OUTER_HEAT_FLOW] = heat_outer
    sig[V.O_ROAD_GRADE] = theta
    sig[V.O_REGENERATION_PRESSURE] = p_r
    sig[V.O_REGENERATION_FLOW] = q_r
    sig[V.O_REGENERATION_BRAKE_FORCE] = F_regen
    return 0, pu


@njit(cache=True)
def switch_function_vehicle(y, B):
    """The convertor's valve trigger, unchanged."""
    return switch_function(y, B[:L.N_PARAMS])


@njit(cache=True)
def signals_on_samples(t, Y, B, direction, previous, switched):
    """Every signal (vehicle_layout.SIGNALS) at the stored samples, with the valve mode in force.
    The mean-value car's line pressure is not integrated (its state holds the initial value): its
    quasi-static value goes into ``Y``'s column of that state."""
    n = t.shape[0]
    out = np.empty((n, V.N_SIGNALS))
    dy = np.empty(V.N_STATES)
    qd = np.empty(V.N_QUAD)
    y = np.empty(V.N_INTEGRATED)
    Bk = B.copy()
    for k in range(n):
        Bk[L.K_MODE_DIRECTION] = direction[k]
        Bk[L.K_MODE_PREVIOUS] = previous[k]
        Bk[L.K_MODE_SWITCH_TIME] = switched[k]
        y[:V.N_STATES] = Y[k, :V.N_STATES]
        pu = _evaluate_vehicle(t[k], y, Bk, dy, qd)[1]
        if Bk[V.K_N_MAP] > 0.0:
            Y[k, L.PU] = pu
        out[k] = Bk[V.N_PARAMS:V.N_PARAMS + V.N_SIGNALS]
    return out


def road_load_python(v, pset, grade=0.0):
    """F_road [N] at speed(s) ``v`` [m/s] from a parameter set on a road of the cycle's ``grade``
    [rad] (scalar or array) plus vehicle.grade (the compiled ``road_load``'s equation, for analysis
    and tests)."""
    from alpc.model.vehicle_derived import GRAVITY, SPEED_WIDTH

    m, th = pset["vehicle.mass"], pset["vehicle.grade"] + np.asarray(grade, float)
    v = np.asarray(v, float)
    return (pset["vehicle.rolling_resistance"] * m * GRAVITY * np.cos(th) * np.tanh(v / SPEED_WIDTH)
            + 0.5 * pset["ambient.air_density"] * pset["vehicle.drag_area"] * v * np.abs(v) + m * GRAVITY * np.sin(th))
