"""The residual Helmholtz energy of air as a pseudo-pure fluid, from the reference equation of state
of Lemmon, Jacobsen, Penoncello and Friend (2000), J. Phys. Chem. Ref. Data 29(3), 331-385
(docs/theory/vehicle.md#real-gas-the-reference-equation-of-state-of-air).

A cubic equation cannot give air's residual enthalpy at 5-20 MPa to better than about 2 K of
throttling temperature; the reference equation is fitted to the measured data within their
uncertainty (density about 0.1 %, heat capacities about 1 %). Its residual part, in the reduced
density delta = rho/rho_r and inverse temperature tau = T_r/T,

    alpha_r(delta, tau) = sum_k N_k delta^d_k tau^t_k exp(-delta^l_k)    (the factor is 1 where l_k = 0),

is all that alpc takes from it: the ideal-gas part stays alpc's own (alpc.physics.real_gas).
The coefficients below are the published ones (read here from the public fluid file of CoolProp,
dev/fluids/Air.json, which cites the same paper; no code is taken from it). The reducing constants are
the paper's maxcondentherm, its critical point is T = 132.5306 K, p = 3.786 MPa.
"""
import math

import numpy as np
from numba import njit

REDUCING_TEMPERATURE = 132.6312          # [K]       T_r [L]
REDUCING_MOLAR_DENSITY = 10447.7         # [mol/m^3] rho_r [L]
MOLAR_MASS = 0.0289586                   # [kg/mol]  [L]
REDUCING_DENSITY = REDUCING_MOLAR_DENSITY * MOLAR_MASS  # [kg/m^3] about 302.55
CRITICAL_TEMPERATURE = 132.5306          # [K]  [L]
CRITICAL_PRESSURE = 3.786e6              # [Pa] [L]

N = np.array([0.118160747229, 0.713116392079, -1.61824192067, 0.0714140178971, -0.0865421396646,
              0.134211176704, 0.0112626704218, -0.0420533228842, 0.0349008431982, 0.000164957183186,
              -0.101365037912, -0.17381369097, -0.0472103183731, -0.0122523554253, -0.146629609713,
              -0.0316055879821, 0.000233594806142, 0.0148287891978, -0.00938782884667])
D = np.array([1.0, 1.0, 1.0, 2.0, 3.0, 3.0, 4.0, 4.0, 4.0, 6.0, 1.0, 3.0, 5.0, 6.0, 1.0, 3.0, 11.0, 1.0, 3.0])
T_EXP = np.array([0.0, 0.33, 1.01, 0.0, 0.0, 0.15, 0.0, 0.2, 0.35, 1.35, 1.6, 0.8, 0.95, 1.25, 3.6, 6.0, 3.25,
                  3.5, 15.0])
L_EXP = np.array([0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 3, 3])


@njit(cache=True)
def _term(sums, k, monomial, delta_l):
    """``sums`` (alpha_r and its five scaled derivatives) plus row ``k``'s term, whose
    delta^d tau^t exp(-delta^l) is ``monomial`` and delta^l is ``delta_l`` (0 without exponential)."""
    f = N[k] * monomial
    d, t, l = D[k], T_EXP[k], L_EXP[k]
    g = d - l * delta_l
    return (sums[0] + f, sums[1] + g * f, sums[2] + t * f, sums[3] + (g * (g - 1.0) - l * l * delta_l) * f,
            sums[4] + t * (t - 1.0) * f, sums[5] + t * g * f)


@njit(cache=True)
def residual_helmholtz(delta, tau):
    """The residual reduced Helmholtz energy alpha_r and its scaled derivatives at ``delta`` and
    ``tau`` (both > 0): (alpha_r, delta a_d, tau a_t, delta^2 a_dd, tau^2 a_tt, delta tau a_dt),
    where a_d = d alpha_r/d delta and so on. Scaled so that each term's derivative is the term
    times a polynomial in its exponents: for f = N delta^d tau^t exp(-delta^l) and g = d - l delta^l,
    delta f_d = g f, delta^2 f_dd = (g (g - 1) - l^2 delta^l) f, tau f_t = t f,
    tau^2 f_tt = t (t - 1) f, delta tau f_dt = t g f.

    >>> a = residual_helmholtz(1e-6, 1.0)   # the dilute gas: alpha_r = delta B rho_r, linear in delta
    >>> round(a[1] / a[0], 6)
    1.0
    """
    # the monomials delta^d tau^t exp(-delta^l) from seven transcendental calls: every t of the
    # table but 0.33 and 1.01 is an integer plus a multiple of 0.05, so powers of x = tau^0.05
    # and tau give them by multiplication (an exp(d ln delta + t ln tau) per term costs three times as much)
    log_tau = math.log(tau)
    x = math.exp(0.05 * log_tau)
    x2 = x * x
    x3 = x2 * x
    x4 = x2 * x2
    x5 = x4 * x
    x7 = x4 * x3
    x10 = x5 * x5
    x12 = x10 * x2
    x16 = x12 * x4
    x19 = x16 * x3
    t3 = tau * tau * tau
    t6 = t3 * t3
    d2 = delta * delta
    d3 = d2 * delta
    d4 = d2 * d2
    d5 = d4 * delta
    d6 = d3 * d3
    e1, e2, e3 = math.exp(-delta), math.exp(-d2), math.exp(-d3)
    # one call per term with its row of the table: unrolled, so that the compiler folds each row's
    # exponents into constants (a loop over the rows costs twice the whole evaluation)
    s = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    s = _term(s, 0, delta, 0.0)
    s = _term(s, 1, delta * math.exp(0.33 * log_tau), 0.0)
    s = _term(s, 2, delta * tau * math.exp(0.01 * log_tau), 0.0)
    s = _term(s, 3, d2, 0.0)
    s = _term(s, 4, d3, 0.0)
    s = _term(s, 5, d3 * x3, 0.0)
    s = _term(s, 6, d4, 0.0)
    s = _term(s, 7, d4 * x4, 0.0)
    s = _term(s, 8, d4 * x7, 0.0)
    s = _term(s, 9, d6 * tau * x7, 0.0)
    s = _term(s, 10, delta * tau * x12 * e1, delta)
    s = _term(s, 11, d3 * x16 * e1, delta)
    s = _term(s, 12, d5 * x19 * e1, delta)
    s = _term(s, 13, d6 * tau * x5 * e1, delta)
    s = _term(s, 14, delta * t3 * x12 * e2, d2)
    s = _term(s, 15, d3 * t6 * e2, d2)
    s = _term(s, 16, d6 * d5 * t3 * x5 * e2, d2)
    s = _term(s, 17, delta * t3 * x10 * e3, d3)
    s = _term(s, 18, d3 * t6 * t6 * t3 * e3, d3)
    return s
