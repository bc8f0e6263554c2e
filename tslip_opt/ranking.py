"""Rank certified designs by an objective, per group (``tslip-opt compare``)."""
from __future__ import annotations

from pathlib import Path

from .errors import SpecError
from .files import atomic_write
from .results import is_sweep, read_robustness, read_solution_json, read_sweep_rows
from .spec import OBJECTIVES
from .statuses import Status
from .sweep_summary import FREE_TORQUE, rows_to_csv, solution_row


def load_rows(paths) -> list[dict]:
    """Rows of sweep directories (summary.json) and solution directories, tagged by source."""
    rows = []
    for path in map(Path, paths):
        if is_sweep(path):
            robust = _robustness_columns(path)
            rows += [
                {"source": str(path), **row, **robust.get(row["case_id"], {})}
                for row in read_sweep_rows(path)
            ]
        elif (path / "solution.json").exists() or path.suffix == ".json":
            data = read_solution_json(path / "solution.json" if path.is_dir() else path)
            rows.append({"source": str(path), "case_id": path.name, **solution_row(data)})
        else:
            raise SpecError(f"{path}: neither a sweep directory (summary.json) nor a solution")
    return rows


def _robustness_columns(directory: Path) -> dict[str, dict]:
    """Per case id, the largest ground steps survived that ``tslip-opt perturb SWEEP_DIR
    --largest-step`` wrote to ``robustness.json``, as the columns a solution directory has
    (``stability.robustness.closed_loop.step_down_m``, ...); none without that file."""
    robustness = read_robustness(directory)
    if robustness is None:
        return {}
    try:
        return {
            c["case_id"]: {
                f"stability.robustness.{k}": v
                for k, v in c.items()
                if k.startswith(("open_loop.", "closed_loop."))
            }
            for c in robustness["cases"]
        }
    except (KeyError, TypeError, AttributeError) as exc:
        raise SpecError(f"{directory}/robustness.json: a case without its id ({exc})") from None


def objective_column(rows: list[dict], objective: str) -> str:
    """The column that measures ``objective``: a registered objective or any (suffix of a)
    column."""
    if objective in OBJECTIVES:
        if objective == "target_least_squares":
            raise SpecError("`--objective target_least_squares` depends on each problem's targets; "
                            "rank by a metric column instead")
        return f"objectives.{objective}"
    columns = {k for row in rows for k in row}
    if objective in columns:
        return objective
    matches = sorted(c for c in columns if c.endswith("." + objective))
    if len(matches) == 1:
        return matches[0]
    hint = f"; did you mean one of {', '.join(matches)}" if matches else ""
    raise SpecError(
        f"`--objective` = {objective!r}: not a registered objective ({', '.join(OBJECTIVES)}) "
        f"nor a summary column{hint}"
    )


def compare(paths, objective: str, by: str | None = None, maximize: bool = False) -> dict:
    """{group value: rows sorted best first} over the certified rows."""
    rows = load_rows(paths)
    column = objective_column(rows, objective)
    if by is not None and not any(by in row for row in rows):
        raise SpecError(f"`--by` = {by!r}: no such column")
    groups: dict = {}
    for row in rows:
        if row.get("status") != Status.SUCCESS or not isinstance(row.get(column), (int, float)):
            continue
        groups.setdefault(row.get(by) if by else "all", []).append(
            {**row, "objective_name": row.get("objective"), "objective": row[column]})
    for key in groups:
        groups[key].sort(key=lambda r: r["objective"], reverse=maximize)
        if not maximize:
            _percent_of_free_torque(groups[key], objective)

    def order(item):
        key = item[0]
        return (0, key, "") if isinstance(key, (int, float)) else (1, 0, str(key))

    return {"column": column, "groups": dict(sorted(groups.items(), key=order)),
            "failed": [r for r in rows if r.get("status") != Status.SUCCESS]}


def _percent_of_free_torque(rows: list[dict], objective: str) -> None:
    """Add ``percent_of_free_torque`` to each row of a group that holds free-torque gaits
    optimised for ``objective`` (``problems/free_torque.yaml``): 100 x the best of them over the
    row's value, how close the design comes to the optimal hip torque (100 %: as good)."""
    free = [
        r["objective"]
        for r in rows
        if r.get("design") == FREE_TORQUE and r.get("objective_name") == objective
    ]
    if not free:
        return
    reference = min(free)
    for r in rows:
        r["percent_of_free_torque"] = (
            100.0 * reference / r["objective"] if r["objective"] > 0 else None
        )


def format_comparison(table: dict, objective: str, by: str | None) -> str:
    """Ranking table per group with the winner, and the best optimised design next to the grid's."""
    lines = []
    for group, rows in table["groups"].items():
        lines.append(f"{by or 'all'} = {group}")
        percent = any("percent_of_free_torque" in r for r in rows)
        lines.append(
            f"  {'rank':>4}  {'case':<28} {'design':<11} {'vp.radius':>9} {'frame':<6} "
            f"{objective:>14}"
            + ("  % of free-torque optimum" if percent else "")
        )
        for i, r in enumerate(rows, 1):
            radius, share = r.get("vp.radius"), r.get("percent_of_free_torque")
            lines.append(
                f"  {i:>4}  {str(r.get('case_id'))[:28]:<28} {r.get('design', ''):<11} "
                f"{radius if radius is None else f'{radius:.3f}':>9} {str(r.get('vp.frame')):<6} "
                f"{r['objective']:>14.6g}" + (f"  {share:24.1f}" if share is not None else "")
            )
        grid = [r for r in rows if r.get("design") == "grid"]
        optimised = [r for r in rows if r.get("design") == "optimised"]
        if grid:
            lines.append(
                f"  winner (grid): {grid[0].get('case_id')} with {grid[0]['objective']:.6g}"
            )
        if optimised:
            searched = optimised[0].get("optimisation.summary")
            lines.append(
                f"  optimised design: {optimised[0].get('case_id')} at r_VP = "
                f"{optimised[0].get('vp.radius'):.4f} m with {optimised[0]['objective']:.6g}"
                + (f" ({searched})" if searched else "")
            )
    skipped = [r for r in table["failed"] if r.get("status") == Status.SKIPPED]
    if len(skipped) < len(table["failed"]):
        lines.append(
            "not ranked (not certified): "
            + ", ".join(str(r.get("case_id")) for r in table["failed"] if r not in skipped)
        )
    if skipped:
        lines.append(
            f"not ranked, {len(skipped)} skipped (inferred, not solved): "
            + ", ".join(str(r.get("case_id")) for r in skipped)
        )
    return "\n".join(lines)


def write_comparison(path: str | Path, table: dict) -> None:
    rows = [
        {"group": g, "rank": i, **r}
        for g, rs in table["groups"].items()
        for i, r in enumerate(rs, 1)
    ]
    atomic_write(path, rows_to_csv(rows).encode())
