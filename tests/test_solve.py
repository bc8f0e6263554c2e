"""The periodic-gait NLP end to end: solve, certify, convergence, warm start, honest failure."""
import json

import numpy as np
import pytest

from tslip_opt import design_parameters as dp
from tslip_opt.api import solve
from tslip_opt.cli import main
from tslip_opt.results import iterate_from_file
from tslip_opt.solution import Solution, write_solution
from tslip_opt.spec import OBJECTIVES, parse_problem
from tslip_opt.transcription import OBJECTIVE_REGISTRY, Layout
from tslip_opt.verify import certify

from .conftest import PAPER_CASES, problem

REQUIRED_KEYS = {
    "status": None, "message": None,
    "model": {"mass", "inertia", "leg_stiffness", "leg_rest_length", "hip_to_com",
              "trunk_angle_nominal_deg", "damper", "damping", "gravity"},
    "vp": {"radius", "frame", "angle_deg", "mode"},
    "touchdown": {"leg_angle_deg", "x", "y", "trunk_angle_deg", "vx", "vy", "trunk_rate_deg_s"},
    "phases": {"compression_s", "decompression_s", "flight_s"},
    "takeoff_condition": None,
    "gait": {"speed", "step_length", "step_time", "duty_factor"},
    "solver": {"iterations", "solve_time_s", "build_time_s", "ipopt_status", "objective"},
    "verification": {"periodicity_residual", "passed", "phase_errors_s", "same_takeoff_guard",
                     "guard_minima", "vp_focus_residual"},
}


@pytest.mark.parametrize("name", PAPER_CASES)
def test_paper_cases_are_certified_with_duty_target(solved, name):
    sol = solved[name]
    assert sol.status == "success", sol.message
    v = sol.verification
    assert v["passed"] and v["periodicity_residual"] <= 1e-6 and v["same_takeoff_guard"]
    assert all(abs(e) <= 1e-5 for e in v["phase_errors_s"].values())
    assert v["vp_focus_residual"] < 1e-6
    d = sol.to_dict()
    assert d["gait"]["duty_factor"] == pytest.approx(0.5, abs=1e-6)
    assert d["takeoff_condition"] in ("leg_length", "apex", "grf")
    # the simulated step also has the target speed
    step_time = sum(v["simulated_phases_s"].values())
    assert d["gait"]["step_length"] / step_time == pytest.approx(PAPER_CASES[name][0], rel=1e-5)


def test_solution_json_has_the_documented_keys(solved, tmp_path):
    write_solution(tmp_path, solved["vpb_6"])
    data = json.loads((tmp_path / "solution.json").read_text())
    for key, sub in REQUIRED_KEYS.items():
        assert key in data
        if sub:
            assert sub <= set(data[key]), (key, sub - set(data[key]))
    assert data["vp"] == {
        "radius": -0.4,
        "frame": "world",
        "angle_deg": pytest.approx(0.0),
        "mode": "exact",
    }
    traj = np.load(tmp_path / "trajectory.npz")
    assert traj["state"].shape[1] == 6 and len(traj["t"]) == len(traj["hip_torque"])


def test_vpa_hip_torque_is_negative_in_stance(solved):
    """Holding the pronograde trunk needs hip extension: tau_H < 0 (paper convention) for a VPA."""
    traj = solved["vpa_4"].trajectory
    axial = traj["spring_force"] + traj["damper_force"]
    loaded = (traj["phase"] < 2) & (axial > 0.05 * axial.max())  # torque scales with the leg force
    assert loaded.sum() > 100
    assert np.all(traj["hip_torque"][loaded] < 0)


@pytest.mark.parametrize(
    "integrator, nodes, min_ratio", [("rk4", (10, 20, 40), 30), ("rk8", (3, 4, 6), 60)]
)
def test_certificate_residual_falls_with_node_count(solved, integrator, nodes, min_ratio):
    base = solved["vpa_4"]
    residuals = []
    for n in nodes:
        pr = problem(
            4.0,
            0.4,
            "body",
            transcription={
                "nodes": {"compression": n, "decompression": n},
                "substeps": 1,
                "integrator": integrator,
            },
        )
        sol = solve(pr, start=base.raw.iterate)
        assert sol.raw.converged
        residuals.append(sol.verification["periodicity_residual"])
    assert residuals[0] > residuals[1] > residuals[2]
    # rk4 is 4th order (2^4 = 16 per doubling); rk8 8th order (a doubling from 3 nodes: 2^8 = 256)
    assert residuals[0] / residuals[2] > min_ratio


def test_constraint_mode_converges_to_exact_gait(solved):
    base = solved["vpa_4"]
    ref = np.r_[base.raw.iterate.D[:2], base.raw.iterate.T]
    errors = []
    for n in (10, 20, 40):
        pr = problem(
            4.0,
            0.4,
            "body",
            vp={"mode": "constraint"},
            transcription={"nodes": {"compression": n, "decompression": n}, "substeps": 1},
        )
        exact = problem(
            4.0,
            0.4,
            "body",
            transcription={"nodes": {"compression": n, "decompression": n}, "substeps": 1},
        )
        sol, ref_n = solve(pr, start=base.raw.iterate), solve(exact, start=base.raw.iterate)
        assert sol.raw.converged and ref_n.raw.converged
        focus_error = sol.verification["vp_focus_residual"]
        gait = np.r_[sol.raw.iterate.D[:2], sol.raw.iterate.T]
        errors.append((focus_error, np.max(np.abs(gait - ref) / np.abs(ref))))
    focus, gait_err = zip(*errors)
    assert focus[0] > focus[1] > focus[2]
    assert gait_err[0] > gait_err[2] and gait_err[2] < 1e-3


def test_impossible_problem_fails_honestly(tmp_path, capsys):
    path = tmp_path / "impossible.yaml"
    path.write_text("gait: {speed: 10.0, duty_factor: {target: 0.95}}\nvp: {radius: 0.4}\n"
                    "solver: {max_iterations: 150}\n")
    assert main(["solve", str(path), "-o", str(tmp_path / "out")]) == 1
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "out" / "solution.json").read_text())
    assert data["status"] != "success"
    assert data["solver"]["largest_violations"], "violated constraints must be named"
    label = data["solver"]["largest_violations"][0]["constraint"]
    assert "node" in label or "(" in label
    assert data["status"] in out


def test_warm_start_from_file_needs_fewer_iterations(solved, tmp_path):
    write_solution(tmp_path / "vpa", solved["vpa_4"])
    pr = parse_problem({"gait": {"speed": 4.2, "duty_factor": {"target": 0.5}},
                        "vp": {"radius": 0.4, "frame": "body"},
                        "initial_guess": {"from": str(tmp_path / "vpa" / "solution.json")}})
    warm = solve(pr)
    cold = solve(
        pr.model_copy(update={"initial_guess": pr.initial_guess.model_copy(update={"from_": None})})
    )
    assert warm.success and cold.success
    assert warm.raw.iterations < cold.raw.iterations
    np.testing.assert_allclose(warm.raw.iterate.D, cold.raw.iterate.D, rtol=1e-6)


def test_corrupt_warm_start_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "solution.json"
    bad.write_text("{not json")
    path = tmp_path / "p.yaml"
    path.write_text(f"gait: {{speed: 4.0}}\ninitial_guess: {{from: {bad}}}\n")
    assert main(["solve", str(path), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "not a valid solution.json" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    "free",
    [
        ("damping", "touchdown_alpha", "vp_radius", "vp_beta", "leg_stiffness"),
        ("damping", "vp_radius"),
    ],
)
def test_layout_pack_unpack_round_trip(free):
    lay = Layout(n_stance=7, n_u=7, n_lam=3, n_peak=1, free_design=free)
    rng = np.random.default_rng(0)
    parts = dict(X=rng.normal(size=(7, 6)), T=rng.normal(size=3), D=rng.normal(size=5),
                 U=rng.normal(size=7), lam=rng.normal(size=3), peak=rng.normal(size=1))
    w = lay.pack(**parts)
    assert w.size == lay.size
    back = lay.unpack(w)
    fixed = rng.normal(size=5)
    back["D"] = lay.full_design(back["D"], fixed)
    free_mask = np.isin(
        ["damping", "touchdown_alpha", "vp_radius", "vp_beta", "leg_stiffness"], free
    )
    np.testing.assert_array_equal(back["D"], np.where(free_mask, parts["D"], fixed))
    for name, value in parts.items():
        if name != "D":
            np.testing.assert_array_equal(back[name], value)


def test_objective_names_match_registry():
    assert set(OBJECTIVE_REGISTRY) == set(OBJECTIVES)


def test_iterate_round_trips_through_file(solved, tmp_path):
    write_solution(tmp_path, solved["vpa_10"])
    it = iterate_from_file(tmp_path / "solution.json")
    ref = solved["vpa_10"].raw.iterate
    np.testing.assert_array_equal(it.X, ref.X)
    assert it.takeoff == ref.takeoff and it.nc == ref.nc


def test_freedom_lets_the_objective_improve(solved):
    """With a duty range instead of a target the optimiser has freedom: the objective can only
    improve on the zero-freedom gait, and the duty factor stays in its range."""
    base = solved["vpa_4"]
    pr = parse_problem({"gait": {"speed": 4.0, "duty_factor": {"min": 0.45, "max": 0.55}},
                        "vp": {"radius": 0.4}, "objective": [{"name": "positive_hip_work"}]})
    sol = solve(pr, start=base.raw.iterate)
    assert sol.success, sol.message
    assert 0.45 - 1e-8 <= sol.raw.duty_factor <= 0.55 + 1e-8
    assert sol.raw.objective < base.raw.objective


def test_least_squares_target_is_hit_when_free(solved):
    """With the duty factor free the touch-down angle is a design freedom (searched over its
    bounds, ``design_search``); the bounds are those around this gait (about 55 deg: with the
    default 20-85 deg, 10 of the 13 scan points have no gait and cost three infeasibility
    verdicts each, ~90 % of the test's time, without testing anything more)."""
    pr = parse_problem(
        {
            "gait": {"speed": 4.0, "duty_factor": None},
            "vp": {"radius": 0.4},
            "free": {
                "damping": {"min": 0, "max": 20000},
                "touchdown_angle_deg": {"min": 52.5, "max": 66.0},
            },
            "objective": [{"name": "target_least_squares", "targets": {"duty_factor": 0.47}}],
        }
    )
    sol = solve(pr, start=solved["vpa_4"].raw.iterate)
    assert sol.success, sol.message
    assert sol.raw.duty_factor == pytest.approx(0.47, abs=1e-4)
    assert sol.optimisation["parameters"] == ["touchdown_angle_deg"]
    assert sol.optimisation["check"]["passed"]
    assert 52.5 < sol.optimisation["local_optima"][0]["design"]["touchdown_angle_deg"] < 66.0


def test_relaxed_mode_reports_its_focus_residual(solved):
    pr = parse_problem(
        {"gait": {"speed": 4.0}, "vp": {"radius": 0.4, "mode": "relaxed", "tolerance": 0.02}}
    )
    sol = solve(pr, start=solved["vpa_4"].raw.iterate)
    assert sol.success, sol.message
    assert 0 < sol.verification["vp_focus_residual"] < 0.05


def test_neighbour_starts_get_an_iteration_budget_and_no_mpcc():
    """A start from a solved neighbour is tried with the fixed guards only, each within
    NEIGHBOUR_ITERATIONS; a solve cut off there says so (IPOPT alone: ``solver.square``)."""
    from dataclasses import replace

    from tslip_opt import solver as sv
    from tslip_opt.strategy import NEIGHBOUR_ITERATIONS
    pr = problem(8.0, 0.4, "body", solver={"square": "ipopt"})
    sol = solve(pr, start=replace(sv.default_iterate(pr), takeoff="apex"), thorough=False)
    names = [a[0] for a in sol.attempts]
    assert names[0] == "apex" and "mpcc" not in names
    assert all(a[3] <= NEIGHBOUR_ITERATIONS for a in sol.attempts)
    cut = [a for a in sol.attempts if a[3] == NEIGHBOUR_ITERATIONS]
    assert cut and all("warm-start budget" in a[1] for a in cut)
    # a start that uses up its budget is too far for any guard: the search ends there
    assert sol.attempts[-1] == cut[0] and not sol.success


def test_a_neighbour_start_on_a_square_nlp_tries_newton_with_each_guard_before_ipopt(solved):
    """From a neighbour whose guard is wrong here (the 4 m/s gait, said to take off at the apex),
    Newton's method with that guard fails and with the next guard finds the gait: no IPOPT
    verdict on the wrong guard is needed. The gait is the one IPOPT finds."""
    from dataclasses import replace

    gait = solved["vpa_4"].raw.iterate
    case = problem(4.5, 0.4, "body")
    sol = solve(case, start=replace(gait, takeoff="apex"), thorough=False)
    assert sol.success and sol.raw.method == "newton", sol.message
    assert [a[0] for a in sol.attempts] == ["apex (newton)", "leg_length (newton)"]
    assert sol.attempts[0][1].startswith("Newton's method failed")
    ref = solve(problem(4.5, 0.4, "body", solver={"square": "ipopt"}), start=gait, thorough=False)
    assert ref.raw.method == "ipopt" and abs(ref.raw.iterate.X - sol.raw.iterate.X).max() < 1e-9


def test_strategy_order_prefers_the_start_guard_then_the_hint():
    from dataclasses import replace

    from tslip_opt import solver as sv
    from tslip_opt.strategy import candidate_strategies
    pr = problem(4.0, 0.4, "body")
    guess = sv.default_iterate(pr)
    assert candidate_strategies(pr, guess) == ["leg_length", "grf", "apex", "mpcc"]
    assert candidate_strategies(pr, guess, prefer="grf") == ["grf", "leg_length", "apex", "mpcc"]
    assert candidate_strategies(pr, replace(guess, takeoff="apex"), False, "grf") == [
        "apex",
        "leg_length",
        "grf",
    ]


def test_square_problems_skip_the_hessian_with_the_same_result(solved):
    """Duty fixed, damping and touch-down angle free: the NLP is square, so from a neighbour the
    Newton steps are set by the constraint Jacobian alone and IPOPT's limited-memory mode gives
    the same gait."""
    from tslip_opt import solver as sv
    start = solved["vpa_4"].raw.iterate
    ipopt = {"square": "ipopt"}
    auto = problem(4.5, 0.4, "body", solver=ipopt)
    exact = problem(4.5, 0.4, "body", solver={**ipopt, "hessian": "exact"})
    fast, ref = (sv.solve_nlp(pr, start.takeoff, start, warm=True) for pr in (auto, exact))
    assert fast.hessian == "limited-memory" and ref.hessian == "exact"
    assert fast.converged and ref.converged and fast.iterations == ref.iterations
    assert abs(fast.iterate.X - ref.iterate.X).max() < 1e-9
    ranged = problem(4.5, 0.4, "body", gait={"duty_factor": {"min": 0.4, "max": 0.6}})
    # something to optimise
    assert sv.solve_nlp(ranged, start.takeoff, start, warm=True).hessian == "exact"
    assert sv.solve_nlp(auto, start.takeoff, start).hessian == "exact"  # not known to be close


def test_newton_on_a_square_nlp_from_a_neighbour_finds_ipopts_gait(solved):
    """A square NLP from a solved neighbour: Newton's method on the constraints lands on IPOPT's
    gait in a few steps, and it certifies; a problem with something left to optimise is not
    square; a root outside the bounds (the damping capped below the gait's) is refused."""
    from tslip_opt import solver as sv
    start = solved["vpa_4"].raw.iterate
    case = problem(4.5, 0.4, "body")
    newton = sv.solve_newton(case, start.takeoff, start)
    ipopt = sv.solve_nlp(case, start.takeoff, start, warm=True)
    assert (
        newton.method == "newton"
        and newton.converged
        and 1 <= newton.iterations <= sv.NEWTON_ITERATIONS
    )
    assert ipopt.method == "ipopt" and ipopt.converged
    assert (
        abs(newton.iterate.X - ipopt.iterate.X).max() < 1e-9
        and abs(newton.iterate.D - ipopt.iterate.D).max() < 1e-6
    )
    assert (
        abs(newton.objective - ipopt.objective) < 1e-9 and newton.iterate.takeoff == start.takeoff
    )
    assert certify(Solution(case, newton))[0].passed
    assert sv.square(case, "leg_length") and sv.square(case, "grf")
    assert not sv.square(
        problem(4.5, 0.4, "body", gait={"duty_factor": {"min": 0.4, "max": 0.6}}), "leg_length"
    )
    damping = start.D[dp.INTERNAL_NAMES.index("damping")]
    capped = problem(
        4.0,
        0.4,
        "body",
        model={"damping": 0.5 * damping},
        free={
            "damping": {"min": 0, "max": 0.9 * damping},
            "touchdown_angle_deg": {"min": 20, "max": 85},
        },
    )
    refused = sv.solve_newton(capped, start.takeoff, start)
    assert (
        not refused.converged
        and refused.ipopt_status == "Newton's method failed: the root lies outside the bounds"
    )


def test_newton_root_is_accepted_only_inside_the_bounds_and_while_the_residual_falls():
    """g(x) = x - 2 (one equality row): the root x = 2 counts inside [0, 3], not inside [0, 1];
    arctan from x0 = 3, where Newton's method overshoots further at every step, is given up."""
    from tslip_opt import solver as sv

    def line(x, p):
        return x - 2.0, np.eye(1)

    def arctan(x, p):
        return np.arctan(x), np.array([[1.0 / (1.0 + x[0] ** 2)]])

    zero = np.array([0.0])
    x, g, steps, failure = sv.newton_root(
        line, np.array([0.5]), None, (zero, np.array([3.0]), zero, zero), 1e-12
    )
    assert failure is None and x[0] == 2.0 and abs(g[0]) < 1e-12 and steps == 1
    outside = sv.newton_root(
        line, np.array([0.5]), None, (zero, np.array([1.0]), zero, zero), 1e-12
    )
    assert outside[3] == "the root lies outside the bounds"
    wide = (np.array([-1e9]), np.array([1e9]), zero, zero)
    assert sv.newton_root(arctan, np.array([3.0]), None, wide, 1e-12)[3].startswith(
        "the residual grew at step 1"
    )
    x, _, _, failure = sv.newton_root(arctan, np.array([0.5]), None, wide, 1e-12)
    assert failure is None and abs(x[0]) < 1e-12


def test_a_failure_with_a_design_value_at_its_bound_says_so():
    """The paper grid's VPB -0.6 m at 8 m/s needs more damping than 20 kN s/m^2: the message
    names the bound the damping ended on."""
    pr = problem(8.0, -0.6, "world", free={"damping": {"min": 0, "max": 20000},
                                           "touchdown_angle_deg": {"min": 20, "max": 85}})
    sol = solve(pr)
    assert not sol.success
    assert "hint: damping ended at its bound free.damping.max = 20000" in sol.message
    assert "duty factor" not in sol.message  # the bound is the culprit, not the duty factor


def test_start_violation_is_zero_at_a_gait_and_grows_away_from_it(solved):
    """How far a start is from being a gait of a problem (what the sweep compares its neighbours'
    gaits with the built-in guess by): nothing at a gait of that problem, its speed mismatch at
    another speed's gait (test_codegen: the same on a compiled library)."""
    from tslip_opt import solver as sv
    gait = solved["vpa_4"].raw.iterate
    assert sv.start_violation(solved["vpa_4"].problem, gait.takeoff, gait) < 1e-7
    faster = problem(6.0, 0.4, "body")
    far = sv.start_violation(faster, gait.takeoff, gait)
    assert 0.1 < far < 10  # mostly the average-speed row: a 2 m/s mismatch over one step
