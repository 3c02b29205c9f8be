"""From a validated parameter set and a drive cycle to the car's buffer and initial state
(docs/theory/vehicle.md). The convertor's part is ``derived.pack`` unchanged except where the car
takes over: the supply line is the dynamic one, fed by the tank regulator (the convertor's own
regulator area is zero), and the test station's load (damping, spring, external torque) is gone;
``load.inertia`` stays as the motor's own inertia."""
from __future__ import annotations

import math

import numpy as np

from alpc.model import layout as L
from alpc.model import vehicle_layout as V
from alpc.model.derived import derived_quantities, initial_state, pack
from alpc.parameters import auto
from alpc.physics.real_gas import GAS_MODELS, density_from_pressure

GRAVITY = 9.80665          # [m/s^2]
SPEED_WIDTH = 0.1          # [m/s]  tanh width of rolling resistance and brakes near standstill [A]
COMMAND_BAND = 0.02        # [-]    u over which the set pressure joins the minimum set pressure [A]
REGEN_PRESSURE_BAND = 0.5e6  # [Pa] regeneration: band over which charging stops below the rating and the
#                              accumulator hands the motor over to the convertor [A]
REGEN_MIN_SPEED = 1.0      # [m/s]  below it the friction brake alone stops the car [A]
REGEN_EMPTY_VOLUME = 0.05e-3  # [m^3] oil volume over which an emptying accumulator hands over [A]


def tank_wall_area(pset) -> float:
    """[m^2] given, or a cylinder of length 3 D holding tank.volume: A = 3.5 pi D^2."""
    return auto.resolve(pset.values, "tank.wall_area")


def equivalent_mass(pset) -> float:
    """m_eq = m_v (1 + k_rot) + J_m i_g^2 / r_w^2 [kg]."""
    i_g, r_w = pset["drivetrain.gear_ratio"], pset["vehicle.wheel_radius"]
    return pset["vehicle.mass"] * (1.0 + pset["vehicle.rotating_mass_fraction"]) + pset["load.inertia"] * i_g ** 2 / r_w ** 2


def max_wheel_force(pset) -> float:
    """F_max [N]: wheel force at the maximum set pressure at low speed (static intensification
    less piston static friction, less the motor's breakout torque)."""
    d = derived_quantities(pset)
    p_u = (pset["regulator.max_set_pressure"] * d["A_p1"] - pset["friction.static"]) / (2.0 * d["A_h2"])
    torque = d["D_m"] * p_u - pset["motor.breakout_torque"]
    return pset["drivetrain.efficiency"] * pset["drivetrain.gear_ratio"] * torque / pset["vehicle.wheel_radius"]


def initial_tank_mass(pset) -> float:
    """[kg] air in the full tank at tank.initial_pressure (gauge) and ambient temperature."""
    p = pset["tank.initial_pressure"] + pset["ambient.pressure"]
    rho = density_from_pressure(p, pset["ambient.temperature"], pset["gas.gas_constant"],
                                GAS_MODELS[pset["tank.gas_model"]])
    return rho * pset["tank.volume"]


def tank_diameter(pset) -> float:
    """[m] the inner diameter of a cylinder of length 3 D holding tank.volume (the wall's free
    convection takes it as its length scale)."""
    return (4.0 * pset["tank.volume"] / (3.0 * math.pi)) ** (1.0 / 3.0)


def pack_vehicle(pset, cycle_time, cycle_speed, drive_on: bool = True, cycle_grade=None,
                 convertor_map=None) -> np.ndarray:
    """The whole buffer (vehicle_layout) for ``pset`` on the cycle (time [s], speed [m/s], grade
    angle [rad] or None for a flat cycle); with ``convertor_map`` (a packed
    :class:`~alpc.models.mean_value_map.ConvertorMap`) the mean-value convertor, its map after the
    cycle."""
    conv = pack(pset)
    conv[L.K_REG_ON] = 1.0
    conv[L.K_S_REG] = 0.0  # the tank regulator (below) feeds the line instead
    conv[L.K_P_S] = pset["ambient.pressure"] + pset["regulator.max_set_pressure"]
    conv[L.K_B] = conv[L.K_G] = conv[L.K_T_L] = 0.0
    car = dict(
        V_t=pset["tank.volume"], hA_t=pset["tank.heat_transfer_coefficient"] * tank_wall_area(pset),
        real_gas=GAS_MODELS[pset["tank.gas_model"]],
        S_reg_max=pset["regulator.max_area"], dp_band=pset["regulator.band"],
        p_set_max=pset["regulator.max_set_pressure"], p_set_min=pset["regulator.min_set_pressure"],
        m_v=pset["vehicle.mass"], m_eq=equivalent_mass(pset), CdA=pset["vehicle.drag_area"],
        C_rr=pset["vehicle.rolling_resistance"], r_w=pset["vehicle.wheel_radius"], grade=pset["vehicle.grade"],
        i_g=pset["drivetrain.gear_ratio"], eta_g=pset["drivetrain.efficiency"], rho_air=pset["ambient.air_density"],
        g_n=GRAVITY, F_brake_max=pset["brake.max_force"], K_p=pset["driver.proportional_gain"],
        K_i=pset["driver.integral_gain"], K_ff=pset["driver.feedforward_gain"], F_max=max_wheel_force(pset),
        v_floor=SPEED_WIDTH, u_band=COMMAND_BAND, drive_on=1.0 if drive_on else 0.0,
        isenthalpic=1.0 if pset["regulator.thermal_model"] == "isenthalpic" else 0.0,
        eps_hx=pset["regulator.heat_exchanger_effectiveness"],
        wall_lumped=1.0 if pset["tank.wall_model"] == "lumped" else 0.0,
        C_wall=pset["tank.wall_mass"] * pset["tank.wall_specific_heat"], D_t=tank_diameter(pset),
        A_t=tank_wall_area(pset), f_in=pset["tank.inner_convection_factor"], f_out=pset["tank.outer_convection_factor"],
        loss_md=1.0 if pset["motor.loss_model"] == "mccandlish_dorey" else 0.0,
        slip_m=pset["motor.slip_coefficient"], visc_m=pset["motor.viscous_coefficient"],
        coul_m=pset["motor.friction_coefficient"], mu_oil=pset["hydraulics.oil_viscosity"],
        regen_on=1.0 if pset["regeneration.enabled"] else 0.0, p_r0=pset["regeneration.precharge"],
        V_r0=pset["regeneration.gas_volume"], p_r_max=pset["regeneration.max_pressure"],
        n_r=pset["regeneration.polytropic_exponent"], dp_rv=pset["regeneration.valve_pressure_drop"],
        p_band_r=REGEN_PRESSURE_BAND, v_regen=REGEN_MIN_SPEED, V_r_min=REGEN_EMPTY_VOLUME,
        n_cycle=float(len(cycle_time)),
        n_map=0.0 if convertor_map is None else float(len(convertor_map)),
    )
    t = np.asarray(cycle_time, float)
    v = np.asarray(cycle_speed, float)
    a = np.gradient(v, t) if len(t) > 2 else np.zeros_like(v)
    grade = np.zeros_like(t) if cycle_grade is None else np.asarray(cycle_grade, float)
    start = V.CYCLE_OFFSET + V.CYCLE_ARRAYS * len(t)
    buffer = np.zeros(start + (0 if convertor_map is None else len(convertor_map)))
    buffer[:L.N_PARAMS] = conv
    buffer[L.N_PARAMS:V.N_PARAMS] = [car[name] for name in V.CAR_PARAMETERS]
    buffer[V.CYCLE_OFFSET:start] = np.concatenate([t, v, a, grade])
    if convertor_map is not None:
        buffer[start:] = convertor_map
    return buffer


def initial_vehicle_state(pset, speed: float = 0.0) -> np.ndarray:
    """Full tank at ambient temperature, supply line at atmospheric pressure, car at ``speed``
    [m/s], convertor as in ``derived.initial_state``."""
    y = np.zeros(V.N_STATES)
    y[:L.N_STATES] = initial_state(pset)
    y[L.PS] = pset["ambient.pressure"]
    y[L.W] = speed * pset["drivetrain.gear_ratio"] / pset["vehicle.wheel_radius"]
    y[V.MT] = initial_tank_mass(pset)
    y[V.TT] = pset["ambient.temperature"]
    y[V.TW] = pset["ambient.temperature"]
    y[V.VR] = 0.0  # the regeneration accumulator starts empty, at its precharge
    return y
