"""The free design parameters: one entry per parameter, read by every stage.

An entry says where the parameter's value is in a problem file and in solution.json, its name
in the model's parameter vector (``model.PARAM_NAMES``), its units, the conversion between the
file's units and the internal ones, its scale in the NLP and its default ``free`` bounds. The
spec builds ``free:`` from the table, the transcription its design block ``D`` (in the table's
order), the solver the design vector and its bounds, the design search its scan. Adding a design
parameter is one entry here plus its physics in ``model``. NumPy only (no CasADi).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import conventions as cv


@dataclass(frozen=True)
class DesignParameter:
    """One free design parameter (see module docstring)."""

    name: str  # its key under ``free:`` and in the design dicts of result files
    path: str  # where its value is in a problem file (dotted)
    result_path: str  # where solution.json reports its (solved) value, file units
    internal: str  # its entry of model.PARAM_NAMES
    unit: str  # file units
    internal_unit: str
    scale: float  # nominal magnitude in internal units (NLP variable = value / scale)
    scan_priority: int  # the design search scans lower first (see design_search)
    to_internal: Callable = float  # file units -> internal units
    from_internal: Callable = float  # internal units -> file units
    linear_unit: str | None = None  # file (and internal) unit with the linear damper, if other
    default_bounds: tuple[float, float] | None = None  # ``free`` bounds when ``free`` is not given
    # when fixed, an NLP parameter: a new value needs no rebuild (the compiled NLP serves it)
    runtime: bool = True
    # its size in file units in a continuation's arclength norm, where not ``scale`` (the
    # angles: 1 rad as 57.3 deg)
    continuation_scale: float | None = None

    @property
    def file_scale(self) -> float:
        """Its characteristic size in file units (``continuation_scale``, else ``scale``: the
        file units are the internal ones)."""
        return self.scale if self.continuation_scale is None else self.continuation_scale

    def units(self, damper: str = "bilinear") -> tuple[str, str]:
        """(file unit, internal unit) with the damper law ``damper``."""
        if damper == "linear" and self.linear_unit is not None:
            return self.linear_unit, self.linear_unit
        return self.unit, self.internal_unit

    def value(self, problem) -> float:
        """The parameter's fixed (or initial) value in ``problem`` (a ``spec.Problem``), file
        units."""
        node = problem
        for part in self.path.split("."):
            node = getattr(node, part)
        return node

    def internal_value(self, problem) -> float:
        """The parameter's value in ``problem`` in internal units."""
        return self.to_internal(self.value(problem))


def _float(convert: Callable) -> Callable:
    """``convert`` returning a plain float."""
    return lambda value: float(convert(value))


#: the design parameters, in the order of the NLP's design block (transcription.Layout)
DESIGN = (
    DesignParameter(
        "damping",
        "model.damping",
        "model.damping",
        "damping",
        "N s/m^2",
        "N s/m^2",
        scale=1000.0,
        scan_priority=4,
        linear_unit="N s/m",
        default_bounds=(0.0, 20000.0),
    ),
    DesignParameter(
        "touchdown_angle_deg",
        "gait.touchdown_angle_deg",
        "touchdown.leg_angle_deg",
        "touchdown_alpha",
        "deg",
        "rad",
        scale=1.0,
        scan_priority=3,
        to_internal=_float(cv.leg_deg_to_alpha),
        from_internal=_float(cv.alpha_to_leg_deg),
        default_bounds=(20.0, 85.0),
        continuation_scale=57.3,
    ),
    DesignParameter(
        "vp_radius", "vp.radius", "vp.radius", "vp_radius", "m", "m", scale=0.1, scan_priority=0
    ),
    DesignParameter(
        "vp_angle_deg",
        "vp.angle_deg",
        "vp.angle_deg",
        "vp_beta",
        "deg",
        "rad",
        scale=1.0,
        scan_priority=1,
        to_internal=_float(cv.vp_deg_to_beta),
        from_internal=_float(cv.beta_to_vp_deg),
        continuation_scale=57.3,
    ),
    DesignParameter(
        "leg_stiffness",
        "model.leg_stiffness",
        "model.leg_stiffness",
        "leg_stiffness",
        "N/m",
        "N/m",
        scale=1000.0,
        scan_priority=2,
    ),
)
BY_NAME = {p.name: p for p in DESIGN}
NAMES = tuple(p.name for p in DESIGN)  # file names, design-block order
INTERNAL_NAMES = tuple(p.internal for p in DESIGN)  # model parameter names, design-block order


def internal(name: str, value: float) -> float:
    """A design value given by file name and in file units, in internal units."""
    return BY_NAME[name].to_internal(value)


def vector(problem) -> np.ndarray:
    """The problem's design values in internal units (design-block order)."""
    return np.array([p.internal_value(problem) for p in DESIGN], dtype=float)


def file_values(D) -> dict:
    """Design values ``D`` (internal units, design-block order) by file name, in file units."""
    return {p.name: p.from_internal(v) for p, v in zip(DESIGN, D)}


def freed(problem) -> tuple[DesignParameter, ...]:
    """The design parameters ``free:`` releases in ``problem`` (design-block order)."""
    return tuple(p for p in DESIGN if getattr(problem.free, p.name) is not None)


def bounds(problem) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the design block (internal units): the free ones from ``free:``, the fixed
    ones at their value."""
    value = vector(problem)
    lo, hi = value.copy(), value.copy()
    for i, p in enumerate(DESIGN):
        b = getattr(problem.free, p.name)
        if b is not None:
            a, c = p.to_internal(b.min), p.to_internal(b.max)
            lo[i], hi[i] = min(a, c), max(a, c)
    return lo, hi


def file_value(data: dict, p: DesignParameter) -> float:
    """The value of ``p`` reported in a solution.json document (file units)."""
    node = data
    for part in p.result_path.split("."):
        node = node[part]
    return node
