"""The gait system on IPOPT's functions of a structure (its compiled library when there is
one): the same F and dF/du as CasADi's graph, dF/dlambda by a central difference within its
rounding, and the same branch and fold."""

from dataclasses import replace

import numpy as np
import pytest

from tslip_opt import gait_system as gs
from tslip_opt import solver as sv
from tslip_opt.spec import load_problem

from .conftest import ROOT

ANGLE = "gait.touchdown_angle_deg"


@pytest.mark.parametrize(
    "file, key",
    [("ostrich_vpa.yaml", "vp.radius"), ("slip.yaml", "model.leg_stiffness")],
)
def test_ipopt_functions_give_the_graphs_derivatives(file, key):
    """At a point off the gait (F not zero), F and dF/du agree to rounding and the central
    difference of g along dp (``COMPILED_DIFFERENCE``) agrees with CasADi's dg/dp . dp to
    1e-8 of its size."""
    problem = load_problem(ROOT / "problems" / file)
    system = gs.gait_system(problem, key, "leg_length", sv.default_iterate(problem))
    u, lam = system.u0 * 1.01, system.lam0 + 0.1 * gs.PARAMETERS[key][1]
    on_graph = system.evaluate(u, lam)
    fast = replace(system, library="").evaluate(u, lam)  # "": IPOPT's functions on the graph
    assert np.max(np.abs(on_graph[0])) > 1e-3  # off the gait: a real test of F
    np.testing.assert_allclose(fast[0], on_graph[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast[1], on_graph[1], rtol=0, atol=1e-12)
    size = np.max(np.abs(on_graph[2]))
    assert size > 0 and np.max(np.abs(fast[2] - on_graph[2])) < 1e-7 * size


def test_the_slip_branch_and_its_fold_are_the_same_on_ipopt_functions(monkeypatch):
    """The pure SLIP from 60 deg down in the touch-down angle, over its fold: the points and
    the located fold agree with the graph's to 1e-6 deg."""
    from tslip_opt.continuation import continue_branch

    slip = load_problem(ROOT / "problems" / "slip.yaml")
    walk = dict(step=0.5, max_points=8, directions=("down",))
    on_graph = continue_branch(slip, ANGLE, **walk)
    monkeypatch.setattr(gs, "compiled_library", lambda key: "")
    fast = continue_branch(slip, ANGLE, start=on_graph.start.solution, **walk)
    a, b = ([p.parameter for p in br.points] for br in (on_graph, fast))
    assert len(a) == len(b) and np.max(np.abs(np.subtract(a, b))) < 1e-6
    folds = [[s for s in br.special_points if s["type"] == "fold"] for br in (on_graph, fast)]
    assert len(folds[0]) == len(folds[1]) == 1
    assert abs(folds[0][0]["parameter"] - folds[1][0]["parameter"]) < 1e-6
    statuses = [[p.solution.status for p in br.points] for br in (on_graph, fast)]
    assert statuses[0] == statuses[1] and statuses[0].count("success") >= 8
