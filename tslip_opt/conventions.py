"""Angle conventions: the one place that converts the paper's degrees to internal radians.

Internal (used by every computation):
- trunk pitch ``phi``: mathematical angle (counter-clockwise from +x) of the unit trunk axis
  hip -> CoM, so ``a = (cos phi, sin phi)`` and "pitching up" means ``phi`` increases.
- leg angle ``alpha``: mathematical angle of the unit leg vector foot -> hip,
  ``e = (cos alpha, sin alpha)``.
- VP direction ``beta``: mathematical angle of the CoM -> VP direction.

User-facing (YAML, reports, plots; SPEC section 1), in degrees:
- trunk angle ``theta_C``: hip -> CoM axis from the upward vertical towards the running direction.
- leg angle ``theta_L``: leg (foot -> hip) from the ground behind the foot.
- VP angle: like the trunk angle, from the upward vertical towards the running direction.
"""
from __future__ import annotations

import numpy as np

# Plain arithmetic (no np.deg2rad) so the same functions work on numbers, arrays and CasADi symbols.
DEG = np.pi / 180.0


def trunk_deg_to_pitch(theta_c_deg):
    """Paper trunk angle (deg from upward vertical, towards +x) -> internal pitch ``phi`` (rad)."""
    return np.pi / 2 - theta_c_deg * DEG


def pitch_to_trunk_deg(phi):
    """Internal pitch ``phi`` (rad) -> paper trunk angle (deg)."""
    return 90.0 - phi / DEG


def pitch_rate_to_trunk_rate_deg(omega):
    """Internal pitch rate (rad/s, counter-clockwise) -> d(theta_C)/dt in deg/s."""
    return -omega / DEG


def trunk_rate_deg_to_pitch_rate(theta_c_rate_deg_s):
    """d(theta_C)/dt in deg/s -> internal pitch rate (rad/s, counter-clockwise)."""
    return -theta_c_rate_deg_s * DEG


def leg_deg_to_alpha(theta_l_deg):
    """Paper leg angle (deg from the ground behind the foot) -> internal leg angle ``alpha``
    (rad)."""
    return np.pi - theta_l_deg * DEG


def alpha_to_leg_deg(alpha):
    """Internal leg angle ``alpha`` (rad) -> paper leg angle (deg)."""
    return 180.0 - alpha / DEG


def vp_deg_to_beta(vp_angle_deg):
    """VP angle (deg from the upward vertical, towards +x) -> internal direction ``beta`` (rad)."""
    return np.pi / 2 - vp_angle_deg * DEG


def beta_to_vp_deg(beta):
    """Internal VP direction ``beta`` (rad) -> VP angle (deg)."""
    return 90.0 - beta / DEG
