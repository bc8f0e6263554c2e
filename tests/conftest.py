"""Shared fixtures: random valid stance states and parameter vectors."""
import numpy as np
import pytest

from tslip_opt.model import PARAM_INDEX, Structure, parameter_vector
from tslip_opt.spec import parse_problem

STRUCTURES = [Structure(f, d) for f in ("body", "world") for d in ("bilinear", "linear")]


def params(speed=4.0, radius=0.4, frame="body", **model):
    """Parameter vector of an ostrich problem with the given VP and model overrides."""
    problem = parse_problem({"gait": {"speed": speed}, "vp": {"radius": radius, "frame": frame},
                             "model": model})
    return parameter_vector(problem)


def random_stance_state(rng, P):
    """A stance state with the leg compressed 0-35 % and within 45-135 deg of the ground."""
    l0, r = P[PARAM_INDEX["leg_rest_length"]], P[PARAM_INDEX["hip_to_com"]]
    length = l0 * rng.uniform(0.65, 0.999)
    alpha = np.deg2rad(rng.uniform(50, 130))
    pitch = P[PARAM_INDEX["pitch_nominal"]] + rng.uniform(-0.3, 0.3)
    hip = length * np.array([np.cos(alpha), np.sin(alpha)])
    com = hip + r * np.array([np.cos(pitch), np.sin(pitch)])
    vel = rng.uniform([2, -2, -3], [10, 2, 3])
    return np.r_[com, pitch, vel]


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
