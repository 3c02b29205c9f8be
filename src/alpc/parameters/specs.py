"""The parameter catalogue: every public parameter, declared once.

Each entry names the parameter (dotted, as in parameter files and ``--set``), its symbol, the SI
unit it is stored in, the unit it is shown in, its allowed range and a one-line meaning. Defaults
are *not* here: they live in the parameter sets (``sets/*.toml``), which are data with provenance.

Hopsan's habit of declaring symbol, unit and default beside each component, and PyBaMM's
parameter sets named after their paper, are the models for this split.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

INF = math.inf


@dataclass(frozen=True)
class ParameterSpec:
    """Declaration of one parameter.

    kind: "float" (a quantity with units), "bool", "choice" (one of ``choices``) or
    "float_or_auto" (a quantity, or the string "auto" for a value derived from others).
    ``low``/``high`` bound the SI value; ``low_inclusive``/``high_inclusive`` say whether the
    bound itself is allowed. ``needs_angle`` marks per-revolution quantities where pint would
    silently read a missing "/rev" as "/rad" (radian is dimensionless), a 2*pi error.
    """

    name: str
    symbol: str
    si_unit: str
    display_unit: str
    description: str
    kind: str = "float"
    low: float = -INF
    high: float = INF
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] = ()
    needs_angle: bool = False
    pressure_reference: str = ""  # "gauge" or "absolute" for pressures, else ""
    extra: dict = field(default_factory=dict)

    def range_text(self) -> str:
        """Human-readable allowed range in display units."""
        if self.kind == "bool":
            return "true | false"
        if self.kind == "choice":
            return " | ".join(self.choices)
        from alpc.parameters.units import from_si

        unit = f" {self.display_unit}" if self.display_unit else ""
        parts = []
        if self.low > -INF:
            parts.append((">= " if self.low_inclusive else "> ") + _fmt(from_si(self.low, self)) + unit)
        if self.high < INF:
            parts.append(("<= " if self.high_inclusive else "< ") + _fmt(from_si(self.high, self)) + unit)
        text = " and ".join(parts) if parts else "any"
        if self.pressure_reference:
            text += f" ({self.pressure_reference})"
        if self.kind == "float_or_auto":
            text += " or auto"
        return text


def _fmt(value: float) -> str:
    return f"{value:.6g}"


def _p(name, symbol, si, disp, desc, **kw) -> ParameterSpec:
    return ParameterSpec(name, symbol, si, disp, desc, **kw)


POS = dict(low=0.0, low_inclusive=False)  # strictly positive
NONNEG = dict(low=0.0)

SPECS: tuple[ParameterSpec, ...] = (
    # ambient and gas
    _p("ambient.pressure", "p_atm", "Pa", "kPa", "atmospheric (tank and exhaust) pressure, absolute",
       low=1e4, high=2e5, pressure_reference="absolute"),
    _p("ambient.temperature", "T_a", "K", "K", "ambient and wall temperature", low=150.0, high=500.0),
    _p("ambient.air_density", "rho_air", "kg/m^3", "kg/m^3", "air density for aerodynamic drag (alpc drive)", **POS, high=5.0),
    _p("gas.gas_constant", "R", "J/(kg*K)", "J/(kg*K)", "specific gas constant of air", **POS),
    _p("gas.heat_capacity_ratio", "kappa", "", "", "ratio of specific heats c_p/c_v",
       low=1.0, low_inclusive=False, high=1.67),
    # supply
    _p("supply.pressure", "p_in", "Pa", "MPa", "regulator set-point, gauge (absolute = p_atm + p_in)",
       low=0.0, low_inclusive=False, high=5e6, pressure_reference="gauge"),
    _p("supply.temperature", "T_s", "K", "K", "temperature of the supplied air", low=150.0, high=500.0),
    _p("supply.regulator", "", "", "", "ideal: the valve sees p_in at once; dynamic: regulator restriction "
       "S_reg filling a supply line of volume V_s (isothermal)", kind="choice", choices=("ideal", "dynamic")),
    _p("supply.regulator_area", "S_reg", "m^2", "mm^2", "effective area of the regulator (dynamic regulator)", **POS),
    _p("supply.line_volume", "V_s", "m^3", "L", "supply line volume between regulator and valve (dynamic regulator)",
       **POS),
    # valve
    _p("valve.effective_area_supply", "S_e", "m^2", "mm^2", "effective area of the supply paths P->A/B", **POS),
    _p("valve.effective_area_exhaust", "S_exh", "m^2", "mm^2", "effective area of the exhaust paths A/B->R", **POS),
    _p("valve.dead_time", "t_d", "s", "ms", "delay from end-of-stroke trigger to valve reversal", low=0.0, high=1.0),
    _p("valve.transition_time", "tau_v", "s", "ms", "closed-crossover opening transition (0 = instant)",
       low=0.0, high=0.5),
    _p("valve.switch_margin", "delta_sw", "m", "mm", "trigger position before each stroke end", low=0.0),
    _p("valve.cutoff", "c", "", "", "supply cut-off: the fraction of each stroke after which a 2/2 valve ahead of the "
       "5/2 valve shuts the supply, so the driving chamber expands (1: full admission)", low=0.0, low_inclusive=False,
       high=1.0),
    _p("valve.cutoff_width", "w_c", "m", "mm", "piston travel over which the cut-off valve closes", **POS),
    _p("valve.laminar_pressure_ratio", "r_lam", "", "", "pressure ratio above which air flow is linearised",
       low=0.6, high=1.0, high_inclusive=False),
    # convertor geometry and air chambers
    _p("convertor.air_bore", "D_p", "m", "mm", "pneumatic piston bore", **POS),
    _p("convertor.oil_bore", "D_h", "m", "mm", "hydraulic plunger bore (used when area_ratio_mode = fixed_Ah)", **POS),
    _p("convertor.area_ratio", "n", "", "", "pressure-intensification ratio A_p/(A_hA + A_hB)",
       low=1.0, low_inclusive=False, high=100.0),
    _p("convertor.area_ratio_mode", "", "", "", "which bore is derived from the area ratio", kind="choice",
       choices=("fixed_Ap", "fixed_Ah")),
    _p("convertor.area_ratio_definition", "", "", "", "total: n = A_p/(A_hA + A_hB); per_piston: n = A_p/A_h",
       kind="choice", choices=("total", "per_piston")),
    _p("convertor.stroke", "L", "m", "mm", "piston stroke", **POS, high=20.0),
    _p("convertor.fidelity", "", "", "", "the car's convertor: detailed (piston, chambers and valve reversals "
       "integrated) or mean_value (cycle-averaged oil delivery and air use from a map of detailed runs, "
       "docs/theory/mean_value.md)", kind="choice", choices=("detailed", "mean_value")),
    _p("convertor.piston_mass", "M_p", "kg", "kg", "mass of piston, rods and plungers", **POS),
    _p("convertor.air_rod_diameter_1", "d_r,p1", "m", "mm", "rod diameter on the chamber-1 side of the air piston "
       "(0: the full bore area)", **NONNEG),
    _p("convertor.air_rod_diameter_2", "d_r,p2", "m", "mm", "rod diameter on the chamber-2 side of the air piston", **NONNEG),
    _p("convertor.oil_rod_diameter_1", "d_r,h1", "m", "mm", "rod diameter in oil chambers A1 and B1 (0: full plunger area)",
       **NONNEG),
    _p("convertor.oil_rod_diameter_2", "d_r,h2", "m", "mm", "rod diameter in oil chambers A2 and B2", **NONNEG),
    _p("convertor.orientation", "", "", "", "horizontal (no gravity), vertical_down (+x points down) or vertical_up",
       kind="choice", choices=("horizontal", "vertical_down", "vertical_up")),
    _p("convertor.air_dead_volume", "V_p0", "m^3", "cm^3",
       "dead volume of each air chamber (auto: A_p*10 mm + 20 cm^3)", kind="float_or_auto", **POS),
    _p("convertor.oil_dead_volume", "V_h0", "m^3", "cm^3",
       "dead volume of each oil chamber (auto: A_h*5 mm + 5 cm^3)", kind="float_or_auto", **POS),
    _p("convertor.heat_transfer_coefficient", "h", "W/(m^2*K)", "W/(m^2*K)", "air-wall heat transfer coefficient",
       low=0.0, high=1e5),
    _p("convertor.energy_form", "", "", "", "general (open-system, exact) or paper (T_up = T) chamber energy",
       kind="choice", choices=("general", "paper")),
    # friction and end stops
    _p("friction.static", "F_s", "N", "N", "maximum static (breakaway) friction force", **NONNEG),
    _p("friction.coulomb", "F_c", "N", "N", "Coulomb friction force", **NONNEG),
    _p("friction.viscous", "C", "N*s/m", "N*s/m", "viscous friction coefficient", **NONNEG),
    _p("friction.stribeck_velocity", "v_s", "m/s", "mm/s", "Stribeck velocity of the static peak", **POS),
    _p("friction.regularisation_velocity", "v_c", "m/s", "mm/s", "tanh width replacing sgn(u)", **POS),
    _p("end_stop.stiffness", "k_st", "N/m", "N/m", "penalty stiffness of the stroke end stops", **POS),
    _p("end_stop.damping", "c_st", "N*s/m", "N*s/m", "damping of the end stops", **NONNEG),
    # hydraulics
    _p("hydraulics.orifice_diameter", "d_or", "m", "mm",
       "oil orifice in each chamber's delivery path (the paper's R)", **POS),
    _p("hydraulics.orifice_size_is", "", "", "", "whether the orifice size d_or is a diameter or a radius",
       kind="choice", choices=("diameter", "radius")),
    _p("hydraulics.orifice_discharge_coefficient", "C_d", "", "", "discharge coefficient of valves and orifice",
       **POS, high=1.0),
    _p("hydraulics.suction_port_diameter", "d_s", "m", "mm", "suction check-valve port diameter", **POS),
    _p("hydraulics.bulk_modulus", "beta_e", "Pa", "MPa", "bulk modulus of the oil (of the pure liquid E_l "
       "with cavitation_model = entrained_air)", **POS),
    _p("hydraulics.oil_density", "rho", "kg/m^3", "kg/m^3", "oil density", **POS),
    _p("hydraulics.cavitation_pressure", "p_g", "Pa", "MPa",
       "gauge pressure below which the bulk modulus falls (cavitation_model = guard)", low=-1e5, high=0.0,
       pressure_reference="gauge"),
    _p("hydraulics.bulk_modulus_floor", "", "", "", "bulk modulus at absolute zero, as a fraction of beta_e "
       "(cavitation_model = guard)", **POS, high=1.0),
    # cavitation: docs/theory/hydraulic_chamber.md#entrained-air-cavitation-model
    _p("hydraulics.cavitation_model", "", "", "", "oil bulk modulus near vacuum: entrained_air (mixture law, "
       "pressure stays above the vapour pressure) or guard (the older linear guard, for comparison)",
       kind="choice", choices=("entrained_air", "guard")),
    _p("hydraulics.entrained_air_fraction", "alpha", "", "", "volume of entrained (undissolved) air per "
       "volume of liquid at atmospheric pressure (cavitation_model = entrained_air)", **POS, high=1.0,
       high_inclusive=False),
    _p("hydraulics.air_polytropic_index", "n_a", "", "", "polytropic index of the entrained air "
       "(1 isothermal; cavitation_model = entrained_air)", low=1.0, high=1.67),
    _p("hydraulics.vapour_pressure", "p_v", "Pa", "kPa", "oil vapour pressure, the lower bound of every "
       "oil pressure (cavitation_model = entrained_air)", low=0.0, high=5e4, pressure_reference="absolute"),
    _p("hydraulics.oil_viscosity", "mu", "Pa*s", "Pa*s", "dynamic viscosity of the oil (the McCandlish-Dorey motor)",
       **POS),
    _p("check_valve.cracking_pressure_delivery", "p_cr,d", "Pa", "MPa", "delivery check-valve cracking pressure",
       **NONNEG, pressure_reference="gauge"),
    _p("check_valve.cracking_pressure_suction", "p_cr,s", "Pa", "MPa", "suction check-valve cracking pressure",
       **NONNEG, pressure_reference="gauge"),
    _p("check_valve.opening_pressure_band", "dp_open", "Pa", "MPa", "pressure over which a check valve opens fully",
       **POS),
    _p("check_valve.laminar_pressure", "dp_lam", "Pa", "kPa", "turbulent-laminar transition pressure", **POS),
    _p("check_valve.leakage_area_fraction", "A_leak/A_max", "", "", "closed-valve leakage area fraction",
       low=0.0, high=1.0, high_inclusive=False),
    _p("line.volume", "V_u", "m^3", "L", "high-pressure line plus motor chamber volume", **POS),
    _p("line.makeup_valve", "", "", "", "anti-cavitation (make-up) check valve from the tank into the HP line",
       kind="bool"),
    _p("line.makeup_valve_diameter", "d_mk", "m", "mm", "make-up valve port diameter (cracks at "
       "check_valve.cracking_pressure_suction)", **POS),
    # motor and load
    _p("motor.displacement", "D_rev", "m^3", "cm^3/rev", "motor displacement per revolution", **POS,
       needs_angle=True),
    _p("motor.internal_leakage", "C_im", "m^3/(s*Pa)", "m^3/(s*Pa)", "internal (cross-port) leakage coefficient",
       **NONNEG),
    _p("motor.external_leakage", "C_em", "m^3/(s*Pa)", "m^3/(s*Pa)", "external (case) leakage coefficient",
       **NONNEG),
    _p("motor.breakout_torque", "T_sm", "N*m", "N*m", "motor static (breakout) friction torque", **NONNEG),
    _p("motor.coulomb_torque", "T_cm", "N*m", "N*m", "motor Coulomb friction torque", **NONNEG),
    _p("motor.stribeck_speed", "omega_s", "rad/s", "rad/s", "Stribeck speed of the motor friction", **POS),
    _p("motor.regularisation_speed", "omega_c", "rad/s", "rad/s", "tanh width of motor and load friction", **POS),
    _p("motor.loss_model", "", "", "", "the car's motor: paper (constant leakage coefficients and Stribeck friction, "
       "as the convertor) or mccandlish_dorey (leakage C_s D dp/mu, viscous torque C_v mu D omega, Coulomb torque "
       "C_f D dp, plus the breakout and Coulomb torques)", kind="choice", choices=("paper", "mccandlish_dorey")),
    _p("motor.slip_coefficient", "C_s", "", "", "laminar leakage coefficient of the McCandlish-Dorey motor", **NONNEG),
    _p("motor.viscous_coefficient", "C_v", "", "", "viscous drag coefficient of the McCandlish-Dorey motor",
       **NONNEG),
    _p("motor.friction_coefficient", "C_f", "", "", "Coulomb friction coefficient of the McCandlish-Dorey motor "
       "(torque per ideal torque)", low=0.0, high=1.0),
    _p("load.inertia", "J_m", "kg*m^2", "kg*m^2", "motor plus load inertia", **POS),
    _p("load.damping", "B_m", "N*m*s/rad", "N*m*s/rad", "viscous load damping", **NONNEG),
    _p("load.stiffness", "G", "N*m/rad", "N*m/rad", "load spring gradient", **NONNEG),
    _p("load.external_torque", "T_L", "N*m", "N*m", "resistive load torque", **NONNEG),
    # accumulator
    _p("accumulator.enabled", "", "", "", "gas-charged accumulator on the HP line", kind="bool"),
    _p("accumulator.precharge", "p_0", "Pa", "MPa", "gas precharge pressure, gauge", **POS,
       pressure_reference="gauge"),
    _p("accumulator.gas_volume", "V_a0", "m^3", "L", "gas volume at precharge", **POS),
    _p("accumulator.polytropic_exponent", "n_p", "", "", "polytropic exponent of the gas", low=1.0, high=1.67),
    _p("accumulator.conductance", "G_a", "m^3/(s*Pa)", "m^3/(s*Pa)", "laminar inlet conductance", **POS),
    _p("accumulator.stop_stiffness", "k_hs", "Pa/m^3", "Pa/m^3",
       "stiffness of the empty/full stops (auto: 10*beta_e/V_u)", kind="float_or_auto", **POS),
    _p("accumulator.minimum_gas_fraction", "", "", "", "gas volume at the full stop, fraction of V_a0",
       **POS, high=1.0, high_inclusive=False),
    # relief valve
    _p("relief_valve.enabled", "", "", "", "relief (overflow) valve from HP line to tank", kind="bool"),
    _p("relief_valve.cracking_pressure", "p_cr", "Pa", "MPa", "relief cracking pressure, gauge", **POS,
       pressure_reference="gauge"),
    _p("relief_valve.gain", "K_rv", "m^3/(s*Pa)", "m^3/(s*Pa)", "flow per pressure override", **POS),
    _p("relief_valve.smoothing_pressure", "eps", "Pa", "kPa", "softplus corner width", **POS),
    # the car around the convertor (alpc drive; docs/theory/vehicle.md), unused by alpc simulate
    _p("tank.volume", "V_t", "m^3", "L", "air tank volume", **POS, high=10.0),
    _p("tank.initial_pressure", "p_t0", "Pa", "MPa", "tank pressure at the start (full tank), gauge", **POS,
       high=1e8, pressure_reference="gauge"),
    _p("tank.gas_model", "", "", "", "ideal gas, real gas (reference equation of state of air, Lemmon et al. "
       "2000) or alpc 0.2's Peng-Robinson air", kind="choice", choices=("ideal", "real", "peng-robinson")),
    _p("tank.heat_transfer_coefficient", "h_t", "W/(m^2*K)", "W/(m^2*K)", "gas-wall heat transfer in the tank "
       "(wall at ambient temperature)", low=0.0, high=1e6),
    _p("tank.wall_area", "A_t", "m^2", "m^2", "inner wall area (auto: cylinder with length = 3 diameters)",
       kind="float_or_auto", **POS),
    _p("tank.wall_model", "", "", "", "ambient: the wall held at ambient temperature, gas-wall coefficient "
       "tank.heat_transfer_coefficient; lumped: one wall heat capacity with free convection inside and outside",
       kind="choice", choices=("ambient", "lumped")),
    _p("tank.wall_mass", "m_w", "kg", "kg", "mass of the tank's liner and shell (lumped wall model)", **NONNEG),
    _p("tank.wall_specific_heat", "c_w", "J/(kg*K)", "J/(kg*K)", "specific heat of the tank's wall (lumped wall "
       "model)", **POS),
    _p("tank.inner_convection_factor", "f_i", "", "", "multiplier of the free-convection coefficient between gas and "
       "wall (lumped wall model; 0: no heat to the gas)", low=0.0, high=1e4),
    _p("tank.outer_convection_factor", "f_o", "", "", "multiplier of the free-convection coefficient between wall and "
       "ambient air (lumped wall model; 0: an insulated tank)", low=0.0, high=1e4),
    _p("tank.min_temperature", "T_t,min", "K", "K", "rated minimum gas temperature of the tank: a drive ends below it "
       "(tank_cold)", low=50.0, high=400.0),
    _p("regulator.max_area", "S_reg,max", "m^2", "mm^2", "effective area of the tank regulator, fully open", **POS),
    _p("regulator.band", "dp_band", "Pa", "kPa", "droop: the regulator closes over this much supply pressure "
       "above p_set", **POS),
    _p("regulator.max_set_pressure", "p_set,max", "Pa", "MPa", "set pressure at full driver command, gauge",
       **POS, pressure_reference="gauge"),
    _p("regulator.min_set_pressure", "p_set,min", "Pa", "MPa", "set pressure at the smallest drive command, gauge",
       **NONNEG, pressure_reference="gauge"),
    _p("regulator.thermal_model", "", "", "", "isothermal: the air leaves the tank regulator at supply.temperature; "
       "isenthalpic: at the real-gas throttling temperature of the tank's state, then through the heat exchanger",
       kind="choice", choices=("isothermal", "isenthalpic")),
    _p("regulator.heat_exchanger_effectiveness", "eps_hx", "", "", "heat exchanger to ambient after the regulator "
       "(isenthalpic model): 0 none, 1 back to ambient temperature", low=0.0, high=1.0),
    _p("vehicle.mass", "m_v", "kg", "kg", "vehicle mass with driver", **POS),
    _p("vehicle.drag_area", "CdA", "m^2", "m^2", "drag coefficient times frontal area", **NONNEG),
    _p("vehicle.rolling_resistance", "C_rr", "", "", "rolling resistance coefficient", low=0.0, high=0.5),
    _p("vehicle.wheel_radius", "r_w", "m", "m", "rolling radius of the driven wheels", **POS, high=2.0),
    _p("vehicle.rotating_mass_fraction", "k_rot", "", "", "wheels and drivetrain inertia as a fraction of m_v",
       low=0.0, high=1.0),
    _p("vehicle.grade", "theta", "rad", "deg", "road grade angle (uphill positive)", low=-0.3, high=0.3),
    _p("drivetrain.gear_ratio", "i_g", "", "", "motor speed / wheel speed", **POS, high=100.0),
    _p("drivetrain.efficiency", "eta_g", "", "", "gearbox and final drive efficiency", **POS, high=1.0),
    _p("brake.max_force", "F_brake,max", "N", "N", "friction brake force at full brake command", **POS),
    _p("driver.proportional_gain", "K_p", "s/m", "s/m", "command per speed error", **NONNEG),
    _p("driver.integral_gain", "K_i", "1/m", "1/m", "command per integrated speed error", **NONNEG),
    _p("driver.feedforward_gain", "K_ff", "", "", "weight of the cycle's required force (feed-forward)",
       low=0.0, high=2.0),
    _p("regeneration.enabled", "", "", "", "regenerative braking: the motor pumps oil into its own accumulator when "
       "the driver brakes, and that oil drives it first on the next acceleration", kind="bool"),
    _p("regeneration.precharge", "p_r0", "Pa", "MPa", "gas precharge pressure of the regeneration accumulator, gauge",
       **POS, pressure_reference="gauge"),
    _p("regeneration.gas_volume", "V_r0", "m^3", "L", "gas volume of the regeneration accumulator at precharge", **POS),
    _p("regeneration.max_pressure", "p_r,max", "Pa", "MPa", "rated pressure of the regeneration accumulator, gauge: "
       "charging stops below it", **POS, pressure_reference="gauge"),
    _p("regeneration.polytropic_exponent", "n_r", "", "", "polytropic exponent of its gas", low=1.0, high=1.67),
    _p("regeneration.valve_pressure_drop", "dp_rv", "Pa", "MPa", "pressure drop of the regeneration valves, charging "
       "and discharging", **NONNEG),
    _p("refuelling.compressor_stages", "N_c", "", "", "stages of the intercooled compressor that refills the tank",
       low=1.0, high=10.0),
    _p("refuelling.compressor_efficiency", "eta_c", "", "", "efficiency from the plug to the air of each compressor "
       "stage, against its isentropic work", **POS, high=1.0),
    _p("electric.drivetrain_efficiency", "eta_ev", "", "", "battery-electric comparison car: battery to wheels, and "
       "wheels to battery when braking", **POS, high=1.0),
    _p("electric.charging_efficiency", "eta_ch", "", "", "battery-electric comparison car: plug to battery", **POS,
       high=1.0),
    _p("electric.regeneration_share", "f_reg", "", "", "battery-electric comparison car: share of the braking energy "
       "its motor takes back", low=0.0, high=1.0),
)

SPECS_BY_NAME: dict[str, ParameterSpec] = {s.name: s for s in SPECS}
