"""Frames and attitude algebra on the DCM (SPEC §2): skew/vee, principal rotations, Euler angles.

Conventions: ``C_ba`` maps components, ``v_b = C_ba @ v_a``. The fuselage frame F_f has
f1 = right-wing span axis, f2 = nose, f3 = up. Principal rotations are the paper's
``C_i(angle)`` (frame rotations): ``C_1(t) = [[1,0,0],[0,c,s],[0,-s,c]]``.

Euler angles are a derived output only (plots, channels): ``C_fa = C_2(roll) C_1(pitch) C_3(yaw)``
(yaw about a3, then pitch about the new 1 = span axis, then roll about the nose axis f2).
Pitch is nose-up positive, singular at pitch = +-90 deg; nothing in the models uses them.

The plain-number laws used by the compiled flight-load kernel live here too, written once:
:func:`euler_dcm` (the 9 entries of C_fa from roll, pitch, yaw; :func:`dcm_from_euler` is its matrix
form) and :func:`ep_kinematics` (rotation matrix and body angular velocity from Exudyn's Euler parameters).
"""

from __future__ import annotations

import math

import numpy as np

from .compiled import jit

__all__ = ["skew", "vee", "C1", "C2", "C3", "dcm_from_euler", "euler_dcm", "euler_from_dcm", "orthonormalise", "winch_view",
           "ep_kinematics"]


def skew(a) -> np.ndarray:
    """a^x, the skew matrix with a^x b = a x b (SPEC §2)."""
    a1, a2, a3 = a
    return np.array([[0.0, -a3, a2], [a3, 0.0, -a1], [-a2, a1, 0.0]])


def vee(A) -> np.ndarray:
    """(A)^v, inverse of :func:`skew` on the skew part: vee(skew(a)) = a."""
    return 0.5 * np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])


def C1(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0, 0], [0, c, s], [0, -s, c]])


def C2(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, -s], [0, 1.0, 0], [s, 0, c]])


def C3(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])


@jit
def euler_dcm(roll, pitch, yaw):
    """euler_dcm(roll, pitch, yaw) -> the 9 entries (row-major) of C_fa = C_2(roll) C_1(pitch) C_3(yaw)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return (cr * cy - sr * sp * sy, cr * sy + sr * sp * cy, -sr * cp,
            -cp * sy, cp * cy, sp,
            sr * cy + cr * sp * sy, sr * sy - cr * sp * cy, cr * cp)


def dcm_from_euler(roll, pitch, yaw) -> np.ndarray:
    """C_fa = C_2(roll) C_1(pitch) C_3(yaw) as a (3, 3) matrix (:func:`euler_dcm`).

    Vectorised: angles of a common broadcast shape S give an (S..., 3, 3) array, each matrix from :func:`euler_dcm`
    (the convention written once: the compiled kernels use the same function).
    """
    r, p, y = np.broadcast_arrays(np.asarray(roll, float), np.asarray(pitch, float), np.asarray(yaw, float))
    C = [euler_dcm(a, b, c) for a, b, c in zip(r.ravel().tolist(), p.ravel().tolist(), y.ravel().tolist())]
    return np.array(C, dtype=float).reshape(r.shape + (3, 3))


@jit
def ep_kinematics(e0, e1, e2, e3, d0, d1, d2, d3):
    """ep_kinematics(e0..e3, d0..d3) -> (A, omega): Exudyn's Euler-parameter kinematics.

    A: the 9 entries (row-major) of the rotation matrix body -> ground,
    A = (e0^2 - e.e) 1 + 2 e e^T + 2 e0 e^x (not normalised, as in Exudyn's NodeRigidBodyEP);
    omega: the angular velocity resolved in the body frame, 2 [-e, e0 1 - e^x] de/dt (rad/s).
    """
    A = (e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3, 2.0 * (e1 * e2 - e0 * e3), 2.0 * (e1 * e3 + e0 * e2),
         2.0 * (e1 * e2 + e0 * e3), e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3, 2.0 * (e2 * e3 - e0 * e1),
         2.0 * (e1 * e3 - e0 * e2), 2.0 * (e2 * e3 + e0 * e1), e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3)
    w = (2.0 * (-e1 * d0 + e0 * d1 + e3 * d2 - e2 * d3),
         2.0 * (-e2 * d0 - e3 * d1 + e0 * d2 + e1 * d3),
         2.0 * (-e3 * d0 + e2 * d1 - e1 * d2 + e0 * d3))
    return A, w


def euler_from_dcm(C_fa) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad from C_fa, inverse of :func:`dcm_from_euler` (pitch in [-pi/2, pi/2]).

    Vectorised: ``C_fa`` may be (..., 3, 3); returns arrays then.
    """
    C = np.asarray(C_fa)
    pitch = np.arcsin(np.clip(C[..., 1, 2], -1.0, 1.0))
    roll = np.arctan2(-C[..., 0, 2], C[..., 2, 2])
    yaw = np.arctan2(-C[..., 1, 0], C[..., 1, 1])
    return roll, pitch, yaw


def orthonormalise(C) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition via SVD)."""
    U, _, Vt = np.linalg.svd(np.asarray(C, dtype=float))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = U @ Vt
    return R


def winch_view(points_m, toward_m) -> np.ndarray:
    """winch_view(points_m[..., 3], toward_m[3]) -> (u, v)[..., 2] (m): the points as a pinhole camera at the winch
    (the origin of F_a) sees them, looking along ``toward_m`` (e.g. the kite's initial position: along the tether).

    Camera axes: e = toward/|toward|, right r = (e x a3)/|e x a3|, up u = r x e (the view of an observer at the
    ground station facing the kite, the zenith up). Image coordinates at the depth of ``toward`` (metres there):
    (u, v) = |toward| (p . r, p . u) / (p . e), so a point at the start's range keeps its size and the start
    direction is (0, 0). Planar paths (x = 0) appear as a vertical line; a crosswind figure eight face-on.
    """
    p = np.asarray(points_m, dtype=float)
    c = np.asarray(toward_m, dtype=float)
    R = float(np.linalg.norm(c))
    e = c / R
    r = np.cross(e, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, e)
    depth = p @ e
    return R * np.stack([p @ r, p @ u], axis=-1) / depth[..., None]
