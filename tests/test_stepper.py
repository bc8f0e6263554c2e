"""The traced DOP853 stepper (``tslip_opt.stepper``) against scipy's ``solve_ivp``, the oracle:
the same steps, events and dense output, and the same simulated steps (take-off guard, phase
times, next touch-down state, dense trajectory) to 1e-9 in characteristic units, on the shipped
problems' gaits, on VPA/VPB in both frames with both damper laws and on touch-down states at
the ties of two take-off guards."""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import DOP853, solve_ivp

from tslip_opt import dop853 as dop
from tslip_opt import simulate as sim
from tslip_opt import solver as sv
from tslip_opt import stepper
from tslip_opt.model import PARAM_INDEX, parameter_vector
from tslip_opt.spec import SpecError, load_problem
from tslip_opt.transcription import state_scale
from tslip_opt.verify import torque_law

from .conftest import ROOT, STRUCTURES, params, problem, random_stance_state

TOL = 1e-9  # characteristic units: l0, sqrt(g l0), rad, sqrt(g / l0), sqrt(l0 / g)
PHASES = ("t_midstance", "t_takeoff", "t_touchdown")


def solve_ivp_phase(t0, X0, t_max, P, law, events):
    """The oracle: a stance phase with scipy's ``solve_ivp`` (the package's path for torque
    profiles, here for every law)."""
    return sim._solve_ivp_phase(t0, X0, t_max, sim._params(P), law, events)


def reference_step(monkeypatch, X0, P, law, **options) -> sim.Step:
    """``simulate_step`` with every stance phase on scipy's ``solve_ivp``."""
    with monkeypatch.context() as m:
        m.setattr(sim, "stance_phase", solve_ivp_phase)
        return sim.simulate_step(X0, P, law, **options)


def step_deviation(new: sim.Step, ref: sim.Step) -> float:
    """The largest difference of two simulations of one step in characteristic units (phase
    times, next touch-down state, the state on 500 times over the step); their statuses and
    take-off guards (up to a tie) must agree."""
    assert (new.status, new.message) == (ref.status, ref.message)
    p = ref.params
    l0, g = p["leg_rest_length"], p["gravity"]
    times = np.array([getattr(ref, k) for k in PHASES])
    assert np.array_equal(np.isnan(times), np.isnan([getattr(new, k) for k in PHASES]))
    known = ~np.isnan(times)
    worst = float(
        np.max(np.abs([getattr(new, k) - getattr(ref, k) for k in PHASES])[known], initial=0.0)
    ) * np.sqrt(g / l0)
    if not ref.ok:
        return worst
    assert new.takeoff_active == ref.takeoff_active
    assert new.takeoff_condition == ref.takeoff_condition or (
        {new.takeoff_condition, ref.takeoff_condition} <= set(ref.takeoff_active)
    )
    scale = state_scale(l0, g, 0.0)
    ts = np.linspace(0.0, min(new.t_touchdown, ref.t_touchdown), 500)
    dense = np.abs(new.state(ts) - ref.state(ts)) / scale
    next_td = np.abs(new.next_td_state - ref.next_td_state) / scale
    return max(worst, float(dense.max()), float(next_td.max()))


def shipped_problems():
    """(file name, problem) of the shipped single problems (not sweeps) with the exact VP
    torque."""
    out = []
    for path in sorted(Path(ROOT / "problems").glob("*.yaml")):
        try:
            pr = load_problem(path)
        except SpecError:  # a sweep file
            continue
        if pr.vp.mode == "exact":
            out.append((path.stem, pr))
    return out


@pytest.fixture(scope="module")
def shipped_gaits():
    """(name, TD state, parameters, law) of each shipped problem's certified gait."""
    from tslip_opt.api import solve

    out = []
    for _, pr in shipped_problems():
        sol = solve(pr.replace({"analysis.stability": False}))
        assert sol.success, sol.message
        out.append((sol.touchdown_state, sol.params, torque_law(sol)))
    return out


def test_the_shipped_gaits_and_their_neighbours_simulate_as_with_solve_ivp(
    shipped_gaits, monkeypatch
):
    assert len(shipped_gaits) >= 8
    deviations = []
    for X0, P, law in shipped_gaits:
        for dvy in (0.0, -0.1, 0.1):  # the gait and two touch-down states off it
            X = X0 + np.array([0, 0, 0, 0, dvy, 0])
            deviations.append(
                step_deviation(sim.simulate_step(X, P, law), reference_step(monkeypatch, X, P, law))
            )
    assert max(deviations) < TOL, deviations


@pytest.mark.parametrize("damper", ["bilinear", "linear"])
@pytest.mark.parametrize("frame", ["body", "world"])
@pytest.mark.parametrize("radius", [0.4, -0.4])  # VPA, VPB
def test_vpa_and_vpb_in_both_frames_with_both_dampers_simulate_as_with_solve_ivp(
    radius, frame, damper, monkeypatch
):
    worst = 0.0
    for speed in (4.0, 7.0, 10.0):
        pr = problem(speed, radius, frame, model={"damper": damper})
        P, X0 = parameter_vector(pr), sv.default_iterate(pr).X[0]
        law = sim.VPTorque(frame, damper)
        new, ref = sim.simulate_step(X0, P, law), reference_step(monkeypatch, X0, P, law)
        worst = max(worst, step_deviation(new, ref))
    assert worst < TOL


def test_steps_that_fail_fail_alike(monkeypatch):
    """No midstance (a short time limit), no take-off (a time limit inside decompression), an
    early take-off (upward at touch-down): the same failure, message and dense output."""
    pr = problem(4.0, 0.4, "body")
    P, X0, law = parameter_vector(pr), sv.default_iterate(pr).X[0], sim.VPTorque("body")
    t_ms = sim.simulate_step(X0, P, law).t_midstance
    cases = [(X0, {"t_max": 0.01}), (X0, {"t_max": 1.02 * t_ms})]
    cases += [(X0 + np.array([0, 0, 0, 0, vy - X0[4], 0]), {}) for vy in (0.3, 1.0)]
    statuses = set()
    for X, options in cases:
        new = sim.simulate_step(X, P, law, **options)
        ref = reference_step(monkeypatch, X, P, law, **options)
        assert step_deviation(new, ref) < TOL
        ts = np.linspace(*new.segments[-1].ts[[0, -1]], 200)
        assert np.max(np.abs(new.segments[-1](ts) - ref.segments[-1](ts))) < TOL
        statuses.add(new.status)
    assert statuses == {"no_midstance", "no_takeoff", "early_takeoff"}


def _tie(monkeypatch, X0, P, law, vary, lo, hi):
    """``vary(lo)`` and ``vary(hi)`` bracket a switch of the reference's take-off guard; the
    bracket bisected to 1e-12 of its width: the (X0, P) pairs on both sides of the tie."""
    first = reference_step(monkeypatch, *vary(X0, P, lo), law).takeoff_condition
    assert reference_step(monkeypatch, *vary(X0, P, hi), law).takeoff_condition != first
    width = hi - lo
    while hi - lo > 1e-12 * width:
        mid = (lo + hi) / 2
        same = reference_step(monkeypatch, *vary(X0, P, mid), law).takeoff_condition == first
        lo, hi = (mid, hi) if same else (lo, mid)
    return [vary(X0, P, v) for v in (lo, hi, lo - 1e-7 * width, hi + 1e-7 * width)]


def _with_damping(X0, P, c):
    Q = P.copy()
    Q[PARAM_INDEX["damping"]] = c
    return X0, Q


def _with_vy(X0, P, vy):
    return X0 + np.array([0, 0, 0, 0, vy - X0[4], 0]), P


@pytest.mark.parametrize(
    "speed, vary, lo, hi, guards",
    [
        (7.0, _with_damping, 2000.0, 2400.0, {"leg_length", "grf"}),  # k - c ldot = 0 at l0
        (4.0, _with_vy, -0.3, -0.02, {"leg_length", "apex"}),  # the CoM turns down at l0
    ],
)
def test_touchdown_states_at_a_tie_of_two_guards_simulate_as_with_solve_ivp(
    speed, vary, lo, hi, guards, monkeypatch
):
    pr = problem(speed, 0.4, "body")
    P, X0, law = parameter_vector(pr), sv.default_iterate(pr).X[0], sim.VPTorque("body")
    for X, Q in _tie(monkeypatch, X0, P, law, vary, lo, hi):
        new, ref = sim.simulate_step(X, Q, law), reference_step(monkeypatch, X, Q, law)
        assert step_deviation(new, ref) < TOL
        assert ref.takeoff_condition in guards
    at_tie = [
        reference_step(monkeypatch, X, Q, law)
        for X, Q in _tie(monkeypatch, X0, P, law, vary, lo, hi)[:2]
    ]
    assert all(set(s.takeoff_active) == guards for s in at_tie)  # a tie, reported as such


def scipy_compression(X0, P, law):
    """The compression phase with ``solve_ivp`` itself (its terminal events in
    ``simulate.COMPRESSION_EVENTS`` order)."""
    p = sim._params(P)
    events = []
    for j, direction in sim.COMPRESSION_EVENTS:
        events.append(lambda t, X, j=j: sim._guard_values(t, X, p, law)[j])
        events[-1].terminal, events[-1].direction = True, direction
    return solve_ivp(
        lambda t, X: sim.stance_rhs(t, X, p, law),
        (0.0, 2.0),
        X0,
        method="DOP853",
        rtol=sim.RTOL,
        atol=sim.ATOL,
        dense_output=True,
        events=events,
    )


def test_the_method_coefficients_are_those_of_scipys_public_dop853_class():
    """``dop853`` holds scipy's coefficients digit for digit (its public ``DOP853`` class's), so
    the stepper needs no private scipy module and a scipy that changed them would show here."""
    n = dop.N_STAGES
    a = np.zeros((dop.N_STAGES_EXTENDED, dop.N_STAGES_EXTENDED))
    for s, row in enumerate(dop.A):
        a[s, :s] = row
    assert (n, dop.ERROR_ESTIMATOR_ORDER) == (DOP853.n_stages, DOP853.error_estimator_order)
    assert np.array_equal(a[:n, :n], DOP853.A) and np.array_equal(a[n + 1 :], DOP853.A_EXTRA)
    assert np.array_equal(dop.C[:n], DOP853.C) and np.array_equal(dop.C[n + 1 :], DOP853.C_EXTRA)
    for name in ("B", "E3", "E5", "D"):
        assert np.array_equal(getattr(dop, name), getattr(DOP853, name)), name
    assert dop.INTERPOLATOR_POWER == len(dop.D) + 3


def test_steps_events_and_dense_output_are_those_of_scipy_dop853(solved):
    """One phase on the traced step against ``solve_ivp`` itself (compression of the solved
    gaits): the same number of accepted steps of the same sizes (to 1e-6: scipy's error
    estimate is a difference of stages, so rounding-level differences in the stages move the
    step-size factor at ~1e-7), the same event and the same dense output."""
    for sol in solved.values():
        X0, P, law = sol.touchdown_state, sol.params, torque_law(sol)
        ref = scipy_compression(X0, P, law)
        new = sim._vp_stepper(law).integrate(0.0, X0, 2.0, P, sim.COMPRESSION_EVENTS)
        assert ref.status == 1 and ref.t_events[0].size and new.event[1] == 0
        assert new.event[0] == pytest.approx(ref.t_events[0][0], abs=1e-13)
        dense = sim.DenseOutput.of(ref.sol)
        assert len(new.sol.h) == len(dense.h) > 5
        np.testing.assert_allclose(new.sol.h, dense.h, rtol=1e-6, atol=0)
        ts = np.linspace(0.0, new.event[0], 1000)
        p = sim._params(P)
        scale = state_scale(p["leg_rest_length"], p["gravity"], 0.0)[:, None]
        assert np.max(np.abs(new.sol(ts) - ref.sol(ts)) / scale) < 1e-12


def test_dense_output_at_times_in_order_and_in_any_order_is_the_same(solved, rng):
    """Times in order (a grid: segments gathered as blocks) and the same times shuffled or
    one at a time (gathered by index) give the same states, bit for bit."""
    sol = solved["vpa_4"]
    phase = sim._vp_stepper(torque_law(sol)).integrate(
        0.0, sol.touchdown_state, 2.0, sol.params, sim.COMPRESSION_EVENTS
    )
    dense = phase.sol
    ts = np.linspace(dense.ts[0], dense.ts[-1], 4 * stepper.BLOCK_MIN_TIMES)
    order = rng.permutation(len(ts))
    grid = dense(ts)
    assert np.array_equal(grid[:, order], dense(ts[order]))
    assert np.array_equal(grid[:, 7], dense(ts[7]))
    assert np.array_equal(grid[:, :9], dense(ts[:9]))


@pytest.mark.parametrize("structure", STRUCTURES, ids=str)
def test_the_traced_dynamics_and_guards_are_the_simulators_formulas(structure, rng):
    """The stepper's right-hand side and guards at a point (CasADi symbols through the
    simulator's own functions) equal the numeric ones at random stance states."""
    P = params(frame=structure.frame, damper=structure.damper, damping=3000.0)
    law = sim.VPTorque(structure.frame, structure.damper)
    p = sim._params(P)
    stepper = sim._vp_stepper(law)
    point = stepper.functions["point"]
    for _ in range(20):
        X = random_stance_state(rng, P)
        z = np.zeros(point.size1_in(0))
        z[3 : 3 + 6], z[stepper.layout.params :] = X, P
        got = np.asarray(point(z)).ravel()
        np.testing.assert_allclose(got[:6], sim.stance_rhs(0.0, X, p, law), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            got[6:], sim._guard_values(0.0, X, p, law), rtol=1e-12, atol=1e-12
        )


def test_threads_integrating_at_once_get_the_serial_results(solved):
    """Each thread has its own buffers of the shared traced functions: steps simulated on two
    threads at once equal the same steps simulated one after the other."""
    from concurrent.futures import ThreadPoolExecutor

    jobs = [
        (sol.touchdown_state + np.array([0, 0, 0, 0, dvy, 0]), sol.params, torque_law(sol))
        for sol in solved.values()
        for dvy in np.linspace(-0.1, 0.1, 8)
    ]

    def simulate(job):
        step = sim.simulate_step(*job)
        return step.status, step.t_takeoff, tuple(step.segments[-1].F.ravel())

    serial = [simulate(job) for job in jobs]
    with ThreadPoolExecutor(2) as pool:
        assert list(pool.map(simulate, jobs)) == serial


def test_a_touchdown_state_that_is_not_a_number_is_refused_as_by_solve_ivp(monkeypatch):
    pr = problem(4.0, 0.4, "body")
    X0 = sv.default_iterate(pr).X[0].copy()
    X0[4] = np.nan
    P, law = parameter_vector(pr), sim.VPTorque("body")
    for simulate in (sim.simulate_step, lambda *a: reference_step(monkeypatch, *a)):
        with pytest.raises(ValueError, match="initial state `y0` must be finite"):
            simulate(X0, P, law)


def test_a_state_whose_derivative_is_not_a_number_fails_the_step():
    """The hip at the foot (leg length 0: the leg direction is 0/0) makes the right-hand side
    NaN at the first stage: no step is accepted (a NaN step size ends the step-size loop) and
    the step reports no midstance with an empty dense output (the Python right-hand side of
    solve_ivp raises ZeroDivisionError here)."""
    pr = problem(4.0, 0.4, "body")
    P = parameter_vector(pr)
    r, pitch = P[PARAM_INDEX["hip_to_com"]], 0.1
    X0 = np.array([r * np.cos(pitch), r * np.sin(pitch), pitch, 4.0, -1.0, 0.0])
    step = sim.simulate_step(X0, P, sim.VPTorque("body"))
    assert step.status == "no_midstance" and len(step.segments[0].h) == 0


def test_a_step_whose_end_derivative_is_not_finite_is_rejected_as_scipys_is():
    """scipy's error estimate weighs the derivative at the step's end by zero, so a NaN there
    makes the estimate NaN and the step rejected; the traced estimate drops that term, and the
    driver rejects such a step itself (with a finite one the norm is scipy's formula)."""
    stepper = sim._vp_stepper(sim.VPTorque("body"))
    n = stepper.n_states
    out = np.zeros(2 * n + 2)
    out[2 * n : 2 * n + 2] = 4e-6, 9e-6  # squared norms of the 5th and 3rd order estimates
    norm = stepper._error_norm(out, 0.01)
    assert norm == pytest.approx(0.01 * 4e-6 / np.sqrt((4e-6 + 0.01 * 9e-6) * n))
    out[n + 2] = np.nan
    assert np.isnan(stepper._error_norm(out, 0.01))


def test_the_certificates_dense_checks_reuse_the_simulators_scans_unchanged(solved):
    """On every solved gait the dense checks take the simulator's scans (states and guards at
    the very dense times: no second evaluation), and those are what evaluating the step's dense
    output and guards there gives, bit for bit."""
    from tslip_opt.verify import dense_samples

    for sol in solved.values():
        law = torque_law(sol)
        step = sim.simulate_step(sol.touchdown_state, sol.params, law)
        ts, states, guards = dense_samples(step)
        assert guards is not None, "the scans were not reused"
        assert np.array_equal(states, step.state(ts).T)
        assert np.array_equal(guards, sim._guard_values(ts, states, step.params, law))


def test_the_flights_foot_height_is_the_models_at_the_ballistic_state(solved, rng):
    """The touch-down search's foot height at time t of the flight is the model's foot height
    (CasADi's formula) of ``flight_state`` at t: the two written-out formulas agree."""
    from tslip_opt.model import build_model, structure_of

    for sol in solved.values():
        p = sim._params(sol.params)
        X = sol.touchdown_state + rng.normal(scale=0.05, size=6)
        model = build_model(structure_of(sol.problem))
        height = sim._flight_foot_height(X, p)
        for t in rng.uniform(0.0, 0.3, size=5):
            expected = float(model.foot_height(sim.flight_state(X, t, p), sol.params))
            assert height(t) == pytest.approx(expected, abs=1e-12)
