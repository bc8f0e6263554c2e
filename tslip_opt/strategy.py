"""The solve strategy: which NLP solves a start gets, in which order and with which budget.

One start (``api.solve_start`` runs the plan, certifying each converged result, and stops at
the first certified gait):

1. take-off guards: ``solver.takeoff`` when it names one (or ``mpcc``); else the start's own
   guard when it has one (a solved neighbour's gait), else ``prefer`` (the guard of a solved
   neighbour when starting from the built-in guess), then the others in ``GUARD_PREFERENCE``
   order, each held fixed (a smooth NLP: a few iterations when it is the right one);
2. Newton first: from a solved neighbour (not ``thorough``) on a square NLP, unless
   ``solver.square: ipopt``, Newton's method with each guard before any IPOPT solve
   (``newton_first``);
3. the MPCC homotopy last, from a ``thorough`` start only, and skipped when every fixed guard
   ended in IPOPT's local-infeasibility verdict (``skip_mpcc``);
4. the neighbour budget: from a neighbour each IPOPT solve gets ``NEIGHBOUR_ITERATIONS``, and a
   solve that uses them all ends the start (the neighbour is too far from this gait).

Several starts (a sweep case: its solved neighbours, then the built-in guess): a neighbour
whose constraint violation is far above the guess's is skipped (``too_far``).
"""

from __future__ import annotations

from dataclasses import dataclass

from . import least_violation
from . import solver as sv
from .model import GUARD_NAMES
from .posed import as_posed

#: fixed take-off guards to try, most common first (leg at rest length, then vertical GRF zero)
GUARD_PREFERENCE = ("leg_length", "grf", "apex")

#: IPOPT iterations a fixed-guard solve from a neighbour may take (the right guard converges in
#: about ten; beyond this the neighbour is a poor start and the next one, or the guess, is
#: tried); a multiple of solver.CHECK_EVERY, where budgets are checked
NEIGHBOUR_ITERATIONS = 30

#: A neighbour's gait whose largest constraint violation in this case's NLP exceeds this (in the
#: NLP's characteristic units: leg lengths, sqrt(g l0), ...) and the built-in guess's is skipped:
#: it is not near this case's gait at all and would only use up its iteration budget. On the
#: paper grid the neighbours that converge start at <= 1.2 (a speed step of 2 m/s); those across
#: the world-frame VP's near-singular placement at -0.6 m start at 15 - 2e4 and never converge.
FAR_START = 4.0

INFEASIBLE = "Infeasible_Problem_Detected"


@dataclass(frozen=True)
class Step:
    """One solve of a plan: a take-off strategy (a guard, or "mpcc") by a method ("ipopt", or
    "newton": a fixed guard of a square NLP)."""

    strategy: str
    method: str = "ipopt"

    @property
    def label(self) -> str:
        """How an attempt of this step is named in solution.json."""
        return self.strategy if self.method == "ipopt" else f"{self.strategy} (newton)"


@dataclass(frozen=True)
class Plan:
    """The solves of one start in order, and the IPOPT iteration budget of each (None: the
    problem's ``solver.max_iterations``; else a start from a solved neighbour)."""

    steps: tuple[Step, ...]
    budget: int | None


def candidate_strategies(
    problem, start, thorough: bool = True, prefer: str | None = None
) -> list[str]:
    """Take-off strategies to try in order (module docstring, 1 and 3)."""
    choice = problem.solver.takeoff
    if choice != "auto":
        return [choice]
    known = [g for g in (start.takeoff, prefer) if g in GUARD_NAMES][:1]
    order = known + [g for g in GUARD_PREFERENCE if g not in known]
    return order + ["mpcc"] if thorough else order


def newton_first(posed, thorough: bool, guard: str) -> bool:
    """Try Newton's method with each fixed guard before IPOPT? For a start from a solved
    neighbour (not ``thorough``) on a square NLP, unless ``solver.square: ipopt``: the right
    guard's root then costs a few Jacobians, and a guard switch is seen without IPOPT's
    infeasibility verdict on the old guard (15-20 iterations)."""
    return not thorough and posed.problem.solver.square == "newton" and sv.square(posed, guard)


def plan(problem, start, thorough: bool = True, prefer: str | None = None) -> Plan:
    """The solves of one start (module docstring, 1-4) of a problem or a posed problem."""
    posed = as_posed(problem)
    problem = posed.problem
    strategies = candidate_strategies(problem, start, thorough, prefer)
    guards = [s for s in strategies if s in GUARD_NAMES]
    newton = guards and newton_first(posed, thorough, guards[0])
    steps = [Step(g, "newton") for g in guards] if newton else []
    steps += [Step(s) for s in strategies]
    budget = None if thorough else min(NEIGHBOUR_ITERATIONS, problem.solver.max_iterations)
    return Plan(tuple(steps), budget)


def skip_mpcc(attempts) -> bool:
    """Skip the MPCC after ``attempts`` (``api.Attempt``s)? When every fixed take-off guard
    ended in IPOPT's local infeasibility verdict: the MPCC from the same start is then not worth
    its cost (about as many iterations again), since its solution at epsilon -> 0 is a point
    where one guard ends the stance and the others are positive, i.e. a feasible point of one
    of the fixed-guard NLPs just judged infeasible from here. The MPCC stays the last resort
    where a fixed guard fails otherwise (iterations, restoration, the certificate)."""
    infeasible = {a.strategy for a in attempts if a.status == INFEASIBLE}
    return infeasible >= set(GUARD_NAMES)


def start_violation(problem, start, thorough: bool, prefer: str | None) -> float:
    """The largest constraint violation at ``start`` of the NLP its plan solves first."""
    first = candidate_strategies(problem, start, thorough, prefer)[0]
    return sv.start_violation(problem, first, start)


def too_far(violation: float, guess_violation) -> bool:
    """Skip a neighbour's gait with constraint ``violation`` in this case's NLP? Above
    ``FAR_START`` and above the built-in guess's (``guess_violation()``, evaluated only then)."""
    return violation > FAR_START and violation > guess_violation()


def mpcc_guards(strategies) -> list[str]:
    """The fixed guards an MPCC among ``strategies`` may be polished with, beyond those."""
    return [g for g in GUARD_PREFERENCE if g not in strategies] if "mpcc" in strategies else []


def verdict_guards(problem, guess) -> list[str]:
    """The fixed take-off guards whose verdicts a full solve from the built-in ``guess`` rests
    on (``candidate_strategies``; its MPCC is skipped when all are infeasible, ``skip_mpcc``),
    on a square NLP only ([] otherwise: a design problem, or ``solver.takeoff: mpcc``); most
    common first."""
    posed = as_posed(problem)
    guards = [g for g in candidate_strategies(posed.problem, guess) if g in GUARD_NAMES]
    return guards if guards and sv.square(posed, guards[0]) else []


#: least-violation fits a guard may take from different starts before its verdict is undecided
#: (a start where IPOPT's restoration wandered can leave the fit in a long valley of the
#: violation, where another neighbour's point, or another guard's, ends in a few steps)
VERDICT_STARTS = 2


@dataclass(frozen=True)
class Verdict:
    """The least-violation fits of a case: per guard (in the order fitted) the (start label,
    ``summary``) of each fit, from its neighbours' points of local infeasibility
    (``verdict_starts``) then from the built-in guess, the one start a full solve would have;
    the fits' last points (one a guard, where the case's own neighbours' fits start); the first
    root found, if any."""

    fits: dict
    points: dict
    root: sv.Iterate | None = None

    @property
    def infeasible(self) -> bool:
        """Did no fit reach a root, and every guard's end at a point of local infeasibility?"""
        verdicts = [{f["verdict"] for _, f in fits} for fits in self.fits.values()]
        return bool(verdicts) and all(
            least_violation.INFEASIBLE in v and least_violation.FEASIBLE not in v for v in verdicts
        )


def verdict_starts(guard: str, points: list) -> list:
    """(label, iterate) of the neighbours' points (``points``: (label, {guard: iterate})) to fit
    ``guard`` from, at most ``VERDICT_STARTS``: their points of this guard first."""
    own = [(f"{lb} ({guard})", pts[guard]) for lb, pts in points if guard in pts]
    other = [(f"{lb} ({g})", it) for lb, pts in points for g, it in pts.items() if g != guard]
    return (own + other)[:VERDICT_STARTS]


def _fit(problem, guard: str, points: list) -> tuple:
    """(start label, fit, its last point) of the first fit of ``guard`` with a verdict, from
    the ``verdict_starts`` in turn (else of the last)."""
    for label, start in verdict_starts(guard, points):
        fit, end = sv.solve_least_violation(problem, guard, start)
        if fit.verdict != least_violation.UNDECIDED:
            return label, fit, end
    return label, fit, end


def _guard_fits(problem, guard: str, points: list, guess) -> tuple[list, sv.Iterate, str]:
    """((label, fit summary) of each fit of ``guard``, a last point, the guard's verdict): the
    fit from the neighbours' points (``_fit``), then, unless it reached a root, from ``guess``.
    ``FEASIBLE`` with a root's point if a fit reached one, else ``INFEASIBLE`` if one ended at
    a point of local infeasibility (a fit from the guess may also stall: 60 steps in a valley
    of the violation), else ``UNDECIDED``."""
    label, fit, end = _fit(problem, guard, points)
    fits = [(label, fit.summary())]
    if fit.verdict == least_violation.FEASIBLE:
        return fits, end, fit.verdict
    at_guess, at_end = sv.solve_least_violation(problem, guard, guess[1])
    fits.append((guess[0], at_guess.summary()))
    if at_guess.verdict == least_violation.FEASIBLE:
        return fits, at_end, least_violation.FEASIBLE
    if fit.verdict == least_violation.INFEASIBLE:
        return fits, end, least_violation.INFEASIBLE
    return fits, at_end, at_guess.verdict


def local_verdict(problem, guards: list[str], points: list, guess) -> Verdict:
    """Fit each of ``guards`` in turn (``solver.solve_least_violation``) from the neighbours'
    points (``verdict_starts``, which must not be empty) until a fit gives a verdict, and from
    ``guess`` ((label, iterate): the built-in guess; ``_guard_fits``), and stop at the first
    guard whose verdict is no local infeasibility (a root from either: ``Verdict.root``; or
    none)."""
    fits, found, root = {}, {}, None
    for guard in guards:
        fits[guard], end, verdict = _guard_fits(problem, guard, points, guess)
        if verdict != least_violation.INFEASIBLE:
            root = end if verdict == least_violation.FEASIBLE else None
            break
        found[guard] = end
    return Verdict(fits, found, root)
