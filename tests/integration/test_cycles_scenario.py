"""A convertor scenario that ends on a number of complete cycles after start-up (``cycles``, with
``duration`` as the time limit): the run stops at the first sample after the reversal that closes
the last cycle asked for, its averages are those of a longer run over the same window, and a
design that has fewer cycles by the limit says so.

Oracles: the 30 s run of the default set, whose window is the same three cycles [r_2, r_8] (its
summary, equal to 1e-12 relative: the same CVODE steps, sample times from another linspace); the
window's definition (2N + 3 reversals close N cycles after the first); the error contract.
"""
import pytest

from alpc.errors import ScenarioError
from alpc.simulation import Scenario, simulate


def test_three_cycles_end_the_run_where_the_window_closes(paper_run):
    short = simulate("paper", Scenario(cycles=3, duration=120.0))
    assert len(short.reversal_times) == 9
    last = short.reversal_times[-1]
    assert short.t[-1] >= last and short.t[-2] < last  # the first sample at or after r_8
    whole, cut = paper_run.summary(), short.summary()
    assert cut["metric_cycles"] == whole["metric_cycles"] == 3
    for name in ("torque_mean", "torque_variance", "speed_mean", "flow_mean", "pressure_max", "cycle_period",
                 "air_mass_per_cycle", "efficiency_shaft_over_air_exergy"):
        assert cut[name] == pytest.approx(whole[name], rel=1e-12), name
    assert cut["note"] is None and cut["scenario"]["cycles"] == 3


def test_too_few_cycles_by_the_limit_are_said():
    result = simulate("paper", Scenario(cycles=5, duration=20.0))
    summary = result.summary()
    assert summary["metric_cycles"] == 2
    assert summary["note"].startswith("only 2 of the 5 cycles asked for after start-up within 20 s")
    assert result.t[-1] == pytest.approx(20.0)


def test_a_sweep_spec_and_the_command_take_cycles(tmp_path):
    from alpc import cli
    from alpc.studies.spec import parse_sweep_spec

    spec = parse_sweep_spec({"sweep": {"method": "list"}, "scenario": {"cycles": 2, "duration": "60 s"},
                             "parameters": {"convertor.stroke": {"values": ["900 mm"]}}})
    assert spec.scenario.cycles == 2 and spec.scenario.duration == 60.0
    out = tmp_path / "run"
    assert cli.main(["simulate", "--cycles", "2", "--duration", "60s", "--out", str(out), "--no-plot"]) == 0
    assert (out / "summary.json").exists()


@pytest.mark.parametrize("cycles", [0, -1, 2.5, True, 10_001])
def test_bad_cycles_are_refused(cycles):
    with pytest.raises(ScenarioError, match=r"^scenario cycles = .* must be a whole number from 1 to 10000"):
        Scenario(cycles=cycles)
