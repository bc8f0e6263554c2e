"""Built-in first iterate: a plausible (not simulated) step from the problem's numbers alone."""
from __future__ import annotations

import numpy as np

from .model import PARAM_INDEX, parameter_vector, touchdown_position


def step_timing(problem) -> tuple[float, float]:
    """(stance time, flight time) in s of a symmetric stance sweeping the touch-down angle at
    speed."""
    P = parameter_vector(problem)
    alpha = P[PARAM_INDEX["touchdown_alpha"]]
    contact_length = 2 * P[PARAM_INDEX["leg_rest_length"]] * abs(np.cos(alpha))
    stance = max(contact_length / problem.gait.speed, 0.05)
    duty = float(np.mean(problem.gait.duty_factor.bounds)) if problem.gait.duty_factor else 0.5
    return stance, stance * (1 - duty) / duty


def touchdown_state(problem) -> np.ndarray:
    """Touch-down state (foot at the origin) with the nominal trunk and a ballistic descent."""
    P = parameter_vector(problem)
    pitch = P[PARAM_INDEX["pitch_nominal"]]
    _, flight = step_timing(problem)
    pos = np.asarray(touchdown_position(pitch, P), dtype=float).ravel()
    return np.array([pos[0], pos[1], pitch, problem.gait.speed,
                     -P[PARAM_INDEX["gravity"]] * flight / 2, 0.0])


def stance_profile(problem, n_c: int, n_d: int):
    """Node states of a synthetic stance: hip sweeps the touch-down angle symmetrically while the
    leg shortens by a spring-like amount, trunk at its nominal angle. Returns (X nodes, T)."""
    P = parameter_vector(problem)
    l0, r = P[PARAM_INDEX["leg_rest_length"]], P[PARAM_INDEX["hip_to_com"]]
    alpha, pitch = P[PARAM_INDEX["touchdown_alpha"]], P[PARAM_INDEX["pitch_nominal"]]
    mg = P[PARAM_INDEX["mass"]] * P[PARAM_INDEX["gravity"]]
    stance, flight = step_timing(problem)
    duty = stance / (stance + flight)
    dip = float(
        np.clip(np.pi / 2 * mg / duty / P[PARAM_INDEX["leg_stiffness"]], 0.05 * l0, 0.3 * l0)
    )
    t = np.r_[np.linspace(0, stance / 2, n_c + 1), np.linspace(stance / 2, stance, n_d + 1)[1:]]
    s = np.pi * t / stance
    x0 = l0 * np.cos(alpha)
    hx, hx_dot = x0 - 2 * x0 * t / stance, -2 * x0 / stance
    length, length_dot = l0 - dip * np.sin(s), -dip * np.pi / stance * np.cos(s)
    hy = np.sqrt(length**2 - hx**2)
    hy_dot = (length * length_dot - hx * hx_dot) / hy
    X = np.column_stack([hx + r * np.cos(pitch), hy + r * np.sin(pitch), np.full_like(t, pitch),
                         np.full_like(t, hx_dot), hy_dot, np.zeros_like(t)])
    return X, np.array([stance / 2, stance / 2, flight])
