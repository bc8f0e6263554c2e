"""The generic continuation core (``arclength``) on a closed-form hybrid system: a ball bouncing
on a sinusoidally vibrating table. Its period-n orbits (one impact every n table periods) exist
only for table amplitudes A >= A* = pi n g (1 - e) / (omega^2 (1 + e)), where the two orbits
(impact phases +-arccos(A*/A)) meet in a fold."""

import numpy as np
import pytest

from tslip_opt.arclength import Settings, SquareSystem, start_tangent, trace

G = 9.81


def ball_system(omega: float, e: float, n: int) -> SquareSystem:
    """The ball's periodic orbit as F(u, A) = 0, u = (impact phase phi (rad), ball speed just
    after the impact v (m/s), flight time tau (s)): the flight (free fall) meets the table
    (the guard), the next impact is n table periods later at the same phase (periodicity), and
    the impact law (restitution e relative to the table) gives back v (the reset)."""

    def evaluate(u, A):
        phi, v, tau = u
        hit = phi + omega * tau  # table phase at the next impact
        table_v = A * omega * np.cos(hit)
        F = np.array(
            [
                A * np.sin(phi) + v * tau - G * tau**2 / 2 - A * np.sin(hit),
                omega * tau - 2 * np.pi * n,
                (1 + e) * table_v - e * (v - G * tau) - v,
            ]
        )
        Fu = np.array(
            [
                [A * (np.cos(phi) - np.cos(hit)), tau, v - G * tau - table_v],
                [0.0, 0.0, omega],
                [
                    -(1 + e) * A * omega * np.sin(hit),
                    -(1 + e),
                    -(1 + e) * A * omega**2 * np.sin(hit) + e * G,
                ],
            ]
        )
        Fp = np.array([np.sin(phi) - np.sin(hit), 0.0, (1 + e) * omega * np.cos(hit)])
        return F, Fu, Fp

    return SquareSystem(evaluate, p_scale=1e-2)  # A in cm weighs like the phase in rad


@pytest.mark.parametrize(("omega", "e", "n"), [(2 * np.pi * 10, 0.5, 1), (2 * np.pi * 7, 0.8, 2)])
def test_period_n_fold_of_the_bouncing_ball_is_located_at_its_closed_form_amplitude(omega, e, n):
    """From A = 2 A* downwards on the orbit with phase +arccos(1/2): one fold, at A* to 1e-6 of
    A* (its phase 0, where the two orbits meet), then the orbit of negative phase; every point
    on the closed-form curve cos(phi) = A*/A."""
    A_star = np.pi * n * G * (1 - e) / (omega**2 * (1 + e))
    system = ball_system(omega, e, n)
    tau = 2 * np.pi * n / omega
    y = system.point([np.arccos(0.5), G * tau / 2, tau], 2 * A_star)
    settings = Settings(step=0.05, min_step=1e-6, max_step=0.2, tolerance=1e-12)
    events = list(trace(system, y, start_tangent(system, y, -1), settings, 40))
    folds = [e for e in events if e.kind == "fold"]
    assert len(folds) == 1 and not [e for e in events if e.kind in ("end", "singular")]
    fold = folds[0]
    assert abs(system.parameter(fold.y) - A_star) <= max(fold.detail, 1e-12)
    assert abs(system.parameter(fold.y) - A_star) < 1e-6 * A_star
    assert abs(fold.y[0]) < 1e-3  # the impact phase at the fold: cos(phi) = 1
    points = [e.y for e in events if e.kind == "point"]
    for p in points:
        assert np.cos(p[0]) == pytest.approx(A_star / system.parameter(p), abs=1e-9)
    phases = [p[0] for p in points]
    assert phases[0] > 0 and phases[-1] < -0.5  # through the fold onto the other orbit
    assert system.parameter(points[-1]) > A_star
