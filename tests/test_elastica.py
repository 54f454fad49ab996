"""Geometrically nonlinear reference for the wing (kite_exudyn/elastica.py) against physics.

References independent of the module under test: the published elastica of a tip-loaded cantilever
(Bisshopp & Drucker, Q. Appl. Math. 3 (1945) 272-275: delta / L = 0.3017, 0.4935,
0.8106 at P L^2 / EI = 1, 2, 10), Euler-Bernoulli closed forms in the small-load limit, the elliptic-integral
solution against the shooting solution (two formulations of one problem), the exact geometry of an unloaded
beam segment (straight), and Exudyn's ANCF cable elements (a third implementation, finite elements).
"""

import numpy as np
import pytest

from kite_exudyn.elastica import (elastica_cantilever, exudyn_cantilever, linear_cantilever_deflection, linear_error,
                                  linear_limit_load_N, strip_sweep, tip_load_elastica, wing_strip)
from kite_exudyn.params import load_model
from kite_exudyn.plate import clamped_frequencies_hz, wing_matrices

PUBLISHED = [(1.0, 0.3017), (2.0, 0.4935), (10.0, 0.8106)]    # (P L^2 / EI, delta / L), 4 decimals
BETA1_L = 1.875104068711961                                   # first clamped-free beam root
STRIPS = [("root", "right"), ("paper", "right"), ("paper", "left")]


@pytest.mark.parametrize("alpha,delta", PUBLISHED)
def test_elliptic_solution_reproduces_the_published_table(alpha, delta):
    # the table is rounded to 4 decimals: |error| <= 5e-5 (plus nothing: the elliptic solve is exact to ~1e-15)
    assert tip_load_elastica(alpha).deflection_ratio == pytest.approx(delta, abs=5e-5)


@pytest.mark.parametrize("alpha", [0.1, 1.0, 2.0, 5.0, 10.0])
def test_shooting_equals_elliptic_for_a_tip_load(alpha):
    """Two formulations of one BVP. The shooting integrates with DOP853 at rtol 1e-12 over a unit-length
    beam and solves for the tip slope to 1e-14: the end position carries ~1e-12 relative error. 1e-9 leaves
    three orders for the error growth of the backward integration (measured ~1e-13)."""
    L, EI = 2.5, 40.0
    ref = tip_load_elastica(alpha)
    sol = elastica_cantilever(L, EI, [(L, alpha * EI / L ** 2)])
    assert sol.tip_deflection_m / L == pytest.approx(ref.deflection_ratio, rel=1e-9)
    assert sol.tip_x_m / L == pytest.approx(ref.axial_ratio, rel=1e-9)
    assert sol.theta_tip_rad == pytest.approx(ref.theta_tip_rad, rel=1e-9)
    # inextensible: the tip lies inside the circle of radius L about the clamp
    assert np.hypot(sol.tip_x_m, sol.tip_deflection_m) < L


def test_linear_answer_is_ten_percent_high_near_unit_load_parameter():
    """Issue 11: at P L^2 / EI = 1 the linear tip deflection L/3 is already ~10 % above 0.3017 L."""
    assert linear_error(1.0) == pytest.approx((1 / 3) / 0.3017 - 1.0, abs=2e-4)   # table rounding 5e-5 / 0.3
    errs = [linear_error(a) for a in (0.1, 0.5, 1.0, 2.0, 6.0)]
    assert all(e > 0 for e in errs) and np.all(np.diff(errs) > 0)   # linear over-estimates, more with load
    # "at P L^2/EI = 6 the linear answer is 2.7x too large"
    assert 1.0 + linear_error(6.0) == pytest.approx(2.7, abs=0.05)


@pytest.mark.parametrize("loads,uniform", [([(1.0, 1e-3)], 0.0), ([(0.25, 2e-3), (0.5, 1e-3), (1.0, 5e-4)], 0.0),
                                           ([], 1e-3), ([(0.75, 1e-3)], 2e-3)])
def test_small_loads_give_the_euler_bernoulli_deflection(loads, uniform):
    """At P L^2 / EI ~ 1e-3 the geometric correction is ~0.1 alpha^2 ~ 1e-7 relative: tolerance 1e-6."""
    L, EI = 1.0, 1.0
    s = np.array([0.25, 0.5, 0.75, 1.0])
    sol = elastica_cantilever(L, EI, loads, uniform, stations_m=s)
    lin = linear_cantilever_deflection(L, EI, loads, uniform, stations_m=s)
    np.testing.assert_allclose(sol.y_m, lin, rtol=1e-6)
    if uniform and not loads:
        assert sol.tip_deflection_m == pytest.approx(uniform * L ** 4 / (8 * EI), rel=1e-6)   # q L^4 / 8 EI


def test_unloaded_outer_segment_stays_straight():
    """Load at 0.25 L (the left wing's quarter chord under the paper's clamp): beyond it the beam carries no
    moment, so it is straight at the tip slope: y(L) - y(a) = (L - a) sin(theta_L), exactly."""
    L, a = 0.75, 0.25 * 0.75
    sol = elastica_cantilever(L, 200.0, [(a, 2000.0)], stations_m=[a, L])
    # the station at L and the tip are the same point of the same integration (rounding only); the straight-segment
    # identities hold to the shooting's 1e-12 relative accuracy (docstring of the previous test): 1e-9
    assert sol.y_m[1] == pytest.approx(sol.tip_deflection_m, rel=1e-12)
    assert sol.y_m[1] - sol.y_m[0] == pytest.approx((L - a) * np.sin(sol.theta_tip_rad), rel=1e-9)
    assert sol.x_m[1] - sol.x_m[0] == pytest.approx((L - a) * np.cos(sol.theta_tip_rad), rel=1e-9)


@pytest.mark.parametrize("alpha,delta", PUBLISHED)
def test_exudyn_beam_matches_the_exact_elastica_for_a_tip_load(alpha, delta):
    """Issue 11: within 0.5 %. Measured with 16 ANCF elements: -2.5e-5, -6.5e-5, -3.1e-4 (discretisation, less
    the 1e-5 axial strain of EA = 1e6 EI / L^2 at alpha = 10)."""
    L, EI = 3.0, 52.9
    beam = exudyn_cantilever(L, EI, [(L, alpha * EI / L ** 2)], elements=16, load_steps=int(alpha) + 2)
    exact = tip_load_elastica(alpha).deflection_ratio
    assert beam.tip_deflection_m / L == pytest.approx(exact, rel=0.005)
    assert beam.tip_deflection_m / L == pytest.approx(delta, rel=0.005)
    # and the free end moves toward the clamp as the elastica says (arc length conserved)
    assert beam.x_m[-1] / L == pytest.approx(tip_load_elastica(alpha).axial_ratio, rel=0.005)


def test_exudyn_beam_converges_with_refinement():
    ref = tip_load_elastica(10.0).deflection_ratio
    err = [abs(exudyn_cantilever(1.0, 1.0, [(1.0, 10.0)], elements=n, load_steps=10).tip_deflection_m / ref - 1)
           for n in (4, 8, 16)]
    assert err[0] > err[1] > err[2]
    # cubic Hermite elements: measured 5.8x and 9.3x per halving of the element length; ask for 3x
    assert err[1] / err[2] > 3.0


@pytest.mark.parametrize("reading,side", STRIPS)
def test_exudyn_beam_matches_the_elastica_under_the_wing_strip_loads(reading, side):
    """The strip's own loads (three span thirds, or one quarter-chord line) at P L^2 / EI = 5: within 0.5 %."""
    strip = wing_strip(load_model(), side, reading)
    P = 5.0 * strip.EI_N_m2 / strip.length_m ** 2
    exact = elastica_cantilever(strip.length_m, strip.EI_N_m2, strip.loads(P)).tip_deflection_m
    beam = exudyn_cantilever(strip.length_m, strip.EI_N_m2, strip.loads(P), elements=24, load_steps=6)
    assert beam.tip_deflection_m == pytest.approx(exact, rel=0.005)


@pytest.mark.parametrize("reading,side", STRIPS)
def test_rr_wing_matches_the_nonlinear_beam_at_small_load(reading, side):
    """Issue 11: the RR wing within 1 % of the nonlinear beam at small load. The beam's EI is taken from the
    RR wing's own first frequency through the Euler-Bernoulli formula f1 = (beta1 L)^2 / (2 pi L^2)
    sqrt(EI / mu_L) (dynamics), the RR deflection from its static solve: an independent pairing (measured
    0.2 % root, 0.05 % / 0.03 % paper right / left)."""
    model = load_model()
    strip = wing_strip(model, side, reading)
    pm = wing_matrices(model.replace(wing__clamp=reading).wing)
    L = strip.length_m
    f1 = clamped_frequencies_hz(pm)[0]
    EI_dyn = (2 * np.pi * f1 / BETA1_L ** 2) ** 2 * (pm.mass_kg / L) * L ** 4
    P = 1e-3 * EI_dyn / L ** 2                     # alpha = 1e-3: geometric effects ~1e-7
    beam = exudyn_cantilever(L, EI_dyn, strip.loads(P), elements=24, load_steps=1)
    assert beam.tip_deflection_m == pytest.approx(strip.rr_deflection_m_per_N * P, rel=0.01)


@pytest.mark.parametrize("reading,side", STRIPS)
def test_strip_stiffness_lies_between_plane_stress_and_plane_strain(reading, side):
    """A plate strip bends with EI between E h^3 b / 12 (anticlastic curvature free) and D b (suppressed);
    the RR plate's effective EI must too (the root clamp's 3 x 3 basis: 0.963 D c; the wide paper strip ~D l)."""
    strip = wing_strip(load_model(), side, reading)
    assert strip.EI_plane_stress_N_m2 < strip.EI_N_m2 <= strip.EI_plane_strain_N_m2 * (1 + 1e-9)
    w = load_model().wing
    assert strip.length_m == (w.span_m if reading == "root" else w.chord_m)
    assert sum(strip.fractions) == pytest.approx(1.0, abs=1e-15)         # three thirds (or one 1.0): <= 2 ulps
    expected = {"root": [1 / 6, 1 / 2, 5 / 6], "paper": [0.75 if side == "right" else 0.25]}[reading]
    np.testing.assert_allclose(strip.stations, expected, rtol=1e-14)     # quotients of the model's lengths


def test_linear_limit_load_scales_with_stiffness_and_lever():
    """P_10 = alpha_10 EI / L^2 with alpha_10 fixed by the load pattern: doubling E doubles it (to the brentq
    tolerance 1e-10, through a strip EI that is exactly linear in E); the paper clamp's left wing, loaded nearer
    its clamp, tolerates more load than the right; the root-clamped wing of the paper's E leaves the linear range
    far below the 250 N per wing of a 500 N tether, the paper's clamp only above it."""
    model = load_model()
    p_root = linear_limit_load_N(model, "right", "root")
    assert linear_limit_load_N(model.replace(wing__youngs_modulus_Pa=2e8), "right", "root") == \
        pytest.approx(2 * p_root, rel=1e-8)
    p_right, p_left = linear_limit_load_N(model, "right", "paper"), linear_limit_load_N(model, "left", "paper")
    assert p_root < 250.0 < p_right < p_left
    strip = wing_strip(model, "right", "paper")
    assert linear_error(strip.load_parameter(p_right), strip.stations, strip.fractions) == pytest.approx(0.10, abs=1e-8)


def test_strip_sweep_linear_elastica_and_exudyn():
    model = load_model()
    sw = strip_sweep(model, [1.0, 250.0, 1000.0], side="right", clamp="paper", exudyn=True)
    # the 0.5 % bound: the ANCF beam's discretisation error (measured <= 8.7e-6 relative with its elements here)
    np.testing.assert_allclose(sw.exudyn_m, sw.elastica_m, rtol=0.005)
    # 1 N: alpha = 0.0026, the linear answer equals the elastica to ~1e-6 (0.1 alpha^2)
    assert sw.linear_error[0] == pytest.approx(0.0, abs=1e-5)
    assert 0 < sw.linear_error[1] < 0.10 < sw.linear_error[2]       # the 10 % limit lies between 250 and 1000 N
    assert 250.0 < sw.linear_limit_load_N < 1000.0
    d = sw.to_json()
    assert set(d) >= {"strip", "load_N", "linear_m", "elastica_m", "exudyn_m", "linear_error", "linear_limit_load_N"}


@pytest.mark.parametrize("stations,fractions", [((1.0,), (1.0,)), ((1 / 6, 1 / 2, 5 / 6), (1 / 3,) * 3),
                                                ((0.75,), (1.0,)), ((0.25,), (1.0,))])
def test_a_tenth_of_the_length_keeps_the_linear_answer_within_one_percent(stations, fractions):
    """The basis of a linear-validity threshold "free-edge deflection <= 0.1 of the clamp-to-free length"
   : for each wing load pattern, at a linear deflection of 0.1 L the linear answer is at most
    ~1 % high (measured 0.6 - 1.0 %), and it is 10 % off only beyond 0.3 L (measured 0.33 - 0.42 L)."""
    loads = list(zip(stations, fractions))
    per_alpha = linear_cantilever_deflection(1.0, 1.0, loads)            # delta_lin / L per unit alpha
    assert 0.0 < linear_error(0.1 / per_alpha, stations, fractions) < 0.0105
    assert linear_error(0.3 / per_alpha, stations, fractions) < 0.10
