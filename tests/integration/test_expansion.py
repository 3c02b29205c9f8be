"""Expansion in the convertor: a 2/2 cut-off valve ahead of the 5/2 valve shuts the supply after
the fraction ``valve.cutoff`` of each stroke, and the driving chamber expands for the rest of it
(docs/theory/directional_valve.md#expansion-the-supply-cut-off).

Oracles: a closed chamber with adiabatic walls follows its isentrope, p V^kappa = const, and
keeps its air (first law of a closed adiabatic volume; tolerance: the integrator's, 1e-4 relative
over the sealed part of a stroke); the air per cycle falls as the cut-off shortens the admission
(strictly, over 1, 0.8, 0.6, 0.4); at cut-off 1 the run is the model without the valve, bit for bit
(the same equations: the cut-off's branch is skipped); the readable reference model agrees with
the compiled one with a cut-off (the means within 1 %, the reference's own tolerance).
"""
import numpy as np
import pytest

from alpc.model.derived import derived_quantities
from alpc.parameters import load_parameter_set
from alpc.simulation import Scenario, simulate


def test_a_sealed_expanding_chamber_follows_its_isentrope():
    pset = load_parameter_set("paper").with_values({"valve.cutoff": 0.5, "convertor.heat_transfer_coefficient": 0.0})
    run = simulate(pset, Scenario(duration=12.0, rtol=1e-8, atol=1e-8))
    d = derived_quantities(pset)
    L, w, kappa = pset["convertor.stroke"], pset["valve.cutoff_width"], pset["gas.heat_capacity_ratio"]
    x, p1, m1 = run["piston_position"], run["air_pressure_1"], run["air_mass_1"]
    V1 = d["V_p0"] + d["A_p1"] * x
    # a +1 stroke after start-up: from the valve fully shut (travel past c L + w/2) to the reversal
    start, end = run.reversal_times[1], run.reversal_times[2]  # the second stroke moves to +x
    if run["valve_direction"][np.searchsorted(run.t, 0.5 * (start + end))] < 0:
        start, end = run.reversal_times[2], run.reversal_times[3]
    sealed = (run.t > start) & (run.t < end - pset["valve.dead_time"]) & (x > 0.5 * L + w)
    assert sealed.sum() > 200
    invariant = p1[sealed] * V1[sealed] ** kappa
    assert np.ptp(invariant) / invariant.mean() < 1e-4
    assert np.ptp(m1[sealed]) / m1[sealed].mean() < 1e-6
    assert p1[sealed][-1] < 0.8 * p1[sealed][0]  # it did expand


def test_the_air_per_cycle_falls_with_the_cut_off():
    pset = load_parameter_set("paper")
    air = [simulate(pset.with_values({"valve.cutoff": c}), Scenario(cycles=3, duration=120.0)).summary()
           ["air_mass_per_cycle"] for c in (1.0, 0.8, 0.6, 0.4)]
    assert all(a > b for a, b in zip(air, air[1:])), air


def test_cut_off_one_is_the_model_without_the_valve(paper_run):
    """The default set has cut-off 1; a set that says so again is the same run to the last bit."""
    again = simulate(load_parameter_set("paper").with_values({"valve.cutoff": 1.0, "valve.cutoff_width": 0.02}),
                     duration=30.0)
    np.testing.assert_array_equal(again["air_pressure_1"], paper_run["air_pressure_1"])
    assert again.summary()["torque_mean"] == paper_run.summary()["torque_mean"]


@pytest.mark.slow
def test_the_reference_model_agrees_with_a_cut_off():
    from alpc.model.reference import simulate_reference

    pset = load_parameter_set("paper").with_values({"valve.cutoff": 0.6})
    fast = simulate(pset, duration=20.0)
    ref = simulate_reference(pset, 20.0, t_eval=fast.t)
    np.testing.assert_allclose(np.mean(ref.signals["output_torque"]), np.mean(fast["output_torque"]), rtol=1e-2)


def test_a_cut_off_too_short_to_finish_the_stroke_is_explained():
    """Oracle: the isentrope again: cut off at 10 % of the stroke, the driving chamber's 0.7 MPa
    falls by (V_c / V)^kappa to below the atmosphere's pressure before the stroke's end (its volume
    grows 8.9-fold with the dead volume: 0.7 MPa abs x 8.9^-1.4 = 0.033 MPa), so the piston never reaches the switch position; the
    run has no cycle and its note names the cut-off as the first remedy."""
    pset = load_parameter_set("paper").with_values({"valve.cutoff": 0.1})
    summary = simulate(pset, duration=20.0).summary()
    assert summary["cycles"] == 0 and summary["torque_mean"] is None
    assert "raise the supply cut-off (valve.cutoff = 0.1" in summary["note"]
