"""The quasi-static HP line of the mean-value car (docs/theory/mean_value.md#the-quasi-static-line).

With the cycle-averaged convertor the line's pressure is no longer driven by strokes and reversals,
only by the balance of slow flows: the convertor's mean delivery, the motor's draw, the relief and
the make-up valve. The line's own compliance (V_u / beta) and the accumulator's, charged through
its inlet conductance, answer those flows within a tenth of a millisecond and a few milliseconds;
nothing the car does is that fast, so the pressure is taken where the flows balance, at every
evaluation, instead of being integrated. (As a state it limited two of the mean-value car's
solver steps in three: CVODE followed that fast mode through every change of the driver's
demand.)

The balance is strictly decreasing in the pressure (the delivery falls and the make-up flow
closes as it rises, the relief and the motor's leakage grow), so it has one root, found by
Newton's method with the balance's exact slope (the map's cubics and the valves' laws are
differentiated, not differenced) inside a bracket it narrows as it goes; it starts from the same
point at every call, so the right-hand side stays a function of the state (docs/solver.md).
"""
import math

from numba import njit

from alpc.model import layout as L
from alpc.model import vehicle_layout as V
from alpc.model.mean_value_lookup import map_delivery, stall_pressure
from alpc.physics.hydraulics import check_valve_flow, check_valve_flow_slope
from alpc.physics.motor_losses import leakage_coefficient
from alpc.physics.smooth import softplus, softplus_slope

LINE_PRESSURE_TOLERANCE = 1e-3  # [Pa] Newton's last step (of MPa pressures)
MAX_ITERATIONS = 200  # a safeguard only: Newton takes 3-6, bisection of a 10 MPa bracket 34
START = 0.7  # [-] of the stall pressure: of starts 0.3-0.995, the fewest evaluations on a drive's states


@njit(cache=True)
def line_outflows(pu, w, d_l, P):
    """(relief, make-up, motor leakage) [m^3/s] at line pressure ``pu`` [Pa gauge]: the valves'
    laws of ``system.evaluate`` and the car's motor leakage on its share ``d_l`` of the line."""
    q_rv = P[L.K_RV_ON] * P[L.K_K_RV] * softplus(pu - P[L.K_P_RV], P[L.K_EPS_RV])
    q_mk = 0.0
    if P[L.K_MK_ON] > 0.5:
        q_mk = check_valve_flow(-pu, P[L.K_A_MK], P[L.K_P_CR_S], P[L.K_C_D], P[L.K_RHO], P[L.K_DP_OPEN],
                                P[L.K_DP_LAM], P[L.K_LEAK_FRAC])
    return q_rv, q_mk, d_l * _leakage_coefficient(P) * pu


@njit(cache=True)
def _leakage_coefficient(P):
    return leakage_coefficient(P[L.K_D_M], P[V.K_MU_OIL], P[V.K_SLIP_M], P[L.K_C_IM] + P[L.K_C_EM], P[V.K_LOSS_MD])


@njit(cache=True)
def line_inflow(pu, p_supply, w, d_l, P, M, pace):
    """(the line's net inflow [m^3/s] at pressure ``pu``, its slope in ``pu`` [m^3/(s Pa)]): the
    map's delivery at supply pressure ``p_supply`` [Pa gauge] times ``pace``, plus make-up, less
    relief and the motor's draw on its share ``d_l`` of the line (``d_l`` D_m omega plus its
    leakage)."""
    q_rv, q_mk, leak = line_outflows(pu, w, d_l, P)
    delivery, delivery_slope = map_delivery(p_supply, pu, M)
    slope = pace * delivery_slope - d_l * _leakage_coefficient(P)
    slope -= P[L.K_RV_ON] * P[L.K_K_RV] * softplus_slope(pu - P[L.K_P_RV], P[L.K_EPS_RV])
    if P[L.K_MK_ON] > 0.5:
        slope -= check_valve_flow_slope(-pu, P[L.K_A_MK], P[L.K_P_CR_S], P[L.K_C_D], P[L.K_RHO], P[L.K_DP_OPEN],
                                        P[L.K_DP_LAM], P[L.K_LEAK_FRAC])
    return delivery * pace + q_mk - q_rv - d_l * P[L.K_D_M] * w - leak, slope


@njit(cache=True)
def cavitation_pressure(P):
    """[Pa gauge] the lowest pressure the oil reaches: its vapour pressure with the entrained-air
    law, absolute zero with the older guard (docs/theory/hydraulic_chamber.md)."""
    if P[L.K_CAV_AIR] > 0.5:
        return P[L.K_P_VAP] - P[L.K_P_ATM]
    return -P[L.K_P_ATM]


@njit(cache=True)
def line_pressure(p_supply, w, d_l, P, M, pace):
    """[Pa gauge] the line pressure where :func:`line_inflow` is zero.

    Newton's method from START times the convertor's stall pressure at this supply, kept inside
    the bracket its own evaluations give (the inflow falls with the pressure: a positive one is
    below the root, a negative one above). A step that would leave the bracket, or a slope that is
    not negative (the map's flat end, where it delivers nothing and only the leakage slopes), takes
    the secant through the bracket's ends instead (false position, with Illinois' rule against an
    end that stays put), or evaluates the lower end where it has no value yet. The bracket starts
    at the stall pressure (no delivery above it) and the oil's cavitation pressure
    (:func:`cavitation_pressure`): where the motor draws more than reaches the line even there (no
    make-up valve, or one too small), the line cavitates and stands at that pressure, as the
    detailed line's bulk modulus, falling to zero there, makes it. Ends when Newton's step is
    below LINE_PRESSURE_TOLERANCE; where even the stall pressure leaves an inflow (no leakage, no
    draw, no relief) the line stands at the stall pressure."""
    hi = stall_pressure(p_supply, M)
    lo = floor = cavitation_pressure(P)
    f_lo = f_hi = math.nan
    x = START * hi
    kept = 0  # > 0: the last evaluations all moved the upper end (< 0: the lower)
    for _ in range(MAX_ITERATIONS):
        f, slope = line_inflow(x, p_supply, w, d_l, P, M, pace)
        if f == 0.0:
            return x
        if f > 0.0:
            lo, f_lo = x, f
            kept = min(kept, 0) - 1
        else:
            if x <= floor:
                return floor  # the motor draws more than reaches the line even there: it cavitates
            hi, f_hi = x, f
            kept = max(kept, 0) + 1
        if slope < 0.0:
            step = -f / slope
            if abs(step) < LINE_PRESSURE_TOLERANCE:
                return max(x + step, floor)
            if lo < x + step < hi:
                x += step
                continue
        if hi - lo < LINE_PRESSURE_TOLERANCE:
            return 0.5 * (lo + hi)
        if math.isnan(f_lo):  # the floor not evaluated yet: there, or below it, is the root
            x = floor
            continue
        if math.isnan(f_hi):
            x = 0.5 * (lo + hi)
            continue
        # false position, the end that stayed put weighted down (Illinois) so it is not stuck
        if kept >= 2:
            f_lo *= 0.5
        elif kept <= -2:
            f_hi *= 0.5
        x_new = lo - f_lo * (hi - lo) / (f_hi - f_lo)
        x = x_new if lo < x_new < hi else 0.5 * (lo + hi)
    return x
