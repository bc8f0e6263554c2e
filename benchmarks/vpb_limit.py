"""Where do VP gaits end, and where do they change? Continuation (``continue_branch``) in the VP
radius at each speed of the paper's grid (duty 0.5, damping and touch-down angle free):

- q1: the world-frame VPB branch from r_VP = -0.40 m downwards, with the damping bounded by
  20 kN s/m^2 (the paper's grid) and with the bound removed (200 kN s/m^2): how it ends (a
  fold, a bound, a guard switch) and where;
- q2: the whole VP range: the VPB branch from -0.40 m up to r_VP = 0 (the switch to the
  body-frame VPA) and the body-frame VPA branch from +0.30 m down to 0 and up to +0.6 m:
  where the stability changes and where the take-off guard switches.

- q1, the paper-grid cases not found: the high-damping VPB family of
  ``problems/vpb_minus60.yaml`` (r_VP = -0.6 m, damping up to 200 kN s/m^2) continued upwards
  from -0.6 m (``--part minus60``): where its damping falls below the grid's 20 kN s/m^2.

Writes benchmarks/results/vpb_limit.json and .md, and vpb_minus60_branches.json and .md
(CPU heavy: run once).

    TSLIP_OPT_COMPILE=never python benchmarks/vpb_limit.py [--part limits|minus60]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tslip_opt.continuation import continue_branch
from tslip_opt.errors import TslipError
from tslip_opt.spec import parse_problem

SPEEDS = (4.0, 6.0, 8.0, 10.0)
NO_BOUND = 200000.0  # N s/m^2: the damping bound "removed" (ten times the paper's)


def vp_problem(speed: float, radius: float, frame: str, damping_max: float = 20000.0):
    """The paper's grid problem at ``speed`` with the VP at ``radius`` in ``frame``."""
    return parse_problem(
        {
            "gait": {"speed": speed, "duty_factor": {"target": 0.5}},
            "vp": {"radius": radius, "frame": frame},
            "free": {
                "damping": {"min": 0.0, "max": damping_max},
                "touchdown_angle_deg": {"min": 20.0, "max": 85.0},
            },
            "solver": {"max_wall_time_s": 120.0},
        }
    )


def summary(branch, label: str, speed: float, seconds: float) -> dict:
    """What a branch shows: how each direction ended, its special points, its certified range
    of r_VP and a row per point."""
    points = branch.points
    ok = [p for p in points if p.solution.success]
    rows = []
    for p in points:
        d = p.solution.to_dict()
        rows.append(
            {
                "radius": p.parameter,
                "status": p.solution.status,
                "special": p.special,
                "takeoff": p.solution.raw.iterate.takeoff,
                "damping": d["model"]["damping"],
                "touchdown_angle_deg": d["touchdown"]["leg_angle_deg"],
                "duty_factor": d["gait"]["duty_factor"],
                "spectral_radius": p.solution.stability.get("spectral_radius"),
            }
        )
    return {
        "speed": speed,
        "branch": label,
        "seconds": seconds,
        "ends": branch.ends,
        "certified_radius_range": [min(p.parameter for p in ok), max(p.parameter for p in ok)],
        "special_points": [
            {k: s.get(k) for k in ("type", "parameter", "parameter_error", "note", "located")}
            for s in branch.special_points
        ],
        "points": rows,
    }


def run(label: str, speed: float, problem, **options) -> dict:
    """One branch, timed; a start that is not certified is recorded as such."""
    t0 = time.perf_counter()
    try:
        branch = continue_branch(problem, "vp.radius", **options)
    except TslipError as exc:
        return {"speed": speed, "branch": label, "error": str(exc)}
    result = summary(branch, label, speed, time.perf_counter() - t0)
    print(f"{speed:g} m/s {label}: {result['ends']}", flush=True)
    return result


def branches(speed: float) -> list[dict]:
    """The four branches of one speed."""
    vpb = vp_problem(speed, -0.40, "world")
    vpa = vp_problem(speed, 0.30, "body")
    return [
        run("VPB (damping <= 20 kN s/m^2)", speed, vpb, step=0.02, max_points=40),
        run(
            "VPB down (no damping bound)",
            speed,
            vp_problem(speed, -0.40, "world", NO_BOUND),
            step=0.02,
            max_points=40,
            directions=("down",),
        ),
        run("VPA down to 0", speed, vpa, step=0.02, max_points=30, directions=("down",)),
        run("VPA up to +0.6", speed, vpa, to=0.6, step=0.02, max_points=30),
    ]


def table(rows: list[dict]) -> str:
    """The Markdown table of the results: one line per branch."""
    lines = [
        "| speed (m/s) | branch | certified r_VP (m) | special points | ends |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['speed']:g} | {r['branch']} | none | | {r['error'][:160]} |")
            continue
        lo, hi = r["certified_radius_range"]
        special = "; ".join(
            f"{s['type']} at {s['parameter']:.6f}" + (f" ({s['note']})" if s["note"] else "")
            for s in r["special_points"]
        )
        ends = "; ".join(f"{d}: {why}" for d, why in r["ends"].items())
        lines.append(
            f"| {r['speed']:g} | {r['branch']} | {lo:.4f} .. {hi:.4f} | {special} | {ends} |"
        )
    return "\n".join(lines) + "\n"


def grid_crossing(rows: list, damping: float = 20000.0) -> list:
    """The VP radii between consecutive certified points of a branch where its damping crosses
    ``damping`` (the paper grid's bound), as [r_a, r_b] brackets."""
    ok = [r for r in rows if r["status"] == "success"]
    return [
        sorted([a["radius"], b["radius"]])
        for a, b in zip(ok, ok[1:])
        if (a["damping"] - damping) * (b["damping"] - damping) < 0
    ]


def minus60() -> list[dict]:
    """The high-damping VPB family from -0.6 m upwards at each speed."""
    rows = []
    for v in SPEEDS:
        row = run(
            "VPB up from -0.6 m (damping <= 200 kN s/m^2)",
            v,
            vp_problem(v, -0.6, "world", NO_BOUND),
            to=-0.2,
            step=0.02,
            max_points=40,
        )
        if "points" in row:
            row["damping_crosses_20k_between"] = grid_crossing(row["points"])
        rows.append(row)
    return rows


def write(name: str, rows: list) -> None:
    """``benchmarks/results/<name>.json`` and ``.md`` of the branch rows."""
    out = ROOT / "benchmarks" / "results" / f"{name}.json"
    written = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    out.write_text(json.dumps({"written": written, "branches": rows}, indent=2) + "\n")
    out.with_suffix(".md").write_text(table(rows))
    print(table(rows))


def main(argv=None) -> int:
    """Run the part asked for and write its results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("all", "limits", "minus60"), default="all")
    part = parser.parse_args(argv).part
    if part in ("all", "minus60"):
        write("vpb_minus60_branches", minus60())
    if part == "minus60":
        return 0
    write("vpb_limit", [r for v in SPEEDS for r in branches(v)])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
