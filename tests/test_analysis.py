"""Work, energy and metrics: balance, consistency, independent recomputation, analytic cases."""
import json
from pathlib import Path

import numpy as np
import pytest

from tslip_opt import simulate as sim
from tslip_opt.analysis import (
    analyze,
    grf_profile_metrics,
    split_integrals,
    targets_of,
    work_breakdown,
)
from tslip_opt.cli import main
from tslip_opt.model import PARAM_INDEX, touchdown_position
from tslip_opt.results import load
from tslip_opt.solution import ANALYSIS_KEYS, write_solution
from tslip_opt.verify import certify, torque_law

from .conftest import PAPER_CASES, params

ELEMENTS = ("spring", "damper", "leg", "hip")


@pytest.mark.parametrize("name", PAPER_CASES)
def test_energy_balance_and_part_sums(solved, name):
    work = solved[name].analysis["work"]
    assert abs(work["balance_residual"]) <= 1e-6 * work["hip"]["positive"]
    for element in ELEMENTS:
        w = work[element]
        assert w["positive"] >= 0 >= w["negative"]
        assert w["positive"] + w["negative"] == pytest.approx(w["net"], rel=1e-12, abs=1e-12)
    assert work["damper"]["positive"] <= 1e-9  # a damper never gives energy back
    assert work["leg"]["net"] == pytest.approx(
        work["spring"]["net"] + work["damper"]["net"], rel=1e-9
    )
    # the spring's net work is minus the energy still stored at take-off, lost with the massless leg
    assert work["spring"]["net"] == pytest.approx(-work["spring_energy_lost_at_takeoff"], abs=1e-6)


@pytest.mark.parametrize("name", PAPER_CASES)
def test_hip_positive_work_matches_independent_integral(solved, name):
    """Hip power from finite differences of the leg angle, integrated by a fine trapezoid rule."""
    sol = solved[name]
    _, step = certify(sol)
    law = torque_law(sol)
    p = step.params
    t = np.linspace(0, step.t_takeoff, 200001)
    X = step.state(t)
    hip = X[:, :2] - p["hip_to_com"] * np.column_stack([np.cos(X[:, 2]), np.sin(X[:, 2])])
    leg_angle = np.unwrap(np.arctan2(hip[:, 1], hip[:, 0]))
    power = law(t, X.T, p) * (np.gradient(leg_angle, t) - X[:, 5])
    positive = np.trapezoid(np.maximum(power, 0), t)
    negative = np.trapezoid(np.minimum(power, 0), t)
    work = sol.analysis["work"]["hip"]
    assert work["positive"] == pytest.approx(positive, rel=1e-5)
    assert work["negative"] == pytest.approx(negative, rel=1e-4, abs=1e-3 * work["positive"])


@pytest.mark.parametrize("name", PAPER_CASES)
def test_cost_of_transport_ordering(solved, name):
    cot = solved[name].analysis["cost_of_transport"]
    assert cot["absolute"] >= cot["positive"] >= cot["net"] > 0


def _conservative_step(td_deg, vx, vy, omega):
    P = params(damping=0.0)
    P[PARAM_INDEX["touchdown_alpha"]] = np.pi - np.deg2rad(td_deg)
    pitch = P[PARAM_INDEX["pitch_nominal"]]
    X0 = np.r_[np.asarray(touchdown_position(pitch, P)).ravel(), pitch, vx, vy, omega]
    return sim.simulate_step(X0, P, sim.zero_torque()), P


def test_conservative_stance_spring_work():
    # take-off at rest length: the spring gives back all it stored
    step, _ = _conservative_step(60.0, 4.0, -1.2, 0.0)
    assert step.takeoff_condition in ("leg_length", "grf") and "leg_length" in step.takeoff_active
    work = work_breakdown(step, sim.zero_torque())
    assert work["spring"]["net"] == pytest.approx(0, abs=1e-7 * work["spring"]["positive"])
    assert work["hip"]["net"] == 0 and work["damper"]["net"] == 0
    # take-off at the CoM apex with the leg still compressed: the stored energy is lost
    step, P = _conservative_step(64.35494356031457, 1.5583161224314392, -0.3412163686513816,
                                 -0.3632034545233549)
    assert step.takeoff_condition == "apex"
    work = work_breakdown(step, sim.zero_torque())
    p = step.params
    l_to = sim.leg_state(step.state(step.t_takeoff)[0], p)[2]
    lost = p["leg_stiffness"] * (p["leg_rest_length"] - l_to) ** 2 / 2
    assert lost > 1.0
    assert work["spring_energy_lost_at_takeoff"] == pytest.approx(lost, rel=1e-12)
    assert work["spring"]["net"] == pytest.approx(-lost, rel=1e-6)


def test_split_integrals_of_analytic_functions():
    """Positive and negative parts with roots inside scan cells and on a break."""
    def fn(t):
        return np.array([np.sin(t), np.cos(3 * t) + 0.5, t - 1.0])

    parts = split_integrals(fn, [0.0, np.pi, 2 * np.pi])
    assert parts[0] == pytest.approx([2.0, -2.0], abs=1e-12)
    # cos(3t) + 1/2 < 0 on three intervals of length 2 pi / 9 in [0, 2 pi]
    r = np.arccos(-0.5) / 3
    roots = np.sort(
        np.r_[
            [r + 2 * np.pi * k / 3 for k in range(3)],
            [2 * np.pi / 3 * (k + 1) - r for k in range(3)],
        ]
    )
    edges = np.r_[0.0, roots, 2 * np.pi]
    exact = [
        np.sin(3 * b) / 3 + b / 2 - np.sin(3 * a) / 3 - a / 2 for a, b in zip(edges[:-1], edges[1:])
    ]
    assert parts[1] == pytest.approx([sum(exact[0::2]), sum(exact[1::2])], abs=1e-12)
    assert parts[2] == pytest.approx([(2 * np.pi - 1) ** 2 / 2, -0.5], abs=1e-12)


def test_grf_phase_and_skew_on_a_synthetic_profile():
    T = 0.2
    t = np.linspace(0, T, 2001)
    fy = 1000 * (t / T) ** 2 * (1 - t / T) ** 3  # peak at 2/5 of the stance: left-skewed
    fx = -300 * np.sin(2 * np.pi * t / T)  # braking first, peak braking at 1/4
    m = grf_profile_metrics(t, fx, fy, T, body_weight=100.0)
    peak = 1000 * 0.4**2 * 0.6**3
    assert m["peak_vertical_grf_phase"] == pytest.approx(0.4, abs=1e-4)
    assert m["peak_vertical_grf_bw"] == pytest.approx(peak / 100, rel=1e-6)
    assert m["vertical_grf_skew"] == "left"
    assert m["peak_braking_grf_bw"] == pytest.approx(-3.0, rel=1e-6)
    assert m["braking_impulse_Ns"] == pytest.approx(-300 * T / np.pi, rel=1e-5)
    assert m["propulsive_impulse_Ns"] == pytest.approx(300 * T / np.pi, rel=1e-5)
    mirrored = grf_profile_metrics(t, -fx[::-1], fy[::-1], T, body_weight=100.0)
    assert mirrored["vertical_grf_skew"] == "right"
    assert mirrored["peak_vertical_grf_phase"] == pytest.approx(0.6, abs=1e-4)


def test_paper_qualitative_pitch_directions(solved):
    assert solved["vpa_4"].analysis["metrics"]["pitch_direction_stance"] == "up"
    assert solved["vpb_6"].analysis["metrics"]["pitch_direction_stance"] == "down"
    assert solved["vpa_4"].analysis["metrics"]["vp_region"] == "VPA"
    assert solved["vpb_6"].analysis["metrics"]["vp_region"] in ("VPB", "VPBL")


def test_show_and_python_api(solved, tmp_path, capsys):
    write_solution(tmp_path, solved["vpa_10"])
    saved = load(tmp_path)
    assert saved.status == "success"
    assert set(saved.work) >= {"spring", "damper", "leg", "hip", "balance_residual"}
    assert saved.metrics["duty_factor"] == pytest.approx(0.5, abs=1e-6)
    assert saved.trajectory["state"].shape[1] == 6
    assert main(["show", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Work per step" in out and "Gait metrics" in out
    assert main(["show", str(tmp_path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["metrics"]["takeoff_condition"] == data["takeoff_condition"]


def test_analysis_is_reproducible_from_the_solution(solved):
    sol = solved["vpb_6"]
    _, step = certify(sol)
    again = analyze(step, torque_law(sol), "world")
    assert again["work"]["hip"]["net"] == pytest.approx(
        sol.analysis["work"]["hip"]["net"], rel=1e-12
    )


#: solution.json (and for ostrich_vpa a thinned trajectory.npz) of six problems, each solved,
#: certified, analysed and written by the code before the analysis shared its samples and the
#: writer used json's C encoder (commit ec51b22, TSLIP_OPT_COMPILE=never):
#: ostrich VPA (body frame) and VPB (world frame), the linear damper, the pure SLIP (no hip
#: torque), a free-torque gait (VP torque plus a profile) and a target_least_squares objective
#: (the mean trunk angle's integral)
PREVIOUS = Path(__file__).parent / "data" / "previous_writer"
#: values changed on purpose since those files were written: a net trunk rotation of ~1e-13 deg
#: (the VP at the CoM) is no pitching, where the previous code called it "down"
CHANGED_SINCE = {"slip": {("metrics", "pitch_direction_stance"): "none"}}


def _same_numbers(new, old, path=""):
    """``new`` (a fresh analysis) equals ``old`` (read from a file: NaN as null) but for the
    round-off of the re-simulation (the traced stance step that came later moves the steps by
    ~1e-14, the analysis' values by up to ~5e-12 in their SI units: J, N, m, deg); a change of
    the analysis' sampling moves them by far more (its energies' sample count: ~1e-4 J)."""
    if isinstance(old, dict):
        assert new.keys() == old.keys(), path
        for key in old:
            _same_numbers(new[key], old[key], f"{path}.{key}")
    elif isinstance(new, float) and (old is None or isinstance(old, (int, float))):
        assert (old is None and not np.isfinite(new)) or new == pytest.approx(
            old, rel=1e-10, abs=1e-9
        ), path
    else:
        assert new == old, path


@pytest.mark.parametrize("name", sorted(p.name for p in PREVIOUS.iterdir()))
def test_analysis_equals_the_previous_implementations(name):
    """Re-simulated from its file, each gait's analysis is what the previous code wrote for it:
    one evaluation shared by the energies, the torque and pitch integrals and the scans done for
    every phase at once change the cost, not the numbers."""
    saved = load(PREVIOUS / name)
    cert, step = certify(saved)
    assert cert.passed
    fresh = analyze(step, torque_law(saved), saved.problem.vp.frame, targets_of(saved.problem))
    assert fresh.keys() == set(ANALYSIS_KEYS)
    expected = {key: dict(saved.data[key]) for key in ANALYSIS_KEYS}
    for (section, field), value in CHANGED_SINCE.get(name, {}).items():
        expected[section][field] = value
    for key in ANALYSIS_KEYS:
        _same_numbers(fresh[key], expected[key], key)


def test_split_integrals_skips_empty_phases():
    """A phase of zero length adds nothing; no phase at all is zero for every row."""
    def fn(t):
        return np.array([np.sin(t), 1.0 + 0 * t])

    parts = split_integrals(fn, [0.0, np.pi, np.pi, 2 * np.pi])
    assert parts == pytest.approx(np.array([[2.0, -2.0], [2 * np.pi, 0.0]]), abs=1e-12)
    assert np.array_equal(split_integrals(fn, [1.0, 1.0]), np.zeros((2, 2)))


def test_even_grid_is_the_sorted_union_of_grid_and_points():
    """As ``np.unique`` of the even grid and the points: points inside, outside, repeated, on
    grid points and on the ends."""
    from tslip_opt.analysis import even_grid

    rng = np.random.default_rng(7)
    for _ in range(300):
        end, n = rng.uniform(0.1, 2.0), int(rng.integers(2, 40))
        grid = np.linspace(0, end, n)
        points = [*rng.choice(grid, 2), *rng.uniform(-0.1, end + 0.1, 3), 0.0, end]
        points = points[: int(rng.integers(0, len(points) + 1))] * int(rng.integers(1, 3))
        assert np.array_equal(even_grid(end, n, points), np.unique(np.r_[grid, points]))
