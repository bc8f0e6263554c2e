"""Pseudo-arclength continuation of a square system F(u, p) = 0 (n equations, n unknowns u, a
scalar parameter p): tangent predictor, Newton corrector on F plus the arclength condition,
adaptive step, fold location. NumPy only, so it can be tested on closed-form systems.

Points are ``y = (u, p / p_scale)``: u in its own (already scaled) units and p divided by a
characteristic size, so that the arclength norm weighs both alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np


@dataclass(frozen=True)
class SquareSystem:
    """F(u, p) = 0; ``evaluate(u, p)`` -> (F (n,), dF/du (n, n), dF/dp (n,)); ``p_scale``: the
    characteristic size of p in the arclength norm (u is taken as already scaled)."""

    evaluate: Callable
    p_scale: float = 1.0

    def extended(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F and its Jacobian [dF/du, dF/dp * p_scale] (n x n+1) at the scaled point ``y``."""
        F, Fu, Fp = self.evaluate(y[:-1], y[-1] * self.p_scale)
        return np.asarray(F, float), np.column_stack([Fu, np.asarray(Fp, float) * self.p_scale])

    def point(self, u, p) -> np.ndarray:
        """The scaled point of (u, p)."""
        return np.r_[np.asarray(u, float), p / self.p_scale]

    def parameter(self, y: np.ndarray) -> float:
        """p of the scaled point ``y``."""
        return float(y[-1] * self.p_scale)


@dataclass(frozen=True)
class Settings:
    """Step control of a branch: arclength steps (scaled units), corrector tolerance (max |F|)
    and iterations, growth after a fast corrector, the largest tangent turn of an accepted step."""

    step: float
    min_step: float
    max_step: float
    tolerance: float = 1e-10
    max_iterations: int = 8
    fast_iterations: int = 3  # a corrector this fast lets the step grow
    grow: float = 1.5
    shrink: float = 0.5
    max_turn_deg: float = 30.0


@dataclass(frozen=True)
class Corrected:
    """A corrector's result: its point, iterations and why it failed (None: converged)."""

    y: np.ndarray
    iterations: int
    failure: str | None


def tangent(A: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Unit null vector of the n x (n+1) Jacobian ``A``, oriented along ``previous`` (kept
    between steps so the branch does not turn back at a fold); without one, the last column
    of the complete QR factor of A^T (an order cheaper than the SVD: 0.8 vs 11 ms at n = 83)."""
    if previous is None:
        t = np.linalg.qr(A.T, mode="complete")[0][:, -1]
    else:
        t = np.linalg.solve(np.vstack([A, previous]), np.r_[np.zeros(len(A)), 1.0])
    t = t / np.linalg.norm(t)
    return -t if previous is not None and t @ previous < 0 else t


def correct(
    system: SquareSystem,
    y_pred: np.ndarray,
    t: np.ndarray,
    settings: Settings,
    mask: np.ndarray | None = None,
) -> Corrected:
    """Newton's method on F(y) = 0 and t . (y - y_pred) = 0 (the point on the hyperplane
    through the predictor normal to the tangent). Converged when max |F| <= tolerance; fails
    when the residual does not fall, is not finite, or the iterations run out."""
    y, last = np.array(y_pred, float), np.inf
    for k in range(settings.max_iterations + 1):
        F, A = system.extended(y)
        size = float(np.max(np.abs(F)))
        if not size < last:
            return Corrected(y, k, f"corrector residual did not fall at iteration {k} ({size:.2e})")
        if size <= settings.tolerance:
            return Corrected(y, k, None)
        if k == settings.max_iterations:
            break
        try:
            y = y - np.linalg.solve(np.vstack([A, t]), np.r_[F, t @ (y - y_pred)])
        except np.linalg.LinAlgError:
            return Corrected(y, k, f"singular bordered Jacobian at iteration {k}")
        last = size
    return Corrected(
        y,
        settings.max_iterations,
        f"corrector residual {size:.2e} after {settings.max_iterations} iterations",
    )


@dataclass(frozen=True)
class Step:
    """An accepted continuation step: the new point, its tangent, the arclength used and the
    step to try next."""

    y: np.ndarray
    t: np.ndarray
    length: float
    next_length: float
    iterations: int


def advance(
    system: SquareSystem, y: np.ndarray, t: np.ndarray, length: float, settings: Settings
) -> Step | str:
    """One predictor-corrector step from (``y``, ``t``) of arclength ``length``, halved and
    retried on a failed corrector or a tangent turning more than ``max_turn_deg``: the step, or
    why the branch ends here (the step fell below ``min_step``)."""
    reason = "no step tried"
    while length >= settings.min_step:
        c = correct(system, y + length * t, t, settings)
        if c.failure is None:
            t_new = tangent(system.extended(c.y)[1], t)
            turn = np.degrees(np.arccos(np.clip(t_new @ t, -1.0, 1.0)))
            if turn <= settings.max_turn_deg:
                grow = settings.grow if c.iterations <= settings.fast_iterations else 1.0
                return Step(c.y, t_new, length, min(length * grow, settings.max_step), c.iterations)
            reason = f"tangent turned {turn:.1f} deg"
        else:
            reason = c.failure
        length *= settings.shrink
    return f"step below the minimum {settings.min_step:.3g} ({reason})"


@dataclass(frozen=True)
class Located:
    """A located zero of a test function on the branch: its point and tangent, a bound on
    the error of its parameter, and the other end of the last bracket (the test's other
    sign; None when the zero was hit exactly)."""

    y: np.ndarray
    t: np.ndarray
    p_error: float
    beyond: np.ndarray | None = None


def locate_zero(
    system: SquareSystem,
    y: np.ndarray,
    t: np.ndarray,
    length: float,
    settings: Settings,
    test,
    p_tol: float = 1e-7,
    max_steps: int = 60,
    start: float = 0.0,
) -> Located:
    """The zero of ``test(y, t)`` on the branch between the points on the hyperplanes
    ``start`` and ``length`` ahead of ``y`` along ``t``, where its signs differ: regula falsi
    (Illinois) on the arclength s, each s a corrected point (``start`` may lie beyond
    ``length``). Returned: the bracket's end on the side of ``start`` (e.g. where a guard is
    still >= 0), and its other end.
    |p(s) - p(s*)| <= |dp/ds| |s - s*| and s* lies in the bracket, so the search stops once
    max |t_p| p_scale times the bracket is below ``p_tol``."""
    a = (start, *_tested(system, y, t, start, settings, test))
    b = (length, *_tested(system, y, t, length, settings, test))
    kept = None  # the end kept in the last step (kept twice: halve its value)
    for _ in range(max_steps):
        c = _trial(system, y, t, a, b, settings, test)
        if c is None:  # no corrected point near the zero (e.g. a singular Jacobian there)
            break
        if c[1] == 0:
            return Located(c[2], c[3], 0.0)
        if np.sign(c[1]) == np.sign(a[1]):
            a, b = c, b if kept != "b" else (b[0], b[1] / 2, *b[2:])
            kept = "b"
        else:
            b, a = c, a if kept != "a" else (a[0], a[1] / 2, *a[2:])
            kept = "a"
        if _bracket_bound(system, a, b) <= p_tol:
            break
    return Located(a[2], a[3], _bracket_bound(system, a, b), b[2])


def _bracket_bound(system, a, b) -> float:
    """The bound on the parameter error of a zero in the bracket (a, b) of ``locate_zero``:
    max |t_p| p_scale times its width (its ends in either order along the step)."""
    return max(abs(a[3][-1]), abs(b[3][-1])) * abs(b[0] - a[0]) * system.p_scale


def _trial(system, y, t, a, b, settings, test) -> tuple | None:
    """The next trial of ``locate_zero`` in the bracket (a, b): the regula falsi point, or the
    midpoint where the corrector fails there; None where it fails at both."""
    for s in ((a[0] * b[1] - b[0] * a[1]) / (b[1] - a[1]), (a[0] + b[0]) / 2):
        try:
            return (s, *_tested(system, y, t, s, settings, test))
        except RuntimeError:
            continue
    return None


def _tested(system, y, t, s, settings, test) -> tuple:
    """(test value, point, tangent) at arclength ``s`` along ``t`` from ``y``."""
    yc, tc = on_segment(system, y, t, s, settings)
    return test(yc, tc), yc, tc


def locate_fold(
    system: SquareSystem,
    y: np.ndarray,
    t: np.ndarray,
    length: float,
    settings: Settings,
    p_tol: float = 1e-7,
) -> Located:
    """The fold (the tangent's p-component zero) between ``y`` and the point ``length`` ahead."""
    return locate_zero(system, y, t, length, settings, lambda yc, tc: tc[-1], p_tol)


def on_segment(system, y, t, s, settings) -> tuple[np.ndarray, np.ndarray]:
    """The branch point on the hyperplane at arclength ``s`` along ``t`` from ``y``, and its
    tangent (oriented along ``t``)."""
    c = correct(system, y + s * t, t, settings)
    if c.failure is not None:
        raise RuntimeError(f"locating a point on the branch: {c.failure}")
    return c.y, tangent(system.extended(c.y)[1], t)


@dataclass(frozen=True)
class Event:
    """What ``trace`` found: ``kind`` "point" (an accepted point), "fold" or "singular" (a
    located fold or branch point; ``detail``: its parameter error bound) or "end" (``detail``:
    why the branch ends)."""

    kind: str
    y: np.ndarray
    t: np.ndarray
    detail: str | float | None = None


def trace(system: SquareSystem, y: np.ndarray, t: np.ndarray, settings: Settings, max_points: int):
    """Walk the branch from the point ``y`` along the tangent ``t``: yields up to
    ``max_points`` "point" events, before the point past a fold a "fold" event, before the
    point past a branch point a "singular" one, and an "end" event when the step control gives
    up. The caller stops the walk by leaving the loop (e.g. at a point that fails its
    certificate)."""
    length, side = settings.step, orientation(system, y, t)
    for _ in range(max_points):
        step = advance(system, y, t, length, settings)
        if isinstance(step, str):
            yield Event("end", y, t, step)
            return
        new_side = orientation(system, step.y, step.t)
        yield from _located_in(system, y, t, step, settings, new_side * side < 0)
        y, t, length, side = step.y, step.t, step.next_length, new_side
        yield Event("point", y, t)


def _located_in(system, y, t, step: Step, settings: Settings, singular: bool) -> list:
    """The fold (the tangent's p-component changes sign) and, where ``singular``, the branch
    point located within the accepted ``step`` from (``y``, ``t``), as ``Event``s in their
    order along it (a branch point may lie before a fold in the same step)."""
    found = []
    if step.t[-1] * t[-1] < 0:
        found.append(("fold", locate_fold(system, y, t, step.length, settings)))
    if singular:
        test = partial(orientation, system)
        found.append(("singular", locate_zero(system, y, t, step.length, settings, test)))
    found.sort(key=lambda kh: float(t @ (kh[1].y - y)))
    return [Event(kind, hit.y, hit.t, hit.p_error) for kind, hit in found]


def orientation(system: SquareSystem, y: np.ndarray, t: np.ndarray) -> float:
    """det [dF/dy; t] relative to its size (the n-th root of the product of the row norms):
    its sign changes at a simple branch point, not at a fold (Keller), with t oriented along
    the branch."""
    M = np.vstack([system.extended(y)[1], t])
    sign, log = np.linalg.slogdet(M)
    norms = np.sum(np.log(np.maximum(np.linalg.norm(M, axis=1), 1e-300)))
    return float(sign * np.exp((log - norms) / len(M)))


def start_tangent(system: SquareSystem, y: np.ndarray, direction: int) -> np.ndarray:
    """The tangent at ``y`` whose p-component has the sign of ``direction`` (+1 up, -1 down)."""
    t = tangent(system.extended(y)[1])
    return t if t[-1] * direction >= 0 else -t


def switch_branch(
    system: SquareSystem,
    y: np.ndarray,
    t: np.ndarray,
    length: float,
    settings: Settings,
    side: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """The first point (and its tangent, pointing away from ``y``) of the other branch through
    the simple branch point ``y`` (located, e.g. by ``trace``'s "singular" event) whose branch
    tangent is ``t``: the Jacobian's kernel is two-dimensional there, and the predictor steps
    ``length`` along its direction orthogonal to ``t`` (Keller's perpendicular switch; ``side``
    -1: the opposite way, the other half of the new branch), then the corrector. A
    ``RuntimeError`` when the kernel is not two-dimensional or the corrector fails."""
    s = np.linalg.svd(system.extended(y)[1], compute_uv=False)
    if s[-1] > 1e-6 * max(1.0, s[0]):
        raise RuntimeError(
            f"not a branch point: the Jacobian's kernel is one-dimensional "
            f"(smallest singular value {s[-1]:.2e} of {s[0]:.2e})"
        )
    kernel = np.linalg.svd(system.extended(y)[1])[2][-2:]  # the two smallest: the kernel
    other = kernel.T @ np.linalg.lstsq(kernel.T, t, rcond=None)[0]  # t's part in the kernel
    other = kernel[0] - (kernel[0] @ other) * other / (other @ other)
    if np.linalg.norm(other) < 1e-6:
        other = kernel[1] - (kernel[1] @ t) * t
    other = side * other / np.linalg.norm(other)
    return on_segment(system, y, other, length, settings)


def locate_branch_point(
    system: SquareSystem, y: np.ndarray, settings: Settings, reach: float, p_tol: float = 1e-7
) -> Located:
    """The simple branch point (``orientation``'s sign change) on the branch through ``y``
    within arclength ``reach`` either side of it (e.g. a branch point known to be near from
    another test function); a ``RuntimeError`` when there is none there."""
    t = start_tangent(system, y, 1)
    side = [orientation(system, *on_segment(system, y, t, s, settings)) for s in (-reach, reach)]
    if side[0] * side[1] > 0:
        raise RuntimeError(f"no branch point within arclength {reach:.3g} of the point")
    return locate_zero(
        system,
        y,
        t,
        reach,
        settings,
        lambda yc, tc: orientation(system, yc, tc),
        p_tol,
        start=-reach,
    )
