"""What a solve prints and stores: the objective's physical value apart from the NLP's, and
IPOPT's acceptable level accepted only with the constraints met to near the tolerance."""
import numpy as np

from .conftest import problem


def test_objective_record_is_the_physical_value_apart_from_the_nlp_value():
    """With ``vp.mode: constraint`` the NLP adds a torque-jump penalty: the stored and printed
    objective is the certified gait's positive hip work, the NLP's value is kept beside it."""
    from tslip_opt.api import solve
    sol = solve(problem(4.0, 0.4, "body", vp={"mode": "constraint"}, analysis={"stability": False}))
    assert sol.success, sol.message
    record = sol.to_dict()["objective"]
    assert record["value"] == sol.analysis["objectives"]["positive_hip_work"]
    assert record["nlp_value"] == sol.raw.objective
    assert record["nlp_minus_value"] > 0  # the penalty and the smoothing add to it
    assert record["terms"][0]["name"] == "positive_hip_work" and "m g" in record["terms"][0]["unit"]


def test_acceptable_level_counts_only_with_the_constraints_met():
    from tslip_opt import solver as sv
    tol, lbg, ubg = 1e-10, np.zeros(3), np.array([0.0, 0.0, np.inf])
    bounds = (None, None, lbg, ubg)
    near = np.array([3e-10, -2e-10, 5.0])  # the pure-SLIP case's 3e-10 against 1e-10
    far = np.array([1e-3, 0.0, 5.0])  # within IPOPT's own acceptable violation (1e-2)
    assert sv._converged("Solve_Succeeded", far, bounds, tol)
    assert sv._converged(sv.ACCEPTABLE, near, bounds, tol)
    assert not sv._converged(sv.ACCEPTABLE, far, bounds, tol)
    assert not sv._converged("Maximum_Iterations_Exceeded", near, bounds, tol)
