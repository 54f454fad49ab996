"""DCM-based PID attitude control law (SPEC §6, paper §IV-A); no Euler angles, no quaternions.

Entry points: :class:`DcmPid` (``DcmPid.from_model(model)``; ``torque(C_fa, C_da, omega_f, xi)``,
``integral_rate(C_fa, C_da, omega_f)``, ``attitude_error(C_fa, C_da)``), :func:`desired_dcm`,
:func:`attitude_power`.

    C_fd = C_fa C_da^T                         (attitude of F_f relative to the desired F_d)
    e    = (C_fd - C_fd^T)^v                   (= -2 sin(phi) a for a rotation phi about axis a)
    tau_c = K_p e - K_d omega_f + K_i xi        (N m, fuselage frame F_f)
    d xi / dt = e - k omega_f                   (integral state, integrated by the simulator)

``omega_f`` is the angular velocity of F_f relative to F_a, resolved in F_f (rad/s). The integral
is a state of the simulation (its rate is :meth:`DcmPid.integral_rate`); nothing accumulates here.
The law depends on C_fa and C_da only through C_fd, so it is invariant under a change of ground
frame (C_fa -> C_fa R, C_da -> C_da R).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kite_exudyn.frames import dcm_from_euler

__all__ = ["DcmPid", "desired_dcm", "attitude_power"]


def desired_dcm(pitch_rad: float, roll_rad: float = 0.0, yaw_rad: float = 0.0) -> np.ndarray:
    """desired_dcm(pitch_rad, roll_rad=0, yaw_rad=0) -> C_da (3,3).

    The desired frame from the pitch schedule: C_da = C_2(roll) C_1(pitch) C_3(yaw); with zero
    roll and yaw, C_da = C_1(pitch), nose-up pitch about the span axis (SPEC §6).
    """
    return dcm_from_euler(roll_rad, pitch_rad, yaw_rad)


def attitude_power(tau_f, omega_f) -> float:
    """attitude_power(tau_f, omega_f) -> P_attitude = -tau_c^T omega_f (W), SPEC §6."""
    return -float(np.dot(tau_f, omega_f))


def _vee_asym(C) -> np.ndarray:
    """(C - C^T)^v for a 3x3 matrix C."""
    return np.array((C[2, 1] - C[1, 2], C[0, 2] - C[2, 0], C[1, 0] - C[0, 1]))


@dataclass(frozen=True)
class DcmPid:
    """DCM PID gains (SPEC §6): ``kp_N_m``, ``kd_N_m_s``, ``ki_N_m_s`` (scalars or (3,) per axis)
    and ``k_s`` (s), the weight of omega_f in the integral."""

    kp_N_m: float | np.ndarray
    kd_N_m_s: float | np.ndarray
    ki_N_m_s: float | np.ndarray
    k_s: float

    @classmethod
    def from_model(cls, model) -> "DcmPid":
        """DcmPid.from_model(model) -> DcmPid with the gains of ``model.control``."""
        c = model.control
        return cls(c.kp_N_m, c.kd_N_m_s, c.ki_N_m_s, c.k_s)

    @staticmethod
    def attitude_error(C_fa, C_da) -> np.ndarray:
        """attitude_error(C_fa, C_da) -> e = (C_fd - C_fd^T)^v (3,), C_fd = C_fa C_da^T."""
        return _vee_asym(np.asarray(C_fa, dtype=float) @ np.asarray(C_da, dtype=float).T)

    def torque(self, C_fa, C_da, omega_f, xi) -> np.ndarray:
        """torque(C_fa, C_da, omega_f, xi) -> tau_f (3,) = K_p e - K_d omega_f + K_i xi (N m, in F_f)."""
        e = self.attitude_error(C_fa, C_da)
        return self.kp_N_m * e - self.kd_N_m_s * np.asarray(omega_f, dtype=float) \
            + self.ki_N_m_s * np.asarray(xi, dtype=float)

    def integral_rate(self, C_fa, C_da, omega_f) -> np.ndarray:
        """integral_rate(C_fa, C_da, omega_f) -> d xi/dt (3,) = e - k omega_f (rad/s)."""
        return self.attitude_error(C_fa, C_da) - self.k_s * np.asarray(omega_f, dtype=float)

    def torque_and_rate(self, C_fa, C_da, omega_f, xi):
        """torque_and_rate(C_fa, C_da, omega_f, xi) -> (tau_f, d xi/dt), sharing one error evaluation."""
        e = self.attitude_error(C_fa, C_da)
        w = np.asarray(omega_f, dtype=float)
        return (self.kp_N_m * e - self.kd_N_m_s * w + self.ki_N_m_s * np.asarray(xi, dtype=float),
                e - self.k_s * w)
