"""Orbital stability of a gait: Floquet multipliers of the step-to-step return map, open loop
and under the touch-down-angle law of ``control``.

Exact VP mode: CasADi sensitivities of the discretised map (8th-order Runge-Kutta) with the
event times as implicit functions, on the apex section (height, pitch, vx, pitch rate), whose
map G(a, alpha) also gives the sensitivity b to the touch-down angle, so that the closed loop's
Jacobian is A + b K^T; no re-simulation (``check_sensitivities`` compares with central
differences of the reference simulator). Other modes: central differences of the simulator on
the touch-down section (pitch, vx, vy, pitch rate; the CoM position follows from the touch-down
geometry), with a step-size check. The two sections' maps are conjugate by the flight: the same
multipliers. Conserved quantities put unit multipliers into the map that are structure, not
stability (the posed problem's ``structural_directions``: one in the world frame, two with the
VP at the CoM, one more for the pure SLIP): they are excluded from the spectral radius, and
feedback at touch-down cannot move them (``conserved_quantities``).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from . import conventions as cv
from .control import (
    APEX_INDEX,
    APEX_NAMES,
    apex_map,
    closed_loop_map,
    gains_internal,
    gait_from_iterate,
    gait_of,
    given_gains,
)
from .model import GUARD_NAMES, NX, PARAM_INDEX, build_model, structure_of, touchdown_position
from .posed import as_posed
from .simulate import simulate_step
from .transcription import INTEGRATORS
from .verify import torque_law

SECTION = (2, 3, 4, 5)  # pitch, vx, vy, pitch rate
SECTION_SCALE = np.array([0.1, 1.0, 1.0, 1.0])  # finite-difference steps are 1e-6 of these
# 8th-order Runge-Kutta steps per stance phase for the CasADi map: the apex Jacobian is within
# 2e-9 of a 32-step map's on the shipped exact-VP gaits (16 steps: 9e-11, at 1.7x the cost), and
# within 1.1e-8 to 7.7e-8 of central differences of the simulator either way (their own error)
MAP_STEPS = 10
# event times this close to the discretised map's (s): the Jacobian's error from the offset,
# ~1e-10 times the map's second derivatives, is below its discretisation error (~1e-9)
EVENT_TOL = 1e-10
APEX_SCALE = np.array([1.0, 0.1, 1.0, 1.0, 0.1])  # apex (m, rad, m/s, rad/s) and leg angle (rad)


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
        return _central(lambda w: return_map(w, P, law), z, SECTION_SCALE, h)

    fine = jac(rel_step)
    if not check:
        return fine, float("nan")
    coarse = jac(4 * rel_step)
    return fine, float(np.max(np.abs(fine - coarse)) / max(np.max(np.abs(fine)), 1e-12))


def _stance(model, X0, T_comp, T_dec, P, guard: str, steps: int):
    """Midstance and take-off states of the discretised stance (8th-order Runge-Kutta, ``steps``
    a phase) and the take-off guard's value there."""
    Xs, hs, Ps = ca.MX.sym("X", NX), ca.MX.sym("h"), ca.MX.sym("P", len(PARAM_INDEX))
    rhs = lambda X: model.stance_rhs(X, model.vp_torque(X, Ps), Ps)  # noqa: E731
    one = ca.Function(
        "rk8", [Xs, hs, Ps], [INTEGRATORS["rk8"].step(lambda X, s: rhs(X), Xs, 0.0, 1.0, hs)]
    ).expand()  # one step as SX: its derivatives evaluate ~2x faster than the MX graph's
    many = one.fold(steps)
    X_ms = many(X0, T_comp / steps, ca.repmat(P, 1, steps))
    X_to = many(X_ms, T_dec / steps, ca.repmat(P, 1, steps))
    j = GUARD_NAMES.index(guard)
    g_to = model.grf_guard_factor(X_to, P) if j == 2 else model.guards(X_to, 0, P)[j]
    return X_ms, X_to, g_to


def _implicit(name, w, Ts, Ps, G, out) -> ca.Function:
    """(w, T, P) -> (G, d(G, out)/d(T, w)): event conditions G(w, T) (as many as event times)
    and the Jacobian of them and the outputs, for ``_implicit_jacobian``. One Jacobian, not
    four: each alone re-runs the sweep through the stance."""
    return ca.Function(name, [w, Ts, Ps], [G, ca.jacobian(ca.vertcat(G, out), ca.vertcat(Ts, w))])


@lru_cache(maxsize=32)
def _event_map(structure, guard: str, steps: int) -> ca.Function:
    """The discretised return map at touch-down, built once per structure: G are the event
    conditions (midstance, take-off guard, touch-down) at the event times T, ``out`` the
    section coordinates at the next touch-down (see ``_implicit``)."""
    model = build_model(structure)
    zs, Ts, Ps = ca.MX.sym("z", 4), ca.MX.sym("T", 3), ca.MX.sym("P", len(PARAM_INDEX))
    X0 = ca.vertcat(touchdown_position(zs[0], Ps), zs)
    X_ms, X_to, g_to = _stance(model, X0, Ts[0], Ts[1], Ps, guard, steps)
    X_td = model.flight(X_to, Ts[2], Ps)
    G = ca.vertcat(X_ms[4], g_to, model.foot_height(X_td, Ps))
    return _implicit("event_map", zs, Ts, Ps, G, X_td[list(SECTION)])


@lru_cache(maxsize=32)
def _apex_event_map(structure, guard: str, steps: int) -> ca.Function:
    """The discretised apex map G(a, alpha) (``control``): w = (apex coordinates, touch-down
    angle), T = (apex -> touch-down, compression, decompression), G the touch-down, midstance
    and take-off conditions, ``out`` the next apex coordinates (see ``_implicit``)."""
    model = build_model(structure)
    ws, Ts, Ps = ca.MX.sym("w", 5), ca.MX.sym("T", 3), ca.MX.sym("P", len(PARAM_INDEX))
    i = PARAM_INDEX["touchdown_alpha"]
    Pa = ca.vertcat(Ps[:i], ws[4], Ps[i + 1 :])  # the parameters with this touch-down angle
    X_td = model.flight(ca.vertcat(0, ws[0], ws[1], ws[2], 0, ws[3]), Ts[0], Pa)
    foot_x = (
        X_td[0]
        - Pa[PARAM_INDEX["hip_to_com"]] * ca.cos(X_td[2])
        - Pa[PARAM_INDEX["leg_rest_length"]] * ca.cos(ws[4])
    )
    X0 = ca.vertcat(X_td[0] - foot_x, X_td[1:])
    X_ms, X_to, g_to = _stance(model, X0, Ts[1], Ts[2], Pa, guard, steps)
    G = ca.vertcat(model.foot_height(X_td, Pa), X_ms[4], g_to)
    X_apex = model.flight(X_to, ca.fmax(X_to[4], 0) / Pa[PARAM_INDEX["gravity"]], Pa)
    return _implicit("apex_map", ws, Ts, Ps, G, X_apex[list(APEX_INDEX)])


def _implicit_jacobian(fG: ca.Function, w, T, P):
    """d out / d w of a map whose event times T solve G(w, T) = 0, by the implicit function
    theorem: out_w - out_T G_T^-1 G_w after Newton on T (times already within ``EVENT_TOL`` of
    the root, those of a certified gait, need one evaluation). Returns (Jacobian, event
    residual)."""
    T = np.asarray(T, dtype=float).copy()
    n = len(T)
    for _ in range(20):  # Newton on the event times of the discretised map
        g, jac = (np.asarray(v) for v in fG(w, T, P))
        g_T, g_w, o_T, o_w = jac[:n, :n], jac[:n, n:], jac[n:, :n], jac[n:, n:]
        dT = np.linalg.solve(g_T, -g.ravel())
        if np.max(np.abs(dT)) < EVENT_TOL:  # this evaluation's derivatives are the answer
            break
        T += dT
    return o_w - o_T @ np.linalg.solve(g_T, g_w), float(np.max(np.abs(g)))


def jacobian_sensitivity(z, T, P, structure, guard: str, steps: int = MAP_STEPS):
    """Jacobian of the discretised return map at touch-down by the implicit function theorem
    (event times T = compression, decompression, flight). Returns (Jacobian, event residual)."""
    return _implicit_jacobian(_event_map(structure, guard, steps), z, T, P)


def apex_jacobian_sensitivity(gait, structure, guard: str, steps: int = MAP_STEPS):
    """(A, b, event residual) of the apex map G(a, alpha) at the gait (``control``), from the
    discretised map's event-aware sensitivities (exact VP torque)."""
    w = np.r_[gait.apex[list(APEX_INDEX)], gait.alpha]
    T = (gait.t_apex_to_td, *gait.phases[:2])
    jac, residual = _implicit_jacobian(_apex_event_map(structure, guard, steps), w, T, gait.P)
    return jac[:, :4], jac[:, 4], residual


def _central(fn, w0, scale, rel_step):
    """Central-difference Jacobian of ``fn`` at ``w0`` (steps ``rel_step * scale``)."""
    cols = []
    for i in range(len(w0)):
        dw = np.zeros(len(w0))
        dw[i] = rel_step * scale[i]
        cols.append((fn(w0 + dw) - fn(w0 - dw)) / (2 * dw[i]))
    return np.column_stack(cols)


def apex_jacobian_fd(gait, rel_step: float = 1e-6):
    """(A, b) of the apex map by central differences of the reference simulator."""
    w0 = np.r_[gait.apex[list(APEX_INDEX)], gait.alpha]
    jac = _central(lambda w: apex_map(w[:4], w[4], gait), w0, APEX_SCALE, rel_step)
    return jac[:, :4], jac[:, 4]


def closed_loop_jacobian_fd(gait, law, rel_step: float = 1e-6) -> np.ndarray:
    """Jacobian of the simulated closed-loop apex map (the law applied at every apex)."""
    a0 = gait.apex[list(APEX_INDEX)]
    return _central(lambda a: closed_loop_map(a, law, gait), a0, APEX_SCALE, rel_step)


def floquet(jac: np.ndarray, neutral: int) -> dict:
    """Multipliers, the ``neutral`` structural ones excluded (the posed problem's
    ``structural_multipliers``: the ones closest to 1), spectral radius of the rest and verdict."""
    mult = np.linalg.eigvals(jac)
    order = np.argsort(np.abs(mult - 1.0))
    excluded = order[:neutral]
    rest = np.delete(mult, excluded)
    radius = float(np.max(np.abs(rest))) if rest.size else 0.0
    return {
        "multipliers": [[float(m.real), float(m.imag)] for m in mult],
        "excluded_neutral": [[float(mult[i].real), float(mult[i].imag)] for i in excluded],
        "spectral_radius": radius,
        "stable": bool(radius < 1.0),
    }


def conserved_quantities(problem) -> list[str]:
    """What each structural unit multiplier conserves (the posed problem's
    ``structural_directions``), and why feedback at touch-down cannot move it."""
    directions = as_posed(problem).structural_directions
    out = []
    if "omega" in directions:
        out.append("the pitch rate is conserved (VP at the CoM): pitch drift cannot be corrected")
    elif "phi" in directions:
        out.append(
            "J omega + m r_VP vx is conserved (world-frame VP) whatever the touch-down "
            "angle: the gait cannot be asymptotically stable under touch-down-angle "
            "feedback; a push or a trunk kick moves it to a neighbouring gait for good"
        )
    if "energy" in directions:
        out.append("the energy is conserved (pure SLIP)")
    return out


def verdict(problem, radius: float) -> str:
    """ "stable" / "unstable" of the non-structural multipliers, with the conserved quantities
    that make the structural ones neutral instead of "unstable"."""
    word = "stable" if radius < 1.0 else "unstable"
    quantities = conserved_quantities(problem)
    if not quantities:
        return word
    return f"{word} up to the conserved quantities ({'; '.join(quantities)})"


def _loop_record(jac, problem) -> dict:
    """Floquet multipliers of a loop's apex-section Jacobian with their verdict."""
    fl = floquet(jac, as_posed(problem).structural_multipliers)
    return {**fl, "verdict": verdict(problem, fl["spectral_radius"]), "jacobian": jac.tolist()}


def apex_jacobians(solution, gait):
    """(A, b, what) of the apex map at the gait: event-aware CasADi sensitivities with the exact
    VP torque, central differences of the simulator otherwise; ``what``: the method and, for
    the sensitivities, the event residual of the discretised map."""
    if solution.problem.vp.mode == "exact":
        A, b, residual = apex_jacobian_sensitivity(
            gait, structure_of(solution.problem), solution.raw.iterate.takeoff
        )
        return (
            A,
            b,
            {
                "method": "CasADi sensitivities (event-aware)",
                "sensitivity_event_residual": residual,
            },
        )
    return (*apex_jacobian_fd(gait), {"method": "finite differences"})


def closed_loop(problem, gait, A, b, gains: dict, check: bool = True) -> dict:
    """The closed loop at spec ``gains``: multipliers of A + b K^T and, with ``check``, the
    largest difference from central differences of the simulated closed-loop map."""
    K = gains_internal(**gains)
    out = {"gains": gains, **_loop_record(A + np.outer(b, K), problem)}
    if check:
        fd = closed_loop_jacobian_fd(gait, gait.law(K))
        out["fd_difference"] = float(np.max(np.abs(A + np.outer(b, K) - fd)))
    return out


def design_gains(systems, free: dict, fixed: dict) -> dict:
    """Spec gains minimising the largest spectral radius of the non-structural closed-loop
    multipliers over ``systems`` ((A, b, structural multipliers) of one gait, or of every gait
    of a sweep: a minimax). Nelder-Mead on the non-smooth radius from the fixed values and the
    axes of the box; a tiny penalty on the normalised gains prefers the smallest of equally good
    ones. ``free``: name -> (min, max); ``fixed``: the other gains."""
    names = list(free)
    lo, hi = (np.array([free[n][k] for n in names]) for k in (0, 1))
    mid, half = (lo + hi) / 2, (hi - lo) / 2

    def gains(u):
        return {**fixed, **dict(zip(names, (mid + half * np.clip(u, -1, 1)).tolist()))}

    def cost(u):
        K = gains_internal(**gains(u))
        worst = max(floquet(A + np.outer(b, K), n)["spectral_radius"] for A, b, n in systems)
        return worst + 1e-4 * float(u @ u)

    origin = np.clip(-mid / half, -1, 1)
    starts = [origin] + [
        origin + d * np.eye(len(names))[i] * 0.5 for i in range(len(names)) for d in (-1, 1)
    ]
    best = min(
        (
            minimize(
                cost,
                np.clip(x, -1, 1),
                method="Nelder-Mead",
                bounds=[(-1, 1)] * len(names),
                options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 4000},
            )
            for x in starts
        ),
        key=lambda r: r.fun,
    )
    return gains(best.x)


def _reference(gait) -> dict:
    """The gait's apex and touch-down angle, the law's reference values (spec units)."""
    y, pitch, vx, _ = gait.apex[list(APEX_INDEX)]
    return {
        "apex_height_m": float(y),
        "apex_speed_mps": float(vx),
        "apex_trunk_angle_deg": float(cv.pitch_to_trunk_deg(pitch)),
        "touchdown_leg_angle_deg": float(cv.alpha_to_leg_deg(gait.alpha)),
    }


def open_loop_of(solution, law, simulated: bool):
    """The gait (re-simulated, or from the NLP iterate: no simulation), the apex map's A and b,
    and the open loop's record."""
    if simulated:
        gait = gait_of(solution.params, solution.touchdown_state, law)
    else:
        it = solution.raw.iterate
        gait = gait_from_iterate(solution.params, it.X[0], it.X[-1], it.T, law)
    A, b, what = apex_jacobians(solution, gait)
    record = {
        "section": list(APEX_NAMES),
        **what,
        **_loop_record(A, solution.problem),
        "touchdown_angle_sensitivity": b.tolist(),
    }
    return gait, A, b, record


def loops(
    solution, law, gains: dict | None = None, check: bool = True, simulated: bool = True
) -> dict:
    """``open_loop`` and ``closed_loop`` (None without a control law) on the apex section: the
    closed loop at ``gains`` (spec units), else at the problem's, its free gains designed;
    ``simulated``: the gait's apex from a re-simulation (else from the NLP iterate)."""
    problem = solution.problem
    gait, A, b, open_loop = open_loop_of(solution, law, simulated)
    control = problem.control
    if gains is None and control is None:
        return {"open_loop": open_loop, "closed_loop": None}
    designed = [] if gains is not None else list(control.free_gains)
    if gains is None:
        fixed = {k: v for k, v in given_gains(control).items() if k not in designed}
        systems = [(A, b, as_posed(problem).structural_multipliers)]
        gains = design_gains(systems, control.free_gains, fixed) if designed else fixed
    record = closed_loop(problem, gait, A, b, gains, check)
    record.update(
        {
            "designed": designed,
            "reference": _reference(gait),
            "law": "theta_TD = theta* + k_speed (vx - vx*) + k_height (y - y*) + "
            "k_trunk (trunk - trunk*) at each apex (deg, m/s, m)",
        }
    )
    return {"open_loop": open_loop, "closed_loop": record}


def touchdown_fd(solution, law, check: bool = True) -> dict:
    """The return map at touch-down by central differences of the simulator, with the
    step-size check (``check``), its multipliers and verdict."""
    z = solution.touchdown_state[list(SECTION)]
    jac, change = jacobian_fd(z, solution.params, law, check=check)
    return {
        "section": ["pitch", "vx", "vy", "pitch_rate"],
        "method": "finite differences",
        "fd_step_change": change,
        **_loop_record(jac, solution.problem),
    }


def stability(solution, law) -> dict:
    """Floquet analysis of a certified solution (see module docstring): with the exact VP
    torque from the apex map's event-aware sensitivities alone (no re-simulation; the top level
    is the open loop, written once: no ``open_loop`` copy of it), otherwise by finite
    differences at touch-down (with the apex map's for a closed loop)."""
    if solution.problem.vp.mode == "exact":
        result = loops(solution, law, simulated=False)
        radius = result["open_loop"]["spectral_radius"]
        return {
            **result["open_loop"],
            "sensitivity_spectral_radius": radius,
            "closed_loop": result["closed_loop"],
        }
    out = touchdown_fd(solution, law)
    if solution.problem.control is None:
        return {**out, "closed_loop": None}
    return {**out, **loops(solution, law)}


def gait_stability(solution) -> dict:
    """``stability`` of a certified gait under its own torque law (``solution.stability``); a
    perturbed step that fails is reported in the record, not raised."""
    try:
        return stability(solution, torque_law(solution))
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        return {"error": f"stability analysis failed: {exc}"}


def check_sensitivities(solution, law) -> dict:
    """The exact-mode sensitivities against central differences of the simulator: the largest
    Jacobian difference at touch-down and on the apex section (A and b), and the spectral radii
    of both (tests and benchmarks: ``stability`` computes the sensitivities only)."""
    z = solution.touchdown_state[list(SECTION)]
    jac_fd, _ = jacobian_fd(z, solution.params, law, check=False)
    jac_s, _ = jacobian_sensitivity(
        z,
        solution.phases,
        solution.params,
        structure_of(solution.problem),
        solution.raw.iterate.takeoff,
    )
    gait = gait_of(solution.params, solution.touchdown_state, law)
    A, b, _ = apex_jacobians(solution, gait)
    A_fd, b_fd = apex_jacobian_fd(gait)
    neutral = as_posed(solution.problem).structural_multipliers
    return {
        "touchdown_difference": float(np.max(np.abs(jac_s - jac_fd))),
        "apex_difference": float(max(np.max(np.abs(A - A_fd)), np.max(np.abs(b - b_fd)))),
        "fd_spectral_radius": floquet(jac_fd, neutral)["spectral_radius"],
        "sensitivity_spectral_radius": floquet(A, neutral)["spectral_radius"],
    }
