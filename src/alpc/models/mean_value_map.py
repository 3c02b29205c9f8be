"""The mean-value convertor's map (docs/theory/mean_value.md): the cycle-averaged oil delivery and
air use of the convertor as functions of supply pressure and delivery pressure, measured by
alpc's own detailed convertor model and kept in alpc's cache (:mod:`alpc.caches`).

One map point is one detailed run of the convertor alone (:mod:`alpc.model.system`) with the car
set's convertor parameters, an ideal supply at ``p_s`` and the motor held at a speed ``omega``
(a load inertia so large that the speed does not change over a stroke, as the car's mass holds
it): the delivery pressure settles where the convertor delivers what the motor draws, so the run
gives (mean delivery pressure, mean delivered oil flow, mean air mass flow) averaged over
:data:`AVERAGED_CYCLES` complete cycles after :data:`SETTLING_REVERSALS` reversals. A speed is
imposed rather than a delivery pressure or a load torque because that is the car's situation: a
pressure source on the line would hide the line's and accumulator's dip at each reversal, and a
torque on the motor's own small inertia would let the speed ripple with the torque, which the car
does not.

Each supply-pressure row's points, sorted by delivery pressure, are extended to the row's stall
pressure (zero flow, extrapolated linearly from the two slowest points) and resampled onto a
normalised pressure grid ``s = p_u / p_u,stall``, so every row has the same columns; a row of zero
flow at the supply pressure that just balances the piston's static friction closes the map below.

The map is the convertor's, not the car's: its speeds are set by the piston's speed (a motor
speed delivers a piston speed through the convertor's own oil area and motor displacement) and
its rows by a preferred number (ISO 3, R10) at or above the regulator's maximum set pressure, so
a design search over the tank, the regulator's set pressure within one step of the series, the
gear ratio, the wheel or the driver shares one map per convertor.
"""
from __future__ import annotations

import io
import math
from dataclasses import dataclass, replace

import numpy as np

from alpc import caches
from alpc.model import layout as L

#: fractions of the map's top pressure (:func:`top_pressure`) of its supply-pressure rows (gauge)
PRESSURE_FRACTIONS = (0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0)
#: the motor speeds of each row, as fractions of the speed that moves the piston at :data:`TOP_PISTON_SPEED`
SPEED_FRACTIONS = (0.005, 0.01, 0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3, 0.4, 0.55, 0.7, 0.85, 1.0)
#: [m/s] piston speed of the fastest map point: above what the air valve lets any shipped
#: convertor reach (its points at the two fastest speeds are starved), so each row reaches its
#: lowest delivery pressure
TOP_PISTON_SPEED = 5.4
#: ISO 3's R10 preferred numbers: the map's top pressure is the first of them x 10^k at or above
#: the regulator's maximum set pressure (so nearby set pressures share a map)
R10 = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
SETTLING_REVERSALS = 4  # reversals left out before averaging (the accumulator and line settle) [A]
AVERAGED_CYCLES = 2  # complete cycles averaged per point (4 reversals)
HELD_INERTIA = 1e7  # [kg m^2] the motor's inertia in a map run: its speed is held over every stroke
#: the normalised delivery-pressure columns s = p_u / p_u,stall, denser towards the stall, and one
#: past it (no flow there), so the flow meets zero at the stall with zero slope
S_GRID = tuple(float(v) for v in 1.0 - np.linspace(1.0, 0.0, 41) ** 2) + (1.1,)
#: the colder supply temperature of the probes that measure how the map scales with it, below ambient [K]
PROBE_COOLING = 20.0
#: the probes: (fraction of the top pressure, index into SPEED_FRACTIONS)
PROBES = ((0.3, 10), (0.6, 10), (1.0, 10))
MAP_VERSION = 4  # changes when the map's recipe does, so older cached maps are rebuilt
RTOL = 1e-6


@dataclass(frozen=True)
class ConvertorMap:
    """The table: ``rows`` supply pressures [Pa gauge] (the first one of zero flow),
    ``stall`` each row's stall delivery pressure [Pa gauge], ``s`` the normalised delivery
    pressure columns, ``flow`` the delivered oil flow [m^3/s] and ``air`` the air used per oil
    volume delivered [kg/m^3] (rows x columns) at supply temperature ``temperature`` [K];
    ``points`` the raw detailed runs (p_s [Pa gauge], omega [rad/s], p_u [Pa gauge], delivered
    flow [m^3/s], air mass flow [kg/s]); ``provenance`` where it came from; ``pace_exponent`` how
    the delivered flow scales with the supply temperature at the same pressures, (T_s / T_map)^e
    (:func:`pace_exponent`)."""

    rows: np.ndarray
    stall: np.ndarray
    s: np.ndarray
    flow: np.ndarray
    air: np.ndarray
    temperature: float
    points: np.ndarray
    provenance: dict
    pace_exponent: float = 0.5

    @property
    def detailed_runs(self) -> int:
        """How many detailed convertor runs the map cost (its points and the temperature probes)."""
        return int(self.provenance.get("detailed_runs", len(self.points)))

    def packed(self) -> np.ndarray:
        """The map as the compiled lookup reads it (:func:`alpc.model.mean_value_lookup.map_lookup`):
        [rows, columns, temperature, pace exponent, rows..., stall..., s..., flow..., air...,
        d flow/ds..., d air/ds...], the slopes those of a shape-preserving cubic (:func:`pchip_slopes`)."""
        return np.concatenate([[len(self.rows), len(self.s), self.temperature, self.pace_exponent], self.rows, self.stall, self.s,
                               self.flow.ravel(), self.air.ravel(), pchip_slopes(self.s, self.flow).ravel(),
                               pchip_slopes(self.s, self.air).ravel()])

    def to_bytes(self) -> bytes:
        import json

        out = io.BytesIO()
        np.savez(out, rows=self.rows, stall=self.stall, s=self.s, flow=self.flow, air=self.air,
                 temperature=self.temperature, points=self.points, pace_exponent=self.pace_exponent,
                 provenance=np.array(json.dumps(self.provenance, sort_keys=True)))
        return out.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> "ConvertorMap":
        import json

        z = np.load(io.BytesIO(data), allow_pickle=False)
        return cls(z["rows"], z["stall"], z["s"], z["flow"], z["air"], float(z["temperature"]), z["points"],
                   json.loads(str(z["provenance"])), float(z["pace_exponent"]))


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The slopes along the last axis of ``y`` at the points ``x`` of a shape-preserving cubic
    (Fritsch and Butland: the weighted harmonic mean of the neighbouring secants, zero where they
    differ in sign or one is zero; the end secants at the ends), so the map has no overshoot and
    a continuous slope: CVODE's error test sees no kink at its columns."""
    x, y = np.asarray(x, float), np.atleast_2d(np.asarray(y, float))
    h = np.diff(x)
    d = np.diff(y, axis=-1) / h
    m = np.empty_like(y)
    m[:, 0], m[:, -1] = d[:, 0], d[:, -1]
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same = d[:, :-1] * d[:, 1:] > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / d[:, :-1] + w2 / d[:, 1:])
    m[:, 1:-1] = np.where(same, harmonic, 0.0)
    return m


def map_parameters(pset, supply_gauge: float, temperature: float | None = None):
    """The convertor alone as the map runs it: the car set's convertor with an ideal supply at
    ``supply_gauge`` [Pa] and the air at ambient temperature (or ``temperature`` [K]; the car's
    heat exchanger brings it near ambient, and the mean-value car scales the map to the
    temperature it has)."""
    T_s = pset["ambient.temperature"] if temperature is None else float(temperature)
    return pset.with_values({"supply.regulator": "ideal", "supply.pressure": float(supply_gauge),
                             "supply.temperature": T_s}, origin="the mean-value map")


def map_point(pset, supply_gauge: float, speed: float, temperature: float | None = None
              ) -> tuple[float, float, float, dict]:
    """One detailed run at supply ``supply_gauge`` [Pa gauge] (air at ``temperature`` [K], ambient
    by default) and motor speed ``speed`` [rad/s]:
    (mean delivery pressure [Pa gauge], mean delivered oil flow [m^3/s], mean supplied air mass
    flow [kg/s], solver statistics), averaged over complete cycles after the settling reversals."""
    from alpc.model.derived import derived_quantities, initial_state
    from alpc.models.convertor import CONVERTOR, pack_buffer
    from alpc.solver.integrate import integrate

    p = map_parameters(pset, supply_gauge, temperature)
    d = derived_quantities(p)
    buffer = pack_buffer(p)
    buffer[L.K_J] = HELD_INERTIA
    buffer[L.K_B] = buffer[L.K_G] = buffer[L.K_T_L] = 0.0
    y = initial_state(p)
    y[L.W] = speed
    stroke_time = 2.0 * d["A_h2"] * p["convertor.stroke"] / (d["D_m"] * speed)
    last = SETTLING_REVERSALS + 2 * AVERAGED_CYCLES
    duration = stroke_time * 3.0 * (last + 1) + 2.0  # room for slow strokes at low pressure
    grid = np.linspace(0.0, duration, 401)
    raw = integrate(CONVERTOR.system, buffer, y, grid, rtol=RTOL, atol_scale=1e-6, max_steps=5_000_000,
                    until_reversals=last + 1)
    r, q = raw.reversal_times, raw.reversal_quadratures
    if len(r) <= last:
        return math.nan, 0.0, 0.0, dict(raw.statistics)
    a, b = SETTLING_REVERSALS, last
    dt = r[b] - r[a]
    dq = q[b] - q[a]
    pu = dq[L.Q_HYDRAULIC_WORK] / (d["D_m"] * speed * dt)  # torque D_m p_u at a held speed
    return pu, dq[L.Q_DELIVERED_OIL_VOLUME] / dt, dq[L.Q_SUPPLIED_AIR_MASS] / dt, dict(raw.statistics)


def speeds(pset) -> np.ndarray:
    """[rad/s] the motor speeds of each row: the fractions of the speed at which the motor draws
    what the piston delivers at :data:`TOP_PISTON_SPEED` (the convertor's own oil area and motor
    displacement; the car's gear and wheel do not enter)."""
    from alpc.model.derived import derived_quantities

    d = derived_quantities(map_parameters(pset, top_pressure(pset)))
    return TOP_PISTON_SPEED * d["A_h2"] / d["D_m"] * np.asarray(SPEED_FRACTIONS)


def top_pressure(pset) -> float:
    """[Pa gauge] the map's top supply-pressure row: the first R10 preferred number (x 10^k Pa) at
    or above ``regulator.max_set_pressure``, the highest pressure the regulator sets (1 MPa for
    1 MPa, 1.25 MPa for 1.1 MPa)."""
    p_max = float(pset["regulator.max_set_pressure"])
    decade = 10.0 ** math.floor(math.log10(p_max))
    for step in R10 + (10.0,):
        top = float(f"{step * decade:.6g}")  # 1.25e6, not 1.2500000000000002e6
        if top >= p_max * (1.0 - 1e-12):
            return top
    raise AssertionError("unreachable: the series ends at 10 x its decade")


def zero_flow_pressure(pset) -> float:
    """[Pa gauge] the supply pressure that just balances the piston's static friction: no flow below."""
    from alpc.model.derived import derived_quantities

    return pset["friction.static"] / derived_quantities(pset)["A_p1"]


def _row(points: list[tuple[float, float, float]]) -> tuple[float, np.ndarray, np.ndarray]:
    """One supply pressure's points (p_u, flow, air mass flow) -> (stall pressure, flow and air per
    oil volume on the :data:`S_GRID` columns). The air per oil volume is what is interpolated,
    not the air mass flow: it goes as the supply air's density, nearly linear in supply pressure,
    and stays finite at the stall, where both flows vanish."""
    pts = sorted((p for p in points if math.isfinite(p[0])), key=lambda p: p[0])
    kept = []
    for p in pts:  # delivery pressure up, flow down: drop points that break it (the starved, pu ~ 0)
        if not kept or (p[0] > kept[-1][0] and p[1] < kept[-1][1]):
            kept.append(p)
    (p1, q1, m1), (p2, q2, m2) = kept[-1], kept[-2]
    stall = p1 + (p1 - p2) * q1 / max(q2 - q1, 1e-30)  # the flow's line through the two slowest, at zero
    pu = np.array([p[0] for p in kept] + [stall])
    flow = np.array([p[1] for p in kept] + [0.0])
    ratio = np.array([p[2] / p[1] for p in kept] + [m1 / q1])  # air per oil volume: the slowest's at the stall
    s = pu / stall
    grid = np.asarray(S_GRID)
    return stall, np.interp(grid, s, flow), np.interp(grid, s, ratio)


def parts(pset) -> dict:
    """Everything that decides the map: the convertor exactly as the map's runs pack it (at the top
    row), the rows, speeds and recipe, and alpc's compiled sources (a model change rebuilds it)."""
    from alpc.model.derived import pack
    from alpc.numba_cache import sources_digest

    return {"kind": "mean-value-map", "version": MAP_VERSION,
            "convertor": [float(v) for v in pack(map_parameters(pset, top_pressure(pset)))],
            "top_pressure": top_pressure(pset), "speeds": [float(v) for v in speeds(pset)],
            "pressures": PRESSURE_FRACTIONS, "s": S_GRID, "settling": SETTLING_REVERSALS,
            "cycles": AVERAGED_CYCLES, "rtol": RTOL, "sources": sources_digest()}


def build_map(pset) -> ConvertorMap:
    """The map of ``pset``'s convertor, from ``len(PRESSURE_FRACTIONS) * len(SPEED_FRACTIONS)``
    detailed runs."""
    from alpc.version import __version__

    p_max = top_pressure(pset)
    rows, stall, flow, air, points = [zero_flow_pressure(pset)], [0.0], [np.zeros(len(S_GRID))], [None], []
    steps = 0
    for fraction in PRESSURE_FRACTIONS:
        p_s = fraction * p_max
        row = []
        for w in speeds(pset):
            pu, q, m, stats = map_point(pset, p_s, float(w))
            steps += int(stats.get("steps", 0))
            row.append((pu, q, m))
            points.append((p_s, float(w), pu, q, m))
        p_stall, f, a = _row(row)
        rows.append(p_s)
        stall.append(p_stall)
        flow.append(f)
        air.append(a)
    air[0] = air[1]  # no flow in the zero-flow row: its air per oil volume is the next row's
    table = ConvertorMap(np.array(rows), np.array(stall), np.asarray(S_GRID), np.array(flow), np.array(air),
                         float(pset["ambient.temperature"]), np.array(points), {})
    exponent, probes = pace_exponent(pset, table)
    provenance = {"built_by": f"alpc {__version__}", "parameter_set": getattr(pset, "label", pset.name),
                  "recipe": "alpc.model.mean_value_map.build_map: detailed convertor runs at held motor speeds, "
                            f"averaged over {AVERAGED_CYCLES} cycles after {SETTLING_REVERSALS} reversals",
                  "detailed_runs": len(points) + len(probes), "solver_steps": steps,
                  "temperature_probes": probes, "key": caches.key(parts(pset))}
    return replace(table, provenance=provenance, pace_exponent=exponent)


def pace_exponent(pset, table: ConvertorMap) -> tuple[float, list]:
    """The exponent e of the delivered flow's scaling with the supply temperature at the same
    pressures, (T_s / T_map)^e, from detailed runs (:data:`PROBES`) with the air
    :data:`PROBE_COOLING` colder: the e at which the map's delivery pressure at each probe's flow
    is the probe's (bisection), averaged, within [0, 0.5] (0.5: all the pace is the valves', whose
    volume flows go as sqrt(T); 0: none, the piston's friction and inertia set it). Returns e and
    the probes (p_s, omega, T, p_u, flow, e)."""
    cold = table.temperature - PROBE_COOLING
    found, probes = [], []
    for fraction, k in PROBES:
        p_s, w = fraction * top_pressure(pset), float(speeds(pset)[k])
        pu, q, _, _ = map_point(pset, p_s, w, temperature=cold)
        lo, hi = 0.0, 1.0
        for _ in range(30):  # the pressure falls with the exponent (more flow from the same pressures)
            e = 0.5 * (lo + hi)
            if delivery_pressure(replace(table, pace_exponent=e), p_s, q, temperature=cold) > pu:
                lo = e
            else:
                hi = e
        found.append(0.5 * (lo + hi))
        probes.append((p_s, w, cold, pu, q, found[-1]))
    return float(min(max(np.mean(found), 0.0), 0.5)), probes


_memo: dict[str, ConvertorMap] = {}
KIND = "mean-value-map"


def cache_places(file_key: str) -> list:
    """Where the map of key ``file_key`` is kept (:func:`alpc.caches.places`): one file per key,
    so the maps of several designs stand side by side."""
    return caches.places("models/__pycache__", f"mean_value_map-{file_key[:24]}.npz")


def convertor_map(pset, *, rebuild: bool = False) -> ConvertorMap:
    """The map of ``pset``'s convertor: from this process's memo, alpc's cache, or built (and then
    kept in both). A map of other parameters or of another alpc is never read as this one."""
    file_key = caches.key(parts(pset))
    if not rebuild and file_key in _memo:
        return _memo[file_key]
    places = cache_places(file_key)
    if not rebuild:
        for place in places:
            data = caches.read(place, KIND, file_key)
            if data is not None:
                _memo[file_key] = ConvertorMap.from_bytes(data)
                return _memo[file_key]
    built = build_map(pset)
    caches.write(places, caches.envelope(KIND, file_key, built.to_bytes()))
    _memo[file_key] = built
    return built


def delivery_pressure(table: ConvertorMap, supply_gauge: float, flow: float, temperature: float | None = None
                      ) -> float:
    """[Pa gauge] the delivery pressure at which the map delivers ``flow`` [m^3/s] at supply
    ``supply_gauge`` [Pa gauge] and supply temperature ``temperature`` [K] (the map's by default;
    scaled as the mean-value convertor scales it) (bisection: the flow falls with the delivery
    pressure), 0 when it cannot deliver that much: the pressure a held speed settles at, the map's
    answer to :func:`map_point`."""
    from alpc.model.mean_value_lookup import map_lookup

    if temperature is not None:
        flow = flow / (temperature / table.temperature) ** table.pace_exponent  # mean_value_system's pace
    packed = table.packed()
    lo, hi = 0.0, float(np.max(table.stall)) * 1.01
    if map_lookup(supply_gauge, lo, packed)[0] <= flow:
        return 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if map_lookup(supply_gauge, mid, packed)[0] > flow else (lo, mid)
    return 0.5 * (lo + hi)
