"""CPU time of the re-simulation certificate per gait, on the traced DOP853 step
(``tslip_opt.stepper``, the exact VP torque's path) against scipy's ``solve_ivp`` (the path
before), in one process, and how far the two certificates and simulated steps differ.

    python benchmarks/certify_speed.py [--repeats 7] [--quick]

Gaits: the shipped single problems (problems/*.yaml that are not sweeps, exact VP torque) and
the certified gaits of the paper sweep (solved in-process with continuation, as ``tslip-opt
sweep`` does). Each gait is certified ``--repeats`` times on each path, alternating; the least
disturbed run (minimum ``time.process_time``) counts. Writes
benchmarks/results/certify_speed.json.
"""

import argparse
import contextlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("TSLIP_OPT_COMPILE", "never")

import numpy as np  # noqa: E402

from benchmarks.run import grid_cases, reference_workload_ms, tslip_opt_sweep  # noqa: E402
from tests.test_stepper import shipped_problems, solve_ivp_phase, step_deviation  # noqa: E402
from tslip_opt import simulate as sim  # noqa: E402
from tslip_opt import solver as sv  # noqa: E402
from tslip_opt.api import solve  # noqa: E402
from tslip_opt.files import write_json  # noqa: E402
from tslip_opt.results import iterate_from_file, read_solution_json  # noqa: E402
from tslip_opt.solution import Solution  # noqa: E402
from tslip_opt.verify import certify  # noqa: E402


@contextlib.contextmanager
def scipy_path():
    """Every stance phase on scipy's ``solve_ivp`` (the simulator before the traced step)."""
    fast = sim.stance_phase
    sim.stance_phase = solve_ivp_phase
    try:
        yield
    finally:
        sim.stance_phase = fast


def gaits(quick: bool) -> list:
    """(name, solution) of the certified gaits: shipped problems, then the paper sweep's."""
    out = []
    for name, pr in shipped_problems()[: 3 if quick else None]:
        sol = solve(pr.replace({"analysis.stability": False}))
        if sol.success:
            out.append((name, sol))
    _, cases = grid_cases(quick)
    with tempfile.TemporaryDirectory() as tmp:
        tslip_opt_sweep(cases, Path(tmp))
        for case in cases:
            path = Path(tmp) / "cases" / case.case_id / "solution.json"
            if read_solution_json(path)["status"] != "success":
                continue
            start = iterate_from_file(path)
            raw = sv.solve_nlp(case.problem, start.takeoff, start)
            out.append((f"paper {case.case_id}", Solution(case.problem, raw)))
    return out


def cpu_s(sol, repeats: int) -> tuple[float, float]:
    """The least disturbed certificate CPU time of ``sol`` on the traced step and on scipy's
    path (runs alternating)."""
    new, old = [], []
    for _ in range(repeats):
        for runs, context in ((new, contextlib.nullcontext), (old, scipy_path)):
            with context():
                t0 = time.process_time()
                certify(sol)
                runs.append(time.process_time() - t0)
    return min(new), min(old)


def compare(sol) -> dict:
    """The two paths' certificates and simulated steps side by side."""
    new_cert, new_step = certify(sol)
    with scipy_path():
        old_cert, old_step = certify(sol)
    a, b = new_cert.to_dict(), old_cert.to_dict()
    return {
        "same_verdict": a["passed"] == b["passed"] and a["failures"] == b["failures"],
        "same_takeoff": a["takeoff_condition_simulated"] == b["takeoff_condition_simulated"],
        "step_deviation": step_deviation(new_step, old_step),
        "periodicity_residual_difference": abs(
            a["periodicity_residual"] - b["periodicity_residual"]
        ),
        "guard_minima_difference": max(
            abs(a["guard_minima"][k] - b["guard_minima"][k]) for k in a["guard_minima"]
        ),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    workload = [reference_workload_ms()]
    rows = []
    for name, sol in gaits(args.quick):
        new, old = cpu_s(sol, args.repeats)
        rows.append({"gait": name, "new_ms": 1e3 * new, "old_ms": 1e3 * old, **compare(sol)})
        print(f"{name:32s} {1e3 * old:6.2f} -> {1e3 * new:5.2f} ms", flush=True)
    workload.append(reference_workload_ms())
    new_ms, old_ms = (np.array([r[k] for r in rows]) for k in ("new_ms", "old_ms"))
    summary = {
        "gaits": len(rows),
        "certify_ms_mean": {"solve_ivp": float(old_ms.mean()), "traced": float(new_ms.mean())},
        "ratio_of_means": float(old_ms.mean() / new_ms.mean()),
        "ratio_median": float(np.median(old_ms / new_ms)),
        "ratio_min": float(np.min(old_ms / new_ms)),
        "same_verdicts": all(r["same_verdict"] for r in rows),
        "same_takeoff_guards": all(r["same_takeoff"] for r in rows),
        "max_step_deviation": max(r["step_deviation"] for r in rows),
        "reference_workload_ms": workload,
    }
    print(json.dumps(summary, indent=2))
    name = "certify_speed_quick.json" if args.quick else "certify_speed.json"
    write_json(ROOT / "benchmarks" / "results" / name, {"summary": summary, "gaits": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
