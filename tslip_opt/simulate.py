"""Reference simulator: one TSLIP step with DOP853 and event detection (SPEC sections 1-2).

Written independently of the CasADi model (its own formulas, not model.py's) so that it can
certify NLP solutions. One step is TD -> midstance -> take-off -> TD; the foot is at the origin
during stance and the next touch-down state is returned in the next foot's frame (x relative to
the new foot). Take-off is the first instant one of the guards ``l0 - l``, ``vy`` (after
midstance) and ``GRF_y`` reaches zero; events are located as ``solve_ivp`` locates them and
double roots hidden inside one integrator step are caught by a dense-output scan with root
refinement. The formulas take floats (one state), numpy arrays (many states) or CasADi symbols
(traced into the integrator's step: ``stance_phase``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .model import GUARD_NAMES, PARAM_NAMES
from .stepper import BLOCK_MIN_TIMES, DenseOutput, Phase, Stepper

RTOL, ATOL = 1e-11, 1e-12
SCAN_POINTS = 400  # dense-output samples per stance phase for hidden guard crossings
TIE_TOL = 1e-7  # scaled guard values this close to zero at take-off count as active


def _params(P) -> dict:
    return dict(zip(PARAM_NAMES, np.asarray(P, dtype=float)))


def _lib(x):
    """``math`` for one state (plain floats: fast inside the ODE solver), casadi for one state of
    symbols (traced into the integrator's step: ``stepper``), numpy for arrays of states."""
    return math if isinstance(x, float) else ca if isinstance(x, ca.SX) else np


def _pair(a, b):
    """A 2-D vector: a tuple for one state (floats or symbols), an array (2, n) for arrays of
    states."""
    return (a, b) if isinstance(a, float | ca.SX) else np.array([a, b])


def _cross(a, b):
    """2-D cross product; vectors along the first axis, so arrays of states broadcast."""
    return a[0] * b[1] - a[1] * b[0]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def leg_state(X, p):
    """Hip position and velocity, leg length, unit leg vector, length rate, leg angular rate."""
    x, y, phi, vx, vy, om = X
    m, r = _lib(phi), p["hip_to_com"]
    c, s = m.cos(phi), m.sin(phi)
    hip = _pair(x - r * c, y - r * s)
    hip_vel = _pair(vx + r * s * om, vy - r * c * om)
    length = m.hypot(hip[0], hip[1])
    e = _pair(hip[0] / length, hip[1] / length)
    return hip, hip_vel, length, e, _dot(e, hip_vel), _cross(e, hip_vel) / length


def axial_forces(X, p, damper, length=None, ldot=None):
    """(spring, damper) force along the leg in N (``length``, ``ldot``: if already known)."""
    if length is None:
        _, _, length, _, ldot, _ = leg_state(X, p)
    dl = p["leg_rest_length"] - length
    spring = p["leg_stiffness"] * dl
    damp = -p["damping"] * (dl * ldot if damper == "bilinear" else ldot)
    return spring, damp


def vp_position(X, p, frame):
    """Virtual point in the stance frame (m)."""
    beta = p["vp_beta"] + (X[2] - p["pitch_nominal"] if frame == "body" else 0.0)
    m = _lib(beta)
    return _pair(X[0] + p["vp_radius"] * m.cos(beta), X[1] + p["vp_radius"] * m.sin(beta))


@dataclass(frozen=True)
class VPTorque:
    """Hip torque that focuses the GRF on the virtual point (exact VP mode)."""

    frame: str
    damper: str = "bilinear"

    def __call__(self, t, X, p, leg=None):
        """The torque at ``X`` (``leg``: ``leg_state(X, p)`` if already computed)."""
        _, _, length, e, ldot, _ = leg or leg_state(X, p)
        w = vp_position(X, p, self.frame)
        spring, damp = axial_forces(X, p, self.damper, length, ldot)
        # tangential force tau/l along n must cancel the moment of the axial force about the VP
        return -length * (spring + damp) * _cross(w, e) / _dot(w, e)

    def grf_guard(self, X, p, leg=None):
        """GRF_y without its simple root at l = l0 (GRF = F_a w / (w.e) for a focused GRF)."""
        _, _, length, e, ldot, _ = leg or leg_state(X, p)
        w = vp_position(X, p, self.frame)
        if self.damper == "bilinear":
            factor = p["leg_stiffness"] - p["damping"] * ldot
        else:
            factor = sum(axial_forces(X, p, self.damper, length, ldot))
        return factor * w[1] / _dot(w, e)


@dataclass(frozen=True)
class ProfileTorque:
    """A given hip torque profile: piecewise linear in the time since touch-down (s -> N m)."""

    times: tuple
    values: tuple
    damper: str = "bilinear"

    def __call__(self, t, X, p, leg=None):
        return np.interp(t, self.times, self.values)


@dataclass(frozen=True)
class CorrectedVPTorque(ProfileTorque):
    """The VP torque plus a piecewise-linear correction in the time since touch-down (the
    ``free`` mode's torque: the VP torque at zero correction)."""

    frame: str = "body"

    def __call__(self, t, X, p, leg=None):
        return VPTorque(self.frame, self.damper)(t, X, p, leg) + np.interp(
            t, self.times, self.values
        )


def zero_torque(damper="bilinear") -> ProfileTorque:
    """A passive hip (no torque)."""
    return ProfileTorque((0.0, 1.0), (0.0, 0.0), damper)


def grf(X, tau, p, damper, leg=None):
    """Ground reaction force (N) from the leg axial force and hip torque (``leg``: as for
    ``VPTorque``)."""
    _, _, length, e, ldot, _ = leg or leg_state(X, p)
    axial = sum(axial_forces(X, p, damper, length, ldot))
    tangential = tau / length
    return _pair(axial * e[0] - tangential * e[1], axial * e[1] + tangential * e[0])


def stance_derivative(t, X, p, law) -> list:
    """State derivative in stance for a torque law ``law(t, X, p)`` at one state (a list of
    floats or of symbols), as a list."""
    leg = leg_state(X, p)  # shared by the torque law and the GRF
    tau = law(t, X, p, leg)
    force = grf(X, float(tau) if isinstance(tau, np.floating) else tau, p, law.damper, leg)
    moment = _cross(force, X)  # (-r) x F, r = foot -> CoM
    return [
        X[3],
        X[4],
        X[5],
        force[0] / p["mass"],
        force[1] / p["mass"] - p["gravity"],
        moment / p["inertia"],
    ]


def stance_rhs(t, X, p, law):
    """State derivative in stance for a torque law ``law(t, X, p)`` (an array, as solve_ivp
    asks)."""
    return np.array(stance_derivative(t, X.tolist(), p, law))  # plain floats beat numpy scalars


def guard_list(t, X, p, law) -> list:
    """(l0 - l, vy, GRF guard) at one state (a list of floats or of symbols) or at states
    (6, n) and times (n)."""
    leg = leg_state(X, p)
    if isinstance(law, ProfileTorque):
        g3 = grf(X, law(t, X, p, leg), p, law.damper, leg)[1]
    else:
        g3 = law.grf_guard(X, p, leg)
    return [p["leg_rest_length"] - leg[2], X[4], g3]


def _guard_values(t, X, p, law):
    """(l0 - l, vy, GRF guard) at one state, or (3, n) at states (6, n) and times (n)."""
    return np.array(guard_list(t, X.tolist() if X.ndim == 1 else X, p, law))


def guard_scales(p, law) -> np.ndarray:
    """The take-off guards' characteristic sizes (m, m/s, and N/m for the exact VP's GRF factor
    or N for GRF_y), as the NLP scales them."""
    l0, g = p["leg_rest_length"], p["gravity"]
    grf_scale = p["leg_stiffness"] if isinstance(law, VPTorque) else p["mass"] * g
    return np.array([l0, np.sqrt(g * l0), grf_scale])


def scaled_guards(t, X, p, law, values=None):
    """The take-off guards divided by ``guard_scales`` (``values``: the guards, if already
    evaluated at (t, X))."""
    scales = guard_scales(p, law)
    values = _guard_values(t, X, p, law) if values is None else values
    return values / (scales if values.ndim == 1 else scales[:, None])


def flight_state(X, t, p):
    """Ballistic flight: CoM parabola and constant pitch rate (analytic)."""
    x, y, phi, vx, vy, om = X
    g = p["gravity"]
    return np.array(
        np.broadcast_arrays(x + vx * t, y + vy * t - g * t**2 / 2, phi + om * t, vx, vy - g * t, om)
    )


@dataclass
class Step:
    """One simulated step; times in s since touch-down; ``status`` says how it ended."""

    status: str  # "ok" or a failure word
    message: str
    td_state: np.ndarray
    params: dict
    law: Callable
    t_midstance: float = np.nan
    t_takeoff: float = np.nan
    t_touchdown: float = np.nan
    takeoff_condition: str | None = None
    takeoff_active: tuple = ()  # every guard that is zero at take-off (ties: several at once)
    next_td_state: np.ndarray | None = None  # in the next foot's frame
    step_length: float = np.nan
    flight_clearance_min: float = np.nan  # lowest foot height strictly inside flight (m)
    segments: list = field(default_factory=list)  # dense stance solutions (DenseOutput)
    # each stance phase's scan for hidden guard crossings: (times, states (6, n), guards (3, n))
    scans: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def _phases(self, t) -> tuple:
        """Which of the times ``t`` are in compression, decompression and flight: slices for
        many times in order (a grid), else masks."""
        if (
            len(t) > BLOCK_MIN_TIMES
            and self.t_midstance <= self.t_takeoff
            and (t[1:] >= t[:-1]).all()
        ):
            ends = t.searchsorted([self.t_midstance, self.t_takeoff], side="right")
            return slice(0, ends[0]), slice(ends[0], ends[1]), slice(ends[1], None)
        return (
            t <= self.t_midstance,
            (t > self.t_midstance) & (t <= self.t_takeoff),
            t > self.t_takeoff,
        )

    def state(self, t):
        """States (len(t), 6) at times ``t`` over the step: dense stance, analytic flight."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((len(t), 6))
        comp, dec, fl = self._phases(t)
        for k, part in enumerate((comp, dec)):
            times = t[part]
            if len(times):
                out[part] = self.segments[k](times).T
        times = t[fl]
        if len(times):
            X_to = self.segments[1](self.t_takeoff)
            out[fl] = flight_state(X_to[:, None], times - self.t_takeoff, self.params).T
        return out


def guard_scan(sol, t0, t1, guard_fn) -> tuple:
    """(times, states (6, n), guards (3, n)) at ``SCAN_POINTS`` even times on [t0, t1] of the
    dense solution ``sol``, all samples at once."""
    ts = np.linspace(t0, t1, SCAN_POINTS)
    states = sol(ts)
    return ts, states, guard_fn(ts, states)


def _first_hidden_crossing(sol, t0, t1, guard_fn, active, scan=None):
    """First root in (t0, t1) of any guard in ``active`` that the event finder stepped over
    (``scan``: ``guard_scan`` of the interval, if already made)."""
    ts, _, values = scan or guard_scan(sol, t0, t1, guard_fn)
    values = values.T  # (SCAN_POINTS, 3)
    best = None
    for j in active:
        neg = np.nonzero(values[1:-1, j] < 0)[0]
        if neg.size:
            k = neg[0] + 1
            fn = lambda t, j=j: guard_fn(t, sol(t))[j]  # noqa: E731
            if values[k - 1, j] > 0:
                root = brentq(fn, ts[k - 1], ts[k], xtol=1e-14)
            else:  # already non-positive at the previous sample (the phase start): cross there
                root = ts[k - 1]
            if best is None or root < best[0]:
                best = (root, j)
    return best


# the terminal events of the two stance phases, (guard index, direction) each, in solve_ivp's order
COMPRESSION_EVENTS = ((1, 1), (0, -1), (2, -1))  # midstance (vy rises through 0), early take-off
DECOMPRESSION_EVENTS = ((0, -1), (1, -1), (2, -1))  # take-off


@functools.cache
def _vp_stepper(law: VPTorque) -> Stepper:
    """The DOP853 step of the stance dynamics under the exact VP torque ``law``, traced into
    CasADi functions (``stepper.Stepper``; built once per VP frame and damper law, ~30 ms)."""

    def params(P):
        return dict(zip(PARAM_NAMES, P))

    return Stepper.trace(
        lambda t, X, P: stance_derivative(t, X, params(P), law),
        lambda t, X, P: guard_list(t, X, params(P), law),
        6,
        len(PARAM_NAMES),
        RTOL,
        ATOL,
    )


def _solve_ivp_phase(t0, X0, t_max, p, law, events) -> Phase:
    """A stance phase with scipy's ``solve_ivp`` (DOP853, the python right-hand side)."""
    last = [None, None, None]  # (t, X, guards there): solve_ivp asks every event at the same state

    def event(j, direction):
        def fn(t, X):
            if X is not last[1] or t != last[0]:
                last[:] = t, X, _guard_values(t, X, p, law)
            return last[2][j]

        fn.terminal, fn.direction = True, direction
        return fn

    out = solve_ivp(
        lambda t, X: stance_rhs(t, X, p, law),
        (t0, t0 + t_max),
        X0,
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        dense_output=True,
        events=[event(j, d) for j, d in events],
    )
    fired = [k for k in range(len(events)) if out.t_events[k].size]
    hit = (float(out.t_events[fired[0]][0]), fired[0]) if out.status == 1 else None
    return Phase(DenseOutput.of(out.sol), hit)


def stance_phase(t0, X0, t_max, P, law, events) -> Phase:
    """One stance phase from (t0 s, ``X0``) until the first of ``events`` fires (at most
    ``t_max`` s). The exact VP torque (the sweeps', continuation's and atlas' law) runs on the
    traced DOP853 step (``stepper``: the same method, steps and events as scipy's, several
    times faster); a torque profile in time (``ProfileTorque``, ``CorrectedVPTorque``:
    ``np.interp`` of the node values) runs on scipy's ``solve_ivp``."""
    if isinstance(law, VPTorque):
        return _vp_stepper(law).integrate(t0, X0, t0 + t_max, P, events)
    return _solve_ivp_phase(t0, X0, t_max, _params(P), law, events)


def simulate_step(td_state, P, law, t_max: float = 2.0, touchdown: bool = True) -> Step:
    """Simulate one step from the touch-down state ``td_state`` (foot at the origin); with
    ``touchdown`` False it ends at take-off (a closed loop chooses the next touch-down angle in
    flight: ``control``)."""
    p = _params(P)
    X0 = np.asarray(td_state, dtype=float)
    step = Step("ok", "", X0, p, law)

    def guards(t, X):
        return _guard_values(t, X, p, law)

    comp = stance_phase(0.0, X0, t_max, P, law, COMPRESSION_EVENTS)
    comp_sol = comp.sol
    step.segments.append(comp_sol)
    if comp.event is None:
        return _fail(step, "no_midstance", "stance never reached midstance (vy = 0)")
    t_ms, k = comp.event
    if k != 0:
        return _fail(
            step,
            "early_takeoff",
            f"a take-off guard reached zero before midstance at t = {t_ms:.6f} s",
        )
    step.scans.append(guard_scan(comp_sol, 0.0, t_ms, guards))
    hidden = _first_hidden_crossing(comp_sol, 0.0, t_ms, guards, (0, 2), step.scans[-1])
    if hidden is not None:
        return _fail(
            step,
            "early_takeoff",
            f"guard {GUARD_NAMES[hidden[1]]} crossed zero before midstance at {hidden[0]:.6f} s",
        )
    step.t_midstance = t_ms
    X_ms = comp_sol(t_ms)

    dec = stance_phase(t_ms, X_ms, t_max, P, law, DECOMPRESSION_EVENTS)
    dec_sol = dec.sol
    step.segments.append(dec_sol)
    if dec.event is None:
        return _fail(step, "no_takeoff", "no take-off guard reached zero in decompression")
    t_to, j_to = dec.event[0], DECOMPRESSION_EVENTS[dec.event[1]][0]
    step.scans.append(guard_scan(dec_sol, t_ms, t_to, guards))
    hidden = _first_hidden_crossing(dec_sol, t_ms, t_to, guards, (0, 1, 2), step.scans[-1])
    if hidden is not None and hidden[0] < t_to:
        t_to, j_to = hidden
    step.t_takeoff, step.takeoff_condition = t_to, GUARD_NAMES[j_to]
    X_to = dec_sol(t_to)
    # guards that vanish together (e.g. GRF_y and l0 - l when the hip torque ends at zero)
    # are reported as a tie; which one the root finder met first is then meaningless
    g_to = scaled_guards(t_to, X_to, p, law)
    step.takeoff_active = tuple(GUARD_NAMES[j] for j in range(3) if abs(g_to[j]) <= TIE_TOL)
    return _flight(step, X_to, p) if touchdown else step


def _flight_foot_height(X, p):
    """The height of the foot with the leg held at the touch-down angle (m) in the ballistic
    flight from ``X`` (``flight_state``'s height and pitch), as a function of the time since
    ``X`` (a float, as a root finder's steps ask it, or an array)."""
    y, pitch, vy, pitch_rate = X[1], X[2], X[4], X[5]
    g, r = p["gravity"], p["hip_to_com"]
    offset = p["leg_rest_length"] * np.sin(p["touchdown_alpha"])
    return lambda t: y + vy * t - g * t**2 / 2 - r * np.sin(pitch + pitch_rate * t) - offset


def flight_to_touchdown(X, p, alpha=None):
    """The first touch-down after the flight state ``X`` with the leg held at ``alpha`` (default:
    the parameters' touch-down angle): (flight time s, touch-down state in the new foot's frame,
    foot x in ``X``'s frame m, lowest foot height strictly inside the flight m), or a message
    saying why there is none."""
    alpha = p["touchdown_alpha"] if alpha is None else alpha
    p = {**p, "touchdown_alpha": alpha}
    h = _flight_foot_height(X, p)
    g = p["gravity"]
    # upper bound: the CoM term alone (hip term bounded by r_HC) is below the ground offset
    c = X[1] + p["hip_to_com"] - p["leg_rest_length"] * np.sin(alpha)
    disc = X[4] ** 2 + 2 * g * c
    if disc < 0:
        return "foot can never reach the ground"
    t_up = (X[4] + np.sqrt(disc)) / g + 1e-9
    ts = np.linspace(0.0, t_up, 2001)
    hs = h(ts)
    down = np.nonzero((hs[:-1] > 0) & (hs[1:] <= 0))[0]
    if not down.size:
        return "the foot does not come down to the ground in flight"
    k = down[0]
    t_fl = brentq(h, ts[k], ts[k + 1], xtol=1e-14)
    inside = hs[1 : k + 1]
    clearance = float(inside.min()) if inside.size else float("nan")
    X_td = flight_state(X, t_fl, p)
    foot_x = X_td[0] - p["hip_to_com"] * np.cos(X_td[2]) - p["leg_rest_length"] * np.cos(alpha)
    return t_fl, X_td - np.array([foot_x, 0, 0, 0, 0, 0]), float(foot_x), clearance


def _flight(step: Step, X_to, p) -> Step:
    """Find touch-down: first downward zero of the foot height after take-off (analytic flight)."""
    found = flight_to_touchdown(X_to, p)
    if isinstance(found, str):
        return _fail(step, "no_touchdown", found)
    t_fl, step.next_td_state, step.step_length, step.flight_clearance_min = found
    step.t_touchdown = step.t_takeoff + t_fl
    return step


def _fail(step: Step, status: str, message: str) -> Step:
    step.status, step.message = status, message
    return step
