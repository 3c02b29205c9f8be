"""``alpc optimize`` on the model: bad input rejected before any run, the outputs, a failing design
kept as infeasible, and a run interrupted mid-generation resumed to the uninterrupted result.

"Exact" means bit-for-bit equal floats: the model is deterministic, pymoo's generator is seeded,
and the store keeps floats as their repr.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd
import pytest

from alpc import cli
from alpc.studies import executors as runner
from alpc.studies.optimize_report import optimise_to_folder
from alpc.studies.optimize_spec import parse_optimize_spec

SPEC = """
[optimize]
population = 6
generations = 3
seed = 4
[scenario]
duration = "12 s"
[parameters]
"convertor.area_ratio" = { min = 5, max = 12 }
"supply.pressure" = { min = "0.5 MPa", max = "0.8 MPa" }
[objectives]
torque_mean = "max"
efficiency_shaft_over_air_exergy = "max"
[constraints]
pressure_max = "<= 8 MPa"
"""


def small_spec():
    return parse_optimize_spec(tomllib.loads(SPEC), origin="small.toml")


def _write(tmp_path, text):
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("change, message", [
    (('torque_mean = "max"', 'torque_meen = "max"'), "unknown metric 'torque_meen'; did you mean torque_mean"),
    (('"<= 8 MPa"', '"<= 8"'), "has no unit; pressure_max is in MPa"),
    (('"<= 8 MPa"', '"<= 8 s"'), "has the wrong unit: pressure_max is in MPa"),
    (('torque_mean = "max"', 'torque_mean = "up"'), "must be \"min\" or \"max\""),
    (('"convertor.area_ratio" = { min = 5, max = 12 }\n"supply.pressure" = { min = "0.5 MPa", max = "0.8 MPa" }',
      ''), "has no \\[parameters\\]"),
    (('min = "0.5 MPa"', 'min = "-5 MPa"'), "supply.pressure"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, change, message):
    """Oracle: the CLI contract (exit 2, one line on stderr, the --out folder not created)."""
    import re

    spec = _write(tmp_path, SPEC.replace(*change))
    out = tmp_path / "out"
    assert cli.main(["optimize", str(spec), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not out.exists()


def test_outputs_failing_design_infeasible_and_chosen_readable(tmp_path, monkeypatch):
    """Oracles: a design whose simulation raises must appear with status 'failed', infeasible and
    off the front, while the run goes on; pareto.csv is the non-dominated subset of the feasible
    evaluations (checked pairwise); chosen.toml read back by the parameter loader gives the
    chosen design's values to 1e-9 relative."""
    from alpc.parameters import load_parameter_set
    from alpc.studies.runner import parameter_column

    real = runner.simulate

    def flaky(pset, scenario):  # every design with area ratio above 10 fails
        if not isinstance(pset, str) and pset["convertor.area_ratio"] > 10.0:
            raise RuntimeError("injected failure")
        return real(pset, scenario)

    monkeypatch.setattr(runner, "simulate", flaky)
    out = tmp_path / "run"
    outcome = optimise_to_folder(small_spec(), out, "test", workers=1, progress=False)
    table = pd.read_csv(out / "evaluations.csv")
    failed = table["status"] == "failed"
    assert failed.any() and (table.loc[failed, "message"].str.contains("injected failure")).all()
    assert not table.loc[failed, "feasible"].any()
    assert len(table) == 18
    pareto = pd.read_csv(out / "pareto.csv")
    assert set(pareto["design_id"]) <= set(table.loc[table["feasible"], "design_id"])
    t, e = "torque_mean [N m]", "efficiency_shaft_over_air_exergy [-]"
    feasible = table[table["feasible"]]
    for _, p in pareto.iterrows():  # nobody feasible dominates a front member (both maximised)
        assert not ((feasible[t] >= p[t]) & (feasible[e] >= p[e]) & ((feasible[t] > p[t]) | (feasible[e] > p[e]))).any()
    chosen = load_parameter_set(str(out / "chosen.toml"))
    row = table[table["design_id"] == outcome.evaluations.iloc[outcome.chosen]["design_id"]].iloc[0]
    for name in ("convertor.area_ratio", "supply.pressure"):
        assert chosen[name] == pytest.approx(row[parameter_column(name)], rel=1e-9)
    text = (out / "chosen.toml").read_text()
    assert "knee point" in text and "O: chosen by alpc optimize" in text
    assert (out / "report.html").stat().st_size > 10_000 and (out / "figures" / "front.png").exists()
    convergence = pd.read_csv(out / "convergence.csv")
    assert list(convergence["evaluations"]) == [6, 12, 18]


def test_resume_after_interrupt_mid_generation_equals_uninterrupted(tmp_path, monkeypatch):
    """Oracle: an uninterrupted run. A run stopped by Ctrl-C in the middle of generation 1 (the 9th
    design) and resumed must give the same evaluations and front, exactly (wall time aside), and
    take the 8 stored designs from the store."""
    spec = small_spec()
    whole = optimise_to_folder(spec, tmp_path / "whole", "test", workers=1, progress=False)
    real, calls = runner.evaluate_design, []

    def interrupted(task):
        calls.append(1)
        if len(calls) == 9:
            raise KeyboardInterrupt("interrupted by the test")
        return real(task)

    monkeypatch.setattr(runner, "evaluate_design", interrupted)
    with pytest.raises(KeyboardInterrupt, match="interrupted by the test"):
        optimise_to_folder(spec, tmp_path / "cut", "test", workers=1, progress=False)
    assert not (tmp_path / "cut" / "evaluations.csv").exists()
    monkeypatch.setattr(runner, "evaluate_design", real)
    with pytest.raises(Exception, match="pass --resume"):
        optimise_to_folder(spec, tmp_path / "cut", "test", workers=1, progress=False)
    resumed = optimise_to_folder(spec, tmp_path / "cut", "test", workers=1, progress=False, resume=True)
    assert resumed.attrs["resumed"] == 8
    drop = ["wall_s"]
    pd.testing.assert_frame_equal(whole.evaluations.drop(columns=drop), resumed.evaluations.drop(columns=drop),
                                  check_exact=True)
    a = pd.read_csv(tmp_path / "whole" / "pareto.csv").drop(columns=drop)
    b = pd.read_csv(tmp_path / "cut" / "pareto.csv").drop(columns=drop)
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_sigkill_mid_generation_then_resume_equals_uninterrupted(tmp_path):
    """Oracle: an uninterrupted run of the same spec. The optimiser process is killed with SIGKILL
    once generation 1's store holds a design but before generation 2 starts; ``--resume`` must give
    exactly the same evaluations and front (wall time aside)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from alpc.studies.store import read_store

    spec = _write(tmp_path, SPEC)
    killed = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"))
    argv = [sys.executable, "-m", "alpc.cli", "optimize", str(spec), "--out", str(killed), "--no-progress",
            "--workers", "1"]
    process = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    # the deadline only keeps a hung child from hanging the test; the assertions below count stored designs
    gen1, deadline = killed / "generations" / "gen-001", time.monotonic() + 90
    while time.monotonic() < deadline and process.poll() is None:
        if (gen1 / "sweep-store.sqlite").exists() and len(read_store(gen1)) >= 1:
            break
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait(10)
    stored = len(read_store(gen1))
    assert 1 <= stored < 6 and not (killed / "generations" / "gen-002").exists(), process.stderr.read()
    resumed = subprocess.run(argv + ["--resume"], env=env, capture_output=True, text=True, timeout=180)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{6 + stored} taken from the store" in resumed.stdout
    assert cli.main(["optimize", str(spec), "--out", str(tmp_path / "whole"), "--workers", "1", "--no-progress"]) == 0
    for name in ("evaluations.parquet", "pareto.parquet"):
        a = pd.read_parquet(killed / name).drop(columns="wall_s")
        b = pd.read_parquet(tmp_path / "whole" / name).drop(columns="wall_s")
        pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_one_objective_writes_its_report_and_the_best_design(tmp_path):
    """Oracle: the definition of a one-objective optimum: chosen.toml is the feasible design with
    the largest torque of all evaluations (exactly), and the report and its figure (the objective
    against each parameter, since one objective has no front) are written."""
    from alpc.studies.runner import parameter_column

    text = SPEC.replace("population = 6", "population = 4").replace("generations = 3", "generations = 2")
    text = text.replace('efficiency_shaft_over_air_exergy = "max"\n', "")
    spec = parse_optimize_spec(tomllib.loads(text), origin="one.toml")
    assert len(spec.objectives) == 1
    out = tmp_path / "one"
    outcome = optimise_to_folder(spec, out, "test", workers=1, progress=False)
    table = pd.read_csv(out / "evaluations.csv")
    feasible = table[table["feasible"]]
    best = feasible.loc[feasible["torque_mean [N m]"].idxmax()]
    assert outcome.evaluations.iloc[outcome.chosen]["design_id"] == best["design_id"]
    from alpc.parameters import load_parameter_set

    chosen = load_parameter_set(str(out / "chosen.toml"))
    assert chosen["convertor.area_ratio"] == pytest.approx(best[parameter_column("convertor.area_ratio")], rel=1e-9)
    assert (out / "report.html").stat().st_size > 10_000 and (out / "figures" / "front.png").exists()
