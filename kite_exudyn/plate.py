"""Rayleigh-Ritz Kirchhoff plate wing (SPEC §3): basis, exact stiffness K_e and mass integrals.

Entry points: :class:`PlateBasis` (shape functions and their derivatives at points),
:func:`plate_matrices` -> :class:`PlateMatrices` (K_e, F = M_e, H, Hx, Hy, G, c0, I0),
:func:`clamped_frequencies_hz`, :func:`gauss_mass_nodes`.

Wing frame F_r (SPEC §2): x along the span from the root (x = 0, clamped) to the tip (x = l),
y along the chord from the root's trailing edge (y = 0) to the leading edge (y = c), w along
x cross y (up for the right wing). Basis (paper, SPEC §3, in scaled variables which span the same
space and are far better conditioned): ``w(x, y) = sum_ij (x/l)^(i+1) (y/c)^j q_k``,
i = 1..n, j = 0..m-1, k = (i-1) m + j (spanwise-major, the paper's ordering ``3(i-1)+j``).

Every integral is exact (products of monomials integrated in closed form). The plate is a Kirchhoff
plate: its mass is a sheet in the mid-plane (rotary inertia of the thickness neglected, consistent
with the Kirchhoff kinematics and with the nodal-mass Exudyn body), areal density mu = m / (l c).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

__all__ = ["PlateBasis", "PlateMatrices", "plate_matrices", "wing_matrices", "clamped_frequencies_hz", "gauss_mass_nodes"]


def _mono_integrals(pows: np.ndarray, d1: int, d2: int, extra: int = 0) -> np.ndarray:
    """I[a, b] = int_0^1 t^extra D^d1(t^pa) D^d2(t^pb) dt for monomial powers ``pows`` (exact)."""
    def coef(p, d):
        c = np.ones_like(p, dtype=float)
        for k in range(d):
            c = c * np.clip(p - k, 0, None)
        return c
    ca, cb = coef(pows, d1), coef(pows, d2)
    pa, pb = pows - d1, pows - d2
    tot = pa[:, None] + pb[None, :] + extra
    with np.errstate(divide="ignore", invalid="ignore"):
        val = np.where(tot > -1, 1.0 / (tot + 1.0), 0.0)
    return ca[:, None] * cb[None, :] * val


@dataclass(frozen=True)
class PlateBasis:
    """The n x m Ritz basis on a wing of span ``l_m`` and chord ``c_m`` (SPEC §3)."""

    n: int
    m: int
    l_m: float
    c_m: float

    @property
    def size(self) -> int:
        return self.n * self.m

    @cached_property
    def x_powers(self) -> np.ndarray:
        """Spanwise powers 2..n+1 (clamped root: w = w_x = 0 at x = 0)."""
        return np.arange(2, self.n + 2)

    @cached_property
    def y_powers(self) -> np.ndarray:
        return np.arange(0, self.m)

    def _table(self, x, y, dx: int, dy: int) -> np.ndarray:
        xi = np.atleast_1d(np.asarray(x, float)) / self.l_m
        eta = np.atleast_1d(np.asarray(y, float)) / self.c_m

        def d(t, pows, k, scale):
            c = np.ones_like(pows, dtype=float)
            for j in range(k):
                c = c * (pows - j)
            p = np.clip(pows - k, 0, None)
            return c[None, :] * t[:, None] ** p[None, :] / scale ** k

        X = d(xi, self.x_powers, dx, self.l_m)
        Y = d(eta, self.y_powers, dy, self.c_m)
        return (X[:, :, None] * Y[:, None, :]).reshape(len(xi), self.size)

    def values(self, x, y) -> np.ndarray:
        """Shape-function values (P, n m) at points (x, y) in m: w = values @ q_e."""
        return self._table(x, y, 0, 0)

    def dx(self, x, y) -> np.ndarray:
        """d/dx of the shape functions (1/m): the bending slope."""
        return self._table(x, y, 1, 0)

    def dy(self, x, y) -> np.ndarray:
        """d/dy of the shape functions (1/m): the elastic twist (chordwise slope)."""
        return self._table(x, y, 0, 1)

    def curvatures(self, x, y):
        """(w_xx, w_yy, w_xy) shape tables (1/m^2), for the strain energy density."""
        return self._table(x, y, 2, 0), self._table(x, y, 0, 2), self._table(x, y, 1, 1)

    # 1-D integral tables in scaled variables ------------------------------------------------
    def _kron(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Tensor-product integral matrix, ordering k = i m + j."""
        return np.kron(X, Y)


@dataclass(frozen=True)
class PlateMatrices:
    """Exact Rayleigh-Ritz matrices of one uniform wing (SPEC §3), in the wing frame F_r.

    K_e  (N, N) N/m      strain energy 1/2 q^T K_e q
    F    (N, N) kg       = M_e, int mu phi^T phi dA
    H    (N,)   kg       int mu phi dA  (so the c.o.m. moves by 1_3 H q / m)
    Hx, Hy (N,) kg m     int mu x phi dA, int mu y phi dA
    G    (3, N) kg m     int mu r^x 1_3 phi dA = [Hy; -Hx; 0] (exact for the deformed plate too)
    c0   (3,)   kg m     first moment of the undeformed plate about the root corner
    I0   (3, 3) kg m^2   -int mu r^x r^x dA of the undeformed plate about the root corner
    """

    basis: PlateBasis
    mass_kg: float
    D_N_m: float
    poisson_ratio: float
    K_e: np.ndarray
    F: np.ndarray
    H: np.ndarray
    Hx: np.ndarray
    Hy: np.ndarray
    G: np.ndarray
    c0: np.ndarray
    I0: np.ndarray

    @property
    def M_e(self) -> np.ndarray:
        return self.F

    def first_moment(self, q) -> np.ndarray:
        """c(q) = int mu r dA of the deformed plate (kg m), r = [x, y, w]."""
        return self.c0 + np.array([0.0, 0.0, self.H @ q])

    def second_moment(self, q) -> np.ndarray:
        """I_r(q) = -int mu r^x r^x dA of the deformed plate about the F_r origin (kg m^2)."""
        q = np.asarray(q, float)
        ww, xw, yw = q @ self.F @ q, self.Hx @ q, self.Hy @ q
        I = self.I0.copy()
        I[0, 0] += ww
        I[1, 1] += ww
        I[0, 2] = I[2, 0] = -xw
        I[1, 2] = I[2, 1] = -yw
        return I

    def strain_energy(self, q) -> float:
        """V = 1/2 q^T K_e q (J)."""
        q = np.asarray(q, float)
        return 0.5 * q @ self.K_e @ q


def plate_matrices(span_m: float, chord_m: float, thickness_m: float, youngs_modulus_Pa: float,
                   poisson_ratio: float, mass_kg: float, n: int = 3, m: int = 3) -> PlateMatrices:
    """plate_matrices(span_m, chord_m, thickness_m, youngs_modulus_Pa, poisson_ratio, mass_kg, n=3, m=3)

    Exact K_e (SPEC §3 bilinear form) and mass integrals of a uniform cantilever plate.
    Example: ``pm = plate_matrices(3.0, 0.75, 0.02, 1e8, 0.3, 0.35)``.
    """
    l, c, nu = float(span_m), float(chord_m), float(poisson_ratio)
    D = youngs_modulus_Pa * thickness_m ** 3 / (12.0 * (1.0 - nu ** 2))
    basis = PlateBasis(n, m, l, c)
    px, py = basis.x_powers, basis.y_powers
    X = {(a, b): _mono_integrals(px, a, b) for a in range(3) for b in range(3)}
    Y = {(a, b): _mono_integrals(py, a, b) for a in range(3) for b in range(3)}
    k = np.kron
    area = l * c
    K = D * area * (k(X[2, 2], Y[0, 0]) / l ** 4 + k(X[0, 0], Y[2, 2]) / c ** 4
                    + nu * (k(X[2, 0], Y[0, 2]) + k(X[0, 2], Y[2, 0])) / (l * c) ** 2
                    + 2.0 * (1.0 - nu) * k(X[1, 1], Y[1, 1]) / (l * c) ** 2)
    mu = mass_kg / area
    Fm = mu * area * k(X[0, 0], Y[0, 0])
    ix0 = 1.0 / (px + 1.0)            # int xi^p
    ix1 = 1.0 / (px + 2.0)            # int xi^(p+1)
    iy0 = 1.0 / (py + 1.0)
    iy1 = 1.0 / (py + 2.0)
    H = mu * area * np.kron(ix0, iy0)
    Hx = mu * area * l * np.kron(ix1, iy0)
    Hy = mu * area * c * np.kron(ix0, iy1)
    G = np.vstack([Hy, -Hx, np.zeros_like(H)])
    c0 = mass_kg * np.array([l / 2, c / 2, 0.0])
    Ixx, Iyy = mass_kg * c ** 2 / 3, mass_kg * l ** 2 / 3
    I0 = np.array([[Ixx, -mass_kg * l * c / 4, 0.0], [-mass_kg * l * c / 4, Iyy, 0.0], [0.0, 0.0, Ixx + Iyy]])
    K = 0.5 * (K + K.T)
    Fm = 0.5 * (Fm + Fm.T)
    return PlateMatrices(basis, float(mass_kg), D, nu, K, Fm, H, Hx, Hy, G, c0, I0)


def wing_matrices(wing) -> PlateMatrices:
    """:func:`plate_matrices` for a :class:`kite_exudyn.params.Wing`."""
    return plate_matrices(wing.span_m, wing.chord_m, wing.thickness_m, wing.youngs_modulus_Pa,
                          wing.poisson_ratio, wing.mass_kg, wing.basis_spanwise, wing.basis_chordwise)


def clamped_frequencies_hz(pm: PlateMatrices) -> np.ndarray:
    """Natural frequencies (Hz, ascending) of the clamped wing: eigh(K_e, M_e)."""
    lam = scipy.linalg.eigh(pm.K_e, pm.F, eigvals_only=True)
    return np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)


def gauss_mass_nodes(basis: PlateBasis, mass_kg: float):
    """Gauss-Legendre nodes (P, 2) and nodal masses (P,) that integrate the plate's mass integrals exactly.

    Spanwise n + 2 points (exact for the degree 2(n+1) of phi phi), chordwise m + 1 points
    (exact for y phi phi up to degree 2m - 1; one more than strictly needed for F).
    """
    nx, ny = basis.n + 2, basis.m + 1
    gx, wx = np.polynomial.legendre.leggauss(nx)
    gy, wy = np.polynomial.legendre.leggauss(ny)
    x = 0.5 * (gx + 1.0) * basis.l_m
    y = 0.5 * (gy + 1.0) * basis.c_m
    W = np.outer(0.5 * wx, 0.5 * wy).ravel()          # weights on the unit square, sum 1
    X, Y = np.meshgrid(x, y, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()]), mass_kg * W
