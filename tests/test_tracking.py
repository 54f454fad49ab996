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
    assert np.all(closed["U"][:, 2] >= 0.0) and np.all(closed["U"][:, 2] <= pm.tension_max_N + 1e-9)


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
    assert np.all(ch["pitch_desired_rad"] <= pm.theta_max_rad + 1e-12)
    assert np.all(ch["winch_force_N"] >= 0.0) and np.all(ch["winch_force_N"] <= pm.tension_max_N + 1e-9)
    none = simulate(model, trajectory=traj, duration_s=1.0, logs_dir=tmp_path, record=False)
    # ... and without tracking the schedule itself (the paper's protocol): the kernel's interpolation of the same
    # table, ~1 ulp of the angle
    assert none.summary["tracking"] == "none"
    assert np.allclose(none.channels["pitch_desired_rad"], sched, rtol=0, atol=1e-12)
