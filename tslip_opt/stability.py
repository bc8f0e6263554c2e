"""Orbital stability of a gait: Floquet multipliers of the step-to-step return map on the
Poincare section at touch-down, from finite differences of the reference simulator (with a
step-size convergence check) and, for the exact VP mode, from CasADi sensitivities of the
discretised map (8th-order Runge-Kutta) with the event times as implicit functions.

Section coordinates: ``(pitch, vx, vy, pitch rate)`` at touch-down; the CoM position follows
from the touch-down geometry (foot at the origin), so the trivial multiplier of the forward
shift is excluded by construction. Conserved quantities put unit multipliers into the map that
are structure, not stability (``solver.structural_multipliers``: one in the world frame, two with
the VP at the CoM, one more for the pure SLIP): they are excluded from the spectral radius.
"""
from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from .model import GUARD_NAMES, NX, PARAM_INDEX, build_model, structure_of, touchdown_position
from .simulate import simulate_step
from .solver import structural_multipliers
from .transcription import INTEGRATORS

SECTION = (2, 3, 4, 5)  # pitch, vx, vy, pitch rate
SECTION_SCALE = np.array([0.1, 1.0, 1.0, 1.0])  # finite-difference steps are 1e-6 of these
MAP_STEPS = 16  # 8th-order Runge-Kutta steps per stance phase for the CasADi map


def _td_state(z, P):
    pos = np.asarray(touchdown_position(z[0], P), dtype=float).ravel()
    return np.r_[pos, z]


def return_map(z, P, law) -> np.ndarray:
    """Section coordinates at the next touch-down from those at this one (simulator)."""
    step = simulate_step(_td_state(z, P), P, law)
    if not step.ok:
        raise RuntimeError(step.message)
    return step.next_td_state[list(SECTION)]


def jacobian_fd(z, P, law, rel_step: float = 1e-6, check: bool = True):
    """Central-difference Jacobian of the return map and, with ``check``, its relative change
    when the step is quartered (NaN without the check)."""
    def jac(h):
        cols = []
        for i in range(4):
            dz = np.zeros(4)
            dz[i] = h * SECTION_SCALE[i]
            cols.append((return_map(z + dz, P, law) - return_map(z - dz, P, law)) / (2 * dz[i]))
        return np.column_stack(cols)

    fine = jac(rel_step)
    if not check:
        return fine, float("nan")
    coarse = jac(4 * rel_step)
    return fine, float(np.max(np.abs(fine - coarse)) / max(np.max(np.abs(fine)), 1e-12))


@lru_cache(maxsize=32)
def _event_map(structure, guard: str, steps: int) -> ca.Function:
    """(z, T, P) -> (G, G_T, G_z, out, out_T, out_z) of the discretised return map, built once
    per structure: G are the event conditions (midstance, take-off guard, touch-down) at the
    event times T, ``out`` the section coordinates at the next touch-down."""
    model = build_model(structure)
    zs, Ts, Ps = ca.MX.sym("z", 4), ca.MX.sym("T", 3), ca.MX.sym("P", len(PARAM_INDEX))
    Xs = ca.MX.sym("X", NX)
    hs = ca.MX.sym("h")
    rhs = lambda X: model.stance_rhs(X, model.vp_torque(X, Ps), Ps)  # noqa: E731
    one = ca.Function(
        "rk8", [Xs, hs, Ps], [INTEGRATORS["rk8"].step(lambda X, s: rhs(X), Xs, 0.0, 1.0, hs)]
    )
    many = one.fold(steps)
    X0 = ca.vertcat(touchdown_position(zs[0], Ps), zs)
    X_ms = many(X0, Ts[0] / steps, ca.repmat(Ps, 1, steps))
    X_to = many(X_ms, Ts[1] / steps, ca.repmat(Ps, 1, steps))
    X_td = model.flight(X_to, Ts[2], Ps)
    j = GUARD_NAMES.index(guard)
    g_to = model.grf_guard_factor(X_to, Ps) if j == 2 else model.guards(X_to, 0, Ps)[j]
    G = ca.vertcat(X_ms[4], g_to, model.foot_height(X_td, Ps))
    out = X_td[list(SECTION)]
    return ca.Function("event_map", [zs, Ts, Ps], [G, ca.jacobian(G, Ts), ca.jacobian(G, zs), out,
                                                   ca.jacobian(out, Ts), ca.jacobian(out, zs)])


def jacobian_sensitivity(z, T, P, structure, guard: str, steps: int = MAP_STEPS):
    """Jacobian of the discretised return map by the implicit function theorem: event times
    T = (compression, decompression, flight) solve G(z, T) = 0 (midstance, take-off guard,
    touch-down); dP/dz = P_z - P_T G_T^-1 G_z. Returns (Jacobian, event residual norm)."""
    fG = _event_map(structure, guard, steps)
    T = np.asarray(T, dtype=float).copy()
    for _ in range(20):  # Newton on the event times of the discretised map
        g, g_T, g_z, _, o_T, o_z = (np.asarray(v) for v in fG(z, T, P))
        dT = np.linalg.solve(g_T, -g.ravel())
        if np.max(np.abs(dT)) < 1e-14:  # converged: this evaluation's derivatives are the answer
            break
        T += dT
    return o_z - o_T @ np.linalg.solve(g_T, g_z), float(np.max(np.abs(g)))


def floquet(jac: np.ndarray, neutral: int) -> dict:
    """Multipliers, the ``neutral`` structural ones excluded (``solver.structural_multipliers``:
    the ones closest to 1), spectral radius of the rest and verdict."""
    mult = np.linalg.eigvals(jac)
    order = np.argsort(np.abs(mult - 1.0))
    excluded = order[:neutral]
    rest = np.delete(mult, excluded)
    radius = float(np.max(np.abs(rest))) if rest.size else 0.0
    return {"multipliers": [[float(m.real), float(m.imag)] for m in mult],
            "excluded_neutral": [[float(mult[i].real), float(mult[i].imag)] for i in excluded],
            "spectral_radius": radius, "stable": bool(radius < 1.0)}


def stability(solution, law) -> dict:
    """Floquet analysis of a certified solution (see module docstring)."""
    P = solution.params
    z = solution.touchdown_state[list(SECTION)]
    neutral = structural_multipliers(solution.problem)
    exact = solution.problem.vp.mode == "exact"
    # in exact mode the independent sensitivities check the finite differences; otherwise a
    # second step size does
    jac_fd, fd_change = jacobian_fd(z, P, law, check=not exact)
    out = {"section": ["pitch", "vx", "vy", "pitch_rate"], "method": "finite differences",
           "jacobian": jac_fd.tolist(), "fd_step_change": fd_change, **floquet(jac_fd, neutral)}
    if exact:
        jac_s, residual = jacobian_sensitivity(
            z, solution.phases, P, structure_of(solution.problem), solution.raw.iterate.takeoff
        )
        out.update(
            {
                "method": "finite differences and CasADi sensitivities",
                "jacobian_sensitivity": jac_s.tolist(),
                "sensitivity_fd_difference": float(np.max(np.abs(jac_s - jac_fd))),
                "sensitivity_event_residual": residual,
                "sensitivity_spectral_radius": floquet(jac_s, neutral)["spectral_radius"],
            }
        )
    return out

