"""The air tank as an open system (docs/theory/vehicle.md#tank): mass and energy balance with the
gas leaving at the tank state and heat from its wall (held at ambient temperature here; the
lumped wall of :mod:`alpc.physics.tank_wall` gives the heat to :func:`tank_rates_with_heat`).

    dm/dt = -q,   m du/dt = -q (h - u) + Q_w = -q p/rho + Q_w,   Q_w = h_t A_t (T_a - T),
    du = c_v dT + (du/drho)_T drho,   drho/dt = -q/V
    =>  dT/dt = [(-q p/rho + Q_w)/m - (du/drho)_T drho/dt] / c_v.
"""
from numba import njit

from alpc.physics.real_gas import gas_state


@njit(cache=True)
def tank_rates(mass, temperature, outflow, volume, heat_conductance, ambient_temperature,
               gas_constant, cv_ideal, real):
    """(dm/dt [kg/s], dT/dt [K/s], p [Pa abs], Q_w [W]) for tank air ``mass`` [kg] at
    ``temperature`` [K] losing ``outflow`` [kg/s]; ``heat_conductance`` h_t A_t [W/K]."""
    rho = mass / volume
    p, dudrho, cv = gas_state(rho, temperature, gas_constant, cv_ideal, real)
    heat = heat_conductance * (ambient_temperature - temperature)
    drho = -outflow / volume
    dT = ((-outflow * p / rho + heat) / mass - dudrho * drho) / cv
    return -outflow, dT, p, heat


@njit(cache=True)
def tank_rates_with_heat(mass, temperature, outflow, volume, heat, gas_constant, cv_ideal, real):
    """(dm/dt [kg/s], dT/dt [K/s], p [Pa abs]) for tank air ``mass`` [kg] at ``temperature`` [K]
    losing ``outflow`` [kg/s] and receiving ``heat`` [W] from its wall (any wall model)."""
    rho = mass / volume
    p, dudrho, cv = gas_state(rho, temperature, gas_constant, cv_ideal, real)
    drho = -outflow / volume
    dT = ((-outflow * p / rho + heat) / mass - dudrho * drho) / cv
    return -outflow, dT, p
