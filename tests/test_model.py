"""Physics of the CasADi model against the independent numpy simulator and first principles."""
import casadi as ca
import numpy as np
import pytest

from tslip_opt import simulate as sim
from tslip_opt.model import PARAM_INDEX, Structure, build_model

from .conftest import STRUCTURES, params, random_stance_state, symmetric_slip_touchdown


@pytest.mark.parametrize("structure", STRUCTURES, ids=str)
def test_casadi_rhs_matches_simulator_at_random_states(structure, rng):
    P = params(radius=rng.choice([-0.4, 0.4]), frame=structure.frame, damper=structure.damper)
    model = build_model(structure)
    p = sim._params(P)
    vp_law = sim.VPTorque(structure.frame, structure.damper)
    for _ in range(100):
        X = random_stance_state(rng, P)
        tau = float(model.vp_torque(X, P))
        assert tau == pytest.approx(vp_law(0.0, X, p), rel=1e-12, abs=1e-9)
        reference = sim.stance_rhs(0.0, X, p, vp_law)
        got = np.asarray(model.stance_rhs(X, tau, P)).ravel()
        np.testing.assert_allclose(got, reference, rtol=1e-10, atol=1e-10)
        # an arbitrary given torque, too
        law = sim.ProfileTorque((0.0, 1.0), (-123.4, -123.4), structure.damper)
        got = np.asarray(model.stance_rhs(X, -123.4, P)).ravel()
        np.testing.assert_allclose(got, sim.stance_rhs(0.0, X, p, law), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("frame", ["body", "world"])
@pytest.mark.parametrize("radius", [-0.6, -0.2, 0.3, 0.6])
def test_vp_identity_grf_line_passes_through_vp(frame, radius, rng):
    P = params(radius=radius, frame=frame)
    model = build_model(Structure(frame))
    for _ in range(50):
        X = random_stance_state(rng, P)
        tau = model.vp_torque(X, P)
        force = np.asarray(model.grf(X, tau, P)[0]).ravel()
        w = np.asarray(model.vp_point(X, P)).ravel()  # foot at the origin
        assert abs(w[0] * force[1] - w[1] * force[0]) <= 1e-9 * np.linalg.norm(w) * np.linalg.norm(
            force
        )
        assert abs(float(model.focus_residual(X, tau, P))) < 1e-12


@pytest.mark.parametrize("structure", STRUCTURES, ids=str)
def test_massless_leg_moment_and_power_balance(structure, rng):
    P = params(frame=structure.frame, damper=structure.damper)
    model = build_model(structure)
    Xs, tau_s = ca.SX.sym("X", 6), ca.SX.sym("tau")
    energy = ca.sum1(model.energies(Xs, P))
    dEdt = ca.Function("dEdt", [Xs, tau_s], [ca.jtimes(energy, Xs, model.stance_rhs(Xs, tau_s, P))])
    for _ in range(100):
        X = random_stance_state(rng, P)
        tau = rng.uniform(-800, 800)
        force = np.asarray(model.grf(X, tau, P)[0]).ravel()
        hip = np.asarray(model.kinematics(X, P)[0]).ravel()
        # moments on the massless leg about the hip: GRF at the foot plus the trunk's torque
        foot_rel = -hip
        assert foot_rel[0] * force[1] - foot_rel[1] * force[0] + tau == pytest.approx(0, abs=1e-9)
        p_spring, p_damper, p_hip = np.asarray(model.powers(X, tau, P)).ravel()
        assert float(dEdt(X, tau)) == pytest.approx(p_damper + p_hip, rel=1e-10, abs=1e-8)
        assert p_damper <= 1e-12  # the damper only dissipates


def test_conservative_stance_conserves_energy():
    P = params(damping=0.0)
    model = build_model(Structure())
    law = sim.zero_torque()
    from tslip_opt.model import touchdown_position
    pitch = P[PARAM_INDEX["pitch_nominal"]]
    X0 = np.r_[np.asarray(touchdown_position(pitch, P)).ravel(), pitch, 4.0, -1.2, 0.5]
    step = sim.simulate_step(X0, P, law)
    assert step.ok, step.message
    ts = np.linspace(0, step.t_takeoff, 300)
    energy = np.array([float(ca.sum1(model.energies(x, P))) for x in step.state(ts)])
    assert np.ptp(energy) <= 1e-8 * abs(energy).max()


def test_pronograde_trunk_held_by_vpa_needs_negative_hip_torque():
    P = params(radius=0.4, frame="body")
    model = build_model(Structure("body"))
    pitch = P[PARAM_INDEX["pitch_nominal"]]
    for leg_deg in (70, 90, 110):  # touch-down side, midstance, take-off side
        alpha = np.deg2rad(180 - leg_deg)
        hip = 0.85 * np.array([np.cos(alpha), np.sin(alpha)])
        com = hip + 0.2 * np.array([np.cos(pitch), np.sin(pitch)])
        X = np.r_[com, pitch, 4.0, 0.0, 0.0]
        assert float(model.vp_torque(X, P)) < 0


@pytest.mark.parametrize("frame", ["body", "world"])
def test_braking_pitches_vpa_up_and_vpb_down(frame, rng):
    for radius, sign in ((0.4, 1), (-0.4, -1)):
        P = params(radius=radius, frame=frame)
        model = build_model(Structure(frame))
        n = 0
        for _ in range(200):
            X = random_stance_state(rng, P)
            X[2] = P[PARAM_INDEX["pitch_nominal"]]  # VP straight above/below the CoM
            tau = model.vp_torque(X, P)
            force = np.asarray(model.grf(X, tau, P)[0]).ravel()
            if force[0] >= -1 or force[1] <= 0:
                continue
            n += 1
            pitch_acc = float(model.stance_rhs(X, tau, P)[5])
            assert np.sign(pitch_acc) == sign  # + = counter-clockwise = front end rising
            assert pitch_acc == pytest.approx(
                -radius * force[0] / P[PARAM_INDEX["inertia"]], rel=1e-9
            )
        assert n > 10


def test_world_frame_pitch_acceleration_is_minus_r_grfx_over_j(rng):
    P = params(radius=-0.3, frame="world")
    model = build_model(Structure("world"))
    for _ in range(100):
        X = random_stance_state(rng, P)
        tau = model.vp_torque(X, P)
        fx = float(model.grf(X, tau, P)[0][0])
        assert float(model.stance_rhs(X, tau, P)[5]) == pytest.approx(
            0.3 * fx / P[PARAM_INDEX["inertia"]], rel=1e-10, abs=1e-10)


def test_ballistic_flight_matches_parabola():
    from scipy.integrate import solve_ivp
    P = params()
    model = build_model(Structure())
    X0 = np.array([0.1, 1.0, -0.2, 4.0, 1.5, 0.7])
    g = P[PARAM_INDEX["gravity"]]
    free_fall = solve_ivp(
        lambda t, X: [X[3], X[4], X[5], 0, -g, 0], (0, 0.4), X0, rtol=1e-12, atol=1e-12
    )
    analytic = X0 + np.array([4.0, 1.5, 0.7, 0, -g, 0]) * 0.4 + np.array([0, -g * 0.08, 0, 0, 0, 0])
    np.testing.assert_allclose(free_fall.y[:, -1], analytic, atol=1e-9)
    np.testing.assert_allclose(np.asarray(model.flight(X0, 0.4, P)).ravel(), analytic, atol=1e-12)
    np.testing.assert_allclose(sim.flight_state(X0, 0.4, sim._params(P)), analytic, atol=1e-12)


def test_pure_slip_stance_is_symmetric():
    """r_HC = 0, no damping, no torque: a stance through a vertical-leg midstance is
    mirror-symmetric."""
    P = params(hip_to_com=0.0, damping=0.0)
    law = sim.zero_torque()
    X_td, t_midstance = symmetric_slip_touchdown(P, law)
    step = sim.simulate_step(X_td, P, law)
    assert step.ok and step.takeoff_condition == "leg_length"
    assert step.t_midstance == pytest.approx(t_midstance, rel=1e-8)
    assert step.t_takeoff == pytest.approx(2 * step.t_midstance, rel=1e-8)
    X_to = step.state(step.t_takeoff)[0]
    mirror = np.array([-1, 1, 1, 1, -1, 1])
    np.testing.assert_allclose(X_to, mirror * X_td, atol=1e-8)
    # a periodic pure-SLIP hop: the flight returns the same touch-down state, one step ahead
    np.testing.assert_allclose(step.next_td_state, X_td, atol=1e-8)


def test_linear_damper_dissipates_at_touchdown_bilinear_does_not():
    for damper, zero in (("bilinear", True), ("linear", False)):
        P = params(damper=damper, damping=1000.0)
        model = build_model(Structure(damper=damper))
        from tslip_opt.model import touchdown_position
        pitch = P[PARAM_INDEX["pitch_nominal"]]
        X = np.r_[np.asarray(touchdown_position(pitch, P)).ravel(), pitch, 4.0, -1.0, 0.0]
        damper_force = float(model.grf(X, 0.0, P)[2])
        assert (abs(damper_force) < 1e-9) == zero


def test_guard_already_negative_at_the_scan_start_is_a_crossing_there():
    from tslip_opt.simulate import _first_hidden_crossing

    def sol(t):
        t = np.asarray(t, dtype=float)
        return np.array([t * 0 + 1.0])

    def guards(t, X):  # guard 0 starts (and stays) slightly negative, guard 1 dips mid-way
        t = np.asarray(t, dtype=float)
        return np.array([t * 0 - 1e-16, (t - 0.5) ** 2 - 0.01, t * 0 + 1.0])

    root, j = _first_hidden_crossing(sol, 0.0, 1.0, guards, (0, 1, 2))
    assert j == 0 and root == pytest.approx(0.0, abs=1e-2)
    root, j = _first_hidden_crossing(sol, 0.0, 1.0, guards, (1, 2))
    assert j == 1 and root == pytest.approx(0.4, abs=1e-9)


def test_stacked_dense_output_equals_scipys_at_any_times(rng):
    """The simulator's vectorised DOP853 dense output gives scipy's OdeSolution values (to
    round-off) at scalar and array times, segment boundaries and just beyond the ends."""
    from scipy.integrate import solve_ivp

    P = params(hip_to_com=0.0, damping=0.0)
    law = sim.zero_torque()
    X_td, _ = symmetric_slip_touchdown(P, law)
    p = sim._params(P)
    sol = solve_ivp(lambda t, X: sim.stance_rhs(t, X, p, law), (0.0, 0.08), X_td, method="DOP853",
                    rtol=1e-11, atol=1e-12, dense_output=True).sol
    dense = sim.DenseOutput.of(sol)
    assert isinstance(dense, sim.DenseOutput) and len(dense.h) > 3
    times = np.r_[rng.uniform(0.0, 0.08, 200), sol.ts, -1e-4, 0.0801]
    np.testing.assert_allclose(dense(times), sol(times), rtol=1e-13, atol=1e-13)
    for t in (0.0, float(sol.ts[2]), 0.0333, 0.08):
        np.testing.assert_allclose(dense(t), sol(t), rtol=1e-13, atol=1e-13)
        assert dense(t).shape == (6,)
    # another method's dense output (no stacked form) is used as scipy gives it
    rk45 = solve_ivp(lambda t, X: sim.stance_rhs(t, X, p, law), (0.0, 0.08), X_td, method="RK45",
                     dense_output=True).sol
    assert sim.DenseOutput.of(rk45) is rk45
