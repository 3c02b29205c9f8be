"""The output step only thins what is written (issue: the torque variance was 0.304 at 1 ms, 0.299
at 10 ms and 0.259 at 100 ms). Oracle: the 1 ms run. ``alpc simulate`` samples the run at 1 ms or
finer whatever ``--output-step`` says, so the summary's statistics at 10 ms and 100 ms equal the
1 ms run's exactly (same samples), while timeseries.csv holds the coarse grid only."""
import json

import numpy as np
import pandas as pd
import pytest

from alpc import cli

KEYS = ("mean_torque_Nm", "variance_torque", "mean_speed_rpm", "variance_speed", "mean_flow_lpm",
        "variance_flow", "peak_pressure_MPa", "cycle_period_s", "air_mass_per_cycle_kg")


def _run(tmp_path, step):
    out = tmp_path / f"s{step}"
    assert cli.main(["simulate", "--duration", "20s", "--no-plot", "--output-step", step, "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text()), pd.read_csv(out / "timeseries.csv")


@pytest.mark.parametrize("step, seconds", [("10ms", 0.01), ("100ms", 0.1), ("2.5ms", 0.0025)])
def test_metrics_do_not_depend_on_the_output_step(tmp_path, step, seconds):
    fine, fine_table = _run(tmp_path, "1ms")
    coarse, table = _run(tmp_path, step)
    for key in KEYS:
        if seconds in (0.01, 0.1):  # sampled on the very 1 ms grid: the same numbers
            assert coarse[key] == fine[key], key
        else:  # 2.5 ms is sampled at 0.833 ms: as fine as 1 ms, so within the 1 ms sampling error
            assert coarse[key] == pytest.approx(fine[key], rel=2e-3), key
    assert coarse["scenario"]["output_step"] == pytest.approx(seconds)
    t = table["time [s]"].to_numpy()
    np.testing.assert_allclose(t, np.linspace(0.0, 20.0, int(round(20.0 / seconds)) + 1), rtol=0, atol=1e-9)
    if seconds in (0.01, 0.1):  # the written rows are the 1 ms run's rows at those times
        k = int(round(seconds / 1e-3))
        pd.testing.assert_frame_equal(table, fine_table.iloc[::k].reset_index(drop=True), check_dtype=False,
                                      check_exact=True)  # an all-zero column reads back as int
