"""The assembled model: the only place that knows the topology (docs/theory/index.md#pages).

``evaluate`` computes, for one time and state, the state derivatives, the quadrature rates and
every derived signal, from the packed parameter vector (``derived.pack``), whose mode slots hold
the valve direction. It is compiled with numba and called from C by the solver; the same code
evaluates the output signals on the stored samples, so reported flows are exactly the ones the
integrator saw.
"""
import math

from numba import njit

from alpc.model import layout as L
from alpc.physics.friction import penalty_end_stops, stribeck_tanh_friction
from alpc.physics.gas import restriction_mass_flow
from alpc.physics.hydraulics import check_valve_flow, entrained_air_bulk_modulus, guarded_bulk_modulus
from alpc.physics.smooth import smoothstep, softplus


@njit(cache=True)
def valve_openings(t, P):
    """Opening factors (0..1) of the current and the previous direction's paths (docs/theory/directional_valve.md#equations-and-logic).

    A closed-crossover transition over tau_v: old paths close over the first half, new ones
    open over the second; tau_v = 0 switches instantly."""
    tau = P[L.K_TAU_V]
    if tau <= 0.0:
        return 1.0, 0.0
    lam = smoothstep((t - P[L.K_MODE_SWITCH_TIME]) / tau)
    return max(0.0, 2.0 * lam - 1.0), max(0.0, 1.0 - 2.0 * lam)


@njit(cache=True)
def supply_gate(x, direction, P):
    """Opening (0..1) of the supply cut-off valve (docs/theory/directional_valve.md#expansion-the-supply-cut-off):
    open over the first ``cutoff`` fraction of the stroke the piston is making, then closed over
    ``w_cut`` of travel (smoothstep), so the driving chamber expands for the rest of it."""
    travel = x if direction > 0.0 else P[L.K_L] - x
    return 1.0 - smoothstep((travel - P[L.K_CUTOFF] * P[L.K_L]) / P[L.K_W_CUT] + 0.5)


@njit(cache=True)
def _chamber_paths(chamber, t, P, p, T, p_supply, x):
    """Mass flows into one air chamber from the supply and from the atmosphere [kg/s] (signed,
    positive into the chamber) and the matching upstream temperatures for inflow."""
    direction, previous = P[L.K_MODE_DIRECTION], P[L.K_MODE_PREVIOUS]
    open_now, open_before = valve_openings(t, P)
    # direction +1: supply -> chamber 1, chamber 2 -> exhaust; -1 the mirror
    sign = 1.0 if chamber == 1 else -1.0
    supply_open = open_now * (direction * sign > 0.0) + open_before * (previous * sign > 0.0)
    exhaust_open = open_now * (direction * sign < 0.0) + open_before * (previous * sign < 0.0)
    kappa, R, r_lam = P[L.K_KAPPA], P[L.K_R], P[L.K_R_LAM]
    if P[L.K_CUTOFF] < 1.0 and direction * sign > 0.0:  # the driving chamber's supply, shut after the cut-off
        supply_open -= open_now * (1.0 - supply_gate(x, direction, P))
    q_sup = restriction_mass_flow(p_supply, P[L.K_T_S], p, T, supply_open * P[L.K_S_SUP], kappa, R, r_lam)
    q_exh_in = restriction_mass_flow(P[L.K_P_ATM], P[L.K_T_A], p, T, exhaust_open * P[L.K_S_EXH], kappa, R, r_lam)
    return q_sup, q_exh_in


@njit(cache=True)
def _split_path(q, T_up, T):
    """One path's contributions (q_in T_up, q_out T, q_in, q_out) for a signed inflow q."""
    if q >= 0.0:
        return q * T_up, 0.0, q, 0.0
    return 0.0, -q * T, 0.0, -q


@njit(cache=True)
def _air_chamber(q_sup, q_atm, T_sup_up, T_atm_up, p, T, V, dV, P):
    """dp/dt, dT/dt, net mass flow, net energy flow and wall heat flow of one air chamber
    (docs/theory/air_chamber.md#equations-si-pressures-absolute, open-system energy balance; energy_form 'paper' takes T_up = T)."""
    R, kappa, c_v, c_p = P[L.K_R], P[L.K_KAPPA], P[L.K_C_V], P[L.K_C_P]
    if P[L.K_PAPER_ENERGY] > 0.5:
        T_sup_up = T
        T_atm_up = T
    h_in1, h_out1, m_in1, m_out1 = _split_path(q_sup, T_sup_up, T)
    h_in2, h_out2, m_in2, m_out2 = _split_path(q_atm, T_atm_up, T)
    h_in, h_out = h_in1 + h_in2, h_out1 + h_out2  # sum q_in T_up and sum q_out T
    m_in, m_out = m_in1 + m_in2, m_out1 + m_out2
    A_p, D_p = P[L.K_A_P], P[L.K_D_P]
    area = 2.0 * A_p + math.pi * D_p * V / A_p  # end faces + barrel wetted over the equivalent length V/A_p
    heat = P[L.K_H] * area * (P[L.K_T_A] - T)
    dp = (kappa * R * (h_in - h_out) + (kappa - 1.0) * heat - kappa * p * dV) / V
    m = p * V / (R * T)
    dT = (c_p * h_in - c_v * T * m_in - R * T * m_out + heat - p * dV) / (m * c_v)
    energy = c_p * (h_in - h_out) + heat - p * dV
    return dp, dT, m_in - m_out, energy, heat, m


@njit(cache=True)
def _accumulator(V_ao, P):
    """Gas pressure [Pa gauge] of the accumulator with restoring empty/full stops (docs/theory/line_and_accumulator.md#accumulator)."""
    p_atm, p0, V_a0, n_p, k = P[L.K_P_ATM], P[L.K_P_0], P[L.K_V_A0], P[L.K_N_P], P[L.K_K_HS]
    V_max = V_a0 * (1.0 - P[L.K_ACC_MIN_FRAC])
    if V_ao < 0.0:
        return p0 + k * V_ao
    if V_ao > V_max:
        return (p0 + p_atm) * (V_a0 / (V_a0 - V_max)) ** n_p - p_atm + k * (V_ao - V_max)
    return (p0 + p_atm) * (V_a0 / (V_a0 - V_ao)) ** n_p - p_atm


@njit(cache=True)
def _oil_bulk_modulus(p, P):
    """Bulk modulus [Pa] of the oil at gauge pressure p: the entrained-air mixture law or the older
    guard, by hydraulics.cavitation_model (docs/theory/hydraulic_chamber.md#entrained-air-cavitation-model)."""
    if P[L.K_CAV_AIR] > 0.5:
        return entrained_air_bulk_modulus(p, P[L.K_BETA], P[L.K_ALPHA_AIR], P[L.K_N_AIR], P[L.K_P_ATM], P[L.K_P_VAP])
    return guarded_bulk_modulus(p, P[L.K_BETA], P[L.K_P_GUARD], P[L.K_P_ATM], P[L.K_BETA_FLOOR])


@njit(cache=True)
def evaluate(t, y, P, dy, qd, sig):
    """Fill ``dy`` (state derivatives), ``qd`` (quadrature rates) and ``sig`` (derived signals).

    Returns 0, or 1 when the state is outside the model's domain (non-positive air pressure,
    temperature or volume), which tells the integrator to retry with a smaller step."""
    x, u = y[L.X], y[L.U]
    p1, T1, p2, T2 = y[L.P1], y[L.T1], y[L.P2], y[L.T2]
    pu, w = y[L.PU], y[L.W]
    A_p1, A_p2, A_h1, A_h2, Lst = P[L.K_A_P1], P[L.K_A_P2], P[L.K_A_H1], P[L.K_A_H2], P[L.K_L]
    p_atm = P[L.K_P_ATM]

    # --- supply: ideal source at p_s, or a regulator restriction filling the supply line (docs/theory/supply.md#equations-si)
    regulated = P[L.K_REG_ON] > 0.5
    p_supply = y[L.PS] if regulated else P[L.K_P_S]

    # --- pneumatic side
    V1 = P[L.K_V_P0] + A_p1 * x
    V2 = P[L.K_V_P0] + A_p2 * (Lst - x)
    if p1 <= 0.0 or p2 <= 0.0 or T1 <= 0.0 or T2 <= 0.0 or V1 <= 0.0 or V2 <= 0.0 or p_supply <= 0.0:
        return 1
    q_sup1, q_atm1 = _chamber_paths(1, t, P, p1, T1, p_supply, y[L.X])
    q_sup2, q_atm2 = _chamber_paths(2, t, P, p2, T2, p_supply, y[L.X])
    dp1, dT1, mdot1, E1, H1, m1 = _air_chamber(q_sup1, q_atm1, P[L.K_T_S], P[L.K_T_A], p1, T1, V1, A_p1 * u, P)
    dp2, dT2, mdot2, E2, H2, m2 = _air_chamber(q_sup2, q_atm2, P[L.K_T_S], P[L.K_T_A], p2, T2, V2, -A_p2 * u, P)

    # --- hydraulic chambers: A1, B1 grow with x; A2, B2 shrink (docs/theory/index.md#coordinates-and-signs)
    C_d, rho, dp_open, dp_lam, leak = P[L.K_C_D], P[L.K_RHO], P[L.K_DP_OPEN], P[L.K_DP_LAM], P[L.K_LEAK_FRAC]
    V_h0 = P[L.K_V_H0]
    delivery = 0.0
    suction = 0.0
    force_oil = 0.0
    swept = 0.0
    for j in range(4):
        pj = y[L.PA1 + j]
        grows = j == 0 or j == 2  # A1 (index 0) and B1 (index 2)
        A_h = A_h1 if grows else A_h2
        Vj = V_h0 + A_h * (x if grows else Lst - x)
        dVj = A_h * u if grows else -A_h * u
        q_in = check_valve_flow(-pj, P[L.K_A_S], P[L.K_P_CR_S], C_d, rho, dp_open, dp_lam, leak)
        q_out = check_valve_flow(pj - pu, P[L.K_A_OR], P[L.K_P_CR_D], C_d, rho, dp_open, dp_lam, leak)
        dy[L.PA1 + j] = _oil_bulk_modulus(pj, P) / Vj * (q_in - q_out - dVj)
        sig[L.O_SUCTION_FLOW_A1 + j] = q_in
        sig[L.O_DELIVERY_FLOW_A1 + j] = q_out
        delivery += q_out
        suction += q_in
        force_oil += pj * A_h if grows else -pj * A_h
        if dVj < 0.0:
            swept -= dVj

    # --- piston-rod assembly (docs/theory/piston.md#equations-si)
    F_drive = (p1 - p_atm) * A_p1 - (p2 - p_atm) * A_p2 + force_oil + P[L.K_F_G]
    f = stribeck_tanh_friction(u, P[L.K_F_S], P[L.K_F_C], P[L.K_C_VISC], P[L.K_V_S], P[L.K_V_C])
    F_stop = penalty_end_stops(x, u, Lst, P[L.K_K_ST], P[L.K_C_ST])
    dy[L.X] = u
    dy[L.U] = (F_drive - f + F_stop) / P[L.K_M_P]
    dy[L.P1], dy[L.T1], dy[L.P2], dy[L.T2] = dp1, dT1, dp2, dT2

    # --- HP line, relief, accumulator, motor and load (docs/theory/line_and_accumulator.md#hp-node)
    D_m = P[L.K_D_M]
    leak_m = (P[L.K_C_IM] + P[L.K_C_EM]) * pu
    q_motor = D_m * w + leak_m
    q_rv = P[L.K_RV_ON] * P[L.K_K_RV] * softplus(pu - P[L.K_P_RV], P[L.K_EPS_RV])
    q_mk = 0.0  # anti-cavitation check valve from the tank (docs/theory/line_and_accumulator.md#make-up-valve)
    if P[L.K_MK_ON] > 0.5:
        q_mk = check_valve_flow(-pu, P[L.K_A_MK], P[L.K_P_CR_S], C_d, rho, dp_open, dp_lam, leak)
    p_gas = _accumulator(y[L.VACC], P) if P[L.K_ACC_ON] > 0.5 else 0.0
    q_acc = P[L.K_ACC_ON] * P[L.K_G_A] * (pu - p_gas)
    dy[L.PU] = _oil_bulk_modulus(pu, P) / P[L.K_V_U] * (delivery + q_mk - q_motor - q_rv - q_acc)
    dy[L.VACC] = q_acc
    w_c = P[L.K_W_C]
    T_fm = stribeck_tanh_friction(w, P[L.K_T_SM], P[L.K_T_CM], 0.0, P[L.K_W_S], w_c)
    torque = D_m * pu
    dy[L.W] = (torque - P[L.K_B] * w - P[L.K_G] * y[L.TH] - P[L.K_T_L] * math.tanh(w / w_c) - T_fm) / P[L.K_J]
    dy[L.TH] = w

    # --- supply / exhaust bookkeeping; the supply line is isothermal at T_s (a long hose)
    q_supply = q_sup1 + q_sup2
    q_exhaust = -(q_atm1 + q_atm2)
    if regulated:
        T_s = P[L.K_T_S]
        q_regulator = restriction_mass_flow(P[L.K_P_S], T_s, p_supply, T_s, P[L.K_S_REG], P[L.K_KAPPA],
                                            P[L.K_R], P[L.K_R_LAM])
        dy[L.PS] = P[L.K_R] * T_s / P[L.K_V_SUP] * (q_regulator - q_supply)
    else:
        q_regulator = q_supply
        dy[L.PS] = 0.0
    exergy = q_regulator * P[L.K_R] * P[L.K_T_A] * math.log(P[L.K_P_S] / p_atm)

    qd[L.Q_SUPPLIED_AIR_MASS] = q_supply
    qd[L.Q_REGULATOR_AIR_MASS] = q_regulator
    qd[L.Q_EXHAUSTED_AIR_MASS] = q_exhaust
    qd[L.Q_NET_AIR_MASS_IN_1] = mdot1
    qd[L.Q_NET_AIR_MASS_IN_2] = mdot2
    qd[L.Q_NET_ENERGY_IN_1] = E1
    qd[L.Q_NET_ENERGY_IN_2] = E2
    qd[L.Q_HEAT_TO_AIR_1] = H1
    qd[L.Q_HEAT_TO_AIR_2] = H2
    qd[L.Q_DELIVERED_OIL_VOLUME] = delivery
    qd[L.Q_SUCKED_OIL_VOLUME] = suction
    qd[L.Q_MOTOR_OIL_VOLUME] = q_motor
    qd[L.Q_MOTOR_LEAKAGE_VOLUME] = leak_m
    qd[L.Q_RELIEF_OIL_VOLUME] = q_rv
    qd[L.Q_MAKEUP_OIL_VOLUME] = q_mk
    qd[L.Q_HYDRAULIC_WORK] = torque * w
    qd[L.Q_SHAFT_WORK] = (torque - T_fm) * w
    qd[L.Q_SUPPLY_AIR_EXERGY] = exergy
    qd[L.Q_SWEPT_OIL_VOLUME] = swept

    sig[L.O_AIR_MASS_1] = m1
    sig[L.O_AIR_MASS_2] = m2
    sig[L.O_SUPPLY_MASS_FLOW] = q_supply
    sig[L.O_EXHAUST_MASS_FLOW] = q_exhaust
    sig[L.O_AIR_MASS_FLOW_1] = mdot1
    sig[L.O_AIR_MASS_FLOW_2] = mdot2
    sig[L.O_DELIVERY_FLOW] = delivery
    sig[L.O_RELIEF_FLOW] = q_rv
    sig[L.O_MAKEUP_FLOW] = q_mk
    sig[L.O_ACCUMULATOR_FLOW] = q_acc
    sig[L.O_ACCUMULATOR_GAS_PRESSURE] = p_gas
    sig[L.O_MOTOR_FLOW] = q_motor
    sig[L.O_MOTOR_LEAKAGE_FLOW] = leak_m
    sig[L.O_OUTPUT_TORQUE] = torque
    sig[L.O_SHAFT_TORQUE] = torque - T_fm
    sig[L.O_FRICTION_FORCE] = f
    sig[L.O_END_STOP_FORCE] = F_stop
    sig[L.O_SUPPLY_AIR_POWER] = exergy
    sig[L.O_HEAT_FLOW_1] = H1
    sig[L.O_HEAT_FLOW_2] = H2
    sig[L.O_NET_ENERGY_FLOW_1] = E1
    sig[L.O_NET_ENERGY_FLOW_2] = E2
    sig[L.O_SWEPT_FLOW] = swept
    return 0


@njit(cache=True)
def switch_function(y, P):
    """Valve trigger function, rising through zero at the end-of-stroke position (docs/theory/directional_valve.md#equations-and-logic);
    held at -1 while a switch is pending, so re-triggers are ignored."""
    if P[L.K_MODE_PENDING] > 0.5:
        return -1.0
    if P[L.K_MODE_DIRECTION] > 0.0:
        return y[L.X] - (P[L.K_L] - P[L.K_DELTA_SW])
    return P[L.K_DELTA_SW] - y[L.X]
