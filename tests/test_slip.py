"""The pure-SLIP limit (hip and VP at the CoM, no damping): the certified gait is a fixed point of
an independent SLIP apex return map, and its one non-structural Floquet multiplier is that map's
derivative."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from .conftest import ROOT


def slip_apex_map(y_apex, energy, m, k, l0, g, alpha):
    """Apex height after one step of the SLIP (point mass, massless spring leg placed at the
    angle ``alpha`` to the ground ahead of the mass), at the given total energy."""
    vx = np.sqrt(2 * (energy / m - g * y_apex))
    y_td = l0 * np.sin(alpha)
    vy_td = -np.sqrt(2 * g * (y_apex - y_td))

    def rhs(t, s):
        x, y, vxs, vys = s
        length = np.hypot(x, y)
        force = k * (l0 - length) / m
        return [vxs, vys, force * x / length, force * y / length - g]

    def takeoff(t, s):
        return np.hypot(s[0], s[1]) - l0
    takeoff.terminal, takeoff.direction = True, 1
    out = solve_ivp(rhs, (0, 2), [-l0 * np.cos(alpha), y_td, vx, vy_td], events=takeoff,
                    method="DOP853", rtol=1e-12, atol=1e-12)
    _, y_to, _, vy_to = out.y_events[0][0]
    return y_to + vy_to**2 / (2 * g)


@pytest.fixture(scope="module")
def slip_gait():
    from tslip_opt.api import solve
    from tslip_opt.spec import load_problem
    sol = solve(load_problem(ROOT / "problems" / "slip.yaml"))
    assert sol.success, sol.message
    return sol


def test_pure_slip_gait_is_a_fixed_point_of_the_apex_map(slip_gait):
    pr = slip_gait.problem
    m, k, l0, g = pr.model.mass, pr.model.leg_stiffness, pr.model.leg_rest_length, pr.model.gravity
    x, y, _, vx, vy, omega = slip_gait.touchdown_state
    assert omega == pytest.approx(0.0, abs=1e-9)
    alpha = np.arctan2(y, -x)  # the leg from the foot (origin) up and back to the mass
    assert np.rad2deg(alpha) == pytest.approx(55.0, abs=1e-9)
    energy = m * g * y + m * (vx**2 + vy**2) / 2
    y_apex = y + vy**2 / (2 * g)
    assert slip_apex_map(y_apex, energy, m, k, l0, g, alpha) == pytest.approx(y_apex, abs=1e-8)


def test_pure_slip_has_one_non_structural_multiplier(slip_gait):
    """Energy, pitch and pitch rate give three unit multipliers (structure); the fourth is the
    derivative of the SLIP's apex map at its fixed point (the same on any Poincare section)."""
    pr = slip_gait.problem
    m, k, l0, g = pr.model.mass, pr.model.leg_stiffness, pr.model.leg_rest_length, pr.model.gravity
    x, y, _, vx, vy, _ = slip_gait.touchdown_state
    alpha, energy = np.arctan2(y, -x), m * g * y + m * (vx**2 + vy**2) / 2
    y_apex, h = y + vy**2 / (2 * g), 1e-5
    slope = (slip_apex_map(y_apex + h, energy, m, k, l0, g, alpha)
             - slip_apex_map(y_apex - h, energy, m, k, l0, g, alpha)) / (2 * h)
    st = slip_gait.stability
    assert len(st["excluded_neutral"]) == 3
    assert all(abs(complex(*mu) - 1) < 1e-3 for mu in st["excluded_neutral"])
    assert st["spectral_radius"] == pytest.approx(abs(slope), rel=1e-5)
    assert st["stable"] == (abs(slope) < 1)


def test_pure_slip_nlp_is_square_without_the_redundant_rows(slip_gait):
    from tslip_opt import posed
    from tslip_opt import solver as sv
    pr = slip_gait.problem
    assert posed.conservative(pr) and posed.pose(pr).structural_multipliers == 3
    assert sv.degrees_of_freedom_of(pr, "leg_length") == 0
    damped = pr.replace({"model.damping": 100.0})
    assert not posed.conservative(damped) and posed.pose(damped).structural_multipliers == 2


def test_pure_slip_trunk_does_not_pitch(slip_gait):
    """The hip and VP at the CoM: no hip torque, so the trunk's net pitching in stance is none
    (rounding of ~1e-13 deg must not read as "up" or "down")."""
    metrics = slip_gait.analysis["metrics"]
    assert abs(metrics["mean_pitch_rate_stance_deg_s"]) < 1e-6
    assert metrics["pitch_direction_stance"] == "none"
