"""Tests of alpc.analysis.metrics on synthetic signals with known answers.

Each test states its oracle (analytic value or known construction) and its tolerance.
"""

import numpy as np
import pytest

from alpc.analysis.metrics import (
    count_strokes_and_cycles,
    cycle_statistics,
    cycle_windows,
    peak_to_peak,
    sharp_points,
    stroke_windows,
    time_weighted_mean,
    time_weighted_variance,
    window,
)

EXACT = 1e-12  # relative tolerance for results that are exact up to round-off


# ------------------------------------------------------------------------------ sine


def _nonuniform_sine(amplitude, period, n_periods):
    """Sine sampled densely (dt = P/10⁴) where it is positive, coarsely (P/100) where negative."""
    fine = np.arange(0.0, n_periods * period, period / 1e4)
    fine = fine[np.sin(2 * np.pi * fine / period) > 0]
    coarse = np.arange(0.0, n_periods * period + 1e-12, period / 100)
    t = np.union1d(fine, coarse)
    return t, amplitude * np.sin(2 * np.pi * t / period)


def test_sine_nonuniform_sampling_mean_and_variance():
    """Oracle: over an integer number of periods, mean = 0 and variance = A²/2.

    Tolerance: the coarse steps h = P/100 give a piecewise-linear interpolation error of at most
    (h·ω)²/8 ≈ 5e-4 relative; we allow 1e-3·A for the mean and 1e-3 relative for the variance.
    The same samples fed to np.mean/np.var are off by > 20 %, which shows the weighting matters.
    """
    amplitude, period = 3.0, 0.8
    t, y = _nonuniform_sine(amplitude, period, n_periods=3)
    assert np.max(np.diff(t)) / np.min(np.diff(t)) > 50  # really non-uniform

    assert time_weighted_mean(t, y) == pytest.approx(0.0, abs=1e-3 * amplitude)
    assert time_weighted_variance(t, y) == pytest.approx(amplitude**2 / 2, rel=1e-3)

    assert abs(np.mean(y)) > 0.2 * amplitude
    assert abs(np.var(y) - amplitude**2 / 2) > 0.2 * amplitude**2 / 2


def test_sine_peak_to_peak():
    """Oracle: the samples include the sine crests ±A (t = P/4, 3P/4). Tolerance: 1e-9 relative."""
    t = np.linspace(0.0, 2.0, 801)
    assert peak_to_peak(t, 1.5 * np.sin(2 * np.pi * t)) == pytest.approx(3.0, rel=1e-9)


# ------------------------------------------------------------------------------ exact cases


def test_linear_ramp_exact_on_random_grid():
    """Oracle: y = a + s·t on [t0, t0+T] has mean a + s·(t0 + T/2) and variance s²T²/12 exactly.

    Tolerance: 1e-12 relative (round-off), on a random non-uniform grid.
    """
    rng = np.random.default_rng(1)
    t0, duration, a, s = 2.0, 5.0, -1.0, 4.0
    t = np.sort(np.concatenate([[t0, t0 + duration], rng.uniform(t0, t0 + duration, 37)]))
    y = a + s * t
    assert time_weighted_mean(t, y) == pytest.approx(a + s * (t0 + duration / 2), rel=EXACT)
    assert time_weighted_variance(t, y) == pytest.approx(s**2 * duration**2 / 12, rel=EXACT)
    # With only the two end points, trapezoid of squared deviations would give s²T²/4 instead.
    assert time_weighted_variance([0.0, duration], [0.0, s * duration]) == pytest.approx(
        s**2 * duration**2 / 12, rel=EXACT
    )


def test_triangle_wave_sampled_at_vertices_is_exact():
    """Oracle: a triangle wave of amplitude A has mean 0 and variance A²/3.

    Sampled only at its vertices (all samples ±A), np.var gives A² and a trapezoid of squared
    deviations gives A² too; the exact piecewise-linear integral must give A²/3. Tolerance 1e-12.
    """
    amplitude = 2.0
    t = np.arange(0.0, 10.5, 0.5)  # 20 half-periods
    y = amplitude * np.where(np.arange(t.size) % 2 == 0, -1.0, 1.0)
    assert time_weighted_mean(t, y) == pytest.approx(0.0, abs=EXACT)
    assert time_weighted_variance(t, y) == pytest.approx(amplitude**2 / 3, rel=EXACT)
    assert np.var(y) > 2 * amplitude**2 / 3  # sample variance is far off (~A²)


@pytest.mark.parametrize("duty", [0.5, 0.3])
def test_square_wave_with_jumps_as_repeated_times(duty):
    """Oracle: square wave ±A with duty d: mean A(2d − 1), variance 4A²d(1 − d), p-p 2A.

    Jumps are given as two samples at the same time (as an event-driven solver outputs them),
    and the high phase is sampled 10x denser than the low one. Tolerance: 1e-12 (exact).
    """
    amplitude, period, n = 1.5, 0.2, 7
    t_parts, y_parts = [], []
    for k in range(n):
        t_rise, t_fall = k * period, (k + duty) * period
        t_parts += [np.linspace(t_rise, t_fall, 41), np.linspace(t_fall, (k + 1) * period, 5)]
        y_parts += [np.full(41, amplitude), np.full(5, -amplitude)]
    t, y = np.concatenate(t_parts), np.concatenate(y_parts)
    assert np.any(np.diff(t) == 0)
    assert time_weighted_mean(t, y) == pytest.approx(amplitude * (2 * duty - 1), abs=EXACT)
    assert time_weighted_variance(t, y) == pytest.approx(
        4 * amplitude**2 * duty * (1 - duty), rel=EXACT
    )
    assert peak_to_peak(t, y) == pytest.approx(2 * amplitude, rel=EXACT)


# ------------------------------------------------------------------------------ window


def test_window_inserts_interpolated_end_points():
    """Oracle: a ramp y = 3t windowed to [a, b] starts at (a, 3a), ends at (b, 3b), has mean
    3(a+b)/2 and keeps every interior sample. Tolerance: 1e-12."""
    t = np.array([0.0, 0.4, 1.0, 1.1, 2.0, 3.0])
    tw, yw = window(t, 3 * t, 0.7, 2.5)
    np.testing.assert_allclose(tw, [0.7, 1.0, 1.1, 2.0, 2.5], rtol=EXACT)
    np.testing.assert_allclose(yw, 3 * tw, rtol=EXACT)
    assert time_weighted_mean(tw, yw) == pytest.approx(3 * (0.7 + 2.5) / 2, rel=EXACT)
    # Both ends inside one step, and both ends on samples.
    tw, yw = window(t, 3 * t, 0.1, 0.2)
    np.testing.assert_allclose(tw, [0.1, 0.2], rtol=EXACT)
    np.testing.assert_allclose(yw, [0.3, 0.6], rtol=EXACT)
    tw, _ = window(t, 3 * t, 0.4, 2.0)
    np.testing.assert_array_equal(tw, [0.4, 1.0, 1.1, 2.0])


def test_window_keeps_inside_of_jumps_at_its_ends():
    """Oracle: with jumps at t = 1 (0 -> 5) and t = 2 (5 -> 9), the window [1, 2] sees only the
    constant 5: p-p 0 and variance 0 exactly."""
    t = np.array([0.0, 1.0, 1.0, 1.5, 2.0, 2.0, 3.0])
    y = np.array([0.0, 0.0, 5.0, 5.0, 5.0, 9.0, 9.0])
    tw, yw = window(t, y, 1.0, 2.0)
    np.testing.assert_array_equal(yw, [5.0, 5.0, 5.0])
    assert peak_to_peak(tw, yw) == 0.0
    assert time_weighted_variance(tw, yw) == 0.0


def test_window_rejects_outside_or_empty_range():
    """Oracle: no extrapolation; windows must satisfy t[0] <= t_start < t_end <= t[-1]."""
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="not inside"):
        window(t, t, -0.1, 0.5)
    with pytest.raises(ValueError, match="not inside"):
        window(t, t, 0.5, 1.1)
    with pytest.raises(ValueError, match="t_start < t_end"):
        window(t, t, 0.5, 0.5)


# ------------------------------------------------------------------------------ strokes, cycles

REVERSALS = [0.3, 0.8, 1.4, 1.9, 2.5, 3.0, 3.6, 4.1]  # 8 reversals -> 7 strokes, 3 cycles


def test_stroke_windows_from_known_reversals():
    """Oracle: strokes are the consecutive pairs of the reversal list. Tolerance: exact."""
    strokes = stroke_windows(REVERSALS)
    assert strokes == list(zip(REVERSALS[:-1], REVERSALS[1:]))
    assert len(strokes) == 7
    assert stroke_windows([0.3]) == []


def test_cycle_windows_from_known_reversals():
    """Oracle: cycles are [r0, r2], [r2, r4], [r4, r6] (r7 starts an incomplete cycle); the
    default skips the first. t = 0 is not a reversal, so no cycle starts at 0. Exact."""
    assert cycle_windows(REVERSALS, skip_cycles=0) == [(0.3, 1.4), (1.4, 2.5), (2.5, 3.6)]
    assert cycle_windows(REVERSALS) == [(1.4, 2.5), (2.5, 3.6)]
    assert cycle_windows(REVERSALS, skip_cycles=2) == [(2.5, 3.6)]
    assert cycle_windows(REVERSALS, skip_cycles=3) == []
    assert cycle_windows(REVERSALS[:7]) == cycle_windows(REVERSALS)
    assert cycle_windows(REVERSALS[:6]) == [(1.4, 2.5)]


def test_count_strokes_and_cycles():
    """Oracle: n reversals up to t_end give n − 1 strokes and (n − 1) // 2 cycles. Exact."""
    assert count_strokes_and_cycles(REVERSALS, t_end=5.0) == (7, 3)
    assert count_strokes_and_cycles(REVERSALS, t_end=2.0) == (3, 1)  # 4 reversals <= 2.0
    assert count_strokes_and_cycles(REVERSALS, t_end=1.4) == (2, 1)  # reversal at t_end counts
    assert count_strokes_and_cycles(REVERSALS, t_end=0.5) == (0, 0)
    assert count_strokes_and_cycles([], t_end=1.0) == (0, 0)
    counted = count_strokes_and_cycles(REVERSALS, t_end=5.0)
    assert counted.cycles == len(cycle_windows(REVERSALS, skip_cycles=0))


def _sawtooth(reversals, offsets, slope, samples_per_cycle=50):
    """Per cycle [r_2j, r_2j+2]: y = offsets[j] + slope·(t − r_2j), a jump at each cycle start.
    Before r0 and after the last full cycle the signal is a wild constant (must not leak in)."""
    t_parts, y_parts = [np.array([0.0, reversals[0]])], [np.array([1e3, 1e3])]
    for j in range(len(offsets)):
        start, end = reversals[2 * j], reversals[2 * j + 2]
        tc = np.linspace(start, end, samples_per_cycle)
        t_parts.append(tc)
        y_parts.append(offsets[j] + slope * (tc - start))
    t_parts.append(np.array([reversals[2 * len(offsets)], reversals[-1] + 0.5]))
    y_parts.append(np.array([-1e3, -1e3]))
    return np.concatenate(t_parts), np.concatenate(y_parts)


def test_cycle_statistics_on_sawtooth():
    """Oracle: a sawtooth ramp of slope s over cycle k of length P_k has mean c_k + sP_k/2,
    variance s²P_k²/12 and p-p sP_k. The overall statistics over the kept span follow from the
    law of total variance with weights P_k. The skipped first cycle has a huge offset and the
    signal outside the cycles is ±1000, so any leak shows. Tolerance: 1e-12 (exact).
    """
    reversals = [0.3, 0.8, 1.4, 1.9, 2.5, 3.0, 3.7, 4.1, 4.6, 5.0]  # 4 complete cycles
    offsets, slope = [500.0, 10.0, 12.0, 7.0], 2.0
    t, y = _sawtooth(reversals, offsets, slope)
    stats = cycle_statistics(t, y, reversals, skip_cycles=1)

    lengths = np.array([reversals[2 * j + 2] - reversals[2 * j] for j in (1, 2, 3)])
    means = np.array(offsets[1:]) + slope * lengths / 2
    variances = slope**2 * lengths**2 / 12
    overall_mean = np.sum(lengths * means) / np.sum(lengths)
    overall_var = np.sum(lengths * (variances + (means - overall_mean) ** 2)) / np.sum(lengths)

    assert stats["n_cycles"] == 3
    assert stats["cycle_windows"] == [(1.4, 2.5), (2.5, 3.7), (3.7, 4.6)]
    assert stats["span"] == (1.4, 4.6)
    assert stats["span_duration"] == pytest.approx(3.2, rel=EXACT)
    np.testing.assert_allclose(stats["cycle_means"], means, rtol=EXACT)
    np.testing.assert_allclose(stats["cycle_variances"], variances, rtol=EXACT)
    np.testing.assert_allclose(stats["cycle_peak_to_peak"], slope * lengths, rtol=EXACT)
    assert stats["mean_of_cycle_means"] == pytest.approx(np.mean(means), rel=EXACT)
    assert stats["mean_of_cycle_variances"] == pytest.approx(np.mean(variances), rel=EXACT)
    assert stats["mean"] == pytest.approx(overall_mean, rel=EXACT)
    assert stats["variance"] == pytest.approx(overall_var, rel=EXACT)


def test_cycle_statistics_too_few_reversals():
    """Oracle: with skip_cycles=1 one kept cycle needs 5 reversals; 4 must raise, naming the
    number found and asking for a longer run."""
    t = np.linspace(0.0, 3.0, 31)
    with pytest.raises(ValueError, match=r"found 4 valve reversals.*longer duration"):
        cycle_statistics(t, np.sin(t), [0.5, 1.0, 1.5, 2.0])
    assert cycle_statistics(t, np.sin(t), [0.5, 1.0, 1.5, 2.0], skip_cycles=0)["n_cycles"] == 1


# ------------------------------------------------------------------------------ sharp points


def _spiky_signal():
    """10 + sin(2πt) over 3 s (P = 1 s) on a random grid of ~5 kHz, plus Gaussian features."""
    rng = np.random.default_rng(7)
    t = np.sort(np.concatenate([[0.0, 3.0], rng.uniform(0.0, 3.0, 15000)]))
    y = 10.0 + np.sin(2 * np.pi * t)
    sharp_up, sharp_down = [0.37, 1.12, 1.81], [0.62, 2.40]
    for tc in sharp_up:  # sigma 2 ms: FWHM ~ 5-8 ms << 2 % of P = 20 ms; height 3 > 10 % of 10
        y += 3.0 * np.exp(-0.5 * ((t - tc) / 0.002) ** 2)
    for tc in sharp_down:
        y -= 3.0 * np.exp(-0.5 * ((t - tc) / 0.002) ** 2)
    for tc, sign in [(1.50, 1.0), (2.60, -1.0)]:  # broad bumps: sigma 50 ms, FWHM ~ 120 ms
        y += sign * 3.0 * np.exp(-0.5 * ((t - tc) / 0.05) ** 2)
    for tc in [0.90, 2.05]:  # narrow but low: height 0.5 < 1.0
        y += 0.5 * np.exp(-0.5 * ((t - tc) / 0.002) ** 2)
    return t, y, sorted(sharp_up + sharp_down)


def test_sharp_points_counts_only_injected_spikes():
    """Oracle: 5 injected narrow, tall spikes (3 up, 2 down). Broad bumps, low spikes and the
    sine crests (prominence 2 but half-prominence width ~P/2) must not count.
    Tolerance: count exact; times within 1/resample_hz = 1 ms."""
    t, y, injected = _spiky_signal()
    result = sharp_points(t, y, period=1.0)
    assert result.count == len(injected)
    np.testing.assert_allclose(result.times, injected, atol=1e-3)


def test_sharp_points_thresholds_are_active():
    """Oracle: on a flat 10 with 2 broad bumps (height 3, FWHM 118 ms) and 2 low narrow spikes
    (height 0.5, FWHM 4.7 ms), the defaults find 0; loosening (b) to 20 % of P admits exactly
    the bumps, lowering (a) to 2 % (0.2) exactly the low spikes. Count exact; times within 1 ms.
    """
    t = np.linspace(0.0, 3.0, 12001)
    y = np.full_like(t, 10.0)
    for tc, sign in [(1.0, 1.0), (2.0, -1.0)]:
        y += sign * 3.0 * np.exp(-0.5 * ((t - tc) / 0.05) ** 2)
    for tc in [0.5, 2.5]:
        y += 0.5 * np.exp(-0.5 * ((t - tc) / 0.002) ** 2)
    assert sharp_points(t, y, period=1.0).count == 0
    broad = sharp_points(t, y, period=1.0, width_fraction=0.2, prominence_window_fraction=0.4)
    assert broad.count == 2
    np.testing.assert_allclose(broad.times, [1.0, 2.0], atol=1e-3)
    low = sharp_points(t, y, period=1.0, prominence_fraction=0.02)
    assert low.count == 2
    np.testing.assert_allclose(low.times, [0.5, 2.5], atol=1e-3)
    assert sharp_points(t, 10.0 + np.sin(2 * np.pi * t), period=1.0).count == 0


def test_sharp_points_whole_window_prominence_misses_spikes():
    """Oracle: why the prominence neighbourhood exists. Over the whole window the down spike at
    0.62 s is measured against the up spike at 0.37 s, its half-prominence level lies in the
    slow signal and its width is that of the sine swing, so fewer than 5 spikes are found."""
    t, y, injected = _spiky_signal()
    assert sharp_points(t, y, period=1.0, prominence_window_fraction=None).count < len(injected)


def test_sharp_points_bad_input():
    """Oracle: non-positive settings, an unresolvable width limit or a zero mean must raise."""
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(ValueError, match="period"):
        sharp_points(t, 1 + t, period=0.0)
    with pytest.raises(ValueError, match="raise resample_hz"):
        sharp_points(t, 1 + t, period=0.05)  # 2 % of 50 ms = 1 ms = 1 sample at 1 kHz
    with pytest.raises(ValueError, match="mean is 0"):
        sharp_points(t, np.zeros_like(t), period=1.0)
    with pytest.raises(ValueError, match="prominence_window_fraction"):
        sharp_points(t, 1 + t, period=1.0, prominence_window_fraction=0.03)


# ------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "function", [time_weighted_mean, time_weighted_variance, peak_to_peak]
)
def test_bad_signal_input_raises(function):
    """Oracle: mismatched lengths, decreasing t, zero duration, NaN and < 2 samples are errors."""
    with pytest.raises(ValueError, match="same length"):
        function([0.0, 1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"non-decreasing.*t\[2\]"):
        function([0.0, 1.0, 0.5, 2.0], [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError, match="zero duration"):
        function([1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="non-finite"):
        function([0.0, 1.0], [1.0, np.nan])
    with pytest.raises(ValueError, match="at least 2"):
        function([0.0], [1.0])
    with pytest.raises(ValueError, match="1-D"):
        function(np.zeros((2, 2)), np.zeros((2, 2)))


def test_bad_reversal_input_raises():
    """Oracle: reversal times must strictly increase; skip_cycles must be an integer >= 0."""
    with pytest.raises(ValueError, match="strictly increase"):
        stroke_windows([0.5, 1.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="strictly increase"):
        cycle_windows([0.5, 1.5, 1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="skip_cycles"):
        cycle_windows(REVERSALS, skip_cycles=-1)
    with pytest.raises(ValueError, match="skip_cycles"):
        cycle_windows(REVERSALS, skip_cycles=1.5)
    with pytest.raises(ValueError, match="strictly increase"):
        count_strokes_and_cycles([2.0, 1.0], t_end=3.0)
