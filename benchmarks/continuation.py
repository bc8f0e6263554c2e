"""Benchmark: one continuation branch (``tslip-opt continue``), every point re-solved by Newton's
method, certified by the re-simulation, analysed, with and without its Floquet multipliers.

    python benchmarks/continuation.py              # the 4 m/s VPA in the VP radius, 200 points
    python benchmarks/continuation.py --points 20  # a smoke test
    python benchmarks/continuation.py --compiled   # graph and cached libraries, side by side

Writes benchmarks/results/continuation.json (--compiled: continuation_compiled.json).
``--compiled`` times each branch on CasADi's graph and then on the compiled libraries in the
cache (TSLIP_OPT_COMPILE=always) in the same process, but builds nothing: a structure whose
library is not in the cache is solved on the graph and listed under ``not_cached``.

The corrector's Jacobians (dF/du, dF/dlambda) are
evaluated on the CasADi graph whatever ``TSLIP_OPT_COMPILE`` says (the compiled libraries hold
no dF/dlambda); Newton's check at each point uses the compiled library when there is one.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tslip_opt import codegen
from tslip_opt.api import solve
from tslip_opt.continuation import continue_branch
from tslip_opt.spec import load_problem


def timed_branch(problem, points: int, step: float) -> dict:
    """Time one upward branch in ``vp.radius`` from the problem's certified gait."""
    start = solve(problem)
    t0 = time.perf_counter()
    branch = continue_branch(
        problem, "vp.radius", step=step, max_points=points, directions=("up",), start=start
    )
    elapsed = time.perf_counter() - t0
    computed = branch.arms["up"]
    return {
        "points": len(computed),
        "certified": sum(p.solution.success for p in computed),
        "seconds": elapsed,
        "ms_per_point": 1e3 * elapsed / max(len(computed), 1),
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


def runs(problem, args) -> dict:
    """The timed branches, with and without multipliers; with ``--compiled`` each also on
    the cached libraries (TSLIP_OPT_COMPILE=always) right after the same one on the graph
    (never), so both see the same machine load."""
    modes = ("never", "always") if args.compiled else (codegen.mode(),)
    out = {}
    for name, pr in (
        ("with_multipliers", problem),
        ("without_multipliers", problem.replace({"analysis.stability": False})),
    ):
        for mode in modes:
            os.environ["TSLIP_OPT_COMPILE"] = mode
            label = (
                name
                if not args.compiled
                else f"{name}_{'graph' if mode == 'never' else 'compiled'}"
            )
            out[label] = timed_branch(pr, args.points, args.step)
    return out


def main(argv=None) -> int:
    """Run the branches, write the report and print a line for each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--step", type=float, default=0.002, help="first step in vp.radius, m")
    parser.add_argument(
        "--compiled", action="store_true", help="also on the cached libraries (none built)"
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
        "load_average_1min": os.getloadavg()[0],
        **runs(problem, args),
        "not_cached": sorted(set(not_cached)),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    for name, r in report.items():
        if isinstance(r, dict):
            print(
                f"{name:<30} {r['points']} points ({r['certified']} certified) in "
                f"{r['seconds']:.2f} s: {r['ms_per_point']:.1f} ms per point; ended: {r['end']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
