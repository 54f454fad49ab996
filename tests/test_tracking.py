"""The tracking loop: its discretisation and Riccati gains against scipy, the planner's own point mass tracked to
its plan from a perturbed start in gusts, the bad inputs, and the corrections reaching the full kite's kernel."""

import json
import math

import numpy as np
import pytest
from scipy.linalg import expm, solve_discrete_are

from kite_exudyn.commands import main
from kite_exudyn.params import load_model
from kite_exudyn.flight.simulate import simulate
from kite_exudyn.flight.tracking import (LQRTracker, TrackingError, TrackingOptions, fly_point_mass, periodic_lqr, reference, zoh)
from optim import PointMassModel, reintegrate, trajectory_from_dict, trim


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def plan(model):
    """A 10 s 'plan' of the planner's point mass: pitch and tension swinging about the trim on 10 segments, the
    node states re-integrated from rest at (y0, z0) (a trajectory of the model whatever the controls)."""
    pm = PointMassModel.from_model(model)
    tr = trim(pm)
    t = np.linspace(0.0, 10.0, 11)
    th = tr.theta_rad + math.radians(2.0) * np.sin(2 * math.pi * t / 10.0)
    T = tr.tension_N + 20.0 * np.sin(2 * math.pi * t / 10.0 + 0.5)
    nodes = reintegrate(pm, t, np.column_stack([th, T]))["node_states"]
    d = {"t_s": t.tolist(), "theta_rad": th.tolist(), "tension_N": T.tolist(), "y_m": nodes[:, 0].tolist(),
         "z_m": nodes[:, 1].tolist(), "ydot_m_s": nodes[:, 2].tolist(), "zdot_m_s": nodes[:, 3].tolist(),
         "energy_J": 0.0, "average_power_W": 0.0, "method": "test", "iterations": 0, "wall_s": 0.0,
         "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": pm.to_dict()}
    return pm, trajectory_from_dict(d), d


def test_zoh_against_scipy_and_the_scalar_closed_form():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(5, 4, 4)) * 30.0
    B = rng.normal(size=(5, 4, 2))
    Ad, Bd = zoh(A, B, 0.02)
    for k in range(5):
        M = np.zeros((6, 6))
        M[:4, :4], M[:4, 4:] = A[k] * 0.02, B[k] * 0.02
        E = expm(M)
        # both are exp of the same matrix (norm ~4, 3 squarings): rounding ~ 1e-15 x ||E||, 1e-12 relative is ample
        assert np.allclose(Ad[k], E[:4, :4], rtol=1e-12, atol=1e-12 * np.abs(E).max())
        assert np.allclose(Bd[k], E[:4, 4:], rtol=1e-12, atol=1e-12 * np.abs(E).max())
    # the stiff scalar mode of the point mass: a = -400 1/s, held input over 20 ms
    ad, bd = zoh(np.array([[-400.0]]), np.array([[1.0]]), 0.02)
    assert ad[0, 0] == pytest.approx(math.exp(-8.0), rel=1e-12)
    assert bd[0, 0] == pytest.approx((1 - math.exp(-8.0)) / 400.0, rel=1e-12)


def test_periodic_riccati_of_a_time_invariant_system_is_scipys_dare(model):
    """The point mass linearised at its trim (constant A, B), repeated as a 'periodic' plan of 50 steps: the
    periodic recursion must give scipy's discrete algebraic Riccati solution and its gain."""
    pm = PointMassModel.from_model(model)
    tr = trim(pm)
    _, Jx, Ju = pm.jacobian(pm.rhs, pm.x0[None], np.array([[tr.theta_rad, tr.tension_N]]))
    Ad, Bd = zoh(Jx, Ju, 0.02)
    Q, R = TrackingOptions(lateral=False).weights()
    K, P, periods = periodic_lqr(np.repeat(Ad, 50, axis=0), np.repeat(Bd, 50, axis=0), Q, R, tol=1e-13,
                                 max_periods=400)
    Ps = solve_discrete_are(Ad[0], Bd[0], Q, R)
    Ks = np.linalg.solve(R + Bd[0].T @ Ps @ Bd[0], Bd[0].T @ Ps @ Ad[0])
    # the recursion stops when P changes by < 1e-13 relative over a period; the DARE solver's own accuracy is
    # ~1e-12 relative for this conditioning (Q, R span 1e-4..1): 1e-9 bounds both for P and K
    assert np.allclose(P[0], Ps, rtol=1e-9, atol=1e-9 * np.abs(Ps).max())
    for k in (0, 25, 49):
        assert np.allclose(K[k], Ks, rtol=1e-9, atol=1e-9 * np.abs(Ks).max())


def test_the_reference_is_the_plans_reintegration(plan):
    pm, traj, _ = plan
    t, X, U = reference(traj, pm, 0.02)
    ri = reintegrate(pm, traj.t_s, np.column_stack([traj.theta_rad, traj.tension_N]))
    # Radau IIA (order 5) on 20 ms intervals against solve_ivp at rtol 1e-10: the node states agree to ~1e-6 m
    assert np.allclose(X[::50], ri["node_states"], rtol=0, atol=1e-5)


def test_tracking_the_point_mass_converges_to_the_plan_from_a_perturbed_start_in_gusts(plan):
    pm, traj, _ = plan
    trk = LQRTracker(traj)
    x0 = trk.X_ref[0] + np.array([3.0, 4.0, -4.0, 0.5, 1.0, -1.0])

    def gust(t):                              # +-1.5 m/s along the wind and +-1 m/s across, unknown to the tracker
        return math.sin(0.9 * t) + 0.5 * math.sin(2.7 * t + 1.0), math.sin(0.6 * t + 2.0)
    n = trk.n
    closed = fly_point_mass(trk, x0, 30.0, closed_loop=True, gust=gust)
    opened = fly_point_mass(trk, x0, 30.0, closed_loop=False, gust=gust)
    err_c = np.linalg.norm(closed["X"][:-1, :3] - np.tile(trk.X_ref[:-1, :3], (3, 1)), axis=1)
    err_o = np.linalg.norm(opened["X"][:-1, :3] - np.tile(trk.X_ref[:-1, :3], (3, 1)), axis=1)
    # the start is 6.4 m off; tracked, the error falls below a quarter of it by the third cycle and stays there in
    # the gusts (the +-1 m/s crosswind pushes it by about a metre); open loop it does not (the same plant and gusts:
    # the test can fail)
    assert err_c[0] == pytest.approx(math.sqrt(3.0 ** 2 + 4.0 ** 2 + 4.0 ** 2), rel=1e-12)
    assert np.max(err_c[2 * n:]) < 0.25 * err_c[0]
    assert np.max(err_o[2 * n:]) > 0.5 * err_c[0] > 2 * np.max(err_c[2 * n:])
    # every command inside the plan's bounds
    assert np.all(closed["U"][:, 0] >= pm.theta_min_rad - 1e-12) and np.all(closed["U"][:, 0] <= pm.theta_max_rad + 1e-12)
    assert np.all(np.abs(closed["U"][:, 1]) <= trk.options.roll_max_rad + 1e-12)
    assert np.all(np.abs(closed["U"][:, 2]) <= trk.options.yaw_max_rad + 1e-12)
    assert np.all(closed["U"][:, -1] >= 0.0) and np.all(closed["U"][:, -1] <= pm.tension_max_N + 1e-9)


def test_planar_tracker_tracks_the_planar_point_mass(plan):
    pm, traj, _ = plan
    trk = LQRTracker(traj, TrackingOptions(lateral=False))
    x0 = trk.X_ref[0] + np.array([4.0, -4.0, 1.0, -1.0])
    out = fly_point_mass(trk, x0, 30.0, gust=lambda t: (math.sin(0.9 * t), 0.0))
    err = np.linalg.norm(out["X"][:-1, :2] - np.tile(trk.X_ref[:-1, :2], (3, 1)), axis=1)
    assert np.max(err[2 * trk.n:]) < 0.25 * err[0]


def test_state_restore_round_trip(plan):
    _, traj, _ = plan
    a, b = LQRTracker(traj), LQRTracker(traj)
    a.update(0.02, a.X_ref[1] + 1.0)
    b.restore(json.loads(json.dumps(a.state())))
    assert np.array_equal(a.correction, b.correction) and a.updates == b.updates


def test_bad_inputs_are_tracking_errors(plan, model, tmp_path, capsys):
    _, traj, d = plan
    with pytest.raises(TrackingError, match="needs a trajectory"):
        LQRTracker.from_trajectory(None)
    bad = dict(d, point_mass_model={"mass_kg": 1.0})
    with pytest.raises(TrackingError, match="cannot be linearised"):
        LQRTracker(trajectory_from_dict(bad))
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(bad))
    for argv in (["simulate", "--tracking", "lqr", "--logs", str(tmp_path)],
                 ["simulate", "--trajectory", str(p), "--tracking", "lqr", "--logs", str(tmp_path)]):
        code = main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "--tracking lqr" in err[0], err


def test_corrections_reach_the_full_kite_and_stay_in_bounds(plan, model, tmp_path):
    """One second of the full kite tracking the plan: the commanded pitch and winch force are the schedule's
    plus the tracker's held correction, saturated to the plan's bounds, and the tracker's share of the wall time
    is reported."""
    pm, traj, _ = plan
    res = simulate(model, trajectory=traj, duration_s=1.0, logs_dir=tmp_path, record=False, tracking="lqr")
    s, ch = res.summary, res.channels
    assert s["status"] == "completed" and s["tracking"] == "lqr" and s["tracking_rate_hz"] == 50.0
    assert 0.0 < s["tracking_wall_fraction"] < 1.0
    sched = np.interp(ch["time_s"], traj.t_s, traj.theta_rad)
    d_theta = ch["pitch_desired_rad"] - sched
    assert np.max(np.abs(d_theta)) > 1e-6                        # corrected ...
    # the yaw correction reaches the kernel too (the planar plan's yaw is 0: what the desired yaw holds is the
    # tracker's), within its bound
    assert 1e-6 < np.max(np.abs(ch["yaw_desired_rad"])) <= TrackingOptions().yaw_max_rad + 1e-12
    assert np.all(ch["pitch_desired_rad"] <= pm.theta_max_rad + 1e-12)
    assert np.all(ch["winch_force_N"] >= 0.0) and np.all(ch["winch_force_N"] <= pm.tension_max_N + 1e-9)
    none = simulate(model, trajectory=traj, duration_s=1.0, logs_dir=tmp_path, record=False)
    # ... and without tracking the schedule itself (the paper's protocol): the kernel's interpolation of the same
    # table, ~1 ulp of the angle
    assert none.summary["tracking"] == "none"
    assert np.allclose(none.channels["pitch_desired_rad"], sched, rtol=0, atol=1e-12)


def test_sideslip_model_is_the_3d_point_mass_plus_a_side_force_normal_to_the_apparent_wind(plan):
    pm, traj, _ = plan
    trk = LQRTracker(traj)
    m = trk.model
    X = trk.X_ref[::250] + np.array([0.3, 0.0, 0.0, 0.4, 0.0, 0.0])   # off the plane: the apparent wind has an x part
    U3 = trk.U_ref[::250][:, [0, 1, 3]]
    U4 = trk.U_ref[::250].copy()
    # at psi = 0 the model is PointMass3D exactly (the same expression, the side force term is 0 * ...)
    assert np.array_equal(m.rhs(X, U4), trk.pm3.rhs(X, U3))
    U4[:, 2] = 0.05
    d = (m.rhs(X, U4) - trk.pm3.rhs(X, U3))[:, 3:6] * pm.mass_kg
    v = X[:, 3:6].copy()
    v[:, 1] += pm.wind_speed(X[:, 2])
    # the side force is horizontal, normal to the apparent wind, of size C_Y,psi q |v|^2 psi (relative rounding ~1e-15)
    assert np.allclose(d[:, 2], 0.0, atol=1e-12)
    assert np.allclose(np.sum(d * v, axis=1), 0.0, atol=1e-9 * np.max(np.abs(d)) * np.max(np.abs(v)))
    size = m.side_force_per_rad * pm.q_m2_kg_m3 * np.sum(v * v, axis=1) * 0.05
    assert np.allclose(np.linalg.norm(d, axis=1), size, rtol=1e-12)


def test_periodic_lqr_takes_per_step_weights():
    rng = np.random.default_rng(3)
    n, nx, nu = 20, 3, 2
    Ad = np.eye(nx) + 0.05 * rng.standard_normal((n, nx, nx))
    Bd = 0.1 * rng.standard_normal((n, nx, nu))
    Q, R = np.eye(nx), np.diag([1.0, 4.0])
    K1, P1, _ = periodic_lqr(Ad, Bd, Q, R)
    K2, P2, _ = periodic_lqr(Ad, Bd, np.repeat(Q[None], n, 0), np.repeat(R[None], n, 0))
    assert np.array_equal(K1, K2) and np.array_equal(P1, P2)       # the same arithmetic on the same numbers
    Rh = np.repeat(R[None], n, 0)
    Rh[5, 0, 0] *= 100.0                  # input 0 made expensive at step 5 only: its gain there shrinks
    K3, _, _ = periodic_lqr(Ad, Bd, Q, Rh)
    assert np.linalg.norm(K3[5, 0]) < 0.2 * np.linalg.norm(K1[5, 0])


@pytest.fixture(scope="module")
def crosswind_plan(model):
    """An 8 s crosswind 'plan' of the 3-D point mass: the bank swinging +-30 deg (one full period) at 2 deg above
    the trim pitch and the trim tension, from rest at (0, y0, z0); node states integrated by the tracker's Radau
    IIA steps (0.1 s), the attitude columns from the point mass's body attitude (a trajectory of the model
    whatever the controls, as a crosswind plan file holds it)."""
    from kite_exudyn.flight.tracking import _radau_step
    from kite_exudyn.frames import euler_from_dcm
    from optim.pointmass3d import PointMass3D
    pm = PointMassModel.from_model(model)
    m3, tr = PointMass3D(pm), trim(pm)
    t = np.linspace(0.0, 8.0, 17)
    U = np.column_stack([np.full(17, tr.theta_rad + math.radians(2.0)), math.radians(30.0) * np.sin(2 * math.pi * t / 8.0),
                         np.full(17, tr.tension_N)])
    X = np.empty((17, 6))
    X[0] = m3.x0
    for k in range(16):
        X[k + 1] = _radau_step(m3, _radau_step(m3, X[k], U[k], 0.5 * (U[k] + U[k + 1]), 0.25), 0.5 * (U[k] + U[k + 1]),
                               U[k + 1], 0.25)
    roll, pitch, yaw = euler_from_dcm(m3.body_dcm(X, U))
    d = {"t_s": t.tolist(), "theta_rad": pitch.tolist(), "pitch_rad": pitch.tolist(), "roll_rad": roll.tolist(),
         "yaw_rad": np.unwrap(yaw).tolist(), "tension_N": U[:, 2].tolist(), "x_m": X[:, 0].tolist(),
         "y_m": X[:, 1].tolist(), "z_m": X[:, 2].tolist(), "xdot_m_s": X[:, 3].tolist(), "ydot_m_s": X[:, 4].tolist(),
         "zdot_m_s": X[:, 5].tolist(), "bank_rad": U[:, 1].tolist(), "alpha_rad": m3.alpha(X, U).tolist(),
         "pattern": "crosswind", "energy_J": 0.0, "average_power_W": 0.0, "method": "test", "iterations": 0,
         "wall_s": 0.0, "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": pm.to_dict()}
    return pm, trajectory_from_dict(d), U, X


def test_crosswind_reference_carries_the_planners_inputs(crosswind_plan):
    """The crosswind tracker's reference: theta recovered from the file's alpha and node states (alpha + gamma) is
    the planner's pitch input (the file's theta_rad is the body's Euler pitch, 5-20 deg away at 30 deg of bank),
    and the reference re-integrated on 20 ms from the first node passes through the node states."""
    from optim.crosswind import planned_theta
    pm, traj, U, X = crosswind_plan
    # alpha = theta - gamma and back: two roundings of angles of ~0.3 rad
    assert np.allclose(planned_theta(traj, pm), U[:, 0], rtol=0, atol=1e-13)
    trk = LQRTracker(traj)
    assert trk.crosswind and trk.nu == 4 and trk.nx == 6
    assert np.allclose(trk.U_ref[::25, [0, 1, 3]], U, rtol=0, atol=1e-12) and np.all(trk.U_ref[:, 2] == 0.0)
    # the nodes were integrated on 0.25 s Radau steps, the reference on 20 ms: order 5, local error ~1e-4 m
    assert np.allclose(trk.X_ref[::25], X, rtol=0, atol=2e-3)


def test_crosswind_euler_map_is_the_attitudes_derivative(crosswind_plan):
    """The map from the attitude corrections (theta, bank, yaw) to the schedule's Euler corrections, against the
    body attitude of the corrected inputs: the residual of a 0.01 rad step is second order (~1e-4 rad), of a
    0.001 rad step 100 times smaller; at 30 deg of bank with the nose near the wind the bank is mostly roll."""
    from kite_exudyn.frames import euler_from_dcm
    pm, traj, _, _ = crosswind_plan
    trk = LQRTracker(traj)
    k = 100                                           # 2 s: bank 30 deg
    x, u = trk.X_ref[k], trk.U_ref[k][[0, 1, 3]]
    e0 = np.array(euler_from_dcm(trk.pm3.body_dcm(x, u)))
    for h in (1e-2, 1e-3):
        for j in (0, 1):
            du = np.zeros(3)
            du[j] = h
            e1 = np.array(euler_from_dcm(trk.pm3.body_dcm(x, u + du)))
            assert np.max(np.abs(e1 - e0 - trk.euler_map[k][:, j] * h)) < 2.0 * h * h
    assert trk.euler_map[k][0, 1] > 0.9
    assert np.array_equal(trk.euler_map[k][:, 2], [0.0, 0.0, 1.0])    # the yaw channel is the Euler yaw


def test_crosswind_riccati_at_one_point_is_scipys_dare(crosswind_plan):
    pm, traj, _, _ = crosswind_plan
    trk = LQRTracker(traj, TrackingOptions(bound_weight=1.0))
    Ad, Bd = trk.Ad[[100]], trk.Bd[[100]]
    Q, R = trk.options.weights()
    K, P, _ = periodic_lqr(np.repeat(Ad, 50, axis=0), np.repeat(Bd, 50, axis=0), Q, R, tol=1e-13, max_periods=400)
    Ps = solve_discrete_are(Ad[0], Bd[0], Q, R)
    Ks = np.linalg.solve(R + Bd[0].T @ Ps @ Bd[0], Bd[0].T @ Ps @ Ad[0])
    # as the planar case: the recursion stops at 1e-13 relative change, the DARE solver ~1e-12 relative
    assert np.allclose(P[0], Ps, rtol=1e-9, atol=1e-9 * np.abs(Ps).max())
    assert np.allclose(K[25], Ks, rtol=1e-9, atol=1e-9 * np.abs(Ks).max())


def test_crosswind_tracking_of_the_point_mass_converges_from_a_perturbed_start_in_gusts(crosswind_plan):
    pm, traj, _, _ = crosswind_plan
    trk = LQRTracker(traj)
    x0 = trk.X_ref[0] + np.array([3.0, 4.0, -4.0, 0.5, 1.0, -1.0])

    def gust(t):
        return math.sin(0.9 * t) + 0.5 * math.sin(2.7 * t + 1.0), math.sin(0.6 * t + 2.0)
    closed = fly_point_mass(trk, x0, 8.0, closed_loop=True, gust=gust)
    opened = fly_point_mass(trk, x0, 8.0, closed_loop=False, gust=gust)
    late = slice(250, 400)                        # 5-8 s
    err_c = np.linalg.norm(closed["X"][:-1, :3] - trk.X_ref[:-1, :3], axis=1)
    err_o = np.linalg.norm(opened["X"][:-1, :3] - trk.X_ref[:-1, :3], axis=1)
    # 6.4 m off at the start; tracked, below a fifth of it after 5 s in the gusts; open loop not (the test can fail)
    assert np.max(err_c[late]) < 0.2 * err_c[0]
    assert np.min(err_o[late]) > 2.0 * np.max(err_c[late])
    assert np.all(np.abs(closed["U"][:, 1] - np.interp(np.arange(len(closed["U"])) * trk.dt, trk.t, trk.U_ref[:, 1]))
                  <= trk.options.roll_max_rad + 1e-9)
    assert np.all(closed["U"][:, -1] >= 0.0) and np.all(closed["U"][:, -1] <= pm.tension_max_N + 1e-9)


def test_theta_limits_widen_the_pitch_saturation_beyond_the_plans_bounds(plan):
    """A plan made with a margin inside the kite's pitch limits: the tracker and the load pass saturate the pitch at
    the given limits, not at the plan's bounds."""
    pm, traj, _ = plan
    lim = (pm.theta_min_rad - 0.05, pm.theta_max_rad + 0.05)
    a, b = LQRTracker(traj), LQRTracker(traj, TrackingOptions(theta_limits_rad=lim))
    assert np.all(b.lo[:, 0] == lim[0]) and np.all(b.hi[:, 0] == lim[1])
    assert np.all(a.lo[:, 0] == pm.theta_min_rad) and tuple(b.load_bounds[:2]) == lim
