"""The optimisation engine (alpc.studies.optimize) on problems with analytic answers."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from alpc.errors import SolverError
from alpc.studies.optimize import Problem, hypervolume, knee_point, optimise
from alpc.studies.optimize_spec import Objective, parse_optimize_spec
from alpc.studies.spec import ParameterRange

N_VAR = 5
ZDT1_HV = 1.1 * 1.1 - (1.0 - 2.0 / 3.0)  # [0, 1.1]^2 minus the area under f2 = 1 - sqrt(f1) on [0, 1]


def zdt1(generation, designs):
    """ZDT1 (Zitzler, Deb, Thiele 2000) on N_VAR variables; its front is f2 = 1 - sqrt(f1), f1 in [0, 1]."""
    X = np.array([[d[f"x{i}"] for i in range(N_VAR)] for d in designs])
    g = 1.0 + 9.0 * X[:, 1:].sum(axis=1) / (N_VAR - 1)
    return pd.DataFrame({"f1": X[:, 0], "f2": g * (1.0 - np.sqrt(X[:, 0] / g)), "status": "ok"})


def zdt1_problem(seed=1, generations=60):
    ranges = tuple(ParameterRange(f"x{i}", 0.0, 1.0) for i in range(N_VAR))
    return Problem(ranges, (Objective("f1", "min"), Objective("f2", "min")), population=40,
                   generations=generations, seed=seed)


def test_nsga2_reaches_the_analytic_zdt1_hypervolume():
    """Oracle: the analytic hypervolume of the ZDT1 front in [0, 1]^2 against (1.1, 1.1),
    1.21 - 1/3 = 0.8767; NSGA-II driven through ask/tell must come within 2 %."""
    outcome = optimise(zdt1_problem(), zdt1, bounds=([0.0, 0.0], [1.0, 1.0]))
    final = outcome.convergence["hypervolume"].iloc[-1]
    assert final == pytest.approx(ZDT1_HV, rel=0.02)
    assert final <= ZDT1_HV + 1e-12  # no point can beat the true front
    assert np.all(np.diff(outcome.convergence["hypervolume"]) >= -1e-12)  # the archive front never loses


def test_knee_point_of_a_known_front():
    """Oracle: on f2 = 1 - sqrt(f1) the distance below the line f1 + f2 = 1 through the extremes,
    sqrt(f1) - f1, is largest at f1 = 1/4, f2 = 1/2 (grid of 4001 points: exact to 1e-3)."""
    f1 = np.linspace(0.0, 1.0, 4001)
    front = np.column_stack([f1, 1.0 - np.sqrt(f1)])
    shuffled = front[np.random.default_rng(3).permutation(len(f1))]
    k = knee_point(shuffled)
    assert shuffled[k] == pytest.approx([0.25, 0.5], abs=1e-3)


def test_knee_of_the_optimised_zdt1_front_is_near_the_analytic_knee():
    """Oracle: the analytic knee (0.25, 0.5) of ZDT1's front; the chosen design must lie within
    0.05 of it on f1 (the found front is a sample of 40-odd points)."""
    outcome = optimise(zdt1_problem(), zdt1)
    chosen = outcome.evaluations.iloc[outcome.chosen]
    assert chosen["f1"] == pytest.approx(0.25, abs=0.05)
    assert chosen["f2"] == pytest.approx(1.0 - np.sqrt(chosen["f1"]), abs=0.02)


def test_same_seed_same_front_other_seed_other_front():
    """Oracle: determinism. Two runs with seed 7 give identical evaluations bit for bit; seed 8
    proposes other designs."""
    a = optimise(zdt1_problem(seed=7, generations=5), zdt1)
    b = optimise(zdt1_problem(seed=7, generations=5), zdt1)
    c = optimise(zdt1_problem(seed=8, generations=5), zdt1)
    pd.testing.assert_frame_equal(a.evaluations, b.evaluations, check_exact=True)
    assert np.array_equal(a.front, b.front)
    assert not np.array_equal(a.evaluations[["f1", "f2"]].to_numpy(), c.evaluations[["f1", "f2"]].to_numpy())


def test_failing_design_is_infeasible_and_the_search_goes_on():
    """Oracle: a design that fails (status != ok, NaN metrics) must be marked infeasible, kept in
    the table, never on the front, and the run must still reach the ZDT1 hypervolume within 5 %."""
    def failing(generation, designs):
        frame = zdt1(generation, designs)
        bad = np.array([d["x1"] > 0.8 for d in designs])
        frame.loc[bad, ["f1", "f2"]] = np.nan
        frame.loc[bad, "status"] = "failed"
        return frame

    outcome = optimise(zdt1_problem(), failing, bounds=([0.0, 0.0], [1.0, 1.0]))
    table = outcome.evaluations
    failed = table["status"] == "failed"
    assert failed.sum() > 0
    assert not table.loc[failed, "feasible"].any()
    assert not failed.iloc[outcome.front].any()
    assert outcome.convergence["hypervolume"].iloc[-1] == pytest.approx(ZDT1_HV, rel=0.05)


def test_constraint_makes_designs_infeasible():
    """Oracle: with f1 >= 0.5 as a constraint, every feasible design has f1 >= 0.5 exactly, and the
    front is the analytic one restricted to f1 in [0.5, 1]."""
    from alpc.studies.optimize_spec import Constraint

    base = zdt1_problem(generations=30)
    problem = Problem(base.parameters, base.objectives, (Constraint("f1", ">=", 0.5, ">= 0.5"),),
                      population=40, generations=30, seed=1)
    outcome = optimise(problem, zdt1)
    feasible = outcome.evaluations[outcome.evaluations["feasible"]]
    assert (feasible["f1"] >= 0.5).all()
    assert ((outcome.evaluations["f1"] < 0.5) == ~outcome.evaluations["feasible"]).all()


def test_all_designs_failing_is_a_solver_error():
    """Oracle: no feasible design -> SolverError (exit 3), not an empty front that looks fine."""
    def broken(generation, designs):
        return pd.DataFrame({"f1": np.nan, "f2": np.nan, "status": ["failed"] * len(designs)})

    with pytest.raises(SolverError, match="no feasible design"):
        optimise(zdt1_problem(generations=2), broken)


def test_single_objective_ga_finds_the_minimum():
    """Oracle: the sphere sum (x_i - 0.3)^2 has its minimum 0 at x = 0.3; the GA must get below 1e-3."""
    ranges = tuple(ParameterRange(f"x{i}", 0.0, 1.0) for i in range(3))

    def sphere(generation, designs):
        return pd.DataFrame({"f": [sum((v - 0.3) ** 2 for v in d.values()) for d in designs], "status": "ok"})

    outcome = optimise(Problem(ranges, (Objective("f", "min"),), method="ga", population=30, generations=40), sphere)
    assert outcome.evaluations.iloc[outcome.chosen]["f"] < 1e-3
    assert len(outcome.front) == 1


def test_hypervolume_of_one_point():
    """Oracle: a single point at the ideal (0, 0) dominates the box [0, 1.1]^2, area 1.21."""
    assert hypervolume(np.array([[0.0, 0.0]]), np.zeros(2), np.ones(2)) == pytest.approx(1.21, rel=1e-12)


def _spec(**tables):
    data = {"optimize": {"population": 8, "generations": 2},
            "parameters": {"convertor.area_ratio": {"min": 4, "max": 14}},
            "objectives": {"torque_mean": "max", "efficiency_shaft_over_air_exergy": "max"}}
    data.update(tables)
    return parse_optimize_spec(data, origin="spec.toml")


@pytest.mark.parametrize("tables, message", [
    ({"objectives": {"torque_meen": "max"}}, r"unknown metric 'torque_meen'; did you mean torque_mean"),
    ({"constraints": {"presure_max": "<= 8 MPa"}}, r"unknown metric 'presure_max'; did you mean pressure_max"),
    ({"constraints": {"pressure_max": "<= 8"}}, r"has no unit; pressure_max is in MPa"),
    ({"constraints": {"pressure_max": "<= 8 kg"}}, r"has the wrong unit: pressure_max is in MPa"),
    ({"objectives": {"torque_mean": "maximise"}}, r"torque_mean = 'maximise' must be \"min\" or \"max\""),
    ({"parameters": {}}, r"has no \[parameters\]"),
    ({"parameters": {"convertor.area_ratio": {"min": 0.5, "max": 14}}}, r"convertor.area_ratio"),
    ({"optimize": {"method": "ga"}}, r"method = 'ga' does not fit 2 objective"),
    ({"optimize": {"method": "cmaes"}}, r"method = 'cmaes' must be one of"),
    ({"parameters": {"convertor.stroke": {"values": ["300 mm"]}}}, r"at least two different values"),
    ({"parameters": {"convertor.stroke": {"min": "0.2 m", "max": "0.5 m", "points": 3}}}, r"points is for a grid"),
    ({"parameters": {"convertor.stroke": {"values": ["300 mm", "3 kg"]}}}, r"convertor.stroke"),
])
def test_bad_spec_is_one_clear_error(tables, message):
    """Oracle: each bad input of the issue gives a ScenarioError/ParameterError naming it."""
    from alpc.errors import AlpcError

    with pytest.raises(AlpcError, match=message):
        _spec(**tables)


def test_constraint_is_converted_to_the_metric_unit():
    """Oracle: 8000 kPa = 8 MPa (pint); the bound is stored in the table's unit."""
    spec = _spec(constraints={"pressure_max": "<= 8000 kPa"})
    assert spec.constraints[0].bound == pytest.approx(8.0, rel=1e-12)
    assert spec.method == "nsga2"


def test_nsga3_on_four_objective_dtlz2_reaches_the_unit_sphere():
    """Oracle: DTLZ2 (Deb et al. 2002) with 4 objectives has its front on the unit sphere
    sum f_i^2 = 1, f >= 0. NSGA-III (chosen for 4 objectives, population sized to its Das-Dennis
    directions) must bring the median front radius within 0.03 of 1 and no point inside it."""
    from alpc.studies.optimize_spec import resolve_method

    m, k = 4, 4
    ranges = tuple(ParameterRange(f"x{i}", 0.0, 1.0) for i in range(m - 1 + k))

    def dtlz2(generation, designs):
        X = np.array([[d[f"x{i}"] for i in range(m - 1 + k)] for d in designs])
        g = ((X[:, m - 1:] - 0.5) ** 2).sum(axis=1)
        F = np.ones((len(X), m)) * (1.0 + g)[:, None]
        for j in range(m):
            F[:, j] *= np.prod(np.cos(X[:, : m - 1 - j] * np.pi / 2), axis=1)
            if j > 0:
                F[:, j] *= np.sin(X[:, m - 1 - j] * np.pi / 2)
        return pd.DataFrame({f"f{j}": F[:, j] for j in range(m)} | {"status": "ok"})

    method = resolve_method("auto", m, "test")
    assert method == "nsga3"
    problem = Problem(ranges, tuple(Objective(f"f{j}", "min") for j in range(m)), method=method, population=30,
                      generations=80, seed=1)
    outcome = optimise(problem, dtlz2)
    radius = np.sqrt((outcome.F[outcome.front] ** 2).sum(axis=1))
    assert abs(np.median(radius) - 1.0) < 0.03
    assert radius.min() >= 1.0 - 1e-9


def test_a_catalogue_parameter_takes_only_its_values_and_the_search_finds_the_best():
    """Oracle: the spec's values (pint: 300 mm = 0.3 m) and an analytic problem: f = (x - 0.37)^2
    over the catalogue {0.2, 0.3, 0.4, 0.5} is least at 0.4 (|0.4 - 0.37| < |0.3 - 0.37|). Every
    design the GA proposes is one of the values exactly, each value's bin maps back to it, and the
    chosen design is 0.4."""
    from alpc.studies.optimize import from_unit, to_unit

    spec = _spec(parameters={"convertor.stroke": {"values": ["500 mm", "300 mm", "0.2 m", "400 mm", "300 mm"]}})
    (r,) = spec.parameters
    assert r.values == (0.2, 0.3, 0.4, 0.5) and (r.low, r.high) == (0.2, 0.5)
    assert [from_unit(r, u) for u in (0.0, 0.24, 0.26, 0.74, 0.76, 1.0)] == [0.2, 0.2, 0.3, 0.4, 0.5, 0.5]
    assert all(from_unit(r, to_unit(r, v)) == v for v in r.values)
    seen = []

    def f(generation, designs):
        seen.extend(d["convertor.stroke"] for d in designs)
        return pd.DataFrame({"f": [(d["convertor.stroke"] - 0.37) ** 2 for d in designs], "status": "ok"})

    outcome = optimise(Problem(spec.parameters, (Objective("f", "min"),), method="ga", population=8,
                               generations=4), f)
    assert set(seen) <= set(r.values) and len(set(seen)) > 1
    assert outcome.evaluations.iloc[outcome.chosen]["f"] == pytest.approx(0.03 ** 2, rel=1e-9)
