"""Work, energy and gait metrics of a step (SPEC section 5), from the dense re-simulated
trajectory (the certified one), with quadrature split at every sign change of each power.

Sign conventions: work is done ON the body; negative work is a negative number, so
``positive + negative = net``. Hip power is ``tau_H * (leg angular velocity - trunk pitch rate)``.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from . import conventions as cv
from .simulate import Step, axial_forces, grf, leg_state, vp_position

GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(10)
PANELS = 8  # Gauss panels per monotone piece
SIGN_SCAN = 2000  # samples per phase to find sign changes of a power


def _gauss(fn, a: float, b: float) -> float:
    """Composite 10-point Gauss-Legendre integral of a smooth ``fn`` on [a, b]."""
    if b <= a:
        return 0.0
    edges = np.linspace(a, b, PANELS + 1)
    mid, half = (edges[1:] + edges[:-1]) / 2, (edges[1:] - edges[:-1]) / 2
    t = (mid[:, None] + half[:, None] * GAUSS_X[None, :]).ravel()
    return float(np.sum(fn(t).reshape(PANELS, -1) * GAUSS_W[None, :] * half[:, None]))


def split_integral(fn, breaks) -> tuple[float, float]:
    """(positive part, negative part) of the integral of ``fn`` over [breaks[0], breaks[-1]];
    ``fn`` must be smooth between consecutive ``breaks``, and its roots are located first."""
    pos = neg = 0.0
    for a, b in zip(breaks[:-1], breaks[1:]):
        if b <= a:
            continue
        ts = np.linspace(a, b, SIGN_SCAN)
        vs = fn(ts)
        cuts = [a]
        for k in np.nonzero(np.sign(vs[:-1]) * np.sign(vs[1:]) < 0)[0]:
            cuts.append(brentq(lambda t: float(fn(np.array([t]))[0]), ts[k], ts[k + 1], xtol=1e-15))
        cuts.append(b)
        for c0, c1 in zip(cuts[:-1], cuts[1:]):
            value = _gauss(fn, c0, c1)
            if value >= 0:
                pos += value
            else:
                neg += value
    return pos, neg


def _cached_states(step: Step):
    """``step.state`` remembering its last results: the energies and powers are integrated one
    by one on the same time grids, so each grid's states are computed once."""
    memo = {}

    def state(t):
        key = t.tobytes()
        if key not in memo:
            if len(memo) > 256:
                memo.clear()
            memo[key] = step.state(t)
        return memo[key]

    return state


def _stance_powers(step: Step, law):
    """Functions of time (arrays) for spring, damper and hip power into the body (W)."""
    p, state = step.params, _cached_states(step)

    def parts(t):
        S = state(t).T
        spring, damper = axial_forces(S, p, law.damper)
        _, _, _, _, ldot, leg_rate = leg_state(S, p)
        return spring * ldot, damper * ldot, law(t, S, p) * (leg_rate - S[5])

    return [lambda t, i=i: parts(t)[i] for i in range(3)]


def work_breakdown(step: Step, law) -> dict:
    """Positive, negative and net work (J per step) of spring, damper, leg and hip; the spring
    energy lost at take-off and the energy-balance residual (hip + damper + spring net)."""
    breaks = [0.0, step.t_midstance, step.t_takeoff]
    spring_p, damper_p, hip_p = _stance_powers(step, law)
    out = {}
    for name, fn in (("spring", spring_p), ("damper", damper_p), ("hip", hip_p),
                     ("leg", lambda t: spring_p(t) + damper_p(t))):
        pos, neg = split_integral(fn, breaks)
        out[name] = {"positive": pos, "negative": neg, "net": pos + neg}
    p = step.params
    l_to = leg_state(step.state(step.t_takeoff)[0], p)[2]
    out["spring_energy_lost_at_takeoff"] = 0.5 * p["leg_stiffness"] * (p["leg_rest_length"] - l_to) ** 2
    out["balance_residual"] = out["hip"]["net"] + out["damper"]["net"] + out["spring"]["net"]
    return out


def _energy_functions(step: Step, law):
    p, state = step.params, _cached_states(step)
    m, J, g = p["mass"], p["inertia"], p["gravity"]

    def kin_x(t):
        return m * state(t)[:, 3] ** 2 / 2

    def kin_y(t):
        return m * state(t)[:, 4] ** 2 / 2

    def kin_ang(t):
        return J * state(t)[:, 5] ** 2 / 2

    def pot(t):
        return m * g * state(t)[:, 1]

    def spring(t):
        S = state(t).T
        dl = np.where(t <= step.t_takeoff, p["leg_rest_length"] - leg_state(S, p)[2], 0.0)
        return p["leg_stiffness"] * dl**2 / 2

    return {"kinetic_x": kin_x, "kinetic_y": kin_y,
            "kinetic_linear": lambda t: kin_x(t) + kin_y(t), "kinetic_angular": kin_ang,
            "potential": pot, "total_com": lambda t: kin_x(t) + kin_y(t) + kin_ang(t) + pot(t),
            "spring": spring}


def energy_stats(step: Step, law, samples: int = 4000) -> dict:
    """min, max, time-mean and fluctuation (max - min) over the step of each CoM energy (J)."""
    breaks = [0.0, step.t_midstance, step.t_takeoff, step.t_touchdown]
    ts = np.unique(np.r_[np.linspace(0, step.t_touchdown, samples), breaks])
    out = {}
    for name, fn in _energy_functions(step, law).items():
        v = fn(ts)
        mean = sum(_gauss(fn, a, b) for a, b in zip(breaks[:-1], breaks[1:])) / step.t_touchdown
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
    return {"peak_vertical_grf_bw": fy_peak / body_weight, "peak_vertical_grf_phase": phase,
            "vertical_grf_skew": "left" if phase < 0.5 - 1e-3 else "right" if phase > 0.5 + 1e-3 else "symmetric",
            "peak_horizontal_grf_bw": peak_x / body_weight,
            "peak_horizontal_grf_phase": (prop_t if prop >= brake else brake_t) / stance_time,
            "peak_braking_grf_bw": -brake / body_weight, "peak_propulsive_grf_bw": prop / body_weight,
            "braking_impulse_Ns": impulse_brake, "propulsive_impulse_Ns": impulse_prop}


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
    tau = law(ts, S, p)
    force = grf(S, tau, p, law.damper)
    trunk = cv.pitch_to_trunk_deg(S[2])
    lengths = leg_state(S, p)[2]
    alpha_to = np.arctan2(*leg_state(S[:, -1], p)[3][::-1])
    k_tau = int(np.argmax(np.abs(tau)))
    out = {"duty_factor": t_st / step.t_touchdown, "step_length": step.step_length,
           "step_time": step.t_touchdown, "step_frequency": 1 / step.t_touchdown,
           "stance_time": t_st, "flight_time": step.t_touchdown - t_st}
    out.update(grf_profile_metrics(ts, force[0], force[1], t_st, bw))
    d_trunk = trunk[-1] - trunk[0]
    out.update({"trunk_excursion_deg": float(trunk.max() - trunk.min()),
                "mean_pitch_rate_stance_deg_s": float(d_trunk / t_st),
                "pitch_direction_stance": "up" if d_trunk < 0 else "down",
                "trunk_angle_touchdown_deg": float(trunk[0]), "trunk_angle_takeoff_deg": float(trunk[-1]),
                "max_leg_compression": float((l0 - lengths.min()) / l0),
                "leg_length_takeoff": float(lengths[-1] / l0),
                "touchdown_leg_angle_deg": float(cv.alpha_to_leg_deg(p["touchdown_alpha"])),
                "takeoff_leg_angle_deg": float(cv.alpha_to_leg_deg(alpha_to)),
                "peak_hip_torque_Nm": float(tau[k_tau]), "peak_hip_torque_abs_Nm": float(abs(tau[k_tau])),
                "damper_force_touchdown_N": float(axial_forces(S[:, 0], p, law.damper)[1]),
                "damper_force_takeoff_N": float(axial_forces(S[:, -1], p, law.damper)[1]),
                "vp_region": vp_region(p["vp_radius"], step.td_state, p, frame),
                "takeoff_condition": step.takeoff_condition})
    return out


def objective_values(step: Step, law, work: dict, metrics: dict) -> dict:
    """The registered objectives (see ``transcription.OBJECTIVE_REGISTRY``) evaluated on the
    re-simulated step, without smoothing, so that designs can be ranked by any of them."""
    p = step.params
    mg, l0 = p["mass"] * p["gravity"], p["leg_rest_length"]
    mgL = mg * step.step_length
    def torque_squared(t):
        return law(t, step.state(t).T, p) ** 2

    # compression and decompression separately: two dense solutions meet at midstance
    torque_sq = sum(_gauss(torque_squared, a, b)
                    for a, b in ((0.0, step.t_midstance), (step.t_midstance, step.t_takeoff)))
    hip = work["hip"]
    return {"positive_hip_work": hip["positive"] / mgL,
            "absolute_hip_work": (hip["positive"] - hip["negative"]) / mgL,
            "hip_cot_net": hip["net"] / mgL,
            "hip_torque_squared": torque_sq / ((mg * l0) ** 2 * step.t_touchdown),
            "damper_work": -work["damper"]["net"] / mgL,
            "absolute_leg_work": (work["leg"]["positive"] - work["leg"]["negative"]) / mgL,
            "peak_hip_torque": metrics["peak_hip_torque_abs_Nm"] / (mg * l0)}


def analyze(step: Step, law, frame: str) -> dict:
    """``work``, ``energy``, ``cost_of_transport``, ``metrics`` and ``objectives`` of a step."""
    work = work_breakdown(step, law)
    metrics = gait_metrics(step, law, frame)
    objectives = objective_values(step, law, work, metrics)
    cot = {"net": objectives["hip_cot_net"], "positive": objectives["positive_hip_work"],
           "absolute": objectives["absolute_hip_work"]}
    return {"work": work, "energy": energy_stats(step, law), "cost_of_transport": cot,
            "metrics": metrics, "objectives": objectives}
