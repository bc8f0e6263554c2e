"""Built-in first iterate: a plausible (not simulated) step from the problem's numbers alone."""
from __future__ import annotations

import numpy as np

from .model import PARAM_INDEX, parameter_vector, touchdown_position


def step_timing(problem) -> tuple[float, float]:
    """(stance time, flight time) in s of a symmetric stance sweeping the touch-down angle at speed."""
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
