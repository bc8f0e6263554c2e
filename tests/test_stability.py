"""Orbital stability: neutral multipliers of a conservative SLIP, sensitivities vs finite
differences."""
import numpy as np
import pytest

from tslip_opt import simulate as sim
from tslip_opt.stability import SECTION, floquet, jacobian_fd

from .conftest import params, symmetric_slip_touchdown


def test_pure_conservative_slip_has_neutral_multipliers():
    """r_HC = 0, no damping, no torque: energy is conserved (one multiplier 1) and the pitch is
    decoupled (a Jordan block at 1), so three multipliers are 1."""
    P = params(hip_to_com=0.0, damping=0.0, radius=0.0, frame="world")
    law = sim.VPTorque("world")
    X_td, _ = symmetric_slip_touchdown(P, law)
    jac, change = jacobian_fd(X_td[list(SECTION)], P, law, rel_step=1e-5)
    assert change < 1e-4
    mult = np.linalg.eigvals(jac)
    near_one = np.sort(np.abs(mult - 1))
    assert near_one[2] < 1e-3, mult  # energy, pitch, pitch rate
    assert floquet(jac, 3)["spectral_radius"] < 10


@pytest.mark.parametrize("name", ["vpa_4", "vpb_6"])
def test_sensitivities_agree_with_finite_differences(solved, name):
    """The exact mode's event-aware sensitivities (all ``stability`` computes) against central
    differences of the reference simulator, at touch-down and on the apex section."""
    from tslip_opt.stability import check_sensitivities
    from tslip_opt.verify import torque_law

    sol = solved[name]
    st = sol.stability
    assert st["method"] == "CasADi sensitivities (event-aware)"
    check = check_sensitivities(sol, torque_law(sol))
    assert check["touchdown_difference"] < 1e-6 and check["apex_difference"] < 1e-6
    assert abs(check["fd_spectral_radius"] - st["spectral_radius"]) < 1e-6
    assert st["sensitivity_event_residual"] < 1e-8
    assert isinstance(st["stable"], bool)


def test_world_frame_vp_has_the_conserved_quantity_multiplier(solved):
    st = solved["vpb_6"].stability
    (re, im), = st["excluded_neutral"]
    assert abs(re - 1) < 1e-6 and abs(im) < 1e-9


def test_human_preset_solves_at_4_mps():
    from tslip_opt.api import solve
    from tslip_opt.spec import load_problem

    from .conftest import ROOT
    sol = solve(load_problem(ROOT / "problems" / "human_vpa.yaml"))
    assert sol.success, sol.message
    assert sol.problem.model.preset == "human" and sol.problem.model.trunk_angle_deg == 5.0
    assert sol.to_dict()["gait"]["speed"] == 4.0


def test_linear_damper_pulls_at_touchdown_bilinear_does_not(solved):
    from tslip_opt.api import solve
    from tslip_opt.spec import load_problem

    from .conftest import ROOT
    linear = solve(load_problem(ROOT / "problems" / "ostrich_linear_damper.yaml"))
    assert linear.success, linear.message
    assert abs(linear.analysis["metrics"]["damper_force_touchdown_N"]) > 100
    assert abs(solved["vpa_4"].analysis["metrics"]["damper_force_touchdown_N"]) < 1e-6


def test_optimal_vp_is_no_worse_than_the_grid(solved):
    """Freeing the VP radius: the certified optimum beats every grid design at that speed."""
    from tslip_opt.api import solve

    from .conftest import problem
    grid = [solve(problem(4.0, r, "world" if r < 0 else "body"), start=solved["vpa_4"].raw.iterate)
            for r in (-0.4, -0.2, 0.2, 0.4)]
    assert all(g.success for g in grid)
    best = min(grid, key=lambda g: g.analysis["objectives"]["positive_hip_work"])
    free = problem(
        4.0,
        best.problem.vp.radius,
        "world",
        free={
            "damping": {"min": 0, "max": 20000},
            "touchdown_angle_deg": {"min": 20, "max": 85},
            "vp_radius": {"min": -0.6, "max": 0.0},
        },
    )
    opt = solve(free, start=best.raw.iterate)
    assert opt.success, opt.message
    value = opt.analysis["objectives"]["positive_hip_work"]
    assert all(value <= g.analysis["objectives"]["positive_hip_work"] + 1e-9 for g in grid)
    assert opt.to_dict()["vp"]["radius"] != best.problem.vp.radius


def test_free_torque_gait_certifies_and_needs_less_hip_work_than_a_vp(solved):
    """``vp.mode: free`` (no VP focus: the VP torque plus a free correction, the torque that is
    best for the objective) certifies, and at 4 m/s needs less positive hip work than VPA +0.4 m."""
    from tslip_opt.api import solve

    from .conftest import problem
    sol = solve(problem(4.0, 0.0, "body", vp={"mode": "free"}))
    assert sol.success, sol.message
    free_work = sol.analysis["objectives"]["positive_hip_work"]
    assert 0 < free_work < solved["vpa_4"].analysis["objectives"]["positive_hip_work"]


def test_vpb_minus_60_cm_exists_with_high_damping():
    """The paper did not find VPB -60 cm gaits; they exist, beyond the paper grid's damping
    bound."""
    from tslip_opt.api import solve

    from .conftest import problem
    pr = problem(8.0, -0.6, "world", free={"damping": {"min": 0, "max": 200000},
                                           "touchdown_angle_deg": {"min": 20, "max": 85}})
    sol = solve(pr)
    assert sol.success, sol.message
    assert sol.to_dict()["model"]["damping"] > 20000


def test_stability_can_be_switched_off(solved):
    from tslip_opt.api import solve

    from .conftest import problem
    pr = problem(4.0, 0.4, "body", analysis={"stability": False})
    sol = solve(pr, start=solved["vpa_4"].raw.iterate)
    assert sol.success and sol.stability == {}
    assert solved["vpa_4"].stability["spectral_radius"] > 0
