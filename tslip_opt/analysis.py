"""Work, energy and gait metrics of a step (SPEC section 5), from the dense re-simulated
trajectory (the certified one), with quadrature split at every sign change of each power.

Sign conventions: work is done ON the body; negative work is a negative number, so
``positive + negative = net``. Hip power is ``tau_H * (leg angular velocity - trunk pitch rate)``.
"""
from __future__ import annotations

import numpy as np

from . import conventions as cv
from .objectives import evaluate_all, target_deviations
from .simulate import Step, axial_forces, grf, leg_state, vp_position

GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(10)
PANELS = 8  # Gauss panels per monotone piece
SIGN_SCAN = 500  # samples per phase to find sign changes of a power (two roots inside one
# sample cell, a lobe narrower than ~0.2 ms, are not split: that lobe's work is O(f'' cell^3))


def _gauss(fn, a: float, b: float) -> float:
    """Composite 10-point Gauss-Legendre integral of a smooth ``fn`` on [a, b]."""
    return float(_gauss_rows(lambda t: fn(t)[None], a, b)[0])


def _gauss_rows(fn, a: float, b: float) -> np.ndarray:
    """The composite Gauss-Legendre integral of every row of ``fn`` (``fn(t)``: (rows, len(t)))
    on [a, b], 0 if b <= a, from one call of ``fn``."""
    if b <= a:
        return np.zeros(len(fn(np.array([a]))))
    t, weights = _gauss_nodes(np.array([a]), np.array([b]))
    return fn(t.ravel()) @ weights.ravel()


def split_integrals(fn, breaks) -> np.ndarray:
    """(positive part, negative part) of the integral of each row of ``fn`` over [breaks[0],
    breaks[-1]], shape (rows, 2); ``fn(t)`` returns (rows, len(t)) and must be smooth between
    consecutive ``breaks``. Sign changes are found on a scan and cut by regula falsi; a cut off
    the root by d moves only ~f' d^2 / 2 between the parts. One vectorised call per stage."""
    pieces, n_rows = [], len(fn(np.array([breaks[0]])))  # (row, a, b) of every piece of one sign
    for a, b in zip(breaks[:-1], breaks[1:]):
        if b <= a:
            continue
        ts = np.linspace(a, b, SIGN_SCAN)
        vs = fn(ts)
        rows, cells = np.nonzero(np.sign(vs[:, :-1]) * np.sign(vs[:, 1:]) < 0)
        roots = _regula_falsi(
            fn, rows, ts[cells], ts[cells + 1], vs[rows, cells], vs[rows, cells + 1]
        )
        for row in range(n_rows):
            cuts = np.r_[a, np.sort(roots[rows == row]), b]
            pieces += [(row, c0, c1) for c0, c1 in zip(cuts[:-1], cuts[1:])]
    out = np.zeros((n_rows, 2))
    if pieces:
        rows, a, b = (np.array(column) for column in zip(*pieces))  # rows: ints
        values = _gauss_pieces(fn, rows, a, b)
        np.add.at(out, (rows, (values < 0).astype(int)), values)
    return out


def _regula_falsi(fn, rows, lo, hi, f_lo, f_hi, steps: int = 3) -> np.ndarray:
    """Roots of the rows ``rows`` of ``fn`` bracketed by [lo, hi] (opposite signs), all refined
    together by the Illinois variant of regula falsi (the brackets are scan cells, so a few
    steps reach round-off)."""
    t = lo.copy()
    for _ in range(steps):
        if not len(t):
            break
        t = np.where(f_hi != f_lo, hi - f_hi * (hi - lo) / (f_hi - f_lo), (lo + hi) / 2)
        f_t = fn(t)[rows, np.arange(len(t))]
        keep_hi = np.sign(f_t) == np.sign(f_hi)  # the new point replaces hi; halve f_lo (Illinois)
        lo, f_lo = np.where(keep_hi, lo, hi), np.where(keep_hi, f_lo / 2, f_hi)
        hi, f_hi = t, f_t
    return t


def _gauss_nodes(a, b):
    """Nodes (pieces, panels, nodes) and weights of the composite ``PANELS`` x 10-point
    Gauss-Legendre rule on each [a[i], b[i]]."""
    edges = a[:, None] + (b - a)[:, None] * np.linspace(0, 1, PANELS + 1)[None, :]
    mid, half = (edges[:, 1:] + edges[:, :-1]) / 2, (edges[:, 1:] - edges[:, :-1]) / 2
    t = mid[:, :, None] + half[:, :, None] * GAUSS_X[None, None, :]
    return t, GAUSS_W * half[:, :, None]


def _gauss_pieces(fn, rows, a, b) -> np.ndarray:
    """Composite Gauss-Legendre integral of row ``rows[i]`` of ``fn`` on [a[i], b[i]], all
    pieces in one call of ``fn``."""
    t, weights = _gauss_nodes(a, b)
    values = fn(t.ravel())[np.repeat(rows, t[0].size), np.arange(t.size)].reshape(t.shape)
    return np.sum(values * weights, axis=(1, 2))


WORK_ELEMENTS = ("spring", "damper", "hip", "leg")


def _stance_powers(step: Step, law):
    """Power into the body of spring, damper, hip and leg (spring + damper) at times ``t``, one
    row each (W)."""
    p = step.params

    def powers(t):
        S = step.state(t).T
        leg = leg_state(S, p)  # shared by the forces and the torque law
        _, _, length, _, ldot, leg_rate = leg
        spring, damper = axial_forces(S, p, law.damper, length, ldot)
        return np.array([spring * ldot, damper * ldot, law(t, S, p, leg) * (leg_rate - S[5]),
                         (spring + damper) * ldot])

    return powers


def work_breakdown(step: Step, law) -> dict:
    """Positive, negative and net work (J per step) of spring, damper, leg and hip; the spring
    energy lost at take-off and the energy-balance residual (hip + damper + spring net)."""
    parts = split_integrals(_stance_powers(step, law), [0.0, step.t_midstance, step.t_takeoff])
    out = {name: {"positive": float(pos), "negative": float(neg), "net": float(pos + neg)}
           for name, (pos, neg) in zip(WORK_ELEMENTS, parts)}
    p = step.params
    l_to = leg_state(step.state(step.t_takeoff)[0], p)[2]
    out["spring_energy_lost_at_takeoff"] = (
        0.5 * p["leg_stiffness"] * (p["leg_rest_length"] - l_to) ** 2
    )
    out["balance_residual"] = out["hip"]["net"] + out["damper"]["net"] + out["spring"]["net"]
    return out


ENERGIES = ("kinetic_x", "kinetic_y", "kinetic_linear", "kinetic_angular", "potential",
            "total_com", "spring")


def _energies(step: Step):
    """The CoM energies of ``ENERGIES`` at times ``t``, one row each (J): one state evaluation
    serves them all."""
    p = step.params
    m, J, g = p["mass"], p["inertia"], p["gravity"]

    def energies(t):
        S = step.state(t).T
        kin_x, kin_y, kin_ang = m * S[3] ** 2 / 2, m * S[4] ** 2 / 2, J * S[5] ** 2 / 2
        pot = m * g * S[1]
        dl = np.where(t <= step.t_takeoff, p["leg_rest_length"] - leg_state(S, p)[2], 0.0)
        return np.array([kin_x, kin_y, kin_x + kin_y, kin_ang, pot,
                         kin_x + kin_y + kin_ang + pot, p["leg_stiffness"] * dl**2 / 2])

    return energies


def energy_stats(step: Step, law, samples: int = 4000) -> dict:
    """min, max, time-mean and fluctuation (max - min) over the step of each CoM energy (J)."""
    breaks = [0.0, step.t_midstance, step.t_takeoff, step.t_touchdown]
    ts = np.unique(np.r_[np.linspace(0, step.t_touchdown, samples), breaks])
    energies = _energies(step)
    values = energies(ts)
    # each phase separately (the dense solutions and the flight meet at the breaks)
    integrals = [_gauss_rows(energies, a, b) for a, b in zip(breaks[:-1], breaks[1:])]
    out = {}
    for row, name in enumerate(ENERGIES):
        v = values[row]
        mean = sum(float(phase[row]) for phase in integrals) / step.t_touchdown
        out[name] = {"min": float(v.min()), "max": float(v.max()), "mean": mean,
                     "fluctuation": float(v.max() - v.min())}
    return out


def grf_profile_metrics(t: np.ndarray, fx: np.ndarray, fy: np.ndarray, stance_time: float,
                        body_weight: float) -> dict:
    """Peaks (BW) and their phase (fraction of stance), skew and fore-aft impulses (N s) of a
    sampled stance GRF profile; peaks refined by a parabola through the three top samples."""
    def peak(values):
        k = int(np.argmax(values))
        if 0 < k < len(values) - 1:
            y0, y1, y2 = values[k - 1:k + 2]
            denom = y0 - 2 * y1 + y2
            shift = 0.5 * (y0 - y2) / denom if denom != 0 else 0.0
            shift = float(np.clip(shift, -1, 1))
            dt = t[k + 1] - t[k] if shift > 0 else t[k] - t[k - 1]
            return y1 - 0.25 * (y0 - y2) * shift, t[k] + shift * dt
        return values[k], t[k]

    fy_peak, fy_t = peak(fy)
    brake, brake_t = peak(-fx)
    prop, prop_t = peak(fx)
    phase = fy_t / stance_time
    impulse_brake = float(np.trapezoid(np.minimum(fx, 0), t))
    impulse_prop = float(np.trapezoid(np.maximum(fx, 0), t))
    peak_x = prop if prop >= brake else -brake
    return {
        "peak_vertical_grf_bw": fy_peak / body_weight,
        "peak_vertical_grf_phase": phase,
        "vertical_grf_skew": "left"
        if phase < 0.5 - 1e-3
        else "right"
        if phase > 0.5 + 1e-3
        else "symmetric",
        "peak_horizontal_grf_bw": peak_x / body_weight,
        "peak_horizontal_grf_phase": (prop_t if prop >= brake else brake_t) / stance_time,
        "peak_braking_grf_bw": -brake / body_weight,
        "peak_propulsive_grf_bw": prop / body_weight,
        "braking_impulse_Ns": impulse_brake,
        "propulsive_impulse_Ns": impulse_prop,
    }


def vp_region(radius: float, td_state, p, frame: str) -> str:
    """VPA (above the CoM), VPB (below the CoM, above the hip-foot axis at touch-down), VPBL
    (below both: the hip torque is positive early in stance), or CoM (r_VP = 0)."""
    if radius == 0:
        return "CoM"
    if radius > 0:
        return "VPA"
    e = leg_state(np.asarray(td_state), p)[3]
    w = vp_position(np.asarray(td_state), p, frame)  # foot at the origin
    below = e[0] * w[1] - e[1] * w[0] > 0  # VP on the back-lower side of the foot->hip line
    return "VPBL" if below else "VPB"


def gait_metrics(step: Step, law, frame: str, samples: int = 4000) -> dict:
    """Scalar gait metrics of a simulated step (SPEC section 5)."""
    p = step.params
    bw = p["mass"] * p["gravity"]
    l0 = p["leg_rest_length"]
    t_st = step.t_takeoff
    ts = np.unique(np.r_[np.linspace(0, t_st, samples), step.t_midstance])
    S = step.state(ts).T
    leg = leg_state(S, p)  # shared by the torque law and the GRF
    tau = law(ts, S, p, leg)
    force = grf(S, tau, p, law.damper, leg)
    trunk = cv.pitch_to_trunk_deg(S[2])
    lengths = leg[2]
    alpha_to = np.arctan2(*leg_state(S[:, -1], p)[3][::-1])
    k_tau = int(np.argmax(np.abs(tau)))
    out = {"duty_factor": t_st / step.t_touchdown, "step_length": step.step_length,
           "step_time": step.t_touchdown, "step_frequency": 1 / step.t_touchdown,
           "stance_time": t_st, "flight_time": step.t_touchdown - t_st}
    out.update(grf_profile_metrics(ts, force[0], force[1], t_st, bw))
    d_trunk = trunk[-1] - trunk[0]
    out.update(
        {
            "trunk_excursion_deg": float(trunk.max() - trunk.min()),
            "mean_pitch_rate_stance_deg_s": float(d_trunk / t_st),
            "pitch_direction_stance": "up" if d_trunk < 0 else "down",
            "trunk_angle_touchdown_deg": float(trunk[0]),
            "trunk_angle_takeoff_deg": float(trunk[-1]),
            "max_leg_compression": float((l0 - lengths.min()) / l0),
            "leg_length_takeoff": float(lengths[-1] / l0),
            "touchdown_leg_angle_deg": float(cv.alpha_to_leg_deg(p["touchdown_alpha"])),
            "takeoff_leg_angle_deg": float(cv.alpha_to_leg_deg(alpha_to)),
            "peak_hip_torque_Nm": float(tau[k_tau]),
            "peak_hip_torque_abs_Nm": float(abs(tau[k_tau])),
            "damper_force_touchdown_N": float(axial_forces(S[:, 0], p, law.damper)[1]),
            "damper_force_takeoff_N": float(axial_forces(S[:, -1], p, law.damper)[1]),
            "vp_region": vp_region(p["vp_radius"], step.td_state, p, frame),
            "takeoff_condition": step.takeoff_condition,
        }
    )
    return out


def mean_trunk_angle_deg(step: Step) -> float:
    """The trunk angle averaged over the whole step (stance and flight), deg: what a
    ``mean_trunk_angle_deg`` target holds."""
    phases = ((0.0, step.t_midstance), (step.t_midstance, step.t_takeoff),
              (step.t_takeoff, step.t_touchdown))
    mean_pitch = sum(_gauss(lambda t: step.state(t)[:, 2], a, b) for a, b in phases)
    return float(cv.pitch_to_trunk_deg(mean_pitch / step.t_touchdown))


def _target_lsq(step: Step, metrics: dict, targets: dict | None) -> dict:
    """The ``target_lsq`` term of the objectives (none without ``targets``)."""
    if not targets:
        return {}
    measured = {"duty_factor": metrics["duty_factor"],
                "touchdown_angle_deg": metrics["touchdown_leg_angle_deg"],
                "mean_trunk_angle_deg": mean_trunk_angle_deg(step),
                "peak_vertical_grf_bw": metrics["peak_vertical_grf_bw"]}
    return {"target_lsq": target_deviations(measured, targets)}


def objective_values(step: Step, law, work: dict, metrics: dict,
                     targets: dict | None = None) -> dict:
    """The registered objectives (``objectives.evaluate_all``) evaluated on the
    re-simulated step, without smoothing, so that designs can be ranked by any of them
    (``target_least_squares`` with the problem's ``targets``, by name, given)."""
    p = step.params
    mg, l0 = p["mass"] * p["gravity"], p["leg_rest_length"]
    mgL = mg * step.step_length
    def torque_squared(t):
        return law(t, step.state(t).T, p) ** 2

    # compression and decompression separately: two dense solutions meet at midstance
    torque_sq = sum(_gauss(torque_squared, a, b)
                    for a, b in ((0.0, step.t_midstance), (step.t_midstance, step.t_takeoff)))
    return evaluate_all({"work": work, "mgL": mgL, "mgl0": mg * l0,
                         "step_time": step.t_touchdown, "torque_squared": torque_sq,
                         "peak": metrics["peak_hip_torque_abs_Nm"],
                         **_target_lsq(step, metrics, targets)})


def targets_of(problem) -> dict:
    """The targets of a problem's ``target_least_squares`` term, by name (the ones given)."""
    out = {}
    for term in problem.objective:
        if term.targets is not None:
            out.update({k: v for k, v in term.targets.model_dump().items() if v is not None})
    return out


def analyze(step: Step, law, frame: str, targets: dict | None = None) -> dict:
    """``work``, ``energy``, ``cost_of_transport``, ``metrics`` and ``objectives`` of a step
    (``targets``: of the problem's ``target_least_squares``, ``targets_of``)."""
    work = work_breakdown(step, law)
    metrics = gait_metrics(step, law, frame)
    objectives = objective_values(step, law, work, metrics, targets)
    cot = {"net": objectives["hip_cot_net"], "positive": objectives["positive_hip_work"],
           "absolute": objectives["absolute_hip_work"]}
    return {"work": work, "energy": energy_stats(step, law), "cost_of_transport": cot,
            "metrics": metrics, "objectives": objectives}
