"""Closed-loop running: the touch-down leg-angle law applied at each flight apex (``control:``
in problem files) and the step-to-step map on the apex section.

The law is alpha_TD = alpha* + K . (a - a*) in internal units, with ``a`` the apex coordinates
(height above the local ground, pitch, forward speed, pitch rate) and the starred values the
gait's own, so that the gait stays a fixed point whatever the gains. The apex is the highest
point of the flight (take-off itself when the CoM already falls there). The apex section makes
the closed-loop Jacobian exactly A + b K^T (A, b: the apex map's sensitivities to the apex
state and to the touch-down angle); its multipliers are the touch-down section's (the two
return maps are conjugate by the flight).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import conventions as cv
from .model import PARAM_INDEX
from .simulate import _params, flight_state, flight_to_touchdown, simulate_step

APEX_INDEX = (1, 2, 3, 5)  # apex coordinates: y, pitch, vx, pitch rate (x = 0, vy = 0)
APEX_NAMES = ("height", "pitch", "vx", "pitch_rate")
GAIN_NAMES = ("k_speed", "k_height", "k_trunk")  # spec gains (deg per m/s, per m, per deg)


def gains_internal(k_speed: float, k_height: float, k_trunk: float) -> np.ndarray:
    """K on the apex coordinates (rad of internal leg angle per m, rad, m/s, rad/s) from the
    spec's gains on the paper's leg angle (deg per m/s, deg per m, deg per deg of trunk angle;
    both angles run opposite to the internal ones, see ``conventions``)."""
    return np.array([-cv.DEG * k_height, k_trunk, -cv.DEG * k_speed, 0.0])


def given_gains(control) -> dict:
    """The spec gains of a ``ControlSpec`` (None: all zero); a free gain counts as 0 until
    designed."""
    values = {name: getattr(control, name, 0.0) for name in GAIN_NAMES}
    return {k: float(v) if isinstance(v, (int, float)) else 0.0 for k, v in values.items()}


def apex_of(X_to, g: float) -> np.ndarray:
    """The flight apex (full state) after the take-off state ``X_to``."""
    t = max(float(X_to[4]) / g, 0.0)
    return flight_state(np.asarray(X_to, dtype=float), t, {"gravity": g})


def takeoff_state(step) -> np.ndarray:
    """The state at take-off of a simulated step (its stance must have ended)."""
    return step.segments[1](step.t_takeoff)


@dataclass(frozen=True)
class Law:
    """The touch-down-angle law in internal units: ``alpha(a) = alpha_ref + K . (a - a_ref)``."""

    alpha_ref: float
    apex_ref: np.ndarray  # apex coordinates of the gait (APEX_INDEX)
    K: np.ndarray

    def alpha(self, apex) -> float:
        """Touch-down angle for the apex (full state)."""
        a = np.asarray(apex, dtype=float)[list(APEX_INDEX)]
        return float(self.alpha_ref + self.K @ (a - self.apex_ref))


@dataclass(frozen=True)
class Gait:
    """What the closed loop needs of a certified gait: parameters, touch-down state, hip-torque
    law, and the apex it passes through."""

    P: np.ndarray
    td_state: np.ndarray
    torque: object  # simulate's torque law
    apex: np.ndarray  # full state at the gait's apex
    t_apex_to_td: float  # s from the apex down to touch-down
    phases: np.ndarray  # (compression, decompression, flight) s

    @property
    def alpha(self) -> float:
        return float(self.P[PARAM_INDEX["touchdown_alpha"]])

    @property
    def params(self) -> dict:
        """The parameters by name (the simulator's form)."""
        return _params(self.P)

    def law(self, K=(0.0, 0.0, 0.0, 0.0)) -> Law:
        return Law(self.alpha, self.apex[list(APEX_INDEX)], np.asarray(K, dtype=float))


def gait_of(P, td_state, torque) -> Gait:
    """The ``Gait`` of a periodic touch-down state (simulated once to find its apex)."""
    step = simulate_step(td_state, P, torque)
    if not step.ok:
        raise RuntimeError(f"the gait does not re-simulate: {step.message}")
    phases = (
        step.t_midstance,
        step.t_takeoff - step.t_midstance,
        step.t_touchdown - step.t_takeoff,
    )
    return gait_from_iterate(P, td_state, takeoff_state(step), phases, torque)


def gait_from_iterate(P, td_state, takeoff, phases, torque) -> Gait:
    """The ``Gait`` of a certified NLP solution from its touch-down and take-off nodes and phase
    durations (no re-simulation: they agree with the simulator to the certificate's tolerance)."""
    g = float(P[PARAM_INDEX["gravity"]])
    X_to = np.asarray(takeoff, dtype=float)
    t_apex = max(float(X_to[4]) / g, 0.0)
    phases = np.asarray(phases, dtype=float)
    return Gait(
        np.asarray(P, dtype=float),
        np.asarray(td_state, dtype=float),
        torque,
        apex_of(X_to, g),
        float(phases[2]) - t_apex,
        phases,
    )


def apex_map(a, alpha: float, gait: Gait) -> np.ndarray:
    """Apex coordinates after one step from the apex coordinates ``a`` at touch-down angle
    ``alpha`` (the open-loop map G(a, alpha) of the apex section): down to touch-down, stance,
    up to the next apex. A failure raises ``RuntimeError`` saying what happened."""
    apex = np.zeros(6)
    apex[list(APEX_INDEX)] = a
    found = flight_to_touchdown(apex, gait.params, alpha)
    if isinstance(found, str):
        raise RuntimeError(f"no touch-down: {found}")
    step = simulate_step(found[1], gait.P, gait.torque, touchdown=False)
    if not step.ok:
        raise RuntimeError(step.message)
    return apex_of(takeoff_state(step), step.params["gravity"])[list(APEX_INDEX)]


def closed_loop_map(a, law: Law, gait: Gait) -> np.ndarray:
    """Apex coordinates after one closed-loop step: the law chooses the angle at this apex."""
    apex = np.zeros(6)
    apex[list(APEX_INDEX)] = a
    return apex_map(a, law.alpha(apex), gait)
