"""A take-off guard switch that only the certificate shows: the 4 m/s VPA (duty 0.5, damping and
touch-down angle free) continued up in the speed takes off by leg length until the GRF guard
also vanishes at take-off (a corner, near 7.0987 m/s). Here the leg-length NLP is made blind to
the GRF guard at take-off (its row's lower bound lowered by ``BLIND``, as for a guard that the
NLP does not see), so past the corner its Newton roots hold and only the re-simulation's
take-off by GRF shows the switch. The switch is located by bisection on the certificate, to
1e-6 m/s of an independent bisection in the speed, and the branch goes on with the GRF guard."""

import pytest

from tslip_opt import posed
from tslip_opt.spec import load_problem

from .conftest import ROOT

BLIND = 0.05  # scaled GRF guard (its slope in the speed: about 0.05 per m/s near the corner)
SPEED = "gait.speed"


@pytest.fixture
def blind(monkeypatch):
    """The leg-length NLP's row of the GRF guard at take-off allowed down to -BLIND."""
    bounds = posed.PosedProblem.bounds

    def blind_bounds(self, nlp):
        lbx, ubx, lbg, ubg = bounds(self, nlp)
        for i in range(len(lbg)):
            if nlp.row_label(i).startswith("takeoff_other_guards[grf]"):
                lbg[i] = -BLIND
        return lbx, ubx, lbg, ubg

    monkeypatch.setattr(posed.PosedProblem, "bounds", blind_bounds)


def _certified_on_leg_length(problem, speed, start):
    """Is the gait at ``speed`` (Newton from ``start``, take-off by leg length) certified?
    False where the re-simulation takes off by the GRF guard first."""
    from tslip_opt.continuation import certified_point, guard_switch

    sol = certified_point(problem.replace({SPEED: speed}), "leg_length", start)
    assert sol.success or (sol.raw.converged and guard_switch(sol)), sol.message
    return sol.success


def _bisected_switch(problem, lo, hi, start) -> float:
    """The speed where the certificate of the leg-length gaits starts failing, by bisection
    in the speed itself (each gait solved from ``start``), to 1e-8 m/s."""
    assert _certified_on_leg_length(problem, lo, start)
    assert not _certified_on_leg_length(problem, hi, start)
    while hi - lo > 1e-8:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _certified_on_leg_length(problem, mid, start) else (lo, mid)
    return (lo + hi) / 2


def test_a_switch_only_the_certificate_shows_is_located_and_followed(blind):
    from tslip_opt.api import solve
    from tslip_opt.continuation import continue_branch

    problem = load_problem(ROOT / "problems" / "ostrich_vpa.yaml").replace({SPEED: 6.9})
    start = solve(problem)
    assert start.success and start.raw.iterate.takeoff == "leg_length"
    branch = continue_branch(problem, SPEED, step=0.05, max_points=7, directions=("up",))
    switches = [s for s in branch.special_points if s["type"] == "guard_switch"]
    assert len(switches) == 1 and switches[0]["located"], branch.ends
    switch = switches[0]
    assert switch["note"].startswith("leg_length -> grf (shown by the certificate only")
    i = switch["index"]
    before, at, after = (branch.points[k].solution for k in (i - 1, i, i + 1))
    assert before.success and before.raw.iterate.takeoff == "leg_length"
    assert at.success and at.raw.iterate.takeoff == "leg_length"
    assert after.success and after.raw.iterate.takeoff == "grf"
    assert branch.points[i + 1].parameter > switch["parameter"] > branch.points[i - 1].parameter
    assert switch["parameter_error"] < 1e-6
    independent = _bisected_switch(
        problem, branch.points[i - 1].parameter, branch.points[i + 1].parameter, at.raw.iterate
    )
    assert abs(switch["parameter"] - independent) < 1e-6
    assert sum(p.solution.success for p in branch.points) >= 7


def test_without_the_blind_row_the_nlp_sees_the_same_corner():
    """The unpatched NLP sees the GRF guard at take-off (``_switch``'s corner); its located
    switch lies within 1e-5 m/s of the certificate's (the two discretisations of the guard)."""
    from tslip_opt.continuation import continue_branch

    problem = load_problem(ROOT / "problems" / "ostrich_vpa.yaml").replace({SPEED: 6.9})
    branch = continue_branch(problem, SPEED, step=0.05, max_points=5, directions=("up",))
    switch = next(s for s in branch.special_points if s["type"] == "guard_switch")
    assert switch["note"] == "leg_length -> grf (corner: both vanish at take-off)"
    assert switch["parameter"] == pytest.approx(7.09868, abs=1e-5)


def test_every_guard_block_of_the_nlp_is_one_a_guard_switch_reads():
    """Every block of take-off guard inequalities (at the nodes, between nodes with substeps,
    at take-off) is among ``GUARD_BLOCKS``, so a switch shown by any of them is seen."""
    from tslip_opt.gait_system import GUARD_BLOCKS
    from tslip_opt.transcription import build_nlp

    from .transcription_cases import problem_and_key

    names = {b.name for b in build_nlp(problem_and_key("rk4_substeps2_constraint")[1]).blocks}
    guards = {n for n in names if "guard" in n}
    assert "guards_between_nodes" in guards
    assert sorted(n for n in guards if not n.startswith(GUARD_BLOCKS)) == []
