"""Unsteady strip aerodynamics: Theodorsen lift via R. T. Jones' approximation, drag, sideslip (SPEC §5, §9).

Entry points: :class:`AeroSurfaces` (``AeroSurfaces.from_model(model, names=None)``, then
``surfaces.evaluate(v_qc, v_mc, e_s, e_c, x, rho, omega_f) -> AeroResult``), :func:`point_load` (one point, the law),
:class:`AeroResult`,
:data:`LOAD_POINT_NAMES`, :func:`jones_dimensional` (the dimensional state space),
:func:`theodorsen_exact` (the exact Theodorsen function, for checks), :func:`jones_frequency_response`,
:func:`wagner_jones`, :func:`quasi_steady_lift_coefficient`, :func:`effective_alpha`; the optional static
stall: :func:`stall_law` (Kirchhoff / Beddoes-Leishman, blended into the flat plate), :func:`separation_point_law`,
:func:`static_stall_coefficients`, :func:`stall_parameters`.

No Exudyn. All vectors in global (F_a) components. The law of one load point is
:func:`point_load`, a compiled function of plain floats (:mod:`kite_exudyn.compiled`) that the flight-load
kernel (:mod:`kite_exudyn.flight.loads`) and :meth:`AeroSurfaces.evaluate` both call: written once.

Jones' approximation (SPEC §5) in the non-dimensional time s̄ (semichords travelled, d/ds̄ with
s = U t / b, b = c/2 the semichord):

    dx/ds = A x + B alpha_qc,   C_circ = Cj x + D alpha_qc
    A = [[-0.3455, -0.01365], [1, 0]], B = [1, 0]^T, Cj = [0.1081, 0.006825], D = 0.5

Dimensional form (derived, proven in tests/test_aero.py): ds = (U/b) dt, so

    dx/dt = (U/b) (A x + B alpha_qc),   C_circ = Cj x + D alpha_qc.

Its transfer function is C(i k) with the reduced frequency k = omega b / U, i.e. the Theodorsen
function, independent of U; its step response is Wagner's function of s = U t / b.

Lift coefficient (SPEC §5, §9):  C_L = C2 C_circ + C1 (d alpha_mc/dt) b / U.
C1 (0.1 in the paper, no units) multiplies the non-dimensional pitch rate alpha_dot b / U, which
makes the added-mass term dimensionless like C2 alpha (the classical apparent-mass term of
Theodorsen's theory is pi alpha_dot b / U, the same form). d alpha_mc/dt comes from a first-order
filter state alpha_f:  d alpha_f/dt = omega_f (alpha_mc - alpha_f), and d alpha_mc/dt ≈
omega_f (alpha_mc - alpha_f).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple, Sequence

import numpy as np

from .compiled import jit
from .sections import STALL_MODELS

__all__ = [
    "LOAD_POINT_NAMES", "JONES_A", "JONES_B", "JONES_C", "JONES_D", "U_MIN_M_S",
    "AeroSurfaces", "AeroResult", "effective_alpha", "effective_alpha_law", "point_load", "points_load", "jones_dimensional", "jones_frequency_response",
    "theodorsen_exact", "wagner_jones", "quasi_steady_lift_coefficient",
    "STALL_MODELS", "STALL_OFF", "SEPARATION_F_BREAK", "SEPARATION_F_MIN", "separation_point_law", "stall_law",
    "static_stall_coefficients", "stall_parameters",
]

#: The 10 aerodynamic load points (SPEC §5), in state order.
LOAD_POINT_NAMES: tuple[str, ...] = (
    "wing_r1", "wing_r2", "wing_r3",     # right wing, inboard -> outboard
    "wing_l1", "wing_l2", "wing_l3",     # left wing, inboard -> outboard
    "htail_r", "htail_l", "fin", "fuselage",
)

JONES_A = np.array([[-0.3455, -0.01365], [1.0, 0.0]])
JONES_B = np.array([1.0, 0.0])
JONES_C = np.array([0.1081, 0.006825])
JONES_D = 0.5
# the same constants as plain floats, for the compiled laws
JONES_A00, JONES_A01 = float(JONES_A[0, 0]), float(JONES_A[0, 1])
JONES_C0, JONES_C1 = float(JONES_C[0]), float(JONES_C[1])

#: Floor of the airspeed used in the time scalings b/U and U/b (m/s): keeps them finite at rest.
U_MIN_M_S = 0.1


def jones_dimensional(U_m_s: float, b_m: float):
    """jones_dimensional(U_m_s, b_m) -> (A, B, C, D): Jones' state space in physical time t (s).

    ``A = (U/b) A_jones`` (1/s), ``B = (U/b) B_jones`` (1/s per rad), ``C = C_jones``, ``D = 0.5``.
    """
    w = U_m_s / b_m
    return w * JONES_A, w * JONES_B.reshape(2, 1), JONES_C.reshape(1, 2), np.array([[JONES_D]])


def jones_frequency_response(k):
    """C_jones(i k) = Cj (i k - A)^-1 B + D, the Jones approximation at reduced frequency k."""
    s = 1j * np.asarray(k, dtype=float)
    return (0.5 * s ** 2 + 0.2808 * s + 0.01365) / (s ** 2 + 0.3455 * s + 0.01365)


def theodorsen_exact(k):
    """Exact Theodorsen function C(k) = H1^(2)(k) / (H1^(2)(k) + i H0^(2)(k)) (scipy Hankel functions)."""
    from scipy.special import hankel2
    k = np.asarray(k, dtype=float)
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def wagner_jones(s):
    """Jones' exponential approximation of Wagner's function, phi(s) = 1 - 0.165 e^-0.0455s - 0.335 e^-0.3s."""
    s = np.asarray(s, dtype=float)
    return 1.0 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


def quasi_steady_lift_coefficient(alpha_rad, C2):
    """Quasi-steady lift coefficient C_L = C2 alpha (the Jones system at steady state, no rate)."""
    return C2 * np.asarray(alpha_rad, dtype=float)


@jit
def effective_alpha_law(alpha_rad):
    """effective_alpha_law(alpha) -> arcsin(sin 2 alpha) / 2 for one angle (rad); see :func:`effective_alpha`."""
    return 0.5 * math.asin(math.sin(2.0 * alpha_rad))


def effective_alpha(alpha_rad):
    """Angle fed to the linear lift law: alpha_e = arcsin(sin 2 alpha) / 2 (rad), elementwise.

    Equal to alpha for |alpha| <= 45 deg (the paper's linear law unmodified in the flight range);
    beyond, a continuous triangle wave of period pi: alpha_e = ±pi/2 - alpha up to ±135 deg, then
    alpha ∓ pi (reverse flow seen from the trailing edge). This is the symmetry of a thin plate
    (C_L(alpha + pi) = C_L(alpha); zero lift broadside at ±90 deg and at 180 deg) with the flat
    plate's maximum at 45 deg, keeps C_L bounded by C2 pi/4 and continuous everywhere.
    """
    a = np.asarray(alpha_rad, dtype=float)
    out = np.array([effective_alpha_law(float(v)) for v in a.ravel()]).reshape(a.shape)
    return out if out.ndim else float(out)


# STALL_MODELS (kite_exudyn.sections): the stall models of ``aerodynamics.stall``; the index is the compiled law's mode
#: The stall parameters of the compiled law when stall is off: (mode 0, then unused).
STALL_OFF = (0.0, 0.0, 1.0, 1.0, 0.0, 1.0)
#: The separation point at the break angle and fully separated (Leishman & Beddoes 1989's exponential fit).
SEPARATION_F_BREAK, SEPARATION_F_MIN = 0.7, 0.04


def stall_parameters(aerodynamics) -> tuple:
    """(mode, alpha_1, S_1, S_2, alpha_blend_start, alpha_blend_end) of the compiled law (rad) from a
    :class:`kite_exudyn.params.Aerodynamics`; mode 0 (``"none"``) is the paper's linear law."""
    a = aerodynamics
    if a.stall == "none":
        return STALL_OFF
    return (float(STALL_MODELS.index(a.stall)), float(a.stall_break_alpha_rad), float(a.stall_attached_width_rad),
            float(a.stall_separated_width_rad), float(a.stall_flat_plate_start_rad), float(a.stall_flat_plate_end_rad))


@jit
def separation_point_law(alpha_abs, alpha_1, s_1, s_2):
    """separation_point_law(|alpha|, alpha_1, S_1, S_2) -> f: the trailing-edge separation point (x/c, 1 attached).

    The Beddoes-Leishman exponential fit (Leishman & Beddoes 1989; Hansen, Gaunaa & Madsen, Risoe-R-1354, 2004):

        f = 1 - 0.3 e^((|a| - a_1)/S_1) (1 - e^(-|a|/S_1)) / (1 - e^(-a_1/S_1))   for |a| <= a_1
        f = 0.04 + 0.66 e^((a_1 - |a|)/S_2)                                    for |a| >  a_1

    The factor (1 - e^(-|a|/S_1)) / (1 - e^(-a_1/S_1)) (1 at the break angle, > 0.99 for |a| > 5 S_1) makes
    f(0) = 1 exactly, so the stall curve's slope at zero is the linear law's C_La. f is continuous at a_1
    (0.7 on both sides) and non-increasing in |a|, to 0.04 fully separated.
    """
    if alpha_abs <= alpha_1:
        g = math.exp((alpha_abs - alpha_1) / s_1) * (-math.expm1(-alpha_abs / s_1)) / (-math.expm1(-alpha_1 / s_1))
        return 1.0 - (1.0 - SEPARATION_F_BREAK) * g
    return SEPARATION_F_MIN + (SEPARATION_F_BREAK - SEPARATION_F_MIN) * math.exp((alpha_1 - alpha_abs) / s_2)


@jit
def stall_law(alpha, C_circ, C_added, C2, drag_a, drag_b, stall):
    """stall_law(alpha, C_circ, C_added, C2, a, b, stall) -> (C_L, C_D): the Kirchhoff static stall polar.

    ``alpha`` the geometric angle at the quarter chord (rad, (-pi, pi]); ``C_circ`` the Jones output
    Cj x + D alpha_e (the Theodorsen-lagged circulatory angle, rad; alpha itself in steady flow);
    ``C_added`` the added-mass term C1 (d alpha_mc/dt) b / U; ``stall`` = :func:`stall_parameters`.

        f   = separation_point_law(|alpha|),  K = ((1 + sqrt f) / 2)^2   (Kirchhoff; quasi-steady in alpha)
        C_L,att = C2 C_circ K + C_added,   C_D,att = a + b C_L,att^2   (the paper's polar on the stalled lift)
        w   = smoothstep of |alpha| from alpha_blend_start (0) to alpha_blend_end (1), 1 beyond
        C_L = (1 - w) C_L,att + w 2 sin(alpha) cos(alpha),   C_D = (1 - w) C_D,att + w (a + 2 sin^2 alpha)

    The Theodorsen lag stays on the attached part: the Kirchhoff factor K(f(alpha)) scales the lagged
    circulatory lift C2 C_circ (the separation point follows the geometric angle at once: static stall, no
    boundary-layer lag), and the flat plate is quasi-steady. Steady flow: C_L,att = C2 alpha K(f(alpha)), the
    static Kirchhoff curve. The blend ends by 45 deg, where the folded effective angle that drives the Jones
    states stops being alpha itself, so beyond it only the plate acts. Reverse flow (|alpha| > 90 deg) is
    separated too, flat plate only: there the sharp trailing edge leads, and no attached flow is modelled (the
    linear law's reverse-flow lift, :func:`effective_alpha`, is not kept). C_L and C_D are continuous in alpha,
    with a continuous slope at the blend's end (smoothstep), pi-periodic where the plate acts alone.
    """
    s = abs(alpha)
    r = 0.5 * (1.0 + math.sqrt(separation_point_law(s, stall[1], stall[2], stall[3])))
    C_att = C2 * C_circ * r * r + C_added
    D_att = drag_a + drag_b * C_att * C_att
    if s <= stall[4]:
        return C_att, D_att
    x = (s - stall[4]) / (stall[5] - stall[4])
    w = 1.0 if x >= 1.0 else x * x * (3.0 - 2.0 * x)
    sa = math.sin(alpha)
    ca = math.cos(alpha)
    return (1.0 - w) * C_att + w * 2.0 * sa * ca, (1.0 - w) * D_att + w * (drag_a + 2.0 * sa * sa)


def static_stall_coefficients(alpha_rad, C2, drag_a, drag_b, stall):
    """(C_L, C_D) arrays of the steady stall polar (C_circ = the effective angle, no rate) at angles ``alpha_rad``."""
    a = np.asarray(alpha_rad, dtype=float)
    out = np.array([stall_law(float(v), effective_alpha_law(float(v)), 0.0, float(C2), float(drag_a),
                              float(drag_b), tuple(float(p) for p in stall)) for v in a.ravel()]).reshape(a.shape + (2,))
    return out[..., 0], out[..., 1]


@jit
def point_load(vq, vm, es, ec, x, area, C2, bC1, drag_a, drag_b, side, inv_b, half_rho, omega_f, u_min, stall):
    """point_load(vq, vm, es, ec, x, S, C2, b C1, a, b, side, 1/b, rho/2, omega_f, u_min, stall) -> 16-tuple

    The strip law of one load point (paper §III-B, Appendix; SPEC §5), written once: ``vq``/``vm`` the
    quarter-/mid-chord velocity relative to the air, ``es``/``ec`` the unit span and chord axes (3-tuples,
    any frame), ``x`` = (x1, x2, alpha_f) the Jones and filter states; ``side`` = side area x sideslip
    coefficient (0 except the fuselage); ``stall`` = :func:`stall_parameters` (mode 0: the paper's linear polar,
    else :func:`stall_law`). Returns (force 3, state rates 3, alpha_qc, C_L, lift 3, drag 3,
    C_D, airspeed); equations in :meth:`AeroSurfaces.evaluate`.
    """
    n0 = es[1] * ec[2] - es[2] * ec[1]
    n1 = es[2] * ec[0] - es[0] * ec[2]
    n2 = es[0] * ec[1] - es[1] * ec[0]
    uc = ec[0] * vq[0] + ec[1] * vq[1] + ec[2] * vq[2]
    un = n0 * vq[0] + n1 * vq[1] + n2 * vq[2]
    mc = ec[0] * vm[0] + ec[1] * vm[1] + ec[2] * vm[2]
    mn = n0 * vm[0] + n1 * vm[1] + n2 * vm[2]
    alpha = math.atan2(-un, uc)
    aq = effective_alpha_law(alpha)
    am = effective_alpha_law(math.atan2(-mn, mc))
    speed = math.sqrt(vq[0] * vq[0] + vq[1] * vq[1] + vq[2] * vq[2])
    U = speed if speed > u_min else u_min
    alpha_rate = omega_f * (am - x[2])
    if stall[0] == 0.0:
        C_L = C2 * (x[0] * JONES_C0 + x[1] * JONES_C1 + JONES_D * aq) + bC1 * alpha_rate / U
        C_D = drag_a + drag_b * C_L * C_L
    else:
        C_L, C_D = stall_law(alpha, x[0] * JONES_C0 + x[1] * JONES_C1 + JONES_D * aq, bC1 * alpha_rate / U, C2,
                             drag_a, drag_b, stall)
    qd = half_rho * area * speed
    k = qd * C_L
    l0 = (uc * n0 - un * ec[0]) * k
    l1 = (uc * n1 - un * ec[1]) * k
    l2 = (uc * n2 - un * ec[2]) * k
    kd = -qd * C_D
    d0, d1, d2 = vq[0] * kd, vq[1] * kd, vq[2] * kd
    if side != 0.0:
        us = es[0] * vq[0] + es[1] * vq[1] + es[2] * vq[2]
        ks = half_rho * side * abs(us) * us
        d0 -= ks * es[0]
        d1 -= ks * es[1]
        d2 -= ks * es[2]
    rs = U * inv_b
    return (l0 + d0, l1 + d1, l2 + d2, rs * (x[0] * JONES_A00 + x[1] * JONES_A01 + aq), rs * x[0], alpha_rate,
            alpha, C_L, l0, l1, l2, d0, d1, d2, C_D, speed)


@jit
def points_load(VQ, VM, ES, EC, X, consts, half_rho, omega_f, u_min, out, stall):
    """:func:`point_load` for N points: rows of (N, 3) arrays and ``consts`` (N, 7) of
    :meth:`AeroSurfaces.kernel_constants`; writes the 16 results of each point into ``out`` (N, 16)."""
    for n in range(VQ.shape[0]):
        r = point_load((VQ[n, 0], VQ[n, 1], VQ[n, 2]), (VM[n, 0], VM[n, 1], VM[n, 2]),
                       (ES[n, 0], ES[n, 1], ES[n, 2]), (EC[n, 0], EC[n, 1], EC[n, 2]), (X[n, 0], X[n, 1], X[n, 2]),
                       consts[n, 0], consts[n, 1], consts[n, 2], consts[n, 3], consts[n, 4], consts[n, 5],
                       consts[n, 6], half_rho, omega_f, u_min, stall)
        for k in range(16):
            out[n, k] = r[k]


class AeroResult(NamedTuple):
    """Result of :meth:`AeroSurfaces.evaluate`, arrays over the N points (global F_a components)."""

    force_N: np.ndarray        #: (N,3) total aerodynamic force = lift + drag (+ sideslip drag)
    state_rate: np.ndarray     #: (N,3) d/dt of the states [x1, x2, alpha_f] (1/s, 1/s, rad/s)
    alpha_qc_rad: np.ndarray   #: (N,) geometric angle of attack at quarter chord, in (-pi, pi]
    C_L: np.ndarray            #: (N,) lift coefficient
    lift_N: np.ndarray         #: (N,3) lift force
    drag_N: np.ndarray         #: (N,3) drag force including the fuselage's sideslip drag
    C_D: np.ndarray            #: (N,) drag coefficient a + b C_L^2
    airspeed_m_s: np.ndarray   #: (N,) |v_qc|


@dataclass(frozen=True)
class AeroSurfaces:
    """Per-point aerodynamic constants and the vectorised strip law (SPEC §5).

    Arrays (N,): ``area_m2`` S, ``semichord_m`` b, ``C1`` added-mass coefficient (on alpha_dot b/U),
    ``C2`` lift slope (1/rad), ``drag_a``, ``drag_b``, ``side_area_m2`` (fuselage length x diameter,
    0 elsewhere), ``side_drag_coefficient``. ``names`` the load-point names.
    """

    names: tuple[str, ...]
    area_m2: np.ndarray
    semichord_m: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    drag_a: np.ndarray
    drag_b: np.ndarray
    side_area_m2: np.ndarray
    side_drag_coefficient: np.ndarray
    u_min_m_s: float = U_MIN_M_S
    #: the stall law's parameters (:func:`stall_parameters`; default the paper's linear polar)
    stall: tuple = STALL_OFF

    def __post_init__(self):
        n = len(self.names)
        for f in ("area_m2", "semichord_m", "C1", "C2", "drag_a", "drag_b", "side_area_m2",
                  "side_drag_coefficient"):
            arr = np.asarray(getattr(self, f), dtype=float).reshape(-1)
            if arr.shape != (n,):
                raise ValueError(f"AeroSurfaces.{f}: expected {n} values, got shape {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, f, arr)
        object.__setattr__(self, "stall", tuple(float(p) for p in self.stall))
        if len(self.stall) != 6:
            raise ValueError(f"AeroSurfaces.stall: expected 6 parameters (stall_parameters), got {self.stall!r}")
        if not self.u_min_m_s > 0:
            raise ValueError(f"AeroSurfaces.u_min_m_s: expected a value > 0, got {self.u_min_m_s!r}")

    @property
    def n_points(self) -> int:
        return len(self.names)

    @classmethod
    def from_model(cls, model, names: Sequence[str] | None = None, *, u_min_m_s: float = U_MIN_M_S):
        """AeroSurfaces.from_model(model, names=None) -> AeroSurfaces

        Constants of the load points ``names`` (default: all of :data:`LOAD_POINT_NAMES`, in that
        order) from a :class:`kite_exudyn.params.Model`. Wing points: S = wing area / 3,
        b = wing chord / 2. Stabilisers: their area and chord. Fuselage: reference area,
        b = length / 2, side area = length x 2 radius, sideslip coefficient.
        ``u_min_m_s`` (default 0.1 m/s) is the airspeed floor of the b/U, U/b scalings.
        """
        names = tuple(LOAD_POINT_NAMES if names is None else names)
        rows = []
        w, h, v, f = model.wing, model.horizontal_stabiliser, model.vertical_stabiliser, model.fuselage
        for name in names:
            if name.startswith("wing_") and name in LOAD_POINT_NAMES:
                rows.append((w.area_m2 / 3.0, w.chord_m / 2, w.added_mass_coefficient,
                             w.lift_slope_per_rad, w.drag_a, w.drag_b, 0.0, 0.0))
            elif name in ("htail_r", "htail_l"):
                rows.append((h.area_m2, h.chord_m / 2, h.added_mass_coefficient, h.lift_slope_per_rad,
                             h.drag_a, h.drag_b, 0.0, 0.0))
            elif name == "fin":
                rows.append((v.area_m2, v.chord_m / 2, v.added_mass_coefficient, v.lift_slope_per_rad,
                             v.drag_a, v.drag_b, 0.0, 0.0))
            elif name == "fuselage":
                rows.append((f.reference_area_m2, f.length_m / 2, f.added_mass_coefficient,
                             f.lift_slope_per_rad, f.drag_a, f.drag_b, f.length_m * 2 * f.radius_m,
                             f.sideslip_drag_coefficient))
            else:
                raise ValueError(f"unknown load point {name!r} (expected one of {', '.join(LOAD_POINT_NAMES)})")
        cols = np.array(rows, dtype=float).reshape(len(names), 8).T
        return cls(names, *cols, u_min_m_s=u_min_m_s, stall=stall_parameters(model.aerodynamics))

    def initial_state(self, alpha_rad=0.0) -> np.ndarray:
        """(N,3) steady state of the Jones states and filter at a constant angle alpha (rad)."""
        a = effective_alpha(np.broadcast_to(np.asarray(alpha_rad, dtype=float), (self.n_points,)))
        x = np.zeros((self.n_points, 3))
        x[:, 1] = a / 0.01365          # A x + B a = 0  ->  x1 = 0, x2 = a / 0.01365
        x[:, 2] = a
        return x

    def kernel_constants(self) -> np.ndarray:
        """(N, 7) per-point constants of :func:`point_load`: S, C2, b C1, a, b, side area x C_side, 1/b."""
        return np.column_stack([self.area_m2, self.C2, self.semichord_m * self.C1, self.drag_a, self.drag_b,
                                self.side_area_m2 * self.side_drag_coefficient, 1.0 / self.semichord_m])

    def evaluate(self, v_qc, v_mc, e_s, e_c, x, rho, omega_f) -> AeroResult:
        """evaluate(v_qc, v_mc, e_s, e_c, x, rho, omega_f) -> AeroResult

        v_qc, v_mc : (N,3) velocity of the quarter-chord / mid-chord point relative to the air (m/s)
        e_s        : (N,3) unit span axis (right-pointing ~f1 for wings, tail, fuselage; ~f3 for the fin)
        e_c        : (N,3) unit chord axis toward the leading edge (~f2); (e_s, e_c) orthonormal
        x          : (N,3) states [x1, x2, alpha_f] (Jones states, filtered alpha_mc in rad)
        rho        : air density (kg/m^3);  omega_f : alpha-rate filter bandwidth (rad/s)

        With n = e_s x e_c: alpha = atan2(-v.n, v.e_c) in (-pi, pi] (positive with the air from
        below; equals the pitch of a kite at rest, nose into the wind). The lift law is fed
        alpha_e = :func:`effective_alpha` (alpha itself for |alpha| <= 45 deg; a pi-periodic,
        continuous, flat-plate-consistent triangle wave beyond, so reverse flow and broadside flow
        give finite, bounded lift). U = max(|v_qc|, u_min) in the time scalings U/b and b/U, so
        the rates stay finite at rest; the forces carry |v| v and vanish as the airspeed -> 0.

            dx12/dt = (U/b)(A x12 + B alpha_e,qc), dalpha_f/dt = omega_f (alpha_e,mc - alpha_f)
            C_L = C2 (Cj x12 + D alpha_e,qc) + C1 (dalpha_f/dt) b / U,  C_D = a + b C_L^2
            f_L = 1/2 rho S C_L |v| (e_s x v),  f_D = -1/2 rho S C_D |v| v  (v = v_qc)
            fuselage: + sideslip drag -1/2 rho S_side C_side |v_s| v_s, v_s = (v.e_s) e_s

        With ``stall`` on (``aerodynamics.stall = "kirchhoff"``) C_L and C_D come from :func:`stall_law` instead
        (the same lagged C_circ = Cj x12 + D alpha_e,qc and rate term; the state rates are unchanged).

        The lift direction e_s x v = (v.e_c) n - (v.n) e_c holds for an orthonormal (e_s, e_c) (as the
        assembly's body-frame columns are). Each point is evaluated by :func:`point_load`, the one
        implementation of the law (the flight-load kernel calls it too).
        """
        arrays = [np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), (self.n_points, 3)))
                  for a in (v_qc, v_mc, e_s, e_c, x)]
        out = np.empty((self.n_points, 16))
        points_load(*arrays, self.kernel_constants(), 0.5 * float(rho), float(omega_f), float(self.u_min_m_s), out,
                    self.stall)
        return AeroResult(out[:, 0:3], out[:, 3:6], out[:, 6], out[:, 7], out[:, 8:11], out[:, 11:14], out[:, 14],
                          out[:, 15])
