"""Where does the period-2 family of the VPA at 8 m/s go? The body-frame VPA (duty 0.5, damping
and touch-down angle free, ``problems/vp_stability.yaml``) loses stability by a period
doubling near r_VP = +0.248 m; ``continue_branch --switch-branches`` locates it on the period-1
branch, switches onto the two-stride gaits there (``period_two.period_doubling``; of the two
halves this records the first: the other is the same gaits with the strides swapped) and walks
them, with the one-stride branch's monitors, until the step control, the certificate or the
point budget ends them, recording the amplitude, the design and the two-step multipliers.

Writes benchmarks/results/period_two.json and .md (a minute, CPU heavy: run once).

    TSLIP_OPT_COMPILE=never OPENBLAS_NUM_THREADS=1 python benchmarks/period_two.py
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tslip_opt import design_parameters as dp
from tslip_opt.continuation import continue_branch
from tslip_opt.period_two import amplitude
from tslip_opt.spec import load_problem

KEY = "vp.radius"
MAX_POINTS = 40


def record(point) -> dict:
    """One period-2 point: its parameter, special point, amplitude, design, each stride's
    duty factor and the two-step spectral radius."""
    first, second = point.solution, point.second
    return {
        "parameter": point.parameter,
        "special": point.special,
        "parameter_error": point.parameter_error,
        "certified": first.success,
        "failure": None if first.success else first.message,
        "amplitude": amplitude((first, second)),
        "design": dp.file_values(first.raw.iterate.D),
        "duty_factors": [s.to_dict()["gait"]["duty_factor"] for s in (first, second)],
        "spectral_radius": first.stability.get("spectral_radius"),
        "second_stride_certified": second.success,
    }


def main(argv=None) -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    problem = load_problem(ROOT / "problems" / "vp_stability.yaml").replace(
        {KEY: 0.255, "continuation": None}
    )
    t0 = time.perf_counter()
    # the period-1 branch ends at 0.247 m, past the doubling; its first step 0.01 m
    branch = continue_branch(
        problem, KEY, to=0.247, step=0.01, max_points=MAX_POINTS, switch_branches=True
    )
    seconds = time.perf_counter() - t0
    pd = next(p for p in branch.points if p.special == "stability")
    arm = branch.offshoots[0]
    out = {
        "problem": "problems/vp_stability.yaml at r_VP from 0.255 m",
        "period_doubling_multiplier": {"parameter": pd.parameter, "note": pd.note},
        "period_doubling_two_stride_branch_point": {"parameter": arm.switched_at},
        "end": arm.end,
        "points": [record(p) for p in arm.points],
        "seconds": seconds,
        "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    results = ROOT / "benchmarks" / "results"
    (results / "period_two.json").write_text(json.dumps(out, indent=1) + "\n")
    (results / "period_two.md").write_text(_table(out))
    print(_table(out))


def _table(out: dict) -> str:
    """The points as a Markdown table."""
    rows = [
        "| r_VP (m) | special | amplitude | damping (N s/m^2) | TD angle (deg) | duty factors | "
        "two-step spectral radius | certified |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in out["points"]:
        radius = p["spectral_radius"]
        rows.append(
            f"| {p['parameter']:.6f} | {p['special'] or ''} | {p['amplitude']:.4f} | "
            f"{p['design']['damping']:.1f} | "
            f"{p['design']['touchdown_angle_deg']:.3f} | "
            f"{p['duty_factors'][0]:.4f} / {p['duty_factors'][1]:.4f} | "
            f"{'-' if radius is None else f'{radius:.4f}'} | {p['certified']} |"
        )
    bp = out["period_doubling_two_stride_branch_point"]
    return (
        f"Period-2 gaits of the VPA at 8 m/s from its period doubling "
        f"(multiplier: r_VP = {out['period_doubling_multiplier']['parameter']:.9f} m; "
        f"two-stride branch point: {bp['parameter']:.9f} m). End: {out['end']}. "
        f"{out['seconds']:.0f} s, written {out['written']}.\n\n" + "\n".join(rows) + "\n"
    )


if __name__ == "__main__":
    main()
