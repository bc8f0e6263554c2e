"""Benchmark: one continuation branch (``tslip-opt continue``), every point re-solved by Newton's
method, certified by the re-simulation, analysed, with and without its Floquet multipliers.

    python benchmarks/continuation.py              # the 4 m/s VPA in the VP radius, 200 points
    python benchmarks/continuation.py --points 20  # a smoke test

Writes benchmarks/results/continuation.json. The corrector's Jacobians (dF/du, dF/dlambda) are
evaluated on the CasADi graph whatever ``TSLIP_OPT_COMPILE`` says (the compiled libraries hold
no dF/dlambda); Newton's check at each point uses the compiled library when there is one.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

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


def main(argv=None) -> int:
    """Run both branches, write the report and print a line for each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--step", type=float, default=0.002, help="first step in vp.radius, m")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "continuation.json"))
    args = parser.parse_args(argv)
    problem = load_problem(ROOT / "problems" / "ostrich_vpa.yaml")
    report = {
        "problem": "problems/ostrich_vpa.yaml, continued in vp.radius (up)",
        "machine": platform.platform(),
        "python": platform.python_version(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "with_multipliers": timed_branch(problem, args.points, args.step),
        "without_multipliers": timed_branch(
            problem.replace({"analysis.stability": False}), args.points, args.step
        ),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    for name in ("with_multipliers", "without_multipliers"):
        r = report[name]
        print(
            f"{name:<20} {r['points']} points ({r['certified']} certified) in "
            f"{r['seconds']:.2f} s: {r['ms_per_point']:.1f} ms per point; ended: {r['end']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
