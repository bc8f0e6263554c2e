"""A problem posed once: its numeric form, computed when a solve starts and passed down the
solver, instead of being re-derived from the problem at every stage.

A ``PosedProblem`` holds the model parameter vector, the design vector and its bounds, the NLP
structure (``Key``, up to the take-off strategy) and the structural Floquet multipliers (how
many unit multipliers conserved quantities put into the return map, and the directions they
are in). ``pose`` makes one; ``as_posed`` passes one through, so that the solver's functions
take either.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import conventions as cv
from . import design_parameters as dp
from .model import structure_of
from .objectives import TARGET_NAMES
from .parameters import PARAM_INDEX, parameter_vector, with_design
from .transcription import NLP, Key

#: the placeholder take-off strategy of a posed structure (``PosedProblem.key`` sets it)
_ANY_TAKEOFF = "mpcc"


def conservative(problem) -> bool:
    """Is the energy conserved over a step? With no damping (fixed at 0) and no hip torque: the
    exact VP torque is zero with the hip and the VP at the CoM (the pure SLIP)."""
    m, vp, free = problem.model, problem.vp, problem.free
    return (
        vp.mode == "exact"
        and m.damping == 0
        and free.damping is None
        and m.hip_to_com == 0
        and vp.radius == 0
        and free.vp_radius is None
    )


def structural_directions(problem) -> tuple[str, ...]:
    """The directions of the touch-down state (or quantities) along which the return map has a
    unit Floquet multiplier by structure, not stability: with a VP (any mode but ``free``), the
    pitch ``phi`` in the world frame (J omega + m r_VP vx is conserved), ``phi`` and the pitch
    rate ``omega`` with the VP at the CoM (omega is conserved: a Jordan pair that numerics split
    into 1 +- ~1e-4 i), none in the body frame; the ``energy`` too for the pure SLIP
    (``conservative``)."""
    vp = problem.vp
    if vp.mode == "free":
        return ()
    at_com = vp.radius == 0 and problem.free.vp_radius is None
    pitch = ("phi", "omega") if at_com else ("phi",) if vp.frame == "world" else ()
    return pitch + (("energy",) if conservative(problem) else ())


def structural_multipliers(problem) -> int:
    """How many unit Floquet multipliers of the return map at touch-down come from conserved
    quantities (``structural_directions``)."""
    return len(structural_directions(problem))


def neutral_pitch(problem) -> bool:
    """Is the touch-down pitch a neutral direction (a conserved quantity holds the pitch rate:
    ``structural_directions``)?"""
    return structural_multipliers(problem) > 0


def anchor_pitch(problem) -> bool:
    """Is the touch-down pitch held at the nominal one? Where it is a neutral direction, and in
    ``free`` mode with a world-frame VP, whose gaits it is compared with (so that the free
    torque's NLP has exactly their constraints and contains them all)."""
    return neutral_pitch(problem) or (problem.vp.mode == "free" and problem.vp.frame == "world")


def structure_key(problem, takeoff: str) -> Key:
    """The NLP structure of a problem with a given take-off strategy (guard name or "mpcc")."""
    tr = problem.transcription
    return Key(
        structure=structure_of(problem),
        vp_mode=problem.vp.mode,
        nc=tr.nodes.compression,
        nd=tr.nodes.decompression,
        flight_samples=tr.nodes.flight,
        integrator=tr.integrator,
        substeps=tr.substeps,
        takeoff=takeoff,
        neutral_pitch=neutral_pitch(problem),
        trunk_target=problem.gait.trunk_angle_deg is not None,
        anchor_pitch=anchor_pitch(problem),
        conservative=conservative(problem),
        objectives=tuple(term.name for term in problem.objective),
        duty=problem.gait.duty_factor is not None,
        free_design=tuple(p.internal for p in dp.freed(problem)),
    )


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class PosedProblem:
    """A problem in numeric form (module docstring); arrays read-only."""

    problem: object  # the spec.Problem
    params: np.ndarray  # model parameter vector P (model.PARAM_NAMES; SI, internal radians)
    design: np.ndarray  # design values D (design_parameters order, internal units)
    design_lower: np.ndarray  # bounds of D: ``free:``'s for the free ones, else D
    design_upper: np.ndarray
    structure: Key  # the NLP structure, the take-off strategy set by ``key``
    structural_directions: tuple[str, ...]  # of the unit Floquet multipliers (see function)

    @property
    def structural_multipliers(self) -> int:
        """How many unit Floquet multipliers are structural (``structural_directions``)."""
        return len(self.structural_directions)

    def key(self, takeoff: str) -> Key:
        """The NLP structure with the take-off strategy ``takeoff`` (a guard or "mpcc")."""
        return replace(self.structure, takeoff=takeoff)

    def params_with(self, D) -> np.ndarray:
        """The model parameter vector with the design values ``D`` (internal units)."""
        return with_design(self.params, D)

    def nlp_parameters(self, nlp: NLP, epsilon: float = 0.0) -> np.ndarray:
        """The numeric NLP parameter vector (``epsilon``: the MPCC's relaxation)."""
        problem, sl, P = self.problem, nlp.param_slices, self.params
        p = np.zeros(nlp.n_params)
        p[sl["speed"]] = problem.gait.speed
        target = problem.gait.trunk_angle_deg
        p[sl["anchor_pitch"]] = (
            cv.trunk_deg_to_pitch(target) if target is not None else P[PARAM_INDEX["pitch_nominal"]]
        )
        p[sl["mpcc_epsilon"]] = epsilon
        p[sl["w_objectives"]] = [term.weight for term in problem.objective]
        targets, mask = np.zeros(len(TARGET_NAMES)), np.zeros(len(TARGET_NAMES))
        for term in problem.objective:
            if term.targets is not None:
                for i, name in enumerate(TARGET_NAMES):
                    v = getattr(term.targets, name)
                    if v is not None:
                        targets[i], mask[i] = v, 1.0
        p[sl["targets"]], p[sl["target_mask"]] = targets, mask
        p[sl["model"]] = P
        p[sl["design"]] = self.design
        return p

    def bounds(self, nlp: NLP):
        """Scaled variable bounds and constraint bounds (lbx, ubx, lbg, ubg) in ``nlp``."""
        lay, P, v = nlp.layout, self.params, self.problem.gait.speed
        sl = lay.slices
        l0, pitch0 = P[PARAM_INDEX["leg_rest_length"]], P[PARAM_INDEX["pitch_nominal"]]
        mgl0 = P[PARAM_INDEX["mass"]] * P[PARAM_INDEX["gravity"]] * l0
        lbx, ubx = np.empty(lay.size), np.empty(lay.size)
        x_lo = np.array([-2 * l0, 0.2 * l0, pitch0 - np.pi / 2, 0.0, -10.0, -30.0])
        x_hi = np.array([2 * l0, 3 * l0, pitch0 + np.pi / 2, 4 * v + 5, 10.0, 30.0])
        lbx[sl["X"]], ubx[sl["X"]] = np.tile(x_lo, lay.n_stance), np.tile(x_hi, lay.n_stance)
        lbx[sl["T"]], ubx[sl["T"]] = [0.005, 0.005, 0.0], [2.0, 2.0, 3.0]
        index = lay.design_index
        lbx[sl["D"]], ubx[sl["D"]] = self.design_lower[index], self.design_upper[index]
        lbx[sl["U"]], ubx[sl["U"]] = -5 * mgl0, 5 * mgl0
        lbx[sl["lam"]], ubx[sl["lam"]] = 0.0, 1.0
        lbx[sl["peak"]], ubx[sl["peak"]] = 0.0, np.inf
        n_g = nlp.blocks[-1].stop
        lbg, ubg = np.empty(n_g), np.empty(n_g)
        for b in nlp.blocks:
            lbg[b.start : b.stop], ubg[b.start : b.stop] = b.bounds(self.problem)
        return lbx / nlp.scale, ubx / nlp.scale, lbg, ubg


def pose(problem) -> PosedProblem:
    """The numeric form of a ``spec.Problem``."""
    lower, upper = dp.bounds(problem)
    return PosedProblem(
        problem=problem,
        params=_read_only(parameter_vector(problem)),
        design=_read_only(dp.vector(problem)),
        design_lower=_read_only(lower),
        design_upper=_read_only(upper),
        structure=structure_key(problem, _ANY_TAKEOFF),
        structural_directions=structural_directions(problem),
    )


def as_posed(problem) -> PosedProblem:
    """``problem`` posed (a ``PosedProblem`` is passed through as it is)."""
    return problem if isinstance(problem, PosedProblem) else pose(problem)
