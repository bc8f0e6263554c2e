"""Shared fixtures: random valid stance states and parameter vectors."""
import os

# one BLAS thread (set before numpy loads it): the suite runs serially, and on a loaded 2-core
# machine a multi-threaded solve of a 163x163 system took 0.14 s against 0.001 s
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest

from tslip_opt.model import PARAM_INDEX, Structure, parameter_vector
from tslip_opt.spec import parse_problem

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config):
    """No background compiles competing for the cores while the tests run (test_codegen compiles
    into its own cache); the CLI subprocesses of the tests inherit this. Set here, not on import,
    so that a benchmark importing these fixtures keeps its compile mode."""
    os.environ["TSLIP_OPT_COMPILE"] = "never"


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


def problem(speed, radius, frame, **extra):
    """An ostrich problem with duty 0.5 and the given VP, plus section overrides."""
    data = {"gait": {"speed": speed, "duty_factor": {"target": 0.5}},
            "vp": {"radius": radius, "frame": frame}}
    for section, values in extra.items():
        data[section] = {**data.get(section, {}), **values}
    return parse_problem(data)


PAPER_CASES = {
    "vpa_4": (4.0, 0.4, "body"),
    "vpa_10": (10.0, 0.4, "body"),
    "vpb_6": (6.0, -0.4, "world"),
}


@pytest.fixture(scope="session")
def solved():
    """The issue's reference gaits, solved once per test session."""
    from tslip_opt.api import solve
    return {name: solve(problem(*args)) for name, args in PAPER_CASES.items()}


def symmetric_slip_touchdown(P, law, midstance_height=0.8, speed=5.0):
    """Touch-down state of a pure-SLIP stance through a vertical-leg midstance (found by
    integrating backwards from midstance); sets the touch-down angle in ``P`` to match."""
    from scipy.integrate import solve_ivp

    from tslip_opt import simulate as sim
    p = sim._params(P)
    X_ms = np.array([0.0, midstance_height, 0.0, speed, 0.0, 0.0])
    leg_at_rest = lambda t, X: np.hypot(X[0], X[1]) - p["leg_rest_length"]  # noqa: E731
    leg_at_rest.terminal = True
    back = solve_ivp(lambda t, X: sim.stance_rhs(t, X, p, law), (0, -1), X_ms, events=leg_at_rest,
                     method="DOP853", rtol=1e-12, atol=1e-12)
    X_td = back.y_events[0][0]
    P[PARAM_INDEX["touchdown_alpha"]] = np.arctan2(X_td[1], X_td[0])
    return X_td, -back.t_events[0][0]


def progress_acting_at(made, nth: int, act):
    """``cli._branch_progress`` (``made``) whose callback also runs ``act()`` at the ``nth``
    point (e.g. a Ctrl-C, or a worker killed mid-branch)."""

    def progress_and_bar(key, total, quiet):
        progress, bar = made(key, total, quiet)
        seen = []

        def acting(point):
            seen.append(point)
            progress(point)
            if len(seen) == nth:
                act()

        return acting, bar

    return progress_and_bar


def slip_continue(to: str, step: str, *more: str) -> list[str]:
    """The arguments of `tslip-opt continue` of the pure SLIP in its touch-down angle, to
    ``to`` by ``step``, then ``more``."""
    slip = str(ROOT / "problems" / "slip.yaml")
    return ["continue", slip, "--parameter", "gait.touchdown_angle_deg", "--to", to, "--step",
            step, *more]
