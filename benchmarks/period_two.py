"""Where do the period-2 families of the VPA go? Three walks, each from a period doubling of the
body-frame VPA (damping and touch-down angle free, ``problems/vp_stability.yaml``):
``continue_branch --switch-branches`` locates the doubling on the period-1 branch, switches onto
the two-stride gaits there (``period_two.period_doubling``; of the two halves this records the
first: the other is the same gaits with the strides swapped) and walks them, with the one-stride
branch's monitors, until ``to``, the certificate or the point budget ends them, recording the
amplitude, each stride's take-off guard, the design and the two-step multipliers:

- ``radius``: 8 m/s, duty 0.5, in r_VP from 0.255 m down through the doubling near 0.248 m;
- ``speed``: r_VP 0.3 m, duty 0.44, in the speed from 9.95 m/s down through the doubling near
  9.894 m/s: the period-2 gaits reach a corner of one stride's take-off (it switches from the
  GRF guard to the leg-length guard) and go on with the strides on different guards;
- ``speed_bound``: the same with the damping's lower bound tightened to 1305 N s/m^2 (the
  damping falls along the period-2 branch): the branch goes on with the damping held there.

Writes benchmarks/results/period_two.json and .md (half a minute, CPU heavy: run once).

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
from tslip_opt.continuation import continue_branch, special_points
from tslip_opt.period_two import amplitude
from tslip_opt.spec import load_problem

MAX_POINTS = 40
SPEED = {"vp.radius": 0.3, "gait.speed": 9.95, "gait.duty_factor.target": 0.44}
#: name -> (the problem's changes, the parameter, to, first step)
WALKS = {
    "radius": ({"vp.radius": 0.255}, "vp.radius", 0.244, 0.01),
    "speed": (SPEED, "gait.speed", 9.6, 0.1),
    "speed_bound": ({**SPEED, "free.damping.min": 1305.0}, "gait.speed", 9.88, 0.1),
}


def record(point) -> dict:
    """One period-2 point: its parameter, special point (whether located to 1e-6),
    amplitude, each stride's take-off guard, the design, each stride's duty factor and the
    two-step spectral radius."""
    first, second = point.solution, point.second
    return {
        "parameter": point.parameter,
        "special": point.special,
        "note": point.note,
        "parameter_error": point.parameter_error,
        "located": special_points((point,))[0]["located"] if point.special else None,
        "certified": first.success,
        "failure": None if first.success else first.message,
        "amplitude": amplitude((first, second)),
        "takeoff": [s.raw.iterate.takeoff for s in (first, second)],
        "held": point.held,
        "design": dp.file_values(first.raw.iterate.D),
        "duty_factors": [s.to_dict()["gait"]["duty_factor"] for s in (first, second)],
        "spectral_radius": first.stability.get("spectral_radius"),
        "second_stride_certified": second.success,
    }


def walk(changes: dict, key: str, to: float, step: float) -> dict:
    """The period-1 branch from the problem with ``changes`` to ``to`` in ``key``, switching
    at its period doubling; the first half of the period-2 branch walked from there."""
    problem = load_problem(ROOT / "problems" / "vp_stability.yaml").replace(
        {**changes, "continuation": None}
    )
    t0 = time.perf_counter()
    branch = continue_branch(
        problem, key, to=to, step=step, max_points=MAX_POINTS, switch_branches=True, jobs=1
    )
    seconds = time.perf_counter() - t0
    pd = next(p for p in branch.points if p.special == "stability")
    arm = branch.offshoots[0]
    return {
        "problem": f"problems/vp_stability.yaml with {changes}",
        "parameter": key,
        "period_doubling_multiplier": {"parameter": pd.parameter, "note": pd.note},
        "period_doubling_two_stride_branch_point": {"parameter": arm.switched_at},
        "end": arm.end,
        "points": [record(p) for p in arm.points],
        "seconds": seconds,
    }


def main(argv=None) -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    out = {name: walk(*w) for name, w in WALKS.items()}
    out["written"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    results = ROOT / "benchmarks" / "results"
    (results / "period_two.json").write_text(json.dumps(out, indent=1) + "\n")
    text = f"Written {out['written']}.\n\n" + "\n".join(_table(out[name]) for name in WALKS)
    (results / "period_two.md").write_text(text)
    print(text)


def _table(out: dict) -> str:
    """The points of one walk as a Markdown table."""
    rows = [
        f"| {out['parameter']} | special | amplitude | take-off guards | damping (N s/m^2) | "
        "TD angle (deg) | duty factors | two-step spectral radius | certified |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in out["points"]:
        radius = p["spectral_radius"]
        special = p["special"] or ""
        if special:
            special += f" (+-{p['parameter_error']:.1e}{'' if p['located'] else ', NOT located'})"
        rows.append(
            f"| {p['parameter']:.6f} | {special}{' (held)' if p['held'] else ''} | "
            f"{p['amplitude']:.4f} | {' / '.join(p['takeoff'])} | "
            f"{p['design']['damping']:.1f} | "
            f"{p['design']['touchdown_angle_deg']:.3f} | "
            f"{p['duty_factors'][0]:.4f} / {p['duty_factors'][1]:.4f} | "
            f"{'-' if radius is None else f'{radius:.6f}'} | {p['certified']} |"
        )
    bp = out["period_doubling_two_stride_branch_point"]
    notes = [f"- {p['parameter']:.6f}: {p['note']}" for p in out["points"] if p["note"]]
    return (
        f"Period-2 gaits of {out['problem']} in {out['parameter']} from its period doubling "
        f"(multiplier: {out['period_doubling_multiplier']['parameter']:.9f}; two-stride branch "
        f"point: {bp['parameter']:.9f}). End: {out['end']}. {out['seconds']:.0f} s.\n\n"
        + "\n".join(rows)
        + "\n\n"
        + "\n".join(notes)
        + "\n"
    )


if __name__ == "__main__":
    main()
