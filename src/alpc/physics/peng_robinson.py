"""alpc 0.2's tank air: Peng-Robinson with a constant volume translation, kept as
``tank.gas_model = "peng-robinson"`` so that the car of 0.2 (tests/data/baseline/city-car-0.2.toml)
drives as it did (docs/theory/vehicle.md#real-gas-the-reference-equation-of-state-of-air). The city car
uses the reference equation of state (alpc.physics.real_gas); this one is 1.4 % off in density and up
to 2.2 K off in the regulator's outlet temperature against CoolProp.

Per unit mass, with v = 1/rho shifted by ``VOLUME_SHIFT`` s (v_PR = v - s, Peneloux's idea):

    p = R T/(v_PR - b) - a alpha(T)/(v_PR^2 + 2 b v_PR - b^2),
    a = 0.45724 R^2 T_c^2/p_c,  b = 0.07780 R T_c/p_c,
    alpha = (1 + k (1 - sqrt(T/T_c)))^2,  k = 0.37464 + 1.54226 omega - 0.26992 omega^2,

with L = ln((v_PR + (1 + sqrt 2) b)/(v_PR + (1 - sqrt 2) b))/(2 sqrt 2 b): u - u_ig = a (T alpha' - alpha) L,
s - s_ig = R ln((v_PR - b)/v) + a alpha' L, c_v = c_v0 + T a alpha'' L. Air as a pseudo-pure fluid:
T_c = 132.5 K, p_c = 3.786 MPa, omega = 0.035 [L]; s = 1.2e-4 m^3/kg [C, fitted to CoolProp over
0.1-35 MPa, 220-320 K].
"""
import math

from numba import njit

TC, PC, OMEGA = 132.5, 3.786e6, 0.035   # [K], [Pa], [-] [L]
VOLUME_SHIFT = 1.2e-4                   # [m^3/kg] [C]
_SQRT2 = math.sqrt(2.0)


@njit(cache=True)
def peng_robinson_point(density, temperature, gas_constant, cv_ideal):
    """(p [Pa], u - u_ig [J/kg], s - s_ig [J/(kg K)], c_v [J/(kg K)], (dp/drho)_T, (dp/dT)_rho) of
    the shifted Peng-Robinson air at ``density`` [kg/m^3] and ``temperature`` [K].

    >>> p, du, ds, cv, dpdrho, dpdT = peng_robinson_point(300.0, 293.15, 287.0, 717.5)
    >>> round(p / 1e6, 2), round(du / (717.5 * 293.15), 2)   # 27 MPa: attraction lowers u by a quarter
    (27.18, -0.24)
    """
    R, T = gas_constant, temperature
    a = 0.45724 * R * R * TC * TC / PC
    b = 0.07780 * R * TC / PC
    k = 0.37464 + 1.54226 * OMEGA - 0.26992 * OMEGA ** 2
    v = 1.0 / density
    v_pr = v - VOLUME_SHIFT
    sq = math.sqrt(T / TC)
    alpha = (1.0 + k * (1.0 - sq)) ** 2
    dalpha = -k * (1.0 + k * (1.0 - sq)) / math.sqrt(T * TC)      # d alpha / dT
    d2alpha = 0.5 * k * (1.0 + k) / (math.sqrt(TC) * T ** 1.5)    # d2 alpha / dT2
    denominator = v_pr * v_pr + 2.0 * b * v_pr - b * b
    p = R * T / (v_pr - b) - a * alpha / denominator
    dpdT = R / (v_pr - b) - a * dalpha / denominator
    dpdv = -R * T / (v_pr - b) ** 2 + a * alpha * (2.0 * v_pr + 2.0 * b) / denominator ** 2
    log_term = math.log((v_pr + (1.0 + _SQRT2) * b) / (v_pr + (1.0 - _SQRT2) * b)) / (2.0 * _SQRT2 * b)
    du = a * (T * dalpha - alpha) * log_term
    ds = R * math.log((v_pr - b) / v) + a * dalpha * log_term
    cv = cv_ideal + T * a * d2alpha * log_term
    return p, du, ds, cv, -dpdv / (density * density), dpdT
