"""Tests of kite_exudyn.aero against Theodorsen's exact function, Wagner/Jones, closed forms (SPEC §5)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import signal
from scipy.integrate import solve_ivp
from scipy.special import hankel2
from scipy.spatial.transform import Rotation

from kite_exudyn.aero import (LOAD_POINT_NAMES, AeroSurfaces, effective_alpha, jones_dimensional,
                              jones_frequency_response, quasi_steady_lift_coefficient)
from kite_exudyn.frames import C1 as rot1
from kite_exudyn.params import load_model

MODEL = load_model()
RHO = MODEL.environment.air_density_kg_m3
OMEGA_F = MODEL.aerodynamics.alpha_rate_filter_rad_s
B_WING = MODEL.wing.chord_m / 2
K = np.linspace(0.01, 2.0, 400)
AIRSPEEDS = (5.0, 15.0, 40.0)


def theodorsen(k):
    """Independent reference: C(k) = H1(2)(k) / (H1(2)(k) + i H0(2)(k))."""
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def wagner(s):
    """Jones' exponential approximation of Wagner's function, s in semichords."""
    return 1 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


def wing_point(n=1):
    return AeroSurfaces.from_model(MODEL, ["wing_r1"] * n)


def flow(U, alpha, n=1):
    """Headwind at angle of attack alpha on a level wing: e_s = a1, e_c = a2 (nose), air from below."""
    v = U * np.array([0.0, np.cos(alpha), -np.sin(alpha)])
    return np.tile(v, (n, 1)), np.tile([1.0, 0, 0], (n, 1)), np.tile([0, 1.0, 0], (n, 1))


@pytest.mark.parametrize("U", AIRSPEEDS)
def test_dimensional_jones_matches_theodorsen(U):
    A, B, C, D = jones_dimensional(U, B_WING)
    _, H = signal.StateSpace(A, B, C, D).freqresp(w=K * U / B_WING)
    err = np.max(np.abs(H - theodorsen(K)))
    assert err <= 0.02
    assert np.max(np.abs(jones_frequency_response(K) - theodorsen(K))) <= 0.02


def _linearise(surf, U):
    """Numerical Jacobians of evaluate() at alpha = 0: d(rates)/d(x12, alpha), dC_L/d(x12, alpha)."""
    eps = 1e-7
    x0 = np.zeros((1, 3))

    def ev(x, alpha):
        v, es, ec = flow(U, alpha)
        x = x.copy()
        x[0, 2] = effective_alpha(alpha)          # filter settled: no added-mass term
        r = surf.evaluate(v, v, es, ec, x, RHO, OMEGA_F)
        return r.state_rate[0, :2], r.C_L[0]

    r0, c0 = ev(x0, 0.0)
    A = np.zeros((2, 2)); Cm = np.zeros((1, 2))
    for j in range(2):
        x = x0.copy(); x[0, j] = eps
        r, c = ev(x, 0.0)
        A[:, j] = (r - r0) / eps; Cm[0, j] = (c - c0) / eps
    r, c = ev(x0, eps)
    return A, ((r - r0) / eps).reshape(2, 1), Cm, np.array([[(c - c0) / eps]])


@pytest.mark.parametrize("U", AIRSPEEDS)
def test_evaluate_state_space_matches_theodorsen(U):
    """The per-point law itself, linearised, has C2 x Theodorsen's C(k) as its frequency response."""
    surf = wing_point()
    A, B, C, D = _linearise(surf, U)
    _, H = signal.StateSpace(A, B, C, D).freqresp(w=K * U / B_WING)
    assert np.max(np.abs(H / MODEL.wing.lift_slope_per_rad - theodorsen(K))) <= 0.02


@pytest.mark.parametrize("U", AIRSPEEDS)
def test_indicial_response_is_wagner(U):
    """Step in alpha at t = 0: C_L(t) / (C2 alpha) follows Wagner's function of s = U t / b."""
    surf = wing_point()
    alpha0 = 0.02
    v, es, ec = flow(U, alpha0)
    t_end = 60.0 * B_WING / U                      # 60 semichords

    def rhs(t, y):
        x = y.reshape(1, 3)
        return surf.evaluate(v, v, es, ec, x, RHO, OMEGA_F).state_rate.ravel()

    y0 = np.array([0.0, 0.0, alpha0])             # air at rest until 0+, filter at the new alpha
    t = np.linspace(0, t_end, 200)
    sol = solve_ivp(rhs, (0, t_end), y0, t_eval=t, rtol=1e-9, atol=1e-12, method="LSODA")
    CL = np.array([surf.evaluate(v, v, es, ec, sol.y[:, i].reshape(1, 3), RHO, OMEGA_F).C_L[0]
                   for i in range(len(t))])
    phi = CL / (MODEL.wing.lift_slope_per_rad * alpha0)
    assert np.max(np.abs(phi - wagner(U * t / B_WING))) <= 0.02
    # the same with scipy's step response of the dimensional state space (independent integrator)
    A, B, C, D = jones_dimensional(U, B_WING)
    _, y = signal.step(signal.StateSpace(A, B, C, D), T=t)
    assert np.max(np.abs(y - wagner(U * t / B_WING))) <= 0.02


def test_quasi_steady_limit_slow_motion():
    """Slowly oscillating alpha (k = 0.001): C_L -> C2 alpha."""
    surf = wing_point()
    U = 20.0
    w = 0.001 * U / B_WING
    a0, a1 = 0.05, 0.05

    def alpha(t):
        return a0 + a1 * np.sin(w * t)

    def rhs(t, y):
        v, es, ec = flow(U, alpha(t))
        return surf.evaluate(v, v, es, ec, y.reshape(1, 3), RHO, OMEGA_F).state_rate.ravel()

    t = np.linspace(20, 60, 9)
    sol = solve_ivp(rhs, (0, 60), surf.initial_state(alpha(0)).ravel(), t_eval=t, rtol=1e-8, atol=1e-10,
                    method="LSODA")
    C2 = MODEL.wing.lift_slope_per_rad
    for i, ti in enumerate(t):
        v, es, ec = flow(U, alpha(ti))
        CL = surf.evaluate(v, v, es, ec, sol.y[:, i].reshape(1, 3), RHO, OMEGA_F).C_L[0]
        assert abs(CL - quasi_steady_lift_coefficient(alpha(ti), C2)) <= 0.01 * C2 * a1


@pytest.mark.parametrize("name", LOAD_POINT_NAMES)
def test_steady_lift_and_drag_closed_form(name):
    surf = AeroSurfaces.from_model(MODEL, [name])
    U, alpha = 17.0, 0.1
    v, es, ec = flow(U, alpha)
    r = surf.evaluate(v, v, es, ec, surf.initial_state(alpha), RHO, OMEGA_F)
    S, C2, a, b = surf.area_m2[0], surf.C2[0], surf.drag_a[0], surf.drag_b[0]
    CL = C2 * alpha
    assert r.C_L[0] == pytest.approx(CL, rel=1e-12)
    assert r.alpha_qc_rad[0] == pytest.approx(alpha, rel=1e-12)
    assert np.linalg.norm(r.lift_N[0]) == pytest.approx(0.5 * RHO * S * CL * U ** 2, rel=1e-12)
    assert np.linalg.norm(r.drag_N[0]) == pytest.approx(0.5 * RHO * S * (a + b * CL ** 2) * U ** 2, rel=1e-12)
    assert np.allclose(r.state_rate, 0.0, atol=1e-12)
    assert r.lift_N[0, 2] > 0 and r.drag_N[0, 1] < 0   # lift up, drag downwind (-y)


def test_surface_constants_from_model():
    s = AeroSurfaces.from_model(MODEL)
    assert s.names == LOAD_POINT_NAMES
    assert np.allclose(s.area_m2[:6], MODEL.wing.span_m * MODEL.wing.chord_m / 3)
    assert np.allclose(s.semichord_m[:6], 0.375)
    f = MODEL.fuselage
    assert s.side_area_m2[9] == pytest.approx(f.length_m * 2 * f.radius_m)
    assert np.all(s.side_area_m2[:9] == 0)
    assert s.area_m2[6] == MODEL.horizontal_stabiliser.area_m2
    with pytest.raises(ValueError, match="unknown load point"):
        AeroSurfaces.from_model(MODEL, ["aileron"])


def test_alpha_is_pitch_of_kite_at_rest_in_headwind():
    theta = np.deg2rad(7.0)
    C_fa = rot1(theta)
    surf = wing_point()
    v_air = np.array([0.0, -10.0, 0.0])
    v = np.tile(-v_air, (1, 1))                                  # kite at rest
    r = surf.evaluate(v, v, C_fa[0:1], C_fa[1:2], surf.initial_state(theta), RHO, OMEGA_F)
    assert r.alpha_qc_rad[0] == pytest.approx(theta, rel=1e-12)


def test_sideslip_drag_closed_form():
    surf = AeroSurfaces.from_model(MODEL, ["fuselage"])
    v = np.array([[3.0, 10.0, 0.0]])                              # alpha = 0, sideslip along e_s
    es, ec = np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]])
    r = surf.evaluate(v, v, es, ec, np.zeros((1, 3)), RHO, OMEGA_F)
    f = MODEL.fuselage
    V = np.linalg.norm(v)
    expect = -0.5 * RHO * f.reference_area_m2 * f.drag_a * V * v[0] \
        - 0.5 * RHO * f.length_m * 2 * f.radius_m * f.sideslip_drag_coefficient * 3.0 * np.array([3.0, 0, 0])
    assert np.allclose(r.drag_N[0], expect, rtol=1e-12)


def _random_case(seed, n=10):
    rng = np.random.default_rng(seed)
    R = Rotation.random(n, random_state=rng).as_matrix()
    es, ec = R[:, :, 0], R[:, :, 1]
    v = rng.normal(size=(n, 3)) * rng.uniform(0.5, 60.0, size=(n, 1))
    return rng, es, ec, v


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_property_force_directions(seed):
    rng, es, ec, v = _random_case(seed)
    surf = AeroSurfaces.from_model(MODEL)
    x = rng.normal(size=(10, 3)) * [0.1, 5.0, 0.3]
    vm = v + rng.normal(size=(10, 3))
    r = surf.evaluate(v, vm, es, ec, x, RHO, OMEGA_F)
    L, Dr = r.lift_N, r.drag_N
    scale = np.linalg.norm(L, axis=1) * np.linalg.norm(v, axis=1) + 1e-300
    assert np.all(np.abs(np.einsum("ij,ij->i", L, v)) <= 1e-10 * scale)
    assert np.all(np.abs(np.einsum("ij,ij->i", L, es)) <= 1e-10 * np.linalg.norm(L, axis=1) + 1e-300)
    # drag antiparallel to v, except the fuselage's sideslip part along e_s
    side = surf.side_area_m2 > 0
    Dr_ns = Dr.copy()
    us = np.einsum("ij,ij->i", v, es)
    Dr_ns[side] += (0.5 * RHO * surf.side_area_m2 * surf.side_drag_coefficient * np.abs(us) * us)[side, None] * es[side]
    cos = np.einsum("ij,ij->i", Dr_ns, v) / (np.linalg.norm(Dr_ns, axis=1) * np.linalg.norm(v, axis=1))
    assert np.allclose(cos, -1.0, atol=1e-10)
    assert np.allclose(r.force_N, L + Dr)
    assert np.all(np.isfinite(r.state_rate)) and np.all(np.abs(r.alpha_qc_rad) <= np.pi)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.floats(0.1, 10.0))
def test_property_forces_scale_with_speed_squared(seed, lam):
    _, es, ec, v = _random_case(seed)
    surf = AeroSurfaces.from_model(MODEL)
    n = np.cross(es, ec)
    alpha = np.arctan2(-np.einsum("ij,ij->i", v, n), np.einsum("ij,ij->i", v, ec))
    x = surf.initial_state(alpha)                                # steady states at this alpha
    r1 = surf.evaluate(v, v, es, ec, x, RHO, OMEGA_F)
    r2 = surf.evaluate(lam * v, lam * v, es, ec, x, RHO, OMEGA_F)
    assert np.allclose(r2.force_N, lam ** 2 * r1.force_N, rtol=1e-10, atol=1e-12)
    assert np.allclose(r1.C_L, surf.C2 * effective_alpha(alpha), rtol=1e-12, atol=1e-14)
    assert np.allclose(r1.state_rate, 0.0, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.booleans())
def test_property_mirrored_flight_gives_mirrored_forces(seed, flip_span):
    rng, es, ec, v = _random_case(seed)
    surf = AeroSurfaces.from_model(MODEL)
    x = rng.normal(size=(10, 3)) * [0.1, 5.0, 0.3]
    vm = v + rng.normal(size=(10, 3))
    P = np.diag([-1.0, 1.0, 1.0])
    r = surf.evaluate(v, vm, es, ec, x, RHO, OMEGA_F)
    # the mirror image of a right-pointing span axis is left-pointing: the mirrored kite's right
    # axis is -P e_s (then alpha and states are unchanged); P e_s is also valid with negated states
    sgn = 1.0 if flip_span else -1.0
    rm = surf.evaluate(v @ P, vm @ P, sgn * es @ P, ec @ P, -sgn * x, RHO, OMEGA_F)
    assert np.allclose(rm.force_N, r.force_N @ P, rtol=1e-10, atol=1e-10)
    assert np.allclose(rm.alpha_qc_rad, -sgn * r.alpha_qc_rad, atol=1e-12)


def test_zero_and_reverse_airspeed_finite():
    surf = AeroSurfaces.from_model(MODEL)
    es, ec = np.tile([1.0, 0, 0], (10, 1)), np.tile([0, 1.0, 0], (10, 1))
    x = np.ones((10, 3))
    for v in (np.zeros((10, 3)), np.tile([0, -20.0, 0.0], (10, 1)), np.tile([0, 0.0, 30.0], (10, 1)),
              np.tile([0, 1e-300, 0], (10, 1))):
        r = surf.evaluate(v, v, es, ec, x, RHO, OMEGA_F)
        for arr in r:
            assert np.all(np.isfinite(arr))
    r = surf.evaluate(np.zeros((10, 3)), np.zeros((10, 3)), es, ec, x, RHO, OMEGA_F)
    assert np.all(r.force_N == 0.0)


def test_reverse_flow_and_broadside_lift_law():
    """alpha = 180 deg - eps: the plate is flown backwards, C_L ~ C2 (alpha - pi); 90 deg: no lift."""
    surf = wing_point()
    C2 = MODEL.wing.lift_slope_per_rad
    eps = 0.03
    for alpha, expect in ((np.pi - eps, -C2 * eps), (-np.pi + eps, C2 * eps), (np.pi / 2, 0.0),
                          (np.pi / 4, C2 * np.pi / 4)):
        v, es, ec = flow(10.0, alpha)
        r = surf.evaluate(v, v, es, ec, surf.initial_state(alpha), RHO, OMEGA_F)
        assert r.C_L[0] == pytest.approx(expect, abs=1e-9)
    a = np.linspace(-np.pi, np.pi, 20001)
    assert np.max(np.abs(np.diff(effective_alpha(a)))) < 2.1 * (a[1] - a[0])    # continuous
    assert np.allclose(effective_alpha(a[np.abs(a) <= np.pi / 4]), a[np.abs(a) <= np.pi / 4])


def test_added_mass_term_is_dimensionless_rate():
    """C_L gets C1 (d alpha_mc/dt) b / U with d alpha_mc/dt = omega_f (alpha_mc - alpha_f)."""
    surf = wing_point()
    U, alpha, af = 12.0, 0.05, 0.04
    v, es, ec = flow(U, alpha)
    x = np.array([[0.0, alpha / 0.01365, af]])
    r = surf.evaluate(v, v, es, ec, x, RHO, OMEGA_F)
    rate = OMEGA_F * (alpha - af)
    assert r.state_rate[0, 2] == pytest.approx(rate)
    assert r.C_L[0] == pytest.approx(MODEL.wing.lift_slope_per_rad * alpha
                                     + MODEL.wing.added_mass_coefficient * rate * B_WING / U, rel=1e-12)
