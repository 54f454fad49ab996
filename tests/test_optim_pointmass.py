"""optim.pointmass and optim.problem: trim against the paper, model-file values, hand-built trajectory."""

import math

import numpy as np
import pytest

from kite_exudyn.params import load_model
from optim import PointMassModel, PumpingCycleProblem, reintegrate, trim

EPS = np.finfo(float).eps


def closed_form_trim(model, area_m2=None, air_density=None):
    """(theta, T) holding the SPEC §7 point mass still at (y0, z0), by hand. At rest alpha = theta and the air meets
    the kite horizontally at U(z0) = U_ref (z0/z_ref)^p: lift q C_La theta up, drag q (a + b C_La^2 theta^2) downwind
    (q = rho S U^2 / 2), the tether pulls toward the winch along -r/|r|. Horizontal balance T (-y0)/|r| = drag,
    vertical q C_La theta = m g + T z0/|r| = m g + kappa drag with kappa = z0/(-y0): a quadratic in theta,
    kappa q b C_La^2 theta^2 - q C_La theta + (m g + kappa q a) = 0, whose small root (stable form) is the trim."""
    S = model.pointmass.area_m2 if area_m2 is None else area_m2
    rho = model.environment.air_density_kg_m3 if air_density is None else air_density
    (y0, z0), w, pmm = model.initial.position_m[1:], model.wind, model.pointmass
    U = w.reference_speed_m_s * (z0 / w.reference_height_m) ** w.exponent
    q, c, a, b = 0.5 * rho * S * U ** 2, pmm.lift_slope_per_rad, pmm.drag_a, pmm.drag_b
    kappa, mg = z0 / -y0, model.kiteplane.total_mass_kg * model.environment.gravity_m_s2
    A, B, C = kappa * q * b * c ** 2, -q * c, mg + kappa * q * a
    theta = 2 * C / (-B + math.sqrt(B * B - 4 * A * C))
    return theta, q * (a + b * (c * theta) ** 2) * math.hypot(y0, z0) / -y0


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
    assert pm.wind_exponent == pytest.approx(1 / 7, rel=EPS, abs=0)      # the file holds 1/7 to 17 digits
    assert pm.duration_s == 40.0 and pm.segments == 40
    assert pm.tension_max_N == 500.0 and pm.alpha_max_rad == pytest.approx(math.radians(20))


def test_trim_reproduces_the_paper(pm):
    tr = trim(pm)
    assert abs(tr.theta_deg - 0.65) <= 0.005          # paper: theta_eq = 0.65 deg (rounded)
    assert abs(tr.tension_N - 61.0) <= 0.5            # paper: T_eq = 61 N (rounded)
    # Brent's method stops at xtol = rtol = 1e-15 on theta ~ 0.011 rad: 1e-13 relative; the closed form's ~10 roundings
    # (a square root whose argument does not cancel: b is small) add ~1e-15; asserted 1e-10
    theta, T = closed_form_trim(load_model())
    assert tr.theta_rad == pytest.approx(theta, rel=1e-10) and tr.tension_N == pytest.approx(T, rel=1e-10)
    # the kite is held still: zero acceleration, alpha = theta at rest. The accelerations are sums of forces of ~60 N
    # on 1 kg that cancel: eps x 60 N / 1 kg x a few = 1e-14 m/s^2, plus theta's 1e-13 relative x dF/dtheta / m
    # (3e3 N/rad x 1e-15 rad = 3e-12): 1e-10
    assert tr.residual_m_s2 < 1e-10
    x = np.array([pm.y0_m, pm.z0_m, 0.0, 0.0])
    u = np.array([tr.theta_rad, tr.tension_N])
    assert np.allclose(pm.rhs(x, u), 0.0, rtol=0, atol=1e-10)
    # at rest the air comes horizontally: alpha = theta - atan2(0, U) = theta, one subtraction of 0: exact
    assert pm.alpha(x, u) == pytest.approx(tr.theta_rad, rel=EPS, abs=0)


def test_only_rho_S_enters_and_S_4p5_misses_the_paper():
    m = load_model()
    a = trim(PointMassModel.from_model(m))
    b = trim(PointMassModel.from_model(m.replace(pointmass__area_m2=4.25 * 2, environment__air_density_kg_m3=1.225 / 2)))
    # rho S = 2 S x rho/2 exactly (powers of two): the same balance, the same Brent iterates up to the rounding of
    # q; Brent's 1e-13 relative stopping bounds the difference (measured 0)
    assert a.theta_rad == pytest.approx(b.theta_rad, rel=1e-12) and a.tension_N == pytest.approx(b.tension_N, rel=1e-12)
    c = trim(PointMassModel.from_model(m.replace(pointmass__area_m2=4.5)))
    theta45, T45 = closed_form_trim(m, area_m2=4.5)
    assert c.theta_rad == pytest.approx(theta45, rel=1e-10) and c.tension_N == pytest.approx(T45, rel=1e-10)
    assert abs(c.theta_deg - 0.65) > 0.005 and abs(c.tension_N - 61.0) > 3.0      # the wing's 4.5 m^2 misses the paper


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
    # the guess's collocation defects are the trim's accelerations (1e-14 m/s^2) times 5 s segments, in tolerance
    # units: measured 1.8e-11; 1e-6
    assert ev.max_violation < 1e-6
    Xs = pr.simulate(U)                               # the collocation solve keeps it still
    # drift from the trim's residual acceleration (~1e-14 m/s^2: 1/2 a t^2 = 8e-12 m over 40 s) plus Newton's defect
    # tolerance 1e-11 on each of 8 segments: ~1e-10 m; energy T x that: 1e-8 J would be the bound, 1e-9 as measured 0
    assert np.max(np.abs(Xs - pm.x0)) < 1e-9
    assert abs(pr.energy(Xs, U)) < 1e-9
    r = reintegrate(pm, pr.t_nodes, U, samples=2)
    # Radau at rtol = atol = 1e-10 on states of ~900 m: 9e-8 m per step allowed, the kite at rest keeps the steps few
    # (measured 8e-17 m, 1e-12 J); 1e-6
    assert abs(r["energy_J"]) < 1e-6 and np.max(np.abs(r["final_state"] - pm.x0)) < 1e-6


def test_collocation_matches_solve_ivp_on_a_pumping_guess(pm):
    pr = PumpingCycleProblem(pm, segments=10)
    X, U = pr.switch_guess(16.0)
    r = reintegrate(pm, pr.t_nodes, U, samples=2)
    # the collocation's discretisation error on 4 s segments of the stiff dynamics (PLANNER_NOTES: modes of
    # -400 /s) against Radau at 1e-10: measured 1.2e-4 relative in energy, 0.039 m in position; 1e-3 and 0.1 m
    assert pr.energy(X, U) == pytest.approx(r["energy_J"], rel=1e-3)
    assert np.max(np.abs(pr.node_states(X)[:, :2] - r["node_states"][:, :2])) < 0.1
