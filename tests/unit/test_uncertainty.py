"""How sure a calibration is (alpc.measured.uncertainty) and the global stage's points
(alpc.measured.calibration): noise levels, the check of a residual against them, the sandwich
covariance, the Sobol' points over the bounds.

Oracles: residuals built from seeded white noise, autoregressive noise and sines with known
variances (closed forms of their mean squares and long-run variances), ordinary least squares
theory for a linear model, and the rules the functions' docstrings state.
"""
import math

import numpy as np
import pytest

from alpc.measured.calibration import (FreeParameter, default_global_points, fit_check_text, global_points,
                                       offset_window)
from alpc.measured.records import Measurement
from alpc.measured.uncertainty import (CHI2_LIMIT, difference_noise, fit_check, fit_check_warning, newey_west_lag,
                                       sandwich)


def _identity(values):
    return np.asarray(values, dtype=float)


def test_difference_noise_finds_white_noise_under_a_slow_misfit():
    """Oracle: white noise of standard deviation 0.3 (20000 samples: the estimator's relative
    standard deviation is sqrt(3/N)/2 = 0.6 %); a sine of amplitude 1.5 (5 sigma) over 2000
    samples adds (2 pi A / 2000)^2 / 4 to the mean squared difference, 2e-5 of the noise's.
    Tolerance 2 % either way."""
    rng = np.random.default_rng(4)
    noise = rng.normal(0.0, 0.3, 20_000)
    slow = 1.5 * np.sin(2.0 * np.pi * np.arange(noise.size) / 2000.0)
    assert difference_noise(noise) == pytest.approx(0.3, rel=0.02)
    assert difference_noise(noise + slow) == pytest.approx(0.3, rel=0.02)
    assert math.isnan(difference_noise([1.0, 2.0]))


def test_fit_check_passes_noise_and_flags_a_misfit_it_cannot_explain():
    """Oracle: for white noise the reduced chi-square is 1 (tolerance 5 %, 3 standard deviations
    of a chi-square over 4000 samples); a sine of amplitude 2 sigma adds A^2 / (2 sigma^2) = 2 to
    it (tolerance 5 %), above the limit, and the warning names the worse signal first; a given
    level is used as given."""
    rng = np.random.default_rng(5)
    n = 2000
    flow, speed = rng.normal(0.0, 2.0, n), rng.normal(0.0, 0.5, n)
    levels = {"motor_flow": difference_noise(flow), "motor_speed": 0.5}
    clean = fit_check({"motor_flow": flow, "motor_speed": speed}, levels, {"motor_speed"}, fitted=2)
    assert clean["reduced_chi2"] == pytest.approx(1.0, rel=0.05) and clean["consistent"]
    assert clean["dof"] == 2 * n - 2
    assert clean["signals"]["motor_speed"]["noise_source"] == "given"
    assert clean["signals"]["motor_flow"]["noise_source"].startswith("estimated")
    assert fit_check_warning(clean) is None and "consistent with the noise" in fit_check_text(clean)

    misfit = speed + 2.0 * 0.5 * np.sin(2.0 * np.pi * np.arange(n) / 400.0)
    worse = fit_check({"motor_flow": flow, "motor_speed": misfit}, levels, {"motor_speed"}, fitted=2)
    assert worse["signals"]["motor_speed"]["ratio"] ** 2 == pytest.approx(3.0, rel=0.05)
    assert worse["reduced_chi2"] == pytest.approx(2.0, rel=0.05) and worse["reduced_chi2"] > CHI2_LIMIT
    assert not worse["consistent"]
    warning = fit_check_warning(worse)
    assert "worse than the noise explains" in warning and "\n" not in warning
    assert warning.index("motor_speed") < warning.index("motor_flow")
    assert "WORSE than the noise explains" in fit_check_text(worse)


def _ols(x, y):
    beta = np.linalg.lstsq(x, y, rcond=None)[0]
    return beta, y - x @ beta


def test_sandwich_matches_least_squares_theory_for_white_noise():
    """Oracle: ordinary least squares with white noise of variance s^2: cov = s^2 (X^T X)^-1.
    The residual of y = X b + e is r(b) = X b - y, so J = X. Mean of the sandwich's variances over
    200 seeded records against the theory: tolerance 5 % (the Monte Carlo error is about 1 %)."""
    rng = np.random.default_rng(6)
    n = 500
    x = np.column_stack([np.ones(n), np.linspace(-1.0, 1.0, n)])
    theory = 0.2 ** 2 * np.diag(np.linalg.inv(x.T @ x))
    found = []
    for _ in range(200):
        _, residual = _ols(x, x @ np.array([1.0, 2.0]) + rng.normal(0.0, 0.2, n))
        cov, condition = sandwich(x, [-residual], _identity)
        found.append(np.diag(cov))
    assert np.mean(found, axis=0) == pytest.approx(theory, rel=0.05)
    assert condition == pytest.approx(np.linalg.cond(x), rel=1e-9)


def test_sandwich_widens_for_correlated_residuals():
    """Oracle: the mean of N samples of an AR(1) process (coefficient 0.6, innovation variance
    1, so variance 1/0.64) has variance (1 / (1 - 0.6)^2) / N, its long-run variance over N: 4
    times what white residuals of that variance would give. With 40 lags the Bartlett weights
    keep 1 + 2 sum (1 - l/41) 0.6^l of that factor 4 (4.5 % less); treating the residuals as
    white (0 lags) keeps a quarter. Tolerance 10 % (the estimate's sampling error)."""
    rng = np.random.default_rng(7)
    n = 40_000
    innovations = rng.normal(0.0, 1.0, n)
    e = np.empty(n)
    e[0] = innovations[0] / math.sqrt(1 - 0.36)
    for k in range(1, n):
        e[k] = 0.6 * e[k - 1] + innovations[k]
    ones = np.ones((n, 1))
    truth = 1.0 / (1.0 - 0.6) ** 2 / n
    weights = 1.0 + 2.0 * sum((1.0 - k / 41.0) * 0.6 ** k for k in range(1, 41))
    wide, _ = sandwich(ones, [e - e.mean()], _identity, lags=40)
    white, _ = sandwich(ones, [e - e.mean()], _identity, lags=0)
    assert weights / 4.0 == pytest.approx(0.955, abs=0.005)
    assert wide[0, 0] == pytest.approx(truth * weights / 4.0, rel=0.10)
    assert white[0, 0] == pytest.approx(truth / 4.0, rel=0.10)
    assert newey_west_lag(2000) == 7


def test_global_points_fill_the_bounds_log_uniformly():
    """Oracle: the docstring's rule: points inside the bounds, uniform in the logarithm of a
    positive range (a Sobol' sequence of 2^m points has exactly one point in each of the 2^m
    equal strata of each coordinate), uniform in a range that includes 0; the same seed gives
    the same points."""
    free = [FreeParameter("friction.coulomb", 100.0, 100.0 / 3, 300.0, "N"),
            FreeParameter("sensor.flow_time_constant", 0.0, 0.0, 0.2, "ms")]
    points = global_points(free, 32, seed=3)
    assert points.shape == (32, 2)
    strata = np.floor((np.log(points[:, 0]) - np.log(100.0 / 3)) / (np.log(9.0) / 32)).astype(int)
    assert sorted(strata) == list(range(32))
    assert sorted(np.floor(points[:, 1] / (0.2 / 32)).astype(int)) == list(range(32))
    assert np.array_equal(points, global_points(free, 32, seed=3))
    assert global_points(free, 0, seed=3).shape == (0, 2)
    assert [default_global_points([None] * k) for k in (1, 2, 3, 4, 5)] == [8, 16, 32, 32, 64]


def test_the_fitted_offset_stays_among_physical_lags():
    """Oracle: offset_window's rule: the record's start +- max_offset, at most a quarter of the
    cycle measured from the record's flow dips (put every 2.5 s: a 5 s cycle)."""
    t = np.arange(0.0, 12.0, 0.01)
    dips = [1.0, 3.5, 6.0, 8.5, 11.0]
    flow = 20.0 - sum(15.0 * np.exp(-0.5 * ((t - d) / 0.1) ** 2) for d in dips)
    record = Measurement("dips.csv", t + 3.0, {"motor_flow": flow}, {"motor_flow": "flow"}, {"motor_flow": "SI"},
                         "0" * 64)
    low, high, why = offset_window(record, ["motor_flow"], 2.0)
    assert (low, high) == (pytest.approx(3.0 - 1.25), pytest.approx(3.0 + 1.25))
    assert "0.25 of the measured 5 s cycle" in why
    assert offset_window(record, ["motor_flow"], 0.5)[:2] == (pytest.approx(2.5), pytest.approx(3.5))
