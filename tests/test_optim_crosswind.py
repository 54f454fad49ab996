"""optim.pointmass3d against the planar model (exact reduction), the body attitude, trajectory attitude fields."""

import json

import numpy as np
import pytest

from kite_exudyn.params import load_model
from optim import PointMassModel, trim
from optim.pointmass3d import PointMass3D, dcm_from_euler, euler_from_dcm
from optim.trajectory import TrajectoryError, read_trajectory, write_trajectory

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
    cw = plan(model, pattern="crosswind", segments=10, max_iterations=40)
    assert cw.pattern == "crosswind" and cw.status in ("optimal", "max_iterations")
    assert cw.energy_J >= planar.energy_J * (1 - 1e-9)
    d = cw.to_json()
    assert d["fraction_of_bound"] < 1.0 and len(d["C_fa"]) == 11 and len(d["x_m"]) == 11
    # one power law and a product, evaluated twice: a few eps
    assert d["power_bound_W"] == pytest.approx(pm.tension_max_N * float(pm.wind_speed(d["max_height_m"])), rel=1e-12)
