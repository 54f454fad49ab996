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
EPS = np.finfo(float).eps
# SPEC §5's state space of Jones' approximation in s_bar = s b / U (companion form), written out here
JONES_A1, JONES_A0, JONES_C1, JONES_C0, JONES_D = 0.3455, 0.01365, 0.1081, 0.006825, 0.5


def theodorsen(k):
    """Independent reference: C(k) = H1(2)(k) / (H1(2)(k) + i H0(2)(k))."""
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def wagner(s):
    """Jones' exponential approximation of Wagner's function, s in semichords."""
    return 1 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


def jones_transfer(k):
    """The SPEC state space's transfer function at s_bar = i k, by hand: D + (C1 s + C0) / (s^2 + A1 s + A0)
    (companion form: (s I - A)^-1 B = [s, 1] / (s^2 + A1 s + A0))."""
    sb = 1j * np.asarray(k, dtype=float)
    return JONES_D + (JONES_C1 * sb + JONES_C0) / (sb * sb + JONES_A1 * sb + JONES_A0)


def jones_indicial(s):
    """Its unit-step response in semichords, 1 + r1 e^(p1 s) + r2 e^(p2 s), from the poles p1,2 of s^2 + A1 s + A0
    (-0.0455, -0.3) and the residues of G(p) / p there (partial fractions, by hand)."""
    p1, p2 = np.roots([1.0, JONES_A1, JONES_A0])
    num = lambda p: JONES_D * (p * p + JONES_A1 * p + JONES_A0) + JONES_C1 * p + JONES_C0  # noqa: E731
    r1, r2 = num(p1) / (p1 * (p1 - p2)), num(p2) / (p2 * (p2 - p1))
    return 1.0 + r1 * np.exp(p1 * np.asarray(s)) + r2 * np.exp(p2 * np.asarray(s))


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
    # the scaling with U and b is exact: the dimensional response at omega = k U / b is the non-dimensional one at k,
    # to the rounding of freqresp's complex solve (O(1) entries, cond(i omega - A) < 1e2: ~1e2 eps; measured 4e-16)
    assert np.max(np.abs(H - jones_transfer(K))) <= 1e-12
    # Jones' approximation's own error against Theodorsen's C(k) (a property of the approximation, not of rounding):
    # max |dC| = 0.0146 over 0.01 <= k <= 2 (SPEC: about 0.015); 0.02 bounds it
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
    # the law is linear in the states and in alpha up to alpha^3/3 (relative 1e-14 at the 1e-7 forward step), so the
    # forward differences recover the state space to rounding (measured 6e-16); plus freqresp's ~1e2 eps: 1e-12
    assert np.max(np.abs(H / MODEL.wing.lift_slope_per_rad - jones_transfer(K))) <= 1e-12
    assert np.max(np.abs(H / MODEL.wing.lift_slope_per_rad - theodorsen(K))) <= 0.02     # Jones' 0.0146, above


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
    s = U * t / B_WING
    # LSODA at rtol 1e-9 on states of O(alpha0 / A0) = 1.5 over ~1e2 steps: ~1e-7 of phi = O(1); asserted 1e-6
    assert np.max(np.abs(phi - jones_indicial(s))) <= 1e-6
    # the same with scipy's step response of the dimensional state space (independent integrator, lsim's exact
    # discretisation of a linear system: rounding only)
    A, B, C, D = jones_dimensional(U, B_WING)
    _, y = signal.step(signal.StateSpace(A, B, C, D), T=t)
    assert np.max(np.abs(y - jones_indicial(s))) <= 1e-6
    # Jones' published Wagner exponentials (0.165, 0.335) round the state space's residues (0.16483, 0.33517):
    # they differ by at most 1.0e-4 over 60 semichords; asserted 5e-4
    assert np.max(np.abs(phi - wagner(s))) <= 5e-4


def test_quasi_steady_limit_slow_motion():
    """Slowly oscillating alpha (k = 0.001): C_L -> C2 alpha, within the Jones function's lag |G(ik) - 1| = 0.0047;
    and it is exactly the linear steady-state response: C2 (a0 + a1 Im[G(ik) e^(i w t)]) + the added-mass term
    C1 (b/U) times alpha's rate through the alpha filter, i w omega_f / (i w + omega_f) (the start-up transient has
    decayed by e^-48 at t = 20 s on the slow pole 0.0455 U/b)."""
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
    C2, C1 = MODEL.wing.lift_slope_per_rad, MODEL.wing.added_mass_coefficient
    G = jones_transfer(0.001)
    lag = abs(G - 1.0)
    for i, ti in enumerate(t):
        v, es, ec = flow(U, alpha(ti))
        CL = surf.evaluate(v, v, es, ec, sol.y[:, i].reshape(1, 3), RHO, OMEGA_F).C_L[0]
        ph = np.exp(1j * w * ti)
        linear = C2 * (a0 + a1 * np.imag(G * ph)) + C1 * B_WING / U * a1 * np.imag(1j * w * OMEGA_F / (1j * w + OMEGA_F) * ph)
        # LSODA at rtol 1e-8 on states of O(a / A0) ~ 7: ~1e-7 of C2 a1; asserted 1e-6
        assert abs(CL - linear) <= 1e-6 * C2 * a1
        # the quasi-steady law, within the lag (plus the added-mass term, C1 k a1 = 1e-4 a1: 2e-5 of C2 a1)
        assert abs(CL - quasi_steady_lift_coefficient(alpha(ti), C2)) <= 1.1 * lag * C2 * a1


@pytest.mark.parametrize("name", LOAD_POINT_NAMES)
def test_steady_lift_and_drag_closed_form(name):
    surf = AeroSurfaces.from_model(MODEL, [name])
    U, alpha = 17.0, 0.1
    v, es, ec = flow(U, alpha)
    r = surf.evaluate(v, v, es, ec, surf.initial_state(alpha), RHO, OMEGA_F)
    S, C2, a, b = surf.area_m2[0], surf.C2[0], surf.drag_a[0], surf.drag_b[0]
    CL = C2 * alpha
    # each quantity is a product of a few factors, a norm and an atan2 / arcsin(sin) of O(1) angles, in either code:
    # a few tens of eps relative (measured <= 4e-15); 1e-12 leaves two orders for other CPUs' libm
    assert r.C_L[0] == pytest.approx(CL, rel=1e-12)
    assert r.alpha_qc_rad[0] == pytest.approx(alpha, rel=1e-12)
    assert np.linalg.norm(r.lift_N[0]) == pytest.approx(0.5 * RHO * S * CL * U ** 2, rel=1e-12)
    assert np.linalg.norm(r.drag_N[0]) == pytest.approx(0.5 * RHO * S * (a + b * CL ** 2) * U ** 2, rel=1e-12)
    # steady Jones states: A x + B alpha = 0 with |A| ~ U/b = 45 /s and x ~ alpha / A0 = 7: ~45 x 7 x eps = 7e-14
    assert np.allclose(r.state_rate, 0.0, rtol=0, atol=1e-12)
    assert r.lift_N[0, 2] > 0 and r.drag_N[0, 1] < 0   # lift up, drag downwind (-y)


def test_surface_constants_from_model():
    s = AeroSurfaces.from_model(MODEL)
    assert s.names == LOAD_POINT_NAMES
    # products and quotients of the model's numbers: <= 2 eps relative (the same operations in another order)
    assert np.allclose(s.area_m2[:6], MODEL.wing.span_m * MODEL.wing.chord_m / 3, rtol=4 * EPS, atol=0)
    assert np.allclose(s.semichord_m[:6], 0.375, rtol=4 * EPS, atol=0)
    f = MODEL.fuselage
    assert s.side_area_m2[9] == pytest.approx(f.length_m * 2 * f.radius_m, rel=4 * EPS, abs=0)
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
    assert r.alpha_qc_rad[0] == pytest.approx(theta, rel=1e-12)        # cos/sin of theta, then atan2: a few eps


def test_sideslip_drag_closed_form():
    surf = AeroSurfaces.from_model(MODEL, ["fuselage"])
    v = np.array([[3.0, 10.0, 0.0]])                              # alpha = 0, sideslip along e_s
    es, ec = np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]])
    r = surf.evaluate(v, v, es, ec, np.zeros((1, 3)), RHO, OMEGA_F)
    f = MODEL.fuselage
    V = np.linalg.norm(v)
    expect = -0.5 * RHO * f.reference_area_m2 * f.drag_a * V * v[0] \
        - 0.5 * RHO * f.length_m * 2 * f.radius_m * f.sideslip_drag_coefficient * 3.0 * np.array([3.0, 0, 0])
    assert np.allclose(r.drag_N[0], expect, rtol=1e-12, atol=0)      # products of a few factors: ~10 eps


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
    # the law builds the lift as k ((v.e_c) n - (v.n) e_c): L.v = k ((v.e_c)(v.n) - (v.n)(v.e_c)) cancels exactly but
    # for the rounding of the two dot products (3 terms each) and of this test's own dot product: <= 8 eps |L| |v|;
    # L.e_s is zero up to the orthonormality of the axes (eps): 64 eps leaves a factor of 8
    scale = np.linalg.norm(L, axis=1) * np.linalg.norm(v, axis=1) + 1e-300
    assert np.all(np.abs(np.einsum("ij,ij->i", L, v)) <= 64 * EPS * scale)
    assert np.all(np.abs(np.einsum("ij,ij->i", L, es)) <= 64 * EPS * np.linalg.norm(L, axis=1) + 1e-300)
    # drag antiparallel to v, except the fuselage's sideslip part along e_s
    side = surf.side_area_m2 > 0
    Dr_ns = Dr.copy()
    us = np.einsum("ij,ij->i", v, es)
    Dr_ns[side] += (0.5 * RHO * surf.side_area_m2 * surf.side_drag_coefficient * np.abs(us) * us)[side, None] * es[side]
    cos = np.einsum("ij,ij->i", Dr_ns, v) / (np.linalg.norm(Dr_ns, axis=1) * np.linalg.norm(v, axis=1))
    # drag = -q C_D v: cos = -1 to a few eps; removing the fuselage's sideslip part cancels up to its ratio to the
    # axial drag (S_side C_side / (S a) = 2 x 1.17 / (0.196 x 0.1) ~ 1.2e2): ~1e2 eps; 1e-10 bounds both
    assert np.allclose(cos, -1.0, rtol=0, atol=1e-10)
    # force = lift + drag, one rounded sum per component in the law: <= eps (|L| + |D|)
    assert np.allclose(r.force_N, L + Dr, rtol=0, atol=4 * EPS * (np.abs(L) + np.abs(Dr)).max())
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
    # lam v rounds each component (eps); the forces are products of ~6 such factors and an atan2 that sees the same
    # ratio up to 2 eps: ~20 eps relative, atol for components that cancel to ~0; 1e-10 / 1e-12 keep a wide margin
    # for the angle's sensitivity near the arcsin(sin) kinks (1 / cos 2 alpha)
    assert np.allclose(r2.force_N, lam ** 2 * r1.force_N, rtol=1e-10, atol=1e-12)
    assert np.allclose(r1.C_L, surf.C2 * effective_alpha(alpha), rtol=1e-12, atol=1e-14)
    # steady states x = initial_state(alpha): the rates (U/b) (A x + B alpha) cancel to eps (U/b) |x|, with
    # U/b <= 4e2 /s and |x| <= pi/4 / A0 = 58: <= 5e-12; asserted 1e-9
    assert np.allclose(r1.state_rate, 0.0, rtol=0, atol=1e-9)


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
    # a mirror flips signs, which is exact in floating point: what may differ is the summation order of the matmuls
    # with P (zeros added: exact) and of the law's dot products: a few eps of the largest force
    assert np.allclose(rm.force_N, r.force_N @ P, rtol=0, atol=64 * EPS * np.abs(r.force_N).max())
    assert np.allclose(rm.alpha_qc_rad, -sgn * r.alpha_qc_rad, rtol=0, atol=64 * EPS * np.pi)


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
        # alpha ~ pi from atan2, doubled inside arcsin(sin 2 alpha): eps x 2 pi in the argument, times C2: ~1e-14
        assert r.C_L[0] == pytest.approx(expect, abs=1e-12)
    a = np.linspace(-np.pi, np.pi, 20001)
    da = a[1] - a[0]
    # continuous with slope +-1: steps of da, except at the kinks (+-45, +-135 deg) where arcsin of a sine rounded
    # near 1 loses half the digits: +- sqrt(2 eps) = 2e-8 rad; a jump or a steeper piece would exceed da + 1e-7
    assert np.max(np.abs(np.diff(effective_alpha(a)))) < da + 1e-7
    # identity for |alpha| <= 45 deg up to the same arcsin amplification, 1 / cos(2 alpha) <= 1 / (2 da) ~ 1.6e3: 4e-13
    inner = np.abs(a) <= np.pi / 4
    assert np.allclose(effective_alpha(a[inner]), a[inner], rtol=0, atol=1e-11)


def test_added_mass_term_is_dimensionless_rate():
    """C_L gets C1 (d alpha_mc/dt) b / U with d alpha_mc/dt = omega_f (alpha_mc - alpha_f)."""
    surf = wing_point()
    U, alpha, af = 12.0, 0.05, 0.04
    v, es, ec = flow(U, alpha)
    x = np.array([[0.0, alpha / 0.01365, af]])
    r = surf.evaluate(v, v, es, ec, x, RHO, OMEGA_F)
    rate = OMEGA_F * (alpha - af)
    # alpha_mc (atan2 of the flow, eps) minus alpha_f: 0.01 out of 0.05, 5 eps relative; a product: 1e-13
    assert r.state_rate[0, 2] == pytest.approx(rate, rel=1e-13)
    assert r.C_L[0] == pytest.approx(MODEL.wing.lift_slope_per_rad * alpha
                                     + MODEL.wing.added_mass_coefficient * rate * B_WING / U, rel=1e-12)
