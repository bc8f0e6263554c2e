"""Where do VPB gaits stop existing? Continuation in the VP radius from -0.40 m towards -0.60 m
(world frame, duty 0.5, damping and touch-down angle free), in steps of 0.01 m, at each speed
of the paper's grid. The last certified radius bounds the region where gaits exist; the first
radius that fails is reported with IPOPT's verdict. Writes benchmarks/results/vpb_limit.json/.md.

    python benchmarks/vpb_limit.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tslip_opt.api import solve
from tslip_opt.spec import parse_problem


def limit(speed: float, step: float = 0.01) -> dict:
    start, last_ok, first_fail = None, None, None
    for radius in np.round(np.arange(-0.40, -0.60 - 1e-9, -step), 4):
        problem = parse_problem(
            {
                "gait": {"speed": speed, "duty_factor": {"target": 0.5}},
                "vp": {"radius": float(radius), "frame": "world"},
                "solver": {"max_wall_time_s": 60.0},
            }
        )
        sol = solve(problem, start=start)
        if sol.success:
            start, last_ok = (
                sol.raw.iterate,
                {
                    "radius": float(radius),
                    "touchdown_angle_deg": sol.to_dict()["touchdown"]["leg_angle_deg"],
                    "damping": sol.to_dict()["model"]["damping"],
                },
            )
        else:
            first_fail = {
                "radius": float(radius),
                "status": sol.status,
                "message": sol.message[:300],
            }
            break
    return {"speed": speed, "last_certified": last_ok, "first_failure": first_fail}


def main() -> int:
    rows = [limit(v) for v in (4.0, 6.0, 8.0, 10.0)]
    out = ROOT / "benchmarks" / "results" / "vpb_limit.json"
    out.write_text(json.dumps(rows, indent=2))
    lines = [
        "| speed (m/s) | most negative certified r_VP (m) | first failing r_VP | verdict |",
        "|---|---|---|---|",
    ]
    for r in rows:
        ok, fail = r["last_certified"], r["first_failure"]
        lines.append(
            f"| {r['speed']:g} | {ok['radius'] if ok else 'none'} | "
            f"{fail['radius'] if fail else '-'} | {fail['status'] if fail else 'all certified'} |"
        )
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
