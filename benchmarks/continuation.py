"""Benchmark: one continuation branch (``tslip-opt continue``), every point re-solved by Newton's
method, certified by the re-simulation, analysed, with and without its Floquet multipliers.

    python benchmarks/continuation.py              # the 4 m/s VPA in the VP radius, 200 points
    python benchmarks/continuation.py --points 20  # a smoke test
    python benchmarks/continuation.py --compiled   # graph and cached libraries, side by side

Writes benchmarks/results/continuation.json (--compiled: continuation_compiled.json).
``--compiled`` times each branch on CasADi's graph, then on the compiled libraries in the
cache (TSLIP_OPT_COMPILE=always) with the corrector still on the graph (the code before the
corrector used the libraries: the baseline; both one point after the other), then fully
compiled with the points' gaits computed one after the other in this process
(``compiled_serial``, ``--jobs 1``: the code before the workers), then fully
compiled with them computed by this process and ``--jobs`` - 1 forked workers beside the
corrector (``compiled``; default: the usable cores), in the same process, round robin; it
builds nothing: a structure whose library is not in the cache is solved on the graph and
listed under ``not_cached``. It also clocks the stages of the compiled branch with
multipliers, and of its baseline, computed in this process one point after the other, and
writes their point files (``write_branch``) into a temporary directory: ``stages`` holds the
CPU seconds of each stage (``--profile``: cProfile's top too). ``cpu_seconds``: this
process's and its workers'. The machine's load and the reference workload of
benchmarks/run.py (the same machine ran it in 16.8-23 ms) say how busy the machine was.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import resource
import sys
import tempfile
import time
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.run import reference_workload_ms
from tslip_opt import codegen, continuation, period_two
from tslip_opt import gait_system as gs
from tslip_opt import solver as sv
from tslip_opt.api import solve
from tslip_opt.branch_files import write_branch
from tslip_opt.continuation import continue_branch
from tslip_opt.spec import load_problem
from tslip_opt.workers import usable_cores


def branch_of(problem, points: int, step: float, start=None, jobs: int = 1):
    """One upward branch in ``vp.radius`` from ``start`` (default: the problem's gait), its
    points' gaits computed by ``jobs`` processes."""
    start = start or solve(problem)
    return continue_branch(
        problem,
        "vp.radius",
        step=step,
        max_points=points,
        directions=("up",),
        start=start,
        jobs=jobs,
    )


def _cpu_s() -> float:
    """CPU seconds of this process and of its ended (waited-for) children: the workers."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def timed_branch(problem, points: int, step: float, jobs: int) -> dict:
    """Time one upward branch in ``vp.radius`` from the problem's certified gait."""
    start = solve(problem)
    t0, c0 = time.perf_counter(), _cpu_s()
    branch = branch_of(problem, points, step, start, jobs)
    elapsed, cpu = time.perf_counter() - t0, _cpu_s() - c0
    computed = branch.arms["up"]
    return {
        "points": len(computed),
        "certified": sum(p.solution.success for p in computed),
        "seconds": elapsed,
        "ms_per_point": 1e3 * elapsed / max(len(computed), 1),
        "cpu_seconds": cpu,  # this process's and its workers' CPU: less sensitive to load
        "jobs": jobs,
        "end": branch.ends["up"],
        "radius_range": [branch.start.parameter, computed[-1].parameter if computed else None],
    }


def cached_only() -> list:
    """Compiling switched off: a missing library is recorded (its structure then runs on
    CasADi's graph) instead of built, whatever TSLIP_OPT_COMPILE says; returns the list it
    fills."""
    missing = []
    codegen._compile = lambda key, wait: missing.append(codegen.describe(key))
    return missing


#: ``--compiled``'s runs: label -> (TSLIP_OPT_COMPILE, the corrector on the libraries, the
#: processes computing the points' gaits, None: ``--jobs``)
MODES = {
    "graph": ("never", False, 1),
    "compiled_corrector_on_graph": ("always", False, 1),
    "compiled_serial": ("always", True, 1),
    "compiled": ("always", True, None),
}


def runs(problem, args) -> dict:
    """The timed branches, with and without multipliers; with ``--compiled`` each on the
    graph, on the libraries with the corrector on the graph (the baseline) and fully
    compiled, one right after the other so that all see the same machine load; each
    ``--repeats`` times, the fastest reported (and every time in ``seconds_each``)."""
    modes = MODES if args.compiled else {"": (codegen.mode(), True, None)}
    library = gs.compiled_library
    runs = {}
    for _ in range(args.repeats):  # round robin: every mode sees the same spells of load
        for name, pr in (
            ("with_multipliers", problem),
            ("without_multipliers", problem.replace({"analysis.stability": False})),
        ):
            for label, (mode, corrector, jobs) in modes.items():
                os.environ["TSLIP_OPT_COMPILE"] = mode
                gs.compiled_library = library if corrector else (lambda key: None)
                run = timed_branch(pr, args.points, args.step, jobs or args.jobs)
                runs.setdefault("_".join(filter(None, (name, label))), []).append(run)
    gs.compiled_library = library
    return {
        label: {
            **min(each, key=lambda r: r["seconds"]),
            "seconds_each": [r["seconds"] for r in each],
            "cpu_seconds_each": [r["cpu_seconds"] for r in each],
        }
        for label, each in runs.items()
    }


#: the stages of a branch point: (module, the name the continuation calls it by) -> stage
STAGES = {
    (sv, "solve_newton"): "Newton's check at the parameter",
    (period_two, "certify"): "certificate (re-simulation)",  # period_two.certified_gait's
    (period_two, "sample_trajectory"): "trajectory sampling",
    (period_two, "analyze"): "analysis (work, energy, CoT)",
    (continuation, "gait_stability"): "multipliers",
}
REST = "corrector (predictor, Newton, tangent, test functions) and the rest"
FILES = "point files (write_branch)"


@contextmanager
def stage_clock():
    """CPU seconds spent in each of ``STAGES`` while the block runs (the functions wrapped
    with clocks for its duration; unlike cProfile's, no overhead on the stages' own calls)."""
    totals, originals = Counter(), {where: getattr(*where) for where in STAGES}

    def clocked(where, fn):
        def wrapper(*args, **kwargs):
            c0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                totals[STAGES[where]] += time.process_time() - c0

        return wrapper

    for where, fn in originals.items():
        setattr(*where, clocked(where, fn))
    try:
        yield totals
    finally:
        for (module, name), fn in originals.items():
            setattr(module, name, fn)


def stages(problem, args) -> dict:
    """``clocked`` of the compiled branch with multipliers, and of the same with the corrector
    on the graph (the baseline), one right after the other."""
    library = gs.compiled_library
    out = {"compiled": clocked(problem, args)}
    gs.compiled_library = lambda key: None
    out["compiled_corrector_on_graph"] = clocked(problem, args)
    gs.compiled_library = library
    return out


def clocked(problem, args) -> dict:
    """The CPU seconds of each stage of one compiled branch with multipliers (``STAGES``; the
    corrector is the rest) and of writing its files into a temporary directory."""
    os.environ["TSLIP_OPT_COMPILE"] = "always"
    start = solve(problem)
    with tempfile.TemporaryDirectory() as directory, stage_clock() as seconds:
        c0 = time.process_time()
        branch = branch_of(problem, args.points, args.step, start)
        seconds[REST] = time.process_time() - c0 - sum(seconds.values())
        c0, t0 = time.process_time(), time.perf_counter()
        write_branch(directory, branch, problem)
        seconds[FILES] = time.process_time() - c0
    files_wall = time.perf_counter() - t0  # their fsyncs wait without CPU
    return {"points": len(branch.points), "cpu_seconds": dict(seconds), "files_s": files_wall}


def profile_top(problem, args, rows: int = 30) -> None:
    """cProfile of one compiled branch with multipliers: the functions by cumulative time."""
    os.environ["TSLIP_OPT_COMPILE"] = "always"
    start = solve(problem)
    profile = cProfile.Profile()
    profile.runcall(branch_of, problem, args.points, args.step, start)
    pstats.Stats(profile).sort_stats("cumulative").print_stats(rows)


def main(argv=None) -> int:
    """Run the branches, write the report and print a line for each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--step", type=float, default=0.002, help="first step in vp.radius, m")
    parser.add_argument(
        "--compiled", action="store_true", help="also on the cached libraries (none built)"
    )
    parser.add_argument(
        "--profile", action="store_true", help="also print cProfile's top of a compiled branch"
    )
    parser.add_argument(
        "--repeats", type=int, default=1, help="runs of each branch (the fastest is reported)"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=usable_cores(),
        help="processes computing the points' gaits in the `compiled` runs (default: the "
        "usable cores, idle or not)",
    )
    parser.add_argument("--out", help="default: benchmarks/results/continuation[_compiled].json")
    args = parser.parse_args(argv)
    name = "continuation_compiled.json" if args.compiled else "continuation.json"
    args.out = args.out or str(ROOT / "benchmarks" / "results" / name)
    not_cached = cached_only() if args.compiled else []
    problem = load_problem(ROOT / "problems" / "ostrich_vpa.yaml")
    report = {
        "problem": "problems/ostrich_vpa.yaml, continued in vp.radius (up)",
        "machine": platform.platform(),
        "python": platform.python_version(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "load_average_1min_start": os.getloadavg()[0],
        "reference_workload_ms_start": reference_workload_ms(),
        **runs(problem, args),
        "stages": stages(problem, args) if args.compiled else None,
        "load_average_1min_end": os.getloadavg()[0],
        "reference_workload_ms_end": reference_workload_ms(),
        "not_cached": sorted(set(not_cached)),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    for name, r in report.items():
        if isinstance(r, dict) and "end" in r:
            print(
                f"{name:<30} {r['points']} points ({r['certified']} certified) in "
                f"{r['seconds']:.2f} s ({r['cpu_seconds']:.2f} s CPU): {r['ms_per_point']:.1f} "
                f"ms per point; ended: {r['end']}"
            )
    for label, clock in (report["stages"] or {}).items():
        print(f"stages, CPU seconds, {label}:")
        for stage, seconds in clock["cpu_seconds"].items():
            print(f"  {stage:<70} {seconds:6.2f} s")
        print(f"  {FILES + ', wall clock':<70} {clock['files_s']:6.2f} s")
    if args.profile:
        profile_top(problem, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
