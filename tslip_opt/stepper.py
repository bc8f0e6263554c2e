"""scipy's DOP853 with terminal events, its steps traced into CasADi functions (SPEC section 4:
the certificate's integrator).

``solve_ivp(method="DOP853", dense_output=True, events=...)`` spends most of a certificate in
Python: 12-15 stages a step, each a call of a Python right-hand side and a few small numpy
products. Here one call of a CasADi SX function (its virtual machine: nothing to compile) is one
whole step: the 12 stages, scipy's error estimate (the 5th and 3rd order estimates combined as
scipy's ``DOP853`` does), the 3 extra stages of the 7-row dense output and the guards at the
step's end; two small functions give the right-hand side and guards at a point and the guards
on a dense segment (event location). A small Python driver does what ``solve_ivp`` does between
steps (the same step-size control, initial step and event rules; the coefficients and control
constants scipy's, written out in ``dop853``: no private scipy module), through
``Function.buffer`` (no conversion per call) with buffers per thread. The events, the dense
output and the results agree with scipy's to rounding, the step sizes to ~1e-7
(scipy's error estimate is a difference of stages: tests/test_stepper.py).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from . import dop853 as dop
from .dop853 import MAX_FACTOR, MIN_FACTOR, SAFETY

EPS = np.finfo(float).eps
#: from this many times on, a dense output evaluated at times in order gathers its segments'
#: coefficients as blocks (below it the check costs more than it saves)
BLOCK_MIN_TIMES = 64
ROOT_TOL = 4 * EPS  # solve_ivp's brentq tolerances (xtol and rtol) for event times
ERROR_EXPONENT = -1 / (dop.ERROR_ESTIMATOR_ORDER + 1)


def _horner(x, rows):
    """scipy's ``Dop853DenseOutput`` polynomial without ``y_old``, at the fraction ``x`` of the
    segment, for its coefficient rows (arrays, with ``x`` broadcasting, or symbols)."""
    y = 0.0
    for i, row in enumerate(reversed(rows)):
        y = (y + row) * (x if i % 2 == 0 else 1 - x)
    return y


@dataclass(frozen=True, eq=False)  # compared by identity, like scipy's OdeSolution
class DenseOutput:
    """A stance phase's DOP853 dense output (``solve_ivp``'s ``sol``) with its segments' Horner
    coefficients stacked, so that any number of times is evaluated in one vectorised pass (the
    same formula as scipy's, which calls each segment's polynomial in turn, and the analysis
    evaluates many segment groups a step)."""

    ts: np.ndarray  # segment boundaries, ascending
    t_old: np.ndarray  # (segments,) start of each segment
    h: np.ndarray  # (segments,) its length
    y_old: np.ndarray  # (segments, states) state at its start
    F: np.ndarray  # (segments, 7, states) its Horner coefficients (scipy's Dop853DenseOutput.F)

    @classmethod
    def of(cls, sol):
        """The stacked form of ``sol``, or ``sol`` itself if it is not DOP853's dense output."""
        parts = getattr(sol, "interpolants", None)
        if (
            parts is None
            or not all(hasattr(q, a) for q in parts for a in ("F", "y_old", "t_old", "h"))
            or not np.all(np.diff(sol.ts) > 0)
        ):
            return sol
        return cls(
            np.asarray(sol.ts),
            np.array([q.t_old for q in parts]),
            np.array([q.h for q in parts]),
            np.array([q.y_old for q in parts]),
            np.array([q.F for q in parts]),
        )

    @cached_property
    def _rows(self) -> np.ndarray:
        """F as (7, states, segments): gathered by segment along the last axis, the rows come
        out as (states, times) arrays, evaluated without transposes (1.6x faster)."""
        return np.ascontiguousarray(np.moveaxis(self.F, 0, -1))

    def __call__(self, t):
        """States (states,) at a time or (states, len(t)) at times, as ``OdeSolution``: the
        operations of ``_horner`` in place (no temporary arrays a row)."""
        t = np.asarray(t, dtype=float)
        # the segment of each time (np.clip's bounds by ufuncs: its wrapper costs more than the
        # clipping at the few times of a root finder's steps)
        seg = np.minimum(np.maximum(self.ts.searchsorted(t, side="left") - 1, 0), len(self.h) - 1)
        x = (t - self.t_old[seg]) / self.h[seg]
        factors = (x, 1 - x)
        rows, y_old = self._gathered(seg)
        y = rows[-1] * x  # (0 + row) x: the sum with zero is the row itself
        for i in range(1, len(rows)):
            y += rows[-1 - i]
            y *= factors[i % 2]
        y += y_old
        return y

    def _gathered(self, seg) -> tuple:
        """The coefficient rows (7, states, times) and start states (states, times) of the
        segments ``seg``: for many times in order (samples on a grid), each segment's repeated
        as a block (half the time of a gather by index), else gathered by index."""
        if seg.ndim == 1 and len(seg) > BLOCK_MIN_TIMES and (seg[1:] >= seg[:-1]).all():
            counts = np.bincount(seg, minlength=len(self.h))
            return np.repeat(self._rows, counts, axis=-1), np.repeat(self.y_old.T, counts, axis=1)
        return self._rows.take(seg, axis=-1), self.y_old[seg].T


@dataclass(frozen=True, eq=False)
class Phase:
    """An integration to its first terminal event: the dense output and the event that ended it
    (time s, index into the events asked for), None if none fired before the end time."""

    sol: DenseOutput
    event: tuple[float, int] | None


def _combine(K, row, h=None):
    """sum_k row[k] K[k] (zero coefficients skipped), times ``h`` if given (symbols)."""
    total = sum((c * K[k] for k, c in enumerate(row) if c != 0), ca.SX.zeros(K[0].shape))
    return total if h is None else total * h


def _stages(rhs, t, h, y, f, P):
    """The 16 DOP853 stages of one step (scipy's ``K_extended``): ``f`` at (t, y), 11 stages,
    the derivative at the step's end, then the 3 dense-output stages (from ``y_old``)."""
    K = [f]
    for s in range(1, dop.N_STAGES):
        K.append(rhs(t + dop.C[s] * h, y + _combine(K, dop.A[s], h), P))
    y_new = y + h * _combine(K, dop.B)
    K.append(rhs(t + h, y_new, P))
    for s in range(dop.N_STAGES + 1, dop.N_STAGES_EXTENDED):
        K.append(rhs(t + dop.C[s] * h, y + _combine(K, dop.A[s], h), P))
    return y_new, K


@dataclass(frozen=True)
class _Layout:
    """Where the traced functions read their one input vector z = (t, h, t_old, y, f, F, P): the
    time, the step, a dense segment's start, the state, its derivative, a segment's 7 dense
    coefficient rows (stacked) and the parameters."""

    n: int  # states

    def split(self, z):
        """(t, h, t_old, y, f, F rows, P) of ``z`` (symbols)."""
        n = self.n
        y, f = z[3 : 3 + n], z[3 + n : 3 + 2 * n]
        rows = [z[3 + (2 + i) * n : 3 + (3 + i) * n] for i in range(dop.INTERPOLATOR_POWER)]
        return z[0], z[1], z[2], y, f, rows, z[self.params :]

    @property
    def params(self) -> int:
        """Index of the first parameter."""
        return 3 + (2 + dop.INTERPOLATOR_POWER) * self.n


def _functions(rhs, guards, layout: _Layout, n_params: int, rtol: float, atol: float):
    """The traced functions of z (``_Layout``). ``step``: one DOP853 step from (t, y, f) by h,
    stacking the state at t + h, the derivative there, the squared norms of the scaled 5th and
    3rd order error estimates (scipy's ``_estimate_error_norm`` combines them), the guards at
    t + h and the dense output's 7 coefficient rows (scipy's ``_dense_output_impl``); ``point``:
    f and the guards at (t, y); ``dense_guards``: the guards at t on the segment (t_old, h, y,
    F) of a dense output."""
    z = ca.SX.sym("z", layout.params + n_params)
    t, h, t_old, y, f, rows, P = layout.split(z)
    y_new, K = _stages(rhs, t, h, y, f, P)
    scale = atol + ca.fmax(ca.fabs(y), ca.fabs(y_new)) * rtol
    err5 = ca.sumsqr(_combine(K, dop.E5) / scale)
    err3 = ca.sumsqr(_combine(K, dop.E3) / scale)
    delta = y_new - y
    F = [delta, h * f - delta, 2 * delta - h * (K[dop.N_STAGES] + f)]
    F += [h * _combine(K, row) for row in dop.D]
    on_segment = _horner((t - t_old) / h, rows) + y
    outputs = {
        "step": ca.vertcat(y_new, K[dop.N_STAGES], err5, err3, guards(t + h, y_new, P), *F),
        "point": ca.vertcat(rhs(t, y, P), guards(t, y, P)),
        "dense_guards": guards(t, on_segment, P),
    }
    return {name: ca.Function(name, [z], [out]) for name, out in outputs.items()}


def _crossed(g_old: float, g_new: float, direction: int) -> bool:
    """solve_ivp's ``find_active_events`` for one terminal event between two step ends."""
    if direction > 0:
        return g_old <= 0 <= g_new
    if direction < 0:
        return g_old >= 0 >= g_new
    return g_old <= 0 <= g_new or g_old >= 0 >= g_new


def _rms(x) -> float:
    """scipy's RMS norm (``scipy.integrate._ivp.common.norm``)."""
    return float(np.linalg.norm(x)) / math.sqrt(x.size)


class _Run:
    """A thread's input vector z and evaluation buffers of a stepper (``Stepper.run``): z holds
    the current state and derivative between steps."""

    def __init__(self, stepper: Stepper, n_params: int):
        self.n, self.layout = stepper.n_states, stepper.layout
        self.z = np.zeros(self.layout.params + n_params)
        self.out, self._evaluate, self._buffers = {}, {}, []
        for name, fn in stepper.functions.items():
            self.out[name] = np.zeros(fn.size1_out(0))
            buf, self._evaluate[name] = fn.buffer()
            buf.set_arg(0, memoryview(self.z))
            buf.set_res(0, memoryview(self.out[name]))
            self._buffers.append(buf)  # keeps the bindings alive

    def point(self, t, y, P=None):
        """(f, guards) at (t, y) (with parameters ``P``, if given), copies; the state and
        derivative in z are then y and f."""
        n, z = self.n, self.z
        if P is not None:
            z[self.layout.params :] = P
        z[0], z[3 : 3 + n] = t, y
        self._evaluate["point"]()
        f = self.out["point"][:n].copy()
        z[3 + n : 3 + 2 * n] = f
        return f, self.out["point"][n:].tolist()

    def step(self, t, h):
        """The stacked output of the step by h from t and z's state (a view, overwritten by the
        next evaluation)."""
        self.z[0], self.z[1] = t, h
        self._evaluate["step"]()
        return self.out["step"]

    def accept(self, out) -> np.ndarray:
        """A copy of an accepted step's output; its end state and derivative go into z."""
        kept = out.copy()
        self.z[3 : 3 + 2 * self.n] = kept[: 2 * self.n]
        return kept

    def first_root(self, t_old, h, y_old, F, events, fired) -> tuple[float, int]:
        """The earliest root on one step's dense output (t_old, h, y_old, F) of the ``fired``
        events (solve_ivp's ``handle_events`` for terminal events: brentq on the interpolant
        with its tolerances; a tie goes to the event listed first). Overwrites z's state."""
        n, z = self.n, self.z
        z[1], z[2], z[3 : 3 + n], z[3 + 2 * n : self.layout.params] = h, t_old, y_old, F.ravel()
        out, evaluate = self.out["dense_guards"], self._evaluate["dense_guards"]

        def guard(t, j):
            z[0] = t
            evaluate()
            return out[j]

        roots = [
            (brentq(guard, t_old, t_old + h, args=(events[k][0],), xtol=ROOT_TOL, rtol=ROOT_TOL), k)
            for k in fired
        ]
        return min(roots)


@dataclass(frozen=True, eq=False)
class Stepper:
    """The traced DOP853 step of one right-hand side and its guards, and the driver that
    integrates with it as ``solve_ivp(method="DOP853", dense_output=True, events=...)`` does
    with terminal events."""

    functions: dict  # name -> ca.Function of z (``_functions``)
    layout: _Layout
    n_guards: int
    rtol: float
    atol: float
    _threads: threading.local = field(default_factory=threading.local, repr=False)

    @property
    def n_states(self) -> int:
        return self.layout.n

    @classmethod
    def trace(
        cls, rhs: Callable, guards: Callable, n_states: int, n_params: int, rtol: float, atol: float
    ) -> Stepper:
        """Trace ``rhs(t, y, P)`` and ``guards(t, y, P)`` (lists of expressions of a time, a list
        of state symbols and a list of parameter symbols) into the step functions."""

        def column(fn):
            return lambda t, y, P: ca.vertcat(*fn(t, ca.vertsplit(y), ca.vertsplit(P)))

        layout = _Layout(n_states)
        functions = _functions(column(rhs), column(guards), layout, n_params, rtol, atol)
        n_guards = functions["dense_guards"].size1_out(0)
        return cls(functions, layout, n_guards, rtol, atol)

    def run(self, n_params: int) -> _Run:
        """This thread's buffers (made once per thread: buffers must not be shared)."""
        run = getattr(self._threads, "run", None)
        if run is None:
            run = self._threads.run = _Run(self, n_params)
        return run

    def integrate(
        self, t0: float, y0, t_bound: float, P, events: Sequence[tuple[int, int]]
    ) -> Phase:
        """Integrate from (t0, y0) towards ``t_bound`` with parameters ``P`` until the first of
        ``events`` ((guard index, direction) pairs, all terminal) fires, as solve_ivp does."""
        n, m = self.n_states, self.n_guards
        run, y0 = self.run(len(P)), np.asarray(y0, dtype=float)
        if not np.all(np.isfinite(y0)):  # solve_ivp's check, word for word
            raise ValueError("All components of the initial state `y0` must be finite.")
        f0, g = run.point(t0, y0, P)
        t, h_abs = t0, self._initial_step(run, t0, y0, f0, t_bound)
        ts, hs, steps = [t0], [], []
        while True:
            taken = self._advance(run, t, h_abs, t_bound)
            if taken is None:  # step size underflow: solve_ivp's failure
                return Phase(_dense(ts, hs, y0, steps, n), None)
            t_new, h, h_abs, out = taken
            ts.append(t_new)
            hs.append(h)
            steps.append(out)
            g_new = out[2 * n + 2 : 2 * n + 2 + m].tolist()
            fired = [k for k, (j, d) in enumerate(events) if _crossed(g[j], g_new[j], d)]
            if fired:
                y_old = steps[-2][:n] if len(steps) > 1 else y0
                F = out[2 * n + 2 + m :].reshape(-1, n)
                ts[-1], k = run.first_root(t, h, y_old, F, events, fired)
                return Phase(_dense(ts, hs, y0, steps, n), (ts[-1], k))
            if t_new == t_bound:
                return Phase(_dense(ts, hs, y0, steps, n), None)
            t, g = t_new, g_new

    def _initial_step(self, run: _Run, t0, y0, f0, t_bound) -> float:
        """scipy's ``select_initial_step`` (Hairer, Norsett, Wanner I, II.4) for DOP853's error
        estimator order, no maximum step; z's state is left at (y0, f0)."""
        interval = abs(t_bound - t0)
        if interval == 0:
            return 0.0
        scale = self.atol + np.abs(y0) * self.rtol
        d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
        h0 = min(1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1, interval)
        f1 = run.point(t0 + h0, y0 + h0 * f0)[0]
        run.point(t0, y0)
        d2 = _rms((f1 - f0) / scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1 / (dop.ERROR_ESTIMATOR_ORDER + 1))
        return min(100 * h0, h1, interval)

    def _advance(self, run: _Run, t, h_abs, t_bound):
        """scipy's ``RungeKutta._step_impl``: one accepted step from t and z's state as (t_new,
        h, the next step's size, the step's output (a copy)), None when the step size
        underflows."""
        min_step = 10 * abs(math.nextafter(t, math.inf) - t)
        h_abs = max(h_abs, min_step)
        rejected = False
        while h_abs >= min_step:
            t_new = min(t + h_abs, t_bound)
            h = t_new - t
            h_abs = abs(h)
            out = run.step(t, h)
            error = self._error_norm(out, h)
            if error < 1:
                factor = (
                    MAX_FACTOR if error == 0 else min(MAX_FACTOR, SAFETY * error**ERROR_EXPONENT)
                )
                return t_new, h, h_abs * (min(1, factor) if rejected else factor), run.accept(out)
            h_abs *= max(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT)
            rejected = True
        return None

    def _error_norm(self, out, h) -> float:
        """scipy's ``DOP853._estimate_error_norm`` from the step's two squared norms; NaN (the
        step rejected, as scipy's is) when the derivative at the step's end is not finite:
        scipy's estimate multiplies it by a zero weight, which the traced one drops."""
        n = self.n_states
        if not np.isfinite(out[n : 2 * n]).all():
            return math.nan
        err5, err3 = out[2 * n : 2 * n + 2].tolist()
        if err5 == 0 and err3 == 0:
            return 0.0
        return abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * self.n_states)


def _dense(ts, hs, y0, steps, n: int) -> DenseOutput:
    """The dense output of accepted steps (the step outputs ``steps`` of sizes ``hs``) from
    ``y0``, with boundaries ``ts`` (no segments if no step was accepted)."""
    k, width = len(steps), dop.INTERPOLATOR_POWER * n
    out = np.array(steps).reshape(k, -1) if k else np.zeros((0, width))
    y_old = np.vstack([y0[None, :], out[:, :n]])[:k]
    F = out[:, out.shape[1] - width :].reshape(k, dop.INTERPOLATOR_POWER, n)
    return DenseOutput(np.array(ts), np.array(ts[:-1]), np.array(hs), y_old, F)
