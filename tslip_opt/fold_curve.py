"""Two-parameter fold continuation (``tslip-opt continue --fold-in``): the curve of folds of a
gait family in ``key`` as a second parameter ``fold_in`` moves, i.e. the existence boundary of
the family in the (fold_in, key) plane. Each fold is located by one-parameter continuation
(``continue_branch``) from an anchor gait, the problem's own moved along ``fold_in`` from value
to value. Not a continuation of the fold-defining system itself: a fold curve that turns back
in ``fold_in`` (a cusp) is not followed round."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .api import solve as solve_problem
from .continuation import STOPPED, BranchPoint, continue_branch
from .errors import TslipError
from .gait_system import parameter_value


@dataclass(frozen=True)
class Fold:
    """The fold of the family at ``value`` of the second parameter: its located branch point,
    or why none was found there (``failure``)."""

    value: float
    point: BranchPoint | None = None
    failure: str | None = None


def first_fold(branch) -> tuple[BranchPoint, str] | None:
    """(the first located fold of ``branch`` walking outwards, the direction it lies in), or
    None."""
    for name, arm in branch.arms.items():
        for p in arm:
            if p.special == "fold" and p.solution.success:
                return p, name
    return None


def _next_anchor(branch, fold: BranchPoint, name: str):
    """The gait to move to the next value: the certified ordinary point of the walk to the
    fold nearest to halfway between the start and the fold (inside the family, away from the
    fold, where moving it along the second parameter is regular)."""
    arm = branch.arms[name]
    walked = [branch.start, *arm[: arm.index(fold)]]
    middle = (branch.start.parameter + fold.parameter) / 2
    inside = [p for p in walked if p.special is None and p.solution.success]
    return min(inside, key=lambda p: abs(p.parameter - middle)).solution


def _stopped(branch) -> None:
    """A ``TslipError`` when a walk of ``branch`` was ended by a Ctrl-C or a dead worker: the
    curve ends there (its other ends say where the family ends, and the search goes on)."""
    stopped = [why for why in branch.ends.values() if why in STOPPED]
    if stopped:
        raise TslipError(f"the search for the fold was stopped: {stopped[0]}")


def _fold_from(problem, key: str, start, toward: str | None, options: dict) -> tuple:
    """(the first fold of the branch of ``problem`` in ``key`` from the certified gait
    ``start``, walking ``toward`` ("up"/"down"; both when None, or when that way has none),
    its direction, the next anchor (``_next_anchor``)), or (None, why there is none, None)."""
    tries = [(toward,), ("down" if toward == "up" else "up",)] if toward else [("up", "down")]
    ends = {}
    for directions in tries:
        branch = continue_branch(problem, key, directions=directions, start=start, **options)
        _stopped(branch)
        found = first_fold(branch)
        if found is not None:
            return (*found, _next_anchor(branch, *found))
        ends.update(branch.ends)
    why = "no fold on the branch (" + "; ".join(f"{d}: {w}" for d, w in ends.items()) + ")"
    return None, why, None


def fold_curve(
    problem,
    key: str,
    fold_in: str,
    values,
    *,
    step: float | None = None,
    max_points: int = 30,
    progress=None,
    jobs: int = 1,
) -> tuple[Fold, ...]:
    """The folds in ``key`` of the family of ``problem``'s gait at each of ``values`` of the
    problem key ``fold_in`` (in the order given), each located like ``continue_branch``'s
    folds (``step``, ``max_points`` per search) on the branch from an anchor gait: the
    problem's own at the first value, then a gait halfway to the last fold continued in
    ``fold_in`` to the next value (its ``key`` held). The curve stops at the first value where
    the fold is lost (the anchor not moved, or no fold on its branch), that ``Fold`` saying
    why (also a walk ended by a Ctrl-C or a dead worker). ``progress``: called with each
    ``Fold``; ``jobs``: as ``continue_branch``'s."""
    parameter_value(problem, fold_in)  # a key the NLP takes as a number
    options = {"step": step, "max_points": max_points, "jobs": jobs}
    folds, anchor, toward = [], None, None
    for value in values:
        if anchor is None:
            anchor = solve_problem(problem.replace({fold_in: float(value)}))
        else:
            anchor = _moved(anchor, fold_in, float(value), folds[-1].value, options)
        if not anchor.success:
            folds.append(
                Fold(
                    float(value),
                    failure=f"the start gait is not certified ({anchor.status}): {anchor.message}",
                )
            )
        else:
            try:
                fold, toward, anchor = _fold_from(anchor.problem, key, anchor, toward, options)
            except TslipError as exc:
                fold, toward = None, str(exc)
            folds.append(
                Fold(float(value), fold) if fold is not None else Fold(float(value), failure=toward)
            )
        if progress is not None:
            progress(folds[-1])
        if folds[-1].point is None:
            break
    return tuple(folds)


def _moved(anchor, fold_in: str, value: float, previous: float, options: dict):
    """The certified gait ``anchor`` continued in ``fold_in`` from ``previous`` to ``value``:
    the start of the next fold's search; a gait that is not a success when it does not get
    there, its message saying why."""
    moved = continue_branch(
        anchor.problem,
        fold_in,
        to=value,
        step=abs(value - previous) / 4,
        max_points=options["max_points"],
        start=anchor,
        jobs=options["jobs"],
    )
    end = moved.points[0 if value < previous else -1]
    if end.solution.success and end.parameter == value:
        return end.solution
    why = "; ".join(moved.ends.values())
    return end.solution.with_status(
        "not_converged", f"moving the anchor gait to {fold_in} = {value:g}: {why}"
    )


def fold_values(start: float, stop: float, step: float) -> np.ndarray:
    """``start`` to ``stop`` (both included) in steps of about ``step``."""
    count = max(int(round(abs(stop - start) / step)), 1)
    return np.linspace(start, stop, count + 1)
