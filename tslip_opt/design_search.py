"""Design optimisation over every take-off branch, checked against a scan.

An NLP with its take-off guard fixed only sees the branch of gaits that end on that guard, and
a local optimiser started on one branch stops where that branch ends (a corner, where another
guard reaches zero at take-off), even when the neighbouring branch goes on downhill. So a design
problem (a free design parameter the gait equations leave free: the NLP has degrees of freedom)
is solved as follows:

1. the problem as posed (its start, every strategy: today's single solve);
2. a coarse scan of the free design parameters (13 values of one, or a small Latin hypercube of
   several), each value fixed and its gait found by continuation from the previous one, any
   take-off guard: one certified gait per value and branch, cheap with warm (Newton) solves;
3. a local optimisation on each branch the scan met, from that branch's best scan gaits (its
   local minima along the scan), with that branch's guard held;
4. the best certified local optimum is reported, with every local optimum found
   (``optimisation.local_optima``) and the scan as a check: a scan gait that beats the reported
   optimum by more than ``CHECK_TOLERANCE`` (relative) is named in the result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from . import design_parameters as dp
from . import solver as sv
from . import strategy
from .model import GUARD_NAMES
from .posed import as_posed

#: scan values of a single free design parameter (bounds included)
SCAN_POINTS = 13
#: a scan gait better than the reported optimum by more than this (relative) fails the check
CHECK_TOLERANCE = 1e-6
#: design parameters in the order they are scanned: the VP and leg design first, then the
#: gait's own balance pair (``design_parameters``: scan_priority)
SCAN_PREFERENCE = tuple(p.name for p in sorted(dp.DESIGN, key=lambda p: p.scan_priority))
#: IPOPT iterations of a scan point (feasible points from the built-in guess take 5-40, a
#: verdict of local infeasibility 25-55; a point that needs more is left out of the scan)
SCAN_MAX_ITERATIONS = 80
#: two local optima closer than this in every scaled design value are one
SAME_OPTIMUM = 1e-4
#: duplicates' objective values this close (relative) differ by rounding only
SAME_VALUE = 1e-12


@dataclass(frozen=True)
class Candidate:
    """A certified gait met by the search: where it came from, its value and design."""

    origin: str  # "problem", "scan point <i>", or "branch <guard> from scan point <i>"
    solution: object  # solution.Solution
    value: float  # the objective's physical value (see ``objective_value``)

    @property
    def takeoff(self) -> str:
        return self.solution.raw.iterate.takeoff

    def design(self, names) -> dict:
        """The candidate's values of the design parameters ``names`` (spec units)."""
        values = dp.file_values(self.solution.raw.iterate.D)
        return {name: values[name] for name in names}


def scanned_parameters(problem) -> tuple[str, ...]:
    """The free design parameters to scan: as many as the NLP has degrees of freedom, the VP
    and leg design first; () when the gait equations leave nothing free (a square NLP) or
    the VP torque is not the exact one (its torque controls are free too). ``problem``: a
    problem or a posed problem."""
    posed = as_posed(problem)
    problem = posed.problem
    if problem.vp.mode != "exact":
        return ()
    free = [name for name in SCAN_PREFERENCE if getattr(problem.free, name) is not None]
    dof = sv.degrees_of_freedom_of(posed, _guards(problem)[0]) if free else 0
    return tuple(free[: max(dof, 0)])


def _guards(problem) -> tuple[str, ...]:
    """The take-off guards the search may end a stance on."""
    choice = problem.solver.takeoff
    return strategy.GUARD_PREFERENCE if choice in ("auto", "mpcc") else (choice,)


def objective_value(solution) -> float:
    """The weighted objective of a certified gait (``Solution.objective_value``: each term
    re-evaluated on its re-simulated step); the NLP's value for a gait the analysis did not
    evaluate."""
    value = solution.objective_value()
    return float(solution.raw.objective) if value is None else value


def scan_values(problem, names) -> list[dict]:
    """The scan's design points (spec units), in continuation order: ``SCAN_POINTS`` values of
    one parameter, or a Latin hypercube of ``4 k + 5`` points of ``k`` ordered nearest first."""
    bounds = [getattr(problem.free, name) for name in names]
    if len(names) == 1:
        b = bounds[0]
        return [{names[0]: float(v)} for v in np.linspace(b.min, b.max, SCAN_POINTS)]
    from scipy.stats import qmc

    unit = qmc.LatinHypercube(d=len(names), seed=0).random(4 * len(names) + 5)
    order, rest = [0], list(range(1, len(unit)))
    while rest:  # a nearest-neighbour chain, so that each point starts from a close one
        nxt = min(rest, key=lambda j: float(np.sum((unit[j] - unit[order[-1]]) ** 2)))
        order.append(nxt)
        rest.remove(nxt)
    return [
        {n: float(b.min + u[i] * (b.max - b.min)) for i, (n, b) in enumerate(zip(names, bounds))}
        for u in unit[order]
    ]


def fixed_design(problem, values: dict):
    """The problem with the design parameters ``values`` (spec units) fixed, the stability
    analysis off and at most ``SCAN_MAX_ITERATIONS`` IPOPT iterations."""
    changes = {
        "solver.max_iterations": min(SCAN_MAX_ITERATIONS, problem.solver.max_iterations),
        "analysis.stability": False,
    }
    for name, value in values.items():
        changes[dp.BY_NAME[name].path] = value
        changes[f"free.{name}"] = None
    return problem.replace(changes)


def exact_twin(problem):
    """The problem with the exact VP torque instead of a ``free`` one, stability analysis off:
    the gait a free-torque solve starts from (``free_torque``)."""
    return problem.replace({"vp.mode": "exact", "analysis.stability": False})


def scan(problem, names, solve_start, deadline: float) -> list[Candidate]:
    """Certified gaits of the design points ``scan_values``, in their order: each solved by
    continuation from the previous point's gait (any take-off guard), else from the built-in
    guess."""
    found, previous = [], None
    for i, values in enumerate(scan_values(problem, names)):
        if time.perf_counter() >= deadline:
            break
        sol = _scan_point(fixed_design(problem, values), previous, solve_start, deadline)
        previous = sol.raw.iterate if sol.success else None
        if sol.success:
            found.append(Candidate(f"scan point {i}", sol, objective_value(sol)))
    return found


def _scan_point(case, previous, solve_start, deadline: float):
    """One scan point's gait: from the previous point's gait, else the built-in guess."""
    starts = ([(previous, False)] if previous is not None else []) + [
        (sv.default_iterate(case), True)
    ]
    for start, thorough in starts:
        sol = solve_start(
            case, start, deadline, thorough, previous.takeoff if previous is not None else None
        )
        if sol.success:
            break
    return sol


def branch_seeds(points: list[Candidate]) -> list[Candidate]:
    """Per take-off branch, the scan gaits that start its local optimisation: the local minima
    of the objective along the scan, best first."""
    seeds = []
    for guard in GUARD_NAMES:
        branch = [c for c in points if c.takeoff == guard]
        v = [c.value for c in branch]
        minima = [
            c
            for k, c in enumerate(branch)
            if (k == 0 or v[k] <= v[k - 1]) and (k == len(v) - 1 or v[k] <= v[k + 1])
        ]
        seeds += sorted(minima, key=lambda c: c.value)
    return seeds


def optimise_branches(problem, points, solve_start, deadline: float) -> list[Candidate]:
    """Local optima of the design problem from each branch seed, its take-off guard held."""
    out = []
    for seed in branch_seeds(points):
        if time.perf_counter() >= deadline:
            break
        held = problem.replace({"solver.takeoff": seed.takeoff})
        sol = solve_start(held, seed.solution.raw.iterate, deadline, True, None)
        if sol.success:
            # the result belongs to the problem as posed (with its strategy), not the held copy
            sol = replace(sol, problem=problem)
            out.append(
                Candidate(f"branch {seed.takeoff} from {seed.origin}", sol, objective_value(sol))
            )
    return out


def distinct_optima(candidates: list[Candidate], names) -> list[Candidate]:
    """The candidates with duplicates (same guard, same design to ``SAME_OPTIMUM`` of the
    bound widths) removed, best first; of duplicates whose values differ only by rounding
    (``SAME_VALUE``) the first listed is kept (the problem's own solve before its copies)."""
    listed, out = {id(c): i for i, c in enumerate(candidates)}, []
    for c in sorted(candidates, key=lambda c: c.value):
        k = next(
            (k for k, o in enumerate(out) if c.takeoff == o.takeoff and _close(c, o, names)), None
        )
        if k is None:
            out.append(c)
        elif abs(c.value - out[k].value) <= SAME_VALUE * max(1.0, abs(out[k].value)) and (
            listed[id(c)] < listed[id(out[k])]
        ):
            out[k] = c
    return out


def _close(a: Candidate, b: Candidate, names) -> bool:
    widths = {n: getattr(a.solution.problem.free, n) for n in names}
    da, db = a.design(names), b.design(names)
    return all(abs(da[n] - db[n]) <= SAME_OPTIMUM * (w.max - w.min) for n, w in widths.items())


def search(problem, first, names, solve_start, deadline: float):
    """The best certified optimum of a design problem over every take-off branch (module
    docstring); ``first`` is the problem's own solve (step 1)."""
    t0 = time.perf_counter()
    points = scan(problem, names, solve_start, deadline)
    optima = [Candidate("problem", first, objective_value(first))] if first.success else []
    optima = distinct_optima(
        optima + optimise_branches(problem, points, solve_start, deadline), names
    )
    report = _search_record(names, points, optima, time.perf_counter() - t0)
    if not optima:
        return first.with_status(
            first.status, first.message + "; " + report["summary"], optimisation=report
        )
    best = optima[0].solution
    return best.with_status(
        best.status, f"{best.message}; {report['summary']}", optimisation=report
    )


def _search_record(names, points: list[Candidate], optima: list[Candidate], seconds: float) -> dict:
    """The ``optimisation`` section of solution.json: what was searched and what was found."""
    branches = sorted({c.takeoff for c in points + optima})
    best = optima[0].value if optima else None
    beaten = [
        c for c in points if best is not None and c.value < best - CHECK_TOLERANCE * abs(best)
    ]
    summary = (
        f"best of {len(optima)} local optima over {len(branches)} take-off "
        f"branch{'es' if len(branches) != 1 else ''} ({', '.join(branches) or 'none'}), "
        f"checked against a scan of {len(points)} certified gaits"
    )
    if beaten:
        worst = min(beaten, key=lambda c: c.value)
        summary += (
            f"; CHECK FAILED: the scan gait at {worst.design(names)} ({worst.takeoff}) "
            f"has {worst.value:.6g} < {best:.6g}"
        )
    return {
        "parameters": list(names),
        "summary": summary,
        "best_value": best,
        "local_optima": [
            {
                "value": c.value,
                "design": c.design(names),
                "takeoff_condition": c.takeoff,
                "origin": c.origin,
            }
            for c in optima
        ],
        "scan": [
            {"value": c.value, "design": c.design(names), "takeoff_condition": c.takeoff}
            for c in points
        ],
        "check": {
            "passed": not beaten,
            "tolerance": CHECK_TOLERANCE,
            "better_scan_gaits": [
                {"value": c.value, "design": c.design(names), "takeoff_condition": c.takeoff}
                for c in beaten
            ],
        },
        "search_time_s": seconds,
    }


def free_torque(problem, start, solve_start, deadline: float):
    """A ``free`` hip torque (the VP torque plus a free correction, no focus) started from the
    certified gait of the exact VP torque of the same design, which its NLP contains at zero
    correction, and from ``start`` if given; the better certified result, checked to be no
    worse than that VP gait (so that it bounds the design it is compared with)."""
    twin = exact_twin(problem)
    vp = solve_start(twin, sv.default_iterate(twin), deadline, True, None)
    starts = [start] if start is not None else []
    starts += [vp.raw.iterate] if vp.success else [sv.default_iterate(problem)] * (start is None)
    results = [solve_start(problem, it, deadline, True, None) for it in starts]
    certified = [r for r in results if r.success]
    best = min(certified, key=objective_value) if certified else results[0]
    value = objective_value(best) if best.success else None
    if not vp.success:
        record = {
            "summary": f"no gait of the exact VP torque to start from ({vp.status})",
            "value": value,
        }
        return best.with_status(
            best.status, f"{best.message}; {record['summary']}", optimisation=record
        )
    vp_value = objective_value(vp)
    passed = value is not None and value <= vp_value + CHECK_TOLERANCE * abs(vp_value)
    summary = (
        f"free torque {value:.6g} against {vp_value:.6g} for the exact VP torque of this design"
        if value is not None
        else f"no certified free-torque gait (exact VP torque: {vp_value:.6g})"
    )
    if value is not None and not passed:
        summary += "; CHECK FAILED: the VP gait it started from is better"
    record = {
        "summary": summary,
        "value": value,
        "check": {"passed": passed, "tolerance": CHECK_TOLERANCE},
        "vp_gait": {
            "value": vp_value,
            "takeoff_condition": vp.raw.iterate.takeoff,
            "design": dp.file_values(vp.raw.iterate.D),
        },
    }
    return best.with_status(best.status, f"{best.message}; {summary}", optimisation=record)
