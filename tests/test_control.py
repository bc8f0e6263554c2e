"""Closed-loop gaits: the ``control:`` section, open- and closed-loop multipliers from
event-aware sensitivities, gain design and perturbation recovery, and the pure-SLIP anchor
(a fixed angle of attack runs stably in a band of angles, Seyfarth et al. 2002)."""

import json
import shutil

import numpy as np
import pytest
from scipy.optimize import brentq

from tslip_opt import control as ct
from tslip_opt import perturb as pt
from tslip_opt import simulate as sim
from tslip_opt import stability as st
from tslip_opt.cli import main
from tslip_opt.errors import SpecError
from tslip_opt.spec import parse_problem
from tslip_opt.verify import torque_law

from .conftest import params, problem

ZERO = {"k_speed": 0.0, "k_height": 0.0, "k_trunk": 0.0}


@pytest.mark.parametrize(
    "control, key, says",
    [
        ({"k_speed": "fast"}, "control.k_speed", "a number, `free`, or design bounds"),
        ({"k_sped": 1.0}, "control.k_sped", "did you mean `k_speed`"),
        ({"k_height": {"min": 2.0, "max": 1.0}}, "control.k_height", "must be below"),
        ({"k_trunk": True}, "control.k_trunk", "a number"),
        ("off", "control", "`none` or a mapping of gains"),
    ],
)
def test_bad_control_input_is_one_line_naming_the_key(control, key, says):
    with pytest.raises(SpecError) as err:
        parse_problem({"gait": {"speed": 4.0}, "control": control})
    message = str(err.value)
    assert "\n" not in message and f"`{key}`" in message and says in message


def test_control_none_is_the_open_loop_and_keeps_the_digest():
    base = parse_problem({"gait": {"speed": 4.0}})
    assert parse_problem({"gait": {"speed": 4.0}, "control": "none"}).digest() == base.digest()
    closed = parse_problem({"gait": {"speed": 4.0}, "control": {"k_speed": -5, "k_trunk": "free"}})
    assert closed.digest() != base.digest()
    assert closed.control.free_gains == {"k_trunk": (-4.0, 4.0)}


@pytest.fixture(scope="module")
def vpa(tmp_path_factory):
    """VPA +0.4 m at 4 m/s (unstable open loop) with a zero-gain law, solved and written."""
    from tslip_opt.api import solve
    from tslip_opt.solution import write_solution

    sol = solve(problem(4.0, 0.4, "body", control=ZERO))
    assert sol.success, sol.message
    directory = tmp_path_factory.mktemp("vpa") / "gait"
    write_solution(directory, sol)
    return sol, directory


def _sorted(multipliers):
    return np.array(sorted((complex(*m) for m in multipliers), key=lambda z: (z.real, z.imag)))


def test_zero_gains_closed_loop_multipliers_equal_open_loop(vpa):
    stab = vpa[0].stability
    open_loop, closed = stab, stab["closed_loop"]  # exact VP: the top level is the open loop
    assert "open_loop" not in stab  # written once
    assert closed["gains"] == ZERO and closed["fd_difference"] < 1e-6
    assert np.allclose(
        _sorted(closed["multipliers"]), _sorted(open_loop["multipliers"]), atol=1e-12
    )
    # the apex map is conjugate to the touch-down map: the same multipliers
    touchdown = st.touchdown_fd(vpa[0], torque_law(vpa[0]), check=False)
    assert np.allclose(
        _sorted(open_loop["multipliers"]), _sorted(touchdown["multipliers"]), atol=1e-6
    )
    assert open_loop["spectral_radius"] > 1 and open_loop["verdict"] == "unstable"


def test_event_aware_sensitivities_match_finite_differences_of_the_closed_loop(vpa):
    sol = vpa[0]
    gait = ct.gait_of(sol.params, sol.touchdown_state, torque_law(sol))
    A, b, what = st.apex_jacobians(sol, gait)
    assert what["method"] == "CasADi sensitivities (event-aware)"
    A_fd, b_fd = st.apex_jacobian_fd(gait)
    assert np.max(np.abs(A - A_fd)) < 1e-6 and np.max(np.abs(b - b_fd)) < 1e-6
    gains = {"k_speed": -6.0, "k_height": 10.0, "k_trunk": 0.3}
    record = st.closed_loop(sol.problem, gait, A, b, gains)  # A + b K^T vs simulated closed loop
    assert record["fd_difference"] < 1e-6
    open_radius = st.floquet(A, 0)["spectral_radius"]
    assert abs(record["spectral_radius"] - open_radius) > 0.1  # the gains moved the multipliers


FREE = {"k_speed": "free", "k_height": "free", "k_trunk": "free"}


@pytest.fixture(scope="module")
def vpb(tmp_path_factory):
    """VPB -0.4 m at 6 m/s (world frame) with every gain free (designed by the solve)."""
    from tslip_opt.api import solve
    from tslip_opt.solution import write_solution

    sol = solve(problem(6.0, -0.4, "world", control=FREE))
    assert sol.success, sol.message
    directory = tmp_path_factory.mktemp("vpb") / "gait"
    write_solution(directory, sol)
    return sol, directory


def test_world_frame_vp_keeps_its_conserved_multiplier_under_designed_feedback(vpb):
    sol = vpb[0]
    closed = sol.stability["closed_loop"]
    assert closed["designed"] == list(FREE)
    ((re, im),) = closed["excluded_neutral"]
    assert abs(re - 1) < 1e-6 and abs(im) < 1e-6
    assert closed["spectral_radius"] < 1 < sol.stability["spectral_radius"]
    assert closed["verdict"].startswith("stable up to the conserved quantities")
    assert "cannot be asymptotically stable" in closed["verdict"]


@pytest.fixture(scope="module")
def stabilized(vpa, tmp_path_factory):
    """The VPA gait's directory after ``tslip-opt stabilize``."""
    directory = tmp_path_factory.mktemp("stabilized") / "gait"
    shutil.copytree(vpa[1], directory)
    assert main(["stabilize", str(directory)]) == 0
    return directory


def test_designed_gains_recover_a_1cm_step_down_the_open_loop_does_not(stabilized):
    directory = stabilized
    data = json.loads((directory / "solution.json").read_text())
    gains = data["stability"]["closed_loop"]["gains"]
    assert data["problem"]["control"] == gains
    assert data["stability"]["closed_loop"]["spectral_radius"] < 1
    assert data["stability"]["open_loop"]["spectral_radius"] > 1
    assert main(["perturb", str(directory), "--ground-step", "-0.01", "--steps", "25"]) == 0
    out = json.loads((directory / "perturb.json").read_text())
    assert out["closed_loop"]["recovered"] and out["closed_loop"]["fell"] is None
    assert out["closed_loop"]["deviation"][-1] < 1e-4 < out["closed_loop"]["deviation"][0]
    assert not out["open_loop"]["recovered"]


def test_deviation_decays_at_the_closed_loop_spectral_radius(vpa):
    """A real dominant multiplier well apart from the rest (checked first), a tiny step down:
    successive deviations shrink by the spectral radius once the faster modes have died out."""
    sol = vpa[0]
    gait = ct.gait_of(sol.params, sol.touchdown_state, torque_law(sol))
    A, b, _ = st.apex_jacobians(sol, gait)
    gains = {"k_speed": -6.75, "k_height": 6.73, "k_trunk": 0.229}
    K = ct.gains_internal(**gains)
    mult = sorted(np.linalg.eigvals(A + np.outer(b, K)), key=abs)
    rho = abs(mult[-1])
    assert abs(mult[-1].imag) < 1e-9 and abs(mult[-2]) < 0.6 * rho < 0.95
    law = gait.law(K)
    run = pt.run(gait, law, pt.Perturbation("ground_step", -1e-5), 30, pt.torque_limit(gait))
    dev = np.array(run["deviation"])
    assert run["fell"] is None and dev[-1] < dev[0] * 0.5
    ratios = dev[13:] / dev[12:-1]  # after the transients of the faster modes
    fitted = np.exp(np.mean(np.log(ratios)))
    assert abs(fitted / rho - 1) < 0.01, (fitted, rho)


def _slip_apex_map(deg, energy):
    """Apex height -> next apex height of the pure SLIP (80 kg, 20 kN/m, l0 = 1 m) at a fixed
    angle of attack ``deg`` (paper convention) and system energy ``energy`` (J)."""
    P = params(hip_to_com=0.0, damping=0.0, radius=0.0, frame="world", leg_stiffness=20000.0)
    gait = ct.Gait(P, None, sim.VPTorque("world"), None, 0.0, None)
    alpha, m, g = np.pi - np.deg2rad(deg), 80.0, 9.81

    def f(y):
        vx = np.sqrt(2 * (energy / m - g * y))
        return ct.apex_map(np.array([y, np.pi / 2, vx, 0.0]), alpha, gait)[0]

    return f


def _slip_fixed_point(deg, energy):
    """(apex height, multiplier) of the pure SLIP's fixed point, or None without one."""
    f = _slip_apex_map(deg, energy)
    ys = np.linspace(np.sin(np.deg2rad(deg)) + 1e-3, 1.2, 10)
    gaps = [f(y) - y for y in ys]
    for i in range(len(ys) - 1):
        if gaps[i] * gaps[i + 1] < 0:
            y = brentq(lambda y: f(y) - y, ys[i], ys[i + 1], xtol=1e-12)
            return y, (f(y + 1e-6) - f(y - 1e-6)) / 2e-6
    return None


def test_pure_slip_runs_stably_at_a_fixed_angle_of_attack_in_a_band():
    """Seyfarth et al. 2002 (J. Biomech. 35): with 20 kN/m, 80 kg, l0 = 1 m at 5 m/s from a 1 m
    apex, a fixed angle of attack gives stable running in a narrow band of angles, bounded below
    by the loss of the fixed point (multiplier -> 1) and above by period doubling (-> -1); here
    the band holds 67 and 68 deg."""
    energy = 80 * 9.81 * 1.0 + 80 * 5.0**2 / 2
    found = {deg: _slip_fixed_point(deg, energy) for deg in (65.0, 66.0, 67.0, 68.0, 69.0, 70.0)}
    stable = [deg for deg, fp in found.items() if fp is not None and abs(fp[1]) < 1]
    assert stable == [67.0, 68.0]
    assert found[65.0] is None and found[70.0] is None  # no gait: the runner stumbles or falls
    assert 0 < found[67.0][1] < 1 and found[69.0][1] < -1  # fold below, period doubling above
    # the return map itself: a perturbed apex converges inside the band, diverges above it
    for deg, converges in ((67.5, True), (69.0, False)):
        y_star = _slip_fixed_point(deg, energy)[0]
        f, y = _slip_apex_map(deg, energy), y_star + 1e-3
        try:
            for _ in range(12):
                y = f(y)
        except RuntimeError:  # fell: the foot can no longer reach the ground
            y = np.inf
        assert (abs(y - y_star) < 1e-4) == converges


def test_cli_perturb_and_stabilize_refuse_bad_input(vpa, tmp_path, capsys):
    assert main(["perturb", str(vpa[1]), "--push", "0.1", "--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err
    assert main(["stabilize", str(tmp_path)]) == 2  # no solution.json there


def test_recovery_figure_and_largest_step_survived(stabilized, tmp_path):
    from tslip_opt.figures import Figures
    from tslip_opt.ranking import compare
    from tslip_opt.report import recovery_figure

    out = pt.perturb(stabilized, "ground_step", -0.01, steps=12, write=False)
    figs = Figures(tmp_path / "r.html")
    figs.add("recovery", "recovery", recovery_figure(out))
    assert (tmp_path / "r_files" / "recovery.png").is_file()
    assert len(figs.items[0]["series"]) == 3  # open loop, closed loop, the threshold

    rob = pt.robustness(stabilized, steps=15)
    closed, open_loop = rob["closed_loop"], rob["open_loop"]
    assert closed["step_down_m"] >= 0.01 and closed["step_up_m"] > 0  # the 1 cm step above
    assert open_loop == {"step_down_m": 0.0, "step_up_m": 0.0}  # unstable: never comes back
    table = compare([stabilized], "closed_loop.step_down_m", maximize=True)
    assert table["column"] == "stability.robustness.closed_loop.step_down_m"


def test_one_gain_set_for_a_sweep_is_the_minimax(vpa, vpb, stabilized, tmp_path):
    """``stabilize`` of a sweep directory: one gain set for both gaits, each closed loop no
    better than with its own designed gains, the worst one reported."""
    sweep = tmp_path / "sweep"
    for case_id, source in (("vpa", vpa[1]), ("vpb", vpb[1])):
        shutil.copytree(source, sweep / "cases" / case_id)
    cases = [
        {"case_id": "vpa", "status": "success"},
        {"case_id": "vpb", "status": "success"},
        {"case_id": "failed", "status": "no_convergence"},
    ]
    (sweep / "summary.json").write_text(json.dumps({"cases": cases}))
    assert main(["stabilize", str(sweep)]) == 0
    out = json.loads((sweep / "stabilize.json").read_text())
    assert out["certified"] == 2 and out["stable_closed_loop"] == 2 and out["stable_open_loop"] == 0
    radius = {row["case_id"]: row["closed_loop_spectral_radius"] for row in out["cases"]}
    assert out["worst_closed_loop_spectral_radius"] == max(radius.values()) < 1
    own = {
        "vpa": json.loads((stabilized / "solution.json").read_text())["stability"],
        "vpb": vpb[0].stability,
    }
    for case_id, stab in own.items():
        assert radius[case_id] >= stab["closed_loop"]["spectral_radius"] - 1e-6


def test_free_gains_never_designed_are_refused(vpa, tmp_path):
    directory = tmp_path / "gait"
    shutil.copytree(vpa[1], directory)
    data = json.loads((directory / "solution.json").read_text())
    data["problem"]["control"]["k_speed"] = "free"
    del data["stability"]["closed_loop"]
    (directory / "solution.json").write_text(json.dumps(data))
    assert main(["perturb", str(directory), "--push", "0.1"]) == 1


def test_sweep_stability_map_shows_open_and_closed_loop_side_by_side():
    from pathlib import Path

    from tslip_opt.results import SweepResult
    from tslip_opt.sweep_figures import stability_map_figure

    rows = [
        {
            "case_id": f"v{v}_r{r}",
            "status": "success",
            "gait.speed": v,
            "vp.radius": r,
            "stability.spectral_radius": 1.5 + r,
            "stability.closed_loop.spectral_radius": 0.5,
        }
        for v in (4.0, 6.0)
        for r in (-0.2, 0.2)
    ]
    view = SweepResult(Path("."), tuple(rows))
    titles = [ax.get_title() for ax in stability_map_figure(view).axes]
    assert sum("open loop" in t for t in titles) == 1
    assert sum("closed loop" in t for t in titles) == 1
    open_only = [{k: v for k, v in row.items() if "closed_loop" not in k} for row in rows]
    titles = [
        ax.get_title() for ax in stability_map_figure(SweepResult(Path("."), tuple(open_only))).axes
    ]
    assert not any("closed loop" in t for t in titles)


@pytest.mark.parametrize("kind, size", [("trunk_kick", 0.05), ("push", 0.02)])
def test_world_frame_gait_settles_at_the_speed_its_conserved_quantity_sets(vpb, kind, size):
    """J omega + m r_VP vx is conserved and the pitch rate averages to zero over a periodic
    gait, so its mean speed is that quantity / (m r_VP): the closed loop settles on a
    neighbouring gait, faster by J dw / (m r_VP) after a trunk kick and by the push itself."""
    out = pt.perturb(vpb[1], kind, size, steps=30, write=False)["closed_loop"]
    assert out["fell"] is None and out["settled"] and not out["recovered"]
    J, m, r = 10.0, 80.0, -0.4
    dw = -size  # the internal pitch rate runs opposite to the trunk angle
    shift = J * dw / (m * r) if kind == "trunk_kick" else size
    assert out["speed_mps"][-1] == pytest.approx(6.0 + shift, abs=1e-6)


def test_shipped_closed_loop_problem_frees_every_gain():
    from tslip_opt.spec import load_problem

    from .conftest import ROOT

    pr = load_problem(ROOT / "problems" / "ostrich_vpa_closed_loop.yaml")
    assert set(pr.control.free_gains) == set(ct.GAIN_NAMES)
    assert (
        pr.replace({"control": "none"}).digest()
        == load_problem(ROOT / "problems" / "ostrich_vpa.yaml").digest()
    )  # the same gait problem otherwise


def test_largest_steps_of_a_sweep_and_their_figure(stabilized, vpb, tmp_path, monkeypatch):
    from tslip_opt.figures import Figures
    from tslip_opt.ranking import compare
    from tslip_opt.sweep_figures import robustness_figure

    monkeypatch.setattr(pt, "SCAN_STEPS_M", (0.005, 0.02))  # a coarse scan: the plumbing
    monkeypatch.setattr(pt, "BISECTIONS", 1)
    sweep = tmp_path / "sweep"
    cases = []
    for case_id, source, speed, radius in (
        ("vpa", stabilized, 4.0, 0.4),
        ("vpb", vpb[1], 6.0, -0.4),
    ):
        shutil.copytree(source, sweep / "cases" / case_id)
        cases.append(
            {"case_id": case_id, "status": "success", "gait.speed": speed, "vp.radius": radius}
        )
    (sweep / "summary.json").write_text(json.dumps({"cases": cases}))
    assert main(["perturb", str(sweep), "--largest-step", "--steps", "15"]) == 0
    out = json.loads((sweep / "robustness.json").read_text())
    rows = {row["case_id"]: row for row in out["cases"]}
    assert (
        rows["vpa"]["closed_loop.step_down_m"] >= 0.005
        and rows["vpa"]["open_loop.step_down_m"] == 0
    )
    case = json.loads((sweep / "cases" / "vpb" / "solution.json").read_text())
    assert (
        case["stability"]["robustness"]["closed_loop"]["step_down_m"]
        == rows["vpb"]["closed_loop.step_down_m"]
    )
    table = compare([sweep], "closed_loop.step_down_m", maximize=True)  # a compare column
    assert table["column"] == "stability.robustness.closed_loop.step_down_m"
    ranked = [r["case_id"] for group in table["groups"].values() for r in group]
    assert sorted(ranked) == ["vpa", "vpb"]
    fig = robustness_figure(out)
    top = max(
        100 * row[f"closed_loop.{k}"] for row in rows.values() for k in ("step_down_m", "step_up_m")
    )
    assert fig.axes[0].get_ylim()[0] == 0 and fig.axes[0].get_ylim()[1] >= top  # nothing cut off
    figs = Figures(tmp_path / "r.html")
    figs.add("robustness", "robustness", fig)
    assert (tmp_path / "r_files" / "robustness.png").is_file()


def test_recovery_motion_is_continuous_in_one_world_frame_and_animates(stabilized, tmp_path):
    from PIL import Image

    from tslip_opt.animation import recovery_animation

    directory = tmp_path / "gait"
    shutil.copytree(stabilized, directory)
    pt.perturb(directory, "ground_step", -0.01, steps=6)
    with np.load(directory / "perturb.npz") as f:
        com, foot = f["closed_loop_com"], f["closed_loop_foot"]
        assert float(f["ground_dy"]) == -0.01
    assert len(com) == 6 * (pt.STANCE_SAMPLES + 16)
    # forward, without jumps between the steps' frames (each touch-down is sampled at the end
    # of one step and the start of the next: the same x up to the frame shift's rounding)
    assert np.all(np.diff(com[:, 0]) >= -1e-12)
    assert np.max(np.hypot(*np.diff(com, axis=0).T)) < 0.15
    stance = ~np.isnan(foot[:, 0])
    assert stance.sum() == 6 * pt.STANCE_SAMPLES
    # the leg at touch-down of the second step reaches from the new ground to the hip
    assert foot[stance][pt.STANCE_SAMPLES, 1] == pytest.approx(-0.01)
    recovery_animation(directory / "perturb.npz", tmp_path / "r.gif", frames=12)
    assert Image.open(tmp_path / "r.gif").n_frames == 12
