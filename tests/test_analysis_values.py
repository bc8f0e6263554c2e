"""The analysis' energies and stance metrics of solved gaits against values computed
independently from the certified trajectory (adaptive quadrature, a fine direct sampling), so
that a faster evaluation of the analysis cannot change its numbers."""

import numpy as np
import pytest
from scipy.integrate import quad

from tslip_opt import conventions as cv
from tslip_opt.analysis import energy_stats, gait_metrics
from tslip_opt.verify import certify, torque_law

from .conftest import PAPER_CASES


def _energies(step, t):
    """The CoM energies at one time, straight from the state (J)."""
    p = step.params
    x, y, phi, vx, vy, om = step.state(t)[0]
    m, J, g = p["mass"], p["inertia"], p["gravity"]
    hip = np.array([x - p["hip_to_com"] * np.cos(phi), y - p["hip_to_com"] * np.sin(phi)])
    dl = p["leg_rest_length"] - np.linalg.norm(hip) if t <= step.t_takeoff else 0.0
    kx, ky, ka, pot = m * vx**2 / 2, m * vy**2 / 2, J * om**2 / 2, m * g * y
    return {
        "kinetic_x": kx,
        "kinetic_y": ky,
        "kinetic_linear": kx + ky,
        "kinetic_angular": ka,
        "potential": pot,
        "total_com": kx + ky + ka + pot,
        "spring": p["leg_stiffness"] * dl**2 / 2,
    }


@pytest.mark.parametrize("name", PAPER_CASES)
def test_energy_means_match_adaptive_quadrature(solved, name):
    _, step = certify(solved[name])
    stats = energy_stats(step, torque_law(solved[name]))
    breaks = (0.0, step.t_midstance, step.t_takeoff, step.t_touchdown)
    for energy, values in stats.items():
        integral = sum(
            quad(
                lambda t, energy=energy: _energies(step, t)[energy],
                a,
                b,
                epsabs=0,
                epsrel=1e-13,
                limit=200,
            )[0]
            for a, b in zip(breaks[:-1], breaks[1:])
        )
        assert values["mean"] == pytest.approx(integral / step.t_touchdown, rel=1e-9, abs=1e-9)
        samples = [_energies(step, t)[energy] for t in np.linspace(0, step.t_touchdown, 301)]
        assert values["min"] <= min(samples) + 1e-9 and values["max"] >= max(samples) - 1e-9
        assert values["fluctuation"] == pytest.approx(values["max"] - values["min"], rel=1e-12)


@pytest.mark.parametrize("name", PAPER_CASES)
def test_stance_metrics_match_direct_sampling(solved, name):
    """Peak vertical GRF, leg compression and trunk excursion from the state, sampled finely."""
    sol = solved[name]
    _, step = certify(sol)
    law, p = torque_law(sol), step.params
    metrics = gait_metrics(step, law, sol.problem.vp.frame)
    t = np.linspace(0, step.t_takeoff, 40001)
    X = step.state(t)
    hip = X[:, :2] - p["hip_to_com"] * np.column_stack([np.cos(X[:, 2]), np.sin(X[:, 2])])
    length = np.linalg.norm(hip, axis=1)
    e = hip / length[:, None]
    ldot = np.sum(
        e
        * (
            X[:, 3:5]
            + p["hip_to_com"] * X[:, 5:6] * np.column_stack([np.sin(X[:, 2]), -np.cos(X[:, 2])])
        ),
        axis=1,
    )
    dl = p["leg_rest_length"] - length
    axial = p["leg_stiffness"] * dl - p["damping"] * dl * ldot  # the bilinear damper
    tau = law(t, X.T, p)
    fy = axial * e[:, 1] + tau / length * e[:, 0]
    bw = p["mass"] * p["gravity"]
    assert metrics["peak_vertical_grf_bw"] == pytest.approx(fy.max() / bw, rel=1e-7)
    assert metrics["max_leg_compression"] == pytest.approx(
        dl.max() / p["leg_rest_length"], rel=1e-6
    )
    trunk = cv.pitch_to_trunk_deg(X[:, 2])
    assert metrics["trunk_excursion_deg"] == pytest.approx(trunk.max() - trunk.min(), rel=1e-6)
    assert metrics["peak_hip_torque_abs_Nm"] == pytest.approx(np.abs(tau).max(), rel=1e-6)
