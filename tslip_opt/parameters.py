"""The model parameter vector ``P``: its layout, a problem's values and the design values set
into it. NumPy only, so that results can be read and reported without CasADi (``model`` builds
the dynamics on this layout)."""
from __future__ import annotations

import numpy as np

from . import conventions as cv
from . import design_parameters as dp

#: Parameter vector layout (SI units; angles internal radians, see ``conventions``).
PARAM_NAMES = (
    "mass",  # kg
    "inertia",  # trunk pitch inertia about the CoM, kg m^2
    "leg_stiffness",  # N/m
    "leg_rest_length",  # m
    "hip_to_com",  # hip -> CoM distance along the trunk axis, m
    "damping",  # N s/m^2 (bilinear) or N s/m (linear)
    "pitch_nominal",  # internal pitch of the nominal trunk pose, rad
    "vp_radius",  # m, > 0 above the CoM (VPA), < 0 below (VPB)
    "vp_beta",  # internal VP direction at the nominal pose, rad
    "touchdown_alpha",  # internal leg angle at touch-down, rad
    "gravity",  # m/s^2
)
NP = len(PARAM_NAMES)
PARAM_INDEX = {name: i for i, name in enumerate(PARAM_NAMES)}


def parameter_vector(problem) -> np.ndarray:
    """Numeric ``P`` (layout ``PARAM_NAMES``) for a ``spec.Problem``, design values as given."""
    m = problem.model
    values = dict(mass=m.mass, inertia=m.inertia, leg_rest_length=m.leg_rest_length,
                  hip_to_com=m.hip_to_com, pitch_nominal=cv.trunk_deg_to_pitch(m.trunk_angle_deg),
                  gravity=m.gravity)
    values.update({p.internal: p.internal_value(problem) for p in dp.DESIGN})
    return np.array([values[name] for name in PARAM_NAMES], dtype=float)


def with_design(P, D) -> np.ndarray:
    """A copy of the parameter vector ``P`` with the design values ``D`` (internal units,
    design_parameters order)."""
    P = np.array(P, dtype=float)
    P[[PARAM_INDEX[n] for n in dp.INTERNAL_NAMES]] = D
    return P
