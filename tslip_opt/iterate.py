"""The NLP's results in physical units: a point of the decision space (``Iterate``) and one
solver run (``RawSolve``). NumPy only, so that saved results can be read without CasADi."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .transcription import Key


@dataclass(frozen=True)
class Iterate:
    """A point of the decision space in physical units (see ``transcription`` layout)."""

    X: np.ndarray  # (n_stance, 6) node states; node ``nc`` is midstance
    T: np.ndarray  # phase durations (s)
    D: np.ndarray  # design values, internal units (design_parameters order)
    nc: int  # compression intervals
    U: np.ndarray | None = None  # hip torque at nodes (N m), non-exact modes
    takeoff: str | None = None  # take-off guard of the gait this came from, if known

    def resampled(self, nc: int, nd: int) -> Iterate:
        """The same trajectory on other node counts (linear in phase-normalised time)."""
        nd0 = len(self.X) - 1 - self.nc

        def remap(values):
            values = np.asarray(values, dtype=float).reshape(len(self.X), -1)
            comp, dec = values[:self.nc + 1], values[self.nc:]
            out = [np.column_stack([np.interp(np.linspace(0, 1, n + 1), np.linspace(0, 1, n0 + 1),
                                              part[:, j]) for j in range(part.shape[1])])
                   for part, n0, n in ((comp, self.nc, nc), (dec, nd0, nd))]
            return np.vstack([out[0], out[1][1:]])

        U = None if self.U is None else remap(self.U).ravel()
        return replace(self, X=remap(self.X), U=U, nc=nc)


@dataclass(frozen=True)
class RawSolve:
    """One IPOPT run: solution in physical units and what IPOPT said."""

    key: Key | None  # the NLP structure solved; None when read back from a file
    iterate: Iterate
    objective: float
    converged: bool
    ipopt_status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    violations: tuple  # ((label, amount), ...) largest first, scaled units
    lam: tuple | None = None  # MPCC multipliers
    takeoff_guards: tuple = ()  # scaled guard values at take-off
    duty_factor: float = math.nan
    history: tuple = ()  # ((step name, ipopt status, iterations), ...)
    compiled: bool = False  # the solver evaluated the compiled library (codegen), not the graph
    hessian: str = "exact"  # IPOPT's hessian_approximation ("none": Newton)
    method: str = "ipopt"  # "ipopt", or "newton" (a square NLP from a neighbour, see solve_newton)
    out_of_budget: bool = False  # stopped by a warm-start iteration budget (see api.solve)
