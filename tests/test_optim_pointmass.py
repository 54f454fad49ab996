"""optim.pointmass and optim.problem: trim against the paper, model-file values, hand-built trajectory."""

import math

import numpy as np
import pytest

from kite_exudyn.params import load_model
from optim import PointMassModel, PumpingCycleProblem, reintegrate, trim


@pytest.fixture(scope="module")
def pm():
    return PointMassModel.from_model(load_model())


def test_parameters_come_from_the_model_file(pm):
    m = load_model()
    assert pm.area_m2 == m.pointmass.area_m2 == 4.25
    assert pm.air_density_kg_m3 == m.environment.air_density_kg_m3 == 1.225
    assert pm.mass_kg == m.kiteplane.total_mass_kg == 1.0
    assert pm.lift_slope_per_rad == 6.0 and pm.drag_a == 0.1 and pm.drag_b == 0.00406
    assert (pm.y0_m, pm.z0_m) == (-800.0, 400.0)
    assert pm.wind_exponent == pytest.approx(1 / 7)
    assert pm.duration_s == 40.0 and pm.segments == 40
    assert pm.tension_max_N == 500.0 and pm.alpha_max_rad == pytest.approx(math.radians(20))


def test_trim_reproduces_the_paper(pm):
    tr = trim(pm)
    assert abs(tr.theta_deg - 0.65) <= 0.005          # paper: theta_eq = 0.65 deg (rounded)
    assert abs(tr.tension_N - 61.0) <= 0.5            # paper: T_eq = 61 N (rounded)
    assert tr.residual_m_s2 < 1e-10
    # the kite is held still: zero acceleration, alpha = theta at rest
    x = np.array([pm.y0_m, pm.z0_m, 0.0, 0.0])
    u = np.array([tr.theta_rad, tr.tension_N])
    assert np.allclose(pm.rhs(x, u), 0.0, atol=1e-12)
    assert pm.alpha(x, u) == pytest.approx(tr.theta_rad, abs=1e-15)


def test_only_rho_S_enters_and_S_4p5_misses_the_paper():
    m = load_model()
    a = trim(PointMassModel.from_model(m))
    b = trim(PointMassModel.from_model(m.replace(pointmass__area_m2=4.25 * 2, environment__air_density_kg_m3=1.225 / 2)))
    assert a.theta_rad == pytest.approx(b.theta_rad, rel=1e-12) and a.tension_N == pytest.approx(b.tension_N, rel=1e-12)
    c = trim(PointMassModel.from_model(m.replace(pointmass__area_m2=4.5)))
    assert abs(c.theta_deg - 0.64) < 0.005 and abs(c.tension_N - 64.6) < 0.1   # does not give 61 N


def test_forces_point_the_right_way(pm):
    # at rest, zero pitch: no lift, drag blows the kite toward -y, gravity down
    x = np.array([pm.y0_m, pm.z0_m, 0.0, 0.0])
    a = pm.rhs(x, np.array([0.0, 0.0]))
    assert a[2] < 0 and a[3] == pytest.approx(-pm.gravity_m_s2)
    # positive pitch lifts
    assert pm.rhs(x, np.array([0.1, 0.0]))[3] > 0
    # tension pulls toward the winch (+y, -z from (-800, 400))
    d = pm.rhs(x, np.array([0.0, 100.0])) - a
    assert d[2] > 0 and d[3] < 0


def test_hand_built_constant_trim_trajectory_has_zero_energy_and_drift(pm):
    pr = PumpingCycleProblem(pm, segments=8)
    X, U = pr.equilibrium_guess()
    ev = pr.evaluate(X, U)
    assert ev.energy_J == 0.0                         # exactly: the kite is at rest, d|r|/dt = 0
    assert ev.max_violation < 1e-6
    Xs = pr.simulate(U)                               # the collocation solve keeps it still
    assert np.max(np.abs(Xs - pm.x0)) < 1e-9
    assert abs(pr.energy(Xs, U)) < 1e-9
    r = reintegrate(pm, pr.t_nodes, U, samples=2)
    assert abs(r["energy_J"]) < 1e-6 and np.max(np.abs(r["final_state"] - pm.x0)) < 1e-6


def test_collocation_matches_solve_ivp_on_a_pumping_guess(pm):
    pr = PumpingCycleProblem(pm, segments=10)
    X, U = pr.switch_guess(16.0)
    r = reintegrate(pm, pr.t_nodes, U, samples=2)
    assert pr.energy(X, U) == pytest.approx(r["energy_J"], rel=1e-3)
    assert np.max(np.abs(pr.node_states(X)[:, :2] - r["node_states"][:, :2])) < 0.1
