"""What a new user trips over, end to end through alpc.cli.main: one unit rule for every option,
negative values refused by the range check (not by argparse), a stalled motor explained, and a
changed set labelled as changed. Oracles: the error contract (one line, exit 2, nothing written),
the static torque balance of the motor (breakout pressure = (T_L + T_sm) / D_m, exact to the
printed 3 significant digits) and the run's own delivery pressure."""
import json
import math

import pytest

from alpc import cli
from alpc.parameters import load_parameter_set


def _one_line_error(capsys, code):
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("argv, fragments", [
    (["--duration", "-5s"], ["duration = -5", "must be > 0 s"]),
    (["--output-step", "-1ms"], ["--output-step = -1ms", "must be > 0 s"]),
    (["--duration", "20"], ["--duration = 20 has no unit; write 20s"]),
    (["--output-step", "1"], ["--output-step = 1 has no unit; write 1s"]),
    (["--set", "load.external_torque=1000"], ["has no unit"]),
    (["--set", "load.external_torque=5kg"], ["read as 5 kilogram [mass]", "expected a torque"]),
])
def test_units_and_signs_follow_one_rule(tmp_path, capsys, argv, fragments):
    """Oracle: the error contract: one line naming the option or parameter and the value, exit 2,
    nothing written (a negative time reaches the range check instead of failing as an option)."""
    out = tmp_path / "out"
    err = _one_line_error(capsys, cli.main(["simulate", "--out", str(out), "--no-plot", *argv]))
    for fragment in fragments:
        assert fragment in err
    assert not out.exists()


def test_a_stalled_motor_says_why(tmp_path, capsys):
    """Oracle: static torque balance on the motor: it cannot turn while D_m p < T_L + T_sm; with
    T_L = 10 N m, T_sm = 0.5 N m and D = 10 cm^3/rev the load needs 2 pi 10.5 / 10e-6 Pa =
    6.597 MPa, above what 0.6 MPa x area ratio 8 can deliver, so no duration helps."""
    out = tmp_path / "stall"
    assert cli.main(["simulate", "--out", str(out), "--no-plot", "--set", "load.external_torque=10Nm",
                     "--duration", "30s"]) == 0
    printed = capsys.readouterr().out
    assert "did not break away" in printed and "simulate longer" not in printed
    pset = load_parameter_set("paper")
    needs = 2 * math.pi * (10.0 + pset["motor.breakout_torque"]) / pset["motor.displacement"] * 1e-6
    assert f"the load needs {needs:.3g} MPa" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stall_state"] == "did not break away"
    assert summary["stall_load_needs"] == pytest.approx(needs, rel=1e-9)
    assert summary["stall_delivery_pressure_reached"] == pytest.approx(summary["pressure_max_whole_run"])
    assert summary["stall_delivery_pressure_reached"] < summary["stall_load_needs"]
    assert f"the delivery pressure reached {summary['stall_delivery_pressure_reached']:.3g} MPa" in summary["note"]


def test_a_changed_set_is_labelled_everywhere(tmp_path, capsys):
    """Oracle: the two --set changes, named in the console, summary.json, the figure title and
    parameters.toml (read back, it is its own base with the label as name and no changes)."""
    out = tmp_path / "run"
    assert cli.main(["simulate", "--out", str(out), "--duration", "12s", "--set", "convertor.stroke=1100mm",
                     "--set", "supply.pressure=0.7MPa", "--set", "convertor.area_ratio=8"]) == 0
    assert "parameter set 'paper + 2 changes'" in capsys.readouterr().out  # area ratio 8 is no change
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameter_set"] == "paper + 2 changes"
    assert summary["changed_parameters"] == {"convertor.stroke": "1100 mm", "supply.pressure": "0.7 MPa"}
    back = load_parameter_set(out / "parameters.toml")
    assert back.name == "paper + 2 changes" and back.changes == () and back.label == back.name
    assert "convertor.stroke = 1100 mm (from --set)" in back.source["notes"]
    assert back["convertor.stroke"] == pytest.approx(1.1)


def test_overview_title_names_the_changes(tmp_path):
    """Oracle: the label of the set that made the result."""
    import alpc

    result = alpc.simulate(alpc.load_parameter_set("paper").with_values({"convertor.stroke": "1000 mm"}),
                           duration=2.0, output_step=5e-3)
    fig = result.plot()
    assert "parameter set 'paper + 1 change'" in fig._suptitle.get_text()
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_label_counts_changes_relative_to_the_base_set():
    """Oracle: the changes made: a chain of with_values counts each changed name once, the same
    value again is no change, and a sweep design (rebuilt from plain data in a worker) keeps them."""
    from alpc.parameters import ParameterSet
    from alpc.studies.runner import prepare_designs

    base = load_parameter_set("paper")
    assert base.label == "paper" and base.changes == ()
    same = base.with_values({"convertor.stroke": base["convertor.stroke"]})
    assert same.label == "paper" and same.origins == base.origins
    one = base.with_values({"convertor.stroke": "1 m"})
    two = one.with_values({"convertor.stroke": "1.1 m", "supply.pressure": "0.7 MPa"})
    assert one.label == "paper + 1 change"
    assert two.changes == ("convertor.stroke", "supply.pressure") and two.label == "paper + 2 changes"
    assert "supply.pressure = 0.7 MPa (from python)" in two.changes_text()
    _, designs = prepare_designs(base, [{"convertor.stroke": 1.0}])
    rebuilt = designs[0].parameter_set()
    assert isinstance(rebuilt, ParameterSet) and rebuilt.label == "paper + 1 change"


def test_a_stalled_design_in_a_sweep_says_why():
    """Oracle: the same static torque balance as above, for a sweep row: its message names the
    stall, not a longer duration."""
    from alpc.simulation import Scenario
    from alpc.studies.runner import run_designs

    table = run_designs(load_parameter_set("paper"), [{"load.external_torque": "10 N*m"}],
                        scenario=Scenario(duration=10.0), workers=1, progress=False)
    message = table["message"].iloc[0]
    assert "did not break away" in message and "the load needs 6.6 MPa" in message
    assert "simulate longer" not in message


def test_a_motor_held_by_a_load_spring_says_it_stopped():
    """Oracle: static balance at the stop: the hydraulic torque D_m p equals load torque plus
    spring torque G theta within the breakout friction band (+- T_sm); the pressure the load
    needs there is (T_L + T_sm + G theta) / D_m, exactly as reported (1e-9 relative)."""
    import alpc

    pset = load_parameter_set("paper").with_values({"load.stiffness": "0.2 N*m/rad"})
    result = alpc.simulate(pset, duration=30.0)
    summary = result.summary()
    assert summary["stall_state"] == "stopped" and "the motor broke away but stopped" in summary["note"]
    d_m = pset["motor.displacement"] / (2 * math.pi)
    theta = abs(result["motor_angle"][-1])
    spring = pset["load.stiffness"] * theta
    hydraulic = d_m * result["delivery_pressure"][-1]
    assert abs(hydraulic - (pset["load.external_torque"] + spring)) <= pset["motor.breakout_torque"]
    needs = (pset["load.external_torque"] + pset["motor.breakout_torque"] + spring) / d_m * 1e-6
    assert summary["stall_load_needs"] == pytest.approx(needs, rel=1e-9)
    assert f"spring {spring:.3g} N*m" in summary["note"] and "simulate longer" not in summary["note"]
