"""Continuation: the generic pseudo-arclength core on closed-form systems, the gait system's
derivatives against finite differences, and the pure SLIP's fold in the touch-down angle
against an independent computation of its symmetric gaits."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve, minimize_scalar

from tslip_opt.arclength import Settings, SquareSystem, correct, start_tangent, trace
from tslip_opt.errors import SpecError, TslipError
from tslip_opt.spec import load_problem

from .conftest import ROOT, progress_acting_at, slip_continue

ANGLE = "gait.touchdown_angle_deg"
SETTINGS = Settings(step=0.1, min_step=1e-5, max_step=0.3)


def _events(system, u, p, direction, points):
    y = system.point(u, p)
    return list(trace(system, y, start_tangent(system, y, direction), SETTINGS, points))


def test_fold_of_u_squared_plus_p_is_located_and_passed():
    """u^2 + p = 0 from (1, -1) upwards: one fold at p = 0 (u = 0), then the u < 0 branch."""
    system = SquareSystem(lambda u, p: (u**2 + p, np.diag(2 * u), np.ones(1)))
    events = _events(system, [1.0], -1.0, +1, 20)
    folds = [e for e in events if e.kind == "fold"]
    assert len(folds) == 1
    assert abs(system.parameter(folds[0].y)) <= max(folds[0].detail, 1e-12) < 1e-7
    after = [e for e in events if e.kind == "point"][-1]
    assert after.y[0] < -1 and np.max(np.abs(after.y[0] ** 2 + system.parameter(after.y))) < 1e-10


def test_zero_of_a_test_function_on_the_branch_is_located():
    """On u^2 + p = 0 the test function u - 1/2 vanishes at p = -1/4."""
    from tslip_opt.arclength import locate_zero

    system = SquareSystem(lambda u, p: (u**2 + p, np.diag(2 * u), np.ones(1)))
    y = system.point([1.0], -1.0)
    t = start_tangent(system, y, +1)
    hit = locate_zero(system, y, t, 0.8, SETTINGS, lambda yc, tc: yc[0] - 0.5)
    assert system.parameter(hit.y) == pytest.approx(-0.25, abs=max(hit.p_error, 1e-12))
    assert hit.p_error < 1e-7


def test_branch_point_of_two_crossing_lines_is_located_and_is_not_a_fold():
    """u^2 - p^2 = 0: the lines u = p and u = -p cross at the origin, a simple branch point
    (the Jacobian vanishes there; the tangent's p-component does not change sign)."""
    system = SquareSystem(lambda u, p: (u**2 - p**2, np.diag(2 * u), np.array([-2 * p])))
    events = _events(system, [-1.0], -1.0, +1, 15)
    kinds = [e.kind for e in events]
    assert "fold" not in kinds and kinds.count("singular") == 1
    hit = next(e for e in events if e.kind == "singular")
    assert abs(system.parameter(hit.y)) < 1e-7 and hit.detail < 1e-7
    u, p = events[-1].y
    assert p > 0.5 and u == pytest.approx(p, abs=1e-10)  # past it, still on the line u = p


def test_two_unknown_ellipse_has_both_folds_at_their_closed_form_values():
    """u1 = 2 u2 and u1^2 + u2^2 + (p / 3)^2 = 1: the ellipse 5 u2^2 + p^2 / 9 = 1, folds at
    p = +-3 (p_scale 3 weighs p like u)."""

    def evaluate(u, p):
        F = np.array([u[0] - 2 * u[1], u[0] ** 2 + u[1] ** 2 + (p / 3) ** 2 - 1])
        return F, np.array([[1.0, -2.0], [2 * u[0], 2 * u[1]]]), np.array([0.0, 2 * p / 9])

    system = SquareSystem(evaluate, p_scale=3.0)
    u2 = np.sqrt(0.1)
    events = _events(system, [2 * u2, u2], 3 * np.sqrt(0.5), -1, 80)
    folds = [system.parameter(e.y) for e in events if e.kind == "fold"]
    assert folds[:2] == pytest.approx([-3.0, 3.0], abs=1e-7)


def test_corrector_reports_why_it_fails():
    system = SquareSystem(lambda u, p: (u**2 + p**2 + 1, np.diag(2 * u), 2 * np.array([p])))
    c = correct(system, np.array([0.3, 0.2]), np.array([0.0, 1.0]), SETTINGS)
    assert c.failure is not None and "residual" in c.failure


def test_a_step_that_cannot_be_corrected_ends_the_branch_below_the_minimum_step():
    """No solution past p = 0 (u^2 = -p) and the corrector pinned to p by a tangent of pure
    p (u frozen out of the arclength condition by a huge p_scale): the step control gives up."""
    system = SquareSystem(lambda u, p: (u**2 + p, np.diag(2 * u), np.ones(1)), p_scale=1e9)
    y = system.point([1e-3], -1e-6)
    end = list(trace(system, y, np.array([0.0, 1.0]), Settings(1e-14, 1e-16, 1e-13), 50))[-1]
    assert end.kind == "end" and "below the minimum" in end.detail


@pytest.fixture(scope="module")
def slip():
    return load_problem(ROOT / "problems" / "slip.yaml")


def _fd_check(problem, key):
    """dF/dlambda and a column of dF/du against central differences; CasADi's dF/dlambda
    except for the hip offset (a model entry the shooting intervals do not differentiate)."""
    from tslip_opt import solver as sv
    from tslip_opt.gait_system import gait_system

    system = gait_system(problem, key, "leg_length", sv.default_iterate(problem))
    assert system.exact_dp == (key != "model.hip_to_com")
    u, lam = system.u0, system.lam0
    F, Fu, Fp = system.evaluate(u, lam)
    h = 1e-5 * system.square().p_scale
    fd = (system.evaluate(u, lam + h)[0] - system.evaluate(u, lam - h)[0]) / (2 * h)
    assert np.max(np.abs(Fp)) > 1e-6  # the parameter enters the equations
    assert np.max(np.abs(fd - Fp)) < 1e-6 * max(1.0, np.max(np.abs(Fp)))
    e = np.zeros_like(u)
    e[5] = 1e-6
    fd_u = (system.evaluate(u + e, lam)[0] - system.evaluate(u - e, lam)[0]) / 2e-6
    assert np.max(np.abs(fd_u - Fu[:, 5])) < 1e-6 * max(1.0, np.max(np.abs(Fu[:, 5])))


@pytest.mark.parametrize("key", [ANGLE, "gait.speed", "model.leg_stiffness"])
def test_gait_system_derivatives_match_finite_differences_on_the_slip(slip, key):
    _fd_check(slip, key)


@pytest.mark.parametrize("key", ["vp.radius", "gait.duty_factor.target", "model.hip_to_com"])
def test_gait_system_derivatives_match_finite_differences_on_the_ostrich(key):
    """Damping and touch-down angle free, duty factor 0.5: square; the duty target enters as
    the right-hand side of its equality row."""
    _fd_check(load_problem(ROOT / "problems" / "ostrich_vpa.yaml"), key)


def test_bad_or_free_or_non_square_parameter_is_refused(slip):
    from tslip_opt.continuation import continue_branch

    with pytest.raises(SpecError, match=r"`gait\.sped`.*allowed: gait\.speed"):
        continue_branch(slip, "gait.sped")
    vpa = load_problem(ROOT / "problems" / "ostrich_vpa.yaml")
    with pytest.raises(SpecError, match="free design variable"):
        continue_branch(vpa, "model.damping")
    with pytest.raises(SpecError, match="no number"):
        continue_branch(slip, "gait.duty_factor.target")
    from tslip_opt import solver as sv
    from tslip_opt.gait_system import gait_system

    optimise = slip.replace({"free.touchdown_angle_deg": {"min": 40.0, "max": 70.0}})
    with pytest.raises(TslipError, match="square gait NLP.*1 degrees of freedom"):
        gait_system(optimise, "gait.speed", "leg_length", sv.default_iterate(optimise))


# --- the pure SLIP's fold: an independent computation of its symmetric gaits -----------------


def _symmetric_residual(z, vy, model, speed):
    """A symmetric SLIP gait at touch-down vertical speed ``vy``: the leg vertical at midstance
    (x = 0 when vy = 0) and the mean speed; z = (vx, leg angle alpha from the ground behind)."""
    m, k, l0, g = model
    vx, alpha = z

    def rhs(t, s):
        length = np.hypot(s[0], s[1])
        force = k * (l0 - length) / m
        return [s[2], s[3], force * s[0] / length, force * s[1] / length - g]

    def midstance(t, s):
        return s[3]

    midstance.terminal, midstance.direction = True, 1
    out = solve_ivp(
        rhs,
        (0, 2),
        [-l0 * np.cos(alpha), l0 * np.sin(alpha), vx, vy],
        events=midstance,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    t_mid, x_mid = out.t_events[0][0], out.y_events[0][0][0]
    flight = -2 * vy / g
    return [x_mid, (2 * l0 * np.cos(alpha) + vx * flight) / (2 * t_mid + flight) - speed]


def independent_fold(problem, vy: float = -3.3, angle_deg: float = 53.0) -> tuple[float, float]:
    """(smallest touch-down angle of the symmetric SLIP gaits in deg, its touch-down vy),
    searched near the touch-down vertical speed ``vy`` and angle ``angle_deg``."""
    mo = problem.model
    model = (mo.mass, mo.leg_stiffness, mo.leg_rest_length, mo.gravity)

    def angle(vy):
        z = fsolve(
            _symmetric_residual,
            (problem.gait.speed, np.deg2rad(angle_deg)),
            args=(vy, model, problem.gait.speed),
            xtol=1e-13,
        )
        return np.rad2deg(z[1])

    best = minimize_scalar(angle, bracket=(vy - 0.3, vy, vy + 0.3), tol=1e-10)
    return float(best.fun), float(best.x)


@pytest.fixture(scope="module")
def branch(slip):
    from tslip_opt.continuation import continue_branch

    return continue_branch(slip, ANGLE, step=0.5, max_points=10, directions=("down",))


def test_slip_fold_in_the_touchdown_angle_agrees_with_the_independent_symmetric_gaits(branch, slip):
    folds = [s for s in branch.special_points if s["type"] == "fold"]
    assert len(folds) == 1 and folds[0]["status"] == "success"
    assert folds[0]["parameter_error"] < 1e-6
    angle, vy = independent_fold(slip)
    assert angle == pytest.approx(52.93, abs=0.01)
    assert folds[0]["parameter"] == pytest.approx(angle, abs=1e-6)
    gait = branch.points[folds[0]["index"]].solution.to_dict()
    assert gait["touchdown"]["vy"] == pytest.approx(vy, abs=1e-3)
    assert gait["gait"]["duty_factor"] == pytest.approx(0.28, abs=0.01)


def _apex_slope(problem, vy):
    """|d(apex height)/d(apex height)| of the SLIP's apex map at the symmetric gait of
    touch-down vertical speed ``vy``: the gait's one non-structural multiplier."""
    from .test_slip import slip_apex_map

    mo = problem.model
    model = (mo.mass, mo.leg_stiffness, mo.leg_rest_length, mo.gravity)
    vx, alpha = fsolve(
        _symmetric_residual, (5.0, np.deg2rad(54)), args=(vy, model, problem.gait.speed), xtol=1e-13
    )
    y = mo.leg_rest_length * np.sin(alpha)
    energy = mo.mass * (mo.gravity * y + (vx**2 + vy**2) / 2)
    apex, h = y + vy**2 / (2 * mo.gravity), 1e-5
    maps = [slip_apex_map(apex + s * h, energy, *model, alpha) for s in (1, -1)]
    return abs(maps[0] - maps[1]) / (2 * h), np.rad2deg(alpha)


def test_slip_stability_change_is_located_where_the_apex_map_slope_is_one(branch, slip):
    from scipy.optimize import brentq

    change = [s for s in branch.special_points if s["type"] == "stability"]
    assert len(change) == 1 and change[0]["note"].startswith("through +1")
    point = branch.points[change[0]["index"]]
    st = point.solution.stability
    assert st["sensitivity_spectral_radius"] == pytest.approx(1.0, abs=1e-6)
    vy = brentq(lambda v: _apex_slope(slip, v)[0] - 1, -2.2, -1.5, xtol=1e-12)
    assert point.parameter == pytest.approx(_apex_slope(slip, vy)[1], abs=1e-6)
    assert point.solution.touchdown_state[4] == pytest.approx(vy, abs=1e-6)


def test_slip_fold_agrees_across_two_node_counts(branch, slip):
    """With 9 shooting intervals per stance phase instead of 6 the fold moves by less than the
    located precision: the fold is not a discretisation artefact."""
    from tslip_opt.continuation import continue_branch

    finer = slip.replace(
        {"transcription.nodes.compression": 9, "transcription.nodes.decompression": 9}
    )
    fine = continue_branch(finer, ANGLE, step=0.5, max_points=6, directions=("down",))
    folds = [next(s for s in b.special_points if s["type"] == "fold") for b in (branch, fine)]
    assert fine.points[folds[1]["index"]].solution.raw.key.nc == 9
    assert folds[1]["parameter"] == pytest.approx(folds[0]["parameter"], abs=1e-6)


def test_every_branch_point_is_certified_until_the_one_that_ends_it(branch):
    """Points in branch order: the last computed (index 0, the branch turned back up past 55
    deg at higher vertical speed) fails and ends it with the reason; all others certified."""
    assert branch.points[-1].parameter == 55.0 and branch.points[-1].solution.success
    assert all(p.solution.success for p in branch.points[1:])
    assert not branch.points[0].solution.success
    assert branch.points[0].solution.status in branch.ends["down"]
    vys = [p.solution.touchdown_state[4] for p in branch.points]
    assert np.all(np.diff(vys) > 0)  # one branch through the fold: vy changes monotonically


def test_two_distinct_certified_gaits_just_above_the_fold_and_none_just_below(branch):
    from tslip_opt.api import solve
    from tslip_opt.continuation import certified_point

    i = next(s["index"] for s in branch.special_points if s["type"] == "fold")
    fold = branch.points[i]
    inside = fold.solution.problem.replace({ANGLE: fold.parameter + 0.05})
    gaits = [
        certified_point(inside, "leg_length", branch.points[j].solution.raw.iterate)
        for j in (i - 1, i + 1)
    ]
    assert all(g.success for g in gaits), [g.message for g in gaits]
    assert abs(gaits[0].touchdown_state[4] - gaits[1].touchdown_state[4]) > 0.3
    outside = fold.solution.problem.replace({ANGLE: fold.parameter - 0.05})
    below = solve(outside, start=fold.solution.raw.iterate)  # every guard, then the MPCC
    assert not below.success and "Infeasible_Problem_Detected" in below.message


def test_cli_writes_the_branch_and_ends_at_to(tmp_path, capsys):
    from tslip_opt.cli import main

    out = tmp_path / "branch"
    assert (
        main(
            [
                "continue",
                str(ROOT / "problems" / "slip.yaml"),
                "--parameter",
                ANGLE,
                "--to",
                "54",
                "--step",
                "0.4",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    data = json.loads((out / "branch.json").read_text())
    points = data["points"]
    assert points[0]["parameter"] == 54.0 and points[-1]["parameter"] == 55.0
    assert "reached" in data["ends"]["down"] and data["special_points"] == []
    for p in points:
        assert p["status"] == "success" and p["takeoff_condition"] == "leg_length"
        assert p["spectral_radius"] > 0 and 0 < p["duty_factor"] < 1
        saved = json.loads((out / p["solution"]).read_text())
        assert saved["touchdown"]["leg_angle_deg"] == pytest.approx(p["parameter"], abs=1e-9)
        assert p["design"]["touchdown_angle_deg"] == pytest.approx(p["parameter"], abs=1e-9)
    assert len((out / "branch.csv").read_text().splitlines()) == len(points) + 1
    assert main(["report", str(out)]) == 0  # the bifurcation diagrams of the branch
    figures = json.loads((out / "report" / "report_files" / "figures.json").read_text())
    assert "branch_spectral_radius" in [f["name"] for f in figures["figures"]]
    capsys.readouterr()
    assert (
        main(
            [
                "continue",
                str(ROOT / "problems" / "slip.yaml"),
                "--parameter",
                "vp.radios",
                "-o",
                str(out),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "`vp.radios`" in err[0] and "vp.radius" in err[0]


def test_guard_switch_is_located_and_the_branch_goes_on_with_the_other_guard():
    """VPB (world frame) at 10 m/s, duty 0.5, damping and touch-down angle free, from r_VP =
    -0.4 m down: the GRF take-off branch turns at a fold and then meets the leg-length guard at
    take-off (a corner); the branch goes on with that guard: both sides certified, the switch
    point has both guards zero at take-off."""
    from tslip_opt.continuation import continue_branch
    from tslip_opt.spec import parse_problem

    vpb = parse_problem(
        {
            "gait": {"speed": 10.0, "duty_factor": {"target": 0.5}},
            "vp": {"radius": -0.4, "frame": "world"},
            "free": {
                "damping": {"min": 0, "max": 20000},
                "touchdown_angle_deg": {"min": 20, "max": 85},
            },
        }
    )
    branch = continue_branch(vpb, "vp.radius", step=0.02, max_points=9, directions=("down",))
    switch = next(s for s in branch.special_points if s["type"] == "guard_switch")
    assert switch["located"] and switch["parameter_error"] < 1e-6
    assert switch["note"].startswith("grf -> leg_length")
    i = switch["index"]
    corner = branch.points[i].solution
    assert corner.success and max(abs(corner.raw.takeoff_guards[k]) for k in (0, 2)) < 1e-8
    before, after = branch.points[i + 1].solution, branch.points[i - 1].solution
    assert before.success and before.raw.iterate.takeoff == "grf"
    assert after.success and after.raw.iterate.takeoff == "leg_length"
    assert [s["type"] for s in branch.special_points][:2] == ["guard_switch", "fold"]


def test_ctrl_c_ends_the_branch_and_keeps_the_points_computed(slip, tmp_path):
    from tslip_opt.branch_files import write_branch
    from tslip_opt.continuation import INTERRUPTED, NOT_STARTED, continue_branch

    seen = []

    def interrupt_at_the_second(point):
        seen.append(point)
        if len(seen) == 2:
            raise KeyboardInterrupt

    branch = continue_branch(slip, ANGLE, step=0.5, max_points=10, progress=interrupt_at_the_second)
    assert branch.interrupted and branch.ends == {"up": INTERRUPTED, "down": NOT_STARTED}
    assert [p.parameter for p in branch.points[1:]] == [p.parameter for p in seen]
    assert all(p.solution.success for p in branch.points)
    data = json.loads((write_branch(tmp_path, branch, slip) / "branch.json").read_text())
    assert len(data["points"]) == 3 and data["ends"]["up"] == INTERRUPTED


def test_cli_resumes_a_branch_and_refuses_a_corrupt_one(tmp_path, capsys):
    """Two points down, then the same command with a larger budget goes on from the outermost
    point through the fold; the first points' files are kept; a corrupt branch.json is a
    one-line error (exit 2)."""
    from tslip_opt.cli import main

    out = tmp_path / "branch"
    command = slip_continue("52", "0.5", "-o", str(out))
    assert main([*command, "--max-points", "2"]) == 0
    first = json.loads((out / "branch.json").read_text())
    assert "budget" in first["ends"]["down"] and len(first["points"]) == 3
    kept = (out / first["points"][0]["solution"]).read_bytes()
    assert main([*command, "--max-points", "5"]) == 0
    data = json.loads((out / "branch.json").read_text())
    points = data["points"]
    assert len(points) == 3 + 5 + 2  # the stability change and the fold located on the way
    assert points[-3:] == [{**p, "index": p["index"] + 7} for p in first["points"]]
    assert (out / points[-3]["solution"]).read_bytes() == kept
    folds = [s for s in data["special_points"] if s["type"] == "fold"]
    assert len(folds) == 1 and points[folds[0]["index"]]["special"] == "fold"
    assert folds[0]["parameter"] == pytest.approx(52.933034, abs=1e-6)
    assert all(p["status"] == "success" for p in points)
    headless = {**data, "points": [{**p, "heading": p["heading"] or 1} for p in points]}
    headless["ends"] = {**data["ends"], "down": "interrupted"}
    (out / "branch.json").write_text(json.dumps(headless))  # its start point's record edited
    capsys.readouterr()
    assert main([*command, "--max-points", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no start point" in err[0]
    (out / "branch.json").write_text('{"points": [')
    assert main([*command, "--max-points", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "branch.json: not a readable branch" in err[0]


def test_a_design_variable_reaching_its_bound_is_located_and_then_held_there(tmp_path):
    """Ostrich VPA at 4 m/s (damping and touch-down angle free, duty 0.5): the damping rises
    with the VP radius; with its bound at 2450 N s/m^2 the bound is located where it reaches
    it, and the branch goes on with the damping held there and the duty-factor target released
    (the duty factor then falls below 0.5), each later point saying so in its record; a resumed
    branch keeps holding it."""
    import yaml

    from tslip_opt.cli import main
    from tslip_opt.continuation import continue_branch

    vpa = load_problem(ROOT / "problems" / "ostrich_vpa.yaml").replace(
        {"free.damping": {"min": 0.0, "max": 2450.0}}
    )
    branch = continue_branch(vpa, "vp.radius", to=1.0, step=0.05, max_points=10)
    assert [s["type"] for s in branch.special_points] == ["bound"]
    i = branch.special_points[0]["index"]
    end = branch.points[i]
    assert end.solution.success and end.parameter_error < 1e-6 and end.held is None
    assert end.note.startswith("free.damping reaches its bound")
    damping = [p.solution.to_dict()["model"]["damping"] for p in branch.points]
    duty = [p.solution.to_dict()["gait"]["duty_factor"] for p in branch.points]
    assert damping[i] == pytest.approx(2450.0, abs=1e-6) and max(damping[:i]) < 2450
    held = branch.points[i + 1 :]
    assert len(held) >= 2 and all(p.solution.success for p in held)
    assert all(
        p.held == {"free.damping": None, "model.damping": 2450.0, "gait.duty_factor": None}
        for p in held
    )
    assert damping[i + 1 :] == [2450.0] * len(held)
    assert duty[: i + 1] == pytest.approx([0.5] * (i + 1), abs=1e-8)
    assert np.all(np.diff(duty[i:]) < 0) and duty[-1] < 0.495
    assert branch.ends["up"] == "reached vp.radius = 1"
    data = vpa.resolved()
    data["continuation"] = {"parameter": "vp.radius", "to": 1.0, "step": 0.05}
    path = tmp_path / "vpa.yaml"
    path.write_text(yaml.safe_dump(data))
    command = ["continue", str(path), "--quiet", "-o", str(tmp_path / "b")]
    assert main([*command, "--max-points", str(i + 2)]) == 0  # stops just past the bound
    assert main([*command, "--max-points", "2"]) == 0  # resumed: held
    saved = json.loads((tmp_path / "b" / "branch.json").read_text())
    records = saved["points"][i + 1 :]
    assert len(records) == 4 and all(r["status"] == "success" for r in records)
    assert all(r["held"]["model.damping"] == 2450.0 for r in records)
    assert all(r["design"]["damping"] == 2450.0 for r in records)
    assert np.all(np.diff([r["duty_factor"] for r in records]) < 0)


def test_the_slip_branch_ends_where_its_flight_phase_vanishes(slip):
    """The pure SLIP from a touch-down angle of 55 deg upwards (steeper legs): the flight time
    falls to zero near 61 deg, where the running gaits end (the end is a crossing with the
    zero-flight solutions: located only to its reported parameter error)."""
    from tslip_opt.continuation import continue_branch

    branch = continue_branch(slip, ANGLE, step=1.0, max_points=20, directions=("up",))
    end = branch.points[-1]
    assert end.special == "flight_vanishes" and "flight phase vanishes" in branch.ends["up"]
    assert end.solution.success and 60.5 < end.parameter < 61.5
    flight = [p.solution.phases[2] for p in branch.points if p.special is None]
    assert flight[0] > 0.15 and np.all(np.diff(flight) < 0)
    assert end.solution.phases[2] < min(0.002, flight[-1]) and end.parameter_error < 0.1


def test_vp_region_change_is_located_where_the_vp_crosses_the_leg_line():
    """Ostrich VPB at 6 m/s (world frame) from r_VP = -0.4 m up: below the foot-hip line at
    touch-down (VPBL, the analysis' classification) at first, above it (VPB) nearer the CoM."""
    from tslip_opt.continuation import _vp_side, continue_branch

    vpb = load_problem(ROOT / "problems" / "ostrich_vpb.yaml")
    branch = continue_branch(vpb, "vp.radius", to=-0.05, step=0.05, max_points=10)
    change = [s for s in branch.special_points if s["type"] == "vp_region"]
    assert len(change) == 1 and change[0]["note"].startswith("VPBL -> VPB")
    assert change[0]["parameter_error"] < 1e-6
    i = change[0]["index"]
    assert abs(_vp_side(branch.points[i].solution)) < 1e-6
    regions = [p.solution.analysis["metrics"]["vp_region"] for p in branch.points]
    assert set(regions[:i]) == {"VPBL"} and set(regions[i + 1 :]) == {"VPB"}


# --- the `continuation:` section of a problem file --------------------------------------------


@pytest.mark.parametrize(
    ("section", "message"),
    [
        (
            {"parameter": ANGLE, "stpe": 0.5},
            "unknown key `continuation.stpe`; did you mean `step`?",
        ),
        ({"parameter": ANGLE, "max_points": 0}, "`continuation.max_points` = 0: Input should be"),
        ({"parameter": ANGLE, "directions": "sideways"}, '`continuation.directions` = "sideways"'),
        ({"parameter": "vp.radios"}, '`continuation.parameter` = "vp.radios": Input should be'),
        ({"to": 54.0}, "`continuation.parameter`: required key is missing"),
    ],
)
def test_continuation_section_is_validated_like_the_rest(section, message):
    from tslip_opt.spec import parse_problem

    with pytest.raises(
        SpecError,
        match="^problem: " + message.replace("(", r"\(").replace("?", r"\?").replace(".", r"\."),
    ):
        parse_problem({"gait": {"speed": 5.0}, "continuation": section})


def test_continuation_section_gives_the_settings_the_flags_override_and_the_gait_is_the_same(slip):
    from tslip_opt.continuation import plan
    from tslip_opt.gait_system import PARAMETERS
    from tslip_opt.spec import CONTINUATION_PARAMETERS

    assert tuple(PARAMETERS) == CONTINUATION_PARAMETERS
    with_section = slip.replace(
        {
            "continuation": {
                "parameter": ANGLE,
                "to": 54.0,
                "max_points": 3,
                "from": "x/solution.json",
            }
        }
    )
    assert with_section.digest() == slip.digest()  # how to walk a branch, not which gait
    settings = plan(with_section, max_points=7)
    assert settings == {
        "parameter": ANGLE,
        "to": 54.0,
        "step": None,
        "max_points": 7,
        "directions": "both",
        "from_": "x/solution.json",
        "switch_branches": False,
    }
    with pytest.raises(SpecError, match="no parameter to continue in"):
        plan(slip)
    other = plan(with_section, parameter="gait.speed")  # the section is about another key
    assert other["to"] is None and other["max_points"] == 50 and other["from_"] is None
    with pytest.raises(SpecError, match=r"^continuation: `max_points` = -1"):
        plan(with_section, max_points=-1)


def test_cli_continues_from_the_yaml_section_and_its_start_solution(branch, tmp_path):
    """The SLIP has two gaits at a touch-down angle above the fold: the section's ``from``
    (relative to the problem file) starts the branch on the gait of higher vertical speed
    (deeper stance), on the far side of the fold, which the branch from the problem's own solve
    passed through; ``--max-points`` overrides the section's budget."""
    import yaml

    from tslip_opt.cli import main
    from tslip_opt.solution import write_solution

    far = branch.points[1]  # certified, past the fold
    fold_vy = next(
        branch.points[s["index"]].solution.touchdown_state[4]
        for s in branch.special_points
        if s["type"] == "fold"
    )
    assert far.solution.success and far.solution.touchdown_state[4] < fold_vy - 0.3
    write_solution(tmp_path / "far", far.solution)
    data = far.solution.problem.resolved()
    data["continuation"] = {
        "parameter": ANGLE,
        "to": far.parameter + 0.4,
        "step": 0.2,
        "max_points": 5,
        "from": "far/solution.json",
    }
    path = tmp_path / "slip_far.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "branch"
    assert main(["continue", str(path), "--max-points", "1", "--quiet", "-o", str(out)]) == 0
    saved = json.loads((out / "branch.json").read_text())
    assert list(saved["ends"]) == ["up"] and "budget" in saved["ends"]["up"]
    start, last = saved["points"]
    assert start["parameter"] == far.parameter and last["parameter"] > far.parameter
    assert start["touchdown_vy"] == pytest.approx(far.solution.touchdown_state[4], abs=1e-6)
    assert all(
        p["status"] == "success" and p["touchdown_vy"] < fold_vy - 0.3 for p in saved["points"]
    )


@pytest.mark.parametrize(
    ("system", "start", "walked", "other"),
    [
        # u^2 - p^2 = 0: the lines u = p and u = -p cross at the origin
        (
            SquareSystem(lambda u, p: (u**2 - p**2, np.diag(2 * u), np.array([-2 * p]))),
            (-1.0, -1.0),
            lambda u, p: u - p,
            lambda u, p: u + p,
        ),
        # u^3 - p u = 0: the trivial branch u = 0 and the parabola u^2 = p meet at the origin
        (
            SquareSystem(lambda u, p: (u**3 - p * u, np.diag(3 * u**2 - p), -u)),
            (0.0, -1.0),
            lambda u, p: u,
            lambda u, p: u**2 - p,
        ),
    ],
)
def test_branch_switching_at_a_located_branch_point_lands_on_the_other_branch(
    system, start, walked, other
):
    """Keller's perpendicular switch at the located branch point: the corrected point lies on
    the other branch (not on the one walked), away from the branch point."""
    from tslip_opt.arclength import switch_branch

    hit = next(e for e in _events(system, [start[0]], start[1], +1, 15) if e.kind == "singular")
    y, _ = switch_branch(system, hit.y, hit.t, 0.1, SETTINGS)
    u, p = y[0], system.parameter(y)
    assert abs(other(u, p)) < 1e-9 and np.hypot(u, p) > 0.05
    assert abs(walked(u, p)) > 0.05  # not on the branch walked


def test_branch_switching_refuses_a_regular_point():
    from tslip_opt.arclength import switch_branch

    system = SquareSystem(lambda u, p: (u**2 + p, np.diag(2 * u), np.ones(1)))
    y = system.point([1.0], -1.0)
    with pytest.raises(RuntimeError, match="not a branch point"):
        switch_branch(system, y, start_tangent(system, y, 1), 0.1, SETTINGS)


def test_cli_ctrl_c_writes_the_points_computed_exits_130_and_resumes(tmp_path, monkeypatch):
    """A Ctrl-C at the second point of `tslip-opt continue`: the start and the first point are
    written (exit 130); the same command then goes on from there to its `--to`."""
    from tslip_opt import cli
    from tslip_opt.continuation import INTERRUPTED

    made = cli._branch_progress

    def interrupt():
        raise KeyboardInterrupt

    interrupting = progress_acting_at(made, 2, interrupt)

    out = tmp_path / "b"
    command = [
        "continue",
        str(ROOT / "problems" / "slip.yaml"),
        "--parameter",
        ANGLE,
        "--to",
        "56",
        "--step",
        "0.4",
        "--quiet",
        "-o",
        str(out),
    ]
    monkeypatch.setattr(cli, "_branch_progress", interrupting)
    assert cli.main(command) == cli.EXIT_INTERRUPTED
    first = json.loads((out / "branch.json").read_text())
    assert first["ends"] == {"up": INTERRUPTED} and len(first["points"]) == 3
    monkeypatch.setattr(cli, "_branch_progress", made)
    assert cli.main(command) == 0
    data = json.loads((out / "branch.json").read_text())
    assert data["ends"]["up"] == "reached gait.touchdown_angle_deg = 56"
    assert data["points"][:3] == first["points"] and data["points"][-1]["parameter"] == 56.0
    assert all(p["status"] == "success" for p in data["points"])


def test_the_singular_point_at_r_vp_zero_is_labelled_the_frame_switch_not_a_branch_point():
    """Ostrich VPA at 4 m/s from its VP radius down: the branch ends at the r_VP = 0 switch
    point; the singular point located next to it is the structural Jordan pair of unit
    multipliers there, and its record says so."""
    from tslip_opt.continuation import continue_branch

    vpa = load_problem(ROOT / "problems" / "ostrich_vpa.yaml")
    branch = continue_branch(vpa, "vp.radius", step=0.1, max_points=10, directions=("down",))
    assert "switch point" in branch.ends["down"]
    special = branch.special_points
    assert [s["type"] for s in special] == ["singular"] and abs(special[0]["parameter"]) < 1e-4
    assert "switch point" in special[0]["note"] and "not a branch point" in special[0]["note"]
    assert all(p.solution.success for p in branch.points)
