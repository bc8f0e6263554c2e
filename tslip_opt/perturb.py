"""Closed-loop gaits of saved solutions: gain design (``stabilize``) and perturbation recovery
(``perturb``), open loop beside closed loop.

A perturbation meets the runner unprepared: it acts at the first apex, after the law has chosen
the next touch-down angle. A ground step is permanent (the law sees the height above the new
ground). Deviation: the distance of each touch-down state from the gait's, in characteristic
units (l0, sqrt(g l0), rad, sqrt(g / l0)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .control import Law, apex_of, gait_of, given_gains, takeoff_state
from .errors import SpecError, TslipError
from .files import atomic_write, write_json
from .iterate import RawSolve
from .posed import pose
from .results import case_directory, iterate_from_solution, read_solution_json, read_sweep_rows
from .simulate import flight_state, flight_to_touchdown, simulate_step
from .solution import Solution
from .spec import CONTROL_GAIN_BOUNDS, parse_problem
from .stability import design_gains, floquet, gains_internal, loops, open_loop_of, verdict
from .statuses import Status
from .verify import dense_stance, torque_law

STANCE_SAMPLES = 24  # CoM samples per stance in the recorded motion (perturb.npz)
RECOVERED_TOL = 1e-4  # deviation (characteristic units) below which the gait is recovered
TRUNK_LIMIT_RAD = math.pi / 4  # fell: trunk this far from the gait's touch-down pitch in stance
TORQUE_LIMIT = 3.0  # fell: |hip torque| beyond this many times the gait's peak (>= m g l0 / 2)
KINDS = {
    "ground_step": "m (height of the new ground; < 0: a step down)",
    "push": "m/s (forward speed change)",
    "trunk_kick": "rad/s (trunk angular velocity change, positive pitching forward)",
}


def saved_solution(directory: str | Path) -> Solution:
    """The certified gait of a result directory (problem, iterate) as a ``Solution``."""
    path = Path(directory)
    path = path / "solution.json" if path.is_dir() else path
    data = read_solution_json(path)
    if data["status"] != Status.SUCCESS:
        raise TslipError(f"{path}: no certified gait ({data['status']}): nothing to stabilise")
    iterate = iterate_from_solution(data, path)
    raw = RawSolve(
        key=None,
        iterate=iterate,
        objective=math.nan,
        converged=True,
        ipopt_status="",
        iterations=0,
        solve_time_s=0.0,
        build_time_s=0.0,
        violations=(),
    )
    return Solution(parse_problem(data["problem"], str(path)), raw, status=Status.SUCCESS)


def saved_gains(sol: Solution, data: dict, directory) -> dict | None:
    """The closed loop's gains of a saved gait: those of ``stability.closed_loop``, else the
    problem's given ones; None without a control law. Free gains never designed are an
    error (their zero would pass the open loop off as a closed one)."""
    closed = (data.get("stability") or {}).get("closed_loop") or {}
    control = sol.problem.control
    if closed.get("gains") or control is None:
        return closed.get("gains")
    if control.free_gains:
        raise TslipError(
            f"{directory}: the gains {', '.join(control.free_gains)} are free and "
            f"were not designed: run `tslip-opt stabilize {directory}`"
        )
    return given_gains(control)


def stabilize(directory: str | Path) -> dict:
    """Design touch-down-law gains for the gait in ``directory`` (its problem's free gains, all
    three within ``spec.CONTROL_GAIN_BOUNDS`` when none is free) and write them into its
    solution.json (``problem.control`` and ``stability.open_loop`` / ``closed_loop``)."""
    path = Path(directory) / "solution.json"
    sol = saved_solution(directory)
    control = sol.problem.control
    if control is None or not control.free_gains:
        free = {name: {"min": lo, "max": hi} for name, (lo, hi) in CONTROL_GAIN_BOUNDS.items()}
        sol = replace(sol, problem=sol.problem.replace({"control": free}))
    result = loops(sol, torque_law(sol))
    data = read_solution_json(path)
    problem = sol.problem.replace({"control": result["closed_loop"]["gains"]})
    data["problem"], data["problem_digest"] = problem.resolved(), problem.digest()
    data["stability"] = {**(data.get("stability") or {}), **result}
    write_json(path, data)
    return result


def stabilize_sweep(directory: str | Path) -> dict:
    """One gain set for every certified gait of a sweep (all three gains within
    ``spec.CONTROL_GAIN_BOUNDS``): the minimax of the non-structural closed-loop spectral
    radius over the gaits; per gait, open and closed loop, and the stability margin (1 - radius).
    Written to DIR/stabilize.json."""
    cases, systems = [], []
    for row in read_sweep_rows(directory):
        if row.get("status") != Status.SUCCESS:
            continue
        sol = saved_solution(case_directory(directory, row["case_id"]))
        _, A, b, open_loop = open_loop_of(sol, torque_law(sol), simulated=False)
        systems.append((A, b, pose(sol.problem).structural_multipliers))
        cases.append((row["case_id"], sol.problem, open_loop["spectral_radius"]))
    if not cases:
        raise TslipError(f"{directory}: no certified gait to stabilise")
    gains = design_gains(systems, dict(CONTROL_GAIN_BOUNDS), {})
    K = gains_internal(**gains)
    rows = []
    for (case_id, problem, open_radius), (A, b, neutral) in zip(cases, systems):
        radius = floquet(A + np.outer(b, K), neutral)["spectral_radius"]
        rows.append(
            {
                "case_id": case_id,
                "open_loop_spectral_radius": open_radius,
                "closed_loop_spectral_radius": radius,
                "stable": radius < 1,
                "margin": 1 - radius,
                "verdict": verdict(problem, radius),
            }
        )
    out = {
        "gains": gains,
        "certified": len(rows),
        "stable_open_loop": sum(r["open_loop_spectral_radius"] < 1 for r in rows),
        "stable_closed_loop": sum(r["stable"] for r in rows),
        "worst_closed_loop_spectral_radius": max(r["closed_loop_spectral_radius"] for r in rows),
        "cases": rows,
    }
    write_json(Path(directory) / "stabilize.json", out)
    return out


@dataclass(frozen=True)
class Perturbation:
    """What hits the runner at the first apex (``KINDS``: size in those units)."""

    kind: str
    size: float

    def apply(self, apex: np.ndarray) -> np.ndarray:
        out = apex.copy()
        if self.kind == "ground_step":
            out[1] -= self.size  # height above the new ground
        elif self.kind == "push":
            out[3] += self.size
        else:
            out[5] -= self.size  # internal pitch rate runs opposite to the trunk angle
        return out


def _deviation(X, X0, p) -> float:
    l0, g = p["leg_rest_length"], p["gravity"]
    v0 = math.sqrt(g * l0)
    scale = np.array([l0, l0, 1.0, v0, v0, math.sqrt(g / l0)])
    return float(np.linalg.norm((X - X0) / scale))


def _stance_extremes(step) -> tuple[np.ndarray, float]:
    """Pitch samples and the peak |hip torque| (N m) over a simulated stance."""
    ts = dense_stance(step, 100)
    S = step.state(ts).T
    return S[2], float(np.max(np.abs(step.law(ts, S, step.params))))


def torque_limit(gait) -> float:
    """The hip torque beyond which the runner counts as fallen (N m): ``TORQUE_LIMIT`` times
    the gait's peak, at least m g l0 / 2."""
    p = gait.params
    peak = _stance_extremes(simulate_step(gait.td_state, gait.P, gait.torque))[1]
    return max(TORQUE_LIMIT * peak, p["mass"] * p["gravity"] * p["leg_rest_length"] / 2)


def _stance_fall(step, X0, limit: float) -> str | None:
    """Why the stance counts as a fall (trunk or hip torque beyond its limit), or None."""
    pitch, torque = _stance_extremes(step)
    pitch_error = float(np.max(np.abs(pitch - X0[2])))
    if pitch_error > TRUNK_LIMIT_RAD:
        return f"trunk {math.degrees(pitch_error):.1f} deg from the gait's (limit 45 deg)"
    if torque > limit:
        return f"hip torque {torque:.0f} N m beyond the limit {limit:.0f} N m"
    return None


def _one_step(X, gait, law: Law, perturbation: Perturbation | None, limit: float):
    """(next touch-down state, mean forward speed of the step m/s, (CoM path in the stance
    frame, foot advance m)) from ``X`` (the law at the apex, then the perturbation), or a
    string saying how the runner fell."""
    step = simulate_step(X, gait.P, gait.torque, touchdown=False)
    if not step.ok:
        return f"stance failed: {step.message}"
    fall = _stance_fall(step, gait.td_state, limit)
    if fall:
        return fall
    g = step.params["gravity"]
    X_to = takeoff_state(step)
    apex = apex_of(X_to, g)
    alpha = law.alpha(apex)
    apex = perturbation.apply(apex) if perturbation else apex
    if apex[3] <= 0:
        return f"forward speed {apex[3]:.3f} m/s at the apex"
    found = flight_to_touchdown(apex, step.params, alpha)
    if isinstance(found, str):
        return f"no touch-down: {found}"
    t_fl, X_td, foot_x, _ = found
    t_up = max(float(X_to[4]) / g, 0.0)
    path = np.vstack(  # the CoM over the step in its stance frame: stance, rise, fall
        [
            step.state(np.linspace(0.0, step.t_takeoff, STANCE_SAMPLES)),
            flight_state(X_to, np.linspace(0.0, t_up, 6), step.params).T,
            flight_state(apex, np.linspace(0.0, t_fl, 10), step.params).T,
        ]
    )
    # the foot advances by the CoM's displacement over the step
    return X_td, foot_x / (step.t_takeoff + t_up + t_fl), (path, foot_x)


def _global_motion(steps_motion, dy: float) -> dict:
    """The CoM, pitch and foot (NaN in flight) of successive steps in one world frame, the
    ground stepping by ``dy`` after the first apex."""
    com, pitch, foot, x_f, h = [], [], [], 0.0, 0.0
    for k, (path, advance) in enumerate(steps_motion):
        shift = np.where(np.arange(len(path)) < STANCE_SAMPLES + 6, h, h + (dy if k == 0 else 0))
        com.append(np.column_stack([path[:, 0] + x_f, path[:, 1] + shift]))
        pitch.append(path[:, 2])
        on_ground = np.arange(len(path)) < STANCE_SAMPLES
        foot.append(np.where(on_ground[:, None], [[x_f, h]], np.nan))
        x_f, h = x_f + advance, h + (dy if k == 0 else 0)
    return {"com": np.vstack(com), "pitch": np.concatenate(pitch), "foot": np.vstack(foot)}


def run(
    gait, law: Law, perturbation: Perturbation, steps: int, limit: float, motion: list | None = None
) -> dict:
    """``steps`` steps from the gait's touch-down state, perturbed at the first apex:
    ``deviation`` per touch-down, ``recovered`` (to ``RECOVERED_TOL``), ``fell`` (why, or None),
    ``settled`` (the last two touch-downs agree: a periodic gait, maybe a neighbouring one),
    ``speed_mps`` (mean forward speed of each step)."""
    p = gait.params
    X, deviation, speed, fell, last = gait.td_state, [], [], None, None
    for k in range(steps):
        found = _one_step(X, gait, law, perturbation if k == 0 else None, limit)
        if isinstance(found, str):
            fell = f"step {k + 1}: {found}"
            break
        last, (X, mean_speed, step_motion) = X, found
        if motion is not None:
            motion.append(step_motion)
        deviation.append(_deviation(X, gait.td_state, p))
        speed.append(mean_speed)
    recovered = fell is None and bool(deviation) and deviation[-1] < RECOVERED_TOL
    settled = fell is None and last is not None and _deviation(X, last, p) < RECOVERED_TOL
    return {
        "deviation": deviation,
        "recovered": recovered,
        "fell": fell,
        "settled": settled,
        "speed_mps": speed,
    }


def perturb(
    directory: str | Path, kind: str, size: float, steps: int = 30, write: bool = True
) -> dict:
    """Open and closed loop (the gains of ``stability.closed_loop``, or the problem's given
    ones; none: open loop only) after a perturbation; written to DIR/perturb.json."""
    if kind not in KINDS:
        raise SpecError(f"perturbation kind {kind!r}: one of {', '.join(KINDS)}")
    sol = saved_solution(directory)
    data = read_solution_json(Path(directory) / "solution.json")
    gait = gait_of(sol.params, sol.touchdown_state, torque_law(sol))
    perturbation, limit = Perturbation(kind, size), torque_limit(gait)
    gains = saved_gains(sol, data, directory)
    out = {
        "perturbation": {"kind": kind, "size": size, "unit": KINDS[kind], "at": "first apex"},
        "steps": steps,
        "units": "deviation: norm of the touch-down state error in l0, sqrt(g l0), rad, sqrt(g/l0)",
        "limits": {
            "recovered": RECOVERED_TOL,
            "trunk_deg": math.degrees(TRUNK_LIMIT_RAD),
            "hip_torque_N_m": limit,
        },
    }
    laws = {"open_loop": gait.law()}
    if gains is not None:
        laws["closed_loop"] = gait.law(gains_internal(**gains))
    motion = {loop: [] for loop in laws}
    for loop, law in laws.items():
        out[loop] = run(gait, law, perturbation, steps, limit, motion[loop])
    if gains is not None:
        out["closed_loop"] = {"gains": gains, **out["closed_loop"]}
    out.setdefault("closed_loop", None)
    if write:
        write_json(Path(directory) / "perturb.json", out)
        _write_motion(Path(directory) / "perturb.npz", motion, perturbation, gait)
    return out


def _write_motion(path: Path, motion: dict, perturbation: Perturbation, gait) -> None:
    """``perturb.npz``: each loop's CoM (m), pitch (rad) and stance foot (m, NaN in flight) in
    one world frame, the ground step (height m; at the x of the first apex) and the hip
    offset, for the recovery animation of the report."""
    import io

    dy = perturbation.size if perturbation.kind == "ground_step" else 0.0
    arrays = {"ground_dy": dy, "hip_to_com": gait.params["hip_to_com"]}
    for loop, steps_motion in motion.items():
        if steps_motion:
            for name, value in _global_motion(steps_motion, dy).items():
                arrays[f"{loop}_{name}"] = value
            arrays["ground_x"] = float(steps_motion[0][0][STANCE_SAMPLES + 5, 0])
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write(path, buffer.getvalue())


SCAN_STEPS_M = tuple(0.0025 * 2 ** (k / 2) for k in range(13))  # 2.5 mm ... 16 cm
BISECTIONS = 6  # after the scan: the largest survived step to 1/64 of a scan interval


def survives(gait, law: Law, height_m: float, steps: int, limit: float) -> bool:
    """Does the runner come back to a periodic gait (recovered or settled) within ``steps``
    steps of a permanent ground step ``height_m``, without falling?"""
    out = run(gait, law, Perturbation("ground_step", height_m), steps, limit)
    return out["fell"] is None and (out["recovered"] or out["settled"])


def largest_step(gait, law: Law, sign: float, steps: int, limit: float) -> float:
    """The largest ground step (m; ``sign`` -1: down, +1: up) survived: the scan
    ``SCAN_STEPS_M`` up to its first failure (survival need not be monotone in the size), then
    bisection between the last size survived and that failure; 0 if the smallest fails."""
    ok = 0.0
    for size in SCAN_STEPS_M:
        if not survives(gait, law, sign * size, steps, limit):
            bad = size
            break
        ok = size
    else:
        return ok
    for _ in range(BISECTIONS):
        mid = (ok + bad) / 2
        ok, bad = (mid, bad) if survives(gait, law, sign * mid, steps, limit) else (ok, mid)
    return ok


def robustness(directory: str | Path, steps: int = 30) -> dict:
    """The largest ground step-down and step-up the gait in ``directory`` survives, open loop
    and closed loop (the gains of ``stability.closed_loop``), written into its solution.json as
    ``stability.robustness`` (summary columns such as ``stability.robustness.closed_loop.
    step_down_m`` for ``compare``)."""
    path = Path(directory) / "solution.json"
    sol = saved_solution(directory)
    gait = gait_of(sol.params, sol.touchdown_state, torque_law(sol))
    limit = torque_limit(gait)
    data = read_solution_json(path)
    gains = saved_gains(sol, data, directory)
    laws = {"open_loop": gait.law()}
    if gains:
        laws["closed_loop"] = gait.law(gains_internal(**gains))
    out = {
        "steps": steps,
        "survived": "recovered or settled without falling",
        "scan_max_m": SCAN_STEPS_M[-1],
        **{
            name: {
                "step_down_m": largest_step(gait, law, -1.0, steps, limit),
                "step_up_m": largest_step(gait, law, 1.0, steps, limit),
            }
            for name, law in laws.items()
        },
    }
    data["stability"] = {**(data.get("stability") or {}), "robustness": out}
    write_json(path, data)
    return out


def robustness_sweep(directory: str | Path, steps: int = 30) -> dict:
    """``robustness`` of every certified case of a sweep (each written into its solution.json)
    and a table of them with the case's speed and VP radius, written to DIR/robustness.json
    (the sweep report's "robustness vs VP radius" figure)."""
    rows = []
    for row in read_sweep_rows(directory):
        if row.get("status") != Status.SUCCESS:
            continue
        found = robustness(case_directory(directory, row["case_id"]), steps)
        rows.append(
            {
                "case_id": row["case_id"],
                "speed": row.get("gait.speed"),
                "vp_radius": row.get("vp.radius"),
                **{
                    f"{loop}.{k}": v
                    for loop in ("open_loop", "closed_loop")
                    for k, v in (found.get(loop) or {}).items()
                },
            }
        )
    if not rows:
        raise TslipError(f"{directory}: no certified gait")
    out = {"steps": steps, "scan_max_m": SCAN_STEPS_M[-1], "cases": rows}
    write_json(Path(directory) / "robustness.json", out)
    return out
