"""The data behind the reproduction table (``reproduction``): a sweep's certified gaits grouped
into take-off branches with the preferred one per case, the avian duty-factor band, the hip CoT
under other definitions, and the small helpers the paper's claims (``paper_claims``) are checked
with (CasADi-free).

Take-off branches: a sweep may solve each case once per take-off condition (a ``solver.takeoff``
grid axis). Every certified branch is kept; per case the branch with the lowest objective is the
*preferred* gait, the one the rows compare unless a row is about the branches themselves.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .statuses import Status
from .sweep_summary import number

AGREE, PARTIAL, DISAGREE = "agree", "partial", "disagree"
INCONSISTENT, NOT_TESTABLE = "paper-inconsistent", "not-testable"
VERDICTS = (AGREE, PARTIAL, DISAGREE, INCONSISTENT, NOT_TESTABLE)


@dataclass(frozen=True)
class DutyBand:
    """The avian duty-factor band the paper cites (Sec. 3.3, Fig. 5): it prints no curve, only
    that its gaits lie inside the band with 40-60 %, over speeds the data cover."""

    low: float
    high: float
    max_speed: float  # m/s; no band above (Bishop et al. 2018 reach 5 m/s, Gatesy 1991 8 m/s)
    source: str

    def at(self, speed: float) -> tuple[float, float] | None:
        """(low, high) at ``speed``, None where no data cover it."""
        return (self.low, self.high) if speed <= self.max_speed else None


AVIAN_DUTY_BAND = DutyBand(
    0.40,
    0.60,
    8.0,
    "Sec. 3.3 / Fig. 5: 40-60 % inside the band of Bishop et al. 2018 (to 5 m/s) extended by "
    "Gatesy 1991 (to 8 m/s); no band at 10 m/s",
)

# summary-row keys whose solution.json path differs
SOLUTION_PATH = {"damping": "model.damping", "duty_factor": "gait.duty_factor"}


@dataclass(frozen=True)
class Data:
    """A sweep's rows: ``best`` the preferred certified gait per case, ``branches`` every
    certified gait, ``rows`` every case tried (failures too; not those skipped by inference);
    ``cot`` the hip CoT under other definitions per case id (``hip_cot_definitions``), where
    trajectories were read."""

    best: list
    branches: list
    rows: list
    cot: dict = field(default_factory=dict)
    targets: dict = field(default_factory=dict)  # case id -> {target name: value}


@dataclass(frozen=True)
class Outcome:
    verdict: str
    ours: str
    reason: str
    values: tuple = ()  # ((case_id, solution.json key, value), ...)


@dataclass(frozen=True)
class Claim:
    key: str
    claim: str
    paper: str
    section: str
    check: Callable[[Data], Outcome]


# --- branches -------------------------------------------------------------------------------


def objective_value(row: dict) -> float:
    """A certified row's objective (the sum of its terms' unweighted values)."""
    names = str(row.get("objective") or "").split("+")
    return float(sum(number(row, f"objectives.{n}") for n in names))


def _preference(row: dict) -> tuple:
    """Sort key of a branch: lowest objective first; an objective the summary does not carry
    (target least squares in a summary written before the analysis evaluated it) ranks
    last."""
    value = objective_value(row)
    return (bool(np.isnan(value)), value)


def case_key(row: dict) -> tuple:
    """The grid point of a row without its take-off axis: its branches share it."""
    return tuple(
        sorted(
            (k, str(v))
            for k, v in row.items()
            if k.startswith("grid.") and k != "grid.solver.takeoff"
        )
    )


def hip_cot_definitions(trajectory, mass: float, gravity: float, speed: float) -> dict:
    """The net hip CoT of a saved step under the definitions the paper's P / (m g xdot)
    (Sec. 4.3.3) may mean: hip power in joint space (ours) or tau times the leg's angular rate
    (the trunk's pitch rate not subtracted), averaged over the step or over the stance, and the
    stance mean of P / (m g xdot) instead of the mean power over the mean speed."""
    t, stance = trajectory["t"], trajectory["phase"] < 2
    ts, power = t[stance], trajectory["hip_power"][stance]
    leg_rate = power + trajectory["hip_torque"][stance] * trajectory["state"][stance, 5]
    step, t_stance, mg = t[-1] - t[0], ts[-1] - ts[0], mass * gravity
    joint, absolute = np.trapezoid(power, ts), np.trapezoid(leg_rate, ts)
    ratio = np.trapezoid(power / trajectory["state"][stance, 3], ts) / (mg * t_stance)
    return {
        "joint_step": joint / (mg * speed * step),
        "joint_stance": joint / (mg * speed * t_stance),
        "leg_rate_step": absolute / (mg * speed * step),
        "leg_rate_stance": absolute / (mg * speed * t_stance),
        "mean_ratio_stance": float(ratio),
    }


def _read_cot(directory, rows) -> dict:
    """``hip_cot_definitions`` of each row whose case has a trajectory.npz (others skipped)."""
    out = {}
    for r in rows:
        folder = Path(directory) / "cases" / str(r["case_id"])
        try:
            data = json.loads((folder / "solution.json").read_text())
            with np.load(folder / "trajectory.npz") as z:
                traj = {k: z[k] for k in ("t", "phase", "hip_power", "hip_torque", "state")}
        except (OSError, ValueError, KeyError):
            continue
        m = data["model"]
        out[r["case_id"]] = hip_cot_definitions(
            traj, m["mass"], m["gravity"], data["gait"]["speed"]
        )
    return out


def _read_targets(directory, rows) -> dict:
    """The target-least-squares targets each row's problem set (rows without any skipped)."""
    out = {}
    for r in rows:
        try:
            data = json.loads(
                (Path(directory) / "cases" / r["case_id"] / "solution.json").read_text()
            )
        except (OSError, ValueError):
            continue
        terms = [t.get("targets") or {} for t in data.get("problem", {}).get("objective") or []]
        found = {k: v for t in terms for k, v in t.items() if v is not None}
        if found:
            out[r["case_id"]] = found
    return out


def branch_data(rows: list[dict], directory=None) -> Data:
    """Certified branches grouped per case; the preferred (lowest objective) one of each; with
    the sweep's ``directory``, the CoT definitions of the preferred gaits from their
    trajectories. Cases a sweep skipped by inference were not tried: they are left out."""
    rows = [r for r in rows if r.get("status") != Status.SKIPPED]
    certified = [r for r in rows if r.get("status") == Status.SUCCESS]
    groups: dict = {}
    for r in certified:
        groups.setdefault(case_key(r), []).append(r)
    best = [min(g, key=_preference) for g in groups.values()]
    if directory is None:
        return Data(best, certified, rows)
    return Data(best, certified, rows, _read_cot(directory, best), _read_targets(directory, best))


def branch_table(data: Data) -> list[tuple]:
    """(speed, r_VP, take-off, leg length at TO / l0, duty, objective, preferred) per branch."""
    best = {id(r) for r in data.best}
    return [
        (
            number(r, "gait.speed"),
            number(r, "vp.radius"),
            r.get("takeoff_condition"),
            number(r, "metrics.leg_length_takeoff"),
            number(r, "metrics.duty_factor"),
            objective_value(r),
            "preferred" if id(r) in best else "",
        )
        for r in sorted(
            data.branches, key=lambda r: (number(r, "gait.speed"), number(r, "vp.radius"))
        )
    ]


# --- helpers ----------------------------------------------------------------------------------


def values_of(rows, key) -> tuple:
    """(case id, solution.json key, value) of ``key`` for each row: what a table row quotes."""
    path = SOLUTION_PATH.get(key, key)
    return tuple((r["case_id"], path, number(r, key)) for r in rows)


def speeds_of(rows):
    """The sorted speeds of ``rows``."""
    return sorted({number(r, "gait.speed") for r in rows})


def select(rows, speed=None, radius=None, side=None):
    """The rows at ``speed``, ``radius`` and on ``side`` (VPA: r > 0, VPB: r < 0), each optional."""

    def keep(r):
        rv = number(r, "vp.radius")
        return (
            (speed is None or number(r, "gait.speed") == speed)
            and (radius is None or np.isclose(rv, radius))
            and (side is None or (rv > 0 if side == "VPA" else rv < 0))
        )

    return [r for r in rows if keep(r)]


def span(values, fmt="{:.3g}", sep="-") -> str:
    """'min-max' of ``values`` (one number when they are equal); signed ones read better with
    ``sep=" to "``."""
    low, high = fmt.format(min(values)), fmt.format(max(values))
    return low if low == high else f"{low}{sep}{high}"


def speed_trend(rows, key, scale=1.0, fmt="{:.3g}"):
    """Per-speed means of ``key``: ([(speed, mean)], text)."""
    pts = [
        (s, float(np.mean([number(r, key) for r in select(rows, s)])) * scale)
        for s in speeds_of(rows)
    ]
    return pts, ", ".join(f"{s:g} m/s {fmt.format(v)}" for s, v in pts)


def range_verdict(values, lo, hi) -> str:
    """agree: all in [lo, hi]; partial: some; disagree: none."""
    inside = sum(lo <= v <= hi for v in values)
    return AGREE if inside == len(values) else PARTIAL if inside else DISAGREE


def monotone(pts, falling=False) -> bool:
    """Do the y values of (x, y) points rise (or fall) strictly with x?"""
    ys = [y for _, y in sorted(pts)]
    return all((b < a) if falling else (b > a) for a, b in zip(ys, ys[1:]))


def not_testable(what="no certified gait") -> Outcome:
    """The outcome of a row the sweep has nothing to test with."""
    return Outcome(NOT_TESTABLE, "-", what)


def printed_line(first: float, last: float, speed: float) -> float:
    """The paper's 'first -> last from 4 to 10 m/s' as a straight line, at ``speed``."""
    return first + (last - first) * (speed - 4.0) / 6.0


def ends_trend(rows, key, first, last, falling, scale=1.0, tol=0.15) -> Outcome:
    """A printed 'first -> last as speed rises' against the per-speed means: the means at the
    sweep's lowest and highest speeds against the printed line there, and the direction."""
    if len(speeds_of(rows)) < 2:
        return not_testable("needs two or more speeds")
    pts, text = speed_trend(rows, key, scale)
    ends = [(v, printed_line(first, last, s)) for s, v in (pts[0], pts[-1])]
    close = all(abs(v - p) <= tol * abs(p) for v, p in ends)
    near = all(abs(v - p) <= 2 * tol * abs(p) for v, p in ends)
    direction = monotone(pts, falling)
    verdict = AGREE if close and direction else PARTIAL if near and direction else DISAGREE
    word = "falls" if falling else "rises"
    return Outcome(
        verdict,
        text,
        f"ours {word} {'monotonically' if direction else 'not monotonically'}; "
        f"both ends within {tol:.0%} of the printed ones: {'yes' if close else 'no'}",
        values_of(rows, key),
    )


def stance_averaged_cot(row: dict) -> float:
    """Hip CoT with the net hip power averaged over the stance instead of the step: the step's
    CoT divided by the duty factor (a hypothesis for the paper's P / (m g xdot), Sec. 4.3.3)."""
    return number(row, "cost_of_transport.net") / number(row, "metrics.duty_factor")
