"""The mean-value convertor (docs/theory/mean_value.md): in place of the convertor's
``system.evaluate`` in the car, the cycle-averaged delivered oil flow and air mass flow from the
map (:mod:`alpc.models.mean_value_map`) at the supply-line and delivery-line pressures, with the
delivery line, accumulator, relief and make-up valves and the motor's law of ``system.evaluate``.

The piston, its air chambers and its oil chambers are not integrated: their states hold their
initial values (derivatives zero), so the valve never reverses and there is no pulsation.
"""
import math

import numpy as np

from numba import njit

from alpc.model import layout as L
from alpc.model.system import _accumulator, _oil_bulk_modulus
from alpc.physics.friction import stribeck_tanh_friction
from alpc.physics.hydraulics import check_valve_flow
from alpc.physics.smooth import smoothstep, softplus


@njit(cache=True)
def _hermite(x0, x1, y0, y1, d0, d1, x):
    """The cubic through (x0, y0) and (x1, y1) with slopes d0 and d1, at x."""
    h = x1 - x0
    t = (x - x0) / h
    t2 = t * t
    t3 = t2 * t
    return (2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + t) * h * d0 + (3.0 * t2 - 2.0 * t3) * y1 \
        + (t3 - t2) * h * d1


@njit(cache=True)
def _row_value(table, slopes, row, s, grid, ns):
    """The row's value at normalised delivery pressure ``s``: the shape-preserving cubic between
    columns, the first column's value below, the last's above."""
    base = row * ns
    if s >= grid[ns - 1]:
        return table[base + ns - 1]
    if s <= grid[0]:
        return table[base]
    lo = np.searchsorted(grid[:ns], s, side="right") - 1  # grid[lo] <= s < grid[lo + 1]
    hi = lo + 1
    return _hermite(grid[lo], grid[hi], table[base + lo], table[base + hi], slopes[base + lo], slopes[base + hi], s)


@njit(cache=True)
def _secant_mean(x0, x1, x2, y0, y1, y2):
    """The shape-preserving slope at x1 from its neighbours (``_row_value``'s rule across rows)."""
    d0, d1 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    if d0 * d1 <= 0.0:
        return 0.0
    h0, h1 = x1 - x0, x2 - x1
    w1, w2 = 2.0 * h1 + h0, h1 + 2.0 * h0
    return (w1 + w2) / (w1 / d0 + w2 / d1)


@njit(cache=True)
def _across_rows(table, slopes, rows, nr, lo, s, grid, ns, p):
    """The table at supply pressure ``p`` between rows lo and lo + 1, each row read at ``s``: the
    shape-preserving cubic across the rows (slopes from the neighbouring rows), so the map's slope
    in supply pressure is continuous too."""
    hi = lo + 1
    y_lo = _row_value(table, slopes, lo, s, grid, ns)
    y_hi = _row_value(table, slopes, hi, s, grid, ns)
    secant = (y_hi - y_lo) / (rows[hi] - rows[lo])
    if lo > 0:
        d_lo = _secant_mean(rows[lo - 1], rows[lo], rows[hi], _row_value(table, slopes, lo - 1, s, grid, ns), y_lo,
                            y_hi)
    else:
        d_lo = secant
    if hi < nr - 1:
        d_hi = _secant_mean(rows[lo], rows[hi], rows[hi + 1], y_lo, y_hi,
                            _row_value(table, slopes, hi + 1, s, grid, ns))
    else:
        d_hi = secant
    return _hermite(rows[lo], rows[hi], y_lo, y_hi, d_lo, d_hi, p)


@njit(cache=True)
def map_lookup(p_supply, p_delivery, M):
    """(delivered oil flow [m^3/s], air mass flow [kg/s] at the map's supply temperature: the flow
    times the air per oil volume) at supply pressure ``p_supply`` and delivery pressure
    ``p_delivery`` [Pa gauge], from the packed map ``M`` (ConvertorMap.packed): the stall pressure
    linear between the bracketing rows in supply pressure, the rows read at s = p_u / p_u,stall
    and joined by a shape-preserving cubic in supply pressure; zero below the first (zero-flow)
    row, the last row above."""
    nr, ns = int(M[0]), int(M[1])
    rows = M[4:4 + nr]
    stall = M[4 + nr:4 + 2 * nr]
    grid = M[4 + 2 * nr:4 + 2 * nr + ns]
    o = 4 + 2 * nr + ns
    n = nr * ns
    flow, air, d_flow, d_air = M[o:o + n], M[o + n:o + 2 * n], M[o + 2 * n:o + 3 * n], M[o + 3 * n:o + 4 * n]
    if p_supply <= rows[0]:
        return 0.0, 0.0
    if p_supply >= rows[nr - 1]:
        s = p_delivery / stall[nr - 1]
        q = _row_value(flow, d_flow, nr - 1, s, grid, ns)
        return q, q * _row_value(air, d_air, nr - 1, max(s, grid[0]), grid, ns)
    lo = 0
    while rows[lo + 1] < p_supply:
        lo += 1
    w = (p_supply - rows[lo]) / (rows[lo + 1] - rows[lo])
    s = p_delivery / ((1.0 - w) * stall[lo] + w * stall[lo + 1])
    if s >= grid[ns - 1]:
        return 0.0, 0.0
    q = max(0.0, _across_rows(flow, d_flow, rows, nr, lo, s, grid, ns, p_supply))
    ratio = _across_rows(air, d_air, rows, nr, lo, s, grid, ns, p_supply)
    return q, q * ratio


@njit(cache=True)
def _accumulator_joined(V_ao, P):
    """The accumulator's gas pressure [Pa gauge] of ``system._accumulator``, its empty stop
    (slope k_hs) joined to the gas law (slope g at empty) with a continuous slope: over the stop's
    own yield at the precharge, -p_0 / k_hs < V < 0 (a hundredth of a cubic centimetre, nothing
    the drive's accounts see), p = p_0 + m(V) V with the secant slope m going from k_hs to g
    (smoothstep), which keeps the pressure rising with the volume. The detailed convertor crosses
    the kink at every reversal anyway; the mean-value line crosses it slowly, with a stiffness
    that jumps 10^4-fold there, which CVODE's Newton iteration can fail on."""
    p0, k = P[L.K_P_0], P[L.K_K_HS]
    width = max(p0, 1e4) / k
    if V_ao <= -width or V_ao >= 0.0:
        return _accumulator(V_ao, P)
    g = (p0 + P[L.K_P_ATM]) * P[L.K_N_P] / P[L.K_V_A0]  # the gas law's slope at empty
    m = k + (g - k) * smoothstep((V_ao + width) / width)
    return p0 + m * V_ao


@njit(cache=True)
def evaluate_mean_value(t, y, P, dy, qd, sig, M):
    """``system.evaluate``'s contract (the same slots filled) for the mean-value convertor with the
    packed map ``M``. Returns 0, or 1 outside the model's domain."""
    p_atm = P[L.K_P_ATM]
    pu, w, p_supply = y[L.PU], y[L.W], y[L.PS]
    if p_supply <= 0.0:
        return 1
    for i in range(dy.shape[0]):
        dy[i] = 0.0
    for i in range(qd.shape[0]):
        qd[i] = 0.0
    for i in range(sig.shape[0]):
        sig[i] = 0.0
    T_s, R = P[L.K_T_S], P[L.K_R]
    delivery, q_air = map_lookup(p_supply - p_atm, pu, M)
    # another supply temperature at the same pressures (docs/theory/mean_value.md#the-model): the
    # piston's pace goes as (T_s / T_map)^e, e measured by the map's probes (the valves' volume
    # flows go as sqrt(T_s)); the air per oil volume as the supply air's density, 1 / T_s
    pace = (T_s / M[2]) ** M[3]
    delivery *= pace
    q_air *= pace * M[2] / T_s

    # --- HP line, relief, make-up, accumulator, motor: system.evaluate's (docs/theory/line_and_accumulator.md#hp-node)
    D_m = P[L.K_D_M]
    leak_m = (P[L.K_C_IM] + P[L.K_C_EM]) * pu
    q_motor = D_m * w + leak_m
    q_rv = P[L.K_RV_ON] * P[L.K_K_RV] * softplus(pu - P[L.K_P_RV], P[L.K_EPS_RV])
    q_mk = 0.0
    if P[L.K_MK_ON] > 0.5:
        q_mk = check_valve_flow(-pu, P[L.K_A_MK], P[L.K_P_CR_S], P[L.K_C_D], P[L.K_RHO], P[L.K_DP_OPEN],
                                P[L.K_DP_LAM], P[L.K_LEAK_FRAC])
    p_gas = _accumulator_joined(y[L.VACC], P) if P[L.K_ACC_ON] > 0.5 else 0.0
    q_acc = P[L.K_ACC_ON] * P[L.K_G_A] * (pu - p_gas)
    dy[L.PU] = _oil_bulk_modulus(pu, P) / P[L.K_V_U] * (delivery + q_mk - q_motor - q_rv - q_acc)
    dy[L.VACC] = q_acc
    T_fm = stribeck_tanh_friction(w, P[L.K_T_SM], P[L.K_T_CM], 0.0, P[L.K_W_S], P[L.K_W_C])
    torque = D_m * pu
    dy[L.W] = (torque - T_fm) / P[L.K_J]  # replaced by the car's vehicle equation
    dy[L.TH] = w
    dy[L.PS] = -R * T_s / P[L.K_V_SUP] * q_air  # the car adds the regulator's inflow

    qd[L.Q_SUPPLIED_AIR_MASS] = q_air
    qd[L.Q_EXHAUSTED_AIR_MASS] = q_air  # on average the chambers give back what they take
    qd[L.Q_DELIVERED_OIL_VOLUME] = delivery
    qd[L.Q_SUCKED_OIL_VOLUME] = delivery
    qd[L.Q_SWEPT_OIL_VOLUME] = delivery
    qd[L.Q_MOTOR_OIL_VOLUME] = q_motor
    qd[L.Q_MOTOR_LEAKAGE_VOLUME] = leak_m
    qd[L.Q_RELIEF_OIL_VOLUME] = q_rv
    qd[L.Q_MAKEUP_OIL_VOLUME] = q_mk
    qd[L.Q_HYDRAULIC_WORK] = torque * w
    qd[L.Q_SHAFT_WORK] = (torque - T_fm) * w

    sig[L.O_AIR_MASS_1] = y[L.P1] * (P[L.K_V_P0] + P[L.K_A_P1] * y[L.X]) / (R * y[L.T1])
    sig[L.O_AIR_MASS_2] = y[L.P2] * (P[L.K_V_P0] + P[L.K_A_P2] * (P[L.K_L] - y[L.X])) / (R * y[L.T2])
    sig[L.O_SUPPLY_MASS_FLOW] = q_air
    sig[L.O_EXHAUST_MASS_FLOW] = q_air
    sig[L.O_DELIVERY_FLOW] = delivery
    sig[L.O_RELIEF_FLOW] = q_rv
    sig[L.O_MAKEUP_FLOW] = q_mk
    sig[L.O_ACCUMULATOR_FLOW] = q_acc
    sig[L.O_ACCUMULATOR_GAS_PRESSURE] = p_gas
    sig[L.O_MOTOR_FLOW] = q_motor
    sig[L.O_MOTOR_LEAKAGE_FLOW] = leak_m
    sig[L.O_OUTPUT_TORQUE] = torque
    sig[L.O_SHAFT_TORQUE] = torque - T_fm
    sig[L.O_SWEPT_FLOW] = delivery
    if math.isnan(delivery):
        return 1
    return 0
