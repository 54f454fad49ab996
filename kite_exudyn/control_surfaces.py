"""Control surfaces: thin-aerofoil flap effectiveness (Glauert), the flap's lift and drag at a load point, the
servo (first-order lag, travel and rate limits).

Entry points: :func:`glauert_flap_effectiveness`, :func:`flap_law` (compiled, one load point), :class:`SurfaceSet`
(``SurfaceSet.from_model(model)``: per-surface constants, limits and :meth:`SurfaceSet.servo_step`),
:data:`SURFACE_POINTS`.

No Exudyn. The five surfaces (:data:`kite_exudyn.params.SURFACE_NAMES`): an elevator on each horizontal-stabiliser
half, an aileron on the outer load strip of each wing and a rudder on the fin; each sits on one of the ten load
points of :mod:`kite_exudyn.aero` (:data:`SURFACE_POINTS`) and spans that strip.

Flap law (thin-aerofoil theory; Glauert 1927, Abbott & von Doenhoff §8.2): a plain flap of chord ratio E = c_f / c
deflected by delta (trailing edge down positive) adds to the section lift

    dC_L = C_La tau(E) delta,   tau(E) = 1 - (theta_f - sin theta_f) / pi,   cos theta_f = 2 E - 1

(theta_f the Glauert angle of the hinge, x_h = c (1 - E) = c (1 - cos theta_f) / 2), with the strip's own lift slope
C_La (C2) in place of thin-aerofoil 2 pi. The increment is quasi-steady: the servo's lag (20 ms) is longer than
the strip's convective time b / U (5-10 ms in flight), so the flap's own Wagner lag is left out; the drag follows
the strip's polar with the total lift, C_D = a + b (C_L + dC_L)^2 (:func:`flap_law`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .compiled import jit
from .params import SURFACE_NAMES

__all__ = ["SURFACE_POINTS", "SurfaceSet", "flap_law", "glauert_flap_effectiveness", "servo_law", "servo_laws"]

#: the load point (index into :data:`kite_exudyn.aero.LOAD_POINT_NAMES`) of each surface of SURFACE_NAMES:
#: htail_r, htail_l, wing_r3, wing_l3, fin
SURFACE_POINTS = (6, 7, 2, 5, 8)


def glauert_flap_effectiveness(E):
    """tau(E) = 1 - (theta_f - sin theta_f) / pi with cos theta_f = 2 E - 1 (module docstring); E in [0, 1]."""
    E = np.asarray(E, dtype=float)
    th = np.arccos(2.0 * E - 1.0)
    out = 1.0 - (th - np.sin(th)) / math.pi
    return float(out) if out.ndim == 0 else out


@jit
def flap_law(vq, es, ec, C_L, dC_L, area, drag_b, half_rho):
    """flap_law(v_qc, e_s, e_c, C_L, dC_L, S, b, rho/2) -> 10-tuple: the flap's additions at one load point.

    ``v_qc`` the quarter-chord velocity relative to the air, ``e_s``/``e_c`` span and chord axes (3-tuples, as
    :func:`kite_exudyn.aero.point_load`), ``C_L`` the strip's lift coefficient without the flap, ``dC_L`` =
    C_La tau delta. Returns (lift 3, drag 3, dC_D, dF/d(dC_L) 3): the added lift 1/2 rho S dC_L |v| (e_s x v), the
    added drag -1/2 rho S b ((C_L + dC_L)^2 - C_L^2) |v| v, and the force's derivative in dC_L at this dC_L (for
    the control-effectiveness matrix).
    """
    n0 = es[1] * ec[2] - es[2] * ec[1]
    n1 = es[2] * ec[0] - es[0] * ec[2]
    n2 = es[0] * ec[1] - es[1] * ec[0]
    uc = ec[0] * vq[0] + ec[1] * vq[1] + ec[2] * vq[2]
    un = n0 * vq[0] + n1 * vq[1] + n2 * vq[2]
    speed = math.sqrt(vq[0] * vq[0] + vq[1] * vq[1] + vq[2] * vq[2])
    qd = half_rho * area * speed
    L0, L1, L2 = (uc * n0 - un * ec[0]) * qd, (uc * n1 - un * ec[1]) * qd, (uc * n2 - un * ec[2]) * qd
    dC_D = drag_b * dC_L * (2.0 * C_L + dC_L)
    kd = -qd * dC_D
    g = -qd * drag_b * 2.0 * (C_L + dC_L)
    return (L0 * dC_L, L1 * dC_L, L2 * dC_L, vq[0] * kd, vq[1] * kd, vq[2] * kd, dC_D,
            L0 + g * vq[0], L1 + g * vq[1], L2 + g * vq[2])


@jit
def servo_law(delta, command, lo, hi, rate_max, T, dt):
    """servo_law(delta, delta_c, lo, hi, r_max, T, dt) -> delta after dt: the first-order lag d delta/dt =
    (delta_c - delta) / T solved exactly over dt with the command held, its change clipped to r_max dt (the rate
    limit) and the result to [lo, hi] (the travel)."""
    c = lo if command < lo else hi if command > hi else command
    step = (c - delta) * (1.0 - math.exp(-dt / T))
    lim = rate_max * dt
    step = -lim if step < -lim else lim if step > lim else step
    d = delta + step
    return lo if d < lo else hi if d > hi else d


@jit
def servo_laws(delta, command, lo, hi, rate_max, T, dt, out):
    """:func:`servo_law` for each surface: ``out[j]`` = the deflection j after dt (arrays (n,); one compiled call
    per control step instead of one per surface)."""
    for j in range(delta.shape[0]):
        out[j] = servo_law(delta[j], command[j], lo[j], hi[j], rate_max, T, dt)


@dataclass(frozen=True)
class SurfaceSet:
    """The five surfaces of a model (arrays in SURFACE_NAMES order): ``tau`` (Glauert), ``lift_gain_per_rad`` =
    C_La tau (dC_L per rad of deflection), ``lower_rad``/``upper_rad`` travel, ``rate_max_rad_s``,
    ``time_constant_s``, ``control_step_s``."""

    tau: np.ndarray
    lift_gain_per_rad: np.ndarray
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    rate_max_rad_s: float
    time_constant_s: float
    control_step_s: float
    names: tuple[str, ...] = SURFACE_NAMES
    points: tuple[int, ...] = SURFACE_POINTS

    @classmethod
    def from_model(cls, model) -> "SurfaceSet":
        """SurfaceSet.from_model(model) -> SurfaceSet (``model.control_surfaces`` must be given)."""
        cs = model.control_surfaces
        if cs is None:
            raise ValueError('control_surfaces: missing section (required by control.actuation = "surfaces")')
        tau = glauert_flap_effectiveness(np.array(cs.chord_ratios()))
        slopes = np.array([model.horizontal_stabiliser.lift_slope_per_rad] * 2 + [model.wing.lift_slope_per_rad] * 2
                          + [model.vertical_stabiliser.lift_slope_per_rad])
        lo, hi = (np.array(v, dtype=float) for v in cs.limits())
        return cls(tau, slopes * tau, lo, hi, float(cs.rate_max_rad_s), float(cs.servo_time_constant_s),
                   float(cs.control_step_s))

    def servo_step(self, delta, command, dt: float | None = None) -> np.ndarray:
        """servo_step(delta (5,), delta_c (5,), dt=control step) -> delta after dt (:func:`servo_law` per surface)."""
        dt = self.control_step_s if dt is None else float(dt)
        out = np.empty(self.lower_rad.size)
        servo_laws(np.asarray(delta, dtype=float), np.asarray(command, dtype=float), self.lower_rad, self.upper_rad,
                   self.rate_max_rad_s, self.time_constant_s, dt, out)
        return out
