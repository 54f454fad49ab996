"""Geometrically nonlinear reference for the wing: where the linear Rayleigh-Ritz plate stops being right.

Entry points:

- :func:`tip_load_elastica` — the exact elastica of a cantilever under a dead tip load perpendicular to its
  undeformed axis, by elliptic integrals (Bisshopp & Drucker 1945);
- :func:`elastica_cantilever` — the exact (inextensible Euler-Bernoulli) elastica under any set of dead
  point loads and a uniform dead load, all perpendicular to the undeformed axis, by a shooting solve;
- :func:`exudyn_cantilever` — the same cantilever built from Exudyn's geometrically nonlinear
  ``ObjectANCFCable2D`` elements, solved statically with load stepping (imports Exudyn lazily);
- :func:`linear_cantilever_deflection` — Euler-Bernoulli small-deflection closed form;
- :func:`wing_strip` -> :class:`WingStrip` — the model's wing as a beam strip for its clamp reading and side,
  with the bending stiffness of the RR plate (:mod:`kite_exudyn.plate`) under the same loads;
- :func:`linear_limit_load_N` — the load per wing at which the linear answer is 10 % off;
- :func:`strip_sweep` -> :class:`StripSweep` — linear RR, exact elastica (and Exudyn beam) over a load sweep.

Strips: root clamp = beam of length l, width c, loads at the centres of the span thirds
(each a third of the wing's load, spread across the chord); paper clamp = beam of length c, width l,
loaded on the quarter-chord line (x = 0.75 c from the clamp for the right wing, 0.25 c for the left),
spread along the span. Deflections are of the free edge, transverse to the undeformed strip, in the load
direction; "linear answer p off" means ``delta_linear / delta_nonlinear - 1 = p`` (the linear answer over-
estimates: a dead load's lever arm shortens as the strip bends, and the strip cannot stretch).

Coordinates of a beam: s arc length from the clamp (m), x along the undeformed axis, y transverse
(the load direction), theta the slope angle. Equilibrium of the part beyond s under dead loads
(SPEC §3's Kirchhoff strip, inextensible): EI theta'(s) = m(s), m'(s) = -(r'(s) x n(s)) with n(s) the known
sum of the loads beyond s, m(L) = 0, theta(0) = 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import scipy.integrate
import scipy.optimize
import scipy.special

from .plate import wing_layout, wing_matrices
from .engine import load_exudyn, load_item_interface

__all__ = ["TipElastica", "tip_load_elastica", "ElasticaSolution", "elastica_cantilever", "BeamSolution",
           "exudyn_cantilever", "linear_cantilever_deflection", "WingStrip", "wing_strip", "linear_limit_load_N",
           "StripSweep", "strip_sweep", "linear_error"]


# ------------------------------------------------------------------------------------------------
# (a) exact elastica, tip load: elliptic integrals
# ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TipElastica:
    """Exact tip-loaded cantilever at load parameter ``alpha = P L^2 / EI`` (dimensionless results)."""

    alpha: float
    theta_tip_rad: float        # slope angle at the tip
    deflection_ratio: float     # transverse tip deflection / L (in the load direction)
    axial_ratio: float          # tip coordinate along the undeformed axis / L


def tip_load_elastica(alpha: float) -> TipElastica:
    """tip_load_elastica(alpha) -> TipElastica, ``alpha = P L^2 / EI`` of a dead tip load perpendicular to the axis.

    Bisshopp & Drucker (Q. Appl. Math. 3, 1945): with k^2 = (1 + sin theta_0) / 2 and sin phi_1 = 1 / (k sqrt 2),
    sqrt(alpha) = K(k) - F(phi_1, k); delta / L = 1 - 2 (E(k) - E(phi_1, k)) / sqrt(alpha);
    x_tip / L = sqrt(2 sin theta_0 / alpha). Example: ``tip_load_elastica(1.0).deflection_ratio`` -> 0.3017.
    """
    alpha = float(alpha)
    if not alpha > 0:
        raise ValueError(f"alpha: expected a value > 0, got {alpha!r}")

    def parts(theta0):
        m = (1.0 + np.sin(theta0)) / 2.0                   # k^2 (scipy takes the parameter m = k^2)
        phi1 = np.arcsin(min(1.0, 1.0 / np.sqrt(2.0 * m)))
        return m, phi1

    def residual(theta0):
        m, phi1 = parts(theta0)
        return scipy.special.ellipk(m) - scipy.special.ellipkinc(phi1, m) - np.sqrt(alpha)

    # residual(0) = -sqrt(alpha) < 0; residual -> +inf as theta0 -> pi/2 (K(k) diverges logarithmically at
    # k = 1): at pi/2 - 1e-15 it is ~ ln(4 / k') - pi/2... ~ 17 > sqrt(alpha) for alpha up to ~290
    hi = np.pi / 2 - 1e-15
    theta0 = scipy.optimize.brentq(residual, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    m, phi1 = parts(theta0)
    delta = 1.0 - 2.0 * (scipy.special.ellipe(m) - scipy.special.ellipeinc(phi1, m)) / np.sqrt(alpha)
    return TipElastica(alpha, float(theta0), float(delta), float(np.sqrt(2.0 * np.sin(theta0) / alpha)))


# ------------------------------------------------------------------------------------------------
# (a') exact elastica, any dead perpendicular loads: shooting from the tip
# ------------------------------------------------------------------------------------------------

def _check_loads(length_m: float, point_loads) -> list[tuple[float, float]]:
    out = []
    for s, p in point_loads:
        s, p = float(s), float(p)
        if not 0.0 < s <= length_m * (1 + 1e-12):
            raise ValueError(f"point_loads: station {s!r} m outside the beam (0, {length_m:g}] m")
        out.append((min(s, length_m), p))
    return sorted(out)


@dataclass(frozen=True)
class ElasticaSolution:
    """Exact elastica of a cantilever: tip slope, free-end position and the shape at requested stations."""

    length_m: float
    EI_N_m2: float
    theta_tip_rad: float
    tip_x_m: float              # free end along the undeformed axis
    tip_deflection_m: float     # free end transverse, in the load direction
    s_m: np.ndarray             # stations (arc length from the clamp)
    x_m: np.ndarray
    y_m: np.ndarray


def elastica_cantilever(length_m: float, EI_N_m2: float, point_loads=(), uniform_N_m: float = 0.0,
                        stations_m=None) -> ElasticaSolution:
    """elastica_cantilever(length_m, EI_N_m2, point_loads=[(s_m, P_N), ...], uniform_N_m=0.0, stations_m=None)

    Exact inextensible elastica of a clamped-free beam under dead loads perpendicular to its undeformed axis
    (+y): point loads P at arc lengths s and a uniform load q per unit length, all of one sign. Shoots on the tip slope theta_L:
    integrate EI theta' = m, m' = -cos(theta) n_y(s) (n_y = loads beyond s) from the tip (m = 0) to the clamp
    and require theta(0) = 0 (DOP853, rtol 1e-12, restarted at every load point).
    Example: ``elastica_cantilever(1.0, 1.0, [(1.0, 2.0)]).tip_deflection_m`` -> 0.4935.
    """
    L, EI = float(length_m), float(EI_N_m2)
    if not (L > 0 and EI > 0):
        raise ValueError(f"length_m, EI_N_m2: expected values > 0, got {length_m!r}, {EI_N_m2!r}")
    loads = _check_loads(L, point_loads)
    q = float(uniform_N_m)
    signs = {np.sign(p) for _, p in loads if p} | ({np.sign(q)} if q else set())
    if len(signs) > 1:
        raise ValueError("point_loads, uniform_N_m: expected loads of one sign (the shooting bracket assumes it)")
    knots = sorted({L, 0.0, *(s for s, _ in loads)}, reverse=True)      # L ... 0, integrate downward

    def segment_rhs(P_beyond):
        def rhs(s, z):          # z = [theta, m, X, Y], X, Y = r(s) - r(L)
            th = z[0]
            return [z[1] / EI, -np.cos(th) * (P_beyond + q * (L - s)), np.cos(th), np.sin(th)]
        return rhs

    def integrate(theta_L, dense=False):
        z = np.array([theta_L, 0.0, 0.0, 0.0])
        sols = []
        for s_hi, s_lo in zip(knots[:-1], knots[1:]):
            P_beyond = sum(p for sk, p in loads if sk > 0.5 * (s_hi + s_lo))
            r = scipy.integrate.solve_ivp(segment_rhs(P_beyond), (s_hi, s_lo), z, method="DOP853",
                                          rtol=1e-12, atol=1e-14 * max(1.0, L), dense_output=dense)
            z = r.y[:, -1]
            sols.append((s_lo, s_hi, r.sol))
        return z, sols

    total = sum(p for _, p in loads) + q * L
    if total == 0.0:
        theta_L, z0, sols = 0.0, np.zeros(4), None
    else:
        # theta(0; theta_L) - 0: at theta_L = 0 the backward integration ends below 0 for positive loads;
        # at theta_L = +-pi/2 (the load's own direction, never passed by a dead perpendicular load) above.
        sgn = 1.0 if total > 0 else -1.0
        f = lambda th: integrate(th)[0][0]
        theta_L = scipy.optimize.brentq(f, 0.0, sgn * np.pi / 2, xtol=1e-14, rtol=1e-14, maxiter=200)
        z0, sols = integrate(theta_L, dense=stations_m is not None)
    tip = -z0[2:4]                                    # r(L) = -(r(0) - r(L)), r(0) = 0
    s_out = np.asarray([] if stations_m is None else stations_m, float)
    xs, ys = np.zeros(len(s_out)), np.zeros(len(s_out))
    for i, s in enumerate(s_out):
        if sols is None:
            xs[i] = s
            continue
        for s_lo, s_hi, sol in sols:
            if s_lo - 1e-15 <= s <= s_hi + 1e-15:
                X, Y = sol(s)[2:4]
                xs[i], ys[i] = tip[0] + X, tip[1] + Y
                break
    if sols is None:
        tip = np.array([L, 0.0])
    return ElasticaSolution(L, EI, float(theta_L), float(tip[0]), float(tip[1]), s_out, xs, ys)


def linear_cantilever_deflection(length_m: float, EI_N_m2: float, point_loads=(), uniform_N_m: float = 0.0,
                                 stations_m=None):
    """linear_cantilever_deflection(length_m, EI_N_m2, point_loads, uniform_N_m=0.0, stations_m=None) -> m

    Euler-Bernoulli small deflection of a cantilever (clamp at s = 0): a point load P at a gives
    v(s) = P s^2 (3a - s) / (6 EI) for s <= a and P a^2 (3s - a) / (6 EI) beyond; a uniform load q gives
    v(s) = q s^2 (6 L^2 - 4 L s + s^2) / (24 EI). Returns the tip value, or values at ``stations_m``.
    """
    L, EI = float(length_m), float(EI_N_m2)
    s = np.atleast_1d(np.asarray(L if stations_m is None else stations_m, float))
    v = uniform_N_m * s ** 2 * (6 * L ** 2 - 4 * L * s + s ** 2) / (24 * EI)
    for a, p in _check_loads(L, point_loads):
        v = v + p * np.where(s <= a, s ** 2 * (3 * a - s), a ** 2 * (3 * s - a)) / (6 * EI)
    return float(v[0]) if stations_m is None else v


# ------------------------------------------------------------------------------------------------
# (b) Exudyn's geometrically nonlinear beam: ANCF Cable2D, static, load stepping
# ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BeamSolution:
    """Static solution of the Exudyn cantilever: node stations and deformed positions (m)."""

    s_m: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray

    @property
    def tip_deflection_m(self) -> float:
        return float(self.y_m[-1])

    def deflection_at(self, s_m) -> np.ndarray:
        """Transverse deflection at nodes located at ``s_m`` (each must be a node station)."""
        idx = [int(np.argmin(np.abs(self.s_m - s))) for s in np.atleast_1d(s_m)]
        return self.y_m[idx]


def exudyn_cantilever(length_m: float, EI_N_m2: float, point_loads=(), *, elements: int = 16,
                      load_steps: int = 10, axial_over_bending: float = 1e6) -> BeamSolution:
    """exudyn_cantilever(length_m, EI_N_m2, point_loads=[(s_m, P_N), ...], elements=16, load_steps=10)

    Static cantilever from ``ObjectANCFCable2D`` elements (Exudyn's geometrically exact planar cable: cubic
    Hermite positions and slopes, exact Green strain and curvature), nodes at ``elements`` equal divisions plus
    every load station; clamped (x, y and the slope's y component fixed) at s = 0. Raises RuntimeError if the
    static solve fails. Each load is a
    ``LoadForceVector`` in +y (global, so its direction is fixed: a dead load), raised in ``load_steps`` equal
    static steps. EA = axial_over_bending * EI / L^2 makes the cable nearly inextensible, like the elastica:
    axial strain <= P / EA = alpha / 1e6 = 1e-5 at alpha = P L^2 / EI = 10, the same order in the deflection.
    Full Gauss integration (``useReducedOrderIntegration=0``); its membrane locking grows with EA, so 1e6 is the
    compromise: at alpha = 10 the tip error is -1.6e-2, -2.9e-3, -3.1e-4 with 4, 8, 16 elements. Example: ``exudyn_cantilever(1.0, 1.0, [(1.0, 1.0)]).tip_deflection_m``.
    """
    exu = load_exudyn()
    eii = load_item_interface()

    L, EI = float(length_m), float(EI_N_m2)
    loads = _check_loads(L, point_loads)
    grid = np.linspace(0.0, L, int(elements) + 1)
    pts = np.unique(np.concatenate([grid, [s for s, _ in loads]]))
    keep = np.concatenate([[True], np.diff(pts) > 1e-9 * L])
    pts = pts[keep]
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nodes = [mbs.AddNode(eii.NodePoint2DSlope1(referenceCoordinates=[float(s), 0.0, 1.0, 0.0])) for s in pts]
    EA = axial_over_bending * EI / L ** 2
    for n0, n1, s0, s1 in zip(nodes[:-1], nodes[1:], pts[:-1], pts[1:]):
        mbs.AddObject(eii.ObjectANCFCable2D(nodeNumbers=[n0, n1], length=float(s1 - s0),
                                            massPerLength=1.0, bendingStiffness=EI,
                                            axialStiffness=EA, useReducedOrderIntegration=0))
    n_gc = mbs.AddNode(eii.NodePointGround(referenceCoordinates=[0, 0, 0]))
    m_gc = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=n_gc, coordinate=0))
    for coord in (0, 1, 3):          # x, y and the slope's y component r'_y: the clamp
        mk = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=coord))
        mbs.AddObject(eii.CoordinateConstraint(markerNumbers=[m_gc, mk]))
    for s, p in loads:
        k = int(np.argmin(np.abs(pts - s)))
        mk = mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=nodes[k]))
        mbs.AddLoad(eii.LoadForceVector(markerNumber=mk, loadVector=[0.0, p, 0.0]))
    mbs.Assemble()
    st = exu.SimulationSettings()
    st.staticSolver.numberOfLoadSteps = int(load_steps)
    st.staticSolver.verboseMode = 0
    # Newton stops when the residual (N) drops by 1e-10 or below an absolute floor: internal forces carry
    # round-off ~ EA eps, so the floor is 100 EA eps (a displacement error ~ 100 EA eps L^3 / EI = 1e8 eps L
    # ~ 2e-8 L, far below any deflection compared here), or 1e-12 of the load if that is larger.
    st.staticSolver.newton.relativeTolerance = 1e-10
    st.staticSolver.newton.absoluteTolerance = max(100.0 * EA * np.finfo(float).eps,
                                                   1e-12 * sum(abs(p) for _, p in loads))
    st.solution.file.write = False
    st.linearSolver.solverType = exu.LinearSolverType.EXUdense
    try:
        ok = bool(mbs.SolveStatic(st))
    except exu.SolverError:
        ok = False
    if not ok:
        alpha = sum(abs(p) for _, p in loads) * L ** 2 / EI
        raise RuntimeError(f"exudyn_cantilever: the static solve did not converge (P L^2/EI = {alpha:.3g}, "
                           f"{load_steps} load steps, {len(pts) - 1} elements); try more load_steps")
    P = np.array([mbs.GetNodeOutput(n, exu.OutputVariableType.Position) for n in nodes])
    return BeamSolution(pts, P[:, 0], P[:, 1])


# ------------------------------------------------------------------------------------------------
# (c) the RR plate strip and (d) where linear theory stops
# ------------------------------------------------------------------------------------------------

def linear_error(alpha: float, stations=(1.0,), fractions=(1.0,)) -> float:
    """delta_linear / delta_exact - 1 of the free end at load parameter alpha = P L^2 / EI (P the total load),
    loads at ``stations`` (fractions of L from the clamp) carrying ``fractions`` of P."""
    loads = [(s, a * alpha) for s, a in zip(stations, fractions)]
    lin = linear_cantilever_deflection(1.0, 1.0, loads)
    return lin / elastica_cantilever(1.0, 1.0, loads).tip_deflection_m - 1.0


@dataclass(frozen=True)
class WingStrip:
    """The model's wing as a cantilever strip, for one clamp reading and side.

    length_m        clamp to free edge (l root, c paper); width_m the clamp's length (c root, l paper)
    stations        load stations as fractions of the length from the clamp; fractions: share of the load
    EI_N_m2         bending stiffness of the RR plate strip under these loads: the Euler-Bernoulli EI with the
                    same linear free-edge deflection (width-averaged) as :mod:`kite_exudyn.plate`'s solve
    EI_plane_strain_N_m2   D * width (anticlastic curvature suppressed; the issue's EI = D c = 55 N m^2)
    EI_plane_stress_N_m2   E h^3 width / 12 (anticlastic curvature free)
    rr_deflection_m_per_N  the RR plate's linear free-edge deflection per newton of the wing's load
    rr_station_deflection_m_per_N  the same at the load stations (width-averaged), for shape checks
    """

    clamp: str
    side: str
    length_m: float
    width_m: float
    stations: tuple[float, ...]
    fractions: tuple[float, ...]
    EI_N_m2: float
    EI_plane_strain_N_m2: float
    EI_plane_stress_N_m2: float
    rr_deflection_m_per_N: float
    rr_station_deflection_m_per_N: tuple[float, ...]

    def loads(self, total_N: float) -> list[tuple[float, float]]:
        """Point loads [(s_m, P_N)] of the strip carrying ``total_N``."""
        return [(s * self.length_m, f * total_N) for s, f in zip(self.stations, self.fractions)]

    def load_parameter(self, total_N: float) -> float:
        """P L^2 / EI of the strip carrying ``total_N`` (dimensionless)."""
        return total_N * self.length_m ** 2 / self.EI_N_m2

    def to_json(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


def _line_load_strip(pm, stations_x_m, fractions):
    """RR plate (K_e, basis) under unit total load split in line loads x = const, uniform over 0 <= y <= b:
    generalized force f = sum_k F_k int_0^b phi(x_k, y) dy / b (Gauss-Legendre with m + 1 points: exact, the
    basis has degree m - 1 in y); returns the width-averaged deflections at the free edge and the stations."""
    b = pm.basis
    g, wg = np.polynomial.legendre.leggauss(b.m + 1)
    y = 0.5 * (g + 1.0) * b.length_y_m
    wy = 0.5 * wg                                     # weights of the average over y (sum 1)

    def mean_table(x):
        return wy @ b.values(np.full(len(y), x), y)

    f = sum(frac * mean_table(x) for x, frac in zip(stations_x_m, fractions))
    q = np.linalg.solve(pm.K_e, f)
    edge = float(mean_table(b.length_x_m) @ q)
    at_stations = tuple(float(mean_table(x) @ q) for x in stations_x_m)
    return edge, at_stations


def wing_strip(model, side: str = "right", clamp: str | None = None) -> WingStrip:
    """wing_strip(model, side="right", clamp=None) -> WingStrip of the model's wing (clamp: model.wing.clamp).

    Load stations from :func:`kite_exudyn.plate.wing_layout`'s quarter-chord points, measured from the clamp
    (the plate's x): root clamp three stations l/6, l/2, 5l/6 with a third each; paper clamp one line at
    0.75 c (right) / 0.25 c (left) carrying all of it.
    """
    w = model.wing
    clamp = w.clamp if clamp is None else clamp
    wing = model.replace(wing__clamp=clamp).wing if clamp != w.clamp else w
    lay = wing_layout(model, side, clamp)
    pm = wing_matrices(wing)
    a, b = lay.extents_m
    x_qc = lay.quarter_chord_xy[:, 0] / a           # distance of each load point from the clamp, / a
    _, idx = np.unique(np.round(x_qc, 9), return_inverse=True)     # points on one line x = const share it
    fractions = np.bincount(idx) / len(idx)
    stations = tuple(float(x_qc[idx == k].mean()) for k in range(len(fractions)))
    edge, at = _line_load_strip(pm, [s * a for s in stations], fractions)
    unit = linear_cantilever_deflection(a, 1.0, [(s * a, fr) for s, fr in zip(stations, fractions)])
    E, h, nu = w.youngs_modulus_Pa, w.thickness_m, w.poisson_ratio
    return WingStrip(clamp, side, float(a), float(b), stations, tuple(float(f) for f in fractions),
                     float(unit / edge), float(pm.D_N_m * b), float(E * h ** 3 * b / 12.0), float(edge), at)


def linear_limit_load_N(model, side: str = "right", clamp: str | None = None, tolerance: float = 0.10) -> float:
    """linear_limit_load_N(model, side="right", clamp=None, tolerance=0.10) -> N

    The wing load (total on one wing, perpendicular to the undeformed plate) at which the linear RR strip's
    free-edge deflection exceeds the exact elastica's by ``tolerance``: alpha_p = P L^2 / EI solves
    :func:`linear_error` = tolerance (brentq), P = alpha_p EI / L^2 with the strip's EI (:func:`wing_strip`).
    """
    strip = wing_strip(model, side, clamp)
    f = lambda al: linear_error(al, strip.stations, strip.fractions) - tolerance
    alpha = scipy.optimize.brentq(f, 1e-3, 200.0, xtol=1e-10, rtol=1e-10)
    return float(alpha * strip.EI_N_m2 / strip.length_m ** 2)


@dataclass
class StripSweep:
    """Free-edge deflection of a wing strip over a load sweep: linear RR, exact elastica, Exudyn beam (m)."""

    strip: WingStrip
    load_N: np.ndarray
    load_parameter: np.ndarray
    linear_m: np.ndarray
    elastica_m: np.ndarray
    exudyn_m: np.ndarray | None = None
    linear_limit_load_N: float = float("nan")
    extra: dict = field(default_factory=dict)

    @property
    def linear_error(self) -> np.ndarray:
        """linear / elastica - 1 at each load."""
        return self.linear_m / self.elastica_m - 1.0

    def to_json(self) -> dict:
        out = {"strip": self.strip.to_json(), "load_N": self.load_N.tolist(),
               "load_parameter": self.load_parameter.tolist(), "linear_m": self.linear_m.tolist(),
               "elastica_m": self.elastica_m.tolist(), "linear_error": self.linear_error.tolist(),
               "linear_limit_load_N": self.linear_limit_load_N}
        if self.exudyn_m is not None:
            out["exudyn_m"] = self.exudyn_m.tolist()
        return out


def strip_sweep(model, loads_N, side: str = "right", clamp: str | None = None, *, exudyn: bool = False,
                elements: int = 24) -> StripSweep:
    """strip_sweep(model, loads_N, side="right", clamp=None, exudyn=False) -> StripSweep

    For each wing load: the RR strip's linear free-edge deflection, the exact elastica's (same EI, same loads)
    and, with ``exudyn=True``, the ANCF beam's. Example: ``strip_sweep(load_model(), [10, 100, 250])``.
    """
    strip = wing_strip(model, side, clamp)
    P = np.asarray(loads_N, float)
    lin = strip.rr_deflection_m_per_N * P
    el = np.array([elastica_cantilever(strip.length_m, strip.EI_N_m2, strip.loads(p)).tip_deflection_m for p in P])
    ex = None
    if exudyn:
        ex = np.array([exudyn_cantilever(strip.length_m, strip.EI_N_m2, strip.loads(p), elements=elements,
                                         load_steps=max(1, int(np.ceil(strip.load_parameter(p))) * 2)).tip_deflection_m
                       for p in P])
    return StripSweep(strip, P, P * strip.length_m ** 2 / strip.EI_N_m2, lin, el, ex,
                      linear_limit_load_N(model, side, clamp))
