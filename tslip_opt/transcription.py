"""Multiple-shooting transcription of the periodic TSLIP gait (SPEC section 3).

One step = compression (TD -> midstance, ``Nc`` shooting intervals), decompression
(midstance -> take-off, ``Nd`` intervals) and an analytic ballistic flight. Phase durations
are free. The NLP structure depends only on ``Key``; speed, duty-factor bounds, design values
and bounds, objective weights and targets enter as parameters or bounds, so one build serves
every case of a sweep.

Decision vector (scaled; physical = scale * scaled), blocks in this order (``Layout``):
``X`` (Nc + Nd + 1 stance nodes x 6 states; node Nc is midstance, the last node take-off),
``T`` (compression, decompression, flight durations in s), ``D`` (the free ones of the design
values damping, touch-down leg angle alpha, VP radius, VP direction beta, leg stiffness;
internal units; the fixed ones are NLP parameters),
``U`` (hip torque at the stance nodes, non-exact VP modes only), ``lam`` (take-off guard
multipliers, MPCC only), ``peak`` (epigraph of the peak hip torque, when that objective is used).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from . import conventions as cv
from . import design_parameters as dp
from . import objectives
from .model import (
    GUARD_NAMES,
    NP,
    NX,
    PARAM_INDEX,
    PARAM_NAMES,
    STATE_NAMES,
    Structure,
    build_model,
    touchdown_position,
)

# decompression lasts at least this fraction of compression (arms the apex guard)
MIN_DECOMPRESSION_RATIO = 0.2
# with a free torque the optimum can graze GRF_y = 0 for a while, which a re-simulation reads as
# take-off: keep GRF_y above this fraction of body weight inside the stance (non-exact modes)
GRF_MARGIN = 1e-3
TORQUE_SMOOTHING = 1e-2  # weight of the torque-jump penalty (non-exact VP modes)
# cos of the angle between foot->VP and the leg stays above this (the VP torque is singular at 0)
VP_MARGIN = 0.05

# NLP parameter vector layout (numbers that change between cases without a rebuild)
NLP_PARAMS = ("speed", "anchor_pitch", "mpcc_epsilon", "w_objectives", "targets", "target_mask",
              "model", "design")


@dataclass(frozen=True)
class Key:
    """Everything that changes the NLP graph; cases with equal keys share one build."""

    structure: Structure
    vp_mode: str
    nc: int
    nd: int
    flight_samples: int
    integrator: str
    substeps: int
    takeoff: str  # a guard name (that guard ends stance, others stay >= 0) or "mpcc"
    neutral_pitch: bool  # pitch is a neutral direction (world-frame VP): drop the pitch-rate row
    trunk_target: bool  # mean trunk angle constrained (replaces the TD pitch anchor)
    objectives: tuple  # objective names, in order of their weights
    duty: bool  # duty factor constrained
    # design values that are decision variables (the others: parameters)
    free_design: tuple = dp.INTERNAL_NAMES
    anchor_pitch: bool = False  # the touch-down pitch is held at the anchor (unless trunk_target)
    conservative: bool = False  # energy conserved over a step (the pure SLIP): drop the vy row

    @property
    def n_stance(self) -> int:
        return self.nc + self.nd + 1


#: The numbers of a problem that a constraint bound may be: they change between the cases of
#: one structure without a rebuild (the duty factor's bounds, the relaxed VP mode's tolerance).
PROBLEM_NUMBERS = {
    "duty_min": lambda problem: problem.gait.duty_factor.bounds[0],
    "duty_max": lambda problem: problem.gait.duty_factor.bounds[1],
    "vp_tolerance": lambda problem: problem.vp.tolerance,
}


@dataclass(frozen=True)
class ProblemBound:
    """A constraint bound set by the problem, not by the structure: ``sign`` times the number
    ``quantity`` (a name of ``PROBLEM_NUMBERS``) of each case."""

    quantity: str
    sign: int = 1

    def __post_init__(self):
        if self.quantity not in PROBLEM_NUMBERS or self.sign not in (1, -1):
            raise ValueError(f"ProblemBound({self.quantity!r}, {self.sign}): expected a quantity "
                             f"of {sorted(PROBLEM_NUMBERS)} and a sign of 1 or -1")

    def __neg__(self) -> ProblemBound:
        return ProblemBound(self.quantity, -self.sign)

    def value(self, problem) -> float:
        """The bound's value for ``problem`` (a ``spec.Problem``)."""
        return self.sign * PROBLEM_NUMBERS[self.quantity](problem)


DUTY_MIN, DUTY_MAX = ProblemBound("duty_min"), ProblemBound("duty_max")
VP_TOLERANCE = ProblemBound("vp_tolerance")


@dataclass(frozen=True)
class Block:
    """A labelled constraint block: rows ``start:stop`` of g, one row per ``(node, component)``."""

    name: str
    phase: str
    nodes: tuple
    components: tuple
    start: int
    stop: int
    lower: float | tuple | ProblemBound  # a number, one per component, or set per case
    upper: float | tuple | ProblemBound

    def label(self, row: int) -> str:
        """Physical label of one row: name, phase, node and component."""
        i = row - self.start
        node = self.nodes[i // len(self.components)]
        comp = self.components[i % len(self.components)]
        where = f"{self.phase} node {node}" if node is not None else self.phase
        return f"{self.name}{f'[{comp}]' if comp else ''} ({where})"

    def bounds(self, problem) -> tuple:
        """Lower and upper bounds of the block's rows for ``problem``: each a number (every
        row) or an array (one per row)."""
        return self._rows(self.lower, problem), self._rows(self.upper, problem)

    def _rows(self, bound, problem):
        if isinstance(bound, ProblemBound):
            return bound.value(problem)
        if isinstance(bound, tuple):  # one value per component, repeated over the nodes
            return np.tile(bound, len(self.nodes))
        return bound


@dataclass(frozen=True)
class Layout:
    """Sizes and offsets of the decision-vector blocks (see module docstring)."""

    n_stance: int
    n_u: int
    n_lam: int
    n_peak: int
    free_design: tuple = dp.INTERNAL_NAMES  # the D block's design values, in table order

    @property
    def design_index(self) -> list[int]:
        """Positions of the D block's entries in the table (``dp.INTERNAL_NAMES``)."""
        return [dp.INTERNAL_NAMES.index(name) for name in self.free_design]

    def full_design(self, free_values, fixed) -> np.ndarray:
        """All design values (table order): the D block's ``free_values`` over ``fixed``."""
        out = np.array(fixed, dtype=float)
        out[self.design_index] = free_values
        return out

    @property
    def slices(self) -> dict:
        sizes = {"X": self.n_stance * NX, "T": 3, "D": len(self.free_design), "U": self.n_u,
                 "lam": self.n_lam, "peak": self.n_peak}
        out, start = {}, 0
        for name, size in sizes.items():
            out[name] = slice(start, start + size)
            start += size
        return out

    @property
    def size(self) -> int:
        return list(self.slices.values())[-1].stop

    def unpack(self, w) -> dict:
        """Split a (physical) decision vector into named blocks; X as (n_stance, 6), D the free
        design values only (``full_design`` adds the fixed ones)."""
        w = np.asarray(w, dtype=float).ravel()
        parts = {name: w[s] for name, s in self.slices.items()}
        parts["X"] = parts["X"].reshape(self.n_stance, NX)
        return parts

    def pack(self, X, T, D, U=(), lam=(), peak=()) -> np.ndarray:
        """Inverse of ``unpack``; ``D`` holds all design values (only the free ones are packed)."""
        D = np.asarray(D, float).ravel()[self.design_index]
        return np.concatenate([np.asarray(X, float).ravel(), np.asarray(T, float).ravel(),
                               D, np.asarray(U, float).ravel(),
                               np.asarray(lam, float).ravel(), np.asarray(peak, float).ravel()])


@dataclass(frozen=True)
class NLP:
    """A built transcription: the CasADi problem, its layout, scaling and labelled blocks."""

    key: Key
    layout: Layout
    problem: dict  # {"x", "p", "f", "g"} MX expressions in scaled variables
    scale: np.ndarray  # physical = scale * scaled
    blocks: tuple
    n_params: int
    param_slices: dict
    outputs: ca.Function  # (w scaled, p) -> (duty factor, scaled take-off guards)
    build_time_s: float = 0.0

    def row_label(self, row: int) -> str:
        for block in self.blocks:
            if block.start <= row < block.stop:
                return block.label(row)
        raise IndexError(row)


def state_scale(l0: float, g: float, speed_ref: float) -> np.ndarray:
    """Characteristic magnitudes of the state (m, m, rad, m/s, m/s, rad/s)."""
    v0 = np.sqrt(g * l0)
    return np.array([l0, l0, 1.0, max(speed_ref, v0), v0, np.sqrt(g / l0)])


# the NLP is scaled by nominal magnitudes (not the case's numbers) so its graph is case-independent
NOMINAL_STATE_SCALE = state_scale(1.0, 9.81, 5.0)


#: The stance integrals of the objectives (``objectives.Objective.quadrature``; each computed
#: only when an objective uses it), in the order the shooting intervals integrate them: fixed,
#: because compiled NLP libraries are named by the graph it makes
QUADRATURE_NAMES = ("hip_positive", "hip_absolute", "hip_net", "damper_net", "torque_squared",
                    "leg_absolute")


@dataclass(frozen=True)
class Tableau:
    """An explicit Runge-Kutta method: stage matrix ``a``, weights ``b``, nodes ``c``."""

    a: tuple
    b: tuple
    c: tuple
    order: int

    def step(self, f, z, s, ds, dt):
        """One step of dz/dt = f(z, s) from s (fraction of the interval) to s + ds."""
        k = []
        for i, ci in enumerate(self.c):
            zi = z + dt * sum((aij * kj for aij, kj in zip(self.a[i], k) if aij != 0), 0 * z)
            k.append(f(zi, s + ci * ds))
        return z + dt * sum((bi * ki for bi, ki in zip(self.b, k) if bi != 0), 0 * z)


def _dop853() -> Tableau:
    """Dormand & Prince's 8th-order method (the 12 stages of scipy's DOP853, without its error
    estimators): one step does what ~20 RK4 steps do on a stance phase."""
    from scipy.integrate import DOP853
    n = DOP853.n_stages
    return Tableau(tuple(tuple(float(v) for v in row[:n]) for row in DOP853.A[:n]),
                   tuple(float(v) for v in DOP853.B), tuple(float(v) for v in DOP853.C[:n]), 8)


#: Explicit methods by name; each shooting interval takes ``substeps`` steps of one of them.
INTEGRATORS = {
    "euler": Tableau(((0.0,),), (1.0,), (0.0,), 1),
    "rk2": Tableau(((0.0, 0.0), (0.5, 0.0)), (0.0, 1.0), (0.0, 0.5), 2),
    "rk4": Tableau(((0, 0, 0, 0), (0.5, 0, 0, 0), (0, 0.5, 0, 0), (0, 0, 1.0, 0)),
                   (1 / 6, 1 / 3, 1 / 3, 1 / 6), (0.0, 0.5, 0.5, 1.0), 4),
    "rk8": _dop853(),
}


def _interval_function(model, integrator: str, substeps: int, exact: bool, quadratures: tuple,
                       vp_base: bool = False) -> ca.Function:
    """One shooting interval: (X, u0, u1, h, D, P0) -> (X_end, quadratures, interior substep
    states).

    The design values ``D`` (decision variables) and the other model parameters ``P0`` (NLP
    parameters) are separate inputs so that derivatives are taken with respect to ``D`` only.
    The hip torque is the exact VP torque, or linear in time between the node values u0, u1
    (plus the VP torque with ``vp_base``: the ``free`` mode's torque, which holds every VP
    torque at u = 0). ``quadratures`` are names from ``QUADRATURE_NAMES`` (|.| and max(., 0)
    smoothed).
    """
    X, u0, u1, h = ca.SX.sym("X", NX), ca.SX.sym("u0"), ca.SX.sym("u1"), ca.SX.sym("h")
    D, P0 = ca.SX.sym("D", len(dp.INTERNAL_NAMES)), ca.SX.sym("P0", NP)
    P = with_design(P0, D)
    # smoothing of |P_hip| and its positive part: 1e-3 of m g sqrt(g l0) (W)
    delta = 1e-3 * P[PARAM_INDEX["mass"]] * P[PARAM_INDEX["gravity"]] * ca.sqrt(
        P[PARAM_INDEX["gravity"]] * P[PARAM_INDEX["leg_rest_length"]])

    def f(z, s):
        Xs = z[:NX]
        tau = model.vp_torque(Xs, P) if exact else u0 + (u1 - u0) * s
        if vp_base:
            tau = tau + model.vp_torque(Xs, P)
        rhs = model.stance_rhs(Xs, tau, P)
        if not quadratures:
            return rhs
        power = model.powers(Xs, tau, P)
        at = objectives.StancePower(hip=power[2], leg=power[0] + power[1], damper=power[1],
                                    torque=tau, abs=lambda x: ca.sqrt(x**2 + delta**2))
        return ca.vertcat(rhs, *[objectives.QUADRATURES[q].integrand(at) for q in quadratures])

    step = INTEGRATORS[integrator].step
    z, interior = ca.vertcat(X, ca.SX.zeros(len(quadratures))), []
    for i in range(substeps):
        z = step(f, z, i / substeps, 1 / substeps, h / substeps)
        if i < substeps - 1:
            interior.append(z[:NX])
    inner = ca.horzcat(*interior) if interior else ca.SX.zeros(NX, 0)
    # P0 holds NLP parameters only: no derivatives with respect to it are ever needed
    return ca.Function("interval", [X, u0, u1, h, D, P0], [z[:NX], z[NX:], inner],
                       {"is_diff_in": [True] * 5 + [False]})


def with_design(P0, D):
    """The model parameter vector ``P0`` with its design entries replaced by ``D``."""
    return ca.vertcat(*[D[dp.INTERNAL_NAMES.index(name)] if name in dp.INTERNAL_NAMES else P0[i]
                        for i, name in enumerate(PARAM_NAMES)])


#: the objectives (name -> ``objectives.Objective``): NLP expression, quadrature, integrand
OBJECTIVE_REGISTRY = objectives.REGISTRY



def _flight_clearance_fractions(n: int) -> np.ndarray:
    return np.arange(1, n + 1) / (n + 1)


class Constraints:
    """The constraint vector g under construction: labelled blocks appended in row order."""

    def __init__(self):
        self.blocks: list[Block] = []
        self.rows: list = []  # one MX column per block
        self.size = 0

    def add(self, name: str, phase: str, nodes, components, expr, lower, upper) -> None:
        """Append ``expr`` (one row per ``(node, component)``, node-major) as a labelled block
        with the bounds ``lower``, ``upper`` (see ``Block``)."""
        expr = ca.vec(expr)
        self.rows.append(expr)
        block = Block(name, phase, tuple(nodes), tuple(components), self.size,
                      self.size + int(expr.numel()), lower, upper)
        if len(block.nodes) * len(block.components) != block.stop - block.start:
            raise AssertionError(f"block {name}: labels do not cover its "
                                 f"{block.stop - block.start} rows")
        self.blocks.append(block)
        self.size = block.stop

    def g(self):
        return ca.vertcat(*self.rows)


@dataclass(frozen=True)
class Symbols:
    """What every builder reads: the structure, its model, the symbols ``w`` (scaled decision
    vector) and ``p`` (NLP parameters) and the physical quantities made of them."""

    key: Key
    model: object
    layout: Layout
    param_slices: dict
    w: ca.MX
    p: ca.MX
    X: ca.MX  # stance states, column k = node k
    Tc: ca.MX  # compression, decompression and flight durations (s)
    Td: ca.MX
    Tf: ca.MX
    D: ca.MX  # all design values (table order): the free ones variables
    U: ca.MX | None  # hip torque at the stance nodes (non-exact VP modes)
    lam: ca.MX | None  # take-off guard multipliers (MPCC)
    peak: ca.MX | None  # epigraph of the peak hip torque
    P0: ca.MX  # model parameters (NLP parameters)
    P: ca.MX  # model parameters with the design values D
    speed: ca.MX
    l0: ca.MX
    mg: ca.MX
    v0: ca.MX

    @property
    def exact(self) -> bool:
        return self.key.vp_mode == "exact"

    @property
    def free(self) -> bool:
        return self.key.vp_mode == "free"

    @property
    def n_s(self) -> int:
        return self.key.n_stance

    def param(self, name: str):
        """The NLP parameter ``name`` (of NLP_PARAMS)."""
        return self.p[self.param_slices[name]]


def _param_slices(key: Key) -> dict:
    """Where each entry of NLP_PARAMS is in the NLP parameter vector."""
    n_tgt = len(objectives.TARGET_NAMES)
    sizes = {"speed": 1, "anchor_pitch": 1, "mpcc_epsilon": 1, "w_objectives": len(key.objectives),
             "targets": n_tgt, "target_mask": n_tgt, "model": NP, "design": len(dp.INTERNAL_NAMES)}
    out, start = {}, 0
    for name in NLP_PARAMS:
        out[name] = slice(start, start + sizes[name])
        start += sizes[name]
    return out


def _symbols(key: Key) -> Symbols:
    """The decision variables and parameters of a structure (module docstring's layout)."""
    exact, n_s = key.vp_mode == "exact", key.n_stance
    layout = Layout(n_stance=n_s, n_u=0 if exact else n_s, n_lam=3 if key.takeoff == "mpcc" else 0,
                    n_peak=1 if "peak_hip_torque" in key.objectives else 0,
                    free_design=key.free_design)
    param_slices = _param_slices(key)
    p = ca.MX.sym("p", list(param_slices.values())[-1].stop)
    w = ca.MX.sym("w", layout.size)
    # scaling uses nominal magnitudes (not the case's numbers) so the graph is case-independent
    wp = w * ca.DM(nominal_scale(layout))
    sl = layout.slices
    X = ca.reshape(wp[sl["X"]], NX, n_s)
    Tc, Td, Tf = wp[sl["T"]][0], wp[sl["T"]][1], wp[sl["T"]][2]
    # design values: the free ones are decision variables, the fixed ones NLP parameters (so
    # that no derivative is ever taken with respect to them)
    D_free, D_fixed = wp[sl["D"]], p[param_slices["design"]]
    D = ca.vertcat(*[D_free[key.free_design.index(name)] if name in key.free_design else D_fixed[i]
                     for i, name in enumerate(dp.INTERNAL_NAMES)])
    U = wp[sl["U"]] if not exact else None
    lam = wp[sl["lam"]] if key.takeoff == "mpcc" else None
    peak = wp[sl["peak"]] if layout.n_peak else None
    P0 = p[param_slices["model"]]
    P = with_design(P0, D)
    speed = p[param_slices["speed"]]
    mass, l0 = P[PARAM_INDEX["mass"]], P[PARAM_INDEX["leg_rest_length"]]
    g = P[PARAM_INDEX["gravity"]]
    return Symbols(key=key, model=build_model(key.structure), layout=layout,
                   param_slices=param_slices, w=w, p=p, X=X, Tc=Tc, Td=Td, Tf=Tf, D=D, U=U,
                   lam=lam, peak=peak, P0=P0, P=P, speed=speed, l0=l0, mg=mass * g,
                   v0=ca.sqrt(g * l0))


def _quadrature_names(objectives: tuple) -> tuple:
    """The stance integrals (QUADRATURE_NAMES order) that the ``objectives`` read."""
    used = {OBJECTIVE_REGISTRY[name].quadrature for name in objectives}
    return tuple(q for q in QUADRATURE_NAMES if q in used)


@lru_cache(maxsize=64)
def interval_of(key: Key) -> ca.Function:
    """The shooting interval function of a structure (``_interval_function``; built once per
    process: the NLP and the name of its compiled library both need it)."""
    return _interval_function(build_model(key.structure), key.integrator, key.substeps,
                              key.vp_mode == "exact", _quadrature_names(key.objectives),
                              key.vp_mode == "free")


def _shooting(s: Symbols, con: Constraints, intervals=None) -> tuple:
    """Continuity over compression and decompression; returns the stance integrals (summed)
    and the states at the interior substeps. ``intervals(n)`` evaluates the n intervals (the
    interval function's ``map`` unless given: ``build_nlp_with``)."""
    key, n_s = s.key, s.n_s
    intervals = intervals or interval_of(key).map
    h = ca.vertcat(ca.repmat(s.Tc / key.nc, key.nc, 1), ca.repmat(s.Td / key.nd, key.nd, 1)).T
    u0 = s.U[:-1].T if not s.exact else ca.MX.zeros(1, n_s - 1)
    u1 = s.U[1:].T if not s.exact else ca.MX.zeros(1, n_s - 1)
    X_end, Q, X_inner = intervals(n_s - 1)(s.X[:, :-1], u0, u1, h, ca.repmat(s.D, 1, n_s - 1),
                                           ca.repmat(s.P0, 1, n_s - 1))
    xs = ca.DM(NOMINAL_STATE_SCALE)
    gaps = (X_end - s.X[:, 1:]) / ca.repmat(xs, 1, n_s - 1)
    con.add("continuity", "compression", range(key.nc), STATE_NAMES, gaps[:, :key.nc], 0, 0)
    con.add("continuity", "decompression", range(key.nc, n_s - 1), STATE_NAMES,
            gaps[:, key.nc:], 0, 0)
    return ca.sum2(Q), X_inner


def _touchdown(s: Symbols, con: Constraints):
    """The foot on the ground at the touch-down leg angle, moving down; returns the TD state."""
    X_td = s.X[:, 0]
    con.add("touchdown_geometry", "compression", [0], ("x", "y"),
            (X_td[0:2] - touchdown_position(X_td[2], s.P)) / s.l0, 0, 0)
    foot_vy = X_td[4] - s.P[PARAM_INDEX["hip_to_com"]] * ca.cos(X_td[2]) * X_td[5]
    con.add("descending_at_touchdown", "compression", [0], ("",), foot_vy / s.v0, -ca.inf, 0)
    return X_td


def _stance_torques(s: Symbols) -> list:
    """The hip torque at every stance node: the exact VP torque, the free one plus the VP
    torque (``free``), or the free one."""
    model, X, P, U = s.model, s.X, s.P, s.U
    return [model.vp_torque(X[:, k], P) if s.exact else
            U[k] + model.vp_torque(X[:, k], P) if s.free else U[k] for k in range(s.n_s)]


def _stance_guards(s: Symbols, con: Constraints, taus: list):
    """Compression descending to midstance, the take-off guards (leg length, apex, GRF) kept
    positive inside the stance, a minimum decompression time; returns the scaled guards
    (3 x nodes: leg length / l0, vy / v0, GRF_y / (m g) or the exact mode's GRF factor)."""
    key, model, X, P, n_s = s.key, s.model, s.X, s.P, s.n_s
    guard = []
    for k in range(n_s):
        gk = model.guards(X[:, k], taus[k], P)
        g3 = (model.grf_guard_factor(X[:, k], P) / P[PARAM_INDEX["leg_stiffness"]] if s.exact
              else gk[2] / s.mg)
        guard.append(ca.vertcat(gk[0] / s.l0, gk[1] / s.v0, g3))
    guard = ca.horzcat(*guard)
    con.add("compression_descending", "compression", range(1, key.nc), ("vy",),
            guard[1, 1:key.nc], -ca.inf, 0)
    con.add("midstance", "compression", [key.nc], ("vy",), guard[1, key.nc], 0, 0)
    con.add("guard_leg_length", "stance", range(1, n_s - 1), ("",), guard[0, 1:n_s - 1], 0,
            ca.inf)
    grf_floor = 0.0 if s.exact else GRF_MARGIN
    con.add("guard_grf", "stance", [0], ("",), guard[2, 0], 0, ca.inf)
    con.add("guard_grf", "stance", range(1, n_s - 1), ("",), guard[2, 1:n_s - 1], grf_floor,
            ca.inf)
    con.add("guard_apex", "decompression", range(key.nc + 1, n_s - 1), ("",),
            guard[1, key.nc + 1:n_s - 1], 0, ca.inf)
    con.add("decompression_min_duration", "decompression", [None], ("",),
            (s.Td - MIN_DECOMPRESSION_RATIO * s.Tc) / 0.1, 0, ca.inf)
    return guard


def _guards_between_nodes(s: Symbols, con: Constraints, X_inner) -> None:
    """A free torque can make GRF_y dip between nodes: with substeps, hold the leg-length and
    GRF guards at every substep too (non-exact VP modes)."""
    if s.exact or s.key.substeps == 1:
        return
    model, P, U, S = s.model, s.P, s.U, s.key.substeps
    inner_rows = []
    for k in range(s.n_s - 1):
        for i in range(1, S):
            Xi = X_inner[:, k * (S - 1) + i - 1]
            tau_i = U[k] + (U[k + 1] - U[k]) * i / S + (model.vp_torque(Xi, P) if s.free else 0)
            gi = model.guards(Xi, tau_i, P)
            inner_rows.append(ca.vertcat(gi[0] / s.l0, gi[2] / s.mg))
    con.add("guards_between_nodes", "stance", [k for k in range(s.n_s - 1) for _ in range(1, S)],
            ("leg_length", "grf"), ca.horzcat(*inner_rows), (0.0, GRF_MARGIN), ca.inf)


def _takeoff(s: Symbols, con: Constraints, guard):
    """Take-off: the key's guard reaches zero (the others stay >= 0), or the MPCC (every guard
    >= 0, multipliers summing to 1, relaxed complementarity); returns the take-off guards."""
    g_to, node = guard[:, s.n_s - 1], [s.n_s - 1]
    if s.key.takeoff == "mpcc":
        con.add("takeoff_guards", "decompression", node, GUARD_NAMES, g_to, 0, ca.inf)
        con.add("takeoff_multipliers_sum", "decompression", node, ("",), ca.sum1(s.lam) - 1, 0, 0)
        con.add("takeoff_complementarity", "decompression", node, GUARD_NAMES,
                s.lam * g_to - s.param("mpcc_epsilon"), -ca.inf, 0)
    else:
        j = GUARD_NAMES.index(s.key.takeoff)
        con.add(f"takeoff_{s.key.takeoff}", "decompression", node, ("",), g_to[j], 0, 0)
        others = [i for i in range(3) if i != j]
        con.add("takeoff_other_guards", "decompression", node,
                tuple(GUARD_NAMES[i] for i in others), g_to[others], 0, ca.inf)
    return g_to


def _vp(s: Symbols, con: Constraints) -> None:
    """Where the VP torque is part of the torque (exact, free), keep it away from its
    singularity; with a free torque, focus the GRF on the VP (constraint, relaxed)."""
    model, X, P, n_s = s.model, s.X, s.P, s.n_s
    if s.exact or s.free:
        margin = []
        for k in range(n_s):
            wv = model.vp_point(X[:, k], P)
            e = model.kinematics(X[:, k], P)[0]
            margin.append(ca.dot(wv, e) / (ca.norm_2(wv) * ca.norm_2(e)))
        con.add("vp_singularity_margin", "stance", range(n_s), ("",), ca.horzcat(*margin),
                VP_MARGIN, ca.inf)
        return
    focus = ca.horzcat(*[model.focus_residual(X[:, k], s.U[k], P) for k in range(n_s)])
    if s.key.vp_mode == "constraint":
        con.add("vp_focus", "stance", range(n_s), ("",), focus, 0, 0)
    else:
        con.add("vp_focus", "stance", range(n_s), ("",), focus, -VP_TOLERANCE, VP_TOLERANCE)


def _flight_and_periodicity(s: Symbols, con: Constraints, X_td) -> tuple:
    """Ballistic flight with the foot above ground, the average speed, the touch-down state
    repeated after the step; returns the take-off state and the step time."""
    key, model, P, l0 = s.key, s.model, s.P, s.l0
    X_to = s.X[:, s.n_s - 1]
    X_next = model.flight(X_to, s.Tf, P)
    step_time = s.Tc + s.Td + s.Tf
    clearance = [model.foot_height(model.flight(X_to, f * s.Tf, P), P) / l0
                 for f in _flight_clearance_fractions(key.flight_samples)]
    con.add("foot_clearance", "flight", range(1, key.flight_samples + 1), ("",),
            ca.vertcat(*clearance), 0, ca.inf)
    period = (X_next - X_td) / ca.DM(NOMINAL_STATE_SCALE)
    con.add("average_speed", "flight", [None], ("",),
            (X_next[0] - X_td[0] - s.speed * step_time) / l0, 0, 0)
    # with a world-frame VP, J omega + m r_VP vx is conserved over the step, so the pitch-rate row
    # repeats the vx row and the TD pitch is free: drop the row and anchor the pitch instead
    # without damping and hip torque (the pure SLIP) the energy is conserved too, so periodic y
    # and vx make vy periodic (its sign is fixed by descending_at_touchdown): drop that row too
    rows = [i for i in (1, 2, 3, 4, 5)
            if not (i == 5 and key.neutral_pitch or i == 4 and key.conservative)]
    con.add("periodicity", "flight", [None], tuple(STATE_NAMES[i] for i in rows), period[rows],
            0, 0)
    return X_to, step_time


def _gait_targets(s: Symbols, con: Constraints, X_td, X_to, step_time) -> tuple:
    """The touch-down pitch anchor or the mean trunk angle, the duty factor's bounds; returns
    the mean pitch over the step (trapezoid in stance, exact in flight) and the duty factor."""
    key, Tc, Td, Tf = s.key, s.Tc, s.Td, s.Tf
    hs = ca.vertcat(ca.repmat(Tc / key.nc, key.nc, 1), ca.repmat(Td / key.nd, key.nd, 1))
    phi = s.X[2, :].T
    mean_pitch = (ca.dot(hs, (phi[:-1] + phi[1:]) / 2)
                  + Tf * (X_to[2] + X_to[5] * Tf / 2)) / step_time
    if key.anchor_pitch and not key.trunk_target:
        con.add("pitch_anchor", "compression", [0], ("phi",), X_td[2] - s.param("anchor_pitch"),
                0, 0)
    elif key.trunk_target:
        con.add("mean_trunk_angle", "stance", [None], ("",),
                mean_pitch - s.param("anchor_pitch"), 0, 0)
    duty = (Tc + Td) / step_time
    if key.duty:
        con.add("duty_factor", "stance", [None], ("",), duty, DUTY_MIN, DUTY_MAX)
    return mean_pitch, duty


def _objective(s: Symbols, con: Constraints, taus: list, quad, mean_pitch, duty, step_time):
    """The weighted objectives (the peak torque's epigraph rows appended to ``con``) and, for
    a free torque, a small penalty on its jumps between nodes."""
    mg, l0, P, peak = s.mg, s.l0, s.P, s.peak
    forces = [s.model.grf(s.X[:, k], taus[k], P)[0] for k in range(s.n_s)]
    grf_y = ca.vertcat(*[f[1] for f in forces]) / mg
    sharp = 50.0
    peak_grf = ca.log(ca.sum1(ca.exp(sharp * (grf_y - ca.mmax(grf_y))))) / sharp + ca.mmax(grf_y)
    if peak is not None:
        tau_vec = ca.vertcat(*taus)
        con.add("peak_hip_torque_epigraph", "stance", range(s.n_s), ("above", "below"),
                ca.vertcat(peak - tau_vec.T, peak + tau_vec.T) / (mg * l0), 0, ca.inf)
    targets = s.param("targets")
    measured = ca.vertcat(duty, cv.alpha_to_leg_deg(P[PARAM_INDEX["touchdown_alpha"]]),
                          cv.pitch_to_trunk_deg(mean_pitch), peak_grf)
    dev = s.param("target_mask") * (measured - targets) / ca.DM(objectives.TARGET_SCALES)
    step_length = s.speed * step_time
    quad_names = _quadrature_names(s.key.objectives)
    terms = dict(zip(quad_names, ca.vertsplit(quad)) if quad_names else (),
                 mgL=mg * step_length, mgl0=mg * l0, step_time=step_time,
                 peak=peak if peak is not None else ca.mmax(ca.fabs(ca.vertcat(*taus))),
                 target_lsq=ca.sumsqr(dev))
    weights = s.param("w_objectives")
    values = [OBJECTIVE_REGISTRY[name].nlp(terms) for name in s.key.objectives]
    f = sum(weights[i] * v for i, v in enumerate(values)) if values else ca.MX(0)
    if not s.exact:
        # a small penalty on torque jumps between nodes keeps the free-torque optimum smooth
        # (otherwise bang-bang, grazing GRF_y = 0), so that it can be re-simulated and certified
        f = f + TORQUE_SMOOTHING * ca.sumsqr(ca.diff(s.U) / (mg * l0)) * s.n_s
    return f


@lru_cache(maxsize=64)
def build_nlp(key: Key) -> NLP:
    """Build the NLP of one structure (cached: each structure is built once per process)."""
    return build_nlp_with(key)


def build_nlp_with(key: Key, intervals=None) -> NLP:
    """The NLP of ``key``, a sequence of builders, each appending its labelled constraint blocks
    in row order; ``intervals(n)``: what evaluates the n shooting intervals (default: the
    interval function's ``map``; the compiled path puts its library's functions there)."""
    t0 = time.perf_counter()
    s = _symbols(key)
    con = Constraints()
    quad, X_inner = _shooting(s, con, intervals)
    X_td = _touchdown(s, con)
    taus = _stance_torques(s)
    guard = _stance_guards(s, con, taus)
    _guards_between_nodes(s, con, X_inner)
    g_to = _takeoff(s, con, guard)
    _vp(s, con)
    X_to, step_time = _flight_and_periodicity(s, con, X_td)
    mean_pitch, duty = _gait_targets(s, con, X_td, X_to, step_time)
    f = _objective(s, con, taus, quad, mean_pitch, duty, step_time)
    outputs = ca.Function("outputs", [s.w, s.p], [duty, g_to], ["w", "p"],
                          ["duty", "takeoff_guards"])
    return NLP(key=key, layout=s.layout, problem={"x": s.w, "p": s.p, "f": f, "g": con.g()},
               scale=nominal_scale(s.layout), blocks=tuple(con.blocks), n_params=s.p.numel(),
               param_slices=s.param_slices, outputs=outputs,
               build_time_s=time.perf_counter() - t0)


def nominal_scale(layout: Layout) -> np.ndarray:
    """Scale of every decision variable (physical = scale * scaled), fixed per structure."""
    parts = {
        "X": np.tile(NOMINAL_STATE_SCALE, layout.n_stance),
        "T": np.full(3, 0.1),
        "D": np.array([p.scale for p in dp.DESIGN])[layout.design_index],
        "U": np.full(layout.n_u, 100.0),
        "lam": np.ones(layout.n_lam),
        "peak": np.full(layout.n_peak, 100.0),
    }
    return np.concatenate([parts[name] for name in layout.slices])
