"""The car's hydraulic motor losses (docs/theory/vehicle.md#motor-losses): the form of Wilson and of
McCandlish and Dorey (1984, Proc. IMechE 198B, 165-174), as the OpenHydraulics library writes it,

    leakage  Q_l = C_s D dp / mu                 (laminar, proportional to pressure over viscosity)
    torque   T_l = C_v mu D omega                (viscous, proportional to speed)
               + C_f D dp tanh(omega / omega_c)  (Coulomb, proportional to pressure)
               + T_0(omega)                       (the set's breakout and Coulomb torque, Stribeck)

with D [m^3/rad] the displacement per radian, or the paper's motor (constant leakage
coefficients C_im + C_em, and T_0 alone). One implementation for the compiled car and for the
efficiency map.
"""
import math

from numba import njit

from alpc.physics.friction import stribeck_tanh_friction


@njit(cache=True)
def motor_losses(omega, dp, displacement, viscosity, slip, viscous, coulomb, leak_coefficient, breakout, coulomb_torque,
                 stribeck_speed, regularisation_speed, mccandlish_dorey):
    """(leakage [m^3/s], loss torque [N m]) of the motor at speed ``omega`` [rad/s] and pressure
    ``dp`` [Pa] across it; ``mccandlish_dorey`` > 0.5 selects that model, else the paper's
    (``leak_coefficient`` [m^3/(s Pa)]).

    >>> leak, torque = motor_losses(300.0, 5e6, 4e-6, 0.028, 1.8e-9, 6e4, 0.007, 0.0, 0.5, 0.3, 2.5, 0.5, 1.0)
    >>> round(leak * 6e4, 3), round(torque, 3)   # L/min and N m: a 25 cm^3 motor at 2860 r/min, 5 MPa
    (0.077, 2.456)
    """
    base = stribeck_tanh_friction(omega, breakout, coulomb_torque, 0.0, stribeck_speed, regularisation_speed)
    if mccandlish_dorey > 0.5:
        leak = slip * displacement * dp / viscosity
        torque = (base + viscous * viscosity * displacement * omega
                  + coulomb * displacement * max(dp, 0.0) * math.tanh(omega / regularisation_speed))
        return leak, torque
    return leak_coefficient * dp, base


@njit(cache=True)
def leakage_coefficient(displacement, viscosity, slip, leak_coefficient, mccandlish_dorey):
    """[m^3/(s Pa)] :func:`motor_losses`' leakage per pressure, C_s D / mu or the paper's
    C_im + C_em (``leak_coefficient``): both laws are laminar, so the leakage is this times the
    pressure (to rounding; tests/unit/test_line_slopes.py)."""
    if mccandlish_dorey > 0.5:
        return slip * displacement / viscosity
    return leak_coefficient


def efficiency_map(pset, speeds, pressures):
    """(volumetric, mechanical, total) efficiency arrays [-] of the car's motor driving at the
    ``speeds`` [rad/s] (rows) and ``pressures`` [Pa] (columns): D omega / Q, T_sh / (D dp) and
    their product, with the parameter set's loss model (NaN where the motor cannot drive)."""
    import numpy as np

    D = pset["motor.displacement"] / (2.0 * math.pi)
    md = 1.0 if pset["motor.loss_model"] == "mccandlish_dorey" else 0.0
    leak_c = pset["motor.internal_leakage"] + pset["motor.external_leakage"]
    W, Pr = np.meshgrid(np.asarray(speeds, float), np.asarray(pressures, float), indexing="ij")
    vol = np.full(W.shape, np.nan)
    mech = np.full(W.shape, np.nan)
    for idx in np.ndindex(W.shape):
        w, p = W[idx], Pr[idx]
        if w <= 0.0 or p <= 0.0:
            continue
        leak, torque = motor_losses(w, p, D, pset["hydraulics.oil_viscosity"], pset["motor.slip_coefficient"],
                                    pset["motor.viscous_coefficient"], pset["motor.friction_coefficient"], leak_c,
                                    pset["motor.breakout_torque"], pset["motor.coulomb_torque"],
                                    pset["motor.stribeck_speed"], pset["motor.regularisation_speed"], md)
        vol[idx] = D * w / (D * w + leak)
        mech[idx] = (D * p - torque) / (D * p)
    total = np.where(mech > 0.0, vol * mech, np.nan)
    return vol, np.where(mech > 0.0, mech, np.nan), total
