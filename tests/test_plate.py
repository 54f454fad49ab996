"""Rayleigh-Ritz Kirchhoff cantilever plate (SPEC §3, kite_exudyn/plate.py) against physics.

Every reference value here is independent of the module: closed-form monomial integrals,
numerical quadrature of the SPEC §3 energy density, Euler-Bernoulli and Saint-Venant beam
theory, and published cantilever-plate frequency parameters.

Conditioning note: the basis is scaled monomials (x/l)^(i+1) (y/c)^j. The mass matrix is a
Kronecker product of Hilbert-like matrices, cond(F) ~ 1e13 at 5 x 5, ~2e16 at 6 x 6, and at
7 x 6 / 7 x 7 the Cholesky factorisation inside ``clamped_frequencies_hz`` fails (F is
numerically indefinite). The "converged" references below therefore use 6 x 6 (square plate)
and 6 x 5 / 7 x 5 (the default wing, aspect ratio 4), which still factorise.
"""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from kite_exudyn.params import load_model
from kite_exudyn.plate import PlateBasis, clamped_frequencies_hz, gauss_mass_nodes, plate_matrices, wing_matrices
from support.exact_ritz import frequencies_hz as exact_frequencies_hz

BETA1_L = 1.875104068711961      # first root of cos(bL) cosh(bL) = -1 (clamped-free beam)
BETA2_L = 4.694091132974175      # second root

CONVERGED_WING = (7, 5)          # largest spanwise x chordwise order that still factorises well
EPS = np.finfo(float).eps


def _wing():
    """The default wing read with the root clamp (x = span, y = chord), whatever the default file's reading."""
    return load_model().replace(wing__clamp="root").wing


def _plate(w, n, m):
    return plate_matrices(w.span_m, w.chord_m, w.thickness_m, w.youngs_modulus_Pa, w.poisson_ratio, w.mass_kg, n, m)


def _D(E, h, nu):
    return E * h ** 3 / (12.0 * (1.0 - nu ** 2))


# --------------------------------------------------------------------------------------------
# Matrices: symmetric positive definite, and equal to the SPEC §3 integrals computed independently
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n,m", [(1, 1), (2, 1), (1, 3), (3, 3), (4, 2), (3, 5), (5, 5), (6, 6)])
def test_stiffness_and_mass_are_symmetric_positive_definite(n, m):
    pm = plate_matrices(3.0, 0.75, 0.02, 1e8, 0.3, 0.35, n, m)
    for A in (pm.K_e, pm.F):
        assert A.shape == (n * m, n * m)
        # sums of Kronecker products of symmetric 1-D integral tables: symmetric but for the rounding of a few sums
        # (a few eps of the largest entry; measured exactly symmetric); 1e-14 = 45 eps
        np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-14 * np.abs(A).max())
        # Jacobi-scale first (the monomial basis is badly scaled), then factorise: must not raise.
        s = 1.0 / np.sqrt(np.diag(A))
        As = A * s[:, None] * s[None, :]
        scipy.linalg.cholesky(As, lower=True)
        assert np.linalg.eigvalsh(As).min() > 0.0
    # Clamped root: no rigid-body mode, so every frequency is strictly positive.
    assert clamped_frequencies_hz(pm).min() > 0.0
    assert pm.M_e is pm.F


def test_single_term_closed_form():
    """w = (x/l)^2 q: a uniform-curvature cantilever strip, V = 1/2 (4 D c / l^3) q^2, T-mass = m/5."""
    l, c, h, E, nu, mass = 2.0, 0.5, 0.01, 7e10, 0.33, 4.0
    pm = plate_matrices(l, c, h, E, nu, mass, 1, 1)
    # a handful of products and quotients of the inputs in either code: <= ~10 eps (2.2e-15); 1e-14 / 1e-13
    assert pm.D_N_m == pytest.approx(_D(E, h, nu), rel=1e-14)
    assert pm.K_e[0, 0] == pytest.approx(4.0 * _D(E, h, nu) * c / l ** 3, rel=1e-13)
    assert pm.F[0, 0] == pytest.approx(mass / 5.0, rel=1e-14)       # mu l c int xi^4
    assert pm.H[0] == pytest.approx(mass / 3.0, rel=1e-14)


def test_stiffness_equals_quadrature_of_spec_energy_density():
    """K_e vs Gauss quadrature of D [w_xx^2 + w_yy^2 + 2 nu w_xx w_yy + 2 (1 - nu) w_xy^2] (SPEC §3)."""
    l, c, h, E, nu = 3.0, 0.75, 0.02, 1e8, 0.3
    n, m = 4, 4
    pm = plate_matrices(l, c, h, E, nu, 0.35, n, m)
    D = _D(E, h, nu)
    gx, wx = np.polynomial.legendre.leggauss(12)
    gy, wy = np.polynomial.legendre.leggauss(12)
    X, Y = np.meshgrid(0.5 * (gx + 1) * l, 0.5 * (gy + 1) * c, indexing="ij")
    W = np.outer(0.5 * wx * l, 0.5 * wy * c).ravel()
    b = PlateBasis(n, m, l, c)
    wxx, wyy, wxy = b.curvatures(X.ravel(), Y.ravel())
    K = D * (wxx.T @ (W[:, None] * wxx) + wyy.T @ (W[:, None] * wyy)
             + nu * (wxx.T @ (W[:, None] * wyy) + wyy.T @ (W[:, None] * wxx))
             + 2 * (1 - nu) * wxy.T @ (W[:, None] * wxy))
    # 12 x 12 Gauss points integrate the degree <= 2 (n + m) - 4 = 12 integrands exactly: only rounding is left, sums
    # of 144 products of the badly scaled monomial curvatures (entries up to cond ~1e4 apart): ~1e3 eps of the largest
    # entry (measured 4e-16 relative, 3e-5 of the tolerance); 1e-11 = 45000 eps
    np.testing.assert_allclose(pm.K_e, K, rtol=1e-11, atol=1e-11 * np.abs(K).max())
    # the paper's equivalent form (w_xx + w_yy)^2 - 2(1-nu)(w_xx w_yy - w_xy^2) gives the same energy
    q = np.random.default_rng(0).normal(size=n * m)
    a, bb, cc = wxx @ q, wyy @ q, wxy @ q
    V_paper = 0.5 * D * np.sum(W * ((a + bb) ** 2 - 2 * (1 - nu) * (a * bb - cc ** 2)))
    assert pm.strain_energy(q) == pytest.approx(V_paper, rel=1e-11)        # the same sums, a positive form: as above


def _closed_form_mass_integrals(l, c, mass, n, m):
    """F, H, Hx, Hy of the basis (x/l)^(i+1) (y/c)^j, written out independently of the module."""
    mu = mass / (l * c)
    idx = [(i + 1, j) for i in range(1, n + 1) for j in range(m)]      # spanwise-major ordering
    N = len(idx)
    F = np.empty((N, N))
    for a, (pa, qa) in enumerate(idx):
        for b, (pb, qb) in enumerate(idx):
            F[a, b] = mu * l * c / ((pa + pb + 1) * (qa + qb + 1))
    H = np.array([mu * l * c / ((p + 1) * (q + 1)) for p, q in idx])
    Hx = np.array([mu * l ** 2 * c / ((p + 2) * (q + 1)) for p, q in idx])
    Hy = np.array([mu * l * c ** 2 / ((p + 1) * (q + 2)) for p, q in idx])
    return F, H, Hx, Hy


@pytest.mark.parametrize("n,m", [(1, 1), (3, 3), (5, 4), (2, 6)])
def test_mass_integrals_closed_form_and_gauss_nodes_exact(n, m):
    l, c, mass = 3.0, 0.75, 0.35
    pm = plate_matrices(l, c, 0.02, 1e8, 0.3, mass, n, m)
    F, H, Hx, Hy = _closed_form_mass_integrals(l, c, mass, n, m)
    # each entry is mu l c / (integer) times powers of l, c: a few roundings, ~4 eps (measured <= 3e-16); 1e-13
    for got, ref in ((pm.F, F), (pm.H, H), (pm.Hx, Hx), (pm.Hy, Hy)):
        np.testing.assert_allclose(got, ref, rtol=1e-13)
    np.testing.assert_allclose(pm.G, np.vstack([Hy, -Hx, np.zeros_like(H)]), rtol=1e-13)
    # rigid plate: c.o.m. at mid-plate, inertia of a uniform rectangle about its corner
    np.testing.assert_allclose(pm.c0, mass * np.array([l / 2, c / 2, 0.0]), rtol=1e-14)
    np.testing.assert_allclose(np.diag(pm.I0), mass * np.array([c ** 2 / 3, l ** 2 / 3, (l ** 2 + c ** 2) / 3]),
                               rtol=1e-14)
    assert pm.I0[0, 1] == pytest.approx(-mass * l * c / 4, rel=1e-14)

    nodes, masses = gauss_mass_nodes(pm.basis, mass)
    assert masses.sum() == pytest.approx(mass, rel=1e-14)                # a sum of <= 48 positive weights
    assert np.all(masses > 0)
    assert np.all((nodes[:, 0] > 0) & (nodes[:, 0] < l) & (nodes[:, 1] > 0) & (nodes[:, 1] < c))
    phi = pm.basis.values(nodes[:, 0], nodes[:, 1])
    # Gauss quadrature exact for these polynomial degrees: sums of <= 48 positive products, ~48 eps (measured 2e-15);
    # 1e-12 leaves a margin for the BLAS kernels' summation orders
    np.testing.assert_allclose(phi.T @ (masses[:, None] * phi), F, rtol=1e-12)
    np.testing.assert_allclose(masses @ phi, H, rtol=1e-12)
    np.testing.assert_allclose((masses * nodes[:, 0]) @ phi, Hx, rtol=1e-12)
    np.testing.assert_allclose((masses * nodes[:, 1]) @ phi, Hy, rtol=1e-12)
    np.testing.assert_allclose(masses @ nodes, mass * np.array([l / 2, c / 2]), rtol=1e-13)


def test_mass_integrals_against_dblquad():
    """A few F and H entries by adaptive 2-D quadrature of mu * phi_a * phi_b over the plate."""
    l, c, mass, n, m = 3.0, 0.75, 0.35, 3, 3
    mu = mass / (l * c)
    pm = plate_matrices(l, c, 0.02, 1e8, 0.3, mass, n, m)
    basis = pm.basis

    def phi(k, x, y):
        i, j = divmod(k, m)                 # spanwise-major: k = (i-1) m + j
        return (x / l) ** (i + 2) * (y / c) ** j

    # dblquad is asked for 1e-12 relative (QUADPACK's Gauss-Kronrod is exact for these polynomials but for rounding and
    # its error estimate's conservatism; measured 3e-16): 1e-9
    for a, b in [(0, 0), (0, 8), (4, 5), (8, 8), (2, 6)]:
        val, _ = scipy.integrate.dblquad(lambda y, x: mu * phi(a, x, y) * phi(b, x, y), 0, l, 0, c,
                                         epsabs=0, epsrel=1e-12)
        assert pm.F[a, b] == pytest.approx(val, rel=1e-9)
    for a in (0, 4, 8):
        val, _ = scipy.integrate.dblquad(lambda y, x: mu * phi(a, x, y), 0, l, 0, c, epsabs=0, epsrel=1e-12)
        assert pm.H[a] == pytest.approx(val, rel=1e-9)
    # my phi() is the module's basis (ordering and scaling)
    pts = np.array([[0.3, 0.1], [2.9, 0.7], [1.5, 0.4]])
    np.testing.assert_allclose(basis.values(pts[:, 0], pts[:, 1]),          # two quotients and two powers: ~6 eps
                               np.array([[phi(k, x, y) for k in range(n * m)] for x, y in pts]), rtol=1e-14)


# --------------------------------------------------------------------------------------------
# Rayleigh-Ritz: nested bases give monotonically non-increasing, converging frequencies
# --------------------------------------------------------------------------------------------

NESTED = [(1, 1), (2, 1), (2, 2), (3, 2), (3, 3), (4, 3), (4, 4), (5, 4), (5, 5), (6, 5)]


def test_bases_are_nested():
    """(n, m) is literally a subset of (n+1, m) and (n, m+1): x^2..x^(n+1), 1..y^(m-1), same scaling."""
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 3.0, 20), rng.uniform(0, 0.75, 20)
    for (n0, m0), (n1, m1) in zip(NESTED[:-1], NESTED[1:]):
        b0, b1 = PlateBasis(n0, m0, 3.0, 0.75), PlateBasis(n1, m1, 3.0, 0.75)
        assert set(b0.x_powers) <= set(b1.x_powers) and set(b0.y_powers) <= set(b1.y_powers)
        assert list(b0.x_powers) == list(range(2, n0 + 2)) and list(b0.y_powers) == list(range(m0))
        cols = [i * m1 + j for i in range(n0) for j in range(m0)]
        np.testing.assert_array_equal(b0.values(x, y), b1.values(x, y)[:, cols])
        # and the sub-block of K_e / F is the smaller basis's matrix (same Ritz functional)
        p0, p1 = plate_matrices(3.0, 0.75, 0.02, 1e8, 0.3, 0.35, n0, m0), plate_matrices(3.0, 0.75, 0.02, 1e8, 0.3, 0.35, n1, m1)
        # the same closed-form entries, reached through tables of another size: a few eps (measured equal)
        np.testing.assert_allclose(p1.K_e[np.ix_(cols, cols)], p0.K_e, rtol=1e-13)
        np.testing.assert_allclose(p1.F[np.ix_(cols, cols)], p0.F, rtol=1e-13)


def test_rayleigh_ritz_upper_bound_monotone_and_converging():
    w = _wing()
    freqs = [clamped_frequencies_hz(_plate(w, n, m)) for n, m in NESTED]
    for f0, f1 in zip(freqs[:-1], freqs[1:]):
        k = len(f0)
        # Poincare separation / Rayleigh-Ritz: adding functions can only lower each eigenvalue.
        # Tolerance: at 5 x 5 (cond(F) ~ 1e13) the high modes carry ~1e-8 relative round-off.
        assert np.all(f1[:k] <= f0 * (1 + 1e-6)), (f0, f1[:k])
    # convergence of the lowest three (first bending, second bending, first torsion): the
    # successive decrements shrink once every order is present (from (3, 3) on, index 4)
    f = np.array([fr[:3] for fr in freqs[4:]])
    steps = -np.diff(f, axis=0)            # >= 0 by the upper bound
    assert np.all(steps >= -1e-8 * f[1:])  # the same round-off bound as above, for the three lowest modes
    assert np.all(steps[-1] < steps[0])
    assert np.all(steps[-1] / f[-1] < 2e-3)  # last refinement moves each by < 0.2 %


# --------------------------------------------------------------------------------------------
# Beam theory on the default wing (aspect ratio l/c = 4)
# --------------------------------------------------------------------------------------------

def _eb_bending_hz(w, beta_l):
    D = _D(w.youngs_modulus_Pa, w.thickness_m, w.poisson_ratio)
    EI = D * w.chord_m
    m_per_len = w.mass_kg / w.span_m
    return beta_l ** 2 * np.sqrt(EI / (m_per_len * w.span_m ** 4)) / (2 * np.pi)


@pytest.mark.parametrize("order", [(3, 3), CONVERGED_WING])
def test_first_bending_matches_euler_bernoulli(order):
    w = _wing()
    pm = _plate(w, *order) if order != (3, 3) else wing_matrices(w)
    f = clamped_frequencies_hz(pm)
    f_eb = _eb_bending_hz(w, BETA1_L)
    # 3 x 3: 0.982. 7 x 5: 0.9703. The fully converged plate (11 x 7, solved in exact rational
    # arithmetic by tests/support/exact_ritz.py) gives 1.30756 Hz, ratio 0.9691, i.e. 3.1 % below the EI = D c beam:
    # away from the root the free long edges let the strip curve anticlastically, so the plate
    # tends towards the plane-stress beam (ratio sqrt(1 - nu^2) = 0.954). Hence 3 % for the
    # paper's basis and 3.5 % for the converged one.
    assert f[0] / f_eb == pytest.approx(1.0, abs=0.03 if order == (3, 3) else 0.035)
    # Physical bracket: a plate strip lies between the plane-stress beam EI = E h^3 c / 12
    # (free anticlastic curvature) and the plane-strain beam EI = D c (anticlastic curvature
    # fully suppressed, as at the clamped root).
    assert f_eb * np.sqrt(1 - w.poisson_ratio ** 2) < f[0] < f_eb * (1 + 1e-9)
    # second bending (mode 2 here) also within 4 %
    assert f[1] / _eb_bending_hz(w, BETA2_L) == pytest.approx(1.0, abs=0.04)


def _antisymmetric_fraction(basis, vec):
    """Fraction of int w^2 dA carried by the part of w antisymmetric about the mid-chord."""
    gx, _ = np.polynomial.legendre.leggauss(16)
    x = 0.5 * (gx + 1) * basis.length_x_m
    y = np.linspace(0, basis.length_y_m, 21)
    X, Y = np.meshgrid(x, y, indexing="ij")
    w = (basis.values(X.ravel(), Y.ravel()) @ vec).reshape(X.shape)
    w_mirror = (basis.values(X.ravel(), basis.length_y_m - Y.ravel()) @ vec).reshape(X.shape)
    anti = 0.5 * (w - w_mirror)
    return np.sum(anti ** 2) / np.sum(w ** 2)


@pytest.mark.parametrize("order", [(3, 3), CONVERGED_WING])
def test_first_torsion_matches_saint_venant(order):
    w = _wing()
    pm = _plate(w, *order)
    lam, vecs = scipy.linalg.eigh(pm.K_e, pm.F)
    f = np.sqrt(lam) / (2 * np.pi)
    anti = np.array([_antisymmetric_fraction(pm.basis, vecs[:, k]) for k in range(6)])
    k_t = int(np.argmax(anti > 0.9))           # lowest mode dominated by the twist about mid-chord
    assert anti[k_t] > 0.9 and anti[0] < 0.1   # the first mode is bending (symmetric in chord)
    E, nu, h, c, L = w.youngs_modulus_Pa, w.poisson_ratio, w.thickness_m, w.chord_m, w.span_m
    G = E / (2 * (1 + nu))
    GJ = G * c * h ** 3 / 3
    # Kirchhoff twisting w = theta(x) y: energy density D (1-nu) 2 w_xy^2 -> GJ = 2 D (1-nu) c = G c h^3 / 3
    assert 2 * _D(E, h, nu) * (1 - nu) * c == pytest.approx(GJ, rel=1e-14)
    I_p = (w.mass_kg / L) * c ** 2 / 12         # polar mass moment per length about mid-chord
    f_sv = np.pi / (2 * L) * np.sqrt(GJ / I_p) / (2 * np.pi)
    # Measured: 3 x 3 1.093, 7 x 5 1.069 (exact-arithmetic 11 x 7: 1.069).
    # The plate frequency is higher than Saint-Venant: the clamped root restrains warping
    # (w = theta(x) y also carries chordwise-varying spanwise curvature theta'' y, i.e. the
    # chordwise bending / anticlastic restraint near the root), which stiffens the plate.
    assert 1.0 < f[k_t] / f_sv < 1.15


# --------------------------------------------------------------------------------------------
# Published cantilever-plate frequency parameters
# --------------------------------------------------------------------------------------------

# Square C-F-F-F plate (one edge clamped, three free), nu = 0.3, lambda = omega a^2 sqrt(rho h / D)
# with a the side length (rho h = areal density). Source: M. V. Barton, "Vibration of rectangular
# and skew cantilever plates", J. Appl. Mech. 18 (1951) 129-134, as tabulated in the Code_Aster
# validation manual V2.03.001 (test SDLS01, "plate embedded on one side", f_i = lambda_i /(2 pi a^2)
# sqrt(E t^2 / (12 rho (1 - nu^2)))). These are the values widely reproduced from Leissa,
# "Vibration of Plates", NASA SP-160 (1969), cantilever-plate tables of chapter 4 (the table number
# could not be checked against the stored material). Leissa's convention: rho is the mass per unit
# area; for the square plate the clamped-edge / clamped-to-free distinction does not arise.
# The published values are not fully converged (Barton used few terms): this monomial basis at
# 10 x 10, solved offline in exact rational arithmetic, gives 3.4713, 8.5077, 21.288, 27.199, 30.960.
# The module at 6 x 6 (float): 3.4739, 8.5128, 21.313, 27.461, 30.980 -> -0.5 %, -0.1 %, -0.5 %,
# +0.5 %, -0.4 % against Barton.
BARTON_SQUARE_CFFF = np.array([3.492, 8.525, 21.43, 27.33, 31.11])


@pytest.mark.parametrize("material", [(1.0, 1e8, 0.02, 1.0), (0.4, 7e10, 0.002, 0.9)])
def test_square_cantilever_plate_matches_published_frequency_parameters(material):
    a, E, h, mass = material
    nu = 0.3
    pm = plate_matrices(a, a, h, E, nu, mass, 6, 6)
    D = _D(E, h, nu)
    lam = 2 * np.pi * clamped_frequencies_hz(pm)[:5] * a ** 2 * np.sqrt(mass / a ** 2 / D)
    # Barton's values are not converged (few terms, see above): the 6 x 6 float solve is -0.5 ... +0.5 % from them,
    # so 2 % is the published table's own accuracy with margin, not rounding
    np.testing.assert_allclose(lam, BARTON_SQUARE_CFFF, rtol=0.02)


# --------------------------------------------------------------------------------------------
# How far the paper's 3 x 3 basis is from converged, for the default wing (run with -s to see)
# --------------------------------------------------------------------------------------------

def test_paper_basis_versus_converged_default_wing():
    w = _wing()
    assert (w.basis_x, w.basis_y) == (3, 3)
    f3 = clamped_frequencies_hz(wing_matrices(w))[:5]
    fc = clamped_frequencies_hz(_plate(w, *CONVERGED_WING))[:5]
    rel = f3 / fc - 1
    print("\nmode  3x3 [Hz]   %dx%d [Hz]   3x3/conv-1" % CONVERGED_WING)
    for k in range(5):
        print(f"{k + 1:4d} {f3[k]:10.4f} {fc[k]:10.4f}   {rel[k]:+.4f}")
    assert np.all(rel >= -1e-9)                 # Ritz upper bound
    assert np.all(rel[:3] < 0.025)              # bending 1, 2 and torsion 1: within 2.5 %
    # Measured (3 x 3 vs 7 x 5): +1.25 %, +1.30 %, +2.19 %, +48.9 %, +33.0 %; vs the exact-arithmetic
    # 11 x 7 solution (1.30756, 8.17933, 10.5610, 22.9637, 32.6033 Hz): +1.4, +1.4, +2.2, +49, +33 %.
    # Modes 4-5 swap type: with 3 x 3 mode 4 is the second torsion and mode 5 the third bending,
    # converged it is the other way round. Matched by shape: second torsion 34.23 vs 32.60 Hz
    # (+5 %), third bending 43.43 vs 22.96 Hz (+89 %; Euler-Bernoulli 23.7 Hz): x^2..x^4 cannot
    # represent the third bending shape. Documented, not a defect.
    assert rel[3] > 0.2


# --------------------------------------------------------------------------------------------
# The paper's clamp (SPEC "Wing clamp: two readings"): a 0.75 m x 3 m plate clamped along its long edge
# --------------------------------------------------------------------------------------------

def _paper_wing():
    return load_model().replace(wing__clamp="paper").wing


def test_wing_matrices_follow_the_clamp_reading():
    w = load_model().wing
    for reading, (a, b) in (("paper", (w.chord_m, w.span_m)), ("root", (w.span_m, w.chord_m))):
        pm = wing_matrices(load_model().replace(wing__clamp=reading).wing)
        assert (pm.basis.length_x_m, pm.basis.length_y_m) == (a, b)
        # the paper's r_cm = [c/2, l/2, 0] (paper's clamp: x along the chord), [l/2, c/2, 0] (root clamp)
        np.testing.assert_allclose(pm.c0 / pm.mass_kg, [a / 2, b / 2, 0.0], rtol=1e-14)


def test_paper_clamp_frequencies_match_an_independent_solve_and_the_notes():
    from kite_exudyn.validation.checks import cfff_plate_frequencies_hz
    w = _paper_wing()
    pm = wing_matrices(w)
    f = clamped_frequencies_hz(pm)
    a, b = w.chord_m, w.span_m
    mu = w.mass_kg / (a * b)
    # same Ritz space, independent basis (Legendre) and integrals (Gauss): equal to round-off. cond of the
    # Jacobi-scaled 3 x 3 monomial mass matrix ~2e6 -> ~1e-9 relative on the eigenvalues; 1e-8 leaves margin.
    np.testing.assert_allclose(f, cfff_plate_frequencies_hz(a, b, pm.D_N_m, w.poisson_ratio, mu, 3, 3), rtol=1e-8)
    # the same 3 x 3 Ritz problem in exact rational arithmetic (tests/support/exact_ritz.py: physical-coordinate
    # monomials, the bilinear form integrated as fractions, eigenvalues bracketed to 1e-13 by inertia counts). The
    # float eigh of the rounded matrices is off by at most ~n eps cond = 9 x 2.2e-16 x 3.0e6 (the Jacobi-scaled
    # mass matrix) = 6e-9 on the eigenvalues, 3e-9 on the frequencies (measured 9e-12). EXUDYN_NOTES prints these
    # to 5 digits: 21.586, 25.409, 37.256, 136.50, 141.34 Hz.
    exact = exact_frequencies_hz(a, b, w.thickness_m, w.youngs_modulus_Pa, w.poisson_ratio, w.mass_kg, 3, 3, 5,
                                 guesses=f)
    np.testing.assert_allclose(f[:5], exact, rtol=3e-9)
    # acceptance: within 1 % of a converged independent RR solve (measured +0.30 %; Ritz upper bound)
    fc = cfff_plate_frequencies_hz(a, b, pm.D_N_m, w.poisson_ratio, mu)
    assert 0.0 <= f[0] / fc[0] - 1.0 < 0.01
    # Wide plate clamped along its long edge: cylindrical bending, bracketed by the Euler-Bernoulli strip of
    # length a with plane-strain EI = D b (anticlastic curvature suppressed) and plane-stress EI = E h^3 b / 12.
    # The 3 x 3 basis holds the cylindrical mode in x^2..x^4 (Ritz error of the beam mode +3.0e-4) and lowers it
    # by 1.5e-4 through y, y^2: within 5e-4 of plane strain. Converged: 0.32 % below (the free ends soften).
    f_strain = BETA1_L ** 2 / (2 * np.pi) * np.sqrt(pm.D_N_m / (mu * a ** 4))
    assert f[0] / f_strain == pytest.approx(1.0, abs=5e-4)
    assert f_strain * np.sqrt(1 - w.poisson_ratio ** 2) < fc[0] < f[0]


def test_independent_cfff_solve_converges_and_reproduces_the_root_clamp_references():
    """The validate reference is itself checked: monotone (Ritz) convergence, and the root-clamp plate's
    converged first frequency against the exact-arithmetic 11 x 7 value quoted above (1.30756 Hz)."""
    from kite_exudyn.validation.checks import cfff_plate_frequencies_hz
    w = _wing()
    mu = w.mass_kg / (w.span_m * w.chord_m)
    D = _D(w.youngs_modulus_Pa, w.thickness_m, w.poisson_ratio)
    f = [cfff_plate_frequencies_hz(w.span_m, w.chord_m, D, w.poisson_ratio, mu, n, m)[:3]
         for n, m in ((3, 3), (6, 6), (10, 8), (14, 12))]
    for f0, f1 in zip(f[:-1], f[1:]):
        assert np.all(f1 <= f0 * (1 + 1e-9))          # nested spaces: eigenvalues only decrease
    # 14 x 12 must lie below the 11 x 7 monomial solve (a smaller space) and within 0.05 % of it. 1.30756 Hz is
    # that solve in exact arithmetic, printed to 6 digits (rounding 4e-6 relative, inside both margins):
    # `python tests/support/exact_ritz.py --clamp root --n 11 --m 7 --modes 1` (13 min of CPU, so not run here)
    assert f[-1][0] < 1.30756 and f[-1][0] / 1.30756 > 0.9995
    np.testing.assert_allclose(f[0], clamped_frequencies_hz(wing_matrices(w))[:3], rtol=1e-8)


# --------------------------------------------------------------------------------------------
# Wing layout: both readings describe the same physical wing on the fuselage (SPEC §2, §5)
# --------------------------------------------------------------------------------------------

READINGS_SIDES = [(r, s) for r in ("paper", "root") for s in ("right", "left")]


@pytest.mark.parametrize("reading,side", READINGS_SIDES)
def test_layout_frames_are_rotations_at_the_paper_corners(reading, side):
    from kite_exudyn.plate import wing_layout
    model = load_model()
    w, R = model.wing, model.fuselage.radius_m
    lay = wing_layout(model, side, reading)
    C = lay.C_fw
    # the layout's frames and points: entries 0 and +-1 and sums of the model's lengths (<= 3.25 m, ulp 4.4e-16):
    # exact or a few ulps; 1e-15 (about 4 ulps of 1) and 1e-14 (about 20 ulps of 3.25 m)
    np.testing.assert_allclose(C.T @ C, np.eye(3), atol=1e-15)
    assert np.linalg.det(C) == pytest.approx(1.0, abs=1e-15)
    sgn = 1.0 if side == "right" else -1.0
    # SPEC §2: right origin at the root/trailing-edge corner, left at the root/leading-edge corner
    corner = [R, w.leading_edge_position_m - w.chord_m, 0.0] if side == "right" else [-R, w.leading_edge_position_m, 0.0]
    np.testing.assert_allclose(lay.r_fw_f, corner, atol=1e-15)
    # the plate covers the wing's planform whatever the reading
    a, b = lay.extents_m
    P = lay.to_fuselage(lay.grid_xy(5, 4).reshape(-1, 2))
    assert P[:, 0].min() * sgn == pytest.approx(R if side == "right" else R + w.span_m, rel=0, abs=1e-14)
    np.testing.assert_allclose(sorted([abs(P[:, 0]).min(), abs(P[:, 0]).max()]), [R, R + w.span_m], atol=1e-14)
    np.testing.assert_allclose([P[:, 1].min(), P[:, 1].max()],
                               [w.leading_edge_position_m - w.chord_m, w.leading_edge_position_m], atol=1e-14)
    np.testing.assert_allclose(P[:, 2], 0.0, atol=1e-15)
    # axes: span axis = +f1 on both wings (the aero law's 1_1), chord axis toward the leading edge = +f2
    np.testing.assert_allclose(C @ lay.span_axis_w, [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(C @ lay.outboard_axis_w, [sgn, 0, 0], atol=1e-15)
    np.testing.assert_allclose(C @ lay.chord_axis_w, [0, 1, 0], atol=1e-15)
    for v in (lay.span_axis_w, lay.chord_axis_w, lay.outboard_axis_w):
        assert v[2] == 0.0                          # in the plate's plane
    # plate normal: up for the root reading; x = chord (toward the LE), y = outward span -> z = x cross y = down
    assert lay.normal_up == (1.0 if reading == "root" else -1.0)
    np.testing.assert_allclose(C @ lay.normal_w, [0, 0, lay.normal_up], atol=1e-15)
    # the clamped edge x = 0: root chord (root reading); trailing edge right / leading edge left (paper)
    edge = lay.to_fuselage(np.column_stack([np.zeros(3), np.linspace(0, b, 3)]))
    if reading == "root":
        np.testing.assert_allclose(edge[:, 0], sgn * R, atol=1e-15)
    else:
        y_edge = w.leading_edge_position_m - (w.chord_m if side == "right" else 0.0)
        np.testing.assert_allclose(edge[:, 1], y_edge, atol=1e-15)
    assert lay.clamp_to_free_edge_m == (w.span_m if reading == "root" else w.chord_m) == a


@pytest.mark.parametrize("reading,side", READINGS_SIDES)
def test_layout_points_are_the_same_physical_points_in_both_readings(reading, side):
    from kite_exudyn.plate import wing_layout
    model = load_model()
    w, R = model.wing, model.fuselage.radius_m
    lay = wing_layout(model, side, reading)
    sgn = 1.0 if side == "right" else -1.0
    s = w.span_m * np.array([1, 3, 5]) / 6                  # centres of the span thirds (SPEC §5)
    y_le = w.leading_edge_position_m
    # points: sums and products of lengths <= 3.25 m through a rotation of 0/+-1 entries: 1e-14 ~ 20 ulps
    np.testing.assert_allclose(lay.to_fuselage(lay.quarter_chord_xy),
                               np.column_stack([sgn * (R + s), np.full(3, y_le - w.chord_m / 4), np.zeros(3)]), atol=1e-14)
    np.testing.assert_allclose(lay.to_fuselage(lay.mid_chord_xy),
                               np.column_stack([sgn * (R + s), np.full(3, y_le - w.chord_m / 2), np.zeros(3)]), atol=1e-14)
    np.testing.assert_allclose(lay.to_fuselage(lay.tip_le_xy)[0], [sgn * (R + w.span_m), y_le, 0.0], atol=1e-14)
    # the paper's w(c, l) is the far corner: the right wing's leading-edge tip, the left wing's trailing-edge tip
    far = lay.to_fuselage(lay.tip_far_xy)[0]
    np.testing.assert_allclose(far, [sgn * (R + w.span_m), y_le - (0.0 if side == "right" else w.chord_m), 0.0],
                               atol=1e-14)
    # plate centroid (pm.c0 / m) is the planform's centre
    pm = wing_matrices(model.replace(wing__clamp=reading).wing)
    np.testing.assert_allclose(lay.to_fuselage((pm.c0 / pm.mass_kg)[:2])[0],
                               [sgn * (R + w.span_m / 2), y_le - w.chord_m / 2, 0.0], atol=1e-14)
    # only the left wing under the paper's clamp has its leading-edge tip on the clamp (w = 0 there always)
    assert lay.tip_le_on_clamp == (reading == "paper" and side == "left")
    if lay.tip_le_on_clamp:
        assert np.all(pm.basis.values(*lay.tip_le_xy) == 0.0)


@pytest.mark.parametrize("reading", ["paper", "root"])
def test_left_frame_is_the_right_one_turned_half_a_turn_about_the_plate_normal(reading):
    from kite_exudyn.plate import wing_layout
    model = load_model()
    r, l = wing_layout(model, "right", reading), wing_layout(model, "left", reading)
    half_turn = np.diag([-1.0, -1.0, 1.0])       # 180 deg about the wing z axis, in wing components
    np.testing.assert_allclose(l.C_fw, r.C_fw @ half_turn, atol=1e-15)
    np.testing.assert_array_equal(l.extents_m, r.extents_m)


@pytest.mark.parametrize("reading,side", READINGS_SIDES)
def test_directional_slopes_are_derivatives_along_the_wing_axes_in_the_fuselage_frame(reading, side):
    """d_along(span_axis_w) q = dw/d(f1), d_along(chord_axis_w) q = dw/d(f2), by central differences of the
    deflection field evaluated through the layout's F_f -> plate map. w is a polynomial of degree <= 4 in the
    plate coordinates: the central-difference error is h^2/6 w''' ~ 1e-8 |w| / a^2 at h = 1e-4 m, and the
    rounding ~ eps |w| / h ~ 1e-12; tolerance 1e-6 of the slope scale max|w| / a."""
    from kite_exudyn.plate import wing_layout
    model = load_model()
    lay = wing_layout(model, side, reading)
    pm = wing_matrices(model.replace(wing__clamp=reading).wing)
    q = np.random.default_rng(3).normal(size=pm.basis.size)
    pts = lay.quarter_chord_xy
    h = 1e-4

    def w_at_f(p_f):     # deflection at an in-plane F_f point
        xy = ((p_f - lay.r_fw_f) @ lay.C_fw)[:, :2]
        return pm.basis.values(xy[:, 0], xy[:, 1]) @ q

    P = lay.to_fuselage(pts)
    scale = np.abs(pm.basis.values(*lay.tip_far_xy) @ q).max() / lay.extents_m[0] + 1.0
    for axis_w, e_f in ((lay.span_axis_w, [1.0, 0, 0]), (lay.chord_axis_w, [0, 1.0, 0])):
        fd = (w_at_f(P + h * np.array(e_f)) - w_at_f(P - h * np.array(e_f))) / (2 * h)
        np.testing.assert_allclose(pm.basis.d_along(pts[:, 0], pts[:, 1], axis_w) @ q, fd, rtol=0, atol=1e-6 * scale)


def test_validity_probe_closed_form():
    """w = (x/a)^2 (the first function): max |w| = 1 at the free edge, max slope 2/a there."""
    from kite_exudyn.plate import ValidityProbe
    pm = wing_matrices(_paper_wing())
    a = pm.basis.length_x_m
    q = np.zeros(pm.basis.size)
    q[0] = 0.05
    ratio, slope = ValidityProbe.of(pm).probe(q)
    # the monomial at the free edge is 1 exactly; a quotient, a product and an arctan: a few eps; 1e-14
    assert ratio == pytest.approx(0.05 / a, rel=1e-14)
    assert slope == pytest.approx(np.arctan(0.1 / a), rel=1e-14)
    hist = ValidityProbe.of(pm).probe(np.vstack([q, -2 * q]))      # a history (T, N)
    np.testing.assert_allclose(hist[0], [0.05 / a, 0.1 / a], rtol=1e-14)


def test_validate_plate_checks_pass_for_both_readings_and_report_them():
    import json
    from kite_exudyn.validation.checks import check_plate_readings
    model = load_model()
    checks, info = check_plate_readings(model)
    assert {c.name for c in checks} == {f"plate_{k}_{r}" for k in ("same_space", "converged") for r in ("paper", "root")}
    assert all(c.passed for c in checks), [c for c in checks if not c.passed]
    json.dumps({"checks": [c.__dict__ for c in checks], "readings": info})      # plain JSON types only
    w = model.wing
    assert info["paper"]["clamp_to_free_edge_m"] == w.chord_m and info["root"]["clamp_to_free_edge_m"] == w.span_m
    for reading in ("paper", "root"):
        f = info[reading]["frequencies_hz"]
        assert f == sorted(f) and len(f) == w.basis_x * w.basis_y
        assert info[reading]["frequencies_hz"][0] >= info[reading]["converged_frequencies_hz"][0]   # Ritz bound
        assert set(info[reading]["linear_limit_load_N"]) == {"right", "left"}
    # a failing reading is reported as failing: a coarser basis (1 x 1) misses the converged frequency by > 2 %
    bad = model.replace(wing__basis_x=1, wing__basis_y=1)
    assert not all(c.passed for c in check_plate_readings(bad, linear_limits=False)[0]
                   if c.name.startswith("plate_converged"))
