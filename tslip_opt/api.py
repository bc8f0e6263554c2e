"""The facade: ``solve(problem)`` runs the take-off strategies in turn, certifies each converged
result and returns the first certified gait, or an honest failure saying what went wrong."""
from __future__ import annotations

import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import design_parameters as dp
from . import design_search, strategy
from . import solver as sv
from .analysis import analyze, targets_of
from .posed import as_posed
from .results import initial_guess
from .solution import Solution
from .stability import gait_stability
from .statuses import Status
from .verify import certify, sample_trajectory, torque_law


class Attempt(NamedTuple):
    """One strategy tried by ``solve_start`` (written to solution.json as a list of these five)."""

    strategy: str  # a take-off guard or "mpcc", "<guard> (newton)" for Newton's method
    status: str  # the NLP solver's own status (IPOPT's, or what Newton's method found)
    certified: bool
    iterations: int
    seconds: float  # the NLP solver's time


# IPOPT statuses of a model that evaluated to NaN or inf
INVALID_EVALUATION = ("nan_or_inf_in_evaluation", "Invalid_Number_Detected")


def initial_iterate(problem, source: str | Path | None = None) -> sv.Iterate:
    """The first iterate of a problem (or posed problem): ``initial_guess.from`` (relative to
    the working directory or the problem file) or the built-in guess."""
    posed = as_posed(problem)
    given = initial_guess(posed.problem, source)
    return sv.default_iterate(posed) if given is None else given


def _failure_message(raw: sv.RawSolve, problem) -> str:
    """IPOPT failure in physical terms: the largest violated constraints and hints. The duty
    factor looks unreachable when its rows are among the largest violations, or when IPOPT
    judged the NLP locally infeasible with the closest iterate holding the duty factor at its
    bound and no free design parameter at a bound: the infeasibility then shows in the
    dynamics' rows (e.g. duty factor 0.97 at 10 m/s), not in the duty factor's."""
    worst = "; ".join(f"{label} by {amount:.2e}" for label, amount in raw.violations[:3])
    msg = f"IPOPT did not converge ({raw.ipopt_status})"
    if worst:
        msg += f"; largest violations: {worst}"
    at_bounds = _design_at_bounds(raw, problem)
    duty = problem.gait.duty_factor
    if duty is not None:
        lo, hi = duty.bounds
        violated = any(label.startswith("duty_factor") for label, _ in raw.violations[:3])
        held = (raw.ipopt_status == "Infeasible_Problem_Detected" and not at_bounds
                and min(abs(raw.duty_factor - lo), abs(raw.duty_factor - hi)) <= 1e-6)
        if violated or held:
            want = f"{lo:g}" if lo == hi else f"[{lo:g}, {hi:g}]"
            found = (f"closest found {raw.duty_factor:.3f}" if violated else
                     f"the closest iterate keeps it at {raw.duty_factor:.3f} and violates other "
                     f"constraints instead")
            msg += (f"; hint: duty factor {want} looks unreachable at {problem.gait.speed:g} m/s "
                    f"({found})")
    for name, side in at_bounds:
        bound = getattr(getattr(problem.free, name), side)
        msg += (f"; hint: {name} ended at its bound free.{name}.{side} = {bound:g}, a gait may "
                f"need more (widen it)")
    return msg


def _design_at_bounds(raw: sv.RawSolve, problem) -> list[tuple[str, str]]:
    """Free design parameters (spec names) at a bound in the last iterate: (name, "min"/"max")."""
    out = []
    for i, p in enumerate(dp.DESIGN):
        b = getattr(problem.free, p.name)
        if b is None or b.min == b.max:
            continue
        ends = {side: p.to_internal(getattr(b, side)) for side in ("min", "max")}
        tol = 1e-6 * abs(ends["max"] - ends["min"])
        out += [(p.name, side) for side, end in ends.items() if abs(raw.iterate.D[i] - end) <= tol]
    return out


def solve(problem, source: str | Path | None = None, start: sv.Iterate | None = None,
          deadline: float | None = None, thorough: bool = True,
          prefer: str | None = None) -> Solution:
    """Solve and certify a gait problem; the result's status is ``success`` only when the NLP
    solver converged and the re-simulation certificate passed. ``deadline``
    (``time.perf_counter`` seconds) defaults to now + ``solver.max_wall_time_s``. A design
    problem (free design parameters the gait equations leave free) is searched over every
    take-off branch and checked against a scan (``design_search.search``); a ``free`` torque
    is started from the gait of the exact VP torque it contains (``design_search.free_torque``);
    otherwise the result is ``solve_start``'s. Safe from several threads: their solves take turns
    (``solver.SOLVER_LOCK``)."""
    with sv.SOLVER_LOCK:
        return _solve(problem, source, start, deadline, thorough, prefer)


def _solve(problem, source, start, deadline, thorough, prefer) -> Solution:
    """``solve`` with the process's solvers held."""
    if deadline is None:
        deadline = time.perf_counter() + problem.solver.max_wall_time_s
    if problem.vp.mode == "free":
        given = start if start is not None else initial_guess(problem, source)  # None: no file
        return design_search.free_torque(problem, given, solve_start, deadline)
    posed = as_posed(problem)  # once: the start, the solve and the design search's question read it
    start = start if start is not None else initial_iterate(posed, source)
    first = solve_start(posed, start, deadline, thorough, prefer)
    names = design_search.scanned_parameters(posed)
    if not names:
        return first
    return design_search.search(problem, first, names, solve_start, deadline)


def solve_start(problem, start: sv.Iterate, deadline: float, thorough: bool = True,
                prefer: str | None = None) -> Solution:
    """Solve and certify a problem from one start: the solves of ``strategy.plan`` in turn
    (``prefer``: a guard to try first when the start has none; not ``thorough``: a start from
    a solved neighbour) until one certifies. The MPCC is skipped when ``strategy.skip_mpcc``
    says so, and a solve that used up a neighbour's iteration budget ends the search: the
    neighbour is too far from this case's gait for any guard (a guard switch shows instead as
    a quick infeasibility verdict, and the next guard is tried)."""
    posed = as_posed(problem)  # the problem's numeric form, once for every solve below
    problem = posed.problem
    plan = strategy.plan(posed, start, thorough, prefer)
    rejected, failed, attempts, mpcc_skipped = [], [], [], False
    for step in plan.steps:
        if attempts and time.perf_counter() >= deadline:  # the first always runs: a result
            break
        if step.strategy == "mpcc" and strategy.skip_mpcc(attempts):
            mpcc_skipped = True
            break
        raw = sv.run_strategy(posed, step.strategy, start, deadline, plan.budget, step.method)
        sol = _certified(problem, raw, step, attempts)
        if sol is None:
            if step.method == "ipopt":  # a Newton pass that fails only hands the start on
                failed.append(raw)
            if raw.out_of_budget:
                break
            continue
        if sol.success:  # the first certified strategy ends the search
            return sol
        rejected.append(sol)
    if rejected:
        return _best_rejected(rejected, tuple(attempts))
    return _failure(problem, failed, tuple(attempts), deadline, mpcc_skipped)


def _certified(problem, raw: sv.RawSolve, step: strategy.Step, attempts: list) -> Solution | None:
    """The solution of one solve, re-simulated and analysed when it converged (its attempt
    appended to ``attempts``); None when it did not converge."""
    sol = Solution(problem, raw)
    cert, simulated = certify(sol) if raw.converged else (None, None)
    passed = cert is not None and cert.passed
    attempts.append(Attempt(step.label, raw.ipopt_status, passed, raw.iterations,
                            round(raw.solve_time_s, 4)))
    if cert is None:
        return None
    law, frame = torque_law(sol), problem.vp.frame
    return sol.with_status(
        Status.SUCCESS if passed else Status.NOT_CERTIFIED,
        _certified_message(raw) if passed else "; ".join(cert.failures),
        verification=cert.to_dict(), attempts=tuple(attempts),
        trajectory=sample_trajectory(simulated, law, frame),
        analysis=analyze(simulated, law, frame, targets_of(problem)) if simulated.ok else {},
        stability=gait_stability(sol) if passed and problem.analysis.stability else {})


def _best_rejected(rejected: list[Solution], attempts: tuple) -> Solution:
    """Of converged solves that failed the certificate, the most nearly periodic one."""
    best = min(rejected, key=lambda s: s.verification.get("periodicity_residual", np.inf))
    solver = "Newton's method" if best.raw.method == "newton" else "IPOPT"
    return best.with_status(Status.NOT_CERTIFIED,
                            f"{solver} converged but the certificate failed: {best.message}",
                            attempts=attempts)


def _failure(problem, failed: list, attempts: tuple, deadline: float,
             mpcc_skipped: bool) -> Solution:
    """No solve converged: the closest one (smallest largest violation), with a time-out, an
    invalid evaluation or IPOPT's failure said in physical terms."""
    best = min(failed, key=lambda r: r.violations[0][1] if r.violations else np.inf)
    timed_out = time.perf_counter() >= deadline or any(
        r.ipopt_status in ("Maximum_WallTime_Exceeded", "User_Requested_Stop") for r in failed)
    status = (Status.TIMEOUT if timed_out else
              Status.INVALID_EVALUATION if best.ipopt_status in INVALID_EVALUATION
              else Status.NOT_CONVERGED)
    message = _failure_message(best, problem)
    if status == Status.INVALID_EVALUATION:
        message = ("the model evaluated to NaN or inf (IPOPT status "
                   f"{best.ipopt_status}); check the initial guess and the physical parameters")
    if timed_out:
        message = (f"wall-time limit solver.max_wall_time_s = {problem.solver.max_wall_time_s:g}"
                   f" s reached; {message}")
    if mpcc_skipped:
        message += ("; every take-off guard converged to a point of local infeasibility from "
                    "this start, so the MPCC was not run (its solutions end on one of these "
                    "guards; solver.takeoff: mpcc runs it)")
    return Solution(problem, best).with_status(status, message, attempts=attempts)


def _certified_message(raw: sv.RawSolve) -> str:
    """The message of a certified gait (saying so when IPOPT stopped at its acceptable level)."""
    acceptable = (f"; IPOPT stopped at its acceptable level (constraints within "
                  f"{sv.ACCEPTABLE_VIOLATION_FACTOR:g} x solver.tolerance)"
                  if raw.ipopt_status == sv.ACCEPTABLE else "")
    return f"certified; take-off by {raw.iterate.takeoff}{acceptable}"
