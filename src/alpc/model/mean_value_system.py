"""The mean-value convertor (docs/theory/mean_value.md): in place of the convertor's
``system.evaluate`` in the car, the cycle-averaged delivered oil flow and air mass flow from the
map (:mod:`alpc.models.mean_value_map`) at the supply-line and delivery-line pressures, with the
delivery line, accumulator, relief and make-up valves and the motor's law of ``system.evaluate``.

The piston, its air chambers and its oil chambers are not integrated: their states hold their
initial values (derivatives zero), so the valve never reverses and there is no pulsation.
"""
import math

from numba import njit

from alpc.model import layout as L
from alpc.model.mean_value_line import line_outflows
from alpc.model.mean_value_lookup import map_lookup
from alpc.physics.friction import stribeck_tanh_friction


@njit(cache=True)
def evaluate_mean_value(t, y, P, dy, qd, sig, M, pu, pace):
    """``system.evaluate``'s contract (the same slots filled) for the mean-value convertor with the
    packed map ``M``, the quasi-static line pressure ``pu`` [Pa gauge] and the piston's ``pace``
    (:func:`supply_pace`). Returns 0, or 1 outside the model's domain."""
    w, p_supply = y[L.W], y[L.PS]
    if p_supply <= 0.0:
        return 1
    for i in range(dy.shape[0]):
        dy[i] = 0.0
    for i in range(qd.shape[0]):
        qd[i] = 0.0
    for i in range(sig.shape[0]):
        sig[i] = 0.0
    T_s, R = P[L.K_T_S], P[L.K_R]
    delivery, q_air = map_lookup(p_supply - P[L.K_P_ATM], pu, M)
    delivery *= pace
    q_air *= pace * M[2] / T_s  # (the air per oil volume goes as the supply air's density)
    q_rv, q_mk, leak_m = line_outflows(pu, w, 1.0, P)

    # --- the motor on the line (the car replaces its law with the regeneration's shares)
    D_m = P[L.K_D_M]
    q_motor = D_m * w + leak_m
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
    sig[L.O_MOTOR_FLOW] = q_motor
    sig[L.O_MOTOR_LEAKAGE_FLOW] = leak_m
    sig[L.O_OUTPUT_TORQUE] = torque
    sig[L.O_SHAFT_TORQUE] = torque - T_fm
    sig[L.O_SWEPT_FLOW] = delivery
    if math.isnan(delivery):
        return 1
    return 0


@njit(cache=True)
def supply_pace(T_s, M):
    """The piston's pace at supply temperature ``T_s`` relative to the map's, (T_s / T_map)^e
    (docs/theory/mean_value.md#the-model): the map's delivery and air use at another supply
    temperature are its values times the pace, the air's also times T_map / T_s (its density)."""
    return (T_s / M[2]) ** M[3]
