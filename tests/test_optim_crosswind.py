"""optim.pointmass3d against the planar model (exact reduction), the body attitude, trajectory attitude fields."""

import json

import numpy as np
import pytest

from kite_exudyn.params import load_model
from optim import PointMassModel, trim
from optim.pointmass3d import PointMass3D, dcm_from_euler, euler_from_dcm
from kite_exudyn.trajectory import TrajectoryError, read_trajectory, write_trajectory

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def pm():
    return PointMassModel.from_model(load_model())


def _planar_samples(pm, n=200, seed=0):
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(-900, -600, n), rng.uniform(300, 700, n), rng.uniform(-8, 8, n),
                         rng.uniform(-10, 10, n)])
    U = np.column_stack([rng.uniform(pm.theta_min_rad, pm.theta_max_rad, n), rng.uniform(0, pm.tension_max_N, n)])
    X3 = np.column_stack([np.zeros(n), X[:, 0], X[:, 1], np.zeros(n), X[:, 2], X[:, 3]])
    U3 = np.column_stack([U[:, 0], np.zeros(n), U[:, 1]])
    return X, U, X3, U3


def test_3d_model_reduces_to_the_planar_one_in_the_y_z_plane(pm):
    # zero bank, x = xdot = 0, v_y = ydot + U(z) > 0 (|ydot| <= 8 m/s < U >= 13.8 m/s here)
    X, U, X3, U3 = _planar_samples(pm)
    m3 = PointMass3D(pm)
    f, f3 = pm.rhs(X, U), m3.rhs(X3, U3)
    # Same formulas in another operation order (cross products, a normalised lift direction, the
    # gamma = atan2 form of alpha): each acceleration is a sum of a few terms of size <= F = max|f|,
    # each with a relative rounding of a few eps, so |difference| <= 64 eps F leaves a margin of ~10
    # over the ~6 roundings per term (measured 3.5e-16 F).
    F = np.max(np.abs(f))
    assert np.max(np.abs(f3[:, [1, 2, 4, 5]] - f)) <= 64 * EPS * F
    assert np.max(np.abs(f3[:, [0, 3]])) == 0.0       # no crosswind force: exactly zero terms
    # alpha: theta - atan2 in both, |alpha| <= 2 rad: a few eps absolute
    assert np.max(np.abs(m3.alpha(X3, U3) - pm.alpha(X, U))) <= 16 * EPS * 2
    P = np.max(np.abs(pm.radial_power(X, U)))
    assert np.max(np.abs(m3.radial_power(X3, U3) - pm.radial_power(X, U))) <= 16 * EPS * P


def test_planar_motion_stays_planar_and_matches_the_planar_trajectory(pm):
    # integrate both models with the same inputs (explicit midpoint, small step): identical y-z paths
    m3 = PointMass3D(pm)
    tr = trim(pm)
    x, x3 = pm.x0.copy(), m3.x0.copy()
    h = 1e-3
    for k in range(2000):
        u = np.array([tr.theta_rad + 0.2 * np.sin(k * h), tr.tension_N + 50.0 * np.cos(k * h)])
        u3 = np.array([u[0], 0.0, u[1]])
        x = x + h * pm.rhs(x + 0.5 * h * pm.rhs(x, u), u)
        x3 = x3 + h * m3.rhs(x3 + 0.5 * h * m3.rhs(x3, u3), u3)
    assert x3[0] == 0.0 and x3[3] == 0.0
    # per-step differences of 64 eps F (above) accumulate over 2000 steps at most linearly (the
    # motion is stable on this 2 s arc): positions ~1e3 m, so 2000 x 1e3 x 64 eps ~ 3e-8 m
    assert np.max(np.abs(x3[[1, 2, 4, 5]] - x)) <= 2000 * 1e3 * 64 * EPS


def test_body_attitude_at_the_planar_trim_is_C1_theta(pm):
    m3 = PointMass3D(pm)
    tr = trim(pm)
    C = m3.body_dcm(m3.x0, np.array([tr.theta_rad, 0.0, tr.tension_N]))
    assert np.allclose(C, dcm_from_euler(0.0, tr.theta_rad, 0.0), rtol=0, atol=8 * EPS)
    assert np.allclose(C @ C.T, np.eye(3), rtol=0, atol=8 * EPS)
    assert C[1, 1] > 0.99                                  # nose toward +y, the winch
    roll, pitch, yaw = euler_from_dcm(C)
    assert abs(roll) <= 8 * EPS and abs(yaw) <= 8 * EPS and pitch == pytest.approx(tr.theta_rad, abs=8 * EPS)


def test_euler_round_trip():
    rng = np.random.default_rng(1)
    r, p, y = rng.uniform(-1, 1, 50), rng.uniform(-1.2, 1.2, 50), rng.uniform(-3, 3, 50)
    r2, p2, y2 = euler_from_dcm(dcm_from_euler(r, p, y))
    # products of three rotations and one arcsin/arctan2: a few eps; arcsin near |pitch| 1.2 amplifies
    # by 1/cos(1.2) = 2.8
    assert np.max(np.abs(np.array([r2 - r, p2 - p, y2 - y]))) <= 64 * EPS


def _traj(n=5):
    t = np.linspace(0, 40, n)
    return {"t_s": t.tolist(), "theta_rad": np.linspace(0, 0.4, n).tolist(), "tension_N": [61.0] * n,
            "y_m": [-800.0] * n, "z_m": [400.0] * n, "ydot_m_s": [0.0] * n, "zdot_m_s": [0.0] * n,
            "energy_J": 0.0, "average_power_W": 0.0, "method": "scp", "iterations": 3, "wall_s": 0.1,
            "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": {"mass_kg": 1.0}}


def test_old_planar_files_read_with_a_wings_level_attitude(tmp_path):
    tr = read_trajectory(write_trajectory(tmp_path / "t.json", _traj()))
    assert tr.pattern == "planar" and np.all(tr.roll_rad == 0) and np.all(tr.yaw_rad == 0)
    assert np.array_equal(tr.pitch_rad, tr.theta_rad) and np.all(tr.x_m == 0)
    C = tr.attitude_at(5.0)
    assert np.allclose(C, dcm_from_euler(0.0, 0.05, 0.0), rtol=0, atol=8 * EPS)
    again = read_trajectory(write_trajectory(tmp_path / "u.json", tr.to_dict()))
    assert np.array_equal(again.C_fa, tr.C_fa)


def test_attitude_fields_are_validated(tmp_path):
    d = _traj()
    d["roll_rad"] = [0.0] * 4
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(TrajectoryError, match="roll_rad"):
        read_trajectory(p)
    d = _traj()
    d["C_fa"] = (2 * np.tile(np.eye(3), (5, 1, 1))).tolist()
    p.write_text(json.dumps(d))
    with pytest.raises(TrajectoryError, match="C_fa"):
        read_trajectory(p)


def test_planar_optimum_is_feasible_in_3d_and_the_crosswind_plan_is_never_worse():
    from optim import PointMassModel, SCPOptions, plan
    from optim.crosswind import CrosswindProblem, CrosswindSCP, from_planar
    model = load_model()
    pm = PointMassModel.from_model(model)
    planar = plan(model, segments=10)
    pr = CrosswindProblem(pm, segments=10)
    U3 = from_planar(planar.theta_rad, planar.tension_N)
    X3 = pr.simulate(U3)
    ev = pr.evaluate(X3, U3)
    # the lifted planar plan is a 3-D trajectory in the y-z plane meeting every 3-D constraint
    assert ev.max_violation <= 1.0 and np.max(np.abs(X3[:, [0, 3]])) == 0.0
    # same discretisation and quadrature, same numbers up to the rounding of the 3-D formulas
    # (64 eps per acceleration, above) accumulated through 60 collocation points: 1e-9 relative
    assert ev.energy_J == pytest.approx(planar.energy_J, rel=1e-9)
    cw = plan(model, pattern="crosswind", segments=10, max_iterations=40, planar_plan=planar)
    assert cw.pattern == "crosswind" and cw.status in ("optimal", "max_iterations")
    assert cw.energy_J >= planar.energy_J * (1 - 1e-9)
    assert any(r["start"] == "planar optimum" for r in cw.starts)      # the given planar plan, lifted
    d = cw.to_json()
    # the bound T_max U(z_max): average power above it would be a defect (reel-out faster than the wind)
    assert d["fraction_of_bound"] < 1.0 and len(d["C_fa"]) == 11 and len(d["x_m"]) == 11
    # one power law and a product, evaluated twice: a few eps
    assert d["power_bound_W"] == pytest.approx(pm.tension_max_N * float(pm.wind_speed(d["max_height_m"])), rel=1e-12)
    assert d["fraction_of_estimate"] == pytest.approx(cw.average_power_W / d["steady_cycle_estimate_W"], rel=1e-12)
    with pytest.raises(TypeError, match="planar_plan"):
        plan(model, segments=10, planar_plan=planar)        # a crosswind-only option on a planar plan


def _random_states(pm, n=300, seed=3):
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(-300, 300, n), rng.uniform(-1100, -500, n), rng.uniform(150, 700, n),
                         rng.uniform(-25, 25, n), rng.uniform(-25, 25, n), rng.uniform(-15, 15, n)])
    U = np.column_stack([rng.uniform(pm.theta_min_rad, pm.theta_max_rad, n), rng.uniform(-1.4, 1.4, n),
                         rng.uniform(0, pm.tension_max_N, n)])
    return X, U


def test_energy_balance_of_the_3d_point_mass(pm):
    # the identity behind optim.crosswind.steady_cycle_estimate, for any state and input:
    #   T (u_r - d|r|/dt) = D |v_a| + m g z' + m r'.r'' - m r''.w,   w = -U(z) a2 the wind, v_a = r' - w,
    # u_r = w . r/|r|, D |v_a| = q C_D |v_a|^3 (lift does no work on v_a: it is normal to it)
    m3 = PointMass3D(pm)
    X, U = _random_states(pm)
    acc = m3.rhs(X, U)[:, 3:]
    r, v = X[:, :3], X[:, 3:]
    w = np.zeros_like(v)
    w[:, 1] = -pm.wind_speed(X[:, 2])
    va = v - w
    rn = np.linalg.norm(r, axis=1)
    ur = np.sum(w * r, axis=1) / rn
    cl = pm.lift_slope_per_rad * m3.alpha(X, U)
    cd = pm.drag_a + pm.drag_b * cl ** 2
    m, g, q, T = pm.mass_kg, pm.gravity_m_s2, pm.q_m2_kg_m3, U[:, 2]
    lhs = T * (ur - m3.radial_speed(X))
    rhs = (q * cd * np.linalg.norm(va, axis=1) ** 3 + m * g * v[:, 2] + m * np.sum(v * acc, axis=1)
           - m * np.sum(acc * w, axis=1))
    # each side is a sum of products of forces (<= F = lift + drag + T + m g) and speeds (<= V = |r'| + U);
    # the accelerations carry a rounding of a few eps of F/m, so the sides agree to 64 eps F V (a margin of
    # ~10 over the ~6 roundings per term)
    F = q * (np.abs(cl) + cd) * np.linalg.norm(va, axis=1) ** 2 + T + m * g
    V = np.linalg.norm(v, axis=1) + pm.wind_speed(X[:, 2])
    assert np.all(np.abs(lhs - rhs) <= 64 * EPS * F * V)


def test_steady_crosswind_flight_reels_out_as_the_estimate_says(pm):
    # a steady crosswind state of the 3-D point mass at the start position, T = T_max, alpha = alpha_max
    # (the estimate's reel-out point), bank 0.9 rad: velocity and pitch from r'' = 0 and alpha = 20 deg
    from scipy.optimize import fsolve
    from optim.crosswind import steady_cycle_estimate
    m3 = PointMass3D(pm)
    r = np.array([0.0, pm.y0_m, pm.z0_m])
    T, bank = pm.tension_max_N, 0.9

    def f(z):
        x, u = np.r_[r, z[:3]], np.array([z[3], bank, T])
        return np.r_[m3.rhs(x, u)[3:], 100.0 * (m3.alpha(x, u) - pm.alpha_max_rad)]

    z0 = np.r_[12.0 * r / np.linalg.norm(r) + np.array([9.5, 0.0, 0.0]), 0.5]
    z, _, ier, msg = fsolve(f, z0, full_output=True, xtol=1e-13)
    assert ier == 1, msg
    x = np.r_[r, z[:3]]
    assert np.max(np.abs(m3.rhs(x, np.array([z[3], bank, T]))[3:])) < 1e-9        # steady (fsolve to 1e-13)
    est = steady_cycle_estimate(pm)
    assert est.alpha_out_rad == pytest.approx(pm.alpha_max_rad, abs=1e-8)        # least slip at alpha_max
    # exactly, at a steady state: d|r|/dt = u_r - slip (|F|/T)^1.5 - m g z'/T with |F| = |T r/|r| + m g a3|
    # (the aerodynamic force balances tension and weight); the estimate drops the weight (|F| = T, no m g z'),
    # so it is off by at most slip ((1 + m g/T)^1.5 - 1) + m g |z'|/T (0.12 m/s here, of 12.4 m/s)
    mg = pm.mass_kg * pm.gravity_m_s2
    tol = est.reel_out_slip_m_s * ((1 + mg / T) ** 1.5 - 1) + mg * abs(z[2]) / T
    assert abs(m3.radial_speed(x) - est.reel_out_m_s) <= tol
    assert est.reel_out_m_s == pytest.approx(est.radial_wind_m_s - est.reel_out_slip_m_s, rel=1e-15)


def test_steady_cycle_estimate_closes_its_cycle_and_is_the_best_reel_in_speed(pm):
    from optim.crosswind import steady_cycle_estimate
    e = steady_cycle_estimate(pm)
    # the same length paid out and hauled in, within the cycle's duration
    assert e.reel_out_s * e.reel_out_m_s == pytest.approx(e.reel_in_s * e.reel_in_m_s, rel=1e-12)
    assert e.reel_out_s + e.reel_in_s == pytest.approx(pm.duration_s, rel=1e-12)
    # reel-in tension: parasitic drag in the radial relative wind (the least any reel-in can pay)
    assert e.reel_in_tension_N == pytest.approx(pm.q_m2_kg_m3 * pm.drag_a * (e.radial_wind_m_s + e.reel_in_m_s) ** 2,
                                                rel=1e-12)
    L = e.reel_out_s * e.reel_out_m_s
    assert e.energy_J == pytest.approx(L * (pm.tension_max_N - e.reel_in_tension_N), rel=1e-12)

    def energy(vi):            # the same cycle at another reel-in speed, written out here
        ti = pm.duration_s * e.reel_out_m_s / (e.reel_out_m_s + vi)
        return ti * vi * (pm.tension_max_N - pm.q_m2_kg_m3 * pm.drag_a * (e.radial_wind_m_s + vi) ** 2)

    # the maximum (bounded scalar search to 1e-9 m/s): 0.5 m/s either side gives less
    assert energy(e.reel_in_m_s) == pytest.approx(e.energy_J, rel=1e-12)
    assert energy(e.reel_in_m_s - 0.5) < e.energy_J and energy(e.reel_in_m_s + 0.5) < e.energy_J
    # the radial wind at the start: the shear law at z0 times cos(elevation)
    assert e.radial_wind_m_s == pytest.approx(float(pm.wind_speed(pm.z0_m)) * -pm.y0_m / np.hypot(pm.y0_m, pm.z0_m),
                                              rel=1e-14)
