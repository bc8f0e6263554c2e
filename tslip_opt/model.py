"""TSLIP dynamics as CasADi SX functions (SPEC section 1), derived from the physical definitions.

State ``X = (x, y, phi, vx, vy, omega)``: CoM position (m), internal pitch (rad, see
``conventions``), CoM velocity (m/s), pitch rate (rad/s, counter-clockwise). In stance the foot
is at the origin. Every function takes the numeric parameter vector ``P`` laid out as
``PARAM_NAMES`` (SI units, internal radians), so NLPs can treat any entry as a parameter or a
decision variable without rebuilding the model.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca

# the parameter vector layout (``parameters``), under the names the stages import
from .parameters import NP, PARAM_NAMES
from .parameters import PARAM_INDEX as PARAM_INDEX
from .parameters import parameter_vector as parameter_vector

STATE_NAMES = ("x", "y", "phi", "vx", "vy", "omega")
NX = len(STATE_NAMES)

FRAMES = ("body", "world")
DAMPERS = ("bilinear", "linear")
GUARD_NAMES = ("leg_length", "apex", "grf")
FOCUS_FORCE_FLOOR = 0.1  # body weights added to |GRF| in the VP focus residual


@dataclass(frozen=True)
class Structure:
    """The structural (non-numeric) model choices: VP frame and damper law."""

    frame: str = "body"
    damper: str = "bilinear"

    def __post_init__(self):
        if self.frame not in FRAMES:
            raise ValueError(f"`frame` must be one of {FRAMES}, got {self.frame!r}")
        if self.damper not in DAMPERS:
            raise ValueError(f"`damper` must be one of {DAMPERS}, got {self.damper!r}")


def _cross(a, b):
    """z-component of the 2-D cross product."""
    return a[0] * b[1] - a[1] * b[0]


def _unpack(P):
    return {name: P[i] for i, name in enumerate(PARAM_NAMES)}


def _kinematics(X, p):
    """Hip, leg vector, unit leg and normal, length, length rate and leg angular velocity."""
    pos, vel, phi, omega = X[0:2], X[3:5], X[2], X[5]
    axis = ca.vertcat(ca.cos(phi), ca.sin(phi))
    axis_rate = omega * ca.vertcat(-ca.sin(phi), ca.cos(phi))
    hip = pos - p["hip_to_com"] * axis
    hip_vel = vel - p["hip_to_com"] * axis_rate
    length = ca.sqrt(ca.sumsqr(hip))
    e = hip / length
    n = ca.vertcat(-e[1], e[0])
    return dict(hip=hip, hip_vel=hip_vel, length=length, e=e, n=n,
                length_rate=ca.dot(e, hip_vel), leg_rate=_cross(e, hip_vel) / length)


def _axial_parts(k, p, structure):
    """Spring and damper force along the leg (N, positive pushes hip away from the foot)."""
    compression = p["leg_rest_length"] - k["length"]
    spring = p["leg_stiffness"] * compression
    if structure.damper == "bilinear":
        damper = -p["damping"] * compression * k["length_rate"]
    else:
        damper = -p["damping"] * k["length_rate"]
    return spring, damper


def _vp_point(X, p, structure):
    """Virtual point position (m) in the stance frame."""
    beta = p["vp_beta"] + (X[2] - p["pitch_nominal"] if structure.frame == "body" else 0)
    return X[0:2] + p["vp_radius"] * ca.vertcat(ca.cos(beta), ca.sin(beta))


def _vp_torque(X, p, structure):
    """Closed-form hip torque (N m, trunk on leg, CCW+) that points the GRF at the VP."""
    k = _kinematics(X, p)
    spring, damper = _axial_parts(k, p, structure)
    w = _vp_point(X, p, structure)
    return -k["length"] * (spring + damper) * _cross(w, k["e"]) / ca.dot(w, k["e"])


def _grf(k, spring, damper, tau):
    return (spring + damper) * k["e"] + tau / k["length"] * k["n"]


@dataclass(frozen=True)
class Model:
    """CasADi functions of one model structure (build with ``build_model``)."""

    structure: Structure
    stance_rhs: ca.Function  # (X, tau, P) -> dX/dt
    flight: ca.Function  # (X, T, P) -> X after ballistic flight of T s
    vp_torque: ca.Function  # (X, P) -> tau (N m)
    vp_point: ca.Function  # (X, P) -> p_VP (m)
    grf: ca.Function  # (X, tau, P) -> (GRF, spring, damper) with GRF (N, 2), axial parts (N)
    guards: ca.Function  # (X, tau, P) -> (l0 - l, vy, GRF_y) take-off guards
    grf_guard_factor: ca.Function  # (X, P) -> simple-root factor of GRF_y in exact-VP mode
    powers: ca.Function  # (X, tau, P) -> (P_spring, P_damper, P_hip) power into the body (W)
    energies: ca.Function  # (X, P) -> (kinetic_x, kinetic_y, kinetic_angular, potential, spring) J
    kinematics: ca.Function  # (X, P) -> (hip, length, length_rate, leg_alpha, leg_rate)
    foot_height: ca.Function  # (X, P) -> flight foot height with the leg at the touch-down angle
    # (X, tau, P) -> (p_VP - p_F) x GRF / (|p_VP - p_F| (|GRF| + 0.1 m g))
    focus_residual: ca.Function


@cache
def build_model(structure: Structure = Structure()) -> Model:
    """Build (once per structure) the CasADi functions of the TSLIP model."""
    X, P = ca.SX.sym("X", NX), ca.SX.sym("P", NP)
    tau, T = ca.SX.sym("tau"), ca.SX.sym("T")
    p = _unpack(P)
    k = _kinematics(X, p)
    spring, damper = _axial_parts(k, p, structure)
    force = _grf(k, spring, damper, tau)
    g_vec = ca.vertcat(0, -p["gravity"])
    moment = _cross(-X[0:2], force)  # (p_F - p_C) x GRF with p_F = 0
    rhs = ca.vertcat(X[3:6], force / p["mass"] + g_vec, moment / p["inertia"])

    w = _vp_point(X, p, structure)
    tau_vp = _vp_torque(X, p, structure)
    # GRF = F_a w / (w.e) in exact mode; F_a = (l0 - l) (k - c ldot) for the bilinear damper,
    # so the factor of GRF_y without the (l0 - l) root shared with the leg-length guard is:
    if structure.damper == "bilinear":
        axial_factor = p["leg_stiffness"] - p["damping"] * k["length_rate"]
    else:
        axial_factor = spring + damper
    grf_factor = axial_factor * w[1] / ca.dot(w, k["e"])

    flight_state = ca.vertcat(
        X[0] + X[3] * T, X[1] + X[4] * T - p["gravity"] * T**2 / 2, X[2] + X[5] * T,
        X[3], X[4] - p["gravity"] * T, X[5])
    hip_y = X[1] - p["hip_to_com"] * ca.sin(X[2])
    foot_y = hip_y - p["leg_rest_length"] * ca.sin(p["touchdown_alpha"])

    kin_e, kin_vx = k["e"], X[3:5]
    m, J = p["mass"], p["inertia"]
    energies = ca.vertcat(m * kin_vx[0]**2 / 2, m * kin_vx[1]**2 / 2, J * X[5]**2 / 2,
                          m * p["gravity"] * X[1],
                          p["leg_stiffness"] * (p["leg_rest_length"] - k["length"])**2 / 2)
    powers = ca.vertcat(spring * k["length_rate"], damper * k["length_rate"],
                        tau * (k["leg_rate"] - X[5]))
    # sin of the angle between foot->VP and the GRF, the force regularised by FOCUS_FORCE_FLOOR m g
    # so that the undefined direction of a vanishing force (touch-down, take-off) does not count
    # (|GRF| is smoothed by 1e-9 m g: its derivative is undefined at the zero force of touch-down)
    mg = p["mass"] * p["gravity"]
    focus = _cross(w, force) / (ca.norm_2(w) * (ca.sqrt(ca.sumsqr(force) + (1e-9 * mg) ** 2)
                                                + FOCUS_FORCE_FLOOR * mg))
    leg_alpha = ca.atan2(kin_e[1], kin_e[0])
    return Model(
        structure=structure,
        stance_rhs=ca.Function("stance_rhs", [X, tau, P], [rhs]),
        flight=ca.Function("flight", [X, T, P], [flight_state]),
        vp_torque=ca.Function("vp_torque", [X, P], [tau_vp]),
        vp_point=ca.Function("vp_point", [X, P], [w]),
        grf=ca.Function("grf", [X, tau, P], [force, spring, damper]),
        guards=ca.Function("guards", [X, tau, P],
                           [ca.vertcat(p["leg_rest_length"] - k["length"], X[4], force[1])]),
        grf_guard_factor=ca.Function("grf_guard_factor", [X, P], [grf_factor]),
        powers=ca.Function("powers", [X, tau, P], [powers]),
        energies=ca.Function("energies", [X, P], [energies]),
        kinematics=ca.Function("kinematics", [X, P],
                               [k["hip"], k["length"], k["length_rate"], leg_alpha, k["leg_rate"]]),
        foot_height=ca.Function("foot_height", [X, P], [foot_y]),
        focus_residual=ca.Function("focus_residual", [X, tau, P], [focus]),
    )


def touchdown_position(pitch, P):
    """CoM position (x, y) at touch-down with the foot at the origin (numbers and SX/MX)."""
    p = _unpack(P)
    alpha = p["touchdown_alpha"]
    hip = p["leg_rest_length"] * ca.vertcat(ca.cos(alpha), ca.sin(alpha))
    return hip + p["hip_to_com"] * ca.vertcat(ca.cos(pitch), ca.sin(pitch))


def structure_of(problem) -> Structure:
    """Model structure named by a problem."""
    return Structure(frame=problem.vp.frame, damper=problem.model.damper)
