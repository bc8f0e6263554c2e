"""Two-parameter fold continuation (``tslip-opt continue --fold-in``): the curve of folds of a
gait family in ``key`` as a second parameter ``fold_in`` moves, i.e. the existence boundary of
the family in the (fold_in, key) plane. Each fold is located by one-parameter continuation
(``continue_branch``): the first from the problem's gait, each next one from the previous
fold's inside neighbour moved to the next value of ``fold_in``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .api import solve as solve_problem
from .continuation import BranchPoint, continue_branch
from .errors import TslipError
from .gait_system import parameter_value


@dataclass(frozen=True)
class Fold:
    """The fold of the family at ``value`` of the second parameter: its located branch point,
    or why none was found there (``failure``)."""

    value: float
    point: BranchPoint | None = None
    failure: str | None = None


def first_fold(branch) -> tuple[BranchPoint, BranchPoint] | None:
    """(the first located fold of ``branch`` walking outwards, its neighbour on the way in),
    or None."""
    for arm in branch.arms.values():
        walked = (branch.start, *arm)
        for i, p in enumerate(walked[1:], 1):
            if p.special == "fold" and p.solution.success:
                return p, walked[i - 1]
    return None


def _fold_from(problem, key: str, start, toward: str | None, options: dict) -> tuple:
    """The first fold of the branch of ``problem`` in ``key`` from the certified gait
    ``start``, walking ``toward`` ("up"/"down"; both when None, or when that way has none)."""
    tries = [(toward,), ("down" if toward == "up" else "up",)] if toward else [("up", "down")]
    ends = {}
    for directions in tries:
        branch = continue_branch(problem, key, directions=directions, start=start, **options)
        found = first_fold(branch)
        if found is not None:
            return found
        ends.update(branch.ends)
    return None, "no fold on the branch (" + "; ".join(f"{d}: {w}" for d, w in ends.items()) + ")"


def fold_curve(problem, key: str, fold_in: str, values, *, step: float | None = None,
               max_points: int = 30, progress=None) -> tuple[Fold, ...]:
    """The folds in ``key`` of the family of ``problem``'s gait at each of ``values`` of the
    problem key ``fold_in`` (in the order given), each located like ``continue_branch``'s
    folds (``step``, ``max_points`` per search). The curve stops at the first value where the
    fold is lost (the moved neighbour not certified, or no fold on its branch), that
    ``Fold`` saying why. ``progress``: called with each ``Fold``."""
    parameter_value(problem, fold_in)  # a key the NLP takes as a number
    options = {"step": step, "max_points": max_points}
    folds, neighbour = [], None
    for value in values:
        at = problem.replace({fold_in: float(value)})
        if neighbour is None:
            start, toward = solve_problem(at), None
        else:
            at = at.replace({key: neighbour.parameter})
            start = solve_problem(at, start=neighbour.solution.raw.iterate)
            toward = "up" if folds[-1].point.parameter > neighbour.parameter else "down"
        if not start.success:
            folds.append(Fold(float(value), failure=f"the start gait is not certified "
                                                    f"({start.status}): {start.message}"))
        else:
            try:
                fold, neighbour = _fold_from(at, key, start, toward, options)
            except TslipError as exc:
                fold, neighbour = None, str(exc)
            folds.append(Fold(float(value), fold) if fold is not None
                         else Fold(float(value), failure=neighbour))
        if progress is not None:
            progress(folds[-1])
        if folds[-1].point is None:
            break
    return tuple(folds)


def fold_values(start: float, stop: float, step: float) -> np.ndarray:
    """``start`` to ``stop`` (both included) in steps of about ``step``."""
    count = max(int(round(abs(stop - start) / step)), 1)
    return np.linspace(start, stop, count + 1)
