"""Design optimisation and the free-torque reference on the paper's grid (issue 17), in one process.

1. Optimal VP radius, the 8 cases of ``problems/optimal_vp.yaml`` (world frame, r in [-0.6, 0.6] m,
   positive hip work and absolute leg work at 4, 6, 8, 10 m/s): the reported optimum, its
   take-off branch, what was searched, the time, and the best certified grid gait of the same
   frame and speed (the paper grid's world-frame radii, each solved from the built-in guess with
   each take-off guard held), which the optimum must not be worse than.
2. The free-torque reference, the 28 cases of ``problems/free_torque.yaml``: time and IPOPT
   iterations per case, whether each is no worse than the exact-VP gait it started from, and per
   speed the per cent of the best free-torque gait that each VP design reaches (never above 100).

    python benchmarks/design.py            # both studies (several minutes on CasADi's graph)
    python benchmarks/design.py --quick    # 8 and 10 m/s only

Writes benchmarks/results/design.json and design.md. Runs with TSLIP_OPT_COMPILE=never unless
the environment says otherwise (the design structures are not compiled by the other benchmark).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("TSLIP_OPT_COMPILE", "never")

from tslip_opt.api import solve
from tslip_opt.spec import parse_problem

OBJECTIVES = ("positive_hip_work", "absolute_leg_work")
GRID_RADII = (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6)
GUARDS = ("leg_length", "grf", "apex")


def case(speed: float, radius: float, frame: str, **sections) -> dict:
    """A paper-grid case (duty 0.5, damping and touch-down angle free) as problem data."""
    data = {
        "gait": {"speed": speed, "duty_factor": {"target": 0.5}},
        "vp": {"radius": radius, "frame": frame},
        "analysis": {"stability": False},
    }
    for name, values in sections.items():
        data[name] = {**data.get(name, {}), **values}
    return data


def timed(data: dict):
    t0 = time.perf_counter()
    sol = solve(parse_problem(data))
    return sol, time.perf_counter() - t0


def grid_values(speed: float) -> dict:
    """Objective values of every certified world-frame grid gait at ``speed``, per
    (radius, guard)."""
    out = {}
    for radius in (r for r in GRID_RADII if r <= 0):
        for guard in GUARDS:
            sol, _ = timed(case(speed, radius, "world", solver={"takeoff": guard}))
            if sol.success:
                out[f"{radius:+.1f} {guard}"] = sol.analysis["objectives"]
    return out


def optimal_designs(speeds) -> list[dict]:
    rows = []
    for speed in speeds:
        grid = grid_values(speed)
        for objective in OBJECTIVES:
            data = case(speed, -0.2, "world")
            data["objective"] = [{"name": objective}]
            data["free"] = {
                "damping": {"min": 0, "max": 20000},
                "touchdown_angle_deg": {"min": 20, "max": 85},
                "vp_radius": {"min": -0.6, "max": 0.6},
            }
            sol, seconds = timed(data)
            best_grid = min(grid.items(), key=lambda kv: kv[1][objective]) if grid else (None, {})
            value = sol.analysis["objectives"][objective] if sol.success else None
            rows.append(
                {
                    "speed": speed,
                    "objective": objective,
                    "status": sol.status,
                    "radius": float(sol.raw.iterate.D[2]),
                    "takeoff": sol.raw.iterate.takeoff,
                    "value": value,
                    "searched": sol.optimisation.get("summary"),
                    "check_passed": sol.optimisation.get("check", {}).get("passed"),
                    "seconds": seconds,
                    "best_grid": best_grid[0],
                    "best_grid_value": best_grid[1].get(objective),
                    "no_worse_than_grid": value is not None
                    and all(value <= v[objective] * (1 + 1e-6) for v in grid.values()),
                }
            )
    return rows


def free_torque(speeds) -> list[dict]:
    rows = []
    for speed in speeds:
        for radius in GRID_RADII:
            data = case(speed, radius, "world" if radius <= 0 else "body", vp={"mode": "free"})
            sol, seconds = timed(data)
            record = sol.optimisation
            rows.append(
                {
                    "speed": speed,
                    "radius": radius,
                    "status": sol.status,
                    "seconds": seconds,
                    "iterations": sol.raw.iterations,
                    "takeoff": sol.raw.iterate.takeoff,
                    "value": record.get("value"),
                    "vp_value": record.get("vp_gait", {}).get("value"),
                    "check_passed": record.get("check", {}).get("passed"),
                }
            )
    for speed in speeds:
        at = [r for r in rows if r["speed"] == speed]
        reference = min(r["value"] for r in at if r["value"] is not None)
        for r in at:
            r["vp_percent_of_free_optimum"] = (
                (100 * reference / r["vp_value"]) if r["vp_value"] else None
            )
    return rows


def markdown(designs: list[dict], free: list[dict]) -> str:
    lines = [
        "# Design optimisation and the free-torque reference",
        "",
        "## Optimal VP radius (world frame, r in [-0.6, 0.6] m)",
        "",
        "| speed | objective | optimum r (m) | branch | value | best grid gait | its value | "
        "no worse | time (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in designs:
        value = f"{r['value']:.5f}" if r["value"] is not None else r["status"]
        grid = f"{r['best_grid_value']:.5f}" if r["best_grid_value"] is not None else "-"
        lines.append(
            f"| {r['speed']:g} | {r['objective']} | {r['radius']:+.3f} | {r['takeoff']} "
            f"| {value} | "
            f"{r['best_grid']} | {grid} | {'yes' if r['no_worse_than_grid'] else 'NO'} | "
            f"{r['seconds']:.1f} |"
        )
    lines += [
        "",
        "## Free-torque reference (positive hip work)",
        "",
        "| speed | r_VP (m) | status | free torque | exact VP gait "
        "| VP design, % of the free optimum | "
        "IPOPT iterations | time (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in free:
        fmt = lambda v: f"{v:.5f}" if v is not None else "-"  # noqa: E731
        share = f"{r['vp_percent_of_free_optimum']:.1f}" if r["vp_percent_of_free_optimum"] else "-"
        lines.append(
            f"| {r['speed']:g} | {r['radius']:+.1f} | {r['status']} | {fmt(r['value'])} | "
            f"{fmt(r['vp_value'])} | {share} | {r['iterations']} | {r['seconds']:.2f} |"
        )
    at4 = [r["seconds"] for r in free if r["speed"] == 4.0]
    if at4:
        lines += [
            "",
            f"Free-torque solves at 4 m/s: {min(at4):.2f}-{max(at4):.2f} s each (exact-VP start "
            "included).",
        ]
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="8 and 10 m/s only")
    args = ap.parse_args()
    speeds = (8.0, 10.0) if args.quick else (4.0, 6.0, 8.0, 10.0)
    designs, free = optimal_designs(speeds), free_torque(speeds)
    out = ROOT / "benchmarks" / "results" / "design.json"
    out.write_text(
        json.dumps(
            {
                "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                "compile": os.environ["TSLIP_OPT_COMPILE"],
                "optimal_designs": designs,
                "free_torque": free,
            },
            indent=2,
        )
    )
    text = markdown(designs, free)
    out.with_suffix(".md").write_text(text)
    print(text)
    ok = all(r["no_worse_than_grid"] for r in designs) and all(
        r["check_passed"] is not False for r in free
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
