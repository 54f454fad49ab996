"""The whole-aircraft derivative model (Malz et al. 2019) against coefficients computed by hand at three states,
its dimensional loads, its symmetry and static-stability signs, and models/ampyx_ap2.toml's transcription."""

import math

import numpy as np
import pytest
from scipy.ndimage import uniform_filter1d

from kite_exudyn.compiled import COMPILED
from kite_exudyn.derivatives import (DerivativeLoads, air_angles, body_loads, coefficient_table, coefficients,
                                     trimmed_coefficients)
from kite_exudyn.flightdata import read_flight_data
from kite_exudyn.params import builtin_model_path, load_model

AP2 = load_model(builtin_model_path("ampyx_ap2"))
LOADS = DerivativeLoads.from_section(AP2.derivatives)


def malz_by_hand(a, b, p, q, r, da, de, dr):
    """The Malz 2019 AP2 coefficients written out term by term, the numbers typed here from awebox's
    awebox/opts/kite_data/ampyx_data.py aero() (not read from the model file)."""
    CX = -0.0293 + (0.4784 + 2.5549 * a) * a + (-0.6029 + 4.4124 * a) * q + (-0.0106 + 0.1115 * a) * de
    CY = ((-0.1855 - 0.0299 * a + 0.0936 * a * a) * b + (-0.1022 - 0.0140 * a + 0.0496 * a * a) * p
          + (0.1694 + 0.1368 * a) * r + (-0.0514 - 0.0024 * a + 0.0579 * a * a) * da
          + (0.10325 + 0.0268 * a - 0.1036 * a * a) * dr)
    CZ = -0.5526 + (-5.0676 + 5.7736 * a) * a + (-7.5560 + 0.1251 * a + 6.1486 * a * a) * q \
        + (-0.315 - 0.0013 * a + 0.2923 * a * a) * de
    Cl = ((-0.0630 - 0.0003 * a + 0.0312 * a * a) * b + (-0.5632 - 0.0247 * a + 0.2813 * a * a) * p
          + (0.1811 + 0.6448 * a) * r + (-0.2489 - 0.0087 * a + 0.2383 * a * a) * da + (0.00436 - 0.0013 * a) * dr)
    Cm = -0.0307 - 0.6027 * a + (-11.3022 - 0.0026 * a + 5.2885 * a * a) * q \
        + (-1.0427 - 0.0061 * a + 0.9974 * a * a) * de
    Cn = ((0.0577 - 0.0849 * a) * b + (-0.0565 - 0.9137 * a) * p + (-0.0553 + 0.0290 * a + 0.0257 * a * a) * r
          + (0.01903 - 0.1147 * a) * da + (-0.0404 - 0.0117 * a + 0.04089 * a * a) * dr)
    return np.array([CX, CY, CZ, Cl, Cm, Cn])


#: (alpha, beta, p^, q^, r^, delta_a, delta_e, delta_r): a trimmed straight flight at the measured cycle's start
#: (alpha 0.10 rad with its elevator -0.088 rad), a turning state with every input nonzero, and a negative-alpha,
#: negative-sideslip state with large deflections
STATES = {
    "trim": (0.1, 0.0, 0.0, 0.0, 0.0, 0.0, -0.088, 0.0),
    "turning": (0.05, 0.1, 0.01, 0.02, -0.03, 0.05, 0.02, -0.04),
    "negative": (-0.08, -0.2, -0.02, -0.01, 0.015, -0.1, 0.2, 0.1),
}


@pytest.mark.parametrize("state", sorted(STATES))
def test_coefficients_against_the_hand_computed_polynomials(state):
    s = STATES[state]
    got = np.array(coefficients(LOADS.table, *s))
    want = malz_by_hand(*s)
    # sums of <= 9 products of O(1) numbers, each rounded once: a few ulp of the largest term (|CZ| ~ 1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)


def test_the_trim_state_of_the_measured_cycle_has_no_pitching_moment():
    """At the data's first sample (alpha 0.10 rad, elevator -0.088 rad) the model's C_m is -3.6e-5, i.e. the
    aircraft is trimmed: -0.0307 - 0.6027 x 0.1 + (-1.0427 - 0.00061 + 0.009974) x (-0.088). Against the
    pitch stiffness C_m_alpha = -0.60/rad that is an alpha offset of 6e-5 rad; the measured elevator has the
    model's sign (trailing edge down positive): with its sign flipped the trim would need alpha = -0.2 rad."""
    Cm = coefficients(LOADS.table, *STATES["trim"])[4]
    assert abs(Cm) < 1e-4
    assert abs(Cm / -0.6027) < 2e-4
    flipped = coefficients(LOADS.table, 0.1, 0, 0, 0, 0, 0, +0.088, 0)[4]
    assert flipped < -0.15


def test_static_stability_signs_and_mirror_symmetry():
    """CY_beta < 0, Cn_beta > 0, Cl_beta < 0, Cm_alpha < 0 (the signs of a stable aircraft, with beta the
    sideslip of the aircraft's air-relative velocity); mirroring (beta, p, r, delta_a, delta_r -> their negatives)
    flips CY, Cl, Cn and keeps CX, CZ, Cm, exactly (the lateral terms are odd, term by term)."""
    eps = 1e-3
    d_beta = (np.array(coefficients(LOADS.table, 0.05, eps, 0, 0, 0, 0, 0, 0))
              - np.array(coefficients(LOADS.table, 0.05, -eps, 0, 0, 0, 0, 0, 0))) / (2 * eps)
    assert d_beta[1] < 0 and d_beta[5] > 0 and d_beta[3] < 0
    d_alpha = (coefficients(LOADS.table, 0.05 + eps, 0, 0, 0, 0, 0, 0, 0)[4]
               - coefficients(LOADS.table, 0.05 - eps, 0, 0, 0, 0, 0, 0, 0)[4]) / (2 * eps)
    assert d_alpha == pytest.approx(-0.6027, rel=1e-9)
    a, b, p, q, r, da, de, dr = STATES["turning"]
    c = np.array(coefficients(LOADS.table, a, b, p, q, r, da, de, dr))
    m = np.array(coefficients(LOADS.table, a, -b, -p, q, -r, -da, de, -dr))
    assert np.array_equal(m, c * np.array([1, -1, 1, -1, 1, -1]))


def test_body_loads_dimensionalise_with_the_reference_geometry():
    """F = q S C_F, M = q S (b Cl, c Cm, b Cn), with alpha, beta, the rates made non-dimensional by hand."""
    u = (29.0, 2.5, 3.1)                 # m/s, body axes: alpha 0.106 rad, beta 0.086 rad
    w = (0.2, -0.1, 0.3)                 # rad/s
    dl = (0.03, -0.05, 0.02)
    rho, S, b, c = 1.2, 3.0, 5.5, 3.0 / 5.5
    V = math.sqrt(sum(x * x for x in u))
    alpha, beta = math.atan2(u[2], u[0]), math.asin(u[1] / V)
    C = malz_by_hand(alpha, beta, w[0] * b / (2 * V), w[1] * c / (2 * V), w[2] * b / (2 * V), *dl)
    qS = 0.5 * rho * V * V * S
    F, M, V2, a2, b2 = body_loads(LOADS.table, S, b, c, rho, *u, *w, *dl)
    # products of O(1e3) N with rounding of a few ulp: 1e-12 relative
    np.testing.assert_allclose(F, qS * C[:3], rtol=1e-12)
    np.testing.assert_allclose(M, qS * np.array([b, c, b]) * C[3:], rtol=1e-12)
    assert (V2, a2, b2) == pytest.approx((V, alpha, beta), rel=1e-15)
    Fv, Mv, Vv, av, bv = LOADS.body([u, u], w, dl, rho)
    np.testing.assert_array_equal(Fv[1], F) and np.testing.assert_array_equal(Mv[1], M)
    # at rest the loads vanish and nothing divides by zero
    F0, M0, V0, a0, b0 = body_loads(LOADS.table, S, b, c, rho, 0.0, 0.0, 0.0, 0.1, 0.1, 0.1, 0.0, 0.0, 0.0)
    assert F0 == (0.0, 0.0, 0.0) and M0 == (0.0, 0.0, 0.0) and V0 == 0.0 and math.isfinite(a0 + b0)


def test_air_angles_match_the_data_sets_definition():
    """alpha = atan2(u_z, u_x), beta = asin(u_y / V): the definition the AP2 data's angleOfAttack and sideSlip
    follow (docs/AP2_DATA.md); a head-on flow gives 0, 0."""
    assert air_angles(30.0, 0.0, 0.0) == (30.0, 0.0, 0.0)
    V, a, b = air_angles(30.0, 3.0, -2.0)
    assert a == pytest.approx(math.atan(-2 / 30), rel=1e-15) and b == pytest.approx(math.asin(3 / V), rel=1e-15)


def test_the_model_file_is_the_reference_model():
    """models/ampyx_ap2.toml: mass, span, area, chord and inertia of Malz 2019, every coefficient the table holds
    equal to the hand-typed one (coefficients at a random state agree to rounding), and no other term."""
    assert AP2.kiteplane.total_mass_kg == 36.8 and AP2.kiteplane.span_m == 5.5
    d = AP2.derivatives
    assert (d.reference_area_m2, d.reference_span_m) == (3.0, 5.5) and d.reference_chord_m == pytest.approx(3 / 5.5)
    np.testing.assert_array_equal(AP2.rigid_aircraft.inertia_matrix_kg_m2, [[25, 0, 0.47], [0, 32, 0], [0.47, 0, 56]])
    assert AP2.wing.model == "rigid" and AP2.aerodynamics.model == "derivatives"
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = rng.uniform(-0.2, 0.2, 8)
        np.testing.assert_allclose(coefficients(LOADS.table, *s), malz_by_hand(*s), rtol=0, atol=1e-14)
    # 27 polynomials are in the file; the table has no other nonzero entry
    assert np.count_nonzero(np.abs(coefficient_table(d)).sum(axis=2)) == 27


def test_the_trimmed_polar_zeroes_the_pitching_moment():
    """trimmed_coefficients: at alpha = 0 by hand, delta_e = -C_m0 / C_m_delta_e = -0.0307 / 1.0427, then
    C_L = -CZ = 0.5526 + 0.315 delta_e and C_D = -CX = 0.0293 + 0.0106 delta_e; at every alpha of the validity
    range the elevator found zeroes C_m (the polynomials' rounding: 1e-15 on coefficients of order 1) and
    (C_L, C_D) are (CX, CZ) turned into wind axes."""
    de0 = -0.0307 / 1.0427
    CL, CD, de = trimmed_coefficients(LOADS.table, 0.0)
    assert de == pytest.approx(de0, rel=1e-12)
    assert CL == pytest.approx(0.5526 + 0.315 * de0, rel=1e-12)
    assert CD == pytest.approx(0.0293 + 0.0106 * de0, rel=1e-12)
    for a in np.radians([-6.0, -2.0, 3.0, 9.0]):
        CL, CD, de = trimmed_coefficients(LOADS.table, a)
        C = malz_by_hand(a, 0, 0, 0, 0, 0, de, 0)
        assert abs(C[4]) < 1e-14
        assert CL == pytest.approx(C[0] * math.sin(a) - C[2] * math.cos(a), abs=1e-14)
        assert CD == pytest.approx(-C[0] * math.cos(a) - C[2] * math.sin(a), abs=1e-14)


def test_the_laws_are_compiled():
    """numba is a dependency: the laws the compiled flight pass will call are machine code."""
    assert COMPILED and coefficients.signatures and body_loads.signatures


# --- the derivative model against the measured cycle (docs/AP2_DATA.md, "Deflections and tension against the
# derivative model"): sign conventions and timing, not accuracy -----------------------------------------


@pytest.fixture(scope="module")
def measured():
    d = read_flight_data()
    t = d.time_s
    u = np.einsum("nji,nj->ni", d.dcm_body_to_earth, d.velocity_m_s - d.wind_m_s)      # air-relative, body axes
    w = d.body_rate_rad_s
    J = AP2.rigid_aircraft.inertia_matrix_kg_m2
    # measured moment J dw/dt + w x J w (5-sample smoothing of w before differencing: the 0.03-0.05 rad/s
    # rate noise would otherwise dominate dw/dt)
    wdot = np.gradient(uniform_filter1d(w, 5, axis=0), t, axis=0)
    moment = wdot @ J.T + np.cross(w, w @ J.T)
    acc = np.gradient(uniform_filter1d(d.velocity_m_s, 5, axis=0), t, axis=0)
    return d, u, moment, acc


def _model_loads(d, u, signs=(1, 1, 1)):
    deltas = np.c_[signs[0] * d.aileron_rad, signs[1] * d.elevator_rad, signs[2] * d.rudder_rad]
    return LOADS.body(u, d.body_rate_rad_s, deltas, AP2.environment.air_density_kg_m3)


def test_the_datas_deflections_have_the_models_signs(measured):
    """Each measured deflection, with its sign as stored, explains the measured moment about its axis better than
    with the sign flipped: rms moment errors (roll, pitch, yaw) 62, 30, 19 N m against 173, 107, 33 N m flipped
    (factors 2.8, 3.5, 1.7). The model's moments are no close fit (the measured moments' rms is 27, 12, 19 N m):
    this fixes the signs, not the accuracy."""
    d, u, moment, _ = measured
    F, M, *_ = _model_loads(d, u)
    rms = lambda e: np.sqrt(np.mean(e ** 2))
    for axis in range(3):
        flip = [1, 1, 1]
        flip[axis] = -1
        _, Mf, *_ = _model_loads(d, u, flip)
        assert rms(Mf[:, axis] - moment[:, axis]) > 1.5 * rms(M[:, axis] - moment[:, axis]), axis


def test_the_tension_implied_by_the_model_lags_the_measured_one_by_seconds(measured):
    """The tension the model implies, (m a - F_aero - m g) along the tether, against the measured one: best
    correlated with the measured tension 3.6 s later (0.975), 0.74 at the same time stamp; the winch's
    speed gives 4.36 s (test_flightdata). So the ground signals are late by 3.6-4.4 s, and the measured tension
    is 1.38 x the implied one on average (the model's lift, or the tether's drag and weight, short by that)."""
    d, u, _, acc = measured
    F, *_ = _model_loads(d, u)
    m, g = AP2.kiteplane.total_mass_kg, AP2.environment.gravity_m_s2
    along = -d.position_m / d.tether_distance_m[:, None]
    implied = np.einsum("ni,ni->n", m * acc - np.einsum("nij,nj->ni", d.dcm_body_to_earth, F) - m * g * np.array([0, 0, 1.0]),
                        along)
    T = d.tether_tension_N

    def corr(k):
        return np.corrcoef(implied[:len(T) - k], T[k:])[0, 1]

    best = max(range(0, 300), key=corr)
    assert 3.0 < best * d.sample_step_s < 5.0 and corr(best) > 0.95 and corr(0) < 0.8
