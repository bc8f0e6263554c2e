"""A problem is posed once: its numeric form (parameters, design vector and bounds, structure,
structural multipliers) computed when a solve starts and passed down."""
import numpy as np
import pytest

from tslip_opt import design_parameters as dp
from tslip_opt import posed
from tslip_opt import solver as sv
from tslip_opt.model import parameter_vector

from .conftest import problem


def test_the_posed_form_is_the_problems():
    pr = problem(6.0, -0.3, "world", free={"vp_radius": {"min": -0.5, "max": 0.2}})
    p = posed.pose(pr)
    assert np.array_equal(p.params, parameter_vector(pr))
    assert np.array_equal(p.design, dp.vector(pr))
    lo, hi = dp.bounds(pr)
    assert np.array_equal(p.design_lower, lo) and np.array_equal(p.design_upper, hi)
    for guard in ("leg_length", "grf", "apex", "mpcc"):
        assert p.key(guard) == posed.structure_key(pr, guard)
    D = p.design * 1.01
    assert np.array_equal(p.params_with(D), sv.design_params(pr, D))
    assert posed.as_posed(p) is p
    with pytest.raises(ValueError):  # shared by every solve of this problem: read-only
        p.params[0] = 1.0


@pytest.mark.parametrize("radius, frame, extra, directions", [
    (0.4, "body", {}, ()),
    (-0.4, "world", {}, ("phi",)),
    (0.0, "body", {}, ("phi", "omega")),  # omega conserved: a Jordan pair
    (0.0, "world", {"free": {"vp_radius": {"min": -0.2, "max": 0.2}}}, ("phi",)),
    (0.4, "world", {"vp": {"mode": "free"}}, ()),
    (0.0, "body", {"model": {"damping": 0.0, "hip_to_com": 0.0},
                   "free": {"touchdown_angle_deg": {"min": 20, "max": 85}}},
     ("phi", "omega", "energy")),  # the pure SLIP
])
def test_structural_multipliers_and_their_directions(radius, frame, extra, directions):
    pr = problem(5.0, radius, frame, **extra)
    p = posed.pose(pr)
    assert p.structural_directions == directions
    assert p.structural_multipliers == len(directions) == posed.structural_multipliers(pr)
    assert p.structure.neutral_pitch == bool(directions)


def test_a_solve_from_one_start_poses_its_problem_once(monkeypatch):
    from tslip_opt.api import solve

    calls = []
    pose = posed.pose
    monkeypatch.setattr(posed, "pose", lambda pr: calls.append(pr) or pose(pr))
    sol = solve(problem(4.0, 0.4, "body", analysis={"stability": False}))
    assert sol.success, sol.message
    assert len(calls) == 1
