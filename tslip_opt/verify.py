"""Verification certificate (SPEC section 4): re-simulate the optimised gait with the
independent event-detecting simulator, from the optimised touch-down state, and compare."""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import conventions as cv
from .model import FOCUS_FORCE_FLOOR, PARAM_INDEX
from .simulate import (
    CorrectedVPTorque,
    ProfileTorque,
    Step,
    VPTorque,
    axial_forces,
    leg_state,
    scaled_guards,
    simulate_step,
    vp_position,
)
from .simulate import grf as sim_grf
from .transcription import state_scale

PERIODICITY_TOL = 1e-6  # max |state error| after one step, in characteristic units
PHASE_TOL_S = 1e-5  # max phase duration error, s
GUARD_TOL = 1e-9  # guards may not dip below -GUARD_TOL (scaled) on the dense stance
FOCUS_TOL = 1e-6  # exact mode: |sin| of the angle between the GRF and foot->VP
DENSE_POINTS = 400  # per stance phase


@dataclass(frozen=True, kw_only=True)
class Certificate:
    """What the re-simulation found; ``failures`` says, in physical terms, what did not hold."""

    passed: bool
    failures: tuple
    periodicity_residual: float
    state_error: tuple  # next TD - TD, per state, in characteristic units
    phase_errors_s: dict
    takeoff_condition_nlp: str | None
    takeoff_condition_simulated: str | None
    takeoff_active_simulated: tuple  # all guards at zero at the simulated take-off (ties)
    same_takeoff_guard: bool
    guard_minima: dict  # scaled guard minima on the dense stance (apex: decompression only)
    vp_focus_residual: float  # max |sin| of the GRF-to-VP angle on the dense stance (see model)
    flight_clearance_min_m: float
    simulated_phases_s: dict
    simulation_status: str

    def to_dict(self) -> dict:
        return asdict(self)


def torque_law(solution):
    """The hip-torque law the NLP used: the exact VP torque or the optimised node profile."""
    pr = solution.problem
    if pr.vp.mode == "exact":
        return VPTorque(pr.vp.frame, pr.model.damper)
    profile = (
        tuple(solution.node_times),
        tuple(np.asarray(solution.raw.iterate.U)),
        pr.model.damper,
    )
    if pr.vp.mode == "free":
        return CorrectedVPTorque(*profile, frame=pr.vp.frame)
    return ProfileTorque(*profile)


def dense_stance(step: Step, n: int = DENSE_POINTS) -> np.ndarray:
    """Dense times over the simulated stance (both phases, including the event times)."""
    return np.unique(
        np.r_[np.linspace(0, step.t_midstance, n), np.linspace(step.t_midstance, step.t_takeoff, n)]
    )


def dense_samples(step: Step, n: int = DENSE_POINTS) -> tuple:
    """(times, states (6, len), guards (3, len) or None) on ``dense_stance``: the simulator's
    scans for hidden guard crossings (``Step.scans``) when they are at these very times (the
    state at midstance the compression's, as ``Step.state`` gives it), else states evaluated
    (and no guards)."""
    ts = dense_stance(step, n)
    if len(step.scans) == 2:
        (t0, X0, G0), (t1, X1, G1) = step.scans
        if len(ts) == len(t0) + len(t1) - 1 and np.array_equal(ts, np.r_[t0, t1[1:]]):
            return ts, np.c_[X0, X1[:, 1:]], np.c_[G0, G1[:, 1:]]
    return ts, step.state(ts).T, None


def dense_checks(step: Step, vp, failures: list) -> tuple[dict, float]:
    """The guards' minima and the VP focus residual on the dense stance of ``step`` under the
    torque law it was simulated with (``step.law``, whose guards its scans hold; ``vp``: the
    problem's VP section); each failure appended to ``failures`` in physical terms."""
    p, law = step.params, step.law
    mg = p["mass"] * p["gravity"]
    ts, S, values = dense_samples(step)  # (6, n): the simulator's functions broadcast
    decomp = ts > step.t_midstance
    leg = leg_state(S, p)  # shared by the torque law and the GRF
    grfs = sim_grf(S, law(ts, S, p, leg), p, law.damper, leg).T
    # exact VP: the GRF guard without its root shared with the leg-length guard, as in the NLP
    guards = scaled_guards(ts, S, p, law, values)
    minima = {"leg_length": float(guards[0, 1:].min()), "apex": float(guards[1, decomp].min()),
              "grf": float(guards[2].min())}
    for name, value in minima.items():
        if value < -GUARD_TOL:
            failures.append(f"guard {name} goes negative in stance (min {value:.2e})")
    focus = 0.0
    if vp.mode != "free":
        w = vp_position(S, p, vp.frame).T
        cross = w[:, 0] * grfs[:, 1] - w[:, 1] * grfs[:, 0]
        sines = np.abs(cross) / (
            np.linalg.norm(w, axis=1) * (np.linalg.norm(grfs, axis=1) + FOCUS_FORCE_FLOOR * mg)
        )
        focus = float(sines.max())
        if vp.mode == "exact" and focus > FOCUS_TOL:
            failures.append(f"GRF misses the VP by sin = {focus:.2e}")
    return minima, focus


def certify(solution, next_touchdown=None) -> tuple[Certificate, Step]:
    """Re-simulate ``solution``; check periodicity (to ``next_touchdown``, default its own TD
    state; a period-2 stride reaches the other's), phases, take-off guard, guards, VP focus."""
    P = solution.params
    law = torque_law(solution)
    X0 = solution.touchdown_state
    step = simulate_step(X0, P, law)
    l0, g = P[PARAM_INDEX["leg_rest_length"]], P[PARAM_INDEX["gravity"]]
    scale = state_scale(l0, g, solution.problem.gait.speed)
    T = solution.phases
    nlp_guard = solution.raw.iterate.takeoff
    failures = []
    if not step.ok:
        failures.append(f"re-simulation failed: {step.message}")
        return Certificate(
            passed=False, failures=tuple(failures), periodicity_residual=np.inf, state_error=(),
            phase_errors_s={}, takeoff_condition_nlp=nlp_guard,
            takeoff_condition_simulated=step.takeoff_condition,
            takeoff_active_simulated=step.takeoff_active, same_takeoff_guard=False, guard_minima={},
            vp_focus_residual=np.nan, flight_clearance_min_m=np.nan, simulated_phases_s={},
            simulation_status=step.status), step
    err = (step.next_td_state - (X0 if next_touchdown is None else next_touchdown)) / scale
    residual = float(np.max(np.abs(err)))
    sim_phases = {
        "compression_s": step.t_midstance,
        "decompression_s": step.t_takeoff - step.t_midstance,
        "flight_s": step.t_touchdown - step.t_takeoff,
    }
    phase_err = {k: float(v - T[i]) for i, (k, v) in enumerate(sim_phases.items())}
    if residual > PERIODICITY_TOL:
        worst = ("x", "y", "pitch", "vx", "vy", "pitch rate")[int(np.argmax(np.abs(err)))]
        failures.append(f"not periodic: state after one step differs by {residual:.2e} "
                        f"(> {PERIODICITY_TOL:g}, worst: {worst})")
    for name, e in phase_err.items():
        if abs(e) > PHASE_TOL_S:
            failures.append(
                f"{name.removesuffix('_s')} lasts {sim_phases[name]:.6f} s in simulation, "
                f"{sim_phases[name] - e:.6f} s in the NLP"
            )
    same = step.takeoff_condition == nlp_guard or nlp_guard in step.takeoff_active
    if not same:
        failures.append(
            f"take-off by {step.takeoff_condition} in simulation, by {nlp_guard} in the NLP"
        )

    minima, focus = dense_checks(step, solution.problem.vp, failures)
    if step.flight_clearance_min < -1e-9:
        failures.append(f"foot below ground in flight ({step.flight_clearance_min:.2e} m)")
    cert = Certificate(
        passed=not failures, failures=tuple(failures), periodicity_residual=residual,
        state_error=tuple(float(e) for e in err), phase_errors_s=phase_err,
        takeoff_condition_nlp=nlp_guard, takeoff_condition_simulated=step.takeoff_condition,
        takeoff_active_simulated=step.takeoff_active, same_takeoff_guard=same,
        guard_minima=minima, vp_focus_residual=focus,
        flight_clearance_min_m=float(step.flight_clearance_min), simulated_phases_s=sim_phases,
        simulation_status=step.status)
    return cert, step



def sample_trajectory(step: Step, law, frame: str, flight_points: int = 100) -> dict:
    """Dense arrays of a simulated step (SI units, angles in the paper's degrees): time, phase
    (0 compression, 1 decompression, 2 flight), state, hip and VP positions, leg vector (foot ->
    hip; in flight the leg held at the touch-down angle), hip torque, GRF and its spring, damper
    and hip parts, leg length, and the spring, damper and hip powers into the body."""
    if not step.ok:
        return {}
    p = step.params
    stance_ts, stance_states, _ = dense_samples(step)
    flight_ts = np.linspace(step.t_takeoff, step.t_touchdown, flight_points + 1)[1:]
    ts = np.r_[stance_ts, flight_ts]
    states = np.r_[stance_states.T, step.state(flight_ts)]  # (n, 6), as Step.state gives
    phase = np.where(ts <= step.t_midstance, 0, np.where(ts <= step.t_takeoff, 1, 2))
    stance = phase < 2
    S = states.T
    state_of_leg = leg_state(S, p)  # shared by the torque law and the forces
    hip, _, length, e, ldot, leg_rate = state_of_leg
    alpha_td = p["touchdown_alpha"]
    leg = np.where(
        stance, hip, p["leg_rest_length"] * np.array([[np.cos(alpha_td)], [np.sin(alpha_td)]])
    )
    tau = np.where(stance, law(ts, S, p, state_of_leg), 0.0)
    spring, damper = (
        np.where(stance, f, 0.0) for f in axial_forces(S, p, law.damper, length, ldot)
    )
    n = np.array([-e[1], e[0]])
    hip_part = np.where(stance, tau / length * n, 0.0)
    zero = np.zeros_like(ts)
    return {
        "t": ts,
        "phase": phase,
        "state": states,
        "trunk_angle_deg": cv.pitch_to_trunk_deg(S[2]),
        "trunk_rate_deg_s": cv.pitch_rate_to_trunk_rate_deg(S[5]),
        "hip": hip.T,
        "vp": vp_position(S, p, frame).T,
        "leg": leg.T,
        "hip_torque": tau,
        "grf": (spring * e + damper * e + hip_part).T,
        "grf_spring": (spring * e).T,
        "grf_damper": (damper * e).T,
        "grf_hip": hip_part.T,
        "spring_force": spring,
        "damper_force": damper,
        "leg_length": np.where(stance, length, p["leg_rest_length"]),
        "leg_angle_deg": cv.alpha_to_leg_deg(np.arctan2(leg[1], leg[0])),
        "spring_power": np.where(stance, spring * ldot, zero),
        "damper_power": np.where(stance, damper * ldot, zero),
        "hip_power": np.where(stance, tau * (leg_rate - S[5]), zero),
    }
