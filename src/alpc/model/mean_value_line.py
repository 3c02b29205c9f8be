"""The quasi-static HP line of the mean-value car (docs/theory/mean_value.md#the-quasi-static-line).

With the cycle-averaged convertor the line's pressure is no longer driven by strokes and reversals,
only by the balance of slow flows: the convertor's mean delivery, the motor's draw, the relief and
the make-up valve. The line's own compliance (V_u / beta) and the accumulator's, charged through
its inlet conductance, answer those flows within 0.1 ms and a few ms; nothing the car does is that
fast, so the pressure is taken where the flows balance, at every evaluation, instead of being
integrated. As a state it cost the mean-value car two solver steps in three: CVODE follows
a mode of a few milliseconds through every change of the driver's command.

The balance is strictly decreasing in the pressure (the delivery falls and the make-up flow
closes as it rises, the relief and the motor's leakage grow), so it has one root, found by
Brent's method on a bracket that depends on the arguments alone: the right-hand side stays a
function of the state (docs/solver.md).
"""
import math

from numba import njit

from alpc.model import layout as L
from alpc.model import vehicle_layout as V
from alpc.model.mean_value_lookup import map_delivery, stall_pressure
from alpc.physics.hydraulics import check_valve_flow
from alpc.physics.motor_losses import motor_losses
from alpc.physics.smooth import softplus

LINE_PRESSURE_TOLERANCE = 1e-3  # [Pa] bracket width at which the root is taken (of MPa pressures)
MAX_ITERATIONS = 100  # Brent's method on a bracket of 10 MPa needs about ten


@njit(cache=True)
def line_outflows(pu, w, d_l, P):
    """(relief, make-up, motor leakage) [m^3/s] at line pressure ``pu`` [Pa gauge]: the valves'
    laws of ``system.evaluate`` and the car's motor leakage on its share ``d_l`` of the line."""
    q_rv = P[L.K_RV_ON] * P[L.K_K_RV] * softplus(pu - P[L.K_P_RV], P[L.K_EPS_RV])
    q_mk = 0.0
    if P[L.K_MK_ON] > 0.5:
        q_mk = check_valve_flow(-pu, P[L.K_A_MK], P[L.K_P_CR_S], P[L.K_C_D], P[L.K_RHO], P[L.K_DP_OPEN],
                                P[L.K_DP_LAM], P[L.K_LEAK_FRAC])
    leak = d_l * motor_losses(w, pu, P[L.K_D_M], P[V.K_MU_OIL], P[V.K_SLIP_M], P[V.K_VISC_M], P[V.K_COUL_M],
                              P[L.K_C_IM] + P[L.K_C_EM], P[L.K_T_SM], P[L.K_T_CM], P[L.K_W_S], P[L.K_W_C],
                              P[V.K_LOSS_MD])[0]
    return q_rv, q_mk, leak


@njit(cache=True)
def line_inflow(pu, p_supply, w, d_l, P, M, pace):
    """The line's net inflow [m^3/s] at pressure ``pu``: the map's delivery at supply pressure
    ``p_supply`` [Pa gauge] times ``pace``, plus make-up, less relief and the motor's draw on its
    share ``d_l`` of the line (``d_l`` D_m omega plus its leakage)."""
    q_rv, q_mk, leak = line_outflows(pu, w, d_l, P)
    return map_delivery(p_supply, pu, M) * pace + q_mk - q_rv - d_l * P[L.K_D_M] * w - leak


@njit(cache=True)
def line_pressure(p_supply, w, d_l, P, M, pace):
    """[Pa gauge] the line pressure where :func:`line_inflow` is zero.

    The bracket: at zero gauge, then up to the convertor's stall pressure at this supply (no
    delivery above it) or down towards vacuum, where the make-up valve feeds the line; where even
    the stall pressure leaves an inflow (no leakage, no draw, no relief) the line stands at it.
    Brent's method (inverse quadratic interpolation, secant or bisection at each step) ends on a
    bracket narrower than LINE_PRESSURE_TOLERANCE."""
    a, fa = 0.0, line_inflow(0.0, p_supply, w, d_l, P, M, pace)
    if fa > 0.0:
        b = stall_pressure(p_supply, M)
        fb = line_inflow(b, p_supply, w, d_l, P, M, pace)
        if fb >= 0.0:
            return b
    else:
        b, fb = a, fa
        a = -0.5 * P[L.K_P_ATM]
        fa = line_inflow(a, p_supply, w, d_l, P, M, pace)
        while fa <= 0.0:
            if a < -100.0 * P[L.K_P_ATM]:
                return a  # the motor draws more than the make-up valve can feed at any pressure
            a *= 2.0
            fa = line_inflow(a, p_supply, w, d_l, P, M, pace)
    # Brent (1973), "Algorithms for minimization without derivatives", ch. 4: b is the best
    # estimate, [b, c] brackets the root, a is the previous b
    c, fc = a, fa
    d = e = b - a
    for _ in range(MAX_ITERATIONS):
        if (fb > 0.0) == (fc > 0.0):
            c, fc = a, fa
            d = e = b - a
        if abs(fc) < abs(fb):
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        tol = 4.0e-16 * abs(b) + 0.5 * LINE_PRESSURE_TOLERANCE
        m = 0.5 * (c - b)
        if abs(m) <= tol or fb == 0.0:
            return b
        if abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:  # secant
                p, q = 2.0 * m * s, 1.0 - s
            else:  # inverse quadratic interpolation
                q, r = fa / fc, fb / fc
                p = s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                q = -q
            else:
                p = -p
            if 2.0 * p < min(3.0 * m * q - abs(tol * q), abs(e * q)):
                e, d = d, p / q
            else:
                d = e = m
        else:
            d = e = m
        a, fa = b, fb
        b += d if abs(d) > tol else math.copysign(tol, m)
        fb = line_inflow(b, p_supply, w, d_l, P, M, pace)
    return b
