"""The 3-D point-mass kite beside the planar one of SPEC §7, sharing its aerodynamics.

Entry points: :class:`PointMass3D` (``PointMass3D(pm)`` from a planar :class:`PointMassModel`),
its vectorised laws :meth:`~PointMass3D.rhs`, :meth:`~PointMass3D.alpha`,
:meth:`~PointMass3D.radial_power`, :meth:`~PointMass3D.elevation`, :meth:`~PointMass3D.body_dcm`,
and the central-difference :meth:`~PointMass3D.jacobian` / :meth:`~PointMass3D.hessian`.

State ``x = [x, y, z, xdot, ydot, zdot]`` in F_a (m, m/s; a1 = x crosswind, a2 = y toward the
winch side, a3 = z up, winch at the origin), input ``u = [theta, phi, T]`` (rad, rad, N)::

    m r'' = f_L + f_D + f_T + f_g,   v = r' + U(z) a2           (kite velocity relative to the air)
    gamma = atan2(v_z, sqrt(v_x^2 + v_y^2)),  alpha = theta - gamma   (pitch above the apparent-wind heading)
    s0 = (v x a3)/|v x a3|,  l0 = s0 x v/|v|                       (wings level: span horizontal, normal to v)
    l = cos(phi) l0 + sin(phi) s0                                    (lift direction, banked by phi about v)
    f_L = q C_La alpha |v|^2 l,   f_D = -q (a + b C_La^2 alpha^2) |v| v,   f_T = -T r/|r|,  f_g = -m g a3

with q = 1/2 rho S, the shear law U(z), mass, lift and drag laws of :class:`PointMassModel`. The kite
has no sideslip: its nose follows the horizontal heading of the apparent wind; theta is its pitch
above that heading and phi its bank about the apparent wind.

Reduction to the planar model: for motion in the y-z plane (x = xdot = 0) with phi = 0 and
v_y > 0 (the apparent wind blows from ahead: v_y = ydot + U(z) > 0 on every planar trajectory of
interest, U ~ 14.5 m/s), sqrt(v_x^2 + v_y^2) = v_y, so gamma = atan2(v_z, v_y) and alpha is the
planar alpha = atan2(-v_f3, v_f2) = theta - gamma; s0 = a1 and l0 = a1 x v/|v| = (0, -v_z, v_y)/|v|,
so f_L and f_D are the planar forces, and no force has an x component: the y-z motion is the planar
model's exactly (tests/test_optim_crosswind.py checks it to rounding). The wings-level reference is
singular only for a vertical apparent wind (v_x = v_y = 0). (A first version took l0 = a1 x v/|a1 x v|,
singular when the apparent wind blows along a1: on crosswind arcs its linearisation had modes of
+22.6 1/s, an artefact of the reference, not of the kite.)

Body attitude (:meth:`body_dcm`, rows = fuselage axes f1 right span, f2 nose, f3 up, in F_a
components, the C_fa of kite_exudyn.frames): the nose is the apparent-velocity direction turned up
by alpha toward the lift, f2 = cos(alpha) v/|v| + sin(alpha) l, f3 = -sin(alpha) v/|v| + cos(alpha) l,
f1 = f2 x f3. At the planar trim (v = U a2, phi = 0) C_fa = C_1(theta): the nose points to +y, toward
the winch, pitched up by theta (SPEC §2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optim._fd import fd_hessian, fd_jacobian
from optim.pointmass import PointMassModel

__all__ = ["PointMass3D", "euler_from_dcm", "dcm_from_euler", "flown_bank_alpha"]


def dcm_from_euler(roll, pitch, yaw):
    """C_fa = C_2(roll) C_1(pitch) C_3(yaw) (the convention of kite_exudyn/frames.py), vectorised."""
    roll, pitch, yaw = np.broadcast_arrays(np.asarray(roll, float), np.asarray(pitch, float), np.asarray(yaw, float))

    def c1(t):
        c, s = np.cos(t), np.sin(t)
        o, z = np.ones_like(t), np.zeros_like(t)
        return np.stack([np.stack([o, z, z], -1), np.stack([z, c, s], -1), np.stack([z, -s, c], -1)], -2)

    def c2(t):
        c, s = np.cos(t), np.sin(t)
        o, z = np.ones_like(t), np.zeros_like(t)
        return np.stack([np.stack([c, z, -s], -1), np.stack([z, o, z], -1), np.stack([s, z, c], -1)], -2)

    def c3(t):
        c, s = np.cos(t), np.sin(t)
        o, z = np.ones_like(t), np.zeros_like(t)
        return np.stack([np.stack([c, s, z], -1), np.stack([-s, c, z], -1), np.stack([z, z, o], -1)], -2)

    return c2(roll) @ c1(pitch) @ c3(yaw)


def euler_from_dcm(C):
    """(roll, pitch, yaw) from C_fa = C_2(roll) C_1(pitch) C_3(yaw) (kite_exudyn/frames.py), vectorised."""
    C = np.asarray(C, dtype=float)
    pitch = np.arcsin(np.clip(C[..., 1, 2], -1.0, 1.0))
    roll = np.arctan2(-C[..., 0, 2], C[..., 2, 2])
    yaw = np.arctan2(-C[..., 1, 0], C[..., 1, 1])
    return roll, pitch, yaw


@dataclass(frozen=True)
class PointMass3D:
    """PointMass3D(pm): the 3-D point-mass laws (module docstring) on the parameters of ``pm``."""

    pm: PointMassModel
    nx: int = 6
    nu: int = 3

    @property
    def x0(self) -> np.ndarray:
        """At rest at (0, y0, z0), the paper's initial position."""
        return np.array([0.0, self.pm.y0_m, self.pm.z0_m, 0.0, 0.0, 0.0])

    def _air(self, x, u):
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        v = x[..., 3:6].copy()
        v[..., 1] += self.pm.wind_speed(x[..., 2])
        speed = np.sqrt(np.sum(v * v, axis=-1))
        gamma = np.arctan2(v[..., 2], np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2))
        alpha = u[..., 0] - gamma
        # wings level: span s0 = (v x a3)/|v x a3| horizontal and normal to v; l0 = s0 x v/|v|
        #   = (-v_x v_z, -v_y v_z, v_x^2 + v_y^2) / (|v_h| |v|),  |v_h| = sqrt(v_x^2 + v_y^2)
        vh2 = v[..., 0] ** 2 + v[..., 1] ** 2
        nh = np.sqrt(vh2)
        den = nh * speed
        l0 = np.stack([-v[..., 0] * v[..., 2] / den, -v[..., 1] * v[..., 2] / den, vh2 / den], axis=-1)
        s0 = np.stack([v[..., 1] / nh, -v[..., 0] / nh, np.zeros_like(nh)], axis=-1)
        vh = v / speed[..., None]
        phi = u[..., 1]
        lift_dir = np.cos(phi)[..., None] * l0 + np.sin(phi)[..., None] * s0
        return v, speed, alpha, lift_dir, vh

    def alpha(self, x, u):
        """alpha(x, u) -> angle of attack (rad), theta - gamma (module docstring)."""
        return self._air(x, u)[2]

    def rhs(self, x, u):
        """rhs(x[..., 6], u[..., 3]) -> xdot[..., 6] (SI), the 3-D equations of motion."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        pm = self.pm
        v, speed, alpha, ld, _ = self._air(x, u)
        cl = pm.lift_coefficient(alpha)
        cd = pm.drag_coefficient(cl)
        q = pm.q_m2_kg_m3
        r = x[..., 0:3]
        rn = np.sqrt(np.sum(r * r, axis=-1))
        f = (q * cl * speed * speed)[..., None] * ld - (q * cd * speed)[..., None] * v \
            - (u[..., 2] / rn)[..., None] * r
        f[..., 2] -= pm.mass_kg * pm.gravity_m_s2
        return np.concatenate([x[..., 3:6], f / pm.mass_kg], axis=-1)

    def radial_speed(self, x):
        """d|r|/dt = r . r'/|r| (m/s, reel-out positive)."""
        x = np.asarray(x, dtype=float)
        r = x[..., 0:3]
        return np.sum(r * x[..., 3:6], axis=-1) / np.sqrt(np.sum(r * r, axis=-1))

    def radial_power(self, x, u):
        """P = T d|r|/dt (W): the integrand of the net energy."""
        return np.asarray(u, dtype=float)[..., 2] * self.radial_speed(x)

    def elevation(self, x, u=None):
        """Tether elevation asin(z/|r|) (rad)."""
        x = np.asarray(x, dtype=float)
        return np.arcsin(x[..., 2] / np.sqrt(np.sum(x[..., 0:3] ** 2, axis=-1)))

    def body_dcm(self, x, u):
        """C_fa[..., 3, 3]: rows f1 (right span), f2 (nose), f3 (up) in F_a (module docstring)."""
        _, _, alpha, ld, vh = self._air(x, u)
        ca, sa = np.cos(alpha)[..., None], np.sin(alpha)[..., None]
        f2 = ca * vh + sa * ld
        f3 = -sa * vh + ca * ld
        f1 = np.cross(f2, f3)
        return np.stack([f1, f2, f3], axis=-2)

    def jacobian(self, fun, x, u, eps: float = 1e-6):
        """jacobian(fun, x[P, 6], u[P, 3]) -> (value[P, k], d/dx[P, k, 6], d/du[P, k, 3]), central differences."""
        return fd_jacobian(fun, x, u, self.nx, eps)

    def hessian(self, fun, x, u, eps: float = 1e-4):
        """hessian(fun, x[P, 6], u[P, 3]) -> H[P, k, 9, 9], central differences (as PointMassModel.hessian)."""
        return fd_hessian(fun, x, u, self.nx, eps)

    def wind_speed(self, z):
        return self.pm.wind_speed(z)


def flown_bank_alpha(C_fa, v_rel) -> tuple[np.ndarray, np.ndarray]:
    """flown_bank_alpha(C_fa[n, 3, 3], v_rel[n, 3]) -> (bank_rad, alpha_rad) of a flown attitude.

    ``v_rel`` is the kite's velocity relative to the air (F_a). The planner's definitions
    (:mod:`optim.pointmass3d`): alpha = atan2(-v_f3, v_f2) in the body frame; the lift direction l is the body
    up axis f3 made normal to the apparent velocity, and the bank is its angle from the wings-level direction
    l0 = s0 x v/|v| toward s0 = (v x a3)/|v x a3|: bank = atan2(l . s0, l . l0).
    """
    C = np.asarray(C_fa, float)
    v = np.asarray(v_rel, float)
    vb = np.einsum("nij,nj->ni", C, v)
    alpha = np.arctan2(-vb[:, 2], vb[:, 1])
    vh = v / np.linalg.norm(v, axis=1)[:, None]
    f3 = C[:, 2, :]
    lift = f3 - np.sum(f3 * vh, axis=1)[:, None] * vh
    lift /= np.linalg.norm(lift, axis=1)[:, None]
    s0 = np.cross(v, np.array([0.0, 0.0, 1.0]))
    s0 /= np.linalg.norm(s0, axis=1)[:, None]
    l0 = np.cross(s0, vh)
    return np.arctan2(np.sum(lift * s0, axis=1), np.sum(lift * l0, axis=1)), alpha
