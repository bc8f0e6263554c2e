"""A continued branch on disk (``tslip-opt continue``): ``branch.json``, ``branch.csv`` and
``points/NNNN/solution.json`` (+ trajectory) of every point; reading it back to resume the
directions that were interrupted or ran out of points."""

from __future__ import annotations

import csv
import io
import json
import time
from dataclasses import dataclass
from pathlib import Path

from . import design_parameters as dp
from .continuation import RESUMABLE, Branch, BranchPoint, special_points
from .errors import SpecError
from .files import atomic_write, unsynced, write_json
from .period_two import amplitude
from .solution import write_solution

BRANCH_SCHEMA = 1
CSV_COLUMNS = (
    "index",
    "parameter",
    "status",
    "special",
    "takeoff_condition",
    "duty_factor",
    "touchdown_vy",
    "hip_work_positive_J",
    "hip_cot_positive",
    "peak_vertical_grf_bw",
    "spectral_radius",
    "held",
    "solution",
    "branch",
    "period",
    "second_takeoff_condition",
)


def point_record(point: BranchPoint, number: int) -> dict:
    """The ``branch.json`` entry of one point, its solution in ``points/<number>`` (a path
    relative to the branch directory)."""
    sol, two = point.solution, point.second
    d = sol.data  # the document write_solution writes: made once
    hip, cot = d["work"].get("hip", {}), d["cost_of_transport"]
    return {
        "parameter": point.parameter,
        "status": sol.status,
        "message": sol.message,
        "special": point.special,
        "note": point.note,
        "parameter_error": point.parameter_error,
        "heading": point.heading,
        "takeoff_condition": sol.raw.iterate.takeoff,
        "design": dp.file_values(sol.raw.iterate.D),
        "duty_factor": d["gait"]["duty_factor"],
        "touchdown_vy": d["touchdown"]["vy"],
        "hip_work_positive_J": hip.get("positive"),
        "hip_cot_positive": cot.get("positive"),
        "peak_vertical_grf_bw": d["metrics"].get("peak_vertical_grf_bw"),
        "spectral_radius": sol.stability.get("spectral_radius"),
        "multipliers": sol.stability.get("multipliers"),
        "held": point.held,
        "solution": f"points/{number:04d}/solution.json",
        "branch": point.branch,
        "period": 1 if point.second is None else 2,
        "second_stride": None if two is None else f"points/{number:04d}/stride2/solution.json",
        "second_takeoff_condition": None if two is None else two.raw.iterate.takeoff,
        "period_two_amplitude": None if two is None else amplitude((sol, two)),
    }


def point_files(directory: Path, points, first: int) -> list[dict]:
    """Write the solutions of ``points``, numbered from ``first`` (each atomically); their
    records. ``branch.json``, written after them, is what a resume reads. The point files are
    renamed into place without an fsync, as a sweep's case files (``files.unsynced``: a reader
    or a killed run never sees a partial file; only a power cut may lose one), which cost
    more than the rest of the writing (0.6 ms CPU a file here, 9 ms of waiting)."""
    records = [point_record(p, first + i) for i, p in enumerate(points)]
    files = [(directory / Path(r["solution"]).parent, p.solution) for p, r in zip(points, records)]
    files += [
        (directory / Path(r["second_stride"]).parent, p.second)
        for p, r in zip(points, records)
        if p.second is not None
    ]
    with unsynced():
        for folder, solution in files:  # a failed write raises here, before branch.json
            write_solution(folder, solution)  # names its file
    return records


def write_document(directory: Path, head: dict, records: list, special: list, ends: dict) -> Path:
    """``branch.json`` and ``branch.csv`` of the point ``records`` in branch order."""
    records = [
        {"index": i, **r}
        for i, r in enumerate({k: v for k, v in r.items() if k != "index"} for r in records)
    ]
    write_json(
        directory / "branch.json",
        {
            **head,
            "ends": ends,
            "points": records,
            "special_points": special,
            "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        },
    )
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, CSV_COLUMNS, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows({**r, "held": json.dumps(r["held"]) if r.get("held") else ""} for r in records)
    atomic_write(directory / "branch.csv", buffer.getvalue().encode())
    return directory


def write_branch(directory: str | Path, branch: Branch, problem) -> Path:
    """Write a new branch of ``problem`` (its start's problem) into ``directory``."""
    directory = Path(directory)
    head = {
        "schema_version": BRANCH_SCHEMA,
        "parameter": branch.key,
        "problem_digest": problem.digest(),
        "branches": [
            {
                "branch": o.branch,
                "period": o.period,
                "switched_at": o.switched_at,
                "side": o.side,
                "points": len(o.points),
                "end": o.end,
            }
            for o in branch.offshoots
        ],
    }
    records = point_files(directory, branch.points, 0)
    return write_document(directory, head, records, list(branch.special_points), branch.ends)


@dataclass(frozen=True)
class SavedBranch:
    """A ``branch.json`` read back (checked)."""

    directory: Path
    data: dict

    @property
    def next_number(self) -> int:
        """The number of the next point's folder (``points/NNNN``), after every saved one."""
        return 1 + max(int(Path(p["solution"]).parent.name) for p in self.data["points"])

    @property
    def resumable(self) -> tuple:
        """The directions that were interrupted or ran out of points."""
        return tuple(d for d, why in self.data["ends"].items() if why in RESUMABLE)


def read_branch(directory: str | Path, problem, key: str) -> SavedBranch:
    """The branch in ``directory`` of ``problem`` in ``key``; a one-line ``SpecError`` when the
    file is not a readable branch of that problem and key (corrupt, foreign, another run)."""
    path = Path(directory) / "branch.json"
    try:
        data = json.loads(path.read_text())
        points, ends = data["points"], data["ends"]
        if data["schema_version"] != BRANCH_SCHEMA or not points or not isinstance(ends, dict):
            raise ValueError("unexpected schema version or content")
        for p in points:
            float(p["parameter"]), p["status"], p["solution"], int(p["heading"])
            if not isinstance(p.get("held") or {}, dict):
                raise ValueError(f"`held` of a point is {p['held']!r}, not a mapping")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SpecError(
            f"{path}: not a readable branch of tslip-opt continue ({exc}); remove "
            f"it or write elsewhere (-o)"
        ) from None
    if data["parameter"] != key or data.get("problem_digest") != problem.digest():
        raise SpecError(
            f"{path}: a branch of another problem or parameter "
            f"({data['parameter']}); remove it or write elsewhere (-o)"
        )
    return SavedBranch(Path(directory), data)


def extend_branch(saved: SavedBranch, direction: str, arm: tuple, end: str) -> Path:
    """Add the points ``arm`` (outwards) continuing ``direction`` of a saved branch, with why
    it ended now."""
    data = saved.data
    new = point_files(saved.directory, arm, saved.next_number)
    old_special = list(data["special_points"])
    if direction == "down":
        records = [*reversed(new), *data["points"]]
        shifted = [{**s, "index": s["index"] + len(arm)} for s in old_special]
        special = [*special_points(tuple(reversed(arm))), *shifted]
    else:  # after the branch walked, before the points of the branches switched onto
        offset = sum(p.get("branch", 0) == 0 for p in data["points"])
        records = [*data["points"][:offset], *new, *data["points"][offset:]]
        special = [
            *({**s, "index": s["index"] + len(arm) * (s["index"] >= offset)} for s in old_special),
            *({**s, "index": s["index"] + offset} for s in special_points(arm)),
        ]
        special.sort(key=lambda s: s["index"])
    head = {
        k: data[k]
        for k in ("schema_version", "parameter", "problem_digest", "branches")
        if k in data
    }
    return write_document(saved.directory, head, records, special, {**data["ends"], direction: end})


FOLD_COLUMNS = (
    "fold_in_value",
    "parameter",
    "parameter_error",
    "status",
    "takeoff_condition",
    "duty_factor",
    "spectral_radius",
    "failure",
    "solution",
)


def write_folds(directory: str | Path, folds, problem, key: str, fold_in: str) -> Path:
    """Write a curve of folds (``fold_curve``) of ``problem`` in ``key`` along ``fold_in``:
    ``folds.json``, ``folds.csv`` and ``folds/NN/solution.json`` of every located fold."""
    directory = Path(directory)
    records = []
    for i, fold in enumerate(folds):
        if fold.point is None:
            records.append({"fold_in_value": fold.value, "failure": fold.failure})
            continue
        record = point_record(fold.point, i)
        record["solution"] = f"folds/{i:02d}/solution.json"
        write_solution(directory / "folds" / f"{i:02d}", fold.point.solution)
        records.append({"fold_in_value": fold.value, "failure": None, **record})
    write_json(
        directory / "folds.json",
        {
            "schema_version": BRANCH_SCHEMA,
            "parameter": key,
            "fold_in": fold_in,
            "problem_digest": problem.digest(),
            "folds": records,
            "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        },
    )
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, FOLD_COLUMNS, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(records)
    atomic_write(directory / "folds.csv", buffer.getvalue().encode())
    return directory
