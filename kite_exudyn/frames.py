"""Frames and attitude algebra on the DCM (SPEC §2): cross/vee, principal rotations, Euler angles.

Conventions: ``C_ba`` maps components, ``v_b = C_ba @ v_a``. The fuselage frame F_f has
f1 = right-wing span axis, f2 = nose, f3 = up. Principal rotations are the paper's
``C_i(angle)`` (frame rotations): ``C_1(t) = [[1,0,0],[0,c,s],[0,-s,c]]``.

Euler angles are a derived output only (plots, channels): ``C_fa = C_2(roll) C_1(pitch) C_3(yaw)``
(yaw about a3, then pitch about the new 1 = span axis, then roll about the nose axis f2).
Pitch is nose-up positive, singular at pitch = +-90 deg; nothing in the models uses them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross", "vee", "C1", "C2", "C3", "dcm_from_euler", "euler_from_dcm", "orthonormalise"]


def cross(a) -> np.ndarray:
    """a^x, the skew matrix with a^x b = a x b (SPEC §2)."""
    a1, a2, a3 = a
    return np.array([[0.0, -a3, a2], [a3, 0.0, -a1], [-a2, a1, 0.0]])


def vee(A) -> np.ndarray:
    """(A)^v, inverse of :func:`cross` on the skew part: vee(cross(a)) = a."""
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


def dcm_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """C_fa = C_2(roll) C_1(pitch) C_3(yaw)."""
    return C2(roll) @ C1(pitch) @ C3(yaw)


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
