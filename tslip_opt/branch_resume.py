"""Resuming a saved branch (``tslip-opt continue`` again on its directory) as the run that was
cut short would have gone on: every direction that was interrupted, ran out of points or had
not started goes on from its outermost point with the branch's step control, and with
``switch_branches`` the switches are walked at the branch points and period doublings found
now and at those recorded before whose switch a Ctrl-C cut short; the branches switched onto
are written after the others, numbered on from them."""

from __future__ import annotations

from .branch_files import SavedBranch, extend_branch, point_files, read_branch, write_document
from .continuation import (
    DIRECTIONS,
    STOPPED,
    BranchPoint,
    Resumed,
    certified_point,
    continue_branch,
    special_points,
    switch_at,
    switches_at,
)
from .errors import SpecError


def gait_of(saved: SavedBranch, problem, key: str, record: dict):
    """The gait of a saved point ``record`` re-solved and certified at its parameter (with its
    held design variable); a ``SpecError`` when it no longer is."""
    from .results import iterate_from_file

    at = problem.replace({key: record["parameter"], **(record.get("held") or {})})
    start = iterate_from_file(saved.directory / record["solution"])
    gait = certified_point(at, start.takeoff, start)
    if not gait.success:
        raise SpecError(
            f"{saved.directory}: its point at {key} = {record['parameter']:.6g} is no longer "
            f"certified ({gait.message}); start the branch afresh"
        )
    return gait


def _walked(data: dict) -> list[dict]:
    """The records of the branch walked (not of the branches switched onto), in order."""
    return [p for p in data["points"] if p.get("branch", 0) == 0]


def _entry(offshoot) -> dict:
    """The ``branches`` entry of a branch switched onto."""
    return {
        "branch": offshoot.branch,
        "period": offshoot.period,
        "switched_at": offshoot.switched_at,
        "side": offshoot.side,
        "points": len(offshoot.points),
        "end": offshoot.end,
    }


def add_offshoots(saved: SavedBranch, problem, offshoots, switched: dict) -> SavedBranch:
    """Write the branches ``offshoots`` switched onto after the saved points (their files,
    records and special points) and the points they leave (``switched``: index -> the point,
    now saying where it switched); the branch (of ``problem``) read back."""
    data = saved.data
    new = [p for o in offshoots for p in o.points]
    records = [*data["points"], *point_files(saved.directory, new, saved.next_number)]
    special = [s for s in data["special_points"] if s["index"] not in switched]
    for i, point in switched.items():
        records[i] = {**records[i], "note": point.note}
        special += [{**s, "index": i} for s in special_points((point,))]
    special += [{**s, "index": s["index"] + len(data["points"])} for s in special_points(new)]
    head = {k: v for k, v in data.items() if k not in ("ends", "points", "special_points")}
    head["branches"] = [*data.get("branches", []), *map(_entry, offshoots)]
    special.sort(key=lambda s: s["index"])
    write_document(saved.directory, head, records, special, data["ends"])
    return read_branch(saved.directory, problem, data["parameter"])


def unswitched(saved: SavedBranch) -> list[int]:
    """The indices of the certified branch points and period doublings of the branch walked
    that were not switched at (a Ctrl-C came first, or the run did not switch), located to
    1e-6 or not (the uninterrupted run switches at each)."""
    data = saved.data
    return [
        s["index"]
        for s in data["special_points"]
        if "switched_to" not in s
        and s.get("status") == "success"
        and data["points"][s["index"]].get("branch", 0) == 0
        and switches_at(s["type"], s.get("note"))
    ]


def switch_pending(saved: SavedBranch, problem, key: str, start, **options) -> SavedBranch:
    """Walk the switches not walked at the saved branch's points (``unswitched``), each
    written when it is done, as the uninterrupted run walks them (``start``: the branch's
    start gait; ``options``: ``continue_branch``'s to, step, max_points, progress)."""
    for i in unswitched(saved):
        record = saved.data["points"][i]
        special = next(s for s in saved.data["special_points"] if s["index"] == i)
        point = BranchPoint(
            record["parameter"],
            gait_of(saved, problem, key, record),
            special["type"],
            special.get("parameter_error"),
            record.get("note"),
            int(record["heading"]),
            record.get("held"),
        )
        resumed = Resumed(start, len(saved.data.get("branches", [])))
        done, offshoots = switch_at(point, key, resumed=resumed, **options)
        saved = add_offshoots(saved, problem, offshoots, {i: done})
    return saved


def resume_branch(
    saved: SavedBranch, problem, key: str, switch_branches: bool = False, **options
) -> SavedBranch:
    """Go on with the saved branch: its switches not walked (``switch_pending``, when it
    switches), then every resumable direction from its outermost point (its gait re-solved
    and certified there), walking the way it was heading with the step control of the
    branch's start; ``options``: those of ``continue_branch`` (to, step, max_points,
    progress). Each part is written when it is done (so a Ctrl-C keeps it); the branch
    returned."""
    first = next((p for p in _walked(saved.data) if p["heading"] == 0), None)
    if first is None:
        raise SpecError(
            f"{saved.directory / 'branch.json'}: no start point (a point with heading 0) on "
            f"the branch walked; remove it or write elsewhere (-o)"
        )
    start = gait_of(saved, problem, key, first)
    if switch_branches:
        saved = switch_pending(saved, problem, key, start, **options)
    for direction in saved.resumable:
        outer = _walked(saved.data)[0 if direction == "down" else -1]
        gait = gait_of(saved, problem, key, outer)
        heading = "up" if (outer["heading"] or DIRECTIONS[direction]) > 0 else "down"
        branch = continue_branch(
            gait.problem,
            key,
            directions=(heading,),
            start=gait,
            held=outer.get("held"),
            switch_branches=switch_branches,
            resumed=Resumed(start, len(saved.data.get("branches", []))),
            **options,
        )
        extend_branch(saved, direction, branch.arms.get(heading, ()), branch.ends[heading])
        saved = read_branch(saved.directory, problem, key)
        if branch.offshoots:
            saved = add_offshoots(saved, problem, branch.offshoots, {})
        if branch.ends[heading] in STOPPED:
            break
    return saved
