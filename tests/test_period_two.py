"""Branch switching in the gait continuation: Keller's switch at a branch point of a gait
system, walked out both ways and written to branch.json; and at a period doubling the switch
onto the two-stride (period-2) gait system, whose gaits are certified over two strides."""

import dataclasses
import json
import re
from dataclasses import dataclass

import numpy as np
import pytest

from tslip_opt.gait_system import GaitSystem
from tslip_opt.spec import load_problem

from .conftest import ROOT

ANGLE = "gait.touchdown_angle_deg"
AT = 55.5  # the branch point of the pitchfork appended to the SLIP's gait system
SEEN = []  # (lambda, z) of every gait the pitchfork system was asked for


def _fields(system) -> dict:
    """The constructor arguments of a gait system (its fields set on construction)."""
    return {f.name: getattr(system, f.name) for f in dataclasses.fields(system) if f.init}


@dataclass(frozen=True)
class PitchforkGaits(GaitSystem):
    """The SLIP's gait system with one more unknown z and the equation z (lambda - AT) - z^3
    = 0, decoupled from the gait: its solutions are the gait branch times {z = 0} and {z^2 =
    lambda - AT}, crossing at lambda = AT (a simple branch point, the gait certified on both
    branches)."""

    def x_of(self, u):
        return super().x_of(u[:-1])

    def iterate(self, u, lam):
        SEEN.append((lam, u[-1]))
        return super().iterate(u, lam)

    @property
    def u0(self):
        return np.r_[super().u0, 0.0]

    def evaluate(self, u, lam):
        plain = GaitSystem(**_fields(self))
        F, Fu, Fp = plain.evaluate(u[:-1], lam)
        z = u[-1]
        n = len(F)
        J = np.zeros((n + 1, n + 1))
        J[:n, :n], J[n, n] = Fu, lam - AT - 3 * z**2
        return np.r_[F, z * (lam - AT) - z**3], J, np.r_[Fp, z]


def with_pitchfork(*args) -> PitchforkGaits:
    """``gait_system`` with the pitchfork appended (``PitchforkGaits``)."""
    from tslip_opt.gait_system import gait_system

    return PitchforkGaits(**_fields(gait_system(*args)))


@pytest.fixture(scope="module")
def pitchfork(tmp_path_factory):
    """The SLIP from 55 deg up through the pitchfork at 55.5 deg, switching there."""
    import tslip_opt.continuation as cont
    from tslip_opt.branch_files import write_branch

    made = cont.gait_system
    slip = load_problem(ROOT / "problems" / "slip.yaml")
    cont.gait_system = with_pitchfork
    try:
        branch = cont.continue_branch(
            slip,
            ANGLE,
            step=0.3,
            max_points=3,
            directions=("up",),
            switch_branches=True,
            jobs=1,  # every gait solved in this process: ``SEEN`` holds them all
        )
    finally:
        cont.gait_system = made
    out = tmp_path_factory.mktemp("pitchfork")
    write_branch(out, branch, slip)
    return branch, json.loads((out / "branch.json").read_text()), out


def test_branch_point_of_a_gait_system_is_located_and_both_halves_of_the_other_branch_walked(
    pitchfork,
):
    branch, _, _ = pitchfork
    singular = [s for s in branch.special_points if s["type"] == "singular"]
    assert len(singular) == 1 and singular[0]["parameter"] == pytest.approx(AT, abs=1e-6)
    assert singular[0]["switched_to"] == [1, 2] and "switched onto" in singular[0]["note"]
    assert [(o.period, o.side) for o in branch.offshoots] == [(1, 1), (1, -1)]
    for offshoot in branch.offshoots:
        assert len(offshoot.points) == 3 and offshoot.end.startswith("the point budget")
        for p in offshoot.points:
            assert p.solution.success and p.branch == offshoot.branch
            assert p.parameter > AT + 1e-3  # the other branch lies on the side lambda > AT
    assert all(p.branch == 0 for p in branch.arms["up"]) and branch.points[-1].branch == 2


def test_the_switched_branches_lie_on_the_other_branch_one_half_each_side(pitchfork):
    """The gaits asked for at the parameter of each point after the switch: z^2 = lambda -
    AT, once with z > 0 and once with z < 0 (the two halves are mirror images, at the same
    parameter values); the branch walked keeps z = 0."""
    branch, _, _ = pitchfork
    for a, b in zip(*(o.points for o in branch.offshoots)):
        assert a.parameter == pytest.approx(b.parameter, abs=1e-9)
        zs = np.array([z for lam, z in SEEN if abs(lam - a.parameter) < 1e-9])
        assert np.allclose(zs**2, a.parameter - AT, atol=1e-9)
        assert set(np.sign(zs)) == {1.0, -1.0}
    for p in branch.arms["up"]:
        assert all(abs(z) < 1e-9 for lam, z in SEEN if lam == p.parameter and not p.special)


@pytest.mark.parametrize("beyond", [0.15, 0.01])
def test_the_switched_branches_stop_at_to_as_the_branch_walked_does(beyond):
    """With ``to`` past the branch point, the branches switched onto end there too: at ``to``
    when they cross it, at once when their first point (Keller's step, at 55.575 deg) already
    lies past it (they used to walk on to the end of the family, at 60.8 deg)."""
    import tslip_opt.continuation as cont

    made, to = cont.gait_system, AT + beyond
    cont.gait_system = with_pitchfork
    try:
        branch = cont.continue_branch(
            load_problem(ROOT / "problems" / "slip.yaml"),
            ANGLE,
            step=0.3,
            max_points=6,
            to=to,
            switch_branches=True,
        )
    finally:
        cont.gait_system = made
    assert len(branch.offshoots) == 2
    for offshoot in branch.offshoots:
        assert all(p.parameter <= to + 1e-9 for p in offshoot.points), offshoot.end
        if beyond < 0.05:
            assert not offshoot.points and "lies at or past" in offshoot.end
        else:
            assert offshoot.end == f"reached {ANGLE} = {to:g}" and len(offshoot.points) == 2


def test_the_switched_branches_are_written_with_their_labels(pitchfork):
    branch, data, _ = pitchfork
    assert [p["branch"] for p in data["points"]] == [p.branch for p in branch.points]
    assert {p["period"] for p in data["points"]} == {1}
    assert [b["branch"] for b in data["branches"]] == [1, 2]
    assert all(b["switched_at"] == pytest.approx(AT, abs=1e-6) for b in data["branches"])
    special = next(s for s in data["special_points"] if s["type"] == "singular")
    assert special["switched_to"] == [1, 2]


def test_resuming_puts_the_new_points_after_the_branch_walked_before_the_switched_ones(
    pitchfork,
):
    """``extend_branch`` of the "up" end: the new records go after the branch walked (not
    after the switched branches), special points and labels kept in step."""
    import shutil

    from tslip_opt.branch_files import extend_branch, read_branch

    branch, data, out = pitchfork
    copy = out.parent / "resumed"
    shutil.copytree(out, copy)
    slip = load_problem(ROOT / "problems" / "slip.yaml")
    arm = branch.arms["up"][-1:]  # a stand-in for the points a resume adds
    extend_branch(read_branch(copy, slip, ANGLE), "up", arm, "reached the end")
    new = json.loads((copy / "branch.json").read_text())
    n = sum(p["branch"] == 0 for p in data["points"])
    assert [p["branch"] for p in new["points"]] == [0] * (n + 1) + [1] * 3 + [2] * 3
    assert new["points"][n]["parameter"] == arm[0].parameter
    assert new["branches"] == data["branches"] and new["ends"]["up"] == "reached the end"
    singular = next(s for s in new["special_points"] if s["type"] == "singular")
    assert new["points"][singular["index"]]["special"] == "singular"


def test_the_diagram_does_not_join_points_of_different_branches():
    from tslip_opt.branch_report import segments

    def point(parameter, branch):
        return {
            "parameter": parameter,
            "status": "success",
            "spectral_radius": 0.5,
            "branch": branch,
            "duty_factor": 0.3,
        }

    runs = segments([point(0, 0), point(1, 0), point(2, 1), point(3, 1)], "duty_factor")
    xs = runs["stable"][0]
    assert xs[:2] == [0, 1] and xs[3:5] == [2, 3] and len(xs) == 6  # no run from 1 to 2


# --- period doubling of the VPA at 8 m/s onto the two-stride gaits -----------------------


def _doubling_branch(to: float):
    """The body-frame VPA at 8 m/s (duty 0.5, damping and touch-down angle free) from r_VP =
    0.255 m down through its period doubling near 0.248 m to ``to``, switching onto period 2
    there."""
    from tslip_opt.continuation import continue_branch

    problem = load_problem(ROOT / "problems" / "vp_stability.yaml").replace(
        {"vp.radius": 0.255, "continuation": None}
    )
    branch = continue_branch(
        problem, "vp.radius", to=to, step=0.01, max_points=5, switch_branches=True
    )
    return problem, branch


@pytest.fixture(scope="module")
def doubling(tmp_path_factory):
    """``_doubling_branch`` to 0.244 m: each half of the period-2 branch walked through its
    fold near 0.2446 m (above ``to``: not reached) to the point whose certificate ends it
    (``benchmarks/results/period_two.md``)."""
    from tslip_opt.branch_files import write_branch

    problem, branch = _doubling_branch(0.244)
    out = tmp_path_factory.mktemp("doubling")
    write_branch(out, branch, problem)
    return branch, json.loads((out / "branch.json").read_text())


def test_the_period_two_branch_ends_at_to_with_both_strides_certified_there(doubling):
    """With ``to`` = 0.245 m, between the doubling and the period-2 branch's fold, each half
    of it ends at ``to`` exactly (its corrector solved there with the parameter held), both
    strides certified at that problem, the gait still of period 2 and on the branch walked
    to 0.244 m: its amplitude between those of its neighbours there."""
    from tslip_opt.period_two import amplitude

    to = 0.245
    _, branch = _doubling_branch(to)
    longer = doubling[0].offshoots
    assert [(o.period, o.side) for o in branch.offshoots] == [(2, 1), (2, -1)]
    for offshoot, whole in zip(branch.offshoots, longer):
        assert offshoot.end == f"reached vp.radius = {to:g}"
        *before, end = offshoot.points
        assert all(p.parameter > to for p in before) and end.parameter == to
        assert end.solution.success and end.second.success
        assert end.solution.problem.vp.radius == to == end.second.problem.vp.radius
        assert [p.parameter for p in before] == [p.parameter for p in whole.points[: len(before)]]
        fold = whole.points[len(before)]  # the next point of the longer walk
        assert fold.special == "fold" and fold.parameter < to
        a = [amplitude((p.solution, p.second)) for p in (before[-1], end, fold)]
        assert 1e-3 < a[0] < a[1] < a[2]  # between its neighbours on the way to the fold


def _pd(branch):
    return next(s for s in branch.special_points if s["type"] == "stability")


def test_period_doubling_switches_onto_certified_two_stride_gaits(doubling):
    """Both strides certified (each re-simulated reaches the other's touch-down state) and
    different: neither stride alone is periodic."""
    from tslip_opt.verify import PERIODICITY_TOL, certify

    branch, _ = doubling
    pd = _pd(branch)
    assert "through -1" in pd["note"] and pd["switched_to"] == [1, 2]
    # Keller's switch leaves the doubled gait opposite in the two strides (the -1 eigenvector)
    spread = float(re.search(r"\|e1 \+ e2\| / \|e1 - e2\| = ([0-9.e-]+)", pd["note"])[1])
    assert spread < 0.1
    assert [(o.period, o.side) for o in branch.offshoots] == [(2, 1), (2, -1)]
    for offshoot in branch.offshoots:
        assert len(offshoot.points) == 5 and offshoot.points[-1].special == "foot_clearance"
        # the two-stride system's branch point is the period doubling of the multipliers
        assert offshoot.switched_at == pytest.approx(pd["parameter"], abs=1e-6)
        for p in offshoot.points[:-1]:
            first, second = p.solution, p.second
            assert first.success and second.success, (first.message, second.message)
            assert first.verification["periodicity_residual"] <= PERIODICITY_TOL
            alone = certify(first)[0]  # stride 1 does not return to its own start
            assert alone.periodicity_residual > 1e3 * PERIODICITY_TOL
            assert np.allclose(first.raw.iterate.D, second.raw.iterate.D)  # design shared
            assert p.parameter < pd["parameter"]  # the period-2 gaits lie below r_VP,PD


def test_period_two_amplitude_grows_like_the_square_root_of_the_distance_to_the_doubling(
    doubling,
):
    from tslip_opt.period_two import amplitude

    branch, _ = doubling
    at = branch.offshoots[0].switched_at
    points = branch.offshoots[0].points[:3]  # before its fold
    a = np.array([amplitude((p.solution, p.second)) for p in points])
    d = np.array([at - p.parameter for p in points])
    assert np.all(np.diff(d) > 0) and np.all(np.diff(a) > 0) and a[0] > 1e-3
    # a ~ c sqrt(lambda_PD - lambda) (1 + O(lambda_PD - lambda)): the log-log slope between
    # the two points nearest the doubling is 1/2, a^2 / d tends to a positive limit
    slope = np.log(a[1] / a[0]) / np.log(d[1] / d[0])
    assert slope == pytest.approx(0.5, abs=0.05), slope
    ratio = a**2 / d
    limit = ratio[0] - (ratio[1] - ratio[0]) / (d[1] - d[0]) * d[0]
    assert 0.9 * ratio[0] < limit < ratio[0], ratio


def test_period_two_multipliers_join_the_squares_of_the_period_one_ones_at_the_doubling(
    doubling,
):
    """The two-step map's multipliers of a period-2 gait near the doubling: the critical one
    real, tending to +1 (the period-1 gait's -1, squared), the others near the squares of the
    period-1 gait's at the doubling (the doubled gait's two-step map is its step map squared)."""
    branch, _ = doubling
    pd = branch.points[_pd(branch)["index"]].solution.stability
    squares = np.array([complex(*m) ** 2 for m in pd["multipliers"]])
    points = branch.offshoots[0].points[:3]  # before its fold
    critical = []
    for p in points:
        st = p.solution.stability
        assert st["map"] == "two steps" and p.second.stability == st
        mu = np.array([complex(*m) for m in st["multipliers"]])
        k = int(np.argmin(np.abs(mu - 1)))
        assert abs(mu[k].imag) < 1e-9
        critical.append(mu[k].real)
    assert np.all(np.diff(np.abs(np.array(critical) - 1)) > 0) and abs(critical[0] - 1) < 5e-3
    mu = np.array([complex(*m) for m in points[0].solution.stability["multipliers"]])
    rest = np.delete(mu, np.argmin(np.abs(mu - 1)))
    near = np.delete(squares, np.argmin(np.abs(squares - 1)))
    assert all(np.min(np.abs(near - m)) < 5e-3 for m in rest), (rest, near)


def test_the_two_halves_of_the_period_two_branch_are_its_gaits_with_the_strides_swapped(
    doubling,
):
    branch, _ = doubling
    for a, b in zip(*(o.points for o in branch.offshoots)):
        assert a.parameter == pytest.approx(b.parameter, abs=1e-8)
        assert np.allclose(a.solution.touchdown_state, b.second.touchdown_state, atol=1e-6)
        assert np.allclose(a.second.touchdown_state, b.solution.touchdown_state, atol=1e-6)


def test_the_period_two_points_are_written_with_both_strides(doubling, tmp_path):
    branch, data = doubling
    two = [p for p in data["points"] if p["period"] == 2]
    assert len(two) == 10 and all(p["branch"] in (1, 2) for p in two)
    assert all(p["second_stride"].endswith("stride2/solution.json") for p in two)
    assert all(p["period_two_amplitude"] > 1e-3 for p in two)
    assert [b["period"] for b in data["branches"]] == [2, 2]


FOLD_2 = 0.2445782  # m: the fold of the period-2 branch (benchmarks/results/period_two.md)


def test_the_period_two_branch_locates_its_fold_with_the_one_stride_monitors(doubling):
    """Each half of the period-2 branch turns back at a located fold (both strides certified
    there) and ends where a stride's swung foot reaches the ground in flight, located (the
    lowest foot height of either stride 0 there, the next corrected point's 0.95 mm below);
    the special points are written with their type and the index of their two-stride
    record."""
    branch, data = doubling
    for offshoot in branch.offshoots:
        special = [p for p in offshoot.points if p.special is not None]
        assert [p.special for p in special] == ["fold", "foot_clearance"]
        fold, end = special
        assert fold.parameter == pytest.approx(FOLD_2, abs=1e-6) and fold.parameter_error < 1e-6
        assert fold.solution.success and fold.second.success
        assert all(p.parameter > fold.parameter for p in offshoot.points if p is not fold)
        assert end is offshoot.points[-1] and end.parameter_error < 1e-6
        lowest = [s.verification["flight_clearance_min_m"] for s in (end.solution, end.second)]
        assert abs(min(lowest)) < 1e-6  # m: grazing (the next corrected point: -0.95 mm)
        before = offshoot.points[-2]  # the point before it (here the fold), feet clear
        assert before.solution.success and before.second.success
        assert end.parameter > before.parameter >= fold.parameter  # past the fold, going up
        assert "foot reaches the ground in flight" in offshoot.end
    strides = {o.points[-1].note[: len("stride k")] for o in branch.offshoots}
    assert strides == {"stride 1", "stride 2"}  # the halves: the same gaits, strides swapped
    folds = [s for s in data["special_points"] if s["type"] == "fold"]
    assert len(folds) == 2 and all(data["points"][s["index"]]["period"] == 2 for s in folds)
    assert all(data["points"][s["index"]]["special"] == "fold" for s in folds)


def test_the_period_two_gaits_born_in_the_subcritical_doubling_are_unstable(doubling):
    """Exchange of stability at a flip: the period-1 gaits are stable below r_PD (the side the
    period-2 gaits lie on) and unstable above it, so the period-2 gaits are born unstable,
    their critical two-step multiplier real and just outside +1. Along the branch walked (to
    past its fold) the spectral radius stays above 1: the stability monitor, watched at every
    point, finds no crossing, and the outermost multiplier classifies as through +1."""
    from tslip_opt.continuation import _crossing, _stability_value

    branch, _ = doubling
    pd = _pd(branch)["parameter"]
    one = [p for p in branch.points if p.branch == 0 and p.special is None]
    assert all((_stability_value((p.solution,)) < 0) == (p.parameter < pd) for p in one)
    for offshoot in branch.offshoots:
        certified = [p for p in offshoot.points if p.solution.success]
        values = [_stability_value((p.solution, p.second)) for p in certified]
        assert all(v > 0 for v in values) and values[0] < 5e-3
        assert all(p.special != "stability" for p in offshoot.points)
        for p in certified:
            assert _crossing(p.solution.stability).startswith("through +1")


def test_the_stability_monitor_locates_a_level_of_the_two_step_spectral_radius(
    doubling, monkeypatch
):
    """The stability monitor's bisection on the two-stride system (the one-stride machinery,
    ``continuation._change``), shifted to the level 1.01 of the spectral radius that the
    period-2 branch crosses between its first two points: located to 1e-6 in r_VP, the
    two-step map's spectral radius 1.01 there."""
    import tslip_opt.continuation as cont
    from tslip_opt.gait_system import gait_system
    from tslip_opt.period_two import period_doubling

    branch, _ = doubling
    gait = branch.points[_pd(branch)["index"]].solution
    base = gait_system(gait.problem, "vp.radius", gait.raw.iterate.takeoff, gait.raw.iterate)
    settings = cont._settings(base.square(), base, 0.01)
    doubling = period_doubling(base, settings, sides=(1,))
    shifted = lambda g: cont._stability_value(g) - 0.01  # noqa: E731
    level = cont.Monitor("stability", shifted, cont._stability_note)
    monkeypatch.setattr(cont, "MONITORS", (level,))
    walk = cont._Walk(doubling.system, settings, 1, None, None, origin=doubling.origins[1])
    points, _ = cont._walk(walk, -1)
    located = [p for p in points if p.special == "stability"]
    assert len(points) == 3 and len(located) == 1 and points[1] is located[0]
    hit = located[0]
    assert hit.parameter_error < 1e-6 and points[0].parameter > hit.parameter > points[2].parameter
    assert hit.solution.stability["spectral_radius"] == pytest.approx(1.01, abs=1e-5)


def test_switching_is_asked_for_by_the_flag_or_the_yaml_section(tmp_path, monkeypatch):
    """`--switch-branches` and `continuation.switch_branches` reach ``continue_branch``; by
    default there is no switching."""
    import tslip_opt.branch_resume  # noqa: F401  (imported with the real continue_branch)
    import tslip_opt.continuation as cont
    from tslip_opt.cli import main
    from tslip_opt.errors import TslipError

    slip = load_problem(ROOT / "problems" / "slip.yaml")
    assert cont.plan(slip, parameter=ANGLE)["switch_branches"] is False
    section = slip.replace({"continuation": {"parameter": ANGLE, "switch_branches": True}})
    assert cont.plan(section)["switch_branches"] is True
    asked = []

    def stop(problem, key, **options):
        asked.append(options["switch_branches"])
        raise TslipError("stopped by the test")

    monkeypatch.setattr(cont, "continue_branch", stop)
    command = ["continue", str(ROOT / "problems" / "slip.yaml"), "--parameter", ANGLE]
    for flag in ([], ["--switch-branches"]):
        assert main([*command, *flag, "--quiet", "-o", str(tmp_path / str(len(flag)))]) != 0
    assert asked == [False, True]


def test_a_bound_crossed_by_either_stride_is_seen_on_the_two_stride_system(doubling):
    """The bound monitor of a period-2 branch checks both strides (its corrector imposes no
    bounds): the doubled gait is inside them; stride 2's flight time pushed below zero is
    that stride's flight phase vanishing, stride 1 untouched."""
    from tslip_opt.continuation import _beyond_bound, _flight_index
    from tslip_opt.gait_system import gait_system
    from tslip_opt.period_two import two_stride_system

    branch, _ = doubling
    gait = branch.points[_pd(branch)["index"]].solution
    base = gait_system(gait.problem, "vp.radius", gait.raw.iterate.takeoff, gait.raw.iterate)
    two = two_stride_system(base)
    y = two.square().point(two.doubled(base.u0), base.lam0)
    assert _beyond_bound(two, y) is None
    k = _flight_index(two)
    y[len(base.free) + list(two.second).index(k)] = -0.01  # stride 2's own flight time
    assert _beyond_bound(two, y) == (1, k, 0.0)
    assert _beyond_bound(base, np.r_[y[: len(base.free)], y[-1]]) is None  # stride 1 alone


def test_the_vp_region_is_watched_in_each_stride_of_a_period_two_gait(monkeypatch):
    """One ``vp_region`` monitor per stride (the second undefined for a one-stride gait), so
    both strides crossing the foot-hip line between the same two points, as they do near a
    period doubling, are two sign changes, each saying which stride crossed."""
    import tslip_opt.continuation as cont

    side = {"above": -0.01, "below": 0.02, "far below": 0.03}  # m; > 0: VPBL
    monkeypatch.setattr(cont, "_vp_side", side.get)
    monitors = [m for m in cont.MONITORS if m.kind == "vp_region"]
    before, after = ("above", "above"), ("below", "far below")
    assert [m.value(before) * m.value(after) < 0 for m in monitors] == [True, True]
    assert [m.note(before, after).split(" (")[0] for m in monitors] == [
        "stride 1: VPB -> VPBL",
        "stride 2: VPB -> VPBL",
    ]
    assert [m.value(("below",)) for m in monitors] == [0.02, None]
    assert monitors[0].note(("above",), ("below",)).startswith("VPB -> VPBL (")


# --- a resumed branch switches as the uninterrupted run does ----------------------------


def _masked(text):
    """``text`` with its numbers masked (they agree to the location's tolerance, not digit
    for digit)."""
    return None if text is None else re.sub(r"[-+]?\d[\d.]*(e[-+]?\d+)?", "#", text)


def assert_same_branch(resumed: dict, whole: dict):
    """Two branch.json contents describe the same branch: every point (in order, with its
    branch, period, status, type and design), special point, branch switched onto and end;
    parameters to the special points' location tolerance."""
    same = ("status", "special", "branch", "period", "takeoff_condition", "heading", "held")
    assert len(resumed["points"]) == len(whole["points"])
    for p, q in zip(resumed["points"], whole["points"]):
        assert {k: p[k] for k in same} == {k: q[k] for k in same}
        assert p["parameter"] == pytest.approx(q["parameter"], abs=1e-6)
        assert p["design"] == pytest.approx(q["design"], rel=1e-5)
        assert _masked(p["note"]) == _masked(q["note"])
    special = ("type", "index", "switched_to", "located", "status")
    assert len(resumed["special_points"]) == len(whole["special_points"])
    for s, t in zip(resumed["special_points"], whole["special_points"]):
        assert {k: s.get(k) for k in special} == {k: t.get(k) for k in special}
        assert s["parameter"] == pytest.approx(t["parameter"], abs=1e-6)
    keys = ("branch", "period", "side", "points")
    assert [{k: b[k] for k in keys} for b in resumed["branches"]] == [
        {k: b[k] for k in keys} for b in whole["branches"]
    ]
    for b, c in zip(resumed["branches"], whole["branches"]):
        assert b["switched_at"] == pytest.approx(c["switched_at"], abs=1e-6)
        assert _masked(b["end"]) == _masked(c["end"])
    assert {k: _masked(v) for k, v in resumed["ends"].items()} == {
        k: _masked(v) for k, v in whole["ends"].items()
    }


def _interrupting(progress, at: int):
    """``progress`` that raises a Ctrl-C on its ``at``-th call."""
    calls = []

    def interrupt(point):
        calls.append(point)
        progress(point)
        if len(calls) == at:
            raise KeyboardInterrupt

    return interrupt


@pytest.fixture(scope="module")
def pitchfork_whole(tmp_path_factory):
    """`tslip-opt continue --switch-branches` of the pitchfork SLIP from 55 to 55.55 deg:
    its points 55.3 deg, the branch point 55.5 deg and 55.55 deg, both halves of the other
    branch walked from there; branch.json."""
    import tslip_opt.continuation as cont
    from tslip_opt.cli import main

    made = cont.gait_system
    out = tmp_path_factory.mktemp("whole") / "b"
    cont.gait_system = with_pitchfork
    try:
        assert main([*PITCHFORK_COMMAND, "-o", str(out)]) == 0
    finally:
        cont.gait_system = made
    return json.loads((out / "branch.json").read_text())


PITCHFORK_COMMAND = [
    "continue",
    str(ROOT / "problems" / "slip.yaml"),
    "--parameter",
    ANGLE,
    "--to",
    "55.65",
    "--step",
    "0.3",
    "--max-points",
    "3",
    "--switch-branches",
    "--quiet",
]


@pytest.mark.parametrize(
    "at",
    [
        1,  # at 55.3 deg: the branch point is found after the resume
        2,  # at the branch point: its switch not walked, the branch's last point at --to
        4,  # in the first half of the other branch: the switch dropped, walked whole again
    ],
)
def test_a_resumed_branch_switches_as_the_uninterrupted_run(
    pitchfork_whole, tmp_path, at, monkeypatch
):
    """The same command interrupted by a Ctrl-C at its ``at``-th point (exit 130), then run
    again on its directory: branch.json describes the branch of the uninterrupted run."""
    import tslip_opt.continuation as cont
    from tslip_opt import cli

    assert [s["type"] for s in pitchfork_whole["special_points"]] == ["singular"]
    assert [b["branch"] for b in pitchfork_whole["branches"]] == [1, 2]
    monkeypatch.setattr(cont, "gait_system", with_pitchfork)
    made = cli._branch_progress

    def interrupting(key, total, quiet):
        progress, bar = made(key, total, quiet)
        return _interrupting(progress, at), bar

    command = [*PITCHFORK_COMMAND, "-o", str(tmp_path / "b")]
    monkeypatch.setattr(cli, "_branch_progress", interrupting)
    assert cli.main(command) == cli.EXIT_INTERRUPTED
    first = json.loads((tmp_path / "b" / "branch.json").read_text())
    assert first["ends"]["up"] == cont.INTERRUPTED and first["branches"] == []
    unswitched = [s["type"] for s in first["special_points"] if "switched_to" not in s]
    assert unswitched == ([] if at == 1 else ["singular"])
    monkeypatch.setattr(cli, "_branch_progress", made)
    assert cli.main(command) == 0
    assert_same_branch(json.loads((tmp_path / "b" / "branch.json").read_text()), pitchfork_whole)


@pytest.mark.parametrize("at", [1, 3])  # at the period doubling; in its first period-2 half
def test_a_resumed_branch_switches_at_a_period_doubling_found_before(doubling, tmp_path, at):
    """The doubling run interrupted at its ``at``-th point, before the switch onto period 2
    was walked, then resumed in Python: the same branch, the period-2 halves included."""
    from tslip_opt.branch_files import read_branch, write_branch
    from tslip_opt.branch_resume import resume_branch
    from tslip_opt.continuation import continue_branch

    branch, whole = doubling
    walk = dict(to=0.244, step=0.01, max_points=5)  # as the fixture
    problem = branch.start.solution.problem
    cut = continue_branch(
        problem,
        "vp.radius",
        switch_branches=True,
        progress=_interrupting(lambda p: None, at),
        **walk,
    )
    assert cut.interrupted and cut.offshoots == ()
    assert [(p.special, p.switched_to) for p in cut.points if p.special] == [("stability", ())]
    write_branch(tmp_path, cut, problem)
    saved = resume_branch(
        read_branch(tmp_path, problem, "vp.radius"), problem, "vp.radius", True, **walk
    )
    assert_same_branch(saved.data, whole)


@pytest.mark.parametrize(
    ("name", "key", "changes", "regular"),
    [
        # the pure SLIP: vy and the pitch rate cross the strides (conserved within each)
        ("slip.yaml", ANGLE, {ANGLE: 55.0}, True),
        # at its period doubling (located by the multiplier): a branch point
        ("slip.yaml", ANGLE, {ANGLE: 57.813554828500855}, False),
        # a world-frame VPB: the touch-down pitch anchor of stride 1 only
        ("vpb_limit.yaml", "vp.radius", {"continuation": None}, True),
    ],
)
def test_two_stride_system_is_square_solved_by_the_doubled_gait_and_singular_at_the_doubling(
    name, key, changes, regular
):
    from tslip_opt.api import solve
    from tslip_opt.gait_system import gait_system
    from tslip_opt.period_two import two_stride_system

    problem = load_problem(ROOT / "problems" / name).replace(changes)
    gait = solve(problem)
    base = gait_system(problem, key, gait.raw.iterate.takeoff, gait.raw.iterate)
    two = two_stride_system(base)
    square = two.square()
    F, A = square.extended(square.point(two.doubled(base.u0), base.lam0))
    assert np.max(np.abs(F)) < 1e-9 and A.shape[0] + 1 == A.shape[1]
    s = np.linalg.svd(A, compute_uv=False)
    assert (s[-1] / s[0] > 1e-4) if regular else (s[-1] / s[0] < 1e-9)
