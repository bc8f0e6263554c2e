"""The paper's quantitative statements (Drama & Badri-Sproewitz), one ``Claim`` each: the
printed value, the section, and a check of a sweep's certified gaits that returns the verdict,
our value, the reason and the values used (CasADi-free)."""

from __future__ import annotations

import numpy as np

from . import findings as fd
from .reproduction_data import (
    AGREE,
    AVIAN_DUTY_BAND,
    DISAGREE,
    INCONSISTENT,
    NOT_TESTABLE,
    PARTIAL,
    Claim,
    Data,
    Outcome,
    ends_trend,
    monotone,
    not_testable,
    printed_line,
    range_verdict,
    select,
    span,
    speed_trend,
    speeds_of,
    stance_averaged_cot,
    values_of,
)
from .statuses import Status
from .sweep_summary import number

# --- gait characteristics (Sec. 3.3, 4.1) ----------------------------------------------------


def _duty(d: Data) -> Outcome:
    """Per-speed duty factor inside the avian band (where it exists) and falling with speed."""
    rows = d.best
    if not rows:
        return not_testable()
    pts, text = speed_trend(rows, "metrics.duty_factor")
    banded = [(s, v) for s, v in pts if AVIAN_DUTY_BAND.at(s)]
    inside = all(AVIAN_DUTY_BAND.low <= v <= AVIAN_DUTY_BAND.high for _, v in banded)
    falling = monotone(pts, falling=True)
    verdict = AGREE if inside and falling else PARTIAL if inside or falling else DISAGREE
    beyond = [s for s, _ in pts if not AVIAN_DUTY_BAND.at(s)]
    return Outcome(
        verdict,
        text,
        f"{'inside' if inside else 'outside'} 0.40-0.60 where the band "
        f"exists, {'falling' if falling else 'not falling'} with speed"
        + (f"; no band at {', '.join(f'{s:g}' for s in beyond)} m/s" if beyond else ""),
        values_of(rows, "metrics.duty_factor"),
    )


def _duty_stride(d: Data) -> Outcome:
    """The footnote's per-stride duty factor against the step's: a contradiction, not a test."""
    if not d.best:
        return not_testable()
    duty = [number(r, "metrics.duty_factor") for r in d.best]
    return Outcome(
        INCONSISTENT,
        f"step duty {span(duty)} = stride duty {span([v / 2 for v in duty])}",
        "a stride is two steps: a stride duty of 0.40-0.60 is a step duty of 0.8-1.2, and "
        "above 1 (double support) a one-leg model cannot go; the 40-60 % must be per step, "
        "which we compare",
        values_of(d.best, "metrics.duty_factor"),
    )


def _peak_grf(d: Data) -> Outcome:
    """Peak vertical GRF of every gait within 2-5 BW and its per-speed mean rising."""
    rows = d.best
    if len(speeds_of(rows)) < 2:
        return not_testable("needs two or more speeds")
    peaks = [number(r, "metrics.peak_vertical_grf_bw") for r in rows]
    pts, text = speed_trend(rows, "metrics.peak_vertical_grf_bw")
    inside, rising = range_verdict(peaks, 2, 5), monotone(pts)
    verdict = AGREE if inside == AGREE and rising else DISAGREE if inside == DISAGREE else PARTIAL
    return Outcome(
        verdict,
        f"{span(peaks)} BW; {text}",
        f"in 2-5 BW: {inside}; rising with speed: {'yes' if rising else 'no'}",
        values_of(rows, "metrics.peak_vertical_grf_bw"),
    )


def _range_at_40(key, lo, hi, unit, scale=1.0, note=""):
    """A printed range for the +-40 cm gaits (the paper's Fig. 10 cases) over all speeds."""

    def check(d: Data) -> Outcome:
        rows = [r for r in d.best if np.isclose(abs(number(r, "vp.radius")), 0.4)]
        if not rows:
            return not_testable("no certified +-40 cm gait")
        vals = [abs(number(r, key)) * scale for r in rows]
        verdict = range_verdict(vals, lo, hi)
        return Outcome(
            verdict,
            f"{span(vals)} {unit}",
            f"{sum(lo <= v <= hi for v in vals)}/{len(vals)} inside {lo:g}-{hi:g}" + note,
            values_of(rows, key),
        )

    return check


def _horizontal_peak(d: Data) -> Outcome:
    """Peak horizontal GRF magnitude of the +-40 cm gaits against the (swapped) 0.5-2 BW."""
    rows = [r for r in d.best if np.isclose(abs(number(r, "vp.radius")), 0.4)]
    if not rows:
        return not_testable("no certified +-40 cm gait")
    vals = [abs(number(r, "metrics.peak_horizontal_grf_bw")) for r in rows]
    return Outcome(
        range_verdict(vals, 0.5, 2.0),
        f"{span(vals)} BW",
        "the text gives 2.5-4.5 BW to the horizontal and 0.5-2 to the vertical peak; "
        "swapped here (a 0.5 BW vertical peak cannot carry the body)",
        values_of(rows, "metrics.peak_horizontal_grf_bw"),
    )


def _leg_deflection(d: Data) -> Outcome:
    """Maximum leg compression, 15 -> 30 % of l0 from 4 to 10 m/s."""
    return ends_trend(d.best, "metrics.max_leg_compression", 0.15, 0.30, False, tol=0.25)


def _takeoff_length(rows, what):
    """How much shorter than l0 the leg of ``rows`` is at take-off, against 4-8 %."""
    if not rows:
        return not_testable(what)
    short = [1 - number(r, "metrics.leg_length_takeoff") for r in rows]
    conds = sorted({str(r.get("takeoff_condition")) for r in rows})
    return Outcome(
        range_verdict(short, 0.04, 0.08),
        f"{span(short, '{:.1%}')} short ({', '.join(conds)}; {len(rows)} gaits)",
        f"{sum(0.04 <= s <= 0.08 for s in short)}/{len(rows)} inside 4-8 %",
        values_of(rows, "metrics.leg_length_takeoff"),
    )


def _early_preferred(d: Data) -> Outcome:
    """Take-off leg length of the preferred gaits."""
    return _takeoff_length(d.best, "no certified gait")


def _early_branches(d: Data) -> Outcome:
    """Take-off leg length of every certified apex or GRF-zero branch (none where they were
    tried: a disagreement)."""
    early = [r for r in d.branches if r.get("takeoff_condition") in ("apex", "grf")]
    tried = sum(r.get("grid.solver.takeoff") in ("apex", "grf") for r in d.rows)
    out = _takeoff_length(early, f"no certified early take-off gait ({tried} apex/GRF cases tried)")
    if out.verdict == NOT_TESTABLE and tried:
        return Outcome(DISAGREE, "none certified", out.reason)
    return out


def _touchdown(d: Data) -> Outcome:
    """Touch-down leg angle, 60 -> 40 deg from 4 to 10 m/s."""
    return ends_trend(d.best, "metrics.touchdown_leg_angle_deg", 60, 40, True, tol=0.1)


def _damping(d: Data) -> Outcome:
    """Damping coefficient found, 6 -> 1.5 kN s/m^2 from 4 to 10 m/s."""
    return ends_trend(d.best, "damping", 6.0, 1.5, True, scale=1e-3, tol=0.25)


def _max_of(key, side, printed, tol, unit, absolute=True):
    """'up to about ``printed``' for one VP side: the largest |value| of its gaits."""

    def check(d: Data) -> Outcome:
        rows = select(d.best, side=side)
        if not rows:
            return not_testable(f"no certified {side} gait")
        vals = [abs(number(r, key)) if absolute else number(r, key) for r in rows]
        top = max(vals)
        ratio = top / printed
        verdict = AGREE if abs(ratio - 1) <= tol else PARTIAL if 0.5 <= ratio <= 2 else DISAGREE
        return Outcome(
            verdict, f"up to {top:.3g} {unit}", f"ours / paper = {ratio:.2f}", values_of(rows, key)
        )

    return check


def _trunk_target(d: Data) -> Outcome:
    """The 10 deg design target (Sec. 3.3) beside the paper's own 18 deg (Sec. 4.2)."""
    if not d.best:
        return not_testable()
    vals = [number(r, "metrics.trunk_excursion_deg") for r in d.best]
    return Outcome(
        INCONSISTENT,
        f"up to {max(vals):.3g} deg",
        "a design target from the literature (Sec. 3.3), while the paper's own VPB "
        "gaits reach 18 deg (Sec. 4.2); ours are "
        f"{'within' if max(vals) <= 10 else 'beyond'} 10 deg",
        values_of(d.best, "metrics.trunk_excursion_deg"),
    )


def _grf_phase(key, lo, hi, label):
    """Phase of a GRF peak of the +-40 cm gaits in [lo, hi], read per stance and per step."""

    def check(d: Data) -> Outcome:
        rows = [r for r in d.best if np.isclose(abs(number(r, "vp.radius")), 0.4)]
        if not rows:
            return not_testable("no certified +-40 cm gait")
        stance = [number(r, key) for r in rows]
        step = [number(r, key) * number(r, "metrics.duty_factor") for r in rows]
        verdict = min(
            range_verdict(stance, lo, hi),
            range_verdict(step, lo, hi),
            key=(AGREE, PARTIAL, DISAGREE).index,
        )
        return Outcome(
            verdict,
            f"{span(stance, '{:.0%}')} of stance = {span(step, '{:.0%}')} of the step",
            f"the paper says 'w.r.t. the step time' ({label}); the closer reading decides",
            values_of(rows, key),
        )

    return check


def _impulses(d: Data) -> Outcome:
    """Braking and propulsive impulses of the whole GRF cancel over a periodic step."""
    rows = d.best
    if not rows:
        return not_testable()
    net = [
        number(r, "metrics.propulsive_impulse_Ns") + number(r, "metrics.braking_impulse_Ns")
        for r in rows
    ]
    brake = [number(r, "metrics.braking_impulse_Ns") for r in rows]
    scale = max(abs(b) for b in brake)
    ok = all(abs(n) <= 1e-3 * scale for n in net)
    return Outcome(
        AGREE if ok else DISAGREE,
        f"braking {span(brake)} N s, net {max(map(abs, net)):.2g} N s",
        "the whole GRF's fore-aft impulses cancel over a periodic step; the paper's "
        "leg-only split (3/-48, 4/-52 N s) is not saved by tslip-opt",
        values_of(rows, "metrics.braking_impulse_Ns")
        + values_of(rows, "metrics.propulsive_impulse_Ns"),
    )


def _damper_touchdown(d: Data) -> Outcome:
    """The damper force at touch-down of every certified gait is zero."""
    rows = d.branches
    if not rows:
        return not_testable()
    vals = [abs(number(r, "metrics.damper_force_touchdown_N")) for r in rows]
    return Outcome(
        AGREE if max(vals) < 1e-6 else DISAGREE,
        f"|F_dp(TD)| <= {max(vals):.2g} N",
        "the bilinear damper's force c (l0 - l) ldot vanishes at rest length",
        values_of(rows, "metrics.damper_force_touchdown_N"),
    )


def _body_vpb(d: Data) -> Outcome:
    """Body-frame VPB cases: certified periodic gaits and their spectral radii."""

    def radius(r):  # a failed case's row has only its grid value
        return number(r, "vp.radius" if "vp.radius" in r else "grid.vp.radius")

    tried = [r for r in d.rows if r.get("vp.frame") == "body" and radius(r) < 0]
    if not tried:
        return not_testable(
            "no body-frame VPB case in this sweep (run problems/paper_protocol_vpb_body.yaml)"
        )
    ok = [r for r in tried if r.get("status") == Status.SUCCESS]
    rho = [number(r, "stability.spectral_radius") for r in ok]
    unstable = bool(ok) and all(v > 1 for v in rho)
    return Outcome(
        AGREE if not ok else PARTIAL if unstable else DISAGREE,
        f"{len(ok)}/{len(tried)} certified periodic gaits"
        + (f", spectral radius {span(rho)}" if ok and np.isfinite(rho).all() else ""),
        "a certified gait is periodic (a steady state); read as 'no stable steady "
        "state' the claim needs every spectral radius above 1",
        values_of(ok, "stability.spectral_radius"),
    )


# --- energetics (Sec. 4.3) -------------------------------------------------------------------


def _spring_share(d: Data) -> Outcome:
    """The spring's share of the net energy the leg removes, below 5 %."""
    rows = d.best
    if not rows:
        return not_testable()
    share = [
        number(r, "work.spring.net") / (number(r, "work.spring.net") + number(r, "work.damper.net"))
        for r in rows
    ]
    return Outcome(
        AGREE if max(share) < 0.05 else DISAGREE,
        f"{span(share, '{:.2%}')}",
        "spring net work / (spring + damper net work); the spring removes energy only "
        "when the leg takes off short (its stored energy is lost)",
        values_of(rows, "work.spring.net") + values_of(rows, "work.damper.net"),
    )


def _ratio_10_4(rows, key):
    """Per radius certified at 4 and 10 m/s: value(10) / value(4); and the values used."""
    ratios, used = [], []
    for r4 in select(rows, 4.0):
        r10 = select(rows, 10.0, radius=number(r4, "vp.radius"))
        if r10:
            ratios.append(number(r10[0], key) / number(r4, key))
            used += [r4, r10[0]]
    return ratios, values_of(used, key)


def _fold(key, printed, what, proxy=""):
    """'about ``printed``-fold from 4 to 10 m/s' (a ratio below 1: a decrease)."""

    def check(d: Data) -> Outcome:
        ratios, used = _ratio_10_4(d.best, key)
        if not ratios:
            return not_testable("needs one radius certified at both 4 and 10 m/s")
        mean = float(np.mean(ratios))
        verdict = (
            AGREE
            if abs(np.log(mean / printed)) <= np.log(1.25)
            else PARTIAL
            if (mean - 1) * (printed - 1) > 0
            else DISAGREE
        )
        return Outcome(
            verdict,
            f"{mean:.2f}-fold ({span(ratios, '{:.2f}')})",
            f"{what}, 10 m/s over 4 m/s per radius" + proxy,
            used,
        )

    return check


def _cot_trend(d: Data) -> Outcome:
    """Net hip CoT per step, 0.25 -> 0.65 from 4 to 10 m/s."""
    return ends_trend(d.best, "cost_of_transport.net", 0.25, 0.65, False, tol=0.2)


def _cot_against_paper(pts, reason, values=()) -> Outcome:
    """Per-speed CoT means against the paper's 0.25 -> 0.65 (ends within 20 %: agree, 40 %:
    partial, and rising)."""
    errors = [abs(v / printed_line(0.25, 0.65, s) - 1) for s, v in (pts[0], pts[-1])]
    ends, near, rising = max(errors) <= 0.2, max(errors) <= 0.4, monotone(pts)
    return Outcome(
        AGREE if ends and rising else PARTIAL if near and rising else DISAGREE,
        ", ".join(f"{s:g} m/s {v:.3g}" for s, v in pts),
        reason,
        values,
    )


def _cot_stance(d: Data) -> Outcome:
    """Net hip CoT with the hip power averaged over the stance (the hypothesis)."""
    rows = d.best
    if len(speeds_of(rows)) < 2:
        return not_testable("needs two or more speeds")
    pts = [
        (s, float(np.mean([stance_averaged_cot(r) for r in select(rows, s)])))
        for s in speeds_of(rows)
    ]
    return _cot_against_paper(
        pts,
        "hypothesis: the hip power averaged over the stance (our CoT / duty factor); "
        "averaged per stride it equals the step's for a period-1 gait",
        values_of(rows, "cost_of_transport.net") + values_of(rows, "metrics.duty_factor"),
    )


def _cot_definition(name, reason):
    """The net hip CoT under definition ``name`` of ``hip_cot_definitions`` (trajectories)."""

    def check(d: Data) -> Outcome:
        rows = [r for r in d.best if r["case_id"] in d.cot]
        if len(speeds_of(rows)) < 2:
            return not_testable("needs trajectories at two or more speeds")
        pts = [
            (s, float(np.mean([d.cot[r["case_id"]][name] for r in select(rows, s)])))
            for s in speeds_of(rows)
        ]
        return _cot_against_paper(pts, reason + " (from trajectory.npz)")

    return check


# target name -> (summary key, tolerance for agree)
TARGET_METRICS = {
    "duty_factor": ("metrics.duty_factor", 0.02),
    "touchdown_angle_deg": ("metrics.touchdown_leg_angle_deg", 2.0),
    "peak_vertical_grf_bw": ("metrics.peak_vertical_grf_bw", 0.2),
}


def _target_residuals(d: Data) -> Outcome:
    """The residual (ours - target) of each target of a target-least-squares fit."""
    rows = [r for r in d.best if r["case_id"] in d.targets]
    if not rows:
        return not_testable(
            "no target-least-squares gait (run problems/paper_protocol_targets.yaml)"
        )
    parts, worst, used = [], 0.0, ()
    for name, (key, tol) in TARGET_METRICS.items():
        have = [r for r in rows if name in d.targets[r["case_id"]]]
        if have:
            res = [number(r, key) - d.targets[r["case_id"]][name] for r in have]
            parts.append(f"{name} {span(res, '{:+.3g}', ' to ')}")
            worst = max(worst, max(abs(v) for v in res) / tol)
            used += values_of(have, key)
    verdict = AGREE if worst <= 1 else PARTIAL if worst <= 3 else DISAGREE
    return Outcome(
        verdict,
        "; ".join(parts),
        "certified gait minus its target (agree: within 0.02 duty, 2 deg, 0.2 BW)",
        used,
    )


def _cot_variants(d: Data) -> Outcome:
    """The printed positive and absolute CoT at 10 m/s: impossible as printed."""
    rows = select(d.best, 10.0)
    if not rows:
        return not_testable("no certified gait at 10 m/s")
    pos = [number(r, "cost_of_transport.positive") for r in rows]
    ab = [number(r, "cost_of_transport.absolute") for r in rows]
    return Outcome(
        INCONSISTENT,
        f"10 m/s: positive {span(pos)}, absolute {span(ab)}",
        "absolute >= positive >= net always (absolute = positive + |negative|), so "
        "1.7 above 1.6 is impossible; and where the hip does only positive work "
        "(VPA, VPB < 30 cm, Sec. 4.3.1) all three coincide, not 0.65 / 1.7 / 1.6",
        values_of(rows, "cost_of_transport.positive")
        + values_of(rows, "cost_of_transport.absolute"),
    )


def _hip_positive_only(d: Data) -> Outcome:
    """No negative hip work for VPA and VPB above the leg axis."""
    rows = [r for r in d.best if r.get("metrics.vp_region") in ("VPA", "VPB", "CoM")]
    if not rows:
        return not_testable("no certified VPA or VPB (above the leg axis) gait")
    neg = [-number(r, "work.hip.negative") / number(r, "work.hip.positive") for r in rows]
    ok = max(neg) < 1e-3
    return Outcome(
        AGREE if ok else PARTIAL if max(neg) < 0.05 else DISAGREE,
        f"hip negative / positive work <= {max(neg):.2g}",
        "so net, positive and absolute CoT coincide for these gaits"
        if ok
        else "the hip does negative work in some of them",
        values_of(rows, "work.hip.negative"),
    )


def _cot_minimum(d: Data) -> Outcome:
    """VP radius of the smallest net CoT per speed, against -10 ... 30 cm."""
    speeds = [s for s in speeds_of(d.best) if len(select(d.best, s)) >= 3]
    if not speeds:
        return not_testable("needs three or more radii at one speed")
    best = [
        min(select(d.best, s), key=lambda r: number(r, "cost_of_transport.net")) for s in speeds
    ]
    radii = [number(r, "vp.radius") for r in best]
    inside = sum(-0.1 <= v <= 0.3 for v in radii)
    verdict = AGREE if inside == len(radii) else PARTIAL if inside else DISAGREE
    return Outcome(
        verdict,
        ", ".join(f"{s:g} m/s: {v:+.1f} m" for s, v in zip(speeds, radii)),
        "the radius of the smallest net CoT per speed (-10 cm is not a grid point: "
        "the grid has -20, 0, +20 cm)",
        values_of(best, "cost_of_transport.net"),
    )


def _vpb_limit(d: Data) -> Outcome:
    """Largest certified VPB radius per speed, against -52 cm at 10 m/s and -60 cm below."""
    vpb = [r for r in d.branches if number(r, "vp.radius") < 0]
    if not select(vpb, 10.0):
        return not_testable("no certified VPB gait at 10 m/s")
    reach = {s: min(number(r, "vp.radius") for r in select(vpb, s)) for s in speeds_of(vpb)}
    at10, slower = reach.get(10.0), [v for s, v in reach.items() if s < 10]
    ok10 = -0.6 < at10 <= -0.4
    ok_slow = bool(slower) and min(slower) <= -0.6 + 1e-9
    verdict = AGREE if ok10 and ok_slow else PARTIAL if ok10 or ok_slow else DISAGREE
    return Outcome(
        verdict,
        ", ".join(f"{s:g} m/s: {v:+.1f} m" for s, v in reach.items()),
        "the largest certified VPB radius per speed (every take-off branch); the paper "
        "reaches -60 cm at 4-8 m/s",
        values_of(vpb, "vp.radius"),
    )


def _side_means(rows, key, scale=1.0):
    """Per speed with both sides: (speed, mean over VPA, mean over VPB) of |key|."""
    out = []
    for s in speeds_of(rows):
        a, b = select(rows, s, side="VPA"), select(rows, s, side="VPB")
        if a and b:
            out.append(
                (
                    s,
                    np.mean([abs(number(r, key)) for r in a]) * scale,
                    np.mean([abs(number(r, key)) for r in b]) * scale,
                )
            )
    return out


def _lower(key, want, source_note=""):
    """'``want`` (VPA or VPB) has the smaller mean fluctuation of ``key``' at every speed."""

    def check(d: Data) -> Outcome:
        means = _side_means(d.best, key)
        if not means:
            return not_testable("needs VPA and VPB gaits at one speed")
        wins = sum((a < b) == (want == "VPA") for _, a, b in means)
        verdict = AGREE if wins == len(means) else PARTIAL if wins else DISAGREE
        text = "; ".join(f"{s:g} m/s VPA {a:.4g} vs VPB {b:.4g} J" for s, a, b in means)
        return Outcome(
            verdict,
            text,
            f"{want} lower at {wins}/{len(means)} speeds" + source_note,
            values_of(select(d.best, side="VPA") + select(d.best, side="VPB"), key),
        )

    return check


def _potential_sources(d: Data) -> Outcome:
    """Which VP type lowers potential-energy fluctuations: the paper says both."""
    means = _side_means(d.best, "energy.potential.fluctuation")
    ours = (
        "; ".join(f"{s:g} m/s: {'VPA' if a < b else 'VPB'}" for s, a, b in means) if means else "-"
    )
    return Outcome(
        INCONSISTENT,
        f"lower in ours: {ours}",
        "VPA lower: Fig. 15 caption and Fig. 16 caption (fluctuations decrease from "
        "VPB to VPA); VPB lower: Sec. 4.3.2, R5 and the Conclusion",
        values_of(
            select(d.best, side="VPA") + select(d.best, side="VPB"), "energy.potential.fluctuation"
        )
        if means
        else (),
    )


def _work_change(key, side, printed, speed=4.0, radius=0.6):
    """Per-cent change of |key| from r = 0 to the largest radius of ``side`` at ``speed``."""
    sign = 1 if side == "VPA" else -1

    def check(d: Data) -> Outcome:
        base, far = select(d.best, speed, radius=0.0), select(d.best, speed, radius=sign * radius)
        if not base or not far:
            return not_testable(f"needs r = 0 and {sign * radius:+g} m certified at {speed:g} m/s")
        v0, v1 = abs(number(base[0], key)), abs(number(far[0], key))
        change = v1 / v0 - 1
        same = np.sign(change) == np.sign(printed)
        close = abs(change - printed) <= max(0.5 * abs(printed), 0.01)
        return Outcome(
            AGREE if same and close else PARTIAL if same else DISAGREE,
            f"{change:+.1%}",
            f"|{key}| at {speed:g} m/s, r = {sign * radius:+g} m against r = 0",
            values_of(base + far, key),
        )

    return check


def _vpbl_threshold(d: Data) -> Outcome:
    """The VPB radius where the VP crosses the hip-foot axis, against about 30 cm."""
    notes, ok, n, used = [], 0, 0, []
    for s in speeds_of(d.best):
        vpb = select(d.best, s, side="VPB")
        above = [abs(number(r, "vp.radius")) for r in vpb if r.get("metrics.vp_region") == "VPB"]
        below = [abs(number(r, "vp.radius")) for r in vpb if r.get("metrics.vp_region") == "VPBL"]
        if above and below:
            n += 1
            lo, hi = max(above), min(below)
            ok += lo <= 0.3 <= hi
            notes.append(f"{s:g} m/s: between {lo:g} and {hi:g} m")
            used += vpb
    if not n:
        return not_testable("needs certified VPB and VPBL gaits at one speed")
    return Outcome(
        AGREE if ok == n else PARTIAL if ok else DISAGREE,
        "; ".join(notes),
        "the last VPB radius above and the first below the hip-foot axis",
        values_of(used, "vp.radius"),
    )


def _from_findings(key):
    """A qualitative check of ``findings`` on the preferred gaits ('not covered': not-testable)."""
    check = {c.key: c.check for c in fd.CLAIMS}[key]

    def run(d: Data) -> Outcome:
        verdict, evidence = check(d.best)
        return Outcome(
            NOT_TESTABLE if verdict == fd.NOT_COVERED else verdict,
            evidence,
            "the qualitative check of tslip_opt.findings on the preferred gaits",
        )

    return run


def _finding_text(key) -> str:
    """The wording of a ``findings`` claim (one wording per claim across both tables)."""
    return {c.key: c.text for c in fd.CLAIMS}[key]


def _finding(key, paper, section) -> Claim:
    """A row of the reproduction table made of a qualitative claim of ``findings``."""
    return Claim(key, _finding_text(key), paper, section, _from_findings(key))


S33, S41, S42, S431 = "Sec. 3.3", "Sec. 4.1", "Sec. 4.2", "Sec. 4.3.1"
S432, S433, S51 = "Sec. 4.3.2", "Sec. 4.3.3", "Sec. 5.1 / Table 4"
CLAIMS = (
    Claim(
        "duty",
        "duty factor inside the avian band, decreasing with speed",
        "40-60 %, falling",
        f"{S33}, Fig. 5a",
        _duty,
    ),
    Claim(
        "duty_stride",
        "duty factor is contact time over the stride period",
        "footnote: per stride",
        f"{S33} footnote",
        _duty_stride,
    ),
    Claim("peak_grf", _finding_text("peak_grf"), "2-5 BW, rising", f"{S33}, Fig. 5b", _peak_grf),
    Claim(
        "peak_vertical_40",
        "peak vertical GRF at +-40 cm, 4-10 m/s",
        "2.5-4.5 BW",
        f"{S41}, Fig. 10c,e",
        _range_at_40(
            "metrics.peak_vertical_grf_bw",
            2.5,
            4.5,
            "BW",
            note="; the text names this range for the horizontal peak (swapped)",
        ),
    ),
    Claim(
        "peak_horizontal_40",
        "peak horizontal GRF at +-40 cm, 4-10 m/s",
        "0.5-2 BW",
        f"{S41}, Fig. 10c,e",
        _horizontal_peak,
    ),
    Claim(
        "phase_vertical",
        "phase of the peak vertical GRF at +-40 cm",
        "32-40 %",
        f"{S41}, Fig. 10d,f",
        _grf_phase("metrics.peak_vertical_grf_phase", 0.32, 0.40, "vertical"),
    ),
    Claim(
        "phase_horizontal",
        "phase of the peak horizontal GRF at +-40 cm",
        "42-84 %",
        f"{S41}, Fig. 10d,f",
        _grf_phase("metrics.peak_horizontal_grf_phase", 0.42, 0.84, "horizontal"),
    ),
    Claim(
        "impulses",
        "fore-aft impulses of the GRF cancel (hip makes them equal)",
        "equal +/-; leg only 3/-48 (VPA), 4/-52 N s (VPB)",
        f"{S41}, Fig. 9d",
        _impulses,
    ),
    Claim(
        "joint_targets",
        "the printed duty factor and touch-down angle together (target least squares)",
        "40-60 % and 60 -> 40 deg at once",
        f"{S33}, Figs. 5, 7",
        _target_residuals,
    ),
    Claim(
        "touchdown_angle",
        "touch-down leg angle falls with speed",
        "60 -> 40 deg",
        f"{S33}, Fig. 7b",
        _touchdown,
    ),
    Claim(
        "damping",
        "damping coefficient falls with speed",
        "6 -> 1.5 kN s/m^2",
        f"{S33}, Fig. 7a",
        _damping,
    ),
    Claim(
        "leg_deflection",
        "leg deflection rises with speed",
        "15 -> 30 % of l0",
        f"{S41}, Fig. 8",
        _leg_deflection,
    ),
    Claim(
        "early_takeoff",
        _finding_text("early_takeoff") + " (preferred gaits)",
        "4-8 % of l0 short",
        f"{S41}, Fig. 8",
        _early_preferred,
    ),
    Claim(
        "early_branches",
        "early take-off gaits (CoM apex or GRF zero) exist",
        "every gait takes off early",
        f"{S41}, Sec. 4.1.2",
        _early_branches,
    ),
    Claim(
        "trunk_target",
        "trunk oscillation up to 10 deg (design target)",
        "<= 10 deg",
        S33,
        _trunk_target,
    ),
    Claim(
        "excursion_vpa",
        "trunk excursion of VPA gaits",
        "up to about 2 deg",
        f"{S42}, Fig. 12a",
        _max_of("metrics.trunk_excursion_deg", "VPA", 2.0, 0.25, "deg"),
    ),
    Claim(
        "excursion_vpb",
        "trunk excursion of VPB gaits",
        "up to about 18 deg",
        f"{S42}, Fig. 12a",
        _max_of("metrics.trunk_excursion_deg", "VPB", 18.0, 0.25, "deg"),
    ),
    Claim(
        "pitch_rate_vpa",
        "mean trunk pitch rate in stance, VPA",
        "up to 13 deg/s",
        f"{S42}, Fig. 12b",
        _max_of("metrics.mean_pitch_rate_stance_deg_s", "VPA", 13.0, 0.25, "deg/s"),
    ),
    Claim(
        "pitch_rate_vpb",
        "mean trunk pitch rate in stance, VPB",
        "up to -91 deg/s",
        f"{S42}, Fig. 12b",
        _max_of("metrics.mean_pitch_rate_stance_deg_s", "VPB", 91.0, 0.25, "deg/s"),
    ),
    _finding("pitch_direction", "VPA up, VPB down", f"{S42}, Table 3"),
    _finding("excursion_radius", "grows with |r_VP|", f"{S42}, Fig. 11"),
    _finding("excursion_speed", "grows with speed", f"{S42}, Hyp. 2"),
    _finding("grf_left_skew", "left-skewed", f"{S41}, Hyp. 1"),
    _finding("hip_balances_leg", "hip net = leg dissipation", f"{S431}, Fig. 14"),
    _finding("spring_loses", "the spring removes energy", f"{S431}, Fig. 13g"),
    Claim(
        "spring_share",
        "spring's share of the energy removal",
        "below 5 %",
        f"{S431}, Fig. 13g-i",
        _spring_share,
    ),
    Claim(
        "damper_touchdown",
        "zero damper force at touch-down (bilinear damper)",
        "zero",
        "Contribution 1, Sec. 4.1.1",
        _damper_touchdown,
    ),
    Claim(
        "fold_spring",
        "mean spring energy from 4 to 10 m/s",
        "about 2-fold",
        f"{S431}, Fig. 15d",
        _fold("energy.spring.mean", 2.0, "mean elastic energy"),
    ),
    Claim(
        "fold_damper",
        "damper energy from 4 to 10 m/s",
        "about 3-fold",
        f"{S431}, Fig. 15e",
        _fold(
            "work.damper.net",
            3.0,
            "damper work per step",
            "; proxy: the paper's mean of the cumulative curve is not saved",
        ),
    ),
    Claim(
        "fold_hip",
        "hip energy from 4 to 10 m/s",
        "about 2.5-fold",
        f"{S431}, Fig. 15f",
        _fold(
            "work.hip.net",
            2.5,
            "hip net work per step",
            "; proxy: the paper's mean of the cumulative curve is not saved",
        ),
    ),
    Claim(
        "fold_linear",
        "mean linear kinetic energy from 4 to 10 m/s",
        "about 6-fold",
        f"{S432}, Fig. 15a",
        _fold("energy.kinetic_linear.mean", 6.0, "time mean"),
    ),
    Claim(
        "fold_angular",
        "mean angular kinetic energy from 4 to 10 m/s",
        "about 2-fold",
        f"{S432}, Fig. 15b",
        _fold("energy.kinetic_angular.mean", 2.0, "time mean"),
    ),
    Claim(
        "fold_potential",
        "mean potential energy from 4 to 10 m/s",
        "1.15-fold decrease",
        f"{S432}, Fig. 15c",
        _fold("energy.potential.mean", 1 / 1.15, "time mean of m g y"),
    ),
    Claim(
        "work_leg_vpa",
        "positive leg work, r = 0 -> +60 cm at 4 m/s",
        "+3.4 %",
        f"{S431}, Fig. 14a",
        _work_change("work.leg.positive", "VPA", 0.034),
    ),
    Claim(
        "work_leg_net_vpa",
        "net leg work, r = 0 -> +60 cm at 4 m/s",
        "+2.2 %",
        f"{S431}, Fig. 14c",
        _work_change("work.leg.net", "VPA", 0.022),
    ),
    Claim(
        "work_leg_vpb",
        "positive leg work, r = 0 -> -60 cm at 4 m/s",
        "-20 %",
        f"{S431}, Fig. 14a",
        _work_change("work.leg.positive", "VPB", -0.20),
    ),
    Claim(
        "work_leg_net_vpb",
        "net leg work, r = 0 -> -60 cm at 4 m/s",
        "-13 %",
        f"{S431}, Fig. 14c",
        _work_change("work.leg.net", "VPB", -0.13),
    ),
    Claim(
        "work_hip_vpa",
        "hip work, r = 0 -> +60 cm at 4 m/s",
        "+2.2 %",
        f"{S431}, Fig. 14g",
        _work_change("work.hip.positive", "VPA", 0.022),
    ),
    Claim(
        "work_hip_vpb20",
        "hip work, r = 0 -> -20 cm at 4 m/s (VPB < 30 cm)",
        "-4 %",
        f"{S431}, Fig. 14g",
        _work_change("work.hip.positive", "VPB", -0.04, radius=0.2),
    ),
    Claim(
        "work_hip_vpbl",
        "positive hip work, r = 0 -> -60 cm at 4 m/s (VPBL)",
        "+30 %",
        f"{S431}, Fig. 14g",
        _work_change("work.hip.positive", "VPB", 0.30),
    ),
    Claim(
        "vpbl_threshold",
        "VPB radius where the VP crosses the hip-foot axis",
        "about 30 cm",
        f"{S431}, Fig. 1c",
        _vpbl_threshold,
    ),
    Claim(
        "cot_net", "hip CoT (net) from 4 to 10 m/s", "0.25 -> 0.65", f"{S433}, Fig. 17a", _cot_trend
    ),
    Claim(
        "cot_net_stance",
        "hip CoT (net), hip power averaged over the stance",
        "0.25 -> 0.65",
        f"{S433}, Fig. 17a",
        _cot_stance,
    ),
    Claim(
        "cot_leg_rate",
        "hip CoT (net), power as hip torque times the leg's angular rate",
        "0.25 -> 0.65",
        f"{S433}, Fig. 17a",
        _cot_definition(
            "leg_rate_step", "hypothesis: tau * (leg angular rate), the trunk's rate not subtracted"
        ),
    ),
    Claim(
        "cot_leg_rate_stance",
        "hip CoT (net), tau times the leg's angular rate, averaged over the stance",
        "0.25 -> 0.65",
        f"{S433}, Fig. 17a",
        _cot_definition("leg_rate_stance", "hypothesis: both of the above"),
    ),
    Claim(
        "cot_mean_ratio",
        "hip CoT (net) as the stance mean of P / (m g xdot)",
        "0.25 -> 0.65",
        f"{S433}, Fig. 17a",
        _cot_definition("mean_ratio_stance", "hypothesis: the mean of the ratio, over the stance"),
    ),
    Claim(
        "cot_variants",
        "hip CoT at 10 m/s, positive and absolute",
        "1.7 and 1.6",
        f"{S433}, Fig. 17b,c",
        _cot_variants,
    ),
    Claim(
        "hip_positive_only",
        "the hip does only positive work for VPA and VPB < 30 cm",
        "no negative hip work",
        f"{S431}, Fig. 14h,k",
        _hip_positive_only,
    ),
    Claim(
        "cot_minimum",
        "VP radii giving the smallest CoT",
        "between -10 and 30 cm",
        f"{S433}, Fig. 17",
        _cot_minimum,
    ),
    Claim(
        "vpb_limit",
        "largest VPB radius at 10 m/s",
        "-52 cm (-60 cm at 4-8 m/s)",
        f"{S33} footnote",
        _vpb_limit,
    ),
    Claim(
        "fluct_linear",
        "VPA lowers linear-kinetic energy fluctuations",
        "VPA lower",
        f"{S432}, Fig. 15 caption, R4",
        _lower(
            "energy.kinetic_linear.fluctuation",
            "VPA",
            "; Fig. 16's caption says the opposite (they rise from VPB to VPA)",
        ),
    ),
    Claim(
        "fluct_total",
        "VPA lowers total CoM energy fluctuations",
        "VPA lower",
        f"{S432}, R4",
        _lower("energy.total_com.fluctuation", "VPA", "; Fig. 16's caption says the opposite"),
    ),
    Claim(
        "fluct_spring",
        "VPA lowers spring energy fluctuations",
        "VPA lower",
        "Fig. 15 caption",
        _lower("energy.spring.fluctuation", "VPA"),
    ),
    Claim(
        "fluct_damper",
        "VPA lowers damper energy fluctuations",
        "VPA lower",
        "Fig. 15 caption",
        _lower(
            "work.damper.net",
            "VPA",
            "; the damper energy is monotone: its fluctuation is the damper work per step",
        ),
    ),
    Claim(
        "fluct_potential_vpb",
        "VPB lowers potential-energy fluctuations",
        "VPB lower",
        f"{S432}, R5, Conclusion",
        _lower("energy.potential.fluctuation", "VPB"),
    ),
    Claim(
        "fluct_potential_vpa",
        "VPA lowers potential-energy fluctuations",
        "VPA lower",
        "Fig. 15 and Fig. 16 captions",
        _lower("energy.potential.fluctuation", "VPA"),
    ),
    Claim(
        "fluct_potential_sources",
        "which VP type lowers potential-energy fluctuations",
        "VPA (Figs. 15, 16) / VPB (Sec. 4.3.2, R5)",
        "Figs. 15-16, Sec. 4.3.2, R5",
        _potential_sources,
    ),
    Claim(
        "fluct_angular",
        "VPA lowers angular kinetic energy fluctuations",
        "VPA lower",
        f"{S432} (later: 'depends on the VP radius'; R4, R5: both raise it)",
        _lower("energy.kinetic_angular.fluctuation", "VPA"),
    ),
    _finding("R1", "VPB r <= 30 cm reduce hip work at 4-6 m/s", S51),
    _finding("R2", "VPBL reduce leg work, cost peak hip torque, 4-6 m/s", S51),
    _finding("R3", "VPA reduce hip and leg work at 8-10 m/s", S51),
    _finding("R4", "VPA reduce linear kinetic and total fluctuations", S51),
    _finding("R5", "VPB reduce potential fluctuations", S51),
    Claim(
        "body_vpb",
        "a body-frame VPB has no steady state",
        "no steady state",
        f"{S42}, Fig. 4",
        _body_vpb,
    ),
)
