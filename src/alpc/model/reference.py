"""Readable reference implementation of the complete ALPC model (docs/theory/index.md#pages, docs/theory/numerics.md).

Plain Python/numpy right-hand side, integrated by ``scipy.integrate.solve_ivp`` (BDF or Radau)
segment by segment between valve events. It is written to be checked line by line against
docs/theory/, and it is independent of the fast implementation: from alpc it imports only the
parameter sets and the error classes.

States (SI; air pressures absolute, oil pressures gauge):
x, u, p1, T1, p2, T2, pA1, pA2, pB1, pB2, p_u, omega, then theta only if G != 0 and V_ao only
if the accumulator is enabled (docs/theory/nomenclature.md#states-and-signals and docs/theory/numerics.md#implementation-pitfalls item 2: an inert state makes the
finite-difference Jacobian's perturbation grow until it overflows).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from scipy.integrate import solve_ivp

from alpc.errors import ScenarioError, SolverError

I_X, I_U, I_P1, I_T1, I_P2, I_T2, I_PA1, I_PA2, I_PB1, I_PB2, I_PU, I_OMEGA = range(12)  # state indices
OIL_CHAMBERS = ("A1", "A2", "B1", "B2")


@dataclass
class ReferenceResult:
    """Output of :func:`simulate_reference`: samples on ``t`` and the valve reversal times."""

    t: np.ndarray
    signals: dict
    reversal_times: list
    nfev: int               # right-hand-side calls reported by the solver (Jacobian calls excluded)
    wall_time: float        # seconds for the whole call (integration and sampling)
    rhs_calls: int = 0      # every right-hand-side call, Jacobian finite differences included
    njev: int = 0
    segments: int = 0


@dataclass
class ValveState:
    """Discrete valve state (docs/theory/directional_valve.md#equations-and-logic): command s, previous command, time of the last switch."""

    s: int = +1
    s_prev: int = -1
    t_sw: float | None = None


def smoothstep(z: float) -> float:
    """3z^2 - 2z^3 on z clipped to [0, 1] (docs/theory/directional_valve.md#equations-and-logic, docs/theory/check_valve.md#equations-si-pressures-gauge)."""
    z = min(1.0, max(0.0, z))
    return z * z * (3.0 - 2.0 * z)


def derive_constants(pset) -> SimpleNamespace:
    """All constants of the model from a parameter set (docs/theory/index.md#how-the-four-study-parameters-enter, docs/theory/provenance.md#default-values)."""
    g = pset.__getitem__
    c = SimpleNamespace()
    c.p_atm, c.T_a = g("ambient.pressure"), g("ambient.temperature")
    c.R, c.kappa = g("gas.gas_constant"), g("gas.heat_capacity_ratio")
    c.c_v = c.R / (c.kappa - 1.0)
    c.c_p = c.kappa * c.R / (c.kappa - 1.0)
    c.b_star = (2.0 / (c.kappa + 1.0)) ** (c.kappa / (c.kappa - 1.0))
    # Air-flow coefficients of section 3.3: q = S p_h / sqrt(T_h) * (...)
    c.C_choked = math.sqrt(c.kappa / c.R) * (2.0 / (c.kappa + 1.0)) ** ((c.kappa + 1.0) / (2.0 * (c.kappa - 1.0)))
    c.C_sub = math.sqrt(2.0 * c.kappa / ((c.kappa - 1.0) * c.R))
    c.r_lam = g("valve.laminar_pressure_ratio")
    c.phi_lam = math.sqrt(c.r_lam ** (2.0 / c.kappa) - c.r_lam ** ((c.kappa + 1.0) / c.kappa))
    c.p_s = c.p_atm + g("supply.pressure")          # supply pressure is gauge (1.3)
    c.T_s = g("supply.temperature")
    c.S_sup, c.S_exh = g("valve.effective_area_supply"), g("valve.effective_area_exhaust")
    c.t_d, c.tau_v, c.delta_sw = g("valve.dead_time"), g("valve.transition_time"), g("valve.switch_margin")
    c.cutoff, c.w_cut = g("valve.cutoff"), g("valve.cutoff_width")
    # Areas (1.2): A_p = k*A_h with k = 2n ("total") or n ("per_piston"); through-rods.
    n = g("convertor.area_ratio")
    k = 2.0 * n if g("convertor.area_ratio_definition") == "total" else n
    if g("convertor.area_ratio_mode") == "fixed_Ap":
        c.A_p = math.pi * g("convertor.air_bore") ** 2 / 4.0
        c.A_h = c.A_p / k
    else:
        c.A_h = math.pi * g("convertor.oil_bore") ** 2 / 4.0
        c.A_p = k * c.A_h
    c.D_p = math.sqrt(4.0 * c.A_p / math.pi)
    c.L, c.M_p = g("convertor.stroke"), g("convertor.piston_mass")
    V_p0, V_h0 = g("convertor.air_dead_volume"), g("convertor.oil_dead_volume")
    c.V_p0 = c.A_p * 0.010 + 20e-6 if V_p0 == "auto" else V_p0
    c.V_h0 = c.A_h * 0.005 + 5e-6 if V_h0 == "auto" else V_h0
    c.h = g("convertor.heat_transfer_coefficient")
    c.paper_energy = g("convertor.energy_form") == "paper"
    c.F_s, c.F_c, c.C = g("friction.static"), g("friction.coulomb"), g("friction.viscous")
    c.v_s, c.v_c = g("friction.stribeck_velocity"), g("friction.regularisation_velocity")
    c.k_st, c.c_st = g("end_stop.stiffness"), g("end_stop.damping")
    d_or = g("hydraulics.orifice_diameter")
    c.A_or = math.pi * d_or ** 2 / 4.0 if g("hydraulics.orifice_size_is") == "diameter" else math.pi * d_or ** 2
    c.A_s = math.pi * g("hydraulics.suction_port_diameter") ** 2 / 4.0
    c.C_d, c.rho = g("hydraulics.orifice_discharge_coefficient"), g("hydraulics.oil_density")
    c.beta_e, c.p_g = g("hydraulics.bulk_modulus"), g("hydraulics.cavitation_pressure")
    c.beta_floor = g("hydraulics.bulk_modulus_floor")
    c.cavitation_model = g("hydraulics.cavitation_model")
    c.alpha_air, c.n_air = g("hydraulics.entrained_air_fraction"), g("hydraulics.air_polytropic_index")
    c.p_v = g("hydraulics.vapour_pressure")
    c.p_cr_d = g("check_valve.cracking_pressure_delivery")
    c.p_cr_s = g("check_valve.cracking_pressure_suction")
    c.dp_open, c.dp_lam = g("check_valve.opening_pressure_band"), g("check_valve.laminar_pressure")
    c.leak_fraction = g("check_valve.leakage_area_fraction")
    c.V_u = g("line.volume")
    c.D_m = g("motor.displacement") / (2.0 * math.pi)  # per revolution -> per radian
    c.C_leak = g("motor.internal_leakage") + g("motor.external_leakage")
    c.T_sm, c.T_cm = g("motor.breakout_torque"), g("motor.coulomb_torque")
    c.omega_s, c.omega_c = g("motor.stribeck_speed"), g("motor.regularisation_speed")
    c.J, c.B_m, c.G, c.T_L = g("load.inertia"), g("load.damping"), g("load.stiffness"), g("load.external_torque")
    c.relief = g("relief_valve.enabled")
    c.p_rv, c.K_rv, c.eps_rv = (g("relief_valve.cracking_pressure"), g("relief_valve.gain"),
                                g("relief_valve.smoothing_pressure"))
    c.accumulator = g("accumulator.enabled")
    c.p_0, c.V_a0 = g("accumulator.precharge"), g("accumulator.gas_volume")
    c.n_p, c.G_a = g("accumulator.polytropic_exponent"), g("accumulator.conductance")
    k_hs = g("accumulator.stop_stiffness")
    c.k_hs = 10.0 * c.beta_e / c.V_u if k_hs == "auto" else k_hs
    c.V_max = c.V_a0 * (1.0 - g("accumulator.minimum_gas_fraction"))
    # Optional state indices (section 2)
    c.i_theta = 12 if c.G != 0.0 else None
    c.i_vao = 12 + (c.i_theta is not None) if c.accumulator else None
    c.n_states = 12 + (c.i_theta is not None) + (c.i_vao is not None)
    return c


def restriction_mass_flow(p_h: float, T_h: float, p_l: float, S: float, c) -> float:
    """Air mass flow [kg/s] from upstream (p_h, T_h) to p_l <= p_h through area S (docs/theory/air_flow.md#equations-si)."""
    if S <= 0.0 or p_h <= 0.0:
        return 0.0
    r = p_l / p_h
    # max(T_h, 1 K) only guards non-physical Newton iterates of the implicit solver (T <= 0
    # gave a math domain error at rtol 1e-7); it is never active on an accepted solution.
    scale = S * p_h / math.sqrt(max(T_h, 1.0))
    if r <= c.b_star:                                                     # choked
        return scale * c.C_choked
    if r < c.r_lam:                                                       # subsonic
        return scale * c.C_sub * math.sqrt(r ** (2.0 / c.kappa) - r ** ((c.kappa + 1.0) / c.kappa))
    return scale * c.C_sub * c.phi_lam * (1.0 - r) / (1.0 - c.r_lam)     # linearised near r = 1


def air_path_flow(p_a: float, T_a: float, p_b: float, T_b: float, S: float, c) -> tuple[float, float]:
    """Signed mass flow a -> b through a bidirectional path and its upstream temperature (3.3)."""
    if p_a >= p_b:
        return restriction_mass_flow(p_a, T_a, p_b, S, c), T_a
    return -restriction_mass_flow(p_b, T_b, p_a, S, c), T_b


def valve_area_factors(t: float, valve: ValveState, c) -> tuple[float, float]:
    """Open fractions (f_plus, f_minus) of the direction +1 and direction -1 paths (docs/theory/directional_valve.md#equations-and-logic)."""
    if valve.t_sw is None or c.tau_v == 0.0 or t >= valve.t_sw + c.tau_v:
        f_new, f_old = 1.0, 0.0
    else:  # closed-crossover transition: old paths close before the new ones open
        lam = smoothstep((t - valve.t_sw) / c.tau_v)
        f_new, f_old = max(0.0, 2.0 * lam - 1.0), max(0.0, 1.0 - 2.0 * lam)

    def fraction(direction: int) -> float:
        return f_new if direction == valve.s else (f_old if direction == valve.s_prev else 0.0)
    return fraction(+1), fraction(-1)


def cutoff_gates(x: float, valve: ValveState, f_plus: float, f_minus: float, c) -> tuple[float, float]:
    """The supply paths' open fractions with the cut-off valve (docs/theory/directional_valve.md#expansion-the-supply-cut-off):
    the path of the stroke being made (direction ``valve.s``) is shut once the piston has
    travelled ``cutoff`` of the stroke, over ``w_cut`` of travel (a smoothstep); the other path, a
    closing transition's, is left as it is."""
    if c.cutoff >= 1.0:
        return f_plus, f_minus
    travel = x if valve.s == +1 else c.L - x
    gate = 1.0 - smoothstep((travel - c.cutoff * c.L) / c.w_cut + 0.5)
    return (f_plus * gate, f_minus) if valve.s == +1 else (f_plus, f_minus * gate)


def air_chamber(p, T, V, dV, flows, c) -> tuple[float, float, float]:
    """dp/dt, dT/dt and wall heat flow of one air chamber (docs/theory/air_chamber.md#equations-si-pressures-absolute).

    ``flows`` holds (q, T_up) per path with q > 0 into the chamber; for an outflow T_up = T, so
    sum q*T_up = sum_in q*T_up - sum_out |q|*T and sum q*(c_p*T_up - c_v*T) = sum_in q*(c_p*T_up
    - c_v*T) - sum_out |q|*R*T, the two sums of section 3.4.
    """
    A_t = 2.0 * c.A_p + math.pi * c.D_p * V / c.A_p
    Q_dot = c.h * A_t * (c.T_a - T)
    if c.paper_energy:                                   # energy_form = "paper": T_up = T
        flows = [(q, T) for q, _ in flows]
    m = p * V / (c.R * T)
    dT = (sum(q * (c.c_p * T_up - c.c_v * T) for q, T_up in flows) + Q_dot - p * dV) / (m * c.c_v)
    dp = (c.kappa * c.R / V * sum(q * T_up for q, T_up in flows)
          + (c.kappa - 1.0) / V * Q_dot - c.kappa * p / V * dV)
    return dp, dT, Q_dot


def friction_force(u: float, c) -> float:
    """Smooth Stribeck-tanh seal friction (docs/theory/piston.md#friction)."""
    return (c.F_c + (c.F_s - c.F_c) * math.exp(-(u / c.v_s) ** 2)) * math.tanh(u / c.v_c) + c.C * u


def end_stop_force(x: float, u: float, c) -> float:
    """Penalty spring-damper end stops at x = 0 and x = L, pushing only (docs/theory/piston.md#end-stops)."""
    if x > c.L:
        return min(0.0, -c.k_st * (x - c.L) - c.c_st * u)
    if x < 0.0:
        return max(0.0, -c.k_st * x - c.c_st * u)
    return 0.0


def check_valve_flow(dp: float, A_max: float, p_cr: float, c) -> float:
    """Smoothed check valve + orifice oil flow [m^3/s] for the pressure drop dp (docs/theory/check_valve.md#equations-si-pressures-gauge)."""
    A_leak = c.leak_fraction * A_max
    A = A_leak + (A_max - A_leak) * smoothstep((dp - p_cr) / c.dp_open)
    return c.C_d * A * math.sqrt(2.0 / c.rho) * dp / (dp * dp + c.dp_lam ** 2) ** 0.25


def bulk_modulus(p: float, c) -> float:
    """Oil bulk modulus [Pa] at gauge pressure p, by hydraulics.cavitation_model."""
    if c.cavitation_model == "entrained_air":
        return entrained_air_bulk_modulus(p, c)
    return guarded_bulk_modulus(p, c)


def entrained_air_bulk_modulus(p: float, c) -> float:
    """Liquid with entrained air, Simscape's mixture law with the air's pressure counted from the
    vapour pressure (docs/theory/hydraulic_chamber.md#entrained-air-cavitation-model)."""
    p_air_atm = c.p_atm - c.p_v            # pressure of the bubbles' air at 0 gauge
    # The bubbles hold oil vapour at p_v, so their air is at p_abs - p_v. max(.., 1e-6 Pa) only
    # guards non-physical trial states at or below p_v (none accepted in the tests): E is ~n*1e-6 Pa there.
    p_air = max(p + c.p_atm - c.p_v, 1e-6)
    gas_per_liquid = c.alpha_air * (p_air_atm / p_air) ** (1.0 / c.n_air)
    air_softening = c.alpha_air * p_air_atm ** (1.0 / c.n_air) * c.beta_e / (c.n_air * p_air ** ((c.n_air + 1.0) / c.n_air))
    return c.beta_e * (1.0 + gas_per_liquid) / (1.0 + air_softening)


def guarded_bulk_modulus(p: float, c) -> float:
    """Oil bulk modulus with the older cavitation guard, p gauge (docs/theory/hydraulic_chamber.md#cavitation-guard)."""
    if p >= c.p_g:
        return c.beta_e
    frac = min(1.0, max(0.0, (p + c.p_atm) / (c.p_g + c.p_atm)))  # 1 at p_g, 0 at absolute zero
    return c.beta_e * (c.beta_floor + (1.0 - c.beta_floor) * frac)


def accumulator_gas_pressure(V_ao: float, c) -> float:
    """Gauge gas pressure of the accumulator with restoring stops at empty and full (docs/theory/line_and_accumulator.md#accumulator)."""
    def polytropic(V):
        return (c.p_0 + c.p_atm) * (c.V_a0 / (c.V_a0 - V)) ** c.n_p - c.p_atm
    if V_ao < 0.0:
        return c.p_0 + c.k_hs * V_ao
    if V_ao > c.V_max:
        return polytropic(c.V_max) + c.k_hs * (V_ao - c.V_max)
    return polytropic(V_ao)


def softplus(z: float, eps: float) -> float:
    """eps*ln(1 + exp(z/eps)), evaluated without overflow (docs/theory/relief_valve.md#equations-si-p_u-gauge)."""
    return max(z, 0.0) + eps * math.log1p(math.exp(-abs(z) / eps))


def model(t: float, y, c, valve: ValveState) -> tuple[list, dict]:
    """Time derivatives of the state and the output signals at (t, y) (docs/theory/index.md#pages, docs/theory/outputs_and_metrics.md#output-signals)."""
    x, u, p1, T1, p2, T2 = y[I_X], y[I_U], y[I_P1], y[I_T1], y[I_P2], y[I_T2]
    p_oil = {j: y[i] for j, i in zip(OIL_CHAMBERS, (I_PA1, I_PA2, I_PB1, I_PB2))}
    p_u, omega = y[I_PU], y[I_OMEGA]
    theta = y[c.i_theta] if c.i_theta is not None else 0.0
    dy = [0.0] * c.n_states

    # 3.2/3.3 valve paths: chamber 1 has the +1 supply and the -1 exhaust path, chamber 2 the mirror
    f_plus, f_minus = valve_area_factors(t, valve, c)
    g_plus, g_minus = cutoff_gates(x, valve, f_plus, f_minus, c)
    q_s1, Tu_s1 = air_path_flow(c.p_s, c.T_s, p1, T1, c.S_sup * g_plus, c)     # supply -> 1
    q_e1, Tu_e1 = air_path_flow(c.p_atm, c.T_a, p1, T1, c.S_exh * f_minus, c)  # atmosphere -> 1
    q_s2, Tu_s2 = air_path_flow(c.p_s, c.T_s, p2, T2, c.S_sup * g_minus, c)    # supply -> 2
    q_e2, Tu_e2 = air_path_flow(c.p_atm, c.T_a, p2, T2, c.S_exh * f_plus, c)   # atmosphere -> 2

    # 3.4 air chambers
    V1, dV1 = c.V_p0 + c.A_p * x, c.A_p * u
    V2, dV2 = c.V_p0 + c.A_p * (c.L - x), -c.A_p * u
    dy[I_P1], dy[I_T1], Qdot1 = air_chamber(p1, T1, V1, dV1, [(q_s1, Tu_s1), (q_e1, Tu_e1)], c)
    dy[I_P2], dy[I_T2], Qdot2 = air_chamber(p2, T2, V2, dV2, [(q_s2, Tu_s2), (q_e2, Tu_e2)], c)

    # 3.5 piston-rod assembly (A1, B1 on side 1 push +x; A2, B2 push -x)
    F_drive = ((p1 - c.p_atm) * c.A_p - (p2 - c.p_atm) * c.A_p
               + (p_oil["A1"] - p_oil["A2"] + p_oil["B1"] - p_oil["B2"]) * c.A_h)
    dy[I_X] = u
    dy[I_U] = (F_drive - friction_force(u, c) + end_stop_force(x, u, c)) / c.M_p

    # 3.6 oil chambers: suction from the tank (0 gauge), delivery into the HP line
    Q_out_total = 0.0
    for j, i in zip(OIL_CHAMBERS, (I_PA1, I_PA2, I_PB1, I_PB2)):
        side1 = j.endswith("1")
        V = c.V_h0 + c.A_h * (x if side1 else c.L - x)
        dV = c.A_h * u if side1 else -c.A_h * u
        Q_in = check_valve_flow(0.0 - p_oil[j], c.A_s, c.p_cr_s, c)
        Q_out = check_valve_flow(p_oil[j] - p_u, c.A_or, c.p_cr_d, c)
        dy[i] = bulk_modulus(p_oil[j], c) / V * (Q_in - Q_out - dV)
        Q_out_total += Q_out

    # 3.8 motor flow, 3.11 relief, 3.10 accumulator, 3.7 HP line
    q_motor = c.D_m * omega + c.C_leak * p_u
    Q_rv = c.K_rv * softplus(p_u - c.p_rv, c.eps_rv) if c.relief else 0.0
    Q_acc = 0.0
    if c.accumulator:
        Q_acc = c.G_a * (p_u - accumulator_gas_pressure(y[c.i_vao], c))
        dy[c.i_vao] = Q_acc
    dy[I_PU] = bulk_modulus(p_u, c) / c.V_u * (Q_out_total - q_motor - Q_rv - Q_acc)

    # 3.9 motor and load
    T_fm = (c.T_cm + (c.T_sm - c.T_cm) * math.exp(-(omega / c.omega_s) ** 2)) * math.tanh(omega / c.omega_c)
    dy[I_OMEGA] = (c.D_m * p_u - c.B_m * omega - c.G * theta
                   - c.T_L * math.tanh(omega / c.omega_c) - T_fm) / c.J
    if c.i_theta is not None:
        dy[c.i_theta] = omega

    # section 4 outputs; the enthalpy flows are c_p*T_up*q (what energy_form "general" uses)
    signals = {
        "output_torque": c.D_m * p_u, "motor_flow": q_motor, "delivery_flow": Q_out_total,
        "relief_flow": Q_rv, "accumulator_flow": Q_acc, "valve_direction": float(valve.s),
        "air_mass_flow_1": q_s1 + q_e1, "air_mass_flow_2": q_s2 + q_e2,
        "air_enthalpy_flow_1": c.c_p * (q_s1 * Tu_s1 + q_e1 * Tu_e1),
        "air_enthalpy_flow_2": c.c_p * (q_s2 * Tu_s2 + q_e2 * Tu_e2),
        "heat_flow_1": Qdot1, "heat_flow_2": Qdot2,
        "supply_mass_flow": q_s1 + q_s2, "exhaust_mass_flow": -(q_e1 + q_e2),
        "friction_force": friction_force(u, c), "end_stop_force": end_stop_force(x, u, c),
    }
    return dy, signals


STATE_SIGNALS = ("piston_position", "piston_velocity", "air_pressure_1", "air_temperature_1",
                 "air_pressure_2", "air_temperature_2", "oil_pressure_A1", "oil_pressure_A2",
                 "oil_pressure_B1", "oil_pressure_B2", "delivery_pressure", "motor_speed")  # states 0-11


def absolute_tolerances(c) -> np.ndarray:
    """Per-state absolute tolerances (docs/theory/numerics.md#solver-tolerances)."""
    atol = [1e-6, 1e-5, 1.0, 1e-3, 1.0, 1e-3, 10.0, 10.0, 10.0, 10.0, 10.0, 1e-4]
    if c.i_theta is not None:
        atol.append(1e-4)
    if c.i_vao is not None:
        atol.append(1e-10)
    return np.array(atol)


def initial_state(c) -> np.ndarray:
    """x = u = 0, air at (p_atm, T_a), oil at 0 gauge, motor at rest, accumulator empty (section 2)."""
    y0 = np.zeros(c.n_states)
    y0[I_P1] = y0[I_P2] = c.p_atm
    y0[I_T1] = y0[I_T2] = c.T_a
    return y0


def default_output_times(duration: float, step: float = 1e-3) -> np.ndarray:
    """Uniform grid with the given step, including 0 and ``duration``."""
    k = int(math.floor(duration / step + 1e-9))
    t = np.arange(k + 1) * step
    if duration - t[-1] > 1e-12:
        t = np.append(t, duration)
    t[-1] = duration
    return t


# Options the reference does not implement, with the value it assumes (it was written for the
# model of docs/theory/ with an ideal source, through-rods and a horizontal axis).
NOT_COVERED = {"supply.regulator": "ideal", "convertor.air_rod_diameter_1": 0.0, "convertor.air_rod_diameter_2": 0.0,
               "convertor.oil_rod_diameter_1": 0.0, "convertor.oil_rod_diameter_2": 0.0,
               "convertor.orientation": "horizontal", "line.makeup_valve": False}


def _check_covered(pset) -> None:
    for name, assumed in NOT_COVERED.items():
        if pset[name] != assumed:
            raise ScenarioError(f"the reference implementation covers only {name} = {assumed!r}, "
                                f"not {pset.quantity_text(name)}")


def simulate_reference(pset, duration: float, t_eval=None, rtol: float = 1e-6,
                       method: str = "BDF") -> ReferenceResult:
    """Simulate the model for ``duration`` seconds (docs/theory/numerics.md for the numerics).

    Segment-wise integration: while no switch is pending, a terminal event watches the trigger
    position for the current valve command (x rising through L - delta_sw for s = +1, falling
    through delta_sw for s = -1); after a trigger the next segment ends at t_sw = t_trigger + t_d,
    where the valve reverses. With tau_v > 0 segments also end at the kinks of the transition
    ramp (t_sw + tau_v/2 and t_sw + tau_v). Dense output of every segment is sampled on t_eval.
    """
    if not (duration > 0.0 and math.isfinite(duration)):
        raise ScenarioError(f"duration = {duration!r} must be a positive number of seconds")
    if method not in ("BDF", "Radau"):
        raise ScenarioError(f"method = {method!r} must be 'BDF' or 'Radau'")
    if not rtol > 0.0:
        raise ScenarioError(f"rtol = {rtol!r} must be positive")
    _check_covered(pset)
    c = derive_constants(pset)
    t_out = default_output_times(duration) if t_eval is None else np.asarray(t_eval, dtype=float)
    if t_out.size and (t_out.min() < 0.0 or t_out.max() > duration):
        raise ScenarioError("t_eval must lie within [0, duration]")
    atol = absolute_tolerances(c)
    valve = ValveState()
    pending: float | None = None
    reversal_times: list[float] = []
    segments = []                         # (t0, t1, dense solution, valve snapshot)
    counters = {"rhs": 0}
    nfev = njev = 0

    t, y = 0.0, initial_state(c)
    wall_start = time.perf_counter()
    while t < duration:
        if pending is not None and t >= pending:              # dead time over: reverse the valve
            reversal_times.append(pending)
            valve = ValveState(-valve.s, valve.s, pending)
            pending = None
        snapshot = ValveState(valve.s, valve.s_prev, valve.t_sw)

        def rhs(tt, yy, v=snapshot):
            counters["rhs"] += 1
            return model(tt, yy, c, v)[0]

        t_end = duration if pending is None else min(pending, duration)
        if valve.t_sw is not None and c.tau_v > 0.0:
            for kink in (valve.t_sw + 0.5 * c.tau_v, valve.t_sw + c.tau_v):
                if t < kink < t_end:
                    t_end = kink
                    break
        events = None
        if pending is None:
            target = c.L - c.delta_sw if valve.s == +1 else c.delta_sw

            def trigger(tt, yy, target=target):
                return yy[I_X] - target
            trigger.terminal, trigger.direction = True, float(valve.s)
            events = [trigger]
        try:
            sol = solve_ivp(rhs, (t, t_end), y, method=method, rtol=rtol, atol=atol, first_step=1e-7,
                            dense_output=True, events=events)
        except (ValueError, ZeroDivisionError, OverflowError) as exc:
            raise SolverError(f"reference solver failed near t = {t:.6g} s with valve s = {valve.s:+d}: "
                              f"{exc}; try method='Radau' or a tighter rtol") from exc
        if sol.status < 0:
            raise SolverError(f"reference solver failed near t = {sol.t[-1]:.6g} s with valve s = "
                              f"{valve.s:+d}: {sol.message}; try method='Radau' or a tighter rtol")
        nfev, njev = nfev + sol.nfev, njev + sol.njev
        segments.append((t, sol.t[-1], sol.sol, snapshot))
        t, y = sol.t[-1], sol.y[:, -1].copy()
        if sol.status == 1:                                   # trigger reached
            pending = t + c.t_d
    signals = sample_signals(t_out, segments, c)
    return ReferenceResult(t_out, signals, reversal_times, nfev, time.perf_counter() - wall_start,
                           rhs_calls=counters["rhs"], njev=njev, segments=len(segments))


def sample_signals(t_out: np.ndarray, segments, c) -> dict:
    """Evaluate states and derived signals on t_out from the segments' dense output (docs/theory/outputs_and_metrics.md#output-signals)."""
    states = np.full((c.n_states, t_out.size), np.nan)
    owner = np.zeros(t_out.size, dtype=int)
    for k, (t0, t1, dense, _) in enumerate(segments):   # later segments win at shared boundaries
        mask = (t_out >= t0) & (t_out <= t1)
        if mask.any():
            states[:, mask], owner[mask] = dense(t_out[mask]), k
    signals = {name: states[i].copy() for i, name in enumerate(STATE_SIGNALS)}
    if c.i_theta is not None:
        signals["motor_angle"] = states[c.i_theta].copy()
    if c.i_vao is not None:
        signals["accumulator_oil_volume"] = states[c.i_vao].copy()
    derived = None
    for m, tm in enumerate(t_out):
        _, sig = model(tm, states[:, m], c, segments[owner[m]][3])
        if derived is None:
            derived = {name: np.empty(t_out.size) for name in sig}
        for name, value in sig.items():
            derived[name][m] = value
    signals.update(derived or {})
    return signals
