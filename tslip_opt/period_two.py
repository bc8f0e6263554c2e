"""Period-2 (two-stride) gaits: the square gait system of two strides that share one design,
stride 2 starting where stride 1 ends and stride 1 where stride 2 ends, for switching from a
period doubling of a period-1 branch onto the branch of period-2 gaits; and their certificate
(both strides re-simulated: two steps return to the start).

Rows of the two-stride system, built from the one-stride NLP's labelled blocks
(``transcription.build_nlp``; nothing of it is rebuilt):

- every equality row of each stride except its periodicity and targets (continuity, touch-down
  geometry, midstance, take-off guard); the touch-down pitch anchor (a gauge of the world
  frame) of stride 1 only;
- the periodicity rows across the strides: stride 1's end to stride 2's start with every state
  but x (the rows the one-stride NLP drops because a conserved quantity makes them redundant,
  vy of the pure SLIP and the pitch rate of a world-frame VP, are not redundant across two
  strides: each stride conserves its own value), stride 2's end to stride 1's start with the
  one-stride NLP's periodicity rows;
- the targets imposed on the two-stride period as a whole: the mean speed (distance over time
  of both strides), the duty factor (stance time over the period) and the mean trunk angle
  (time average over both strides), so the period-1 gait run twice solves it too.

Each stride has its own take-off guard (``TwoStrideSystem.bases``): the strides of a
period-2 gait may take off by different guards, and a guard switch of one stride (a corner of
its take-off) changes only that stride's guard. The NLPs of two guards differ only in the
guard's rows (same layout, the same rows otherwise).

Unknowns: the free decision variables of both strides, the free design values once.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from . import design_parameters as dp
from .analysis import analyze, targets_of
from .arclength import Settings, SquareSystem, locate_branch_point, switch_branch
from .errors import TslipError
from .gait_system import PARAMETERS, GaitSystem, gait_system
from .iterate import Iterate, RawSolve
from .model import NX, STATE_NAMES, build_model, structure_of
from .posed import as_posed
from .solution import Solution
from .stability import SECTION, floquet, jacobian_fd, jacobian_sensitivity
from .transcription import NOMINAL_STATE_SCALE, build_nlp, with_design
from .verify import certify, sample_trajectory, torque_law

#: target blocks of the one-stride NLP, combined over the two strides (each combination has the
#: one-stride row's right-hand side): averaged (the mean speed's row is a distance deficit, so
#: its mean is that of the two strides together) or time-weighted (the duty factor, the mean
#: trunk angle)
TARGETS = {"average_speed": "sum", "duty_factor": "time", "mean_trunk_angle": "time"}
GAUGES = ("pitch_anchor",)  # rows of stride 1 only
CROSS_1 = (1, 2, 3, 4, 5)  # the states (y, phi, vx, vy, omega) matched from stride 1 to 2


def _ends(nlp, w, p):
    """(touch-down state, state at the next touch-down, step time) of the one-stride decision
    vector ``w`` (scaled) with the NLP parameters ``p``, physical units."""
    wp, sl = w * ca.DM(nlp.scale), nlp.layout.slices
    X = ca.reshape(wp[sl["X"]], NX, nlp.key.n_stance)
    T, free = wp[sl["T"]], nlp.key.free_design
    fixed, D_free = p[nlp.param_slices["design"]], wp[sl["D"]]
    D = ca.vertcat(
        *[
            D_free[free.index(name)] if name in free else fixed[i]
            for i, name in enumerate(dp.INTERNAL_NAMES)
        ]
    )
    P = with_design(p[nlp.param_slices["model"]], D)
    return X[:, 0], build_model(nlp.key.structure).flight(X[:, -1], T[2], P), ca.sum1(T)


def _block_of(nlp, row: int):
    """The labelled constraint block that holds ``row`` of g."""
    return next(b for b in nlp.blocks if b.start <= row < b.stop)


@lru_cache(maxsize=8)
def _two_stride_function(keys: tuple, eqs: tuple) -> tuple[ca.Function, np.ndarray]:
    """(w1, w2, p) -> (G, dG/dw1, dG/dw2, dG/dp) of the two-stride rows (module docstring) of
    the strides' NLP structures ``keys`` (one per stride, the same but for the take-off
    guard) whose equality rows are ``eqs``, and the position of each row's right-hand side
    among both strides' equality rows, stride 1's first (-1: zero)."""
    nlps = [build_nlp(key) for key in keys]
    n = nlps[0].problem["x"].numel()
    w1, w2 = ca.MX.sym("w1", n), ca.MX.sym("w2", n)
    p = ca.MX.sym("p", nlps[0].problem["p"].numel())
    gs, es, names = [], [], []
    for nlp, w, eq in zip(nlps, (w1, w2), eqs):
        x, q = nlp.problem["x"], nlp.problem["p"]
        gs.append(ca.Function("g", [x, q], [nlp.problem["g"]])(w, p))
        es.append(ca.Function("ends", [x, q], list(_ends(nlp, x, q)))(w, p))
        names.append([_block_of(nlp, r).name for r in eq])
    (g1, g2), (e1, e2) = gs, es
    rows, rhs = [], []
    for k, gk in enumerate(gs):
        for i, (r, name) in enumerate(zip(eqs[k], names[k])):
            if name not in TARGETS and name != "periodicity" and (k == 0 or name not in GAUGES):
                rows.append(gk[r])
                rhs.append(i + k * len(eqs[0]))
    period = next(b for b in nlps[0].blocks if b.name == "periodicity")
    cross_2 = [STATE_NAMES.index(c) for c in period.components]
    scale = ca.DM(NOMINAL_STATE_SCALE)
    for (a, b), comps in (((e1, e2), CROSS_1), ((e2, e1), cross_2)):
        gap = (a[1] - b[0]) / scale
        rows += [gap[c] for c in comps]
        rhs += [-1] * len(comps)
    for i, (r, name) in enumerate(zip(eqs[0], names[0])):
        if name in TARGETS:  # at the same row in the strides' NLPs (``two_stride_system``)
            rows.append(
                (g1[r] + g2[r]) / 2
                if TARGETS[name] == "sum"
                else (g1[r] * e1[2] + g2[r] * e2[2]) / (e1[2] + e2[2])
            )
            rhs.append(i)
    G = ca.vertcat(*rows)
    out = [G, ca.jacobian(G, w1), ca.jacobian(G, w2), ca.jacobian(G, p)]
    return ca.Function("two_stride", [w1, w2, p], out), np.array(rhs, dtype=int)


@dataclass(frozen=True)
class TwoStrideSystem:
    """The two-stride gait system of the one-stride ``base`` (stride 1: its parameter, problem
    and take-off guard) and ``other`` (stride 2: the same problem and parameter, its own
    guard): unknowns u = (stride 1's free variables, stride 2's without the shared design),
    F(u, lambda) its rows less their right-hand sides."""

    base: GaitSystem
    second: np.ndarray  # indices (of the decision vector) of stride 2's own unknowns
    shared: np.ndarray  # over ``base.free``: 1.0 where a design value (shared), else 0.0
    other: GaitSystem  # stride 2's one-stride system (``base`` when both share the guard)

    # the problem, parameter and start, which both strides share
    problem = property(lambda self: self.base.problem)
    key = property(lambda self: self.base.key)
    lam0 = property(lambda self: self.base.lam0)
    # stride 1's take-off guard and NLP (stride 2's: ``other``'s; they may differ)
    takeoff = property(lambda self: self.base.takeoff)
    nlp_key = property(lambda self: self.base.nlp_key)
    #: each stride's one-stride system (its guard, NLP and guard rows)
    bases = property(lambda self: (self.base, self.other))

    def problem_at(self, lam: float):
        """The validated problem with the parameter at ``lam``."""
        return self.base.problem_at(lam)

    @property
    def _function(self):
        eqs = tuple(tuple(int(r) for r in b.eq) for b in self.bases)
        return _two_stride_function((self.base.nlp_key, self.other.nlp_key), eqs)

    @property
    def u0(self) -> np.ndarray:
        """The unknowns of the strides the system was built at (each stride's start)."""
        return np.r_[self.base.u0, self.other.x_base[self.second]]

    def vectors(self, u) -> tuple[np.ndarray, np.ndarray]:
        """The scaled decision vectors of stride 1 and stride 2."""
        n = len(self.base.free)
        x1 = self.base.x_of(u[:n])
        x2 = x1.copy()
        x2[self.second] = u[n:]
        return x1, x2

    def evaluate(self, u, lam):
        """F, dF/du, dF/dlambda at (``u``, ``lam``)."""
        base = self.base
        x1, x2 = self.vectors(u)
        p = base.p0 + (lam - base.lam0) * base.dp
        G, J1, J2, Jp = (np.asarray(v) for v in self._function[0](x1, x2, p))
        rhs_at = self._function[1]
        known = rhs_at >= 0
        b0, db = (np.concatenate([getattr(s, n) for s in self.bases]) for n in ("b0", "db"))
        b = np.zeros(len(rhs_at))
        b[known] = (b0 + (lam - base.lam0) * db)[rhs_at[known]]
        d = np.zeros(len(rhs_at))
        d[known] = db[rhs_at[known]]
        Fu = np.hstack([J1[:, base.free] + J2[:, base.free] * self.shared, J2[:, self.second]])
        return G.ravel() - b, Fu, Jp @ base.dp - d

    def square(self) -> SquareSystem:
        """The ``arclength`` form (lambda weighed by the key's characteristic size)."""
        return SquareSystem(self.evaluate, PARAMETERS[self.base.key][1])

    def doubled(self, u1) -> np.ndarray:
        """The unknowns of the period-1 gait ``u1`` (of ``base``) run twice."""
        return np.r_[u1, self.base.x_of(u1)[self.second]]

    def iterates(self, u, lam) -> tuple[Iterate, Iterate]:
        """The gaits of the two strides at (``u``, ``lam``), physical units, each with its
        take-off guard."""
        return tuple(b.iterate(x[b.free], lam) for b, x in zip(self.bases, self.vectors(u)))


def two_stride_system(base: GaitSystem, other: GaitSystem | None = None) -> TwoStrideSystem:
    """The two-stride system of ``base`` (stride 1) and ``other`` (stride 2, default
    ``base``: the same guard); a ``TslipError`` if it is not square (rows and unknowns
    counted), lambda moves a model entry without derivatives, or the strides' NLPs differ
    in more than the take-off guard."""
    other = base if other is None else other
    if not base.exact_dp:
        raise TslipError(f"period-2 continuation in `{base.key}` is not supported (no exact dF/dp)")
    same = replace(other.nlp_key, takeoff=base.takeoff) == base.nlp_key
    if (
        not same
        or not np.array_equal(base.free, other.free)
        or not np.array_equal(base.eq, other.eq)
    ):
        raise TslipError("the strides of a two-stride system differ in more than the guard")
    design = build_nlp(base.nlp_key).layout.slices["D"]
    shared = (base.free >= design.start) & (base.free < design.stop)
    system = TwoStrideSystem(base, base.free[~shared], shared.astype(float), other)
    rows, unknowns = len(system._function[1]), len(base.free) + int(np.sum(~shared))
    if rows != unknowns:
        raise TslipError(f"the two-stride gait system is not square ({rows} rows, {unknowns})")
    return system


def two_stride_system_at(problem, key: str, strides) -> TwoStrideSystem:
    """The two-stride system of ``problem`` in the parameter ``key`` at the gaits ``strides``
    (one ``Iterate`` per stride, each with its take-off guard): its ``u0`` those strides
    (e.g. after one stride's guard switched, or with a design variable held at a bound)."""
    first, second = (gait_system(problem, key, it.takeoff, it) for it in strides)
    return two_stride_system(first, second)


def system_at(problem, key: str, strides):
    """The gait system of ``problem`` in ``key`` at the gaits ``strides`` (``Iterate``s, each
    with its take-off guard): of one stride, or the two-stride system of a period-2 gait."""
    if len(strides) == 2:
        return two_stride_system_at(problem, key, strides)
    return gait_system(problem, key, strides[0].takeoff, strides[0])


def strides_of(system) -> tuple:
    """The one-stride system of each stride of the gait system ``system``: itself, or both of a
    two-stride system (``TwoStrideSystem.bases``)."""
    return system.bases if isinstance(system, TwoStrideSystem) else (system,)


def guard_values(system, y, stride: int) -> np.ndarray:
    """The take-off guards' rows (>= 0 inside) of one stride at the branch point ``y`` of the
    gait system ``system`` (of one stride or two)."""
    one, lam = strides_of(system)[stride], system.square().parameter(y)
    return one.guards(system.vectors(y[:-1])[stride][one.free], lam)


def lowest_guard(system, y) -> tuple[float, int, int]:
    """The take-off guard row that is lowest at the branch point ``y`` over the strides:
    (its value, the stride, its row)."""
    values = [guard_values(system, y, k) for k in range(len(strides_of(system)))]
    stride = int(np.argmin([v.min() for v in values]))
    row = int(np.argmin(values[stride]))
    return float(values[stride][row]), stride, row


def switched_guard(gait: tuple, stride: int, new: str) -> list:
    """The strides' gaits (``Iterate``s) with stride ``stride`` taking off by ``new``."""
    its = [s.raw.iterate for s in gait]
    its[stride] = replace(its[stride], takeoff=new)
    return its


def certified_gait(sol: Solution, takeoff: str, next_touchdown=None) -> Solution:
    """``sol`` (converged) re-simulated and certified (``next_touchdown``: the touch-down state
    its step must reach, default its own), with its trajectory and analysis: ``success`` only
    when the certificate passed."""
    cert, step = certify(sol, next_touchdown)
    law, problem = torque_law(sol), sol.problem
    return sol.with_status(
        "success" if cert.passed else "not_certified",
        f"certified; take-off by {takeoff}" if cert.passed else "; ".join(cert.failures),
        verification=cert.to_dict(),
        trajectory=sample_trajectory(step, law, problem.vp.frame),
        analysis=analyze(step, law, problem.vp.frame, targets_of(problem)) if step.ok else {},
    )


def amplitude(strides) -> float:
    """How far the two strides' touch-down states differ (max over the states, in the NLP's
    characteristic units): 0 for a period-1 gait run twice."""
    a, b = (np.asarray(s.touchdown_state) for s in strides)
    return float(np.max(np.abs(a - b) / NOMINAL_STATE_SCALE))


def _step_jacobian(sol: Solution) -> np.ndarray:
    """The Jacobian of one stride's step at touch-down (pitch, vx, vy, pitch rate at the next
    touch-down from those at this one): event-aware CasADi sensitivities with the exact VP
    torque, else central differences of the simulator."""
    z = sol.touchdown_state[list(SECTION)]
    if sol.problem.vp.mode == "exact":
        structure, guard = structure_of(sol.problem), sol.raw.iterate.takeoff
        return jacobian_sensitivity(z, sol.phases, sol.params, structure, guard)[0]
    return jacobian_fd(z, sol.params, torque_law(sol), check=False)[0]


def two_stride_stability(strides) -> dict:
    """Floquet multipliers of a period-2 gait: of its two-step return map at stride 1's
    touch-down (the product of the strides' step Jacobians), the structural ones excluded
    as for a period-1 gait."""
    first, second = strides
    jac = _step_jacobian(second) @ _step_jacobian(first)
    fl = floquet(jac, as_posed(first.problem).structural_multipliers)
    return {"section": ["pitch", "vx", "vy", "pitch_rate"], "map": "two steps", **fl}


def certified_strides(
    system: TwoStrideSystem, y: np.ndarray, lam: float | None = None
) -> tuple[Solution, Solution]:
    """Both strides of the two-stride point ``y`` (converged by the arclength corrector; its
    parameter ``lam``, default y's), each re-simulated to the other's touch-down state and
    certified; with the multipliers of the two-step map (``two_stride_stability``) when both
    are and the problem asks for them."""
    base = system.base
    lam = system.square().parameter(y) if lam is None else lam
    problem = base.problem_at(lam)
    its = system.iterates(y[:-1], lam)
    sols = [
        Solution(
            problem,
            RawSolve(b.nlp_key, it, np.nan, True, "two-stride Newton", 0, 0.0, 0.0, ()),
        )
        for b, it in zip(system.bases, its)
    ]
    sols = [certified_gait(sols[k], its[k].takeoff, sols[1 - k].touchdown_state) for k in (0, 1)]
    if not all(s.success for s in sols) or not problem.analysis.stability:
        return tuple(sols)
    try:
        stability = two_stride_stability(sols)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        stability = {"error": f"stability analysis failed: {exc}"}
    return tuple(s.with_status(s.status, s.message, stability=stability) for s in sols)


@dataclass(frozen=True)
class PeriodDoubling:
    """The branch point of the two-stride system at a period doubling and where the period-2
    branch leaves it along each side (+1 and -1: the same gaits with their strides swapped)."""

    system: TwoStrideSystem
    parameter: float
    parameter_error: float
    kernel_antisymmetry: float  # |e1 + e2| / |e1 - e2| of the switch direction's strides
    origins: dict  # side -> (point, tangent) of the period-2 branch's first point, or why none


def period_doubling(base: GaitSystem, settings: Settings, sides=(1, -1)) -> PeriodDoubling:
    """From the period-1 gait of ``base`` at a period doubling (a multiplier through -1): the
    branch point of its two-stride system (the doubled gait's branch crosses the period-2
    branch there), located near it, and the first point of the period-2 branch along each of
    ``sides`` by Keller's switch (the kernel direction that leaves the doubled branch: the -1
    eigenvector, opposite in the two strides); ``continuation`` walks them on."""
    system = two_stride_system(base)
    square = system.square()
    hit = locate_branch_point(
        square, square.point(system.doubled(base.u0), base.lam0), settings, settings.step
    )
    origins, spread = {}, np.nan
    for side in sides:
        try:
            origins[side] = _switched(square, hit, settings, side)
        except RuntimeError as exc:
            origins[side] = f"no switch onto the period-2 branch: {exc}"
            continue
        y = origins[side][0]
        d1, d2 = (v - w for v, w in zip(system.vectors(y[:-1]), system.vectors(hit.y[:-1])))
        spread = float(np.linalg.norm(d1 + d2) / np.linalg.norm(d1 - d2))
    return PeriodDoubling(system, square.parameter(hit.y), hit.p_error, spread, origins)


def _switched(square: SquareSystem, hit, settings: Settings, side: int, tries: int = 4):
    """Keller's switch at the located branch point ``hit`` (``switch_branch``), its step
    halved when the corrector fails (the period-2 branch bends away within it)."""
    length = settings.step
    for _ in range(tries - 1):
        try:
            return switch_branch(square, hit.y, hit.t, length, settings, side)
        except RuntimeError:
            length /= 2
    return switch_branch(square, hit.y, hit.t, length, settings, side)
