"""The fast path (numba + CVODE) against the independent readable reference (numpy + scipy BDF).

Oracle: alpc.model.reference, written separately from the equations of docs/theory/. Tolerances: per-cycle means of torque,
speed and flow within 0.5 %; reversal times within 2 ms; torque and speed time series within
2 % NRMSE (normalised by the range), which allows the small phase drift that accumulates from
slightly different event times.
"""
import numpy as np
import pytest

from alpc.analysis import metrics
from alpc.model.reference import simulate_reference


@pytest.mark.parametrize("name, duration", [("paper", 30.0), ("paper-experiment", 20.0)])
def test_fast_path_agrees_with_reference(name, duration, request):
    fast = request.getfixturevalue("paper_run" if name == "paper" else "experiment_run")
    assert fast.scenario.duration == duration
    ref = simulate_reference(fast.parameters, duration, t_eval=fast.t)
    assert len(ref.reversal_times) == len(fast.reversal_times)
    assert np.max(np.abs(np.array(ref.reversal_times) - fast.reversal_times)) < 2e-3
    for signal in ("output_torque", "motor_speed", "motor_flow"):
        a = metrics.cycle_statistics(fast.t, fast[signal], fast.reversal_times)["mean"]
        b = metrics.cycle_statistics(ref.t, ref.signals[signal], ref.reversal_times)["mean"]
        assert a == pytest.approx(b, rel=5e-3), signal
    for signal in ("output_torque", "motor_speed", "delivery_pressure", "piston_position"):
        x, y = fast[signal], ref.signals[signal]
        nrmse = np.sqrt(np.mean((x - y) ** 2)) / np.ptp(y)
        assert nrmse < 0.02, (signal, nrmse)
