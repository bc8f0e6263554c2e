"""Running a sweep: each case solved from its solved grid neighbours, then the built-in guess
(continuation chains), resumable (``resume_plan``), one sweep per directory (``SweepLock``),
serially, on local processes or on a Dask cluster, with a progress bar."""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import cache, partial
from pathlib import Path

from . import __version__
from .errors import SpecError, UsageError
from .results import case_directory
from .statuses import Status
from .sweep_skips import (
    AUDIT_NAME,
    NO_SKIPS,
    SKIP_NAME,
    Skips,
    audit_record,
    skip_lines,
    skip_record,
    skips_of,
)
from .sweep_spec import Case, Sweep, continuation_order, neighbour_map, neighbours
from .sweep_summary import write_summary

LOCK_NAME = ".sweep.lock"


def _earlier(directory: Path, case: Case) -> dict | None:
    """The case's solution.json from an earlier run of the identical problem, else None
    (missing, partial, foreign, or of another problem: the case is solved again)."""
    from .results import read_solution_json
    try:
        data = read_solution_json(case_directory(directory, case.case_id) / "solution.json")
    except SpecError:
        return None
    return data if data.get("problem_digest") == case.digest else None


def _certified_iterate(directory: Path, case: Case):
    """The warm-start iterate of an already certified case with the identical problem, else None."""
    from .results import iterate_from_solution
    data = _earlier(directory, case)
    if data is None or data["status"] != Status.SUCCESS:
        return None
    try:
        return iterate_from_solution(
            data, case_directory(directory, case.case_id) / "solution.json"
        )
    except SpecError:  # a corrupt `nlp` section: solve the case again
        return None


def _kept_skip(folder: Path, case: Case) -> bool:
    """Is the case folder's skipped.json of the identical problem and this tslip-opt version?"""
    import json

    try:
        record = json.loads((folder / SKIP_NAME).read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(record, dict) and record.get("problem_digest") == case.digest
            and record.get("tslip_opt_version") == __version__)


def resume_plan(sweep: Sweep, directory: Path, retry_failed: bool = False) -> dict[str, str]:
    """What a run does with each case (case id -> ``certified``: kept; ``failed``: an earlier
    failure of the identical problem under this tslip-opt version, kept unless
    ``retry_failed``; ``retry``: an earlier result solved again (another problem or version,
    a time-out or a crash, which say nothing of the problem, or ``retry_failed``); ``new``:
    never run). A kept failure would only repeat (the paper grid's infeasible cases); so would
    a skip, kept as a failure while the sweep infers skips (``_kept_skip``)."""
    plan, provisional = {}, provisional_cases(directory)
    for case in sweep.cases:
        data, folder = _earlier(directory, case), case_directory(directory, case.case_id)
        if data is not None and data["status"] == Status.SUCCESS:
            plan[case.case_id] = "certified"
        elif case.case_id in provisional:  # started early, and the run ended before it settled
            plan[case.case_id] = "retry"
        elif (data is not None and not retry_failed and data["status"] != Status.TIMEOUT
              and data.get("tslip_opt_version") == __version__):
            plan[case.case_id] = "failed"
        elif not retry_failed and sweep.infer_skips and _kept_skip(folder, case):
            plan[case.case_id] = "failed"  # (a skip: kept as a failure is, no start for others)
        elif any((folder / name).exists() for name in ("solution.json", "error.json", SKIP_NAME)):
            plan[case.case_id] = "retry"
        else:
            plan[case.case_id] = "new"
    return plan


#: DIR's list of the cases started early (``Early``) whose failure is not final yet (a neighbour
#: that may still certify would have them solved again): a run interrupted then leaves it, and
#: the resumed run solves them again instead of keeping the failure (``resume_plan``)
PROVISIONAL_NAME = "provisional.json"


def provisional_cases(directory: Path) -> set[str]:
    """The case ids in ``DIR/provisional.json`` (none when it is missing or unreadable)."""
    import json

    try:
        return set(json.loads((Path(directory) / PROVISIONAL_NAME).read_text())["cases"])
    except (OSError, ValueError, KeyError, TypeError):
        return set()


def _provisional(directory: Path, recorded: set, now: set) -> set:
    """Record the early failures not final yet (``now``: failed early and waiting for a
    neighbour, or to be solved again) in ``PROVISIONAL_NAME`` when they differ from those
    ``recorded``; the file removed when there are none. Returns ``now``."""
    from .files import write_json

    if now == recorded:
        return now
    path = Path(directory) / PROVISIONAL_NAME
    if now:
        write_json(path, {"cases": sorted(now), "why": "started early; solved again on resume"})
    else:
        path.unlink(missing_ok=True)
    return set(now)


def resume_message(plan: dict[str, str]) -> str | None:
    """One line on what a resumed run keeps and solves again; None for a fresh run."""
    n = {kind: sum(v == kind for v in plan.values()) for kind in ("certified", "failed", "retry")}
    if not any(n.values()):
        return None
    return (f"resuming: {n['certified']} certified and {n['failed']} failed cases kept from "
            f"earlier runs{' (--retry-failed solves the failed again)' if n['failed'] else ''}, "
            f"{n['retry']} earlier results solved again, {len(plan) - sum(n.values())} new cases")


def solve_case(case: Case, directory: Path, starts: list) -> tuple[dict, object]:
    """Solve one case from each start in turn until certified; write its result. Never raises.
    Returns the result record and the certified iterate (None when not certified)."""
    from . import strategy
    from .api import solve
    from .files import write_json
    from .solution import write_solution
    out = case_directory(directory, case.case_id)
    t0 = time.perf_counter()
    deadline = t0 + case.problem.solver.max_wall_time_s  # one limit for all retries of the case
    tried = []
    # from the built-in guess, the take-off guard of the nearest solved neighbour is tried first
    prefer = next((start.takeoff for _, start in starts if start.takeoff), None)
    try:
        guess = cache(lambda: strategy.start_violation(case.problem, starts[-1][1], True, prefer))
        for i, (label, start) in enumerate(starts):
            last = i == len(starts) - 1
            if not last:
                here = strategy.start_violation(case.problem, start, False, prefer)
                if strategy.too_far(here, guess):
                    tried.append((f"{label} (skipped: constraint violation {here:.3g} there, "
                                  f"{guess():.3g} at the default guess)", ()))
                    continue
            # neighbours get the quick strategies; the last start (the built-in guess) all of them
            sol = solve(case.problem, start=start, deadline=deadline, thorough=last, prefer=prefer)
            tried.append((label, sol.attempts))
            if sol.success or time.perf_counter() >= deadline or sol.optimisation:
                break  # (a design search scans from the built-in guess itself: once is enough)
        sol = replace(sol, starts=tuple(tried))
        write_solution(out, sol)
        _remove(out, "error.json", SKIP_NAME, AUDIT_NAME)
        result = {"case_id": case.case_id, "status": sol.status, "start": tried[-1][0],
                  "wall_time_s": time.perf_counter() - t0, RECORD: sol.data}
        if sol.status == Status.NOT_CONVERGED:  # its closest point, where a fit may start
            result[POINTS] = {sol.raw.iterate.takeoff: sol.raw.iterate}
        return result, sol.raw.iterate if sol.success else None
    except Exception as exc:  # noqa: BLE001 - a crashing case is recorded, the sweep goes on
        _remove(out, "solution.json", SKIP_NAME, AUDIT_NAME)
        error = {
            "status": "error",
            "message": f"{type(exc).__name__}: {exc}",
            "problem_digest": case.digest,
        }
        write_json(out / "error.json", error)
        return (
            {
                "case_id": case.case_id,
                "status": "error",
                "start": None,
                "wall_time_s": time.perf_counter() - t0,
                RECORD: error,
            },
            None,
        )


#: a result's key, within a worker only: the document of the file the case's result was written
#: to (solution.json, error.json or skipped.json), for a table sweep's row (``sweep_table``)
#: without reading the file back; removed before the result leaves the worker
RECORD = "record"

#: a result's key, from a worker to the sweep's process only: a case without a gait's points of
#: local infeasibility ({take-off guard: iterate}: the least-violation fits' last points, or the
#: full solve's closest point), where its grid neighbours' fits start (``strategy.local_verdict``)
POINTS = "points"


def _remove(folder: Path, *names: str) -> None:
    """Delete these files of a case folder (an earlier run's records the new one replaces)."""
    for name in names:
        (folder / name).unlink(missing_ok=True)


def solve_or_skip(case: Case, directory: Path, starts: list, guess, edges: list,
                  skips: Skips, points: list = ()) -> tuple[dict, object]:
    """``solve_case`` from ``starts`` (the solved neighbours) then ``guess`` (the built-in
    guess), unless ``skips`` infers that the case has no gait (``sweep_skips``: no solved
    neighbour, some in ``edges``, and the least-violation fits from their ``points`` ((label,
    ``POINTS``) of the neighbours) end at points of local infeasibility with every guard): then
    the case is skipped, or, when drawn for the audit, solved and the audit recorded. The
    result says whether the case is an edge (``EDGE``). Never raises."""
    if not (skips.infer and edges and not starts):
        result, it = solve_case(case, directory, [*starts, guess])
        result = {**result, EDGE: bool(starts) and result["status"] == Status.NOT_CONVERGED}
    else:
        result, it = _infer(case, directory, guess, edges, skips, list(points))
    return {**result, LONE: not starts and it is None}, it


#: a result's flag: the case ended without a gait (skipped, or not certified) with no solved
#: grid neighbour to start from; it is solved again from a neighbour's gait once one certifies
#: (``_solve_chain``, ``_schedule``), as if it had waited for it, so that no skip or failure
#: stands next to a certified gait it was never started from
LONE = "lone"


#: a result's flag: a case without a gait whose grid neighbours may be inferred to have none
#: either (``solve_or_skip``): one that did not converge from a solved neighbour's gait (nor
#: from the built-in guess: the edge of a region without gaits) or, without a solved neighbour,
#: next to such an edge; or one skipped by inference. A failure far from any gait (a grid's
#: centre) starts no inference.
EDGE = "edge"


def _verdict(case: Case, guess, points: list):
    """The case's ``strategy.local_verdict`` from its neighbours' points and the built-in
    ``guess``, None without one
    (no points, no square NLP, or an error: the full solve records what fails)."""
    from . import strategy
    try:
        guards = strategy.verdict_guards(case.problem, guess[1])
        if not (guards and points):
            return None
        return strategy.local_verdict(case.problem, guards, points, guess)
    except Exception:  # noqa: BLE001 - no verdict: the full solve records what fails
        return None


def _infer(case: Case, directory: Path, guess, edges: list, skips: Skips,
           points: list) -> tuple[dict, object]:
    """``solve_or_skip`` for a case with no solved neighbour and some ``edges`` around: its
    local verdict, then the skip, or the full solve (no verdict: from the root found, if any,
    then the guess; or an audit)."""
    from .files import write_json
    t0 = time.perf_counter()
    verdict = _verdict(case, guess, points)
    if verdict is None or not verdict.infeasible:
        start = [] if verdict is None or verdict.root is None else [
            ("root of the least-violation fit", verdict.root)]
        result, it = solve_case(case, directory, [*start, guess])
        return {**result, EDGE: result["status"] == Status.NOT_CONVERGED}, it
    if skips.audited(case.case_id):  # solved as if not inferred; an edge unless certified
        result, it = solve_case(case, directory, [guess])
        audit = audit_record(result["status"])
        write_json(case_directory(directory, case.case_id) / AUDIT_NAME, audit)
        if it is None:  # this case's own points of local infeasibility, one a guard
            result[POINTS] = verdict.points
        return {**result, "skip_audit": audit["skip_audit"], EDGE: it is None}, it
    out = case_directory(directory, case.case_id)
    _remove(out, "solution.json", "trajectory.npz", "error.json", AUDIT_NAME)
    record = skip_record(case, edges, verdict.fits, time.perf_counter() - t0)
    write_json(out / SKIP_NAME, record)
    result = {"case_id": case.case_id, "status": Status.SKIPPED, "start": None,
              "wall_time_s": time.perf_counter() - t0, EDGE: True, RECORD: record,
              POINTS: verdict.points}
    return result, None


def neighbour_starts(
    case: Case, all_cases: list, solved: dict, directory: Path, finished=(), near=None
) -> list:
    """(label, iterate) of the solved grid neighbours of ``case``, the latest finished first:
    this chain's (``solved``, in solve order) and those on disk from other workers and earlier
    runs (``finished``: case ids in the order they finished, if known). The latest finished is
    the neighbour the continuation reached last, the likeliest to share this case's take-off
    guard where the guard changes across the grid. ``near``: the case's neighbours, if known
    (``neighbour_map``)."""
    recency = {case_id: i for i, case_id in enumerate([*finished, *solved])}
    near = neighbours(case, all_cases) if near is None else near
    starts = []
    for nb in sorted(near, key=lambda nb: -recency.get(nb.case_id, -1)):
        it = solved.get(nb.case_id) or _certified_iterate(directory, nb)
        if it is not None:
            starts.append((f"neighbour {nb.case_id}", it))
    return starts


def run_chain(chain: list, all_cases: list, directory: str, events=None, finished=(),
              edges=(), skips: Skips = NO_SKIPS) -> list[dict]:
    """Solve a continuation chain in order; each case starts from its solved grid neighbours
    (``neighbour_starts``), then from the built-in guess, or is skipped by inference
    (``solve_or_skip``; ``edges``: ids of ``EDGE`` cases finished by other workers, or a
    mapping of them to their ``POINTS``, which the inferences start from). A case without a
    gait's result carries its ``POINTS``, for the chains that run later.
    Chains run one at a time per process (``solver.SOLVER_LOCK``, also in a Dask worker that
    runs several tasks on threads); the case files are written ``files.unsynced``; BLAS runs
    on one thread (``threadpoolctl``: the workers already fill the cores, and BLAS threads
    spinning on the small products of the solves and fits took them from each other: a
    least-violation fit step 1.0-1.2 ms on 2 threads against 0.6-0.7 ms on one)."""
    from threadpoolctl import threadpool_limits

    from .files import unsynced
    from .solver import SOLVER_LOCK  # here: the sweep's own process never imports CasADi
    points = {c: pts for c, pts in edges.items() if pts} if isinstance(edges, dict) else {}
    with SOLVER_LOCK, unsynced(), threadpool_limits(1, user_api="blas"):
        return _solve_chain(chain, all_cases, Path(directory), events, finished, set(edges),
                            skips, points)


def _solve_chain(chain: list, all_cases: list, directory: Path, events, finished, edges: set,
                 skips: Skips, points: dict) -> list[dict]:
    """``run_chain``: the chain's cases in order, and each ``LONE`` case of it again, from the
    new gait, as soon as a neighbour certifies (until none is left)."""
    results, solved, around, queue = {}, {}, neighbour_map(all_cases), list(chain)
    while queue:
        case = queue.pop(0)
        result = _chain_case(case, all_cases, directory, finished, edges, skips, points, solved,
                             around)
        if case.case_id in solved:  # its LONE neighbours of this chain are solved next
            queued = {c.case_id for c in queue}
            queue[:0] = [nb for nb in around[case.case_id] if nb.case_id not in queued
                         and results.get(nb.case_id, {}).get(LONE)]
        if events is not None:
            events.put(result)
        result.pop(RECORD, None)
        results[case.case_id] = result
    return list(results.values())


def _chain_case(case, all_cases, directory, finished, edges: set, skips, points: dict, solved,
                around) -> dict:
    """One case of ``_solve_chain``: resumed if certified on disk, else ``solve_or_skip``;
    ``solved``, ``edges`` and ``points`` updated with what it gave."""
    from .solver import default_iterate
    cached = _certified_iterate(directory, case)
    if cached is not None:
        solved[case.case_id] = cached
        return {"case_id": case.case_id, "status": Status.SUCCESS, "start": "resumed",
                "wall_time_s": 0.0}
    near = around[case.case_id]
    starts = neighbour_starts(case, all_cases, solved, directory, finished, near)
    beyond = [nb.case_id for nb in near if nb.case_id in edges]
    guess = ("default guess", default_iterate(case.problem))
    found = [(f"neighbour {c}", points[c]) for c in beyond if c in points]
    result, it = solve_or_skip(case, directory, starts, guess, beyond, skips, found)
    if it is not None:
        solved[case.case_id] = it
    (edges.add if result.get(EDGE) else edges.discard)(case.case_id)
    if result.get(POINTS):
        points[case.case_id] = result[POINTS]
    else:
        points.pop(case.case_id, None)
    return result


@dataclass
class SweepLock:
    """A lock file so that two sweeps never write into the same directory at once."""

    directory: Path
    path: Path = field(init=False)

    def __post_init__(self):
        self.path = Path(self.directory) / LOCK_NAME

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pid = self._owner()
                if pid is not None and _alive(pid):
                    raise SpecError(f"{self.directory}: another sweep (pid {pid}) is writing here; "
                                    f"wait for it or use another output directory") from None
                self.path.unlink(missing_ok=True)  # stale lock of a killed sweep
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            return self
        raise SpecError(f"{self.directory}: cannot take the sweep lock {self.path}")

    def _owner(self):
        try:
            return int(self.path.read_text().strip())
        except (OSError, ValueError):
            return None

    def __exit__(self, *exc):
        if self._owner() == os.getpid():
            self.path.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def run_sweep(sweep: Sweep, directory: Path, jobs: int = 1, dask: str | None = None,
              progress: bool = True, retry_failed: bool = False, log=None) -> list[dict]:
    """Solve every case, except the certified identical ones and (unless ``retry_failed``) the
    identical ones that failed under this version (``resume_plan``), and write the summaries,
    which list every case. ``log``: called with a line on what a resumed run keeps."""
    directory = Path(directory)
    engine = _dask_engine(dask) if dask else None
    with SweepLock(directory):
        _remove_partial_writes(directory)
        plan = resume_plan(sweep, directory, retry_failed)
        task, sink = _table_hooks(sweep)
        if sweep.spec.output.table is not None:
            from .sweep_table import keep_table_failures
            plan = keep_table_failures(plan, sweep, directory, retry_failed)
        message = resume_message(plan)
        if log is not None and message:
            log(message)
        # a kept failure is no grid neighbour's start: the cases to run can leave it out
        todo = replace(sweep, cases=tuple(c for c in sweep.cases if plan[c.case_id] != "failed"))
        try:
            if dask:
                results = _run_dask(todo, directory, jobs, dask, progress, engine, task, sink)
            elif jobs > 1 and len(todo.cases) > 1:
                results = _run_processes(todo, directory, jobs, progress, task, sink)
            else:
                results = _run_serial(todo, directory, progress, task, sink)
        finally:
            if sweep.spec.output.table is None:
                write_summary(sweep, directory)
            else:  # the rows of the cases finished so far, also when interrupted
                from .sweep_table import write_sweep_table
                write_sweep_table(sweep, directory, sink)
    for line in skip_lines(results) if log is not None else ():
        log(line)
    return results


def _table_hooks(sweep: Sweep) -> tuple:
    """(the task that runs a chain of cases, with the sweep's ``Skips``; the list their results
    are collected in): for ``output.table`` the rows are made by the workers and written as one
    table."""
    if sweep.spec.output.table is None:
        return partial(run_chain, skips=skips_of(sweep)), []
    from .sweep_table import RowSink, table_task
    return table_task(sweep), RowSink()


def _remove_partial_writes(directory: Path) -> None:
    """Delete temporary files left by a killed sweep (the real files are written by rename)."""
    for tmp in Path(directory).glob("cases/*/.*"):
        if tmp.is_file() and any(
            tmp.name.startswith(f".{n}.")
            for n in ("solution.json", "trajectory.npz", "error.json", SKIP_NAME, AUDIT_NAME)
        ):
            tmp.unlink(missing_ok=True)


def _progress_bar(total: int, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, disable=not enabled, unit="case", dynamic_ncols=True)


def _advance(bar, result, counts):
    counts[result["status"] == Status.SUCCESS] += 1
    bar.set_postfix_str(f"{result['case_id']}: {result['status']} | certified {counts[True]}, "
                        f"failed {counts[False]}")
    bar.update(1)


def _run_serial(sweep, directory, progress, task, sink=None):
    class _Events:
        def __init__(self, bar):
            self.bar, self.counts, self.seen = bar, {True: 0, False: 0}, {}

        def put(self, result):
            if result["case_id"] in self.seen:  # a LONE case solved again: its new result
                self.counts[False] -= 1
                self.bar.total += 1
                if sink is not None:
                    sink.remove(self.seen[result["case_id"]])
            self.seen[result["case_id"]] = result
            _advance(self.bar, result, self.counts)
            if sink is not None:
                sink.append(result)

    with _progress_bar(len(sweep.cases), progress) as bar:
        results = task(
            continuation_order(sweep.cases), list(sweep.cases), str(directory), _Events(bar)
        )
    for result in results:  # one chain: its points stayed in it
        result.pop(POINTS, None)
    return results


def _run_processes(sweep, directory, jobs, progress, task, sink=None):
    """The cases on a pool of ``jobs`` local worker processes (``_schedule``); all workers are
    started at once and import the solver stack while the first case waits for one of them.
    A Ctrl-C is the parent's: the workers ignore SIGINT (``_worker_start``; they start with it
    blocked, so none sees it before) and the parent ends them instead of waiting for their
    cases."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context(_start_method()),
                             initializer=_worker_start, initargs=(os.getpid(),)) as pool:
        try:
            with _sigint_blocked():
                for _ in range(jobs):  # one trivial task per worker: all are started now
                    pool.submit(os.getpid)
            return _schedule(pool, sweep, directory, jobs, progress, task, sink)
        except KeyboardInterrupt:
            for process in list(pool._processes.values()):  # no public way before Python 3.14
                process.terminate()
            raise


@contextmanager
def _sigint_blocked():
    """SIGINT blocked in this thread (a Ctrl-C stays pending until the block ends), so that
    the processes started meanwhile inherit the block."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


#: the most cases one task solves in a row (a continuation chain): a task's cost to schedule
#: (about 30 ms on Dask, a few ms on local processes) is paid once for the chain
MAX_CHAIN = 8


def _schedule(executor, sweep, directory, jobs, progress, task=run_chain, sink=None) -> list[dict]:
    """Chains of cases as tasks of ``executor`` (a ``concurrent.futures`` executor): a case is
    submitted once a grid neighbour has finished so that it starts from that gait, in
    continuation order, with up to ``MAX_CHAIN`` waiting cases that continue from it
    (``_chain``), at most ``jobs`` tasks at a time: the workers stay busy wherever the hard
    cases are. A worker that would wait takes a case early instead (``Early``), solved again
    if a neighbour it started without certifies. ``task`` runs a chain (``run_chain``, told
    which finished cases near its own are ``EDGE``s, with their ``POINTS``); the results go
    into ``sink`` as they come, if given."""
    from concurrent.futures import FIRST_COMPLETED, wait

    cases = list(sweep.cases)
    around = neighbour_map(cases)  # once: each task gets the neighbours of its cases only
    by_id = {c.case_id: c for c in cases}
    waiting, running, finished, certified = continuation_order(cases), {}, [], set()
    done_ids, edges = set(), {}  # the ids in ``finished``; EDGE case id -> its POINTS or None
    results, counts, early = ([] if sink is None else sink), {True: 0, False: 0}, Early()
    requeued, provisional = set(), set()  # early failures solved again; those not final yet
    latest = {}  # case id -> its result in ``results``
    with _progress_bar(len(cases), progress) as bar:
        while waiting or running:
            while waiting and len(running) < jobs:
                chain = _next_chain(waiting, around, certified, done_ids, running, jobs, early)
                if chain is None:
                    break
                for c in chain:
                    waiting.remove(c)
                near = {nb.case_id: nb for c in chain for nb in [c, *around[c.case_id]]}
                args = (chain, list(near.values()), str(directory), None, tuple(finished))
                beyond = {c: edges[c] for c in near if c in edges}
                running[executor.submit(task, *args, beyond)] = chain
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                running.pop(future)
                for result in future.result():
                    points = result.pop(POINTS, None)
                    results.append(result)
                    _advance(bar, result, counts)
                    success = result["status"] == Status.SUCCESS
                    if success:
                        certified.add(result["case_id"])
                    if result.get(EDGE):
                        edges[result["case_id"]] = points
                    else:  # (an early case solved again, certified now)
                        edges.pop(result["case_id"], None)
                    requeued.discard(result["case_id"])
                    latest[result["case_id"]] = result
                    lone = _lone_neighbours(result["case_id"], around, latest, early, success)
                    again, ended = early.settle(result["case_id"], success)
                    again += [c for c in lone if c not in again]
                    again += _started_too_soon(result, around, certified, early, again)
                    finished.extend(ended)
                    done_ids.update(ended)
                    for case_id in again:  # its failure is replaced by the new solve's result
                        results.remove(latest.pop(case_id))
                        edges.pop(case_id, None)
                        counts[False] -= 1
                        bar.total += 1
                        waiting.insert(0, by_id[case_id])
                        requeued.add(case_id)
                    provisional = _provisional(directory, provisional, early.failed | requeued)
    _provisional(directory, provisional, set())  # every case ran: each failure is final
    return results


def _started_too_soon(result: dict, around: dict, certified: set, early, again: list) -> list:
    """[the case] when its result is ``LONE`` although a neighbour has certified meanwhile
    (in another task while this case's chain ran): it is solved again from that gait."""
    case_id = result["case_id"]
    late = result.get(LONE) and any(nb.case_id in certified for nb in around[case_id])
    return [early.drop(case_id)] if late and case_id not in again else []


def _lone_neighbours(case_id: str, around: dict, latest: dict, early, success) -> list[str]:
    """The grid neighbours of a case just certified (``success``) whose results are ``LONE``,
    other than the early cases ``early`` solves again for this one: each is solved again from
    the new gait, and is no early case any more."""
    lone = [nb.case_id for nb in around[case_id] if success
            and latest.get(nb.case_id, {}).get(LONE)
            and case_id not in early.pending.get(nb.case_id, ())]
    return [early.drop(c) for c in lone]


def _next_chain(waiting, around, certified, finished: set, running, jobs, early) -> list | None:
    """The next task's chain (``_schedule``; ``finished``: the ids of the finished cases):
    from the first ready case (``_next_ready``), else one case started early (``early_case``,
    recorded in ``early``), else None (wait)."""
    case = _next_ready(waiting, around, certified, finished, bool(running))
    if case is not None:
        return _chain(case, waiting, around, _chain_length(len(waiting), jobs))
    case = early_case(waiting, around, finished)
    if case is None:
        return None
    early.start(case.case_id, [nb.case_id for nb in around[case.case_id]], finished)
    return [case]


def early_case(waiting: list, around: dict, finished: set):
    """A waiting case a worker may take before it is ready (``_next_ready``: none is, and a
    worker is idle): the first, in continuation order, with a finished grid neighbour. None of
    its neighbours is certified (it would be ready): it lies beyond the edge of a region
    without gaits, where the cases otherwise wait for each other and run one at a time."""
    for case in waiting:
        if any(nb.case_id in finished for nb in around[case.case_id]):
            return case
    return None


@dataclass
class Early:
    """The cases started early (``early_case``) and, for each, its neighbours that had not
    finished then. An early case without a gait is solved again once one of them certifies
    (then from that gait, as if it had waited for it), and counts as finished for its own
    neighbours only once none of them can (all finished without a gait): until then they wait
    for it, or start early themselves. So no case ends without a gait for want of a
    neighbour's gait it would have started from had it waited (one that certifies from the
    built-in guess keeps that gait)."""

    pending: dict = field(default_factory=dict)  # case id -> its neighbours not finished yet
    failed: set = field(default_factory=set)  # early cases whose solve found no gait
    gained: set = field(default_factory=set)  # early cases running when a neighbour certified

    def start(self, case_id: str, neighbours: list, finished: set) -> None:
        self.pending[case_id] = {c for c in neighbours if c not in finished}

    def settle(self, case_id: str, success: bool) -> tuple[list, list]:
        """A case's result came in: (early cases to solve again, cases now finished)."""
        if case_id not in self.pending:
            again, ended = [], [case_id]
        elif not success and case_id in self.gained:
            again, ended = [self.drop(case_id)], []
        elif success or not self.pending[case_id]:
            again, ended = [], [self.drop(case_id)]
        else:
            self.failed.add(case_id)
            again, ended = [], []
        for done in ended:  # each finished case settles the early cases waiting for it
            more_again, more_ended = self._neighbour_finished(done, success and done == case_id)
            again += more_again
            ended += more_ended
        return again, ended

    def _neighbour_finished(self, case_id: str, success: bool) -> tuple[list, list]:
        again, ended = [], []
        for early in [c for c, ids in self.pending.items() if case_id in ids]:
            self.pending[early].discard(case_id)
            if success and early in self.failed:
                again.append(self.drop(early))
            elif success:
                self.gained.add(early)
            elif early in self.failed and not self.pending[early]:
                ended.append(self.drop(early))
        return again, ended

    def drop(self, case_id: str) -> str:
        self.pending.pop(case_id, None)
        self.failed.discard(case_id)
        self.gained.discard(case_id)
        return case_id


def _chain_length(n_waiting: int, jobs: int) -> int:
    """How many cases a task takes: ``MAX_CHAIN``, fewer when few are left (every worker gets
    work to the end)."""
    return max(1, min(MAX_CHAIN, n_waiting // (2 * jobs)))


def _chain(case: Case, waiting: list, around: dict, length: int) -> list:
    """``case`` and, in continuation order, waiting cases next to a case of the chain (each
    continues from its neighbour's gait within the task), ``length`` cases at most."""
    chain, ids = [case], {case.case_id}
    for c in waiting:
        if len(chain) >= length:
            break
        if c.case_id not in ids and any(nb.case_id in ids for nb in around[c.case_id]):
            chain.append(c)
            ids.add(c.case_id)
    return chain


def _start_method() -> str:
    """``fork`` when it is safe, for workers that start sooner with the sweep already
    imported: on Linux, one thread, and CasADi not loaded (the CLI's parent never loads it; a
    process that has solved something may hold IPOPT/BLAS state a child must not inherit).
    Otherwise ``spawn``: a fresh interpreter per worker."""
    safe = (
        sys.platform.startswith("linux")
        and threading.active_count() == 1
        and "casadi" not in sys.modules
    )
    return "fork" if safe else "spawn"


def _worker_start(parent: int) -> None:
    """Set up a new worker: it ends with the sweep's process (Linux: a forked worker would
    otherwise wait for tasks forever once a killed parent is gone); SIGINT ignored (the parent
    handles a Ctrl-C and ends the workers); the solver stack imported now, so that the first
    case only solves (one BLAS thread: ``run_chain``)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the sweep's process died before that
        os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's (_run_processes)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    from . import api  # noqa: F401


def _next_ready(waiting: list, around: dict, certified: set, finished: set, busy: bool):
    """The first waiting case (continuation order) with a certified grid neighbour, or whose
    neighbours are all finished (no better start will come); if nothing is running, the first
    waiting case (the centre, or the next region cut off by failures). ``around``: case id ->
    its grid neighbours."""
    for case in waiting:
        ids = [nb.case_id for nb in around[case.case_id]]
        if any(c in certified for c in ids) or all(c in finished for c in ids):
            return case
    return None if busy else waiting[0]


# run by each worker of a local Dask cluster as it starts (a preload script): a Ctrl-C in the
# terminal reaches the workers too, and is the sweep's process to handle (it closes the cluster)
IGNORE_SIGINT = "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"


def _dask_engine(address: str):
    """``(distributed, N)`` for ``--dask ADDRESS`` (N: the workers of ``local:N``, else None),
    checked before anything is written: without the Dask extra a ``UsageError`` (exit 2) with
    the install command."""
    try:
        import distributed
    except ImportError:
        raise UsageError("`--dask` needs the optional Dask extra, not installed here: "
                         "pip install 'tslip-opt[dask]'") from None
    if not address.startswith("local:"):
        return distributed, None
    try:
        return distributed, int(address.split(":", 1)[1])
    except ValueError:
        raise SpecError(f"`--dask {address}`: expected local:N with a whole number N") from None


def _run_dask(sweep, directory, jobs, address, progress, engine, task, sink=None):
    """The cases on a Dask cluster (an existing scheduler, or ``local:N`` workers; ``engine``:
    ``_dask_engine(address)``), scheduled like the local processes through the client's
    ``concurrent.futures`` executor."""
    distributed, n = engine
    cluster = None
    if n is not None:
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address=None,
                                           preload=[IGNORE_SIGINT])
        client, jobs = distributed.Client(cluster), n
    else:
        client = distributed.Client(address)
        jobs = max(jobs, len(client.scheduler_info().get("workers", {})) or 1)
    try:  # workers may run elsewhere: an absolute result directory
        executor = client.get_executor(pure=False)
        return _schedule(executor, sweep, Path(directory).resolve(), jobs, progress, task, sink)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
