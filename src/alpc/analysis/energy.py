"""The energy accounts of a drive (docs/theory/vehicle.md#energy-accounts): from the tank's
exergy to the work at the wheels, each stage integrated by the model itself (quadratures), and
the losses between them."""
from __future__ import annotations

import math

CHAIN = ("tank_exergy_used", "supply_air_exergy", "convertor_air_exergy", "hydraulic_work", "motoring_shaft_work",
         "wheel_work")
#: every stage of the accounts [J]: the chain, the sinks at the wheels and two changes of state
STAGES = CHAIN[:1] + ("tank_exergy_change",) + CHAIN[1:] + ("wheel_drag_work", "brake_work", "road_load_work",
                                                             "kinetic_energy_change", "regenerated_energy",
                                                             "regenerated_energy_used", "heat_exchanger_heat")
#: stages that feed a loss's upstream besides its own (the motor runs on the convertor's oil and on the
#: regeneration accumulator's)
EXTRA_INPUTS = {"motor_friction": ("regenerated_energy_used",)}
LOSSES = (  # (name, upstream, downstream): what is lost between two stages of CHAIN
    ("regulator_throttling", "tank_exergy_used", "supply_air_exergy"),
    ("supply_line_storage", "supply_air_exergy", "convertor_air_exergy"),
    ("convertor_exhaust_and_oil_path", "convertor_air_exergy", "hydraulic_work"),
    ("motor_friction", "hydraulic_work", "motoring_shaft_work"),
    ("drivetrain", "motoring_shaft_work", "wheel_work"),
)


def tank_exergy(mass, temperature, volume, gas_constant, cv, ambient_pressure, ambient_temperature,
                real: float = 0.0) -> float:
    """Closed-system exergy [J] of the tank air against the dead state (p_a, T_a):
    m [(u - u_a) + p_a (v - v_a) - T_a (s - s_a)] at its density and temperature, with the
    ideal-gas relations or (``real``, a code of alpc.physics.real_gas.GAS_MODELS; True is 1) the real
    gas's departures from them
    (:func:`alpc.physics.real_gas.real_gas_departures`; the dead state too, so that a tank at
    ambient has no exergy in either model).

    >>> x = tank_exergy(1.2 * 0.175, 293.15, 0.175, 287.0, 717.5, 287.0 * 1.2 * 293.15, 293.15)
    >>> abs(x) < 1e-9                         # air at the dead state: no exergy
    True
    """
    if mass <= 0.0:
        return 0.0
    R, T, Ta, pa = gas_constant, temperature, ambient_temperature, ambient_pressure
    v = volume / mass
    if real:
        from alpc.physics.real_gas import density_from_pressure, real_gas_departures

        model = float(real)
        va = 1.0 / density_from_pressure(pa, Ta, R, model)
        du, ds_dep = real_gas_departures(1.0 / v, T, R, model)
        du_a, ds_a = real_gas_departures(1.0 / va, Ta, R, model)
        du, ds_dep = du - du_a, ds_dep - ds_a
    else:
        va = R * Ta / pa
        du = ds_dep = 0.0
    ds = cv * math.log(T / Ta) + R * math.log(v / va) + ds_dep  # ideal part at (T, v), plus the departure
    return mass * (cv * (T - Ta) + du + pa * (v - va) - Ta * ds)


def energy_accounts(quadratures, pset, tank_start, tank_end, speeds) -> dict:
    """Every stage [J], the losses between them [J], the kinetic-energy change [J], the balance
    at the wheels and the efficiencies of the chain, from the run's integrals at its end
    (``quadratures``, by name [J]), the tank's (mass [kg], temperature [K]) at the start and the
    end, and the vehicle speeds [m/s] at the start and the end."""
    q = quadratures
    from alpc.model.vehicle_derived import equivalent_mass

    R, kappa = pset["gas.gas_constant"], pset["gas.heat_capacity_ratio"]
    cv = R / (kappa - 1.0)
    from alpc.physics.real_gas import GAS_MODELS

    args = (pset["tank.volume"], R, cv, pset["ambient.pressure"], pset["ambient.temperature"],
            GAS_MODELS[pset["tank.gas_model"]])
    (m0, T0), (m1, T1), (v0, v1) = tank_start, tank_end, speeds
    m_eq = equivalent_mass(pset)
    stages = {
        "tank_exergy_used": q["tank_exergy_used"],
        "tank_exergy_change": tank_exergy(m0, T0, *args) - tank_exergy(m1, T1, *args),
        "supply_air_exergy": q["supply_air_exergy"],
        "convertor_air_exergy": q["convertor_air_exergy"],
        "hydraulic_work": q["hydraulic_work"],
        "motoring_shaft_work": q["motoring_shaft_work"],
        "wheel_work": q["wheel_work"],
        "wheel_drag_work": q["wheel_drag_work"],
        "brake_work": q["brake_work"],
        "road_load_work": q["road_load_work"],
        "kinetic_energy_change": 0.5 * m_eq * (v1 ** 2 - v0 ** 2),
        "regenerated_energy": q["regenerated_energy"],
        "regenerated_energy_used": q["regenerated_energy_used"],
        "heat_exchanger_heat": q["heat_exchanger_heat"],
    }

    def upstream(name, a):
        return stages[a] + sum(stages[extra] for extra in EXTRA_INPUTS.get(name, ()))

    losses = {name: upstream(name, a) - stages[b] for name, a, b in LOSSES}
    efficiencies = {f"{b}_per_{a}": (stages[b] / upstream(name, a) if upstream(name, a) > 0 else float("nan"))
                    for name, a, b in LOSSES}
    efficiencies["wheel_work_per_tank_exergy_used"] = (
        stages["wheel_work"] / stages["tank_exergy_used"] if stages["tank_exergy_used"] > 0 else float("nan"))
    # wheel balance: net traction = road load + brakes + kinetic energy change
    net = stages["wheel_work"] - stages["wheel_drag_work"]
    sinks = stages["road_load_work"] + stages["brake_work"] + stages["kinetic_energy_change"]
    return {"stages": stages, "losses": losses, "efficiencies": efficiencies,
            "wheel_balance_error": (net - sinks) / max(abs(net), 1e-9)}


def refill_plug_energy(air_mass, pset) -> float:
    """[J] electric energy at the plug to compress ``air_mass`` [kg] from the ambient state into
    the full tank (tank.initial_pressure) by ``refuelling.compressor_stages`` equal-ratio stages,
    each cooled back to ambient temperature, at ``refuelling.compressor_efficiency`` against each
    stage's isentropic work (ideal gas; docs/vehicle_validation.md#the-energy-at-the-plug):
    N c_p T_a (r^((kappa-1)/kappa) - 1) / eta per kg, r = (p_full/p_atm)^(1/N).

    >>> from alpc.parameters import load_parameter_set
    >>> round(refill_plug_energy(1.0, load_parameter_set("city-car")) / 3.6e6, 3)   # kWh per kg of air
    0.253
    """
    if air_mass <= 0.0:
        return 0.0
    R, kappa = pset["gas.gas_constant"], pset["gas.heat_capacity_ratio"]
    cp, T_a, p_a = kappa * R / (kappa - 1.0), pset["ambient.temperature"], pset["ambient.pressure"]
    stages = pset["refuelling.compressor_stages"]
    ratio = ((pset["tank.initial_pressure"] + p_a) / p_a) ** (1.0 / stages)
    per_kg = stages * cp * T_a * (ratio ** ((kappa - 1.0) / kappa) - 1.0) / pset["refuelling.compressor_efficiency"]
    return air_mass * per_kg


def isothermal_compression_energy(air_mass, pset) -> float:
    """[J] the least work to put ``air_mass`` [kg] into the full tank from the ambient state (ideal
    gas, reversible and isothermal): m R T_a ln(p_full/p_atm)."""
    p_a = pset["ambient.pressure"]
    return air_mass * pset["gas.gas_constant"] * pset["ambient.temperature"] * math.log(
        (pset["tank.initial_pressure"] + p_a) / p_a)


def electric_plug_energy(stages, pset) -> float:
    """[J] the same drive by the same car as a battery-electric one, at the plug: its traction work
    from the battery through ``electric.drivetrain_efficiency``, less the share
    ``electric.regeneration_share`` of the braking energy at the wheels (friction brakes and the
    drag on the motor) taken back through the same efficiency, through the charger
    (``electric.charging_efficiency``). ``stages``: :func:`energy_accounts`' stages [J]."""
    eta = pset["electric.drivetrain_efficiency"]
    braking = stages["brake_work"] + stages["wheel_drag_work"]
    battery = stages["wheel_work"] / eta - pset["electric.regeneration_share"] * eta * braking
    return max(battery, 0.0) / pset["electric.charging_efficiency"]
