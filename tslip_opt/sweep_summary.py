"""Sweep summaries: one row per case (design, status and every scalar result of its
solution.json), written as ``DIR/summary.csv`` and ``DIR/summary.json``; CasADi-free."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from .results import case_directory
from .results import number as number  # (moved to results, beside SweepResult)
from .sweep_skips import SKIP_NAME, read_audit
from .sweep_spec import Sweep, lookup

SUMMARY_SECTIONS = ("metrics", "work", "energy", "cost_of_transport", "objectives", "stability",
                    "optimisation")
FREE_TORQUE = "free torque"  # the ``design`` of a gait with the VP focus released (vp.mode: free)


def _design_kind(problem: dict) -> str:
    """What a solved case is, for rankings: an ``optimised`` design (free VP radius), a
    ``grid`` one (its radius given; the VP angle may be freed, e.g. to hold a mean trunk angle
    in the body frame: no optimum of the VP) or the ``free torque`` reference."""
    if lookup(problem, "vp.mode") == "free":
        return FREE_TORQUE
    return "optimised" if lookup(problem, "free.vp_radius") else "grid"


def flatten(data: dict, prefix: str = "") -> dict:
    """Nested dict -> {"a.b.c": scalar}; lists are skipped."""
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        elif not isinstance(value, list):
            out[name] = value
    return out


def solution_row(data: dict) -> dict:
    """One summary row of a solution.json document (design, status, all scalar results)."""
    problem = data.get("problem", {})
    row = {
        "status": data.get("status"),
        "message": data.get("message"),
        "takeoff_condition": data.get("takeoff_condition"),
        "gait.speed": lookup(problem, "gait.speed"),
        "vp.radius": lookup(data, "vp.radius"),
        "vp.frame": lookup(problem, "vp.frame"),
        "vp.angle_deg": lookup(data, "vp.angle_deg"),
        "vp.mode": lookup(problem, "vp.mode"),
        "objective": "+".join(str(t.get("name")) for t in problem.get("objective") or []),
        "design": _design_kind(problem),
        "damping": lookup(data, "model.damping"),
        "touchdown_angle_deg": lookup(data, "touchdown.leg_angle_deg"),
        "duty_factor": lookup(data, "gait.duty_factor"),
        "solver.iterations": lookup(data, "solver.iterations"),
        "solver.solve_time_s": lookup(data, "solver.solve_time_s"),
        "verification.periodicity_residual": lookup(data, "verification.periodicity_residual"),
    }
    for section in SUMMARY_SECTIONS:
        row.update(flatten(data.get(section) or {}, section + "."))
    return row


def summary_rows(sweep: Sweep, directory: Path) -> list[dict]:
    """One row per case, from the files on disk (so interrupted and resumed sweeps agree)."""
    return [case_row(case, directory) for case in sweep.cases]


def case_row(case, directory: Path, data: dict | None = None) -> dict:
    """A case's summary row, from its files in the sweep ``directory``, or from ``data``, its
    record (the document of its solution.json, error.json or skipped.json) when in memory."""
    base = {"case_id": case.case_id, **{f"grid.{k}": v for k, v in case.values.items()}}
    folder = case_directory(directory, case.case_id)
    for name in ("solution.json", "error.json", SKIP_NAME) if data is None else ():
        try:
            data = json.loads((folder / name).read_text())
            break
        except (OSError, ValueError):
            continue
    if data is None:
        return {**base, "status": "not_run"}
    if data.get("problem_digest") != case.digest:
        return {**base, "status": "stale", "message": "result of a different problem"}
    if "nlp" not in data:
        row = {**base, "status": data.get("status"), "message": data.get("message")}
    else:
        row = {**base, **solution_row(data)}
    return {**row, **read_audit(folder)}


def rows_to_csv(rows: list[dict]) -> str:
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def write_summary(sweep: Sweep, directory: Path) -> list[dict]:
    from .files import atomic_write, write_json
    rows = summary_rows(sweep, directory)
    atomic_write(Path(directory) / "summary.csv", rows_to_csv(rows).encode())
    write_json(Path(directory) / "summary.json", {"sweep": sweep.source, "cases": rows})
    return rows
