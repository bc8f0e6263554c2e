"""Continuation of a certified gait in one problem parameter (``continue_branch``): a branch of
gaits by pseudo-arclength continuation of the square gait system (``gait_system``,
``arclength``), every point re-solved by Newton's method at its parameter and certified like
``solve``'s gaits; folds located, guard switches and other ends of the branch reported."""

from __future__ import annotations

from collections import deque
from contextlib import closing
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
from pydantic import ValidationError

from . import design_parameters as dp
from . import solver as sv
from .api import solve as solve_problem
from .arclength import (
    Settings,
    SquareSystem,
    correct,
    locate_zero,
    on_segment,
    start_tangent,
    switch_branch,
    trace,
)
from .errors import SpecError, TslipError
from .gait_system import GUARD_BLOCKS, PARAMETERS, GaitSystem, gait_system, parameter_value
from .iterate import Iterate
from .model import PARAM_NAMES, STATE_NAMES
from .period_two import (
    TwoStrideSystem,
    certified_gait,
    certified_strides,
    guard_values,
    lowest_guard,
    period_doubling,
    strides_of,
    switched_guard,
    system_at,
    two_stride_system_at,
)
from .posed import pose, structure_key
from .simulate import leg_state, vp_position
from .solution import Solution
from .spec import ContinuationSpec, format_validation_error
from .stability import gait_stability
from .transcription import build_nlp
from .workers import WorkerLost, Workers, usable_cores

#: default first step of each parameter, in its units
DEFAULT_STEPS = {
    "gait.speed": 0.1,
    "gait.duty_factor.target": 0.01,
    "gait.touchdown_angle_deg": 0.5,
    "model.damping": 100.0,
    "model.leg_stiffness": 500.0,
    "model.hip_to_com": 0.01,
    "vp.radius": 0.02,
    "vp.angle_deg": 1.0,
}
DIRECTIONS = {"up": 1, "down": -1}


def certified_point(problem, takeoff: str, start: Iterate) -> Solution:
    """Newton's method on the square gait system of ``problem`` (guard ``takeoff``) from
    ``start``, then the certificate, analysis and Floquet multipliers, as ``solve`` does:
    ``success`` only when Newton converged and the certificate passed."""
    raw = sv.solve_newton(problem, takeoff, start)
    sol = Solution(problem, raw)
    if not raw.converged:
        worst = "; ".join(
            f"{label} by {amount:.2e}"
            for label, amount in raw.violations[:2]
            if amount > problem.solver.tolerance
        )
        return sol.with_status(
            "not_converged",
            raw.ipopt_status
            + _outside_bounds(problem, raw)
            + (f" (violated: {worst})" if worst else ""),
        )
    sol = certified_gait(sol, takeoff)
    if sol.success and problem.analysis.stability:
        sol = sol.with_status(sol.status, sol.message, stability=gait_stability(sol))
    return sol


def _outside_bounds(problem, raw) -> str:
    """Which bounds of the states, durations and design values the last point of ``raw`` lies
    outside, in physical units (e.g. the CoM at midstance below 0.2 l0: the leg compressed
    beyond the NLP's box)."""
    nlp = build_nlp(raw.key)
    lbx, ubx, _, _ = pose(problem).bounds(nlp)
    it = raw.iterate
    names = [f"{s} at stance node {k}" for k in range(len(it.X)) for s in STATE_NAMES]
    names += ["compression time", "decompression time", "flight time"]
    names += [f"design {n}" for n in nlp.layout.free_design]
    values = np.r_[it.X.ravel(), it.T, it.D[nlp.layout.design_index]]  # the layout's first blocks
    lo, hi = (b[: len(values)] * nlp.scale[: len(values)] for b in (lbx, ubx))
    out = [
        f"{names[i]} = {values[i]:.4g} outside [{lo[i]:.4g}, {hi[i]:.4g}]"
        for i in np.flatnonzero((values < lo) | (values > hi))[:3]
    ]
    return f" ({'; '.join(out)})" if out else ""


def guard_switch(sol: Solution) -> bool:
    """Does the failure of ``sol`` show a take-off guard switch: Newton's root leaves a guard's
    inequality, or the re-simulation takes off by another guard or crosses a guard in stance?"""
    if not sol.raw.converged:
        return any(label.startswith(GUARD_BLOCKS) for label, _ in sol.raw.violations)
    return any(f.startswith(("take-off by", "guard ")) for f in sol.verification["failures"])


@dataclass(frozen=True)
class BranchPoint:
    """One point of a branch: its parameter value, its solved and certified gait, and for a
    located special point its type (``special``: "fold", "singular" (a branch point),
    "stability", "guard_switch", "bound", "vp_region") with a
    bound on its parameter's error."""

    parameter: float
    solution: Solution
    special: str | None = None
    parameter_error: float | None = None
    note: str | None = None  # what the special point is (e.g. which guards switch)
    heading: int = 0  # the sign of d(parameter)/d(arclength) here, walking outwards (0: start)
    held: dict | None = None  # past a bound: the problem changes holding it (``_hold``)
    branch: int = 0  # 0: the branch walked; k: the k-th branch switched onto (``Offshoot``)
    second: Solution | None = None  # of a period-2 gait: its second stride (``solution``: first)
    switched_to: tuple = ()  # at a branch point or period doubling: the branches switched onto


@dataclass(frozen=True)
class Offshoot:
    """A branch switched onto at a special point of the branch walked: its number, period (1:
    Keller's switch at a branch point; 2: the two-stride gaits at a period doubling), the
    parameter of the branch point it leaves, its side (+1/-1: the two halves of the new
    branch), its points outwards and why it ended."""

    branch: int
    period: int
    switched_at: float
    side: int
    points: tuple
    end: str


@dataclass(frozen=True)
class Branch:
    """A continued branch: its start, the points of each direction in the order walked, and
    why each direction ended."""

    key: str
    start: BranchPoint
    arms: dict  # "up"/"down" -> tuple of BranchPoints, outwards from the start
    ends: dict  # direction -> why it ended
    offshoots: tuple = ()  # the branches switched onto (``Offshoot``), in the order found

    @property
    def points(self) -> tuple:
        """The points in order along the branch: "down" reversed, the start, "up"; then those
        of each branch switched onto, outwards."""
        main = (*reversed(self.arms.get("down", ())), self.start, *self.arms.get("up", ()))
        return (*main, *(p for o in self.offshoots for p in o.points))

    @property
    def special_points(self) -> tuple:
        """The special points (``special_points``) of the branch."""
        return special_points(self.points)

    @property
    def interrupted(self) -> bool:
        """Did a Ctrl-C end it?"""
        return INTERRUPTED in self.ends.values()


#: values where a branch ends: r_VP = 0 (the switch between world-frame VPB and body-frame VPA
#: gaits, with a Jordan pair of unit multipliers there), and where the NLP's structure changes
#: (no damping or no hip offset: the conservative pure SLIP)
SWITCH_VALUES = {"vp.radius": 0.0, "model.damping": 0.0, "model.hip_to_com": 0.0}


def _problem_at(system: GaitSystem, previous: float, lam: float):
    """The problem at ``lam``, or why the branch cannot go there from ``previous`` (a switch
    value in between, a value outside the key's allowed range, another NLP structure)."""
    key, switch = system.key, SWITCH_VALUES.get(system.key)
    if switch is not None and (previous - switch) * (lam - switch) <= 0:
        takeoff = system.takeoff
        at = None if key == "vp.radius" else structure_key(system.problem_at(switch), takeoff)
        if at != system.nlp_key:
            return (
                f"{key} reaches {switch:g}, a switch point (the NLP or the VP's frame "
                f"changes there): continue from a problem on its other side"
            )
    try:
        problem = system.problem_at(lam)
    except SpecError as exc:
        return f"{key} = {lam:.6g} leaves its allowed range ({exc})"
    if structure_key(problem, system.takeoff) != system.nlp_key:
        return f"the NLP structure changes at {key} = {lam:.6g}"
    return problem


def _special_note(key: str, special: str | None, lam: float) -> str | None:
    """What a located point of ``trace`` is beyond its type: a singular point at a switch
    value (r_VP = 0: the Jordan pair of unit multipliers where world-frame VPB and body-frame
    VPA meet) is that degeneracy, not a branch point of the family."""
    switch = SWITCH_VALUES.get(key)
    near = switch is not None and abs(lam - switch) <= 1e-3 * PARAMETERS[key][1]
    if special == "singular" and near:
        return (
            f"at the {key} = {switch:g} switch point: the structural degeneracy there, "
            f"not a branch point of the family"
        )
    return None


@dataclass(frozen=True)
class _Walk:
    """What one direction of a branch walks with: its system, step control, point budget,
    ``to``, progress callback and how many guard switches it may still follow."""

    system: GaitSystem
    settings: Settings
    max_points: int
    to: float | None
    progress: object
    switches: int = 3
    first: tuple | None = None  # the start's gait, its strides (None after a corner: no crossing)
    held: dict | None = None  # the problem changes holding a design variable at its bound
    offshoots: list | None = None  # where the branches switched onto go (None: no switching)
    origin: tuple | None = None  # (point, tangent) to start from, else the system's start
    numbered_from: int = 0  # the branches switched onto before (a resumed branch's)
    jobs: int = 1  # processes computing the points' gaits (> 1: forked workers, ``_gaits``)


INTERRUPTED = "interrupted (Ctrl-C)"
BUDGET = "the point budget (--max-points) is used up"
NOT_STARTED = "not started (a Ctrl-C ended the run before it)"
WORKER_LOST = (
    "a worker process computing the points' gaits died (run again to resume; --jobs 1 "
    "computes them in this process)"
)
STOPPED = (INTERRUPTED, WORKER_LOST)  # ends that end the whole run, not only their direction
RESUMABLE = (*STOPPED, BUDGET, NOT_STARTED)  # ends after which a branch can go on


def _walk(walk: _Walk, direction: int) -> tuple[list, str]:
    """The points of one direction of the branch and why it ended (Ctrl-C ends it too, the
    points computed kept)."""
    points = []
    try:
        return _walk_into(walk, direction, points)
    except KeyboardInterrupt:
        return points, INTERRUPTED
    except WorkerLost:
        return points, WORKER_LOST
    except (RuntimeError, TslipError) as exc:  # e.g. no corrected point near a special point
        return points, f"stopped after {walk.system.key} = {_last(walk, points):.6g}: {exc}"


def _last(walk: _Walk, points: list) -> float:
    """The parameter of the last point of a walk (its start when there is none)."""
    return points[-1].parameter if points else walk.system.lam0


def _gait_at(system, y, problem=None, lam: float | None = None) -> tuple:
    """The certified gait at the branch point ``y`` of ``system``, one ``Solution`` per
    stride: re-solved by Newton's method at ``lam`` (default: y's parameter; ``problem``: the
    problem there), or for the two-stride system (``period_two``) both strides re-simulated
    as the corrector left them (``certified_strides``)."""
    lam = system.square().parameter(y) if lam is None else lam
    if isinstance(system, TwoStrideSystem):
        return certified_strides(system, y, lam)
    problem = system.problem_at(lam) if problem is None else problem
    return (certified_point(problem, system.takeoff, system.iterate(y[:-1], lam)),)


def _point(lam, gait, special=None, error=None, note=None, heading=0, held=None) -> BranchPoint:
    """The ``BranchPoint`` of the gait ``gait`` (its strides) at ``lam``: a period-2 gait's
    first stride marked not certified when only its second fails."""
    first, second = gait[0], gait[1] if len(gait) == 2 else None
    if second is not None and first.success and not second.success:
        first = first.with_status("not_certified", f"stride 2: {second.message}")
    return BranchPoint(lam, first, special, error, note, heading, held, second=second)


def _start(walk: _Walk, direction: int, points: list):
    """The point, tangent and gait a walk starts from: the system's start, or its ``origin``
    (the first point of a branch switched onto: certified and appended to ``points``); or why
    it ends there (that point is not certified, or the start is at or past ``to``)."""
    system, square = walk.system, walk.system.square()
    if walk.origin is None and walk.to == system.lam0:  # a resumed walk's outermost point
        return f"reached {system.key} = {walk.to:g}"
    if walk.origin is None:
        y = square.point(system.u0, system.lam0)
        return y, start_tangent(square, y, direction), walk.first
    y, t = walk.origin
    lam = square.parameter(y)
    if walk.to is not None and (lam - walk.to) * (system.lam0 - walk.to) <= 0:
        return (
            f"its first point ({system.key} = {lam:.6g}) lies at or past {system.key} = {walk.to:g}"
        )
    gait = _gait_at(system, y)
    _commit(walk, points, [_point(lam, gait, heading=_sign(t), held=walk.held)])
    sol = points[-1].solution
    if not sol.success:
        return f"{system.key} = {lam:.6g}: {sol.status}: {sol.message}"
    return y, t, gait


@dataclass(frozen=True)
class _Step:
    """An event of ``trace`` with what the walk reads of it before its gait: the parameter
    (``to`` where the step passes it, ``past``) and the problem there, or why the branch
    cannot go there (``_problem_at``)."""

    event: object
    lam: float | None = None
    past: bool = False
    problem: object = None


def _steps(walk: _Walk, events, y):
    """The ``_Step`` of each event of ``trace`` (from the point ``y``), the parameter before
    each one that of the last accepted point; the last one the first that ends the walk
    whatever its gait (the trace's end, ``to`` passed, a problem that cannot be posed)."""
    system, square = walk.system, walk.system.square()
    before = y
    for event in events:
        if event.kind == "end":
            yield _Step(event)
            return
        lam, at = square.parameter(event.y), square.parameter(before)
        past = walk.to is not None and (lam - walk.to) * (at - walk.to) <= 0
        if past:
            event, lam = _at_to(walk, before, event), walk.to
        problem = _problem_at(system, at, lam)
        yield _Step(event, lam, past, problem)
        if past or isinstance(problem, str):
            return
        if event.kind == "point":
            before = event.y


def _at_to(walk: _Walk, y0, event):
    """The event of a step from the point ``y0`` past ``to``: as it is for the one-stride
    system (its gait is re-solved at ``to``, ``_gait_at``); for the two-stride system, whose
    strides are read off the corrected point, its point moved onto ``to`` by the corrector
    with the parameter held there, from the point of the segment at ``to``."""
    if not isinstance(walk.system, TwoStrideSystem):
        return event
    square = walk.system.square()
    lam0, lam1 = square.parameter(y0), square.parameter(event.y)
    guess = y0 + (walk.to - lam0) / (lam1 - lam0) * (event.y - y0)
    guess[-1] = walk.to / square.p_scale
    y = _held_at(square, guess, walk.settings)
    if isinstance(y, str):
        raise RuntimeError(f"no two-stride gait at {walk.system.key} = {walk.to:g}: {y}")
    return replace(event, y=y)


def _held_at(square: SquareSystem, guess, settings: Settings):
    """The point of ``square`` at the parameter of the branch point ``guess`` (held there:
    the corrector's hyperplane), corrected from ``guess``; or why the corrector failed."""
    held = np.zeros(len(guess))
    held[-1] = 1.0
    c = correct(square, guess, held, settings)
    return c.y if c.failure is None else c.failure


def _gaits(walk: _Walk, steps):
    """Each ``_Step`` with its certified gait (None where there is none to compute), in
    order: computed here one after the other (``jobs`` 1), or by this process and ``jobs`` - 1
    forked workers a few steps ahead while this process corrects the next ones
    (``_gaits_ahead``); a step's failure (an exception) raised where it comes in order."""
    gait = partial(_step_gait, walk.system)
    if walk.jobs <= 1:
        for step in steps:
            yield step, gait(step)
        return
    with Workers(gait, walk.jobs - 1) as workers:
        yield from _gaits_ahead(workers, steps, gait)


def _step_gait(system, step: _Step) -> tuple | None:
    """The certified gait of a ``_Step`` (``_gait_at``), None where the walk ends anyway."""
    if step.event.kind == "end" or isinstance(step.problem, str):
        return None
    return _gait_at(system, step.event.y, step.problem, step.lam)


#: calls handed to each worker ahead (one under way, one queued: it does not wait for the next)
QUEUED = 2
#: the steps this process computes ahead while the oldest step's worker has not answered
LOCAL_AHEAD = 3


def _gaits_ahead(workers: Workers, steps, gait):
    """``_gaits`` on ``workers`` and this process: each step corrected here goes to a worker
    with fewer than ``QUEUED`` calls, else its ``gait`` is computed here at once, and while
    the oldest step's worker has not answered this process corrects and computes up to
    ``LOCAL_AHEAD`` more; that far ahead it computes the oldest step itself (its worker's
    answer dropped), so it never waits for a worker that another program keeps off its core.
    The steps after the walk's end are dropped, unseen. A failure of ``steps`` (the corrector)
    or of a gait computed here is raised in its turn, after the steps before it."""
    ahead, depth, done = deque(), QUEUED * workers.count + 1, False
    while True:
        while not done and len(ahead) < depth + LOCAL_AHEAD * _waiting(workers, ahead):
            step = _next(steps)
            done = step is None or isinstance(step, Exception)
            if step is None:
                break
            if isinstance(step, Exception):
                ahead.append((None, _raising(step), None))
            elif workers.least_busy() < QUEUED:
                ticket = workers.submit(step)
                ahead.append((step, partial(workers.result, ticket), ticket))
            else:
                ahead.append((step, _outcome(gait, step), None))
        if not ahead:
            return
        step, outcome, ticket = ahead.popleft()
        if ticket is not None and not workers.ready(ticket):
            workers.abandon(ticket)  # its worker is behind (a busy core): computed here
            outcome = _outcome(gait, step)
        yield step, outcome()


def _waiting(workers: Workers, ahead) -> bool:
    """Is the oldest step of ``ahead`` one whose worker has not answered yet?"""
    return bool(ahead) and ahead[0][2] is not None and not workers.ready(ahead[0][2])


def _next(steps):
    """The next of ``steps``, None when there is none, the exception that ``next`` raised."""
    try:
        return next(steps, None)
    except Exception as exc:  # noqa: BLE001 - raised in its turn, as the serial walk does
        return exc


def _outcome(fn, *args):
    """``fn(*args)`` computed now, as a call that returns its value or raises its exception."""
    try:
        value = fn(*args)
    except Exception as exc:  # noqa: BLE001 - raised in its turn, as the serial walk does
        return _raising(exc)
    return lambda: value


def _raising(exc: Exception):
    """A call that raises ``exc``."""

    def fail():
        raise exc

    return fail


def _walk_into(walk: _Walk, direction: int, points: list) -> tuple[list, str]:
    """``_walk``, appending to ``points`` as it goes: each accepted point with the special
    points located before it (``_commit``)."""
    square = walk.system.square()
    begun = _start(walk, direction, points)
    if isinstance(begun, str):
        return points, begun
    y, t, first = begun
    walk = replace(walk, origin=None)  # a guard switch or a bound walks on from its own point
    steps = _steps(walk, trace(square, y, t, walk.settings, walk.max_points), y)
    with closing(_gaits(walk, steps)) as walked:
        return _walk_steps(walk, walked, (y, t), (y, first, "point"), points)


def _walk_steps(walk: _Walk, walked, previous, last, points: list) -> tuple[list, str]:
    """``_walk_into`` over the steps of ``walked`` (``_gaits``) from the point ``previous``
    (point, tangent; ``last``: point, gait, event kind)."""
    system, batch = walk.system, []
    for step, gait in walked:
        event, lam, past = step.event, step.lam, step.past
        if event.kind == "end":
            return _commit(walk, points, batch), event.detail
        if isinstance(step.problem, str):
            return _commit(walk, points, batch), step.problem
        turning = _turning(walk, event.y, gait)
        if turning is not None:
            walked.close()  # its workers ended before the walk goes on from here
            return points, _turned(walk, previous, event.y, turning, points, batch)
        special = event.kind if event.kind != "point" and not past else None
        note = _special_note(system.key, special, lam)
        error = event.detail if special else None
        point = _point(lam, gait, special, error, note, _sign(event.t), walk.held)
        sol = point.solution
        if not sol.success:
            ended = f"{system.key} = {lam:.6g}: {sol.status}: {sol.message}"
            return _commit(walk, points, [*batch, point]), ended
        ys, gaits, kinds = (last[0], event.y), (last[1], gait), (last[2], event.kind)
        monitors = _monitors(system, kinds)
        changes = [c for m in monitors if (c := _change(walk, previous, ys, gaits, m)) is not None]
        batch += [*sorted(changes, key=lambda c: (c.parameter - lam) * c.heading), point]
        last = (event.y, gait, event.kind)
        if past:
            return _commit(walk, points, batch), f"reached {system.key} = {walk.to:g}"
        if event.kind == "point":
            _commit(walk, points, batch)
            previous = (event.y, event.t)
    return _commit(walk, points, batch), BUDGET


def _turning(walk: _Walk, y, gait: tuple):
    """Does the gait at the corrected point ``y`` leave the branch's bounds or take-off
    guard: (the bound crossed (``_beyond_bound``) or None, whether its rows hold inside
    their guards, the gait), else None. Newton's solve checks the bounds and guard rows of
    a one-stride gait (its failure shows them); the two-stride corrector does not, so they
    are checked at each of its points (``lowest_guard``)."""
    two = len(gait) == 2
    crossed = two and lowest_guard(walk.system, y)[0] < -walk.system.problem.solver.tolerance
    converged = gait[0].raw.converged and not crossed
    beyond = _beyond_bound(walk.system, y) if not converged or two else None
    failed = [s for s in gait if not s.success]
    seen = crossed or any(guard_switch(s) or _foot_down(s) for s in failed)
    if beyond is None and not seen:
        return None
    return beyond, converged, gait


def _foot_down(sol: Solution) -> bool:
    """Does the certificate of the converged gait ``sol`` fail (only) because the swung foot
    goes below the ground in flight?"""
    failures = (sol.verification or {}).get("failures", ())
    return (
        sol.raw.converged
        and bool(failures)
        and all(f.startswith("foot below ground in flight") for f in failures)
    )


def _turned(walk: _Walk, previous, y, turning: tuple, points: list, batch: list) -> str:
    """Where the gait at the corrected point ``y`` leaves the branch's bounds (``_bound``) or
    take-off guard (``_switch``, ``_certificate_end``; ``turning``: which, ``_turning``):
    ``batch`` committed, the point where it does located, the walk gone on past it where it
    can, and why it ended."""
    beyond, converged, gait = turning
    _commit(walk, points, batch)
    if beyond is not None:
        return _bound(walk, previous, y, beyond, points)
    if not converged:
        return _switch(walk, previous, y, points)
    return _certificate_end(walk, previous, y, gait, points)


def _certificate_end(walk: _Walk, previous, y_fail, gait_fail: tuple, points: list) -> str:
    """The corrected point ``y_fail`` (its gait ``gait_fail``) whose certificate shows a
    guard switch or a swung foot below the ground (in either stride): where the certificate
    starts failing on the segment from ``previous``, located (``_certificate_test``: where
    only the foot fails, on the lowest foot height; else the first of the two along it),
    and what fails just past it (the bracket's far end, its gait kept from the search): a
    guard switch (``_certificate_switch``), else the foot's clearance (``_clearance_end``)."""
    seen = {}  # the gait of each trial point, by its bytes
    only_foot = not any(_shows_guard(s) for s in gait_fail)
    test = partial(_certificate_test, walk.system, only_foot, seen)
    hit, lam, gait = _locate_certified(walk, previous, y_fail, lambda y, t: test(y))
    past = gait_fail if hit.beyond is None else seen[hit.beyond.tobytes()]
    shown = [k for k, s in enumerate(past) if not s.success and _shows_guard(s)]
    if not shown:
        return _clearance_end(walk, (hit, lam, gait), past, points)
    return _certificate_switch(walk, (hit, lam, gait), past[shown[0]], shown[0], points)


def _shows_guard(sol: Solution) -> bool:
    """Does the certificate of the converged gait ``sol`` show another guard?"""
    return sol.raw.converged and guard_switch(sol)


def _certificate_test(system, only_foot: bool, seen: dict, y) -> float:
    """The test function of ``_certificate_end`` at the branch point ``y`` (its gait kept in
    ``seen``): where ``only_foot``, the lowest foot height in flight of either stride (m;
    continuous, so regula falsi converges fast); else +1 where its gait is certified, -1
    where the certificate shows another guard or a swung foot below the ground, in either
    stride (signs only: the guard's side is a jump). A ``TslipError`` for any other
    failure."""
    gait = seen.setdefault(y.tobytes(), _gait_at(system, y))
    failed = [s for s in gait if not s.success]
    if not all(_shows_guard(s) or _foot_down(s) for s in failed):
        raise TslipError(
            f"locating where the certificate fails: {failed[0].status}: {failed[0].message}"
        )
    if only_foot:
        return min(_clearance(s) for s in gait)
    return -1.0 if failed else 1.0


def _clearance(sol: Solution) -> float:
    """The lowest foot height in flight of a stride's re-simulation (the certificate's, m)."""
    return sol.verification["flight_clearance_min_m"]


def _clearance_end(walk: _Walk, located: tuple, past: tuple, points: list) -> str:
    """The point ``located`` (``_certificate_end``: its ``Located``, parameter and gait)
    where the lowest foot height in flight reaches zero (the certificate's), in the stride
    whose foot is lowest just past it (``past``: the gait there), recorded as a
    ``foot_clearance`` end (it grazes the ground: the certificate there is marginal); the
    family of running gaits ends there. Appends to ``points``; why the branch ended."""
    hit, lam, gait = located
    stride = int(np.argmin([_clearance(s) for s in past]))
    note = _stride_note(gait, stride) + (
        "the swung foot reaches the ground in flight (lowest foot height 0)"
    )
    point = _point(lam, gait, "foot_clearance", hit.p_error, note, _sign(hit.t), walk.held)
    _commit(walk, points, [point])
    return f"{walk.system.key} = {lam:.6g}: {note}: the family of running gaits ends there"


def _commit(walk: _Walk, points: list, batch: list) -> list:
    """Append ``batch`` (a point and the special points located before it) to ``points``,
    report each, then switch at its branch points and period doublings (``_switched_off``):
    a Ctrl-C leaves every located point recorded and a switch it cuts short not walked (its
    branches dropped: a resumed branch walks it whole, ``switch_pending``)."""
    first = len(points)
    points += batch
    batch.clear()
    for point in points[first:]:
        if walk.progress is not None:
            walk.progress(point)
    for i in range(first, len(points)):
        points[i] = _switched_off(walk, points[i])
    return points


def _switched_off(walk: _Walk, point: BranchPoint) -> BranchPoint:
    """``point`` after switching at it when it is a branch point (``_branch_off``) or a period
    doubling (``_period_two_off``) and the walk switches (``switch_branches``)."""
    switch = _switch_of(point.special, point.note)
    if walk.offshoots is None or not point.solution.success or point.switched_to or not switch:
        return point
    found = len(walk.offshoots)
    try:
        return switch(walk, point)
    except (KeyboardInterrupt, WorkerLost):
        del walk.offshoots[found:]  # walked whole when the branch is resumed
        raise


def _switch_of(special: str | None, note: str | None):
    """The switch at a special point of this type and note: Keller's at a branch point (not
    the degeneracy at a switch value, whose note says so), onto the two-stride gaits at a
    period doubling (a multiplier through -1); None elsewhere."""
    if special == "singular" and note is None:
        return _branch_off
    if special == "stability" and "through -1" in (note or ""):
        return _period_two_off
    return None


def _offshoot(walk: _Walk, period: int, at: float, side: int, points, end: str) -> int:
    """Record a branch switched onto (its points labelled with its number); its number."""
    number = walk.numbered_from + len(walk.offshoots) + 1
    labelled = tuple(replace(p, branch=number) for p in points)
    walk.offshoots.append(Offshoot(number, period, at, side, labelled, end))
    return number


def _walk_offshoots(walk: _Walk, period: int, at: float, system, origins: dict) -> tuple:
    """The branches of ``period`` switched onto at ``at``, each walked out of its ``origin``
    (side -> (point, tangent) of its first point in ``system``, or why there is none) as an
    ``Offshoot`` that does not switch onto other branches again (it follows guard switches
    and bounds: of either stride of a period-2 branch, a bound held there); their numbers.
    Period-2 branches end at ``to`` (``_at_to``) like the others."""
    numbers = []
    for side, origin in origins.items():
        if isinstance(origin, str):
            numbers.append(_offshoot(walk, period, at, side, (), origin))
            continue
        arm = replace(
            walk,
            system=system,
            origin=origin,
            offshoots=None,
            first=None,
            max_points=walk.max_points - 1,  # the origin counts as its first point
        )
        walked, end = _walk(arm, _sign(origin[1]))
        numbers.append(_offshoot(walk, period, at, side, walked, end))
        if end == INTERRUPTED:  # a Ctrl-C ends the whole branch, not only this one
            raise KeyboardInterrupt
        if end == WORKER_LOST:
            raise WorkerLost(end)
    return tuple(numbers)


def _branch_off(walk: _Walk, point: BranchPoint) -> BranchPoint:
    """At the located branch point ``point`` of the branch walked: the other branch through
    it, by Keller's perpendicular switch from its gait, walked out in both its directions;
    ``point`` saying so."""
    system = _system_of(point.solution, walk.system.key)
    square = system.square()
    y = square.point(system.u0, system.lam0)
    t = start_tangent(square, y, point.heading or 1)
    origins = {}
    for side in (1, -1):
        try:
            origins[side] = switch_branch(square, y, t, walk.settings.step, walk.settings, side)
        except RuntimeError as exc:
            origins[side] = f"no switch: {exc}"
    numbers = _walk_offshoots(walk, 1, point.parameter, walk.system, origins)
    note = f"branch point: switched onto branches {numbers[0]} and {numbers[1]}"
    return replace(point, note=note, switched_to=numbers)


def _period_two_off(walk: _Walk, point: BranchPoint) -> BranchPoint:
    """At a located stability change ``point`` through -1 (a period doubling) of the branch
    walked: the branch of period-2 gaits leaving it (``period_two.period_doubling``), both
    its halves (the same gaits with the strides swapped) as ``Offshoot``s of two-stride
    points; ``point`` saying where the two-stride system's branch point is."""
    sol, system = point.solution, walk.system
    try:
        doubling = period_doubling(_system_of(sol, system.key), walk.settings)
    except (RuntimeError, TslipError) as exc:
        number = _offshoot(walk, 2, point.parameter, 1, (), f"no period-2 branch: {exc}")
        return replace(point, switched_to=(number,))
    numbers = _walk_offshoots(walk, 2, doubling.parameter, doubling.system, doubling.origins)
    note = (
        f"{point.note}; the two-stride gaits branch off at {system.key} = "
        f"{doubling.parameter:.9g} (+-{doubling.parameter_error:.1e}), leaving it opposite "
        f"in the two strides (|e1 + e2| / |e1 - e2| = {doubling.kernel_antisymmetry:.2g}): "
        f"branches {', '.join(map(str, numbers))} (period 2)"
    )
    return replace(point, note=note, switched_to=numbers)


def _sign(t: np.ndarray) -> int:
    """The sign of a tangent's parameter component (the direction of travel in it)."""
    return int(np.sign(t[-1]))


def _radius(sol: Solution) -> float | None:
    """The spectral radius of a certified gait: from the CasADi sensitivities when there are
    (exact VP mode; smooth in the parameter), else from finite differences."""
    st = sol.stability
    return st.get("sensitivity_spectral_radius", st.get("spectral_radius"))


@dataclass(frozen=True)
class Monitor:
    """A test function watched along a branch: where ``value`` (of a certified gait: its
    strides; None: not defined there) changes sign between two points, a special point
    ``kind`` is located; ``note(before, after)`` says what changed; a value within ``noise``
    of zero at either point has no sign there (``crosses``)."""

    kind: str
    value: object
    note: object
    noise: float = 0.0

    def crosses(self, values) -> bool:
        """Do the monitor's ``values`` at two consecutive points have opposite signs?"""
        if None in values or min(abs(v) for v in values) < self.noise:
            return False
        return values[0] * values[1] < 0


def _change(walk: _Walk, previous, ys, gaits, monitor: Monitor) -> BranchPoint | None:
    """The point between two consecutive certified points ``ys`` (gaits ``gaits``) where the
    monitor's value changes sign, located on the segment from ``previous`` (each trial point
    solved and certified); None without a change."""
    if not monitor.crosses([None if g is None else monitor.value(g) for g in gaits]):
        return None
    system, square = walk.system, walk.system.square()
    y0, t0 = previous

    def gait(y):
        """The certified gait at the branch point ``y`` (the monitor defined there)."""
        found = _gait_at(system, y)
        failed = next((s for s in found if not s.success), None)
        if failed is not None or monitor.value(found) is None:
            why = f"{failed.status}: {failed.message}" if failed else "the monitor is undefined"
            raise TslipError(f"locating a {monitor.kind} point: {why}")
        return found

    hit = locate_zero(
        square,
        y0,
        t0,
        float(t0 @ (ys[1] - y0)),
        walk.settings,
        lambda y, t: monitor.value(gait(y)),
        start=float(t0 @ (ys[0] - y0)),
    )
    at = square.parameter(hit.y)
    note = monitor.note(*gaits)
    return _point(at, gait(hit.y), monitor.kind, hit.p_error, note, _sign(hit.t), walk.held)


#: |spectral radius - 1| below this at a point of a branch has no sign: the radius is 1 to
#: its numerical noise (e.g. 1 + 1e-7 and 1 - 2e-8 at a period-2 branch's vertex, where it
#: touches 1 from above); the search for a crossing between points of either sign goes on to 0
RADIUS_NOISE = 1e-6


def _stability_value(gait: tuple) -> float | None:
    """Spectral radius less 1 (> 0: unstable) of the gait's return map (of a period-2 gait:
    its two-step map, ``period_two.two_stride_stability``)."""
    radius = _radius(gait[0])
    return None if radius is None else radius - 1


def _monitors(system, kinds: tuple) -> tuple:
    """The ``MONITORS`` watched between two consecutive points of the kinds ``kinds``: on a
    period-2 branch not the stability next to a branch point (its vertex, where it meets the
    doubled period-1 gaits: the two halves are the same gaits with the strides swapped, so the
    radius touches 1 there without crossing it)."""
    if isinstance(system, TwoStrideSystem) and "singular" in kinds:
        return tuple(m for m in MONITORS if m.kind != "stability")
    return MONITORS


def _stability_note(before: tuple, after: tuple) -> str:
    """How the spectral radius crosses 1 between the gaits ``before`` and ``after``."""
    return _crossing((before if _stability_value(before) > 0 else after)[0].stability)


def _vp_side(sol: Solution) -> float | None:
    """The signed distance (m) of a VPB from the foot-hip line at touch-down (> 0: below it,
    VPBL; the hip torque is zero at touch-down, so it cannot serve); None for a VPA."""
    p = dict(zip(PARAM_NAMES, sol.params))
    if p["vp_radius"] >= 0:
        return None
    X = np.asarray(sol.touchdown_state)
    e = leg_state(X, p)[3]
    w = vp_position(X, p, sol.problem.vp.frame)  # the foot at the origin
    return float(e[0] * w[1] - e[1] * w[0])


def _vp_monitor(stride: int) -> Monitor:
    """The ``vp_region`` monitor of one stride (0: the first; 1: the second of a period-2
    gait, undefined for a one-stride gait): each stride watched on its own, since near a
    period doubling both may cross between the same two points."""

    def value(gait: tuple) -> float | None:
        """The stride's signed VP distance (``_vp_side``)."""
        return _vp_side(gait[stride]) if stride < len(gait) else None

    def note(before: tuple, after: tuple) -> str:
        """Which VP region the stride leaves and enters."""
        name = {True: "VPBL", False: "VPB"}
        return (
            f"{_stride_note(before, stride)}{name[value(before) > 0]} -> "
            f"{name[value(after) > 0]} (the VP crosses the foot-hip line at touch-down)"
        )

    return Monitor("vp_region", value, note)


MONITORS = (
    Monitor("stability", _stability_value, _stability_note, RADIUS_NOISE),
    _vp_monitor(0),
    _vp_monitor(1),
)


def _crossing(stability: dict) -> str:
    """Which way the largest non-structural multiplier crosses the unit circle, read at the
    neighbour outside it (at the crossing itself it cannot be told from the structural unit
    multipliers when it crosses through +1)."""
    excluded = [complex(*m) for m in stability["excluded_neutral"]]
    rest = [complex(*m) for m in stability["multipliers"]]
    for m in excluded:
        rest.remove(m)
    mu = max(rest, key=abs)
    kind = (
        "a complex pair (Neimark-Sacker)"
        if abs(mu.imag) > 1e-6
        else "through +1"
        if mu.real > 0
        else "through -1 (period doubling)"
    )
    return f"{kind} (outside: {mu.real:.6f}{mu.imag:+.6f}i)"


def _flight_index(system: GaitSystem) -> int:
    """The index of the flight time in the decision vector."""
    return build_nlp(system.nlp_key).layout.slices["T"].start + 2


def _beyond_bound(system, y: np.ndarray) -> tuple[int, int, float] | None:
    """The free design variable or the flight time (its bound 0: the flight phase vanishes)
    that the point ``y`` puts furthest outside its bounds in any stride: (the stride, its
    index in the decision vector, the bound it crosses, scaled), or None."""
    nlp = build_nlp(system.nlp_key)
    lbx, ubx = pose(system.problem).bounds(nlp)[:2]
    idx = np.r_[np.arange(lbx.size)[nlp.layout.slices["D"]], _flight_index(system)]
    xs = system.vectors(y[:-1])
    over = np.array([np.maximum(lbx[idx] - x[idx], x[idx] - ubx[idx]) for x in xs])
    if over.max() <= 0:
        return None
    stride, i = np.unravel_index(np.argmax(over), over.shape)
    k, x = int(idx[i]), xs[stride]
    return int(stride), k, float(ubx[k] if x[k] > ubx[k] else lbx[k])


def _locate_certified(walk: _Walk, previous, y_fail, test):
    """Where ``test`` vanishes on the segment from ``previous`` towards the corrected point
    ``y_fail``: the located point, its parameter value and its certified gait (strides)."""
    system, square = walk.system, walk.system.square()
    y0, t0 = previous
    hit = locate_zero(square, y0, t0, float(t0 @ (y_fail - y0)), walk.settings, test)
    return hit, square.parameter(hit.y), _gait_at(system, hit.y)


def _bound(walk: _Walk, previous, y_fail, beyond: tuple, points: list) -> str:
    """A free design variable (or the flight time) that the corrected point ``y_fail`` takes
    beyond its bound: the point where it reaches it, located on the segment from ``previous``
    and certified. A vanishing flight phase ends the branch; at a design bound the branch goes
    on with the variable held there (``_hold``) where it can. Appends to ``points`` and says
    why the branch ended."""
    system = walk.system
    stride, k, bound = beyond
    hit, lam, gait = _locate_certified(
        walk, previous, y_fail, lambda y, t: system.vectors(y[:-1])[stride][k] - bound
    )
    sol = gait[0]
    point = partial(_point, lam, gait, heading=_sign(hit.t), held=walk.held)
    if k == _flight_index(system):
        note = _stride_note(gait, stride) + "the flight phase vanishes (flight time 0)"
        _commit(walk, points, [point("flight_vanishes", hit.p_error, note)])
        return f"{system.key} = {lam:.6g}: {note}: the family of running gaits ends there"
    nlp = build_nlp(system.nlp_key)
    name = dp.DESIGN[nlp.layout.design_index[k - nlp.layout.slices["D"].start]].name
    note = f"free.{name} reaches its bound ({dp.file_values(sol.raw.iterate.D)[name]:.6g})"
    located = point("bound", hit.p_error, note)
    strides = (located.solution, *gait[1:])  # stride 1 marked when stride 2 fails
    following = _hold(walk, strides, name, len(points) + 1)
    if not isinstance(following, str):
        located = replace(located, note=f"{note}; {HELD_NOTE}")
    _commit(walk, points, [located])
    if isinstance(following, str):
        return f"{system.key} = {lam:.6g}: {note}; {following}"
    return _walk_into(following, _sign(hit.t), points)[1]


#: what a bound point says when the branch goes on past it (``_hold``)
HELD_NOTE = "continued with it held there, the duty-factor target released"


def _hold(walk: _Walk, gait: tuple, name: str, used: int):
    """The walk on from the certified gait ``gait`` (its strides) where the design variable
    ``free.name`` reaches its bound: held at the bound, with the duty-factor target released
    so the gait system (of one stride or two) stays square (the duty factor then varies along
    the branch); or why it cannot go on (the point not certified, no duty-factor target left
    to release)."""
    sol, key = gait[0], walk.system.key
    problem = sol.problem
    if not all(s.success for s in gait):
        return "the bound point is not certified"
    duty = problem.gait.duty_factor
    if walk.held is not None or duty is None or duty.target is None or key.startswith("gait.duty"):
        return (
            "with it fixed there the gait NLP would be over-determined (no duty-factor "
            "target left to release; not continued)"
        )
    b = getattr(problem.free, name)
    value = dp.file_values(sol.raw.iterate.D)[name]
    at = b.max if abs(value - b.max) <= abs(value - b.min) else b.min
    held = {f"free.{name}": None, dp.BY_NAME[name].path: at, "gait.duty_factor": None}
    system = system_at(problem.replace(held), key, [s.raw.iterate for s in gait])
    return replace(walk, system=system, max_points=walk.max_points - used, first=gait, held=held)


def _stride_note(gait: tuple, stride: int) -> str:
    """The prefix of a note on one stride: "stride k: " in a period-2 gait, else none."""
    return f"stride {stride + 1}: " if len(gait) == 2 else ""


def _switch(walk: _Walk, previous, y_fail, points: list) -> str:
    """A take-off guard that the corrected point ``y_fail`` violates (in either stride): the
    point where the first one along the segment from ``previous`` (point, tangent) reaches
    zero, located (the lowest row of both strides' guards at the -tolerance ``_turning``
    allows) and certified on the old guard; the stride and guard that switch: the lowest row
    just past it. At take-off (a corner: two guards vanish together) the branch goes on with
    that guard held instead (by that stride only), inside the stance (grazing) it ends
    there. Appends to ``points`` and says why the branch ended."""
    system, tol = walk.system, walk.system.problem.solver.tolerance
    hit, lam, gait = _locate_certified(
        walk, previous, y_fail, lambda y, t: lowest_guard(system, y)[0] + tol
    )
    _, stride, row = lowest_guard(system, hit.y if hit.beyond is None else hit.beyond)
    one = strides_of(system)[stride]
    label = one.guard_label(row)
    corner = label.startswith("takeoff_other_guards")
    new = label.split("[")[1].split("]")[0] if corner else None
    note = _stride_note(gait, stride) + (
        f"{one.takeoff} -> {new} (corner: both vanish at take-off)"
        if corner
        else f"grazing: {label} reaches zero inside the stance"
    )
    point = _point(lam, gait, "guard_switch", hit.p_error, note, _sign(hit.t), walk.held)
    sol = _commit(walk, points, [point])[-1].solution
    if not sol.success or not corner or walk.switches == 0:
        why = "the switch point is not certified" if not sol.success else note
        return f"{system.key} = {lam:.6g}: guard switch, {why}"
    return _go_on(walk, switched_guard(gait, stride, new), (lam, stride), note, points)


def _go_on(walk: _Walk, starts: list, at: tuple, note: str, points: list) -> str:
    """The walk on from a located guard switch of one stride (``at``: the parameter there,
    the stride) with the new guard of ``starts`` (the strides' gaits there, that stride's
    with its new guard) held instead, in the direction that keeps its old guard positive;
    appends to ``points`` and says why the branch ended."""
    system, (lam, stride) = walk.system, at
    following = replace(
        walk,
        system=system_at(system.problem_at(lam), system.key, starts),
        max_points=walk.max_points - len(points),
        switches=walk.switches - 1,
        first=None,
    )
    old = strides_of(system)[stride].takeoff
    try:
        direction = _direction_keeping(following, old, stride)
    except RuntimeError as exc:
        return (
            f"{system.key} = {lam:.6g}: guard switch, {note}; no branch of "
            f"{starts[stride].takeoff} leaves it ({exc})"
        )
    return _walk_into(following, direction, points)[1]


def _simulated_guard(sol: Solution) -> str | None:
    """The guard the re-simulation of ``sol`` takes off by when the certificate fails by it
    (``take-off by X in simulation``), else None (a guard crossed inside the stance)."""
    v = sol.verification or {}
    failures = v.get("failures", ())
    first = any(f.startswith("take-off by") for f in failures)
    return v.get("takeoff_condition_simulated") if first else None


def _certificate_switch(walk: _Walk, located: tuple, failed: Solution, stride: int, points):
    """A guard that only the certificate shows (the NLP's rows hold: the guard is not among
    them, or crosses between nodes): the switch ``located`` (``_certificate_end``), its
    certified point recorded as a ``guard_switch``; ``failed``: the gait of the stride
    ``stride`` just past it, which shows the guard. The branch goes on with the simulated
    take-off guard held by that stride where a gait of it is certified there, else ends.
    Appends to ``points`` and says why the branch ended."""
    system, (hit, lam, gait) = walk.system, located
    new = _simulated_guard(failed)
    guards = [f for f in failed.verification["failures"] if f.startswith(("take-off", "guard "))]
    note = _stride_note(gait, stride) + (
        f"{failed.raw.iterate.takeoff} -> {new} (shown by the certificate only: its "
        f"re-simulation takes off by {new} first)"
        if new is not None
        else f"grazing, shown by the certificate only: {'; '.join(guards)}"
    )
    point = _point(lam, gait, "guard_switch", hit.p_error, note, _sign(hit.t), walk.held)
    sol = _commit(walk, points, [point])[-1].solution
    if not sol.success or new is None or walk.switches == 0:
        why = "the switch point is not certified" if not sol.success else note
        return f"{system.key} = {lam:.6g}: guard switch, {why}"
    found = _gait_on(walk, sol.problem, switched_guard(gait, stride, new), lam)
    if isinstance(found, str):
        return (
            f"{system.key} = {lam:.6g}: guard switch, {note}; no gait taking off by {new} "
            f"there ({found})"
        )
    return _go_on(walk, [s.raw.iterate for s in found], (lam, stride), note, points)


def _gait_on(walk: _Walk, problem, starts: list, lam: float) -> tuple | str:
    """The certified gait (its strides) at ``lam`` from the gaits ``starts`` of other guards,
    or why there is none: Newton's method on one stride's gait system (``certified_point``),
    or the corrector of the two-stride system with the parameter held at ``lam``
    (``_held_at``), then its certificate."""
    if len(starts) == 1:
        found = (certified_point(problem, starts[0].takeoff, starts[0]),)
    else:
        system = two_stride_system_at(problem, walk.system.key, starts)
        square = system.square()
        y = _held_at(square, square.point(system.u0, lam), walk.settings)
        if isinstance(y, str):
            return f"the two-stride corrector: {y}"
        found = certified_strides(system, y, lam)
    failed = next((s for s in found if not s.success), None)
    return found if failed is None else f"{failed.status}: {failed.message}"


def _direction_keeping(walk: _Walk, old: str, stride: int = 0) -> int:
    """The direction (+1 up, -1 down in the parameter) in which the branch of the new guard
    leaves a corner with the old guard ``old`` of the stride ``stride`` positive: the new
    branch may go on in the same direction as the old one or turn back (the corner then ends
    the family on that side)."""
    system, square = walk.system, walk.system.square()
    one = strides_of(system)[stride]
    y = square.point(system.u0, system.lam0)
    t = start_tangent(square, y, 1)
    row = next(
        i
        for i in range(len(one.guard_rows))
        if one.guard_label(i).startswith(f"takeoff_other_guards[{old}]")
    )
    ahead, _ = on_segment(square, y, t, 1e-2 * walk.settings.step, walk.settings)
    return 1 if guard_values(system, ahead, stride)[row] > 0 else -1


def _settings(square: SquareSystem, system: GaitSystem, step: float) -> Settings:
    """Step control whose first step changes the parameter by about ``step``."""
    t = start_tangent(square, square.point(system.u0, system.lam0), 1)
    first = step / square.p_scale / max(abs(t[-1]), 1e-3)
    return Settings(
        step=first,
        min_step=first / 256,
        max_step=4 * first,
        tolerance=system.problem.solver.tolerance,
    )


#: ``continuation.directions`` -> the directions walked
DIRECTION_SETS = {"both": ("up", "down"), "up": ("up",), "down": ("down",)}


def plan(problem, **given) -> dict:
    """The settings of a continuation of ``problem``: those ``given`` (not None), else its
    ``continuation:`` section's (only when it is about the same parameter), else the
    defaults, validated like the section (a one-line ``SpecError`` naming the key); a
    ``SpecError`` when no parameter is named."""
    given = {k: v for k, v in given.items() if v is not None}
    section = problem.continuation.model_dump() if problem.continuation is not None else {}
    if given.get("parameter", section.get("parameter")) != section.get("parameter"):
        section = {}  # e.g. continuing in the speed a problem whose section is about vp.radius
    out = {**section, **given}
    if out.get("parameter") is None:
        raise SpecError(
            "no parameter to continue in: give --parameter KEY or a "
            "`continuation.parameter` in the problem file"
        )
    parameter_value(problem, out["parameter"])  # names the allowed keys
    try:
        return ContinuationSpec.model_validate(out).model_dump()
    except ValidationError as exc:
        raise SpecError(format_validation_error(exc, ContinuationSpec, "continuation")) from None


def start_gait(problem, path) -> Solution:
    """The certified gait of ``problem`` solved from the ``solution.json`` at ``path`` (its
    gait as the start); a ``TslipError`` saying why when it is not certified here."""
    from .results import iterate_from_file

    gait = solve_problem(problem, start=iterate_from_file(path))
    if not gait.success:
        raise TslipError(
            f"the start gait of {path} is not certified at this problem "
            f"({gait.status}): {gait.message}"
        )
    return gait


@dataclass(frozen=True)
class Resumed:
    """What a resumed walk keeps of its branch: the start's gait (its tangent set the step
    control, so the branches switched onto are walked as before) and how many branches had
    been switched onto (the new ones numbered after them)."""

    start: Solution
    numbered_from: int = 0


def continue_branch(
    problem,
    key: str | None = None,
    *,
    to: float | None = None,
    step: float | None = None,
    max_points: int | None = None,
    directions=None,
    start: Solution | None = None,
    progress=None,
    held: dict | None = None,
    switch_branches: bool | None = None,
    resumed: Resumed | None = None,
    jobs: int = 1,
) -> Branch:
    """Continue the certified gait of ``problem`` (``start``, else the one solved from
    ``continuation.from``, else ``solve(problem)``) in the problem key ``key``
    (``gait_system.PARAMETERS``; its YAML units), ``max_points`` per direction; a direction
    ends where it reaches ``to``, and only the one towards it is walked unless ``directions``
    ("both", "up", "down" or a tuple of them) says otherwise. Settings not given come from the
    problem's ``continuation:`` section (``plan``). ``progress``: called with each new
    ``BranchPoint``; ``held``: the changes that hold a design variable at its bound (a branch
    resumed past one); ``switch_branches``: at a located branch point and at a period doubling,
    walk the branches that leave it too (``Branch.offshoots``); ``resumed``: the branch that
    a resumed walk from ``start`` belongs to; ``jobs``: the processes computing the points'
    gaits (1: this one; more forks workers, ``point_jobs``; the CLI's default is the usable
    cores)."""
    settings = plan(
        problem,
        parameter=key,
        to=to,
        step=step,
        max_points=max_points,
        directions=directions if isinstance(directions, str) else None,
        switch_branches=switch_branches,
    )
    key, to = settings["parameter"], settings["to"]
    lam0 = parameter_value(problem, key)
    if start is None:
        start = (
            start_gait(problem, settings["from_"])
            if settings["from_"] is not None
            else solve_problem(problem)
        )
    if not start.success:
        raise TslipError(f"the start gait is not certified ({start.status}): {start.message}")
    system = gait_system(problem, key, start.raw.iterate.takeoff, start.raw.iterate)
    walk = replace(
        _branch_walk(system if resumed is None else _system_of(resumed.start, key), settings),
        system=system,
        progress=progress,
        first=(start,),
        held=held,
        numbered_from=resumed.numbered_from if resumed else 0,
        jobs=point_jobs(jobs),
    )
    names = (
        tuple(directions)
        if directions is not None and not isinstance(directions, str)
        else DIRECTION_SETS[settings["directions"]]
    )
    if to is not None and names == ("up", "down"):
        names = ("up",) if to > lam0 else ("down",)
    arms, ends = {}, {}
    for name in names:
        stopped = any(end in STOPPED for end in ends.values())
        arms[name], ends[name] = ((), NOT_STARTED) if stopped else _walk(walk, DIRECTIONS[name])
    return Branch(
        key,
        BranchPoint(lam0, start, held=held),
        {k: tuple(v) for k, v in arms.items()},
        ends,
        tuple(walk.offshoots or ()),
    )


def point_jobs(jobs: int | None) -> int:
    """The processes that compute a branch's points' gaits (1: this one, one after the other;
    more: this one and forked workers, beside the corrector, ``_gaits``): ``jobs``, by default
    the cores this process may use; a ``SpecError`` below 1."""
    if jobs is None:
        return usable_cores()
    if not isinstance(jobs, int) or jobs < 1:
        raise SpecError(f"`jobs` = {jobs!r}: must be a whole number of at least 1")
    return jobs


def _system_of(sol: Solution, key: str) -> GaitSystem:
    """The gait system in ``key`` at the certified gait ``sol`` (its problem and guard)."""
    return gait_system(sol.problem, key, sol.raw.iterate.takeoff, sol.raw.iterate)


def _branch_walk(system: GaitSystem, settings: dict) -> _Walk:
    """The walk of the branch that starts at the gait of ``system`` with the settings of
    ``plan``: the step control from its start's tangent (the first step changes the parameter
    by about ``step``), switching when they say so."""
    first = settings["step"] if settings["step"] is not None else DEFAULT_STEPS[system.key]
    return _Walk(
        system,
        _settings(system.square(), system, first),
        settings["max_points"],
        settings["to"],
        None,
        offshoots=[] if settings["switch_branches"] else None,
    )


def switches_at(special: str | None, note: str | None) -> bool:
    """Does a branch that switches (``switch_branches``) switch at a special point of this type
    and note: a branch point (not the degeneracy at a switch value) or a period doubling?"""
    return _switch_of(special, note) is not None


def switch_at(
    point: BranchPoint, key: str, *, resumed: Resumed, progress=None, jobs: int = 1, **options
):
    """The switch at ``point`` (a located branch point or period doubling of the branch walked,
    its gait certified) that was not walked before a Ctrl-C ended the run, walked as the
    uninterrupted run walks it (``resumed``: that branch; ``options``: ``to``, ``step``,
    ``max_points``, as ``continue_branch``'s): ``point`` saying where it switched, and the
    branches switched onto (``Offshoot``s)."""
    settings = plan(point.solution.problem, parameter=key, switch_branches=True, **options)
    walk = replace(
        _branch_walk(_system_of(resumed.start, key), settings),
        system=_system_of(point.solution, key),
        progress=progress,
        held=point.held,
        numbered_from=resumed.numbered_from,
        jobs=point_jobs(jobs),
    )
    return _switched_off(walk, point), tuple(walk.offshoots)


#: a special point is ``located`` when the bound on its parameter's error is at most this
LOCATED_TOL = 1e-6


def special_points(points) -> tuple:
    """The special points of ``points`` (in branch order): the folds, stability changes and
    guard switches found, ``located`` when their parameter's error bound is within
    ``LOCATED_TOL`` (else their note says how far off it may be), and the guard switches only
    bracketed: between the last certified point and a point whose certificate shows another
    guard (the re-simulation takes off by it first, or crosses it in stance): not located,
    not continued."""
    out = [
        {
            "type": p.special,
            "parameter": p.parameter,
            "index": i,
            "located": _located(p.parameter_error),
            "parameter_error": p.parameter_error,
            "status": p.solution.status,
            "note": p.note if _located(p.parameter_error) else _unlocated_note(p),
            **({"switched_to": list(p.switched_to)} if p.switched_to else {}),
        }
        for i, p in enumerate(points)
        if p.special is not None
    ]
    for i, p in enumerate(points):
        if p.solution.success or not p.solution.raw.converged or not guard_switch(p.solution):
            continue
        j = i + 1 if i + 1 < len(points) and points[i + 1].solution.success else i - 1
        if 0 <= j < len(points):
            out.append(
                {
                    "type": "guard_switch",
                    "parameter": points[j].parameter,
                    "index": j,
                    "bracket": sorted([points[j].parameter, p.parameter]),
                    "located": False,
                    "note": p.solution.message,
                }
            )
    return tuple(sorted(out, key=lambda s: s["index"]))


def _located(error: float | None) -> bool:
    """Is a parameter error bound that of a point located to ``LOCATED_TOL``?"""
    return error is not None and bool(0.0 <= error <= LOCATED_TOL)


def _unlocated_note(point: BranchPoint) -> str:
    """The note of a special point not located to ``LOCATED_TOL``: its own, and why not."""
    why = (
        "no error bound"
        if point.parameter_error is None
        else f"its parameter's error bound is {point.parameter_error:.2g}"
    )
    return f"{point.note + '; ' if point.note else ''}not located to {LOCATED_TOL:g} ({why})"


__all__ = ["continue_branch", "Branch", "BranchPoint", "Offshoot", "PARAMETERS", "Resumed"]
