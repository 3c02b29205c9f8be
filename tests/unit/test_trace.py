"""Trace metrics on synthetic signals with known answers (SAE J2951 definitions; the tolerance
band of SAE J1634: +-2 mph around the extreme cycle speed within +-1 s)."""
import numpy as np
import pytest

from alpc.analysis.trace import (BAND_MARGIN, j2951_ratings, time_outside_band, tolerance_band,
                                trace_lost_time)

t = np.arange(0.0, 100.0, 0.1)
v_ref = np.where((t > 20) & (t < 80), 10.0, 0.0)


def test_band_takes_the_extremes_within_one_second():
    """Oracle: hand calculation: 0.5 s before the step the upper band already sees 10 m/s; the
    lower band stays at 0 until 1 s after it (then 10 - 0.894 m/s)."""
    lower, upper = tolerance_band(t, v_ref)
    k = np.searchsorted(t, 19.5)
    assert upper[k] == pytest.approx(10.0 + BAND_MARGIN)
    assert lower[k] == 0.0
    k = np.searchsorted(t, 21.5)
    assert lower[k] == pytest.approx(10.0 - BAND_MARGIN)


def test_time_outside_band_and_rmsse_of_an_offset_trace():
    """Oracle: a trace 1.5 m/s below the cycle while it holds 10 m/s is outside the lower band
    (0.894 m/s) for the 58 s between 1 s after the step up and 1 s before the step down (0.1 s
    sampling); its RMSSE is 1.5 m/s * sqrt(60/100) in km/h."""
    v = np.where(v_ref > 0, v_ref - 1.5, 0.0)
    assert time_outside_band(t, v, v_ref) == pytest.approx(58.0, abs=0.25)
    r = j2951_ratings(t, v, v_ref, 500.0, lambda s: 0.0 * s)
    assert r["rmsse"] == pytest.approx(1.5 * np.sqrt(0.6) * 3.6, rel=0.01)
    assert r["distance_rating"] == pytest.approx(-15.0, rel=1e-3)


def test_trace_lost_after_two_seconds_below_the_band():
    """Oracle: a car that stops at t = 50 s is below the lower band from 50 s; lost once that lasts
    more than 2 s."""
    v = np.where(t < 50, v_ref, 0.0)
    assert trace_lost_time(t, v, v_ref) == pytest.approx(52.1, abs=0.051)
    assert trace_lost_time(t, v_ref, v_ref) is None


def test_energy_and_inertial_ratings_of_a_scaled_trace():
    """Oracle: with no road load, the tractive energy is the inertial work: a trace at 90 % speed
    has 0.9^2 of both (ratings -19 %)."""
    ramp = np.clip(t, 0, 50) * 0.4
    r = j2951_ratings(t, 0.9 * ramp, ramp, 500.0, lambda s: 0.0 * s)
    assert r["energy_rating"] == pytest.approx(-19.0, rel=1e-3)
    assert r["inertial_work_rating"] == pytest.approx(-19.0, rel=1e-3)


def test_band_and_trace_lost_equal_their_sample_by_sample_definitions():
    """Oracle: the definitions written as loops over the samples (the band: min/max of v_ref over
    [t - 1 s, t + 1 s]; lost: the first sample more than 2 s into an unbroken run below the band),
    on random traces with uneven steps; equal exactly."""
    from alpc.analysis.trace import BAND_MARGIN, LOST_AFTER, trace_lost_time

    rng = np.random.default_rng(7)
    for _ in range(20):
        t = np.cumsum(rng.uniform(0.02, 0.6, 400))
        v_ref = np.abs(np.cumsum(rng.normal(0.0, 0.5, len(t))))
        v = v_ref + rng.normal(-1.0, 1.5, len(t))
        lower, upper = tolerance_band(t, v_ref)
        for k in range(len(t)):
            inside = v_ref[(t >= t[k] - 1.0 - 1e-9) & (t <= t[k] + 1.0 + 1e-9)]
            assert lower[k] == max(inside.min() - BAND_MARGIN, 0.0) and upper[k] == inside.max() + BAND_MARGIN
        below, start, expected = (lower > 0.0) & (v < lower), None, None
        for k in range(len(t)):
            start = (t[k] if start is None else start) if below[k] else None
            if start is not None and t[k] - start > LOST_AFTER:
                expected = float(t[k])
                break
        assert trace_lost_time(t, v, v_ref) == expected
