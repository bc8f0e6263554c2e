"""The solve strategy in one place: the plan of one start and the rules between starts."""
from dataclasses import replace

from tslip_opt import solver as sv
from tslip_opt import strategy
from tslip_opt.api import Attempt

from .conftest import problem


def test_a_start_from_the_guess_tries_every_guard_by_ipopt_then_the_mpcc():
    pr = problem(4.0, 0.4, "body")
    plan = strategy.plan(pr, sv.default_iterate(pr), thorough=True, prefer="grf")
    assert [s.label for s in plan.steps] == ["grf", "leg_length", "apex", "mpcc"]
    assert plan.budget is None


def test_a_neighbour_on_a_square_nlp_gets_newton_first_a_budget_and_no_mpcc():
    pr = problem(4.5, 0.4, "body")
    start = replace(sv.default_iterate(pr), takeoff="apex")
    assert sv.square(pr, "apex")
    plan = strategy.plan(pr, start, thorough=False)
    assert [s.label for s in plan.steps] == [
        "apex (newton)", "leg_length (newton)", "grf (newton)", "apex", "leg_length", "grf"]
    assert plan.budget == strategy.NEIGHBOUR_ITERATIONS
    ipopt_only = strategy.plan(pr.replace({"solver.square": "ipopt"}), start, thorough=False)
    assert [s.method for s in ipopt_only.steps] == ["ipopt"] * 3
    held = strategy.plan(pr.replace({"solver.takeoff": "grf"}), start, thorough=True)
    assert [s.label for s in held.steps] == ["grf"]


def test_a_design_problem_is_not_square_and_gets_no_newton():
    pr = problem(4.0, 0.4, "body", free={"vp_radius": {"min": -0.5, "max": 0.5}})
    plan = strategy.plan(pr, replace(sv.default_iterate(pr), takeoff="grf"), thorough=False)
    assert all(s.method == "ipopt" for s in plan.steps)


def test_the_mpcc_is_skipped_only_when_every_guard_was_judged_infeasible():
    def attempt(name, status):
        return Attempt(name, status, False, 20, 0.1)

    infeasible = [attempt(g, strategy.INFEASIBLE) for g in ("leg_length", "grf", "apex")]
    assert strategy.skip_mpcc(infeasible)
    assert not strategy.skip_mpcc(infeasible[:2] + [attempt("apex", "Maximum_Iterations_Exceeded")])
    newton = [attempt(f"{g} (newton)", strategy.INFEASIBLE) for g in ("leg_length", "grf", "apex")]
    assert not strategy.skip_mpcc(newton)


def test_a_far_neighbour_is_skipped_only_beyond_the_limit_and_the_guess():
    calls = []

    def guess():
        calls.append(1)
        return 10.0

    assert not strategy.too_far(strategy.FAR_START, guess) and not calls  # guess not evaluated
    assert not strategy.too_far(8.0, guess)
    assert strategy.too_far(12.0, guess)
    assert strategy.mpcc_guards(["grf", "mpcc"]) == ["leg_length", "apex"]
    assert strategy.mpcc_guards(["grf"]) == []
