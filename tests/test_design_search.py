"""Design optimisation over every take-off branch (issue 17): the reported optimum of a free VP
radius is no worse than any certified gait at a fixed radius, on any branch."""
import numpy as np
import pytest

from tslip_opt import design_search as ds
from tslip_opt.api import solve
from tslip_opt.spec import parse_problem

GRID_RADII = (-0.6, -0.4, -0.2, 0.0)  # the paper grid's world-frame radii


def design_problem(speed, objective, **solver):
    """``problems/optimal_vp.yaml``'s case: world-frame VP radius free in [-0.6, 0.6] m."""
    return parse_problem({
        "gait": {"speed": speed, "duty_factor": {"target": 0.5}},
        "vp": {"radius": -0.2, "frame": "world"},
        "free": {"damping": {"min": 0, "max": 20000}, "touchdown_angle_deg": {"min": 20, "max": 85},
                 "vp_radius": {"min": -0.6, "max": 0.6}},
        "objective": [{"name": objective}], "analysis": {"stability": False}, "solver": solver})


@pytest.fixture(scope="module")
def grid_gaits():
    """Certified gaits of the paper grid's world-frame cases at 8 and 10 m/s, each solved from
    the built-in guess with each take-off guard held: every branch a direct solve reaches."""
    out = {}
    for speed in (8.0, 10.0):
        for radius in GRID_RADII:
            for guard in ("leg_length", "grf", "apex"):
                problem = parse_problem(
                    {
                        "gait": {"speed": speed, "duty_factor": {"target": 0.5}},
                        "vp": {"radius": radius, "frame": "world"},
                        "analysis": {"stability": False},
                        "solver": {"takeoff": guard},
                    }
                )
                sol = solve(problem)
                if sol.success:
                    out[speed, radius, guard] = sol.analysis["objectives"]
    return out


@pytest.fixture(scope="module")
def optima():
    return {(speed, objective): solve(design_problem(speed, objective))
            for speed in (8.0, 10.0) for objective in ("positive_hip_work", "absolute_leg_work")}


@pytest.mark.parametrize("speed", [8.0, 10.0])
@pytest.mark.parametrize("objective", ["positive_hip_work", "absolute_leg_work"])
def test_optimum_is_no_worse_than_any_grid_gait(optima, grid_gaits, speed, objective):
    sol = optima[speed, objective]
    assert sol.success, sol.message
    best = sol.analysis["objectives"][objective]
    grid = {k: v[objective] for k, v in grid_gaits.items() if k[0] == speed}
    assert len(grid) >= 3  # the comparison has gaits to compare with
    for key, value in grid.items():
        assert best <= value * (1 + 1e-6), (key, value, best)
    record = sol.optimisation
    assert record["check"]["passed"] and record["best_value"] == pytest.approx(best, rel=1e-12)
    assert "local optima over" in sol.message and "branch" in sol.message


def test_better_optimum_on_the_branch_the_start_is_not_on(optima):
    """At 8 m/s the problem's own solve ends on the leg-length branch, where that branch meets
    the GRF branch; the better optimum is on the GRF branch."""
    sol = optima[8.0, "positive_hip_work"]
    record = sol.optimisation
    own = [o for o in record["local_optima"] if o["origin"] == "problem"]
    assert own and own[0]["takeoff_condition"] == "leg_length"
    assert sol.raw.iterate.takeoff == "grf" == record["local_optima"][0]["takeoff_condition"]
    assert record["local_optima"][0]["value"] < own[0]["value"] - 1e-3
    assert {o["takeoff_condition"] for o in record["local_optima"]} >= {"grf", "leg_length"}
    for entry in record["local_optima"] + record["scan"]:
        assert (
            set(entry["design"]) == {"vp_radius"}
            and -0.6 - 1e-9 <= entry["design"]["vp_radius"] <= 0.6 + 1e-9
        )


def test_solution_json_lists_the_search(optima, tmp_path):
    from tslip_opt.results import load
    from tslip_opt.solution import write_solution
    write_solution(tmp_path, optima[10.0, "absolute_leg_work"])
    record = load(tmp_path).data["optimisation"]
    assert record["parameters"] == ["vp_radius"]
    assert len(record["scan"]) >= 10 and record["local_optima"]
    values = [o["value"] for o in record["local_optima"]]
    assert values == sorted(values)


def test_square_problem_is_not_searched():
    """Damping and touch-down angle free with the duty factor held: nothing to optimise."""
    problem = parse_problem({"gait": {"speed": 4.0}, "vp": {"radius": 0.4}})
    assert ds.scanned_parameters(problem) == ()
    assert ds.scanned_parameters(design_problem(8.0, "positive_hip_work")) == ("vp_radius",)
    held = design_problem(8.0, "positive_hip_work", takeoff="grf")
    assert ds._guards(held) == ("grf",)


def test_latin_hypercube_scan_covers_each_stratum_once():
    problem = parse_problem({"gait": {"speed": 6.0}, "vp": {"radius": 0.2},
                             "free": {"vp_radius": {"min": -0.5, "max": 0.5},
                                      "leg_stiffness": {"min": 5000, "max": 15000}}})
    points = ds.scan_values(problem, ("vp_radius", "leg_stiffness"))
    assert len(points) == 13
    for name, (lo, hi) in {"vp_radius": (-0.5, 0.5), "leg_stiffness": (5000, 15000)}.items():
        strata = np.floor((np.array([p[name] for p in points]) - lo) / (hi - lo) * len(points))
        assert sorted(strata) == list(range(len(points)))
    steps = [
        np.hypot(
            (a["vp_radius"] - b["vp_radius"]) / 1.0, (a["leg_stiffness"] - b["leg_stiffness"]) / 1e4
        )
        for a, b in zip(points, points[1:])
    ]
    assert max(steps) < 1.0  # a chain of near neighbours, not the sampler's random order


class _Fake:
    """A stand-in for a certified solution (its take-off guard and design vector)."""

    def __init__(self, radius, guard):
        from types import SimpleNamespace
        D = np.array([2000.0, 1.0, radius, 0.0, 9000.0])
        self.raw = SimpleNamespace(iterate=SimpleNamespace(takeoff=guard, D=D))


def test_check_names_a_scan_gait_that_beats_the_optimum():
    scan = [ds.Candidate("scan", _Fake(r, "grf"), v) for r, v in ((0.0, 0.30), (0.2, 0.25))]
    optimum = [ds.Candidate("problem", _Fake(0.1, "leg_length"), 0.27)]
    record = ds._search_record(("vp_radius",), scan, optimum, 0.0)
    assert not record["check"]["passed"]
    assert record["check"]["better_scan_gaits"] == [
        {"value": 0.25, "design": {"vp_radius": 0.2}, "takeoff_condition": "grf"}]
    assert "CHECK FAILED" in record["summary"]
    fine = ds._search_record(("vp_radius",), scan[:1], optimum, 0.0)
    assert fine["check"]["passed"] and "2 take-off branches" in fine["summary"]


def test_branch_seeds_are_local_minima_per_branch():
    values = [(-0.4, "leg_length", 0.31), (-0.2, "leg_length", 0.23), (0.0, "grf", 0.226),
              (0.2, "grf", 0.224), (0.4, "grf", 0.225), (0.6, "grf", 0.221)]
    points = [ds.Candidate(f"scan point {i}", _Fake(r, g), v) for i, (r, g, v) in enumerate(values)]
    seeds = [c.origin for c in ds.branch_seeds(points)]
    # leg_length's end; grf's two minima, best first
    assert seeds == ["scan point 1", "scan point 5", "scan point 3"]


# --- the free-torque reference ------------------------------------------------------------------

def free_problem(speed, radius, frame, **solver):
    return parse_problem({"gait": {"speed": speed, "duty_factor": {"target": 0.5}},
                          "vp": {"radius": radius, "frame": frame, "mode": "free"},
                          "analysis": {"stability": False}, "solver": solver})


@pytest.mark.parametrize("radius, frame", [(0.4, "body"), (-0.4, "world")])
def test_free_torque_nlp_contains_the_vp_gait(radius, frame):
    """At zero correction the free torque is the VP torque: the VP gait satisfies every
    constraint of the free-torque NLP (the reference is a relaxation of the design)."""
    from tslip_opt import solver as sv
    from tslip_opt.simulate import CorrectedVPTorque, VPTorque, leg_state
    vp = solve(parse_problem({"gait": {"speed": 4.0}, "vp": {"radius": radius, "frame": frame},
                              "analysis": {"stability": False}}))
    assert vp.success
    it = vp.raw.iterate
    assert sv.start_violation(free_problem(4.0, radius, frame), it.takeoff, it) < 1e-8
    law = CorrectedVPTorque((0.0, 1.0), (0.0, 0.0), "bilinear", frame)
    p = dict(zip(__import__("tslip_opt.model", fromlist=["PARAM_NAMES"]).PARAM_NAMES, vp.params))
    X = it.X[3].tolist()
    assert law(0.1, X, p) == pytest.approx(VPTorque(frame)(0.1, X, p, leg_state(X, p)), rel=1e-14)


def test_free_torque_certifies_within_an_iteration_budget():
    sol = solve(free_problem(4.0, 0.4, "body", max_iterations=100))
    assert sol.success, sol.message
    assert sol.raw.iterations <= 100
    record = sol.optimisation
    assert record["check"]["passed"]
    assert record["value"] <= record["vp_gait"]["value"]
    assert record["value"] == pytest.approx(
        sol.analysis["objectives"]["positive_hip_work"], rel=1e-12
    )


def test_free_torque_bounds_every_vp_design_of_a_paper_grid_row():
    """The 4 m/s row of the paper grid (VPA body frame, VPB world frame): every free-torque gait
    is no worse than the VP gait it started from, so the best of them is at least as good as
    every VP design ("per cent of the optimum" never above 100)."""
    free, vp = [], []
    for radius in (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6):
        sol = solve(free_problem(4.0, radius, "world" if radius <= 0 else "body"))
        assert sol.success, (radius, sol.message)
        free.append(sol.optimisation["value"])
        if "vp_gait" in sol.optimisation:
            assert sol.optimisation["check"]["passed"], (radius, sol.message)
            vp.append(sol.optimisation["vp_gait"]["value"])
    assert len(vp) >= 6
    reference = min(free)
    assert all(100 * reference / v <= 100 for v in vp)

