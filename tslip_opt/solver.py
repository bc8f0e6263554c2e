"""Solve transcribed gait NLPs with IPOPT: parameters and bounds per case, cached solvers,
warm starts, the MPCC homotopy for the take-off guard and fixed-guard polishing."""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import replace
from functools import lru_cache

import casadi as ca
import numpy as np

from . import codegen, interval_code
from .guess import stance_profile
from .iterate import Iterate, RawSolve
from .least_violation import Fit, least_violation
from .model import GUARD_NAMES, build_model
from .parameters import parameter_vector, with_design
from .posed import PosedProblem, as_posed
from .transcription import NLP, Key, build_nlp

MPCC_EPSILONS = (1e-1, 1e-2, 1e-3, 1e-5)


def design_params(problem, D) -> np.ndarray:
    """Model parameter vector of a problem (or posed problem) with the design values ``D``
    (internal units)."""
    if isinstance(problem, PosedProblem):
        return problem.params_with(D)
    return with_design(parameter_vector(problem), D)


def vp_torque_guess(posed: PosedProblem, X, D) -> np.ndarray:
    """Hip torque at the states ``X`` that focuses the GRF on the VP (N m): the first guess of
    the torque controls of the non-exact modes."""
    model = build_model(posed.structure.structure)
    P = posed.params_with(D)
    return np.array([float(model.vp_torque(x, P)) for x in X])


def degrees_of_freedom(lbx, ubx, lbg, ubg) -> int:
    """Free variables minus equality constraints (0: a square system, the gait is determined)."""
    return int(np.sum(lbx < ubx) - np.sum(lbg == ubg))


def _ipopt_options(problem, square_and_warm: bool = False) -> dict:
    """IPOPT options of a problem. For a square system (e.g. the paper's grid: damping and
    touch-down angle free, duty factor fixed) started next to its solution (a solved neighbour),
    each Newton step is fixed by the constraint Jacobian alone, so ``solver.hessian: auto`` skips
    the Hessian there (IPOPT's limited-memory mode): the same iterates at a fraction of the cost.
    Far from the solution the line search and restoration need the exact Hessian. IPOPT's
    infeasibility heuristics are on: proving that no gait exists is a common outcome in sweeps
    (a third fewer iterations there; feasible solves unchanged on the paper grid), and the
    restoration phase ends after ``MAX_RESTORATION_ITERATIONS`` successive iterations."""
    s = problem.solver
    hessian = s.hessian if s.hessian != "auto" else "limited-memory" if square_and_warm else "exact"
    opts = {
        "tol": s.tolerance,
        "max_iter": s.max_iterations,
        "print_level": s.print_level,
        "sb": "yes",
        "linear_solver": "mumps",
        "max_wall_time": s.max_wall_time_s,
        "constr_viol_tol": s.tolerance,
        "acceptable_iter": 0,
        "hessian_approximation": hessian,
        "expect_infeasible_problem": "yes",
        "max_resto_iter": MAX_RESTORATION_ITERATIONS,
    }
    opts.update(s.ipopt)
    return opts


#: successive iterations IPOPT's restoration phase may take before it gives up (IPOPT's
#: ``max_resto_iter``; ``solver.ipopt`` may set another). Where no gait exists the restoration
#: phase either converges to a point of local infeasibility (IPOPT's verdict, 20-40 iterations on
#: the atlas) or wanders with a growing constraint violation until ``solver.max_iterations``:
#: 1000 iterations, 2-3 s, in a tenth of the atlas's cases without a gait, four fifths of their
#: time. No gait of the atlas or of the paper grid takes more than 40 iterations in all.
MAX_RESTORATION_ITERATIONS = 100


# IPOPT iterations between two checks of a solve's budgets (each check is a Python call from
# IPOPT: checking every iteration costs a noticeable part of the solve)
CHECK_EVERY = 5


# set by a SIGINT held back while CasADi runs (``interrupt_on_return``)
_INTERRUPTED = threading.Event()


@contextmanager
def interrupt_on_return():
    """Take a Ctrl-C (SIGINT) that arrives while CasADi runs once it has returned. Else
    CasADi's own signal check catches the KeyboardInterrupt, prints a warning, ends IPOPT with
    User_Requested_Stop (read as a time-out) and the run goes on. In the main thread, under
    Python's default SIGINT handler, the signal is recorded instead, ``_Limits`` stops IPOPT
    at its next check, and KeyboardInterrupt is raised on return."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield  # a worker thread, or SIGINT ignored or handled by the caller: left as it is
        return
    _INTERRUPTED.clear()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: _INTERRUPTED.set())
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if _INTERRUPTED.is_set():
        raise KeyboardInterrupt


class _Limits(ca.Callback):
    """IPOPT iteration callback, called every ``CHECK_EVERY`` iterations (from iteration 0),
    that stops the solve once ``deadline`` (perf_counter s) has passed or ``max_iterations``
    iterations are done (to the next multiple of ``CHECK_EVERY``), so that one cached solver
    serves calls with different budgets; and on a held-back Ctrl-C (``interrupt_on_return``)."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.deadline = float("inf")
        self.max_iterations, self.calls = None, 0
        self.construct("deadline", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        return ca.Sparsity(0, 0)  # nothing of the iterate is read: nothing is copied for it

    def eval(self, arg):
        self.calls += 1
        stop = self.out_of_iterations or time.perf_counter() > self.deadline
        return [1 if stop or _INTERRUPTED.is_set() else 0]

    def arm(self, wall_s: float, max_iterations: int | None) -> None:
        """Set the budgets of the next solve."""
        self.deadline, self.max_iterations, self.calls = (
            time.perf_counter() + wall_s,
            max_iterations,
            0,
        )

    @property
    def out_of_iterations(self) -> bool:
        """Has the solve reached its iteration budget? (The k-th check is at iteration
        (k - 1) * CHECK_EVERY.)"""
        return (
            self.max_iterations is not None
            and (self.calls - 1) * CHECK_EVERY >= self.max_iterations
        )


# The CasADi solvers, functions and Jacobian buffers this module caches are the process's and
# may not run in two threads at once (two threads in one IPOPT instance crash the process):
# ``api.solve`` and the sweep's chains hold this lock while they use them. Re-entrant: a chain
# holds it across its solves, each of which takes it again.
SOLVER_LOCK = threading.RLock()


@lru_cache(maxsize=64)
def _solver(
    key: Key, option_items: tuple, compiled: str | None = None
) -> tuple[ca.Function, _Limits]:
    """IPOPT solver of one structure (built once, reused for every case with that structure), on
    the CasADi graph or with its ``compiled`` library (see ``codegen``: a whole-NLP library
    holds IPOPT's functions themselves)."""
    limits = _Limits()
    solver = ca.nlpsol(
        "tslip",
        "ipopt",
        compiled if _whole(compiled) else _problem(key, compiled),
        {
            "ipopt": dict(option_items),
            "print_time": False,
            "error_on_fail": False,
            "iteration_callback": limits,
            "iteration_callback_step": CHECK_EVERY,
        },
    )
    return solver, limits


def default_iterate(problem) -> Iterate:
    """The built-in first iterate of a problem (or posed problem): synthetic stance, the
    problem's design values, the VP torque guess."""
    posed = as_posed(problem)
    problem = posed.problem
    nodes = problem.transcription.nodes
    X, T = stance_profile(problem, nodes.compression, nodes.decompression)
    D = posed.design.copy()
    U = None
    if problem.vp.mode != "exact":
        U = vp_torque_guess(posed, X, D) if problem.vp.mode != "free" else np.zeros(len(X))
    return Iterate(X=X, T=T, D=D, nc=nodes.compression, U=U)


def _start_point(posed: PosedProblem, nlp: NLP, it: Iterate, lbx, ubx) -> np.ndarray:
    """The scaled decision vector of the iterate ``it`` (resampled to this structure's nodes),
    inside the variable bounds."""
    lay = nlp.layout
    if it.nc != nlp.key.nc or len(it.X) != lay.n_stance:
        it = it.resampled(nlp.key.nc, nlp.key.nd)
    D = np.clip(it.D, posed.design_lower, posed.design_upper)
    U = ()
    if lay.n_u and it.U is not None:
        U = it.U
    elif lay.n_u:  # from an exact-mode gait: its VP torque (``free``: no correction to it)
        U = (
            vp_torque_guess(posed, it.X, D)
            if posed.problem.vp.mode != "free"
            else np.zeros(lay.n_stance)
        )
    lam = np.full(lay.n_lam, 1 / 3)
    peak = np.full(lay.n_peak, np.max(np.abs(U)) if len(U) else 300.0)
    return np.clip(lay.pack(it.X, it.T, D, U, lam, peak) / nlp.scale, lbx, ubx)


_GRAPH_OUTPUTS = {
    "nlp_f": lambda x, f, g: [f],
    "nlp_g": lambda x, f, g: [g],
    "nlp_jac_g": lambda x, f, g: [g, ca.jacobian(g, x)],
}


def _whole(compiled: str | None) -> bool:
    """Is ``compiled`` a whole-NLP library (IPOPT's functions, ``codegen.compile_structure``)?
    None and "" (IPOPT's functions on the graph) are not."""
    return bool(compiled) and codegen.kind(compiled) == "whole-NLP"


def _problem(key: Key, compiled: str | None) -> dict:
    """The NLP of a structure ({"x", "p", "f", "g"}): its CasADi graph, or the same with its
    shooting intervals evaluated by the ``compiled`` library (``interval_code``)."""
    return interval_code.problem(key, compiled) if compiled else build_nlp(key).problem


@lru_cache(maxsize=64)
def _nlp_function(key: Key, compiled: str | None, name: str) -> ca.Function:
    """One of IPOPT's functions of a structure, (x, p) -> ``nlp_f``: f, ``nlp_g``: g or
    ``nlp_jac_g``: (g, dg/dx), with its compiled library when there is one."""
    if _whole(compiled):
        return ca.external(name, compiled)
    problem = _problem(key, compiled)
    x, p = problem["x"], problem["p"]
    return ca.Function(name, [x, p], _GRAPH_OUTPUTS[name](x, problem["f"], problem["g"]))


@lru_cache(maxsize=64)
def _constraint_jacobian(key: Key, compiled: str | None):
    """(x, p) -> (g, dense dg/dx) of one structure, evaluated into buffers allocated once (the
    conversions of CasADi's sparse result cost more than evaluating it)."""
    f = _nlp_function(key, compiled, "nlp_jac_g")
    buffer, run = f.buffer()
    x, p, g, nonzeros = (
        np.zeros(n) for n in (f.nnz_in(0), f.nnz_in(1), f.nnz_out(0), f.nnz_out(1))
    )
    for i, a in enumerate((x, p)):
        buffer.set_arg(i, memoryview(a))
    for i, a in enumerate((g, nonzeros)):
        buffer.set_res(i, memoryview(a))
    rows, cols = (np.array(v) for v in f.sparsity_out(1).get_triplet())
    shape = f.size_out(1)

    def evaluate(x_value, p_value):
        x[:], p[:] = x_value, p_value
        run()
        J = np.zeros(shape)
        J[rows, cols] = nonzeros
        return g.copy(), J

    evaluate.buffer = buffer  # kept alive with the function that writes into it
    return evaluate


def _posed(problem, takeoff: str, start: Iterate, epsilon: float = 0.0):
    """The NLP of ``problem`` (or a posed problem) with guard ``takeoff`` posed at ``start``:
    (structure key, NLP, (lbx, ubx, lbg, ubg), scaled start vector, parameter vector)."""
    posed = as_posed(problem)
    key = posed.key(takeoff)
    nlp = build_nlp(key)
    bounds = posed.bounds(nlp)
    x0 = _start_point(posed, nlp, start, bounds[0], bounds[1])
    return key, nlp, bounds, x0, posed.nlp_parameters(nlp, epsilon)


def start_violation(problem, takeoff: str, start: Iterate) -> float:
    """The largest constraint violation of the NLP (take-off guard ``takeoff`` held fixed) at
    ``start``: how far a start is from being a gait of this problem (inf if not finite)."""
    key, _, (_, _, lbg, ubg), x0, p = _posed(problem, takeoff, start)
    with np.errstate(all="ignore"):
        g = np.asarray(_nlp_function(key, codegen.library(key), "nlp_g")(x0, p)).ravel()
    return float(np.max(_excess(g, lbg, ubg))) if np.all(np.isfinite(g)) else float("inf")


def _excess(g, lbg, ubg) -> np.ndarray:
    """How far each constraint value lies outside its bounds (0 inside)."""
    return np.maximum(np.maximum(lbg - g, g - ubg), 0.0)


def violations(nlp: NLP, g: np.ndarray, lbg, ubg, top: int = 5) -> tuple:
    """Largest constraint violations by physical label."""
    excess = _excess(g, lbg, ubg)
    order = np.argsort(-excess)[:top]
    return tuple((nlp.row_label(int(i)), float(excess[i])) for i in order if excess[i] > 0)


# Newton steps allowed from a solved neighbour (3-7 on the paper grid); a start that needs more
# is left to IPOPT
NEWTON_ITERATIONS = 8
NEWTON_STATUS = "not run: square system solved by Newton's method"


def newton_root(jac_g, x0, p, bounds, tol: float):
    """Newton's method from ``x0`` on the equality rows of a square NLP (as many free variables
    as equality constraints; ``jac_g``: (x, p) -> (g, dense dg/dx)): (last point, g there,
    steps, why it failed or None). It succeeds if the residual falls at every step, to ``tol``,
    at a point inside every bound and inequality: the Jacobian being regular there, that root
    is the only feasible point of the NLP near it, so its local optimum whatever the objective."""
    lbx, ubx, lbg, ubg = bounds
    free, eq = np.flatnonzero(lbx < ubx), np.flatnonzero(lbg == ubg)
    x, last = np.array(x0, dtype=float), np.inf
    for steps in range(NEWTON_ITERATIONS + 1):
        g, J = jac_g(x, p)
        r = g[eq] - lbg[eq]
        size = np.max(np.abs(r))
        if not size < last:  # growing, or not finite
            return x, g, steps, f"the residual grew at step {steps} ({size:.2e})"
        if size <= tol:
            inside = np.all(_excess(g, lbg, ubg) <= tol) and np.all((x >= lbx) & (x <= ubx))
            return x, g, steps, None if inside else "the root lies outside the bounds"
        if steps == NEWTON_ITERATIONS:
            break
        try:
            x[free] -= np.linalg.solve(J[np.ix_(eq, free)], r)
        except np.linalg.LinAlgError:
            return x, g, steps, f"singular Jacobian at step {steps}"
        last = size
    return x, g, steps, f"residual {size:.2e} after {steps} steps"


def degrees_of_freedom_of(problem, takeoff: str) -> int:
    """Free variables minus equality constraints of the problem's NLP with the fixed guard
    ``takeoff`` (the same for every guard). It depends only on the structure and on whether
    the duty factor is an equality (no variable bound is ever an equality), so it is counted
    once per pair."""
    posed = as_posed(problem)
    key = posed.key(takeoff)
    duty = posed.problem.gait.duty_factor
    pair = (key, duty is not None and duty.target is not None)
    if pair not in _DEGREES_OF_FREEDOM:
        _DEGREES_OF_FREEDOM[pair] = degrees_of_freedom(*posed.bounds(build_nlp(key)))
    return _DEGREES_OF_FREEDOM[pair]


_DEGREES_OF_FREEDOM: dict = {}  # (Key, duty factor an equality) -> degrees of freedom


def square(problem, takeoff: str) -> bool:
    """Is the problem's NLP with the fixed guard ``takeoff`` square (as many free variables as
    equality constraints, nothing left to optimise)? The same for every guard."""
    return degrees_of_freedom_of(problem, takeoff) == 0


def solve_newton(problem, takeoff: str, start: Iterate) -> RawSolve:
    """Newton's method (``newton_root``) on a square NLP, take-off guard ``takeoff`` held
    fixed, from ``start``: converged, or not, at its last point."""
    posed = as_posed(problem)
    problem = posed.problem
    key, nlp, bounds, x0, p = _posed(posed, takeoff, start)
    library = codegen.library(key)
    t0 = time.perf_counter()
    with np.errstate(all="ignore"), interrupt_on_return():
        x, g, steps, failure = newton_root(
            _constraint_jacobian(key, library), x0, p, bounds, problem.solver.tolerance
        )
        f = float(_nlp_function(key, library, "nlp_f")(x, p))
    return _raw_solve(
        nlp,
        posed,
        takeoff,
        p,
        bounds,
        library is not None,
        x,
        g,
        f,
        NEWTON_STATUS if failure is None else f"Newton's method failed: {failure}",
        converged=failure is None,
        iterations=steps,
        solve_time_s=time.perf_counter() - t0,
        method="newton",
        hessian="none",
    )


def solve_nlp(
    problem,
    takeoff: str,
    start: Iterate,
    epsilon: float = 0.0,
    max_wall_time_s: float | None = None,
    max_iterations: int | None = None,
    warm: bool = False,
) -> RawSolve:
    """One IPOPT solve of the problem with take-off strategy ``takeoff`` from ``start``
    (``warm``: a solved neighbour's gait; ``max_iterations``: a budget below
    ``solver.max_iterations``)."""
    posed = as_posed(problem)
    problem = posed.problem
    key, nlp, bounds, x0, p = _posed(posed, takeoff, start, epsilon)
    wall = problem.solver.max_wall_time_s if max_wall_time_s is None else max_wall_time_s
    options = _ipopt_options(problem, warm and degrees_of_freedom(*bounds) == 0)
    library = codegen.library(key)
    solver, limits = _solver(key, tuple(sorted(options.items())), library)
    limits.arm(wall, max_iterations)
    t0 = time.perf_counter()
    with np.errstate(all="ignore"), interrupt_on_return():
        res = solver(x0=x0, p=p, lbx=bounds[0], ubx=bounds[1], lbg=bounds[2], ubg=bounds[3])
    elapsed = time.perf_counter() - t0
    stats = solver.stats()
    x, g = np.asarray(res["x"]).ravel(), np.asarray(res["g"]).ravel()
    status = stats.get("return_status", "unknown")
    if limits.out_of_iterations:
        status = f"Maximum_Iterations_Exceeded (warm-start budget {max_iterations})"
    else:
        status = _restoration_limit(status, int(stats.get("iter_count", 0)), options)
    finite = np.all(np.isfinite(x)) and np.all(np.isfinite(g))
    return _raw_solve(
        nlp,
        posed,
        takeoff,
        p,
        bounds,
        library is not None,
        x,
        g,
        float(res["f"]),
        status if finite else "nan_or_inf_in_evaluation",
        converged=finite and _converged(status, g, bounds, problem.solver.tolerance),
        iterations=int(stats.get("iter_count", 0)),
        solve_time_s=elapsed,
        method="ipopt",
        hessian=options["hessian_approximation"],
        out_of_budget=limits.out_of_iterations,
    )


def _restoration_limit(status: str, iterations: int, options: dict) -> str:
    """IPOPT's ``status``, saying so when its restoration phase used up ``max_resto_iter``
    (IPOPT then says Maximum_Iterations_Exceeded before ``max_iter`` iterations)."""
    if status != "Maximum_Iterations_Exceeded" or iterations >= options["max_iter"]:
        return status
    return (
        f"Maximum_Iterations_Exceeded (restoration phase: {options['max_resto_iter']} "
        f"successive iterations)"
    )


#: IPOPT's acceptable level is accepted as converged (and the certificate then decides) when no
#: constraint is violated by more than this multiple of ``solver.tolerance``: IPOPT stops there
#: where the constraint Jacobian is nearly rank-deficient (3e-10 against 1e-10 has been seen),
#: while its own acceptable constraint violation (1e-2) is far too loose for a duty-factor target
ACCEPTABLE_VIOLATION_FACTOR = 100.0
ACCEPTABLE = "Solved_To_Acceptable_Level"


def _converged(status: str, g, bounds, tolerance: float) -> bool:
    """Did IPOPT converge: ``Solve_Succeeded``, or its acceptable level with every constraint
    within ``ACCEPTABLE_VIOLATION_FACTOR`` x ``tolerance``?"""
    if status == "Solve_Succeeded":
        return True
    worst = float(np.max(_excess(g, bounds[2], bounds[3]), initial=0.0))
    return status == ACCEPTABLE and worst <= ACCEPTABLE_VIOLATION_FACTOR * tolerance


def _raw_solve(
    nlp: NLP,
    posed: PosedProblem,
    takeoff: str,
    p,
    bounds,
    compiled: bool,
    x,
    g,
    f: float,
    status: str,
    **fields,
) -> RawSolve:
    """The ``RawSolve`` of a solver's final point ``x`` (scaled) with constraint values ``g``
    and objective ``f``; ``fields``: what the solver said."""
    parts = nlp.layout.unpack(x * nlp.scale)
    duty, guard_values = nlp.outputs(x, p)
    guards = tuple(np.asarray(guard_values).ravel())
    guard_name = takeoff if takeoff != "mpcc" else GUARD_NAMES[int(np.argmin(guards))]
    return RawSolve(
        key=nlp.key,
        iterate=_iterate_at(nlp, posed, x, guard_name),
        objective=f,
        ipopt_status=status,
        build_time_s=nlp.build_time_s,
        violations=violations(nlp, g, bounds[2], bounds[3]),
        lam=tuple(parts["lam"]) if nlp.layout.n_lam else None,
        takeoff_guards=guards,
        duty_factor=float(duty),
        compiled=compiled,
        **fields,
    )


def _iterate_at(nlp: NLP, posed: PosedProblem, x, guard: str) -> Iterate:
    """The iterate of the scaled decision vector ``x`` of ``nlp`` (take-off by ``guard``)."""
    parts = nlp.layout.unpack(x * nlp.scale)
    return Iterate(
        X=parts["X"],
        T=parts["T"],
        D=nlp.layout.full_design(parts["D"], posed.design),
        nc=nlp.key.nc,
        U=parts["U"] if nlp.layout.n_u else None,
        takeoff=guard,
    )


def solve_least_violation(problem, takeoff: str, start: Iterate) -> tuple[Fit, Iterate]:
    """The least-violation fit (``least_violation``) of the NLP with the fixed guard
    ``takeoff`` from ``start``: its verdict and its last point, as an iterate."""
    posed = as_posed(problem)
    key, nlp, bounds, x0, p = _posed(posed, takeoff, start)
    jac_g = _constraint_jacobian(key, codegen.library(key))
    with np.errstate(all="ignore"), interrupt_on_return():
        fit = least_violation(jac_g, x0, p, bounds, posed.problem.solver.tolerance)
    return fit, _iterate_at(nlp, posed, fit.x, takeoff)


def solve_mpcc(problem, start: Iterate, deadline: float) -> RawSolve:
    """Scholtes homotopy eps -> 0 on the take-off complementarity, then a fixed-guard polish
    with the guard whose multiplier won (exact complementarity, smooth NLP)."""
    problem = as_posed(problem)
    steps, it = [], start
    for eps in MPCC_EPSILONS:
        steps.append((f"mpcc eps={eps:g}", solve_nlp(problem, "mpcc", it, eps, _left(deadline))))
        if not steps[-1][1].converged:
            break
        it = steps[-1][1].iterate
    last = steps[-1][1]
    if last.converged:
        guard = GUARD_NAMES[int(np.argmax(last.lam))]
        steps.append(
            (f"polish {guard}", solve_nlp(problem, guard, last.iterate, 0.0, _left(deadline)))
        )
    return _combined(steps)


def _left(deadline: float) -> float:
    return max(deadline - time.perf_counter(), 1e-3)


def _combined(steps) -> RawSolve:
    """The last of a sequence of solves, with the sequence's iterations, time and history."""
    last = steps[-1][1]
    return replace(
        last,
        iterations=sum(r.iterations for _, r in steps),
        solve_time_s=sum(r.solve_time_s for _, r in steps),
        history=tuple((name, r.ipopt_status, r.iterations) for name, r in steps),
    )


def run_strategy(
    problem,
    strategy: str,
    start: Iterate,
    deadline: float,
    warm_budget: int | None = None,
    method: str = "ipopt",
) -> RawSolve:
    """Solve with one strategy (a fixed guard, or the MPCC homotopy with polish) by ``method``
    ("ipopt", or "newton": a fixed guard of a square NLP); a ``warm_budget`` (IPOPT iterations)
    marks a start from a solved neighbour. ``problem``: a problem or a posed problem."""
    if method == "newton":
        return _combined([(f"newton {strategy}", solve_newton(problem, strategy, start))])
    if strategy == "mpcc":
        return solve_mpcc(problem, start, deadline)
    return _combined(
        [
            (
                f"fixed {strategy}",
                solve_nlp(
                    problem,
                    strategy,
                    start,
                    0.0,
                    _left(deadline),
                    warm_budget,
                    warm=warm_budget is not None,
                ),
            )
        ]
    )
