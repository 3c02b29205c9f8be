"""Fit metrics, sensor models, alignment, comparison and reports of alpc.measured (fit, sensors,
alignment, validation, io.report).

Each test names its oracle: closed-form metrics of constructed errors, the analytic response of a
first-order lag to a ramp, exact encoder counts, and time offsets put in by construction.
"""
import math

import numpy as np
import pytest

from alpc.errors import DataError
from alpc.measured.records import Measurement
from alpc.results import Result
from alpc.simulation import Scenario, simulate
from alpc.measured.alignment import (AGREEMENT_FRACTION, CYCLE_FRACTION, Alignment, detect_stroke_events,
                                    disagreement, estimate_offset_events, estimate_offset_xcorr, search_half_width)
from alpc.measured.fit import fit_metrics
from alpc.measured.sensors import SensorModel, SimulatedSensors, first_order_lag
from alpc.measured.validation import compare
from alpc.io.report import render_html, render_markdown

EXACT = 1e-12


def test_metrics_of_a_constant_bias():
    """Oracle: simulated = measured + c gives RMSE = |c|, mean error = c, NRMSE = |c|/range and
    R² = 1 - c²/var(measured). Tolerance: round-off."""
    t = np.linspace(0.0, 1.0, 1001)
    y = 3.0 * np.sin(2 * np.pi * t)
    m = fit_metrics(y, y + 0.3)
    assert m["rmse"] == pytest.approx(0.3, rel=EXACT)
    assert m["mean_error"] == pytest.approx(0.3, rel=EXACT)
    assert m["nrmse"] == pytest.approx(0.3 / (y.max() - y.min()), rel=EXACT)
    assert m["r2"] == pytest.approx(1.0 - 0.09 / np.var(y), rel=EXACT)


def test_metrics_of_alternating_errors_and_a_perfect_fit():
    """Oracle: errors +-d alternating: RMSE = d, mean error = 0; identical signals: RMSE 0, R² 1."""
    y = np.arange(100.0)
    e = 0.5 * (-1.0) ** np.arange(100)
    m = fit_metrics(y, y + e)
    assert m["rmse"] == pytest.approx(0.5, rel=EXACT) and abs(m["mean_error"]) < EXACT
    assert m["nrmse"] == pytest.approx(0.5 / 99.0, rel=EXACT)
    assert m["r2"] == pytest.approx(1.0 - 0.25 * 100 / np.sum((y - y.mean()) ** 2), rel=EXACT)
    perfect = fit_metrics(y, y.copy())
    assert perfect["rmse"] == 0.0 and perfect["r2"] == 1.0


def test_first_order_lag_of_a_ramp():
    """Oracle: tau y' = u - y with u = a t, y(0) = 0 has y = a (t - tau (1 - exp(-t/tau))); the
    discretisation is exact for inputs linear between samples. Tolerance 1e-12 relative."""
    t = np.linspace(0.0, 1.0, 201)
    y = first_order_lag(t, 2.0 * t, 0.05)
    exact = 2.0 * (t - 0.05 * (1.0 - np.exp(-t / 0.05)))
    assert np.allclose(y, exact, rtol=1e-12, atol=1e-14)
    assert np.array_equal(first_order_lag(t, t, 0.0), t)


def _result(t, speed, **signals):
    names = {"motor_speed": speed, **signals}
    units = {"motor_speed": "rad/s", **{n: ("m^3/s" if "flow" in n else "Pa") for n in signals}}
    return Result(t=t, signals=names, units=units, descriptions={}, reversal_times=[], trigger_times=[],
                  quadratures={}, reversal_quadratures=[], statistics={}, parameters=None, scenario=None, version="x")


def test_encoder_gate_average_and_quantisation():
    """Oracle: for a speed ramp w = a t the gate average over [t - g, t] is a (t - g/2) exactly;
    pulse counting is that within one quantum 2 pi/(N g) and, summed over consecutive gates,
    within one quantum in total (the count telescopes)."""
    t = np.linspace(0.0, 10.0, 10001)
    a, pulses, gate = 30.0, 60, 0.01
    sensors = SimulatedSensors(_result(t, a * t), SensorModel(encoder_pulses=pulses, encoder_gate=gate, seed=3))
    times = np.arange(1.0, 9.0, gate)
    smooth = sensors.at(times, ["motor_speed"], smooth=True)["motor_speed"]
    assert np.allclose(smooth, a * (times - gate / 2), rtol=1e-9)
    counted = sensors.at(times, ["motor_speed"])["motor_speed"]
    quantum = 2 * math.pi / (pulses * gate)
    assert np.all(np.abs(counted - smooth) <= quantum * (1 + 1e-9))
    assert np.allclose(counted / quantum, np.round(counted / quantum), atol=1e-9)
    assert abs(np.sum(counted - smooth)) <= quantum * (1 + 1e-9)


def test_noise_is_seeded_and_has_the_asked_deviation():
    """Oracle: Gaussian noise of std 0.1 on 20 000 samples: sample std within 2 % (5 sigma of
    the estimator); the same seed repeats it exactly; smooth readings carry none."""
    t = np.linspace(0.0, 20.0, 20001)
    model = SensorModel(noise={"motor_flow": 0.1}, seed=7)
    result = _result(t, np.zeros_like(t), motor_flow=np.ones_like(t))
    a = SimulatedSensors(result, model).at(t, ["motor_flow"])["motor_flow"]
    b = SimulatedSensors(result, model).at(t, ["motor_flow"])["motor_flow"]
    assert np.array_equal(a, b)
    assert np.std(a - 1.0) == pytest.approx(0.1, rel=0.02)
    assert np.all(SimulatedSensors(result, model).at(t, ["motor_flow"], smooth=True)["motor_flow"] == 1.0)


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(encoder_pulses=0), "pulses"), (dict(encoder_gate=0.01), "needs the encoder pulses"),
    (dict(flow_time_constant=-1.0), "time constant"), (dict(noise={"motor_flow": -1.0}), "noise"),
])
def test_sensor_model_rejects_bad_settings(kwargs, fragment):
    """Oracle: the SensorModel contract; one clear DataError."""
    with pytest.raises(DataError, match=fragment):
        SensorModel(**kwargs)


def test_detect_stroke_events_finds_known_dips():
    """Oracle: a signal with Gaussian dips (sigma 0.15 s) put at known times, plus noise.
    Tolerance: 40 ms, a quarter of the dip width (noise moves the minimum of a flat bottom)."""
    t = np.arange(0.0, 20.0, 0.01)
    dips = [2.0, 4.7, 7.4, 10.1, 12.8, 15.5, 18.2]
    y = 20.0 - sum(8.0 * np.exp(-0.5 * ((t - d) / 0.15) ** 2) for d in dips)
    y += np.random.default_rng(1).normal(0.0, 0.2, t.size)
    found = detect_stroke_events(t, y)
    assert found.size == len(dips)
    assert np.allclose(found, dips, atol=0.04)


@pytest.fixture(scope="module")
def experiment():
    return simulate("paper-experiment", Scenario(duration=20.0, output_step=0.002))


def _record(result, offset, names=("motor_flow", "motor_speed", "delivery_pressure"), sensor=None, seed=0):
    """A measurement made from ``result``: sampled at 100 Hz on a clock that runs ``offset`` ahead."""
    t = np.round(np.arange(0.0, 19.0, 0.01), 9)
    sensors = SimulatedSensors(result, sensor or SensorModel())
    values = sensors.at(t - offset, list(names), rng=np.random.default_rng(seed))
    return Measurement("synthetic.csv", t, values, {n: n for n in names}, {n: "SI" for n in names}, "0" * 64)


@pytest.mark.parametrize("offset", [0.37, -0.21])
def test_cross_correlation_recovers_a_known_offset(experiment, offset):
    """Oracle: the record is the simulation read on a clock shifted by ``offset``, with noise
    and encoder counting. Tolerance: 2 ms (a fifth of the 10 ms sampling step)."""
    sensor = SensorModel(encoder_pulses=60, encoder_gate=0.01, noise={"motor_flow": 2.5e-6, "delivery_pressure": 5e3})
    record = _record(experiment, offset, sensor=sensor)
    sensors = SimulatedSensors(experiment, sensor)

    def model_at(times):
        return sensors.at(times, list(record.signals), smooth=True, gate=0.01)

    found = estimate_offset_xcorr(record.time, record.signals, model_at, centre=0.0, max_offset=1.0)
    assert found.offset == pytest.approx(offset, abs=0.002)
    assert found.score > 0.99


def test_stroke_reversals_recover_a_known_offset(experiment):
    """Oracle: offset put in by construction; alignment on the flow dips after each reversal.
    Tolerance: one sampling step (10 ms)."""
    record = _record(experiment, 0.43)
    events = detect_stroke_events(record.time, record.signals["motor_flow"])
    simulated = detect_stroke_events(experiment.t, experiment["motor_flow"])
    found = estimate_offset_events(events, simulated, centre=0.0, max_offset=1.0)
    assert found.offset == pytest.approx(0.43, abs=0.01)
    comparison = compare(record, experiment, align="reversals", max_offset=1.0)
    assert comparison.alignment.offset == pytest.approx(0.43, abs=0.01)


@pytest.mark.parametrize("offset", [0.05, 0.25, 0.6, -0.3])
def test_both_alignments_recover_known_offsets_and_agree(experiment, offset):
    """Oracle: the record is the simulation itself read on a clock shifted by ``offset`` (flow
    noise, encoder counting). Tolerance: 2 ms for cross-correlation (a fifth of the sampling
    step), 30 ms for the reversals (the noise moves each dip's minimum along its flat bottom by
    up to 50 ms, measured; the median of 6-7 events halves that); the two agree, so the
    cross-check gives no warning; the search spans a quarter of the measured cycle."""
    sensor = SensorModel(encoder_pulses=60, encoder_gate=0.01, noise={"motor_flow": 2.5e-6})
    record = _record(experiment, offset, sensor=sensor)
    for align, tolerance in (("xcorr", 0.002), ("reversals", 0.03)):
        comparison = compare(record, experiment, sensor, align=align, max_offset=2.0)
        assert comparison.alignment.offset == pytest.approx(offset, abs=tolerance), align
        assert comparison.warnings == [] and comparison.alignment_check["agree"]
    check = comparison.alignment_check
    assert check["search_half_width_s"] == pytest.approx(CYCLE_FRACTION * check["measured_cycle_s"])


def test_search_spans_physical_lags_only():
    """Oracle: the rule of search_half_width: --max-offset, but at most a quarter of the cycle
    (a stroke event repeats every half cycle, so a wider search could pair a stroke with its
    neighbour); without a known cycle, --max-offset."""
    assert search_half_width(2.0, 5.6) == (pytest.approx(1.4), pytest.approx("0.25 of the measured 5.6 s cycle, "
                                                                             "inside --max-offset 2 s"))
    assert search_half_width(0.5, 5.6) == (0.5, "--max-offset 0.5 s")
    assert search_half_width(0.5, None) == (0.5, "--max-offset 0.5 s")


def _events(offset, ratio, count=7, spacing=2.7, first=2.6, jitter=0.004, seed=2):
    """Stroke events of a model (every ``spacing`` s from ``first``) and of a record whose clock runs
    ``offset`` ahead and whose period is ``ratio`` times the model's, with detector jitter."""
    simulated = first + spacing * np.arange(count)
    measured = offset + ratio * simulated + np.random.default_rng(seed).normal(0.0, jitter, count)
    return measured, simulated


@pytest.mark.parametrize("ratio", [1.0, 1.05, 0.96])
def test_reversals_give_the_offset_at_the_supply_opening_despite_a_period_mismatch(ratio):
    """Oracle: events made with offset 0.25 s and a measured/simulated period ratio put in by
    construction; the line through the pairs has that intercept and slope. Tolerance: 15 ms
    (4 ms detector jitter, extrapolated from events 2.6-18.8 s back to t_sim = 0). The
    neighbouring pairings (one stroke, 2.7 s, off) fall outside +-2 s and are never chosen,
    which the old median of the best-matching differences did for the shipped record (-1.946 s)."""
    measured, simulated = _events(0.25, ratio)
    found = estimate_offset_events(measured, simulated, centre=0.0, max_offset=2.0)
    assert found.offset == pytest.approx(0.25, abs=0.015)
    assert f"period ratio {ratio:.2f}" in found.detail or (ratio == 1.0 and "period ratio 1.0000" in found.detail)
    assert "7 of 7 measured events matched" in found.detail


def test_the_cross_check_warns_with_both_numbers_beyond_a_cycle_fraction():
    """Oracle: the rule of disagreement: offsets more than 5 % of the cycle apart give one
    warning line with both numbers and the cycle; closer ones give none."""
    cycle = 5.6
    far = disagreement(Alignment(0.5872, "cross-correlation"), Alignment(0.2179, "stroke reversals", detail="x"),
                       cycle)
    assert far is not None and "\n" not in far
    assert "0.5872 s" in far and "0.2179 s" in far and "5.6 s cycle" in far and "--offset" in far
    near = 0.2179 + 0.99 * AGREEMENT_FRACTION * cycle
    assert disagreement(Alignment(near, "cross-correlation"), Alignment(0.2179, "stroke reversals"), cycle) is None
    assert disagreement(Alignment(3.0, "cross-correlation"), Alignment(0.2, "stroke reversals"), None) is None


def test_compare_with_itself_is_perfect(experiment):
    """Oracle: a record read from the simulation itself with the offset known: every RMSE is 0 to
    interpolation error (1e-9 of the range), R² = 1, and the per-cycle means and variances of
    both sides agree to 1e-9 relative."""
    record = _record(experiment, 0.0)
    comparison = compare(record, experiment, align="none")
    assert comparison.alignment.offset == 0.0
    for c in comparison.signals.values():
        assert c.metrics["nrmse"] < 1e-9 and c.metrics["r2"] == pytest.approx(1.0, abs=1e-12)
        assert c.measured_cycles is not None and c.measured_cycles["n_cycles"] >= 1
        assert np.allclose(c.measured_cycles["cycle_means"], c.simulated_cycles["cycle_means"], rtol=1e-9)
        assert np.allclose(c.measured_cycles["cycle_variances"], c.simulated_cycles["cycle_variances"], rtol=1e-9)
    with pytest.raises(DataError, match="alignment"):
        compare(record, experiment, align="magic")


def test_reports_render_tables_and_embed_figures():
    """Oracle: the block format: a Markdown table row per row, the HTML self-contained (the PNG
    bytes base64 inside, no external image source)."""
    blocks = [("h1", "Title"), ("p", "a < b"), ("warn", "careful"),
              ("table", ["a", "b"], [[1, 2.5], ["x", None]]), ("img", "f.png", "caption", b"\x89PNG fake")]
    md = render_markdown(blocks)
    assert "| a | b |" in md and "| 1 | 2.5 |" in md and "| x | - |" in md and "![caption](f.png)" in md
    html = render_html(blocks, "report")
    assert "data:image/png;base64,iVBOR" in html and "a &lt; b" in html and 'src="f.png"' not in html
