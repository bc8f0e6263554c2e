"""A sweep written as one table (``output.table: npz``): each case's summary row is made by the
worker that solved it and sent back with its result, the parent writes every row into
``DIR/table.npz`` (``table_file``), and with ``output.case_files: certified`` a failed case
leaves no files of its own (its row is the record). Scales to atlases of thousands of cases:
the parent never reads the cases' files back. CasADi-free (the solving is ``run_chain``'s)."""

from __future__ import annotations

import shutil
import sys
from functools import partial
from pathlib import Path

from . import __version__
from .files import jsonable
from .results import case_directory
from .statuses import Status
from .sweep_run import RECORD, run_chain
from .sweep_skips import NO_SKIPS, Skips, skips_of
from .sweep_spec import Sweep
from .sweep_summary import case_row
from .table_file import TABLE_NAME, read_table, write_table

#: statuses of an earlier row that a resumed run solves again (they say nothing of the problem)
NOT_KEPT = {Status.SUCCESS, Status.TIMEOUT, Status.SKIPPED, "error", "not_run", "stale"}


def table_task(sweep: Sweep):
    """The task a table sweep runs for a chain of cases (picklable, for local processes and
    Dask workers alike)."""
    return partial(
        run_table_chain, case_files=sweep.spec.output.case_files, skips=skips_of(sweep)
    )


class RowSink(list):
    """The results of a table sweep as they reach the sweep's process, each row's column names
    interned: one string per column instead of one per row and column (a row unpickled from a
    worker brings its own), which halves what the parent holds (an atlas row: 13.6 -> 6.5 kB)."""

    def append(self, result: dict) -> None:
        if "row" in result:
            result["row"] = {sys.intern(key): value for key, value in result["row"].items()}
        super().append(result)


class _RowEvents:
    """The events sink of ``run_chain`` that adds each finished case's row to its result (and,
    for ``case_files: certified``, removes a failed case's files), then passes it on."""

    def __init__(self, events, chain: list, directory: Path, case_files: str):
        self.events, self.directory, self.case_files = events, directory, case_files
        self.cases = {case.case_id: case for case in chain}

    def put(self, result: dict) -> None:
        case = self.cases[result["case_id"]]
        row = case_row(case, self.directory, result.pop(RECORD, None))
        result["row"] = {
            **jsonable(row),  # as the file's row: NumPy scalars as numbers, NaN as None
            "problem_digest": case.digest,
            "tslip_opt_version": __version__,
        }
        if self.case_files == "certified" and result["status"] != Status.SUCCESS:
            shutil.rmtree(case_directory(self.directory, case.case_id), ignore_errors=True)
        if self.events is not None:
            self.events.put(result)


def run_table_chain(
    chain: list,
    all_cases: list,
    directory: str,
    events=None,
    finished=(),
    edges=(),
    case_files: str = "all",
    skips: Skips = NO_SKIPS,
) -> list[dict]:
    """``run_chain``, each result with its case's summary row (``row``)."""
    rows = _RowEvents(events, chain, Path(directory), case_files)
    return run_chain(chain, all_cases, directory, rows, finished, edges, skips)


def earlier_rows(directory: Path) -> dict:
    """case id -> row of the table an earlier run left in ``directory`` ({} without one)."""
    path = Path(directory) / TABLE_NAME
    return {row["case_id"]: row for row in read_table(path)} if path.exists() else {}


def _kept(row: dict | None, case) -> bool:
    """Is an earlier row a failure of the identical problem under this version?"""
    return (
        row is not None
        and row.get("problem_digest") == case.digest
        and row.get("tslip_opt_version") == __version__
        and row.get("status") not in NOT_KEPT
    )


def keep_table_failures(plan: dict, sweep: Sweep, directory: Path, retry_failed: bool) -> dict:
    """``resume_plan`` for a table sweep: a failure kept in the earlier table (its case has no
    files with ``case_files: certified``) is ``failed``, kept, unless ``retry_failed``."""
    if retry_failed:
        return plan
    earlier = earlier_rows(directory)
    return {
        case.case_id: "failed"
        if plan[case.case_id] == "new" and _kept(earlier.get(case.case_id), case)
        else plan[case.case_id]
        for case in sweep.cases
    }


def write_sweep_table(sweep: Sweep, directory: Path, results: list[dict]) -> list[dict]:
    """Write ``DIR/table.npz``, a row per case in grid order: this run's row, else the earlier
    table's of the identical problem (a kept failure), else the row of its files (not run)."""
    fresh = {r["case_id"]: r["row"] for r in results if "row" in r}
    earlier = earlier_rows(directory)
    rows = []
    for case in sweep.cases:
        row = fresh.get(case.case_id) or earlier.get(case.case_id)
        if row is None or row.get("problem_digest") != case.digest:
            row = case_row(case, directory)
        rows.append(row)
    write_table(Path(directory) / TABLE_NAME, rows)
    return rows
