"""The replay's engine against physics: the compiled load pass by hand, a ballistic flight, the tether's damped
oscillation in closed form."""

import math

import numpy as np
import pytest

from kite_exudyn.derivatives import body_loads, coefficient_table
from kite_exudyn.params import Derivatives, builtin_model_path, load_model
from kite_exudyn.replay.rigid_aircraft import ReplayDrive, RigidAircraftSystem, RigidState, held_index, replay_loads

AP2 = load_model(builtin_model_path("ampyx_ap2"))


def _drive(speed=0.0, gravity=(0.0, 0.0, 9.81), n=400, dt=0.02, wind=(0.0, 0.0, 0.0), deflections=(0.0, 0.0, 0.0)):
    t = np.arange(n) * dt
    return ReplayDrive(t, np.tile(deflections, (n, 1)), np.tile(wind, (n, 1)), np.full(n, speed), np.array(gravity))


def _no_aero(model):
    d = model.derivatives
    return model.replace(derivatives=Derivatives(reference_area_m2=d.reference_area_m2,
                                                 reference_span_m=d.reference_span_m,
                                                 reference_chord_m=d.reference_chord_m, alpha_min_rad=d.alpha_min_rad,
                                                 alpha_max_rad=d.alpha_max_rad, beta_max_rad=d.beta_max_rad),
                         tether__drag_coefficient=0.0)


def test_held_index_holds_each_sample_until_the_next():
    t = np.array([0.0, 0.02, 0.04, 0.06])
    assert [held_index(x, t) for x in (-1.0, 0.0, 0.01, 0.02, 0.02 - 1e-12, 0.059, 0.06, 9.0)] == [0, 0, 0, 1, 1, 2, 3, 3]


def test_the_load_pass_against_the_laws_by_hand():
    """Aerodynamics (derivatives.body_loads of A^T (v - wind)), a taut tether T = k s + c (e . v_a - L'),
    its drag rho c_d d l V^2 / 8 against the air velocity, gravity, and the tether's moment a x (A^T f) about
    the centre of mass, for an attachment 0.1 m ahead and 0.05 m below it."""
    rng = np.random.default_rng(7)
    A = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    A *= np.sign(np.linalg.det(A))
    r = np.array([-120.0, 280.0, -170.0])
    v = np.array([24.0, 26.0, 8.0])
    w = np.array([0.1, -0.2, 0.3])
    wind = np.array([-4.0, 13.0, 0.0])
    defl = np.array([0.02, -0.05, 0.01])
    att = np.array([0.1, 0.0, 0.05])
    S, b, c, rho, m, g = 3.0, 5.5, 3 / 5.5, 1.2, 36.8, 9.81
    k, cd_t, cdd = 748.0, 77.0, 1.2 * 0.002
    times = np.array([0.0, 1.0])
    speed = np.array([2.0, 2.0])
    reeled = np.array([0.0, 2.0])
    t = 0.4
    p = r + A @ att
    l = np.linalg.norm(p)
    L = l - 1.5 - 0.8                            # length0 + integral: stretch 1.5 m
    length0 = L - 2.0 * t
    table = coefficient_table(AP2.derivatives)
    F, M, aux = replay_loads(table, np.array([S, b, c, rho, m, 0.0, 0.0, g, *att]), np.array([k, cd_t, cdd]), t,
                             r, A.ravel(), v, w, times, np.tile(defl, (2, 1)), np.tile(wind, (2, 1)), speed, reeled,
                             length0)
    u = A.T @ (v - wind)
    Fb, Mb, V, al, be = body_loads(table, S, b, c, rho, *u, *w, *defl)
    e = p / l
    v_att = v + A @ np.cross(w, att)
    T = k * (l - L) + cd_t * (e @ v_att - 2.0)
    drag = -0.125 * rho * cdd * l * V * (v - wind)
    f_t = -T * e + drag
    F_want = A @ np.array(Fb) + f_t + m * g * np.array([0, 0, 1.0])
    M_want = np.array(Mb) + np.cross(att, A.T @ f_t)
    # sums of O(1e3) N terms, a few roundings each
    np.testing.assert_allclose(F, F_want, rtol=0, atol=1e-9)
    np.testing.assert_allclose(M, M_want, rtol=0, atol=1e-9)
    assert aux[0] == pytest.approx(T, rel=1e-12) and aux[1] == pytest.approx(V, rel=1e-14)
    assert aux[4] == pytest.approx(l, rel=1e-15) and aux[5] == pytest.approx(L, rel=1e-12)
    # a slack line pulls nothing
    F2, _, aux2 = replay_loads(table, np.array([S, b, c, rho, m, 0.0, 0.0, g, *att]), np.array([k, cd_t, 0.0]), t,
                               r, A.ravel(), v, w, times, np.tile(defl, (2, 1)), np.tile(wind, (2, 1)), speed, reeled,
                               length0 + 10.0)
    assert aux2[0] == 0.0 and np.allclose(F2, A @ np.array(Fb) + m * g * np.array([0, 0, 1.0]), atol=1e-9)


def test_a_ballistic_flight_is_the_parabola():
    """No aerodynamics, a slack line (the winch reels out at 50 m/s), no rotation: p = p0 + v0 t + g t^2 / 2.
    Generalized-alpha integrates a constant acceleration exactly (its accelerations start at the true one and
    stay there), so the flight is the parabola to rounding: 400 steps of O(300 m) sums, 400 x 300 x 2.2e-16 =
    3e-11 m (measured 1e-12 m); bound 1e-9 m."""
    model = _no_aero(AP2)
    st = RigidState(np.array([-120.0, 280.0, -170.0]), np.array([24.0, 26.0, 8.0]), np.eye(3), np.zeros(3))
    sysm = RigidAircraftSystem(model, _drive(speed=50.0), st, tension_N=0.0, start_time_s=0.0)
    assert sysm.solve(0.0, 2.0, output_step_s=0.02)
    for t, r, A, v, w, aux in sysm.samples[::10]:
        want = st.position_m + st.velocity_m_s * t + 0.5 * np.array([0, 0, 9.81]) * t * t
        np.testing.assert_allclose(r, want, rtol=0, atol=1e-9)
        np.testing.assert_allclose(v, st.velocity_m_s + np.array([0, 0, 9.81]) * t, rtol=0, atol=1e-9)
        assert aux[0] == 0.0 and np.array_equal(A, np.eye(3))


@pytest.mark.parametrize("h", [0.005, 0.0025])
def test_the_tether_is_a_damped_oscillator(h):
    """No aerodynamics, the aircraft on the line along x with a uniform 9.81 m/s^2 field pulling it outward (a
    static stretch m g / k = 0.48 m keeps the line taut), released 0.3 m beyond it at rest, the winch still: the
    stretch beyond the static one follows d0 e^(-zeta w t) (cos w_d t + zeta / sqrt(1 - zeta^2) sin w_d t) with
    w^2 = k / m (4.51 rad/s) and zeta = c / (2 sqrt(k m)) (0.233). Spectral radius 1 (the trapezoidal rule):
    the error is the rule's phase error, (w h)^2 / 12 per radian of phase (4.2e-5 at h = 5 ms), on the decaying
    amplitude: d0 e^(-zeta w t) w t (w h)^2 / 12 peaks at t = 1 / (zeta w) at 6.7e-5 d0 (measured 6.9e-5 d0; at
    h / 2, 1.7e-5 d0: second order). Bound 1e-4 d0 (h / 5 ms)^2."""
    model = _no_aero(AP2).replace(simulation__step_s=h, simulation__spectral_radius=1.0)
    k, c, m = model.tether.stiffness_N_m, model.tether.damping_N_s_m, model.kiteplane.total_mass_kg
    g = 9.81
    x0, s_eq, d0 = 400.0, m * g / k, 0.3
    st = RigidState(np.array([x0, 0.0, 0.0]), np.zeros(3), np.eye(3), np.zeros(3))
    sysm = RigidAircraftSystem(model, _drive(gravity=(g, 0, 0)), st, tension_N=k * (s_eq + d0), start_time_s=0.0)
    assert sysm.solve(0.0, 2.0, output_step_s=0.02)
    L = x0 - s_eq - d0
    wn = math.sqrt(k / m)
    z = c / (2 * math.sqrt(k * m))
    wd = wn * math.sqrt(1 - z * z)
    err = 0.0
    for t, r, A, v, w, aux in sysm.samples:
        d = d0 * math.exp(-z * wn * t) * (math.cos(wd * t) + z / math.sqrt(1 - z * z) * math.sin(wd * t))
        err = max(err, abs((r[0] - L - s_eq) - d))
        assert abs(r[1]) < 1e-12 and abs(r[2]) < 1e-12 and aux[0] > 0
    assert err < 1e-4 * d0 * (h / 0.005) ** 2
