"""What the rig's sensors would read from a simulation: the sensor model (encoder pulse
counting, first-order lags of the flow and pressure sensors, seeded noise) and its readings at
any times of the simulated clock."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy.signal import lfilter

from alpc.errors import DataError
from alpc.results import display_unit

FLOW_SIGNALS_UNIT = "m^3/s"


@dataclass(frozen=True)
class SensorModel:
    """Sensor effects applied to simulated signals before they are compared with measurements.

    ``encoder_pulses`` [1/rev] and ``encoder_gate`` [s]: the speed is the count of encoder pulses
    in the gate before each sample, so it is a gate average quantised to 2*pi/(pulses*gate) rad/s.
    ``flow_time_constant`` [s]: first-order lag of the flow sensor(s) (0: ideal).
    ``pressure_time_constant`` [s]: first-order lag of the pressure (and torque) sensors: the
    transducer and the acquisition's anti-alias filter.
    ``noise``: signal name -> standard deviation of added white Gaussian noise [SI unit].
    ``seed`` makes noise and the encoder's initial phase repeatable.
    """

    encoder_pulses: int | None = None
    encoder_gate: float | None = None
    flow_time_constant: float = 0.0
    pressure_time_constant: float = 0.0
    noise: Mapping[str, float] = field(default_factory=dict)
    seed: int | None = 0

    def __post_init__(self):
        if self.encoder_pulses is not None and (not isinstance(self.encoder_pulses, int) or self.encoder_pulses < 1):
            raise DataError(f"encoder pulses = {self.encoder_pulses!r} must be a whole number >= 1 per revolution")
        if self.encoder_gate is not None and not (math.isfinite(self.encoder_gate) and self.encoder_gate > 0):
            raise DataError(f"encoder gate = {self.encoder_gate!r} s must be > 0")
        if self.encoder_gate is not None and self.encoder_pulses is None:
            raise DataError("an encoder gate needs the encoder pulses per revolution too")
        for label, value in (("flow", self.flow_time_constant), ("pressure", self.pressure_time_constant)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise DataError(f"{label} sensor time constant = {value!r} s must be >= 0")
        for name, std in self.noise.items():
            if not (math.isfinite(std) and std >= 0):
                raise DataError(f"noise of {name} = {std!r} must be >= 0")

    def describe(self) -> str:
        parts = []
        if self.encoder_pulses:
            gate = f"{self.encoder_gate * 1e3:g} ms gate" if self.encoder_gate else "gate = sample step"
            parts.append(f"speed encoder {self.encoder_pulses} pulses/rev, {gate}")
        if self.flow_time_constant:
            parts.append(f"flow sensor lag {self.flow_time_constant * 1e3:g} ms")
        if self.pressure_time_constant:
            parts.append(f"pressure/torque sensor lag {self.pressure_time_constant * 1e3:g} ms")
        for name, std in self.noise.items():
            unit, factor = display_unit(name, unit_of(name))
            parts.append(f"noise on {name} {std * factor:.3g} {unit} (std)")
        return "; ".join(parts) or "ideal sensors"


def unit_of(name: str) -> str:
    """The SI unit a measured signal is kept in (``alpc.measured.records.MEASURABLE``), empty if unknown."""
    from alpc.measured.records import MEASURABLE

    return MEASURABLE.get(name, "")


def first_order_lag(t, u, time_constant: float) -> np.ndarray:
    """Output [unit of u] of a first-order lag tau*dy/dt = u - y on a uniform grid ``t`` [s],
    exact for an input that is linear between samples, starting at rest (y(t0) = u(t0))."""
    u = np.asarray(u, dtype=float)
    if time_constant <= 0.0 or u.size < 2:
        return u.copy()
    h = float(t[1] - t[0])
    a = math.exp(-h / time_constant)
    c = time_constant / h * (1.0 - a)
    y, _ = lfilter([1.0 - c, c - a], [1.0, -a], u, zi=[a * u[0]])
    return y


class SimulatedSensors:
    """What the sensors of :class:`SensorModel` would read from simulation ``result``, at any
    times [s] of the simulated clock (:meth:`at`)."""

    def __init__(self, result, sensor: SensorModel):
        self.result, self.sensor = result, sensor
        self.t = result.t
        self._lagged: dict[str, np.ndarray] = {}
        self._integrals: dict[str, np.ndarray] = {}
        speed = result.signals["motor_speed"]
        self._angle = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(self.t))])
        self._phase = np.random.default_rng(sensor.seed).random()

    def time_constant(self, name) -> float:
        """The first-order lag [s] of the sensor of ``name`` (0: read instantly)."""
        return {FLOW_SIGNALS_UNIT: self.sensor.flow_time_constant, "Pa": self.sensor.pressure_time_constant,
                "N*m": self.sensor.pressure_time_constant}.get(self.result.units[name], 0.0)

    def instantaneous(self, name) -> bool:
        """Whether ``name`` is read at an instant (no lag, no encoder gate): the readings a fast
        event makes jump."""
        return self.time_constant(name) == 0.0 and not (name == "motor_speed" and self.sensor.encoder_pulses)

    def _grid(self, name):
        if name not in self._lagged:
            values = self.result[name]
            tau = self.time_constant(name)
            if tau > 0:
                values = first_order_lag(self.t, values, tau)
            self._lagged[name] = values
        return self._lagged[name]

    def _integral(self, name):
        if name not in self._integrals:
            values = self._grid(name)
            self._integrals[name] = np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1])
                                                                     * np.diff(self.t))])
        return self._integrals[name]

    def at(self, times, names, smooth: bool = False, gate: float | None = None, rng=None,
           aperture: float | Mapping[str, float] = 0.0) -> dict[str, np.ndarray]:
        """Sensor readings [SI] of ``names`` at simulated ``times``. ``smooth`` leaves out the
        random parts (quantisation, noise) and keeps the gate average and lag: what a
        least-squares fit should match. ``gate`` [s] is used when the sensor model has none.

        ``aperture`` [s] (one for all, or signal -> aperture; > 0 only with ``smooth``): each
        reading other than an encoder's is the mean over that window centred on its time, the
        expected value of a sample taken at an unknown instant within it. A fast event (a flow
        that stops within 1 ms at a stroke end) then moves a reading continuously as the event
        moves across a sample time, where an instantaneous reading would jump; the encoder's gate
        average is continuous already. Before the simulated start the window sees the t = 0 values."""
        times = np.asarray(times, dtype=float)
        apertures = aperture if isinstance(aperture, Mapping) else {name: aperture for name in names}
        if any(apertures.get(name, 0.0) for name in names) and not smooth:
            raise ValueError("an aperture is for smooth readings only")
        out = {}
        for name in names:
            width = apertures.get(name, 0.0)
            if name == "motor_speed" and self.sensor.encoder_pulses:
                out[name] = self._encoder(times, self.sensor.encoder_gate or gate, smooth)
            elif width > 0.0:
                out[name] = self._window_mean(name, times, width)
            else:
                out[name] = np.interp(times, self.t, self._grid(name))
            std = self.sensor.noise.get(name, 0.0)
            if std and not smooth:
                rng = rng if rng is not None else np.random.default_rng(self.sensor.seed)
                out[name] = out[name] + rng.normal(0.0, std, times.size)
        return out

    def _window_mean(self, name, times, width):
        """Mean of the reading of ``name`` over [t - width/2, t + width/2] for each t: the
        trapezoid integral of the output grid, held constant outside the simulated span."""
        values, integral = self._grid(name), self._integral(name)
        t0, t1 = self.t[0], self.t[-1]
        a, b = times - 0.5 * width, times + 0.5 * width

        def area(x):  # integral from t0 to x, extended by the end values outside [t0, t1]
            inside = np.interp(np.clip(x, t0, t1), self.t, integral)
            return inside + np.minimum(x - t0, 0.0) * values[0] + np.maximum(x - t1, 0.0) * values[-1]

        return (area(b) - area(a)) / width

    def _encoder(self, times, gate, smooth):
        if gate is None or gate <= 0:
            raise DataError("the encoder model needs a gate time (give --encoder-gate)")
        start, end = np.interp(times - gate, self.t, self._angle), np.interp(times, self.t, self._angle)
        if smooth:
            return (end - start) / gate
        per_pulse = 2.0 * math.pi / self.sensor.encoder_pulses
        counts = np.floor(end / per_pulse + self._phase) - np.floor(start / per_pulse + self._phase)
        return counts * per_pulse / gate
