"""The arclength core with two special points in one step, and a bracket given in reverse
order along the step: events come out in their order along the branch, and a located zero's
error bound is an honest (non-negative) bound."""

import numpy as np
import pytest

from tslip_opt.arclength import Settings, SquareSystem, locate_zero, start_tangent, trace

C = -0.05  # x of the pitchfork, just before the fold at x = 0


def _fold_after_pitchfork(u, p):
    """x^2 + p = 0 (a fold at x = 0, p = 0) and z (x - C) - z^3 = 0 (on z = 0 a pitchfork
    at x = C, p = -C^2: the Jacobian's rank drops there, the tangent's p-part does not
    change sign)."""
    x, z = u
    F = np.array([x**2 + p, z * (x - C) - z**3])
    Fu = np.array([[2 * x, 0.0], [z, x - C - 3 * z**2]])
    return F, Fu, np.array([1.0, 0.0])


def test_a_branch_point_before_a_fold_in_one_step_comes_out_first():
    """One step from x = -0.2 to past x = 0 holds both: the branch point (p = -C^2) lies
    before the fold (p = 0) along it, so its event comes first, each located to 1e-7."""
    system = SquareSystem(_fold_after_pitchfork)
    y = system.point([-0.2, 0.0], -0.04)
    settings = Settings(step=0.25, min_step=1e-3, max_step=0.25)
    events = list(trace(system, y, start_tangent(system, y, +1), settings, 1))
    assert [e.kind for e in events] == ["singular", "fold", "point"]
    singular, fold = events[0], events[1]
    assert system.parameter(singular.y) == pytest.approx(-(C**2), abs=1e-7)
    assert singular.y[0] == pytest.approx(C, abs=1e-5)
    assert abs(system.parameter(fold.y)) < 1e-7 and abs(fold.y[0]) < 1e-3
    assert events[2].y[0] > 0  # the step's point lies past both


def test_a_bracket_given_in_reverse_order_is_located_with_an_honest_bound():
    """On u^2 + p = 0 the test function exp(3u) - exp(1.5) vanishes at u = 1/2, p = -1/4:
    the bracket [0.8, 0] along the step (start beyond length) gives the same zero as
    [0, 0.8], with a non-negative error bound below the tolerance."""
    system = SquareSystem(lambda u, p: (u**2 + p, np.diag(2 * u), np.ones(1)))
    y = system.point([1.0], -1.0)
    t = start_tangent(system, y, +1)
    settings = Settings(step=0.1, min_step=1e-5, max_step=0.3)

    def test(yc, tc):
        return np.exp(3 * yc[0]) - np.exp(1.5)

    for start, length in ((0.0, 0.8), (0.8, 0.0)):
        hit = locate_zero(system, y, t, length, settings, test, start=start)
        assert 0.0 <= hit.p_error < 1e-7, (start, hit.p_error)
        assert system.parameter(hit.y) == pytest.approx(-0.25, abs=1e-7)
