"""How sure a calibration is: the noise level of each signal, the check of the final residual
against it, and the covariance of the estimates.

The noise levels and the check work on the raw errors (simulated reading - measured sample) in
each signal's SI unit; the covariance on the residuals of :mod:`alpc.measured.calibration` in
its normalised units (each signal's residual divided by its scale and by sqrt(samples)).

**Noise level.** A signal's noise standard deviation is the one given (``--noise``), or else it
is estimated from the raw residual e at the optimum by its sample-to-sample differences,
sigma^2 = sum (e[i+1] - e[i])^2 / (2 (N - 1)): for white noise this is its variance, while a
misfit that changes slowly compared with the sampling step (a stroke late, a level wrong) adds
almost nothing to the differences. The ratio of the residual's mean square to that estimate is
von Neumann's ratio turned round: about 1 when the residual is noise, larger when the model
misses something the noise cannot explain.

**The check.** chi^2 = sum_k sum_i (e_ki / sigma_k)^2 over every signal, reduced by its degrees
of freedom (residuals - fitted unknowns). A reduced chi^2 above CHI2_LIMIT says that the fit is
worse than the noise explains: a local minimum, a wrong sensor model, or something the model
lacks; the intervals then understate the uncertainty. The limit is not 1 plus a sampling
tolerance because sensors are not white: an encoder's count error alternates from sample to
sample (its ratio comes out about 0.8), and a rounded reading repeats its error while the
signal changes slowly. Records made by the model itself and fitted to their truth gave reduced
chi^2 from 0.88 to 1.33 (tests/integration/test_calibration.py and the coverage study of
docs/validation_and_calibration.md); a model without the truth (Coulomb friction held 40 N off),
6.85.

**Covariance.** The sandwich cov = A^-1 B A^-1 with A = J^T J (J the Jacobian of the smoothed
residuals) and B the Newey-West estimate of the scores' covariance: with g_i the i-th row of
F^T J_k (the smoothing F applied to signal k's rows) and e_i the raw residual of that sample,
the scores s_i = g_i e_i and B = sum_k sum_l w_l sum_i (s_i s_(i+l)^T + s_(i+l) s_i^T) (l = 0
once), Bartlett weights w_l = 1 - l/(L+1) up to the Newey-West lag L. With white residuals of
one variance, F = I and one signal this is the usual s^2 (J^T J)^-1; residuals that are larger
at some samples (a 1 ms event next to a sample time) or correlated from sample to sample
(quantisation, a slow model error) widen it as they should.
"""
from __future__ import annotations

import math

import numpy as np

CHI2_LIMIT = 1.5  # reduced chi-square above which the fit is worse than the noise explains


def difference_noise(residual) -> float:
    """Noise standard deviation of ``residual`` from its sample-to-sample differences:
    sqrt(sum(diff(e)^2) / (2 (N - 1))), exact in expectation for white noise."""
    e = np.asarray(residual, dtype=float)
    if e.size < 3:
        return math.nan
    return math.sqrt(float(np.sum(np.diff(e) ** 2)) / (2.0 * (e.size - 1)))


def newey_west_lag(samples: int) -> int:
    """The Newey-West (1994) rule for the last autocovariance lag kept: floor(4 (N/100)^(2/9))."""
    return int(math.floor(4.0 * (samples / 100.0) ** (2.0 / 9.0)))


def fit_check(errors: dict, levels: dict, given, fitted: int) -> dict:
    """The final residual against the noise level.

    ``errors``: signal -> raw error (simulated reading - measured sample); ``levels``: signal ->
    its noise standard deviation, in the same unit (given, or :func:`difference_noise`); ``given``:
    the signals whose level was given; ``fitted``: the number of fitted unknowns. Returns per
    signal the residual RMS, the noise level, where it comes from and their ratio, and overall
    chi^2 = sum (e / sigma)^2, its degrees of freedom, the reduced chi^2, the limit and whether
    the fit is consistent with the noise."""
    signals, chi2, count = {}, 0.0, 0
    for name, e in errors.items():
        e = np.asarray(e, dtype=float)
        sigma = float(levels[name])
        source = "given" if name in given else "estimated from the residual's sample-to-sample differences"
        rms = math.sqrt(float(np.mean(e ** 2)))
        signals[name] = {"rms": rms, "noise": sigma, "noise_source": source,
                         "ratio": rms / sigma if sigma > 0 else math.inf}
        chi2 += float(np.sum(e ** 2)) / sigma ** 2 if sigma > 0 else math.inf
        count += e.size
    dof = max(count - fitted, 1)
    reduced = chi2 / dof
    return {"chi2": chi2, "dof": dof, "reduced_chi2": reduced, "limit": CHI2_LIMIT,
            "consistent": bool(reduced <= CHI2_LIMIT), "signals": signals}


def fit_check_warning(check: dict) -> str | None:
    """The warning of a fit worse than its noise explains, naming the worst signals; else None."""
    if check["consistent"]:
        return None
    worst = sorted(check["signals"].items(), key=lambda item: -item[1]["ratio"])
    parts = ", ".join(f"{name} {entry['ratio']:.2f} x its noise" for name, entry in worst)
    return (f"the fit is worse than the noise explains: reduced chi-square {check['reduced_chi2']:.3g} "
            f"(limit {check['limit']:g}; residual RMS {parts}); a local minimum, a wrong sensor model or "
            f"something the model lacks: the intervals understate the uncertainty")


def sandwich(jacobian: np.ndarray, raw_parts: list, smooth, lags: int | None = None):
    """Covariance of the unknowns (in the units of ``jacobian``'s columns) and the condition
    number of J; see the module docstring. ``raw_parts``: the raw (weighted, unsmoothed)
    residual of each signal, in the order of ``jacobian``'s row blocks; ``smooth``: the
    smoothing F."""
    m, p = jacobian.shape
    _, sv, vt = np.linalg.svd(jacobian, full_matrices=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    with np.errstate(divide="ignore"):
        inverse = (vt.T / np.where(sv > sv[0] * 1e-12, sv ** 2, np.inf)) @ vt
    meat = np.zeros((p, p))
    blocks = np.split(jacobian, np.cumsum([len(e) for e in raw_parts])[:-1])
    correction = m / (m - p)  # the degrees of freedom the fit took
    for block, raw in zip(blocks, raw_parts):
        scores = np.column_stack([smooth(col) for col in block.T]) * np.asarray(raw, dtype=float)[:, None]
        lag = newey_west_lag(raw.size) if lags is None else lags
        for k in range(lag + 1):
            weight = 1.0 - k / (lag + 1.0)
            cross = scores[: scores.shape[0] - k].T @ scores[k:]
            meat += correction * weight * (cross if k == 0 else cross + cross.T)
    return inverse @ meat @ inverse, condition
