"""The paper's qualitative claims (SPEC section 6, design rules R1-R5) checked against a sweep's
own certified data. Each check returns a verdict (agree / disagree / not covered) and the
numbers."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .statuses import Status
from .sweep_summary import number

AGREE, DISAGREE, NOT_COVERED = "agree", "disagree", "not covered"


@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    check: Callable  # rows -> (verdict, evidence)


def _certified(rows):
    return [r for r in rows if r.get("status") == Status.SUCCESS]


def _is_vpa(r):
    return number(r, "vp.radius") > 0


def _is_vpb(r):
    return number(r, "vp.radius") < 0


def _speeds(rows):
    return sorted({number(r, "gait.speed") for r in rows})


def _at(rows, speed):
    return [r for r in rows if number(r, "gait.speed") == speed]


def _pitch_direction(rows):
    vpa, vpb = [r for r in rows if _is_vpa(r)], [r for r in rows if _is_vpb(r)]
    if not vpa or not vpb:
        return NOT_COVERED, "needs certified VPA and VPB gaits"
    up = sum(r.get("metrics.pitch_direction_stance") == "up" for r in vpa)
    down = sum(r.get("metrics.pitch_direction_stance") == "down" for r in vpb)
    verdict = AGREE if up == len(vpa) and down == len(vpb) else DISAGREE
    return verdict, f"VPA pitching up {up}/{len(vpa)}; VPB pitching down {down}/{len(vpb)}"


def _monotone(pairs):
    pairs = sorted(pairs)
    ys = [y for _, y in pairs]
    return all(b >= a for a, b in zip(ys, ys[1:]))


def _monotone_groups(groups, rising: str, missing: str):
    """Verdict on 'y rises with x' over groups of (label, [(x, y), ...]) with two or more points."""
    groups = [(label, pts) for label, pts in groups if len(pts) >= 2]
    if not groups:
        return NOT_COVERED, missing
    bad = [label for label, pts in groups if not _monotone(pts)]
    return (AGREE if not bad else DISAGREE), (
        f"{rising} in {len(groups) - len(bad)}/{len(groups)} groups"
        + (f"; not for {', '.join(bad)}" if bad else "")
    )


def _excursion_radius(rows):
    groups = [
        (
            f"{side} at {speed:g} m/s",
            [
                (abs(number(r, "vp.radius")), number(r, "metrics.trunk_excursion_deg"))
                for r in _at(rows, speed)
                if pick(r)
            ],
        )
        for speed in _speeds(rows)
        for side, pick in (("VPA", _is_vpa), ("VPB", _is_vpb))
    ]
    return _monotone_groups(
        groups, "rising with |r_VP|", "needs two or more radii on one side at one speed"
    )


def _excursion_speed(rows):
    radii = sorted({number(r, "vp.radius") for r in rows} - {0.0})
    groups = [
        (
            f"r = {radius:g} m",
            [
                (number(r, "gait.speed"), number(r, "metrics.trunk_excursion_deg"))
                for r in rows
                if number(r, "vp.radius") == radius
            ],
        )
        for radius in radii
    ]
    return _monotone_groups(groups, "rising with speed", "needs two or more speeds at one radius")


def _left_skew(rows):
    if not rows:
        return NOT_COVERED, "no certified gait"
    phases = [number(r, "metrics.peak_vertical_grf_phase") for r in rows]
    left = sum(p < 0.5 for p in phases)
    return (AGREE if left == len(rows) else DISAGREE), (
        f"peak in the first half of stance in {left}/{len(rows)} gaits "
        f"(phase {min(phases):.2f}-{max(phases):.2f})"
    )


def _peak_grf(rows):
    speeds = _speeds(rows)
    if len(speeds) < 2:
        return NOT_COVERED, "needs two or more speeds"
    peaks = [number(r, "metrics.peak_vertical_grf_bw") for r in rows]
    means = [
        np.mean([number(r, "metrics.peak_vertical_grf_bw") for r in _at(rows, s)]) for s in speeds
    ]
    in_range = all(2 <= p <= 5 for p in peaks)
    rising = all(b > a for a, b in zip(means, means[1:]))
    return (AGREE if in_range and rising else DISAGREE), (
        f"{min(peaks):.2f}-{max(peaks):.2f} BW; mean per speed "
        + ", ".join(f"{m:.2f}" for m in means)
    )


def _early_takeoff(rows):
    if not rows:
        return NOT_COVERED, "no certified gait"
    lengths = [number(r, "metrics.leg_length_takeoff") for r in rows]
    inside = sum(0.92 <= v <= 0.96 for v in lengths)
    return (AGREE if inside == len(rows) else DISAGREE), (
        f"take-off leg length {min(lengths):.3f}-{max(lengths):.3f} l0; "
        f"4-8 % shorter in {inside}/{len(rows)}"
    )


def _hip_balances_leg(rows):
    if not rows:
        return NOT_COVERED, "no certified gait"
    ok = sum(
        number(r, "work.hip.net") > 0
        and abs(number(r, "work.hip.net") + number(r, "work.leg.net"))
        <= 1e-6 * number(r, "work.hip.positive") + 1e-9
        for r in rows
    )
    return (
        AGREE if ok == len(rows) else DISAGREE
    ), f"hip net work > 0 and = -(leg net work) in {ok}/{len(rows)}"


def _spring_loses(rows):
    if not rows:
        return NOT_COVERED, "no certified gait"
    lost = [number(r, "work.spring_energy_lost_at_takeoff") for r in rows]
    n = sum(v > 1e-6 for v in lost)
    return (AGREE if n == len(rows) else DISAGREE), (
        f"spring energy lost at take-off {min(lost):.3g}-{max(lost):.3g} J; > 0 in {n}/{len(rows)}")


def _best_side(rows, speeds, column, want, pick_a=_is_vpa, pick_b=_is_vpb, label=("VPA", "VPB")):
    """Compare the best (lowest) ``column`` of two designs at each speed; ``want`` is the label
    expected to win."""
    covered, wins, notes = 0, 0, []
    for s in speeds:
        a = [number(r, column) for r in _at(rows, s) if pick_a(r)]
        b = [number(r, column) for r in _at(rows, s) if pick_b(r)]
        if not a or not b:
            continue
        covered += 1
        winner = label[0] if min(a) < min(b) else label[1]
        wins += winner == want
        notes.append(f"{s:g} m/s: {label[0]} {min(a):.4g} vs {label[1]} {min(b):.4g}")
    if not covered:
        return NOT_COVERED, "needs both designs at " + "/".join(f"{s:g}" for s in speeds) + " m/s"
    return (AGREE if wins == covered else DISAGREE), "; ".join(notes)


def _r1(rows):
    small_vpb = lambda r: _is_vpb(r) and abs(number(r, "vp.radius")) < 0.3  # noqa: E731
    return _best_side(rows, [4.0, 6.0], "objectives.positive_hip_work", "VPB<30cm",
                      pick_a=_is_vpa, pick_b=small_vpb, label=("VPA", "VPB<30cm"))


def _leg_abs(r):
    return number(r, "work.leg.positive") - number(r, "work.leg.negative")


def _r2(rows):
    covered, agree, notes = 0, 0, []
    for s in (4.0, 6.0):
        here = _at(rows, s)
        vpbl = [r for r in here if r.get("metrics.vp_region") == "VPBL"]
        other = [r for r in here if r.get("metrics.vp_region") != "VPBL"]
        if not vpbl or not other:
            continue
        covered += 1
        less_leg = min(map(_leg_abs, vpbl)) < min(map(_leg_abs, other))
        more_torque = max(number(r, "metrics.peak_hip_torque_abs_Nm") for r in vpbl) > max(
            number(r, "metrics.peak_hip_torque_abs_Nm") for r in other)
        agree += less_leg and more_torque
        notes.append(
            f"{s:g} m/s: leg work VPBL {min(map(_leg_abs, vpbl)):.4g} "
            f"vs {min(map(_leg_abs, other)):.4g} J"
        )
    if not covered:
        return NOT_COVERED, "needs VPBL and other gaits at 4 or 6 m/s"
    return (AGREE if agree == covered else DISAGREE), "; ".join(notes)


def _r3(rows):
    hip = _best_side(rows, [8.0, 10.0], "objectives.positive_hip_work", "VPA")
    leg_rows = [{**r, "_leg_abs": _leg_abs(r)} for r in rows]
    leg = _best_side(leg_rows, [8.0, 10.0], "_leg_abs", "VPA")
    if NOT_COVERED in (hip[0], leg[0]):
        return NOT_COVERED, hip[1]
    return (AGREE if hip[0] == leg[0] == AGREE else DISAGREE), f"hip: {hip[1]} | leg: {leg[1]}"


def _mean_fluct(rows, column, want):
    covered, wins, notes = 0, 0, []
    for s in _speeds(rows):
        a = [number(r, column) for r in _at(rows, s) if _is_vpa(r)]
        b = [number(r, column) for r in _at(rows, s) if _is_vpb(r)]
        if a and b:
            covered += 1
            wins += (np.mean(a) < np.mean(b)) == (want == "VPA")
            notes.append(f"{s:g} m/s: VPA {np.mean(a):.4g} vs VPB {np.mean(b):.4g} J")
    if not covered:
        return NOT_COVERED, "needs VPA and VPB gaits at one speed"
    return (AGREE if wins == covered else DISAGREE), "; ".join(notes)


def _r4(rows):
    lin = _mean_fluct(rows, "energy.kinetic_linear.fluctuation", "VPA")
    tot = _mean_fluct(rows, "energy.total_com.fluctuation", "VPA")
    if NOT_COVERED in (lin[0], tot[0]):
        return NOT_COVERED, lin[1]
    return (
        AGREE if lin[0] == tot[0] == AGREE else DISAGREE
    ), f"linear kinetic: {lin[1]} | total: {tot[1]}"


def _r5(rows):
    return _mean_fluct(rows, "energy.potential.fluctuation", "VPB")


CLAIMS = (
    Claim("pitch_direction", "VPA pitches the trunk up during stance, VPB down", _pitch_direction),
    Claim("excursion_radius", "trunk excursion grows with |r_VP|", _excursion_radius),
    Claim("excursion_speed", "trunk excursion grows with speed", _excursion_speed),
    Claim("grf_left_skew", "vertical GRF is left-skewed", _left_skew),
    Claim("peak_grf", "peak vertical GRF is 2-5 BW and rises with speed", _peak_grf),
    Claim(
        "early_takeoff",
        "early take-off: leg 4-8 % shorter at take-off than at touch-down",
        _early_takeoff,
    ),
    Claim(
        "hip_balances_leg",
        "the hip does net positive work equal to the leg's dissipation",
        _hip_balances_leg,
    ),
    Claim(
        "spring_loses",
        "the spring loses a little energy (stored energy left at take-off)",
        _spring_loses,
    ),
    Claim("R1", "R1: at 4-6 m/s a VPB with r < 30 cm needs less hip work than a VPA", _r1),
    Claim("R2", "R2: at 4-6 m/s a VPBL lowers leg work at the cost of peak hip torque", _r2),
    Claim("R3", "R3: at 8-10 m/s a VPA lowers hip and leg work", _r3),
    Claim("R4", "R4: VPA lowers linear-kinetic and total CoM energy fluctuations", _r4),
    Claim("R5", "R5: VPB lowers potential-energy fluctuations", _r5),
)


def findings(rows: list[dict]) -> list[dict]:
    """One row per claim: the claim, what the certified data show, and the verdict."""
    data = _certified(rows)
    out = []
    for claim in CLAIMS:
        verdict, evidence = claim.check(data)
        out.append(
            {"claim": claim.key, "text": claim.text, "verdict": verdict, "evidence": evidence}
        )
    return out


# --- optimal VP designs (free vp.radius) against the rules --------------------------------------

RULES_FOR_OPTIMA = (
    # (rule, speeds, objective, expectation text, test on (radius, region))
    ("R1", (4.0, 6.0), "positive_hip_work", "VPB with |r_VP| < 30 cm",
     lambda r, region: r < 0 and abs(r) < 0.3),
    ("R2", (4.0, 6.0), "absolute_leg_work", "VPBL", lambda r, region: region == "VPBL"),
    ("R3", (8.0, 10.0), "positive_hip_work", "VPA", lambda r, region: r > 0),
    ("R3", (8.0, 10.0), "absolute_leg_work", "VPA", lambda r, region: r > 0),
)


def optimum_rules(rows: list[dict]) -> list[dict]:
    """For each certified optimised design (free VP radius): the rule about its speed and
    objective, what the rule expects and whether the optimum agrees."""
    out = []
    for r in _certified(rows):
        # summaries written before ``sweep_summary`` labelled a case with only the VP angle
        # free ``grid`` (results/paper_protocol/summary.csv) call it 'optimised': its radius
        # is on the grid, no optimal radius to judge
        if r.get("design") != "optimised" or "grid.vp.radius" in r:
            continue
        speed, radius, region = (
            number(r, "gait.speed"),
            number(r, "vp.radius"),
            r.get("metrics.vp_region"),
        )
        for rule, speeds, objective, expect, test in RULES_FOR_OPTIMA:
            if speed in speeds and r.get("objective") == objective:
                out.append(
                    {
                        "rule": rule,
                        "speed": speed,
                        "objective": objective,
                        "optimal_radius": radius,
                        "region": region,
                        "rule_expects": expect,
                        "verdict": AGREE if test(radius, region) else DISAGREE,
                        "searched": r.get("optimisation.summary") or "one local optimum",
                    }
                )
    return out
