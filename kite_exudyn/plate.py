"""Rayleigh-Ritz Kirchhoff plate wing (SPEC §3): basis, exact stiffness K_e and mass integrals, wing layout.

Entry points: :class:`PlateBasis` (shape functions and their derivatives at points),
:func:`plate_matrices` -> :class:`PlateMatrices` (K_e, F = M_e, H, Hx, Hy, G, c0, I0),
:func:`wing_matrices` (the same for a :class:`kite_exudyn.params.Wing`, following ``wing.clamp``),
:func:`wing_layout` -> :class:`WingLayout` (where the plate sits on the fuselage and where its load,
mid-chord and tip points are, for either clamp reading and side), :class:`ValidityProbe` (largest elastic
deflection and slope of a deformed wing), :func:`clamped_frequencies_hz`, :func:`gauss_mass_nodes`.

The plate (SPEC §3) is generic: a rectangle 0 <= x <= a, 0 <= y <= b in its own frame, clamped
(w = w_x = 0) along the edge x = 0, free on the other three. Basis (paper, in scaled variables which
span the same space and are far better conditioned): ``w(x, y) = sum_ij (x/a)^(i+1) (y/b)^j q_k``,
i = 1..n, j = 0..m-1, k = (i-1) m + j (x-major, the paper's ordering ``3(i-1)+j``).
Which wing edge is x = 0 is the model's ``wing.clamp`` (SPEC "Wing clamp: two readings"):

- ``"paper"``: x along the chord (a = c), y along the span (b = l); clamped the whole span long
  (right wing: trailing edge; left wing: leading edge); a chordwise cantilever of length c;
- ``"root"``: x along the span (a = l), y along the chord (b = c); clamped along the root chord;
  a spanwise cantilever of length l.

Every integral is exact (products of monomials integrated in closed form). The plate is a Kirchhoff
plate: its mass is a sheet in the mid-plane (rotary inertia of the thickness neglected, consistent
with the Kirchhoff kinematics and with the nodal-mass Exudyn body), areal density mu = m / (a b).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

__all__ = ["PlateBasis", "PlateMatrices", "plate_matrices", "wing_matrices", "clamped_frequencies_hz", "gauss_mass_nodes",
           "WingLayout", "wing_layout", "ValidityProbe"]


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
    """The n x m Ritz basis on a plate of extent ``length_x_m`` (away from the clamp) by ``length_y_m``
    (along the clamp), SPEC §3. Coordinates (x, y) in m in the plate's own frame, clamp at x = 0."""

    n: int
    m: int
    length_x_m: float
    length_y_m: float

    @property
    def size(self) -> int:
        return self.n * self.m

    @cached_property
    def x_powers(self) -> np.ndarray:
        """Powers 2..n+1 of x/a (clamped edge: w = w_x = 0 at x = 0)."""
        return np.arange(2, self.n + 2)

    @cached_property
    def y_powers(self) -> np.ndarray:
        """Powers 0..m-1 of y/b (free-free along the clamped edge)."""
        return np.arange(0, self.m)

    def _table(self, x, y, dx: int, dy: int) -> np.ndarray:
        xi = np.atleast_1d(np.asarray(x, float)) / self.length_x_m
        eta = np.atleast_1d(np.asarray(y, float)) / self.length_y_m

        def d(t, pows, k, scale):
            c = np.ones_like(pows, dtype=float)
            for j in range(k):
                c = c * (pows - j)
            p = np.clip(pows - k, 0, None)
            return c[None, :] * t[:, None] ** p[None, :] / scale ** k

        X = d(xi, self.x_powers, dx, self.length_x_m)
        Y = d(eta, self.y_powers, dy, self.length_y_m)
        return (X[:, :, None] * Y[:, None, :]).reshape(len(xi), self.size)

    def values(self, x, y) -> np.ndarray:
        """Shape-function values (P, n m) at points (x, y) in m: w = values @ q_e."""
        return self._table(x, y, 0, 0)

    def dx(self, x, y) -> np.ndarray:
        """d/dx of the shape functions (1/m): slope away from the clamp (spanwise bending slope, root clamp)."""
        return self._table(x, y, 1, 0)

    def dy(self, x, y) -> np.ndarray:
        """d/dy of the shape functions (1/m): slope along the clamp (chordwise slope = twist, root clamp)."""
        return self._table(x, y, 0, 1)

    def d_along(self, x, y, direction) -> np.ndarray:
        """Directional derivative table (P, n m) (1/m) along the in-plane unit vector ``direction`` = (d_x, d_y, ...).

        With a :class:`WingLayout`: ``d_along(x, y, layout.span_axis_w)`` is the slope along the span,
        ``d_along(x, y, layout.chord_axis_w)`` the slope along the chord toward the leading edge.
        """
        d = np.asarray(direction, float)
        return d[0] * self.dx(x, y) + d[1] * self.dy(x, y)

    def curvatures(self, x, y):
        """(w_xx, w_yy, w_xy) shape tables (1/m^2), for the strain energy density."""
        return self._table(x, y, 2, 0), self._table(x, y, 0, 2), self._table(x, y, 1, 1)

    # 1-D integral tables in scaled variables ------------------------------------------------
    def _kron(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Tensor-product integral matrix, ordering k = i m + j."""
        return np.kron(X, Y)


@dataclass(frozen=True)
class PlateMatrices:
    """Exact Rayleigh-Ritz matrices of one uniform plate (SPEC §3), in the plate's (wing) frame.

    K_e  (N, N) N/m      strain energy 1/2 q^T K_e q
    F    (N, N) kg       = M_e, int mu phi^T phi dA
    H    (N,)   kg       int mu phi dA  (so the c.o.m. moves by 1_3 H q / m)
    Hx, Hy (N,) kg m     int mu x phi dA, int mu y phi dA
    G    (3, N) kg m     int mu r^x 1_3 phi dA = [Hy; -Hx; 0] (exact for the deformed plate too)
    c0   (3,)   kg m     first moment of the undeformed plate about the frame origin (a root corner)
    I0   (3, 3) kg m^2   -int mu r^x r^x dA of the undeformed plate about the frame origin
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


def plate_matrices(length_x_m: float, length_y_m: float, thickness_m: float, youngs_modulus_Pa: float,
                   poisson_ratio: float, mass_kg: float, n: int = 3, m: int = 3) -> PlateMatrices:
    """plate_matrices(length_x_m, length_y_m, thickness_m, youngs_modulus_Pa, poisson_ratio, mass_kg, n=3, m=3)

    Exact K_e (SPEC §3 bilinear form) and mass integrals of a uniform C-F-F-F plate of extent a = length_x_m
    (clamp at x = 0 to the free edge x = a) by b = length_y_m (along the clamp), n x m Ritz functions.
    Example: ``pm = plate_matrices(3.0, 0.75, 0.02, 1e8, 0.3, 0.35)`` (root clamp: a = span, b = chord);
    ``plate_matrices(0.75, 3.0, ...)`` is the paper's clamp (a = chord, b = span).

    >>> pm = plate_matrices(3.0, 0.75, 0.02, 1e8, 0.3, 0.35)     # the paper's wing, clamped at its root
    >>> pm.K_e.shape, round(float(clamped_frequencies_hz(pm)[0]), 3)
    ((9, 9), 1.326)
    """
    La, Lb, nu = float(length_x_m), float(length_y_m), float(poisson_ratio)     # a, b
    D = youngs_modulus_Pa * thickness_m ** 3 / (12.0 * (1.0 - nu ** 2))
    basis = PlateBasis(n, m, La, Lb)
    px, py = basis.x_powers, basis.y_powers
    X = {(a, b): _mono_integrals(px, a, b) for a in range(3) for b in range(3)}
    Y = {(a, b): _mono_integrals(py, a, b) for a in range(3) for b in range(3)}
    k = np.kron
    area = La * Lb
    K = D * area * (k(X[2, 2], Y[0, 0]) / La ** 4 + k(X[0, 0], Y[2, 2]) / Lb ** 4
                    + nu * (k(X[2, 0], Y[0, 2]) + k(X[0, 2], Y[2, 0])) / (La * Lb) ** 2
                    + 2.0 * (1.0 - nu) * k(X[1, 1], Y[1, 1]) / (La * Lb) ** 2)
    mu = mass_kg / area
    Fm = mu * area * k(X[0, 0], Y[0, 0])
    ix0 = 1.0 / (px + 1.0)            # int xi^p
    ix1 = 1.0 / (px + 2.0)            # int xi^(p+1)
    iy0 = 1.0 / (py + 1.0)
    iy1 = 1.0 / (py + 2.0)
    H = mu * area * np.kron(ix0, iy0)
    Hx = mu * area * La * np.kron(ix1, iy0)
    Hy = mu * area * Lb * np.kron(ix0, iy1)
    G = np.vstack([Hy, -Hx, np.zeros_like(H)])
    c0 = mass_kg * np.array([La / 2, Lb / 2, 0.0])
    Ixx, Iyy = mass_kg * Lb ** 2 / 3, mass_kg * La ** 2 / 3
    I0 = np.array([[Ixx, -mass_kg * La * Lb / 4, 0.0], [-mass_kg * La * Lb / 4, Iyy, 0.0], [0.0, 0.0, Ixx + Iyy]])
    K = 0.5 * (K + K.T)
    Fm = 0.5 * (Fm + Fm.T)
    return PlateMatrices(basis, float(mass_kg), D, nu, K, Fm, H, Hx, Hy, G, c0, I0)


def wing_matrices(wing) -> PlateMatrices:
    """:func:`plate_matrices` for a :class:`kite_exudyn.params.Wing`, following ``wing.clamp``.

    ``"paper"``: a = chord, b = span; ``"root"``: a = span, b = chord (``wing.plate_extents_m``).

    >>> from kite_exudyn.params import load_model
    >>> pm = wing_matrices(load_model().wing)     # the paper's clamp: along the chord a, the span b
    >>> pm.basis.size, pm.basis.length_x_m, pm.basis.length_y_m
    (9, 0.75, 3.0)
    """
    a, b = wing.plate_extents_m
    return plate_matrices(a, b, wing.thickness_m, wing.youngs_modulus_Pa, wing.poisson_ratio, wing.mass_kg,
                          wing.basis_x, wing.basis_y)


def clamped_frequencies_hz(pm: PlateMatrices) -> np.ndarray:
    """Natural frequencies (Hz, ascending) of the clamped wing: eigh(K_e, M_e).

    They scale with sqrt(E):

    >>> from kite_exudyn.params import load_model
    >>> model = load_model()
    >>> f = clamped_frequencies_hz(wing_matrices(model.wing))
    >>> f4 = clamped_frequencies_hz(wing_matrices(model.replace(wing__youngs_modulus_Pa=4e8).wing))
    >>> print(f"{f[0]:.2f} Hz; 4 x E: x {f4[0] / f[0]:.6f}")
    21.59 Hz; 4 x E: x 2.000000
    """
    lam = scipy.linalg.eigh(pm.K_e, pm.F, eigvals_only=True)
    return np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)


def gauss_mass_nodes(basis: PlateBasis, mass_kg: float):
    """Gauss-Legendre nodes (P, 2) and nodal masses (P,) that integrate the plate's mass integrals exactly.

    Along x n + 2 points (exact for the degree 2(n+1) of phi phi), along y m + 1 points
    (exact for y phi phi up to degree 2m - 1; one more than strictly needed for F). Plate coordinates (m).
    """
    nx, ny = basis.n + 2, basis.m + 1
    gx, wx = np.polynomial.legendre.leggauss(nx)
    gy, wy = np.polynomial.legendre.leggauss(ny)
    x = 0.5 * (gx + 1.0) * basis.length_x_m
    y = 0.5 * (gy + 1.0) * basis.length_y_m
    W = np.outer(0.5 * wx, 0.5 * wy).ravel()          # weights on the unit square, sum 1
    X, Y = np.meshgrid(x, y, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()]), mass_kg * W


# ------------------------------------------------------------------------------------------------
# Where the plate sits on the kiteplane: frames, load points, tip (SPEC §2, §5, "Wing clamp: two readings")
# ------------------------------------------------------------------------------------------------

WING_SIDES = ("right", "left")


@dataclass(frozen=True)
class WingLayout:
    """One wing's plate placed on the fuselage, for one clamp reading and side (SPEC §2, §3, §5).

    Frames: F_f is the fuselage frame (f1 right span, f2 nose, f3 up); the wing (plate) frame F_w has its
    origin at a root corner and the plate in 0 <= x <= a, 0 <= y <= b, clamped along x = 0. Points are
    (x, y) plate coordinates in m; axes are unit vectors in wing-frame components (3,).

    C_fw (3, 3)            wing-frame axes as columns in F_f (v_f = C_fw v_w); right-handed, det +1
    r_fw_f (3,)            wing-frame origin in F_f (m)
    extents_m (2,)         (a, b): plate extent along its x (clamp to free edge) and y (along the clamp)
    span_axis_w (3,)       in-plane unit span axis pointing along +f1 at rest, on both wings: the aero law's
                           span axis 1_1 (SPEC §5; kite_exudyn.aero ``e_s``); on the left wing it points inboard
    outboard_axis_w (3,)   in-plane unit axis from root to tip
    chord_axis_w (3,)      in-plane unit chord axis toward the leading edge (+f2 at rest; aero ``e_c``)
    normal_w (3,)          plate normal = wing z = [0, 0, 1]; ``normal_up`` = its f3 component (+1 or -1):
                           an elastic deflection w is upward by ``normal_up * w``
    quarter_chord_xy (3, 2)  load points: quarter chord at the centres of the span thirds, inboard -> outboard
    mid_chord_xy (3, 2)    mid-chord points at the same stations (alpha_mc, SPEC §5)
    tip_le_xy (2,)         leading-edge wingtip
    tip_far_xy (2,)        the far corner (a, b): the paper's w(c, l) in this wing's frame (right wing:
                           the leading-edge tip; left wing: the trailing-edge tip)
    clamp_to_free_edge_m   cantilever length a (c for the paper's clamp, l for the root's)
    le_root_xy (2,)        the root leading-edge corner
    """

    side: str
    clamp: str
    C_fw: np.ndarray
    r_fw_f: np.ndarray
    extents_m: np.ndarray
    span_axis_w: np.ndarray
    outboard_axis_w: np.ndarray
    chord_axis_w: np.ndarray
    normal_w: np.ndarray
    normal_up: float
    quarter_chord_xy: np.ndarray
    mid_chord_xy: np.ndarray
    tip_le_xy: np.ndarray
    tip_far_xy: np.ndarray
    clamp_to_free_edge_m: float
    le_root_xy: np.ndarray

    @property
    def tip_le_on_clamp(self) -> bool:
        """True where the leading-edge tip lies on the clamped edge (left wing, paper's clamp): w there is 0."""
        return bool(abs(self.tip_le_xy[0]) < 1e-12 * self.extents_m[0])

    def to_fuselage(self, xy, w=None) -> np.ndarray:
        """Points (P, 2) of the plate, deflected by w (P,) along the plate normal (m), in F_f (P, 3)."""
        xy = np.atleast_2d(np.asarray(xy, float))
        r = np.column_stack([xy, np.zeros(len(xy)) if w is None else np.asarray(w, float)])
        return self.r_fw_f + r @ self.C_fw.T

    def span_chord_xy(self, s_m, d_le_m) -> np.ndarray:
        """Plate coordinates (P, 2) of the points s_m outboard of the root and d_le_m behind the leading edge (m)."""
        s, d = (np.ravel(v) for v in np.broadcast_arrays(np.asarray(s_m, float), np.asarray(d_le_m, float)))
        return (self.le_root_xy[None, :] + s[:, None] * self.outboard_axis_w[None, :2]
                - d[:, None] * self.chord_axis_w[None, :2])

    def grid_xy(self, n_span: int, n_chord: int) -> np.ndarray:
        """Drawing grid (n_span, n_chord, 2) in plate coordinates: span index root -> tip, chord index from the
        frame origin's edge (right wing: trailing edge; left wing: leading edge), as today's root-clamp mesh."""
        a, b = self.extents_m
        s = np.linspace(0.0, 1.0, n_span)
        t = np.linspace(0.0, 1.0, n_chord)
        S, T = np.meshgrid(s, t, indexing="ij")
        if self.clamp == "root":                 # x = span, y = chord
            return np.stack([S * a, T * b], axis=-1)
        return np.stack([T * a, S * b], axis=-1)  # paper: x = chord, y = span


def wing_layout(model, side: str, clamp: str | None = None) -> WingLayout:
    """wing_layout(model, side, clamp=None) -> WingLayout for ``side`` in ("right", "left").

    ``clamp`` defaults to ``model.wing.clamp``. Uses ``model.fuselage.radius_m`` R and
    ``model.wing.leading_edge_position_m`` y_le, ``chord_m`` c, ``span_m`` l. SPEC §2: the right wing's frame
    origin is its root/trailing-edge corner (R, y_le - c, 0), the left wing's its root/leading-edge corner
    (-R, y_le, 0); the left frame is the right one turned 180 deg about the plate normal, so one set of plate
    matrices serves both wings. Axes in F_f:

    - ``"root"``: right x = f1, y = f2, z = f3; left x = -f1, y = -f2, z = f3 (plate normal up);
    - ``"paper"``: right x = f2 (chord toward the LE), y = f1 (outward span), z = x cross y = -f3 (down);
      left x = -f2 (toward the TE), y = -f1 (outward), z = -f3.

    Example: ``lay = wing_layout(load_model(), "right", clamp="paper"); lay.to_fuselage(lay.quarter_chord_xy)``.
    """
    w = model.wing
    clamp = w.clamp if clamp is None else clamp
    if clamp not in ("paper", "root"):
        raise ValueError(f"clamp: expected 'paper' or 'root', got {clamp!r}")
    if side not in WING_SIDES:
        raise ValueError(f"side: expected 'right' or 'left', got {side!r}")
    R, y_le, c, l = model.fuselage.radius_m, w.leading_edge_position_m, w.chord_m, w.span_m
    f1, f2, f3 = np.eye(3)
    sgn = 1.0 if side == "right" else -1.0
    if clamp == "root":
        C_fw = np.column_stack([sgn * f1, sgn * f2, f3]) + 0.0
        extents = np.array([l, c])
    else:
        C_fw = np.column_stack([sgn * f2, sgn * f1, -f3]) + 0.0
        extents = np.array([c, l])
    r_fw = np.array([R, y_le - c, 0.0]) if side == "right" else np.array([-R, y_le, 0.0])

    def plate_xy(p_f):                              # F_f points (P, 3) in the plane -> plate (x, y)
        return ((np.atleast_2d(p_f) - r_fw) @ C_fw)[:, :2] + 0.0

    to_w = C_fw.T                                   # F_f components -> wing-frame components
    span_w, chord_w, outboard_w = to_w @ f1 + 0.0, to_w @ f2 + 0.0, to_w @ (sgn * f1) + 0.0

    def at(s_m, d_le_m):                            # s outboard of the root, d behind the leading edge
        s_m, d_le_m = np.broadcast_arrays(np.asarray(s_m, float), np.asarray(d_le_m, float))
        return plate_xy(np.column_stack([sgn * (R + s_m), y_le - d_le_m, np.zeros(s_m.size)]))

    stations = l * (np.arange(3) + 0.5) / 3         # centres of the three span thirds (SPEC §5)
    return WingLayout(side, clamp, C_fw, r_fw, extents, span_w, outboard_w, chord_w, np.array([0.0, 0.0, 1.0]),
                      float(C_fw[2, 2]), at(stations, 0.25 * c), at(stations, 0.5 * c), at(l, 0.0)[0],
                      extents.copy(), float(extents[0]), at(0.0, 0.0)[0])


@dataclass(frozen=True)
class ValidityProbe:
    """Largest elastic deflection and slope of a deformed plate, sampled on a grid.

    ``probe(q)`` -> (max |w| / a, max |grad w| in rad as arctan): ``a`` the clamp-to-free-edge length. q may be
    (N,) or a history (T, N). The grid includes the free corners, where a cantilever's |w| peaks.
    Example: ``ValidityProbe.of(wing_matrices(wing)).probe(q)``.
    """

    length_m: float
    W: np.ndarray        # (P, N) values
    Gx: np.ndarray       # (P, N) d/dx
    Gy: np.ndarray       # (P, N) d/dy

    @classmethod
    def of(cls, pm: PlateMatrices, n: int = 9) -> "ValidityProbe":
        b = pm.basis
        x, y = np.meshgrid(np.linspace(0, b.length_x_m, n), np.linspace(0, b.length_y_m, n), indexing="ij")
        x, y = x.ravel(), y.ravel()
        return cls(b.length_x_m, b.values(x, y), b.dx(x, y), b.dy(x, y))

    def probe(self, q):
        q = np.asarray(q, float)
        w = q @ self.W.T
        slope = np.hypot(q @ self.Gx.T, q @ self.Gy.T)
        return np.abs(w).max(axis=-1) / self.length_m, np.arctan(slope.max(axis=-1))
