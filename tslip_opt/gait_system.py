"""The square gait NLP of a problem as F(u, lambda) = 0 for continuation (``arclength``): F the
NLP's equality rows with the take-off guard held fixed (inequalities and bounds are checked by
the certificate, not imposed), u the free decision variables (the NLP's scaled units), lambda
one numeric problem key (``PARAMETERS``, in its YAML units) that the NLP takes as a parameter
or as the bound of an equality row (the duty-factor target)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from . import design_parameters as dp
from . import solver as sv
from .arclength import SquareSystem
from .codegen import library as compiled_library
from .errors import SpecError, TslipError
from .iterate import Iterate
from .model import PARAM_NAMES
from .spec import CONTINUATION_PARAMETERS
from .transcription import Key, build_nlp

#: characteristic sizes of the continuation parameters that are not design parameters (the
#: design parameters': their table entries' ``file_scale``), in the key's units
_OTHER_SCALES = {"gait.speed": 1.0, "gait.duty_factor.target": 0.05, "model.hip_to_com": 0.1}
_DESIGN_BY_PATH = {p.path: p for p in dp.DESIGN}
#: the NLP's blocks of take-off guard inequalities (at the nodes, between them with substeps,
#: and at take-off): the rows a guard switch shows in
GUARD_BLOCKS = ("guard_", "guards_between_nodes", "takeoff_other_guards")
#: continuation parameters (``spec.CONTINUATION_PARAMETERS``): dotted key -> (its ``free``
#: entry, which must be unset, or None; characteristic size in the key's units, which weighs
#: it in the arclength norm like the NLP's nominal scale of the same quantity)
PARAMETERS = {
    key: (
        (_DESIGN_BY_PATH[key].name, _DESIGN_BY_PATH[key].file_scale)
        if key in _DESIGN_BY_PATH
        else (None, _OTHER_SCALES[key])
    )
    for key in CONTINUATION_PARAMETERS
}


def parameter_value(problem, key: str) -> float:
    """The value of the continuation parameter ``key`` in ``problem``; a ``SpecError`` naming
    it and the allowed keys when it is not one the NLP takes as a number."""
    allowed = ", ".join(PARAMETERS)
    if key not in PARAMETERS:
        raise SpecError(f"--parameter `{key}` cannot be continued; allowed: {allowed}")
    free = PARAMETERS[key][0]
    if free is not None and getattr(problem.free, free) is not None:
        raise SpecError(
            f"--parameter `{key}` is a free design variable of this problem "
            f"(free.{free}); fix it to continue in it"
        )
    value = problem.resolved()
    for part in key.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    if not isinstance(value, (int, float)):
        raise SpecError(
            f"--parameter `{key}` has no number in this problem ({value!r}); allowed: {allowed}"
        )
    return float(value)


@lru_cache(maxsize=16)
def _derivatives(key: Key) -> ca.Function:
    """(x, p) -> (g, dg/dx, dg/dp) of one NLP structure (CasADi graph, built once)."""
    nlp = build_nlp(key).problem
    x, p, g = nlp["x"], nlp["p"], nlp["g"]
    return ca.Function("gait_derivatives", [x, p], [g, ca.jacobian(g, x), ca.jacobian(g, p)])


#: the central-difference step of dF/dlambda on a compiled library, relative to the key's
#: characteristic size (its error on the 4 m/s VPA in vp.radius: 7e-11 at 1e-4, 7e-9 at 1e-6,
#: of |dF/dlambda| 0.18: rounding dominates below 1e-4)
COMPILED_DIFFERENCE = 1e-4


def _difference_along(key: Key, library: str | None, x, p, dp, h: float) -> np.ndarray:
    """dg/dp . dp by a central difference of IPOPT's ``nlp_g`` (step ``h``), on ``library``
    (None: CasADi's graph)."""
    g_of = sv._nlp_function(key, library, "nlp_g")
    ahead, behind = (np.asarray(g_of(x, p + s * h * dp)).ravel() for s in (1, -1))
    return (ahead - behind) / (2 * h)


def _compiled_derivatives(key: Key, library: str, x, p, dp, h: float):
    """(g, dense dg/dx, dg/dp . dp) from the compiled library: IPOPT's ``nlp_jac_g`` and a
    central difference of ``nlp_g`` along ``dp`` (the library holds no dg/dp)."""
    g, gx = sv._constraint_jacobian(key, library)(x, p)
    return g, gx, _difference_along(key, library, x, p, dp, h)


def _posed_numbers(problem, takeoff: str, start: Iterate):
    """(structure key, bounds, scaled start vector, NLP parameters) of a problem."""
    key, _, bounds, x0, p = sv._posed(problem, takeoff, start)
    return key, bounds, x0, p


@dataclass(frozen=True)
class GaitSystem:
    """The square gait system of ``problem`` in the parameter ``key`` near ``lam0``. The NLP
    parameters and the equality rows' right-hand side are affine in lambda (``p0 + (lambda -
    lam0) dp``, checked on construction), so dF/dlambda is exact."""

    problem: object
    key: str
    takeoff: str
    nlp_key: Key
    lam0: float
    free: np.ndarray  # indices of the free decision variables (u)
    eq: np.ndarray  # indices of the equality rows (F)
    x_base: np.ndarray  # the scaled decision vector, fixed entries included
    p0: np.ndarray
    dp: np.ndarray
    b0: np.ndarray  # right-hand side of the equality rows at lam0
    db: np.ndarray
    guard_rows: np.ndarray  # rows of the take-off guards' inequalities (>= guard_lower)
    guard_lower: np.ndarray
    #: the structure's compiled library (None: CasADi's graph; "": IPOPT's functions on it)
    library: str | None = None
    #: the last ``evaluate``: (u, lambda) -> its result (the corrector's last point is also
    #: where the tangent and the orientation are taken)
    last: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def problem_at(self, lam: float):
        """The validated problem with the parameter at ``lam``."""
        return self.problem.replace({self.key: float(lam)})

    def x_of(self, u: np.ndarray) -> np.ndarray:
        """The scaled decision vector with the free variables ``u``."""
        x = self.x_base.copy()
        x[self.free] = u
        return x

    def vectors(self, u) -> tuple[np.ndarray]:
        """The scaled decision vector of each stride (one; ``period_two``'s system has two)."""
        return (self.x_of(u),)

    def evaluate(self, u, lam):
        """F, dF/du, dF/dlambda at (``u``, ``lam``) (``_evaluate``), the last result kept for
        the next call at the same point (read-only arrays)."""
        key = (np.asarray(u, float).tobytes(), float(lam))
        if key not in self.last:
            self.last.clear()
            self.last[key] = self._evaluate(u, lam)
            for a in self.last[key]:
                a.flags.writeable = False
        return self.last[key]

    def _evaluate(self, u, lam):
        """F, dF/du, dF/dlambda at (``u``, ``lam``). On a compiled library: its g and dg/dx,
        and dF/dlambda a central difference (``COMPILED_DIFFERENCE``). On the graph
        dF/dlambda is CasADi's, except where lambda moves a model entry that is not a design
        value: the shooting intervals take those without derivatives
        (``transcription._interval_function``), so there it is a central difference (step
        1e-6 of the key's characteristic size)."""
        x, p = self.x_of(u), self.p0 + (lam - self.lam0) * self.dp
        if self.library is not None:
            h = COMPILED_DIFFERENCE * PARAMETERS[self.key][1]
            g, gx, gp = _compiled_derivatives(self.nlp_key, self.library, x, p, self.dp, h)
            F = g[self.eq] - (self.b0 + (lam - self.lam0) * self.db)
            return F, gx[np.ix_(self.eq, self.free)], gp[self.eq] - self.db
        g, gx, gp = (np.asarray(v) for v in _derivatives(self.nlp_key)(x, p))
        F = g.ravel()[self.eq] - (self.b0 + (lam - self.lam0) * self.db)
        if self.exact_dp:
            Fp = gp[self.eq] @ self.dp - self.db
        else:
            h = 1e-6 * PARAMETERS[self.key][1]
            Fp = _difference_along(self.nlp_key, None, x, p, self.dp, h)[self.eq] - self.db
        return F, gx[np.ix_(self.eq, self.free)], Fp

    def guards(self, u, lam) -> np.ndarray:
        """The take-off guards' inequality rows at (``u``, ``lam``) less their lower bounds
        (>= 0 inside; the fixed guard's own row is an equality, not among them)."""
        p = self.p0 + (lam - self.lam0) * self.dp
        g = np.asarray(sv._nlp_function(self.nlp_key, self.library, "nlp_g")(self.x_of(u), p))
        return g.ravel()[self.guard_rows] - self.guard_lower

    def guard_label(self, i: int) -> str:
        """The physical label of guard row ``i`` (e.g. ``takeoff_other_guards[grf] (...)``)."""
        return build_nlp(self.nlp_key).row_label(int(self.guard_rows[i]))

    @property
    def exact_dp(self) -> bool:
        """Does lambda move only NLP parameters that CasADi differentiates (not a model entry
        outside the design values)?"""
        model = build_nlp(self.nlp_key).param_slices["model"]
        plain = [model.start + i for i, n in enumerate(PARAM_NAMES) if n not in dp.INTERNAL_NAMES]
        return not np.any(self.dp[plain])

    def iterate(self, u, lam) -> Iterate:
        """The gait of (``u``, ``lam``) in physical units (as ``solve`` reads a solved point)."""
        nlp = build_nlp(self.nlp_key)
        parts = nlp.layout.unpack(self.x_of(u) * nlp.scale)
        D = nlp.layout.full_design(parts["D"], dp.vector(self.problem_at(lam)))
        return Iterate(
            X=parts["X"],
            T=parts["T"],
            D=D,
            nc=self.nlp_key.nc,
            U=parts["U"] if nlp.layout.n_u else None,
            takeoff=self.takeoff,
        )

    @property
    def u0(self) -> np.ndarray:
        """The free variables of the start gait."""
        return self.x_base[self.free]

    def square(self) -> SquareSystem:
        """The ``arclength`` form (lambda weighed by the key's characteristic size)."""
        return SquareSystem(self.evaluate, PARAMETERS[self.key][1])


def gait_system(problem, key: str, takeoff: str, start: Iterate) -> GaitSystem:
    """The square gait system of ``problem`` (take-off guard ``takeoff`` held fixed) in the
    parameter ``key``, at the gait ``start``. A ``TslipError`` if the NLP is not square (an
    objective left to optimise: continuing its KKT system is not supported)."""
    lam0 = parameter_value(problem, key)
    dof = sv.degrees_of_freedom_of(problem, takeoff)
    if dof != 0:
        raise TslipError(
            f"continuation needs a square gait NLP (nothing left to optimise); this "
            f"one has {dof} degrees of freedom: fix design variables or impose a "
            f"duty-factor target (continuing the KKT system is not supported)"
        )
    h = PARAMETERS[key][1] * 1e-2
    posed = [
        _posed_numbers(problem.replace({key: lam0 + k * h}), takeoff, start) for k in (0, 1, 2)
    ]
    if len({pz[0] for pz in posed}) != 1:
        raise TslipError(
            f"the NLP structure changes with `{key}` at {lam0:g}: start the "
            f"continuation away from that value"
        )
    nlp_key, (lbx, ubx, lbg, ubg), x0, p0 = posed[0]
    eq = np.flatnonzero(lbg == ubg)
    ps, bs = [pz[3] for pz in posed], [pz[1][2][eq] for pz in posed]
    for values in (ps, bs):
        if not np.allclose(values[2] - 2 * values[1] + values[0], 0.0, atol=1e-9):
            raise TslipError(f"the NLP's numbers are not affine in `{key}`")
    guard_rows = np.array(
        [
            i
            for b in build_nlp(nlp_key).blocks
            if b.name.startswith(GUARD_BLOCKS)
            for i in range(b.start, b.stop)
        ],
        dtype=int,
    )
    return GaitSystem(
        problem=problem,
        key=key,
        takeoff=takeoff,
        nlp_key=nlp_key,
        lam0=lam0,
        free=np.flatnonzero(lbx < ubx),
        eq=eq,
        x_base=x0,
        p0=p0,
        dp=(ps[1] - ps[0]) / h,
        b0=bs[0],
        db=(bs[1] - bs[0]) / h,
        guard_rows=guard_rows,
        guard_lower=lbg[guard_rows],
        library=compiled_library(nlp_key),
    )
