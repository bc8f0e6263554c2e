"""A cheap local verdict on a fixed-guard gait NLP: projected Levenberg-Marquardt on half the
squared constraint violation, phi(x) = |g(x) - clip(g(x), lbg, ubg)|^2 / 2, over the box of the
variable bounds. From a start near the answer (a grid neighbour's point of local infeasibility)
it ends in a few Jacobians at a root (every constraint met: a gait to certify), or at a
stationary point of the violation with a violation well above the solver's tolerance: a point of
local infeasibility, the kind of verdict IPOPT's restoration phase gives (it minimises the l1
violation), at a sixth to a tenth of its cost; otherwise it gives no verdict. NumPy only:
scipy's bounded ``least_squares`` on the same system took 45-120 ms a verdict
(benchmarks/README.md), no cheaper than IPOPT's."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Gauss-Newton steps before the fit gives up without a verdict (from a neighbour's point of
#: local infeasibility the atlas's fits end in a median of 11 steps, at most 53)
STEPS = 60

#: a point is stationary when the largest entry of the projected gradient of phi is below this
#: fraction of the largest violation (both in the NLP's scaled units; the gradient is the
#: constraint Jacobian, entries of order one, times the violations)
STATIONARITY = 1e-6

#: a stationary point is a verdict of local infeasibility only when its largest violation is at
#: least this (in scaled units; 1e4 x the default solver.tolerance): nearer a root the fit may
#: only be slow (a singular Jacobian at a fold of the gait branch), which is no verdict
VIOLATION_FLOOR = 1e-6

#: the damping factor beyond which no step decreases phi: no verdict
MAX_DAMPING = 1e10

FEASIBLE, INFEASIBLE, UNDECIDED = "feasible", "locally infeasible", "undecided"


@dataclass(frozen=True)
class Fit:
    """Where the fit ended: its point (scaled variables), the verdict, the largest constraint
    violation and the projected gradient's largest entry there, and the steps taken."""

    x: np.ndarray
    verdict: str
    violation: float
    stationarity: float
    steps: int

    def summary(self) -> dict:
        """The fit's numbers for a record (JSON-ready)."""
        return {
            "verdict": self.verdict,
            "largest_violation": self.violation,
            "stationarity": self.stationarity,
            "steps": self.steps,
        }


def _violation(jac_g, x, p, lbg, ubg):
    """(signed violations of the constraints at x, their Jacobian rows, phi)."""
    g, J = jac_g(x, p)
    r = g - np.clip(g, lbg, ubg)
    return r, J, 0.5 * float(r @ r)


def _step(x, grad, A, damping, lbx, ubx):
    """The damped Gauss-Newton step from x on the variables not held at a bound by the
    gradient (Marquardt's scaling), projected into the box."""
    free = ~(((x <= lbx) & (grad > 0)) | ((x >= ubx) & (grad < 0)))
    H = A[:, free].T @ A[:, free]  # (one BLAS thread in sweeps: sweep_run.run_chain)
    H[np.diag_indices_from(H)] += damping * np.maximum(np.diag(H), 1e-12)
    d = np.zeros_like(x)
    d[free] = -np.linalg.solve(H, grad[free])
    return np.clip(x + d, lbx, ubx)


def least_violation(jac_g, x0, p, bounds, tolerance: float) -> Fit:
    """The projected Levenberg-Marquardt fit from ``x0`` (``jac_g``: (x, p) -> (g, dense
    dg/dx); ``bounds``: (lbx, ubx, lbg, ubg)): ``FEASIBLE`` when every violation falls to
    ``tolerance``, ``INFEASIBLE`` at a stationary point (``STATIONARITY``) whose largest
    violation is ``VIOLATION_FLOOR`` or more, else ``UNDECIDED`` (too many steps, no descent, a
    stationary point nearly feasible, NaN)."""
    lbx, ubx, lbg, ubg = bounds
    x = np.clip(np.asarray(x0, dtype=float), lbx, ubx)
    r, J, phi = _violation(jac_g, x, p, lbg, ubg)
    damping, worst, stationarity = 1e-3, np.inf, np.inf
    for steps in range(STEPS + 1):
        if not np.isfinite(phi):
            break
        active = r != 0  # a constraint met (inside its bounds) adds nothing
        A = J[active]
        grad = A.T @ r[active]
        worst = float(np.max(np.abs(r), initial=0.0))
        stationarity = float(np.max(np.abs(x - np.clip(x - grad, lbx, ubx)), initial=0.0))
        if worst <= tolerance:
            return Fit(x, FEASIBLE, worst, stationarity, steps)
        if stationarity <= STATIONARITY * worst:
            verdict = INFEASIBLE if worst >= VIOLATION_FLOOR else UNDECIDED
            return Fit(x, verdict, worst, stationarity, steps)
        if steps == STEPS:
            break
        while damping <= MAX_DAMPING:
            try:
                trial = _step(x, grad, A, damping, lbx, ubx)
            except np.linalg.LinAlgError:
                damping *= 10
                continue
            r_t, J_t, phi_t = _violation(jac_g, trial, p, lbg, ubg)
            if phi_t < phi:  # accepted: less damping next time, more if the model was poor
                model = float(grad @ (trial - x) + 0.5 * np.sum((A @ (trial - x)) ** 2))
                ratio = (phi - phi_t) / max(-model, 1e-300)
                damping *= 0.3 if ratio > 0.75 else 1.0 if ratio > 0.25 else 2.0
                damping = max(damping, 1e-12)
                x, r, J, phi = trial, r_t, J_t, phi_t
                break
            damping *= 10
        else:
            break  # no step decreases the violation
    return Fit(x, UNDECIDED, worst, stationarity, steps)
