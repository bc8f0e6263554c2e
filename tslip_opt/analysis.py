"""Work, energy and gait metrics of a step (SPEC section 5), from the dense re-simulated
trajectory (the certified one), with quadrature split at every sign change of each power.

Sign conventions: work is done ON the body; negative work is a negative number, so
``positive + negative = net``. Hip power is ``tau_H * (leg angular velocity - trunk pitch rate)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import conventions as cv
from .objectives import evaluate_all, target_deviations
from .simulate import Step, axial_forces, grf, leg_state, vp_position

GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(10)
PANELS = 8  # Gauss panels per monotone piece
SIGN_SCAN = 500  # samples per phase to find sign changes of a power (two roots inside one
# sample cell, a lobe narrower than ~0.2 ms, are not split: that lobe's work is O(f'' cell^3))


def split_integrals(fn, breaks) -> np.ndarray:
    """(positive part, negative part) of the integral of each row of ``fn`` over [breaks[0],
    breaks[-1]], shape (rows, 2); ``fn(t)`` returns (rows, len(t)) and must be smooth between
    consecutive ``breaks``. Sign changes are found on a scan and cut by regula falsi; a cut off
    the root by d moves only ~f' d^2 / 2 between the parts. Every stage is one vectorised call
    for all phases: the scan, each regula falsi step, the Gauss nodes of every distinct piece."""
    phases = [(a, b) for a, b in zip(breaks[:-1], breaks[1:]) if b > a]
    if not phases:
        return np.zeros((len(fn(np.array([breaks[0]]))), 2))
    ts = np.array([np.linspace(a, b, SIGN_SCAN) for a, b in phases])  # (phase, sample)
    vs = fn(ts.ravel()).reshape(-1, *ts.shape)  # (row, phase, sample)
    signs = np.sign(vs)
    rows, at, cells = np.nonzero(signs[..., :-1] * signs[..., 1:] < 0)
    roots = _regula_falsi(fn, rows, ts[at, cells], ts[at, cells + 1], vs[rows, at, cells],
                          vs[rows, at, cells + 1])
    pieces = []  # (row, a, b) of every piece of one sign, phase by phase
    for k, (a, b) in enumerate(phases):
        for row in range(len(vs)):
            cuts = np.r_[a, np.sort(roots[(rows == row) & (at == k)]), b]
            pieces += [(row, c0, c1) for c0, c1 in zip(cuts[:-1], cuts[1:])]
    return _signed_sums(fn, pieces, len(vs))


def _signed_sums(fn, pieces: list, n_rows: int) -> np.ndarray:
    """(positive, negative) sums per row of the Gauss integrals of ``pieces`` ((row, a, b)),
    ``fn`` evaluated once at the nodes of each distinct interval (rows share whole phases)."""
    intervals = list(dict.fromkeys((a, b) for _, a, b in pieces))
    index = {interval: i for i, interval in enumerate(intervals)}
    rows = np.array([row for row, _, _ in pieces])
    which = np.array([index[a, b] for _, a, b in pieces])
    t, weights = _gauss_nodes(*np.array(intervals).T)
    values = fn(t.ravel()).reshape(n_rows, *t.shape)[rows, which]
    sums = np.sum(values * weights[which], axis=(1, 2))
    out = np.zeros((n_rows, 2))
    np.add.at(out, (rows, (sums < 0).astype(int)), sums)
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


#: a net trunk rotation over the stance below this (deg) is no pitching: rounding (~1e-13 deg
#: when the VP is at the CoM) must not flip the direction between "up" and "down"
LEVEL_TRUNK_DEG = 1e-9


def pitch_direction(d_trunk_deg: float) -> str:
    """The net pitching in stance from the trunk angle's change (deg; the trunk angle falls as
    the trunk pitches up): "up", "down", or "none" within ``LEVEL_TRUNK_DEG``."""
    if abs(d_trunk_deg) <= LEVEL_TRUNK_DEG:
        return "none"
    return "up" if d_trunk_deg < 0 else "down"


ENERGY_SAMPLES = 4000  # even samples over a step for the energies' extremes
ENERGIES = ("kinetic_x", "kinetic_y", "kinetic_linear", "kinetic_angular", "potential",
            "total_com", "spring")


def even_grid(end: float, samples: int, points) -> np.ndarray:
    """``samples`` even times on [0, ``end``] with ``points`` added, sorted, each once (as
    ``np.unique`` of both, without sorting the whole grid again)."""
    grid, points = np.linspace(0, end, samples), np.unique(points)
    at = np.searchsorted(grid, points)
    new = (at == len(grid)) | (grid[np.minimum(at, len(grid) - 1)] != points)
    return np.insert(grid, at[new], points[new])


@dataclass(frozen=True)
class StepSamples:
    """A step's states (and leg states) on an even grid over the whole step with the phase
    breaks, then at the composite Gauss nodes of each phase (compression, decompression,
    flight), from one evaluation: the energies' extremes and means, the torque and the pitch
    integrals share it (``step_samples``)."""

    t: np.ndarray  # (n,) the grid, then the nodes phase by phase
    S: np.ndarray  # (6, n) states
    leg: tuple  # ``leg_state`` at every sample
    n_grid: int  # the grid's samples (the rest are nodes)
    weights: np.ndarray  # (phases, nodes a phase) Gauss weights

    def at(self, part: slice) -> tuple:
        """(t, S, leg) of the samples ``part``."""
        return self.t[part], self.S[:, part], tuple(x[..., part] for x in self.leg)

    def nodes(self, phases: slice = slice(None)) -> slice:
        """The samples of the Gauss nodes of ``phases`` (consecutive phases)."""
        first, last, _ = phases.indices(len(self.weights))
        size = self.weights.shape[1]
        return slice(self.n_grid + first * size, self.n_grid + last * size)

    def phase_integrals(self, values: np.ndarray, phases: slice = slice(None)) -> list:
        """The Gauss integral over each of ``phases`` of every row of ``values`` (rows, nodes
        of those phases), as (rows,) arrays."""
        rows = values.reshape(len(values), -1, self.weights.shape[1])
        return [np.ascontiguousarray(rows[:, k]) @ w for k, w in enumerate(self.weights[phases])]


def step_samples(step: Step, samples: int) -> StepSamples:
    """``StepSamples`` of ``step`` with ``samples`` even grid samples."""
    breaks = np.array([0.0, step.t_midstance, step.t_takeoff, step.t_touchdown])
    grid = even_grid(step.t_touchdown, samples, breaks)
    nodes, weights = _gauss_nodes(breaks[:-1], breaks[1:])
    t = np.r_[grid, nodes.ravel()]
    S = step.state(t).T
    return StepSamples(t, S, leg_state(S, step.params), len(grid),
                       weights.reshape(len(nodes), -1))


def _energies(step: Step, t: np.ndarray, S: np.ndarray, length: np.ndarray) -> np.ndarray:
    """The CoM energies of ``ENERGIES`` at times ``t`` (states ``S``, leg lengths
    ``length``), one row each (J)."""
    p = step.params
    m, J, g = p["mass"], p["inertia"], p["gravity"]
    kin_x, kin_y, kin_ang = m * S[3] ** 2 / 2, m * S[4] ** 2 / 2, J * S[5] ** 2 / 2
    pot = m * g * S[1]
    dl = np.where(t <= step.t_takeoff, p["leg_rest_length"] - length, 0.0)
    return np.array([kin_x, kin_y, kin_x + kin_y, kin_ang, pot,
                     kin_x + kin_y + kin_ang + pot, p["leg_stiffness"] * dl**2 / 2])


def energy_stats(step: Step, law, samples: int = ENERGY_SAMPLES) -> dict:
    """min, max, time-mean and fluctuation (max - min) over the step of each CoM energy (J)."""
    return _energy_stats(step, step_samples(step, samples))


def _energy_stats(step: Step, sampled: StepSamples) -> dict:
    """``energy_stats`` from ``sampled``: extremes on its grid, means from its nodes (each
    phase separately: the dense solutions and the flight meet at the breaks)."""
    values = _energies(step, sampled.t, sampled.S, sampled.leg[2])
    integrals = sampled.phase_integrals(values[:, sampled.n_grid:])
    lows, highs = values[:, :sampled.n_grid].min(axis=1), values[:, :sampled.n_grid].max(axis=1)
    out = {}
    for row, name in enumerate(ENERGIES):
        mean = sum(float(phase[row]) for phase in integrals) / step.t_touchdown
        out[name] = {"min": float(lows[row]), "max": float(highs[row]), "mean": mean,
                     "fluctuation": float(highs[row] - lows[row])}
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
    ts = even_grid(t_st, samples, [step.t_midstance])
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
            "pitch_direction_stance": pitch_direction(d_trunk),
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


def mean_trunk_angle_deg(step: Step, sampled: StepSamples | None = None) -> float:
    """The trunk angle averaged over the whole step (stance and flight), deg: what a
    ``mean_trunk_angle_deg`` target holds (``sampled``: ``step_samples`` of the step, if
    already evaluated)."""
    sampled = sampled or step_samples(step, 2)
    # strided rows, as the state's column was: a contiguous copy rounds the sums differently
    pitch = sampled.S[2, sampled.nodes()].reshape(len(sampled.weights), -1)
    mean_pitch = sum(float((row[None] @ w)[0]) for row, w in zip(pitch, sampled.weights))
    return float(cv.pitch_to_trunk_deg(mean_pitch / step.t_touchdown))


def _target_lsq(step: Step, metrics: dict, targets: dict | None, sampled: StepSamples) -> dict:
    """The ``target_lsq`` term of the objectives (none without ``targets``)."""
    if not targets:
        return {}
    measured = {"duty_factor": metrics["duty_factor"],
                "touchdown_angle_deg": metrics["touchdown_leg_angle_deg"],
                "mean_trunk_angle_deg": mean_trunk_angle_deg(step, sampled),
                "peak_vertical_grf_bw": metrics["peak_vertical_grf_bw"]}
    return {"target_lsq": target_deviations(measured, targets)}


def objective_values(step: Step, law, work: dict, metrics: dict, targets: dict | None = None,
                     sampled: StepSamples | None = None) -> dict:
    """The registered objectives (``objectives.evaluate_all``) evaluated on the
    re-simulated step, without smoothing, so that designs can be ranked by any of them
    (``target_least_squares`` with the problem's ``targets``, by name, given; ``sampled``:
    ``step_samples`` of the step, if already evaluated)."""
    sampled = sampled or step_samples(step, 2)
    p = step.params
    mg, l0 = p["mass"] * p["gravity"], p["leg_rest_length"]
    stance = slice(0, 2)  # compression and decompression separately: two dense solutions
    t, S, leg = sampled.at(sampled.nodes(stance))
    tau = law(t, S, p, leg)
    torque_sq = sum(float(phase[0]) for phase in sampled.phase_integrals(tau[None] ** 2, stance))
    return evaluate_all({"work": work, "mgL": mg * step.step_length, "mgl0": mg * l0,
                         "step_time": step.t_touchdown, "torque_squared": torque_sq,
                         "peak": metrics["peak_hip_torque_abs_Nm"],
                         **_target_lsq(step, metrics, targets, sampled)})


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
    sampled = step_samples(step, ENERGY_SAMPLES)  # shared by the energies and the objectives
    work = work_breakdown(step, law)
    metrics = gait_metrics(step, law, frame)
    objectives = objective_values(step, law, work, metrics, targets, sampled)
    cot = {"net": objectives["hip_cot_net"], "positive": objectives["positive_hip_work"],
           "absolute": objectives["absolute_hip_work"]}
    return {"work": work, "energy": _energy_stats(step, sampled), "cost_of_transport": cot,
            "metrics": metrics, "objectives": objectives}
