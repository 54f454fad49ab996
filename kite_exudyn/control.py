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

from .compiled import jit
from .frames import dcm_from_euler

__all__ = ["DcmPid", "desired_dcm", "attitude_power", "pid_law", "dcm_pid_for_poles", "attitude_loop", "loop_margins"]


@jit
def pid_law(A, D, w, xi, kp, kd, ki, k):
    """pid_law(A, D, omega_f, xi, kp, kd, ki, k) -> (tau_f 3-tuple, dxi/dt 3-tuple): the DCM PID, written once.

    ``A``: the 9 entries (row-major) of C_af = C_fa^T (body -> ground, Exudyn's rotation matrix); ``D``: the
    9 entries of the desired C_da; ``omega_f``, ``xi``: 3-tuples; ``kp``, ``kd``, ``ki``: per-axis gains
    (3-tuples); ``k``: the weight of omega in the integral. With C_fd = C_fa C_da^T,
    e = (C_fd - C_fd^T)^v, tau_f = K_p e - K_d omega_f + K_i xi and dxi/dt = e - k omega_f (paper eq. 15).
    """
    # C_fa[i][j] = A[3 j + i];  C_fd[i][m] = sum_j C_fa[i][j] C_da[m][j]
    f21 = A[2] * D[3] + A[5] * D[4] + A[8] * D[5]
    f12 = A[1] * D[6] + A[4] * D[7] + A[7] * D[8]
    f02 = A[0] * D[6] + A[3] * D[7] + A[6] * D[8]
    f20 = A[2] * D[0] + A[5] * D[1] + A[8] * D[2]
    f10 = A[1] * D[0] + A[4] * D[1] + A[7] * D[2]
    f01 = A[0] * D[3] + A[3] * D[4] + A[6] * D[5]
    e0, e1, e2 = f21 - f12, f02 - f20, f10 - f01
    tau = (kp[0] * e0 - kd[0] * w[0] + ki[0] * xi[0], kp[1] * e1 - kd[1] * w[1] + ki[1] * xi[1],
           kp[2] * e2 - kd[2] * w[2] + ki[2] * xi[2])
    return tau, (e0 - k * w[0], e1 - k * w[1], e2 - k * w[2])


def _three(v) -> tuple:
    a = np.broadcast_to(np.asarray(v, dtype=float), (3,))
    return tuple(float(e) for e in a)


def _nine(C) -> tuple:
    return tuple(float(e) for e in np.asarray(C, dtype=float).reshape(9))


def desired_dcm(pitch_rad: float, roll_rad: float = 0.0, yaw_rad: float = 0.0) -> np.ndarray:
    """desired_dcm(pitch_rad, roll_rad=0, yaw_rad=0) -> C_da (3,3).

    The desired frame from the pitch schedule: C_da = C_2(roll) C_1(pitch) C_3(yaw); with zero
    roll and yaw, C_da = C_1(pitch), nose-up pitch about the span axis (SPEC §6).
    """
    return dcm_from_euler(roll_rad, pitch_rad, yaw_rad)


def attitude_power(tau_f, omega_f) -> float:
    """attitude_power(tau_f, omega_f) -> P_attitude = -tau_c^T omega_f (W), SPEC §6."""
    return -float(np.dot(tau_f, omega_f))


@dataclass(frozen=True)
class DcmPid:
    """DCM PID gains (SPEC §6): ``kp_N_m``, ``kd_N_m_s``, ``ki_N_m_per_s`` (scalars or (3,) per axis)
    and ``k_s`` (s), the weight of omega_f in the integral."""

    kp_N_m: float | np.ndarray
    kd_N_m_s: float | np.ndarray
    ki_N_m_per_s: float | np.ndarray
    k_s: float

    @classmethod
    def from_model(cls, model) -> "DcmPid":
        """DcmPid.from_model(model) -> DcmPid with the gains of ``model.control`` (the paper's, torque mode) or, with
        ``control.actuation = "surfaces"``, the per-axis gains of ``model.control_surfaces`` (same k_s)."""
        c = model.control
        if c.actuation == "surfaces":
            cs = model.control_surfaces
            return cls(np.array(cs.kp_axes_N_m), np.array(cs.kd_axes_N_m_s), np.array(cs.ki_axes_N_m_per_s), c.k_s)
        return cls(c.kp_N_m, c.kd_N_m_s, c.ki_N_m_per_s, c.k_s)

    def gains(self) -> tuple:
        """(kp, kd, ki, k) as the 3-tuples and float that :func:`pid_law` takes."""
        return _three(self.kp_N_m), _three(self.kd_N_m_s), _three(self.ki_N_m_per_s), float(self.k_s)

    def torque_and_rate(self, C_fa, C_da, omega_f, xi):
        """torque_and_rate(C_fa, C_da, omega_f, xi) -> (tau_f, d xi/dt), both (3,), by :func:`pid_law`."""
        tau, rate = pid_law(_nine(np.asarray(C_fa, dtype=float).T), _nine(C_da), _three(omega_f), _three(xi),
                            *self.gains())
        return np.array(tau), np.array(rate)

    @staticmethod
    def attitude_error(C_fa, C_da) -> np.ndarray:
        """attitude_error(C_fa, C_da) -> e = (C_fd - C_fd^T)^v (3,), C_fd = C_fa C_da^T (:func:`pid_law`
        with unit K_p and no other term)."""
        zero, one = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
        return np.array(pid_law(_nine(np.asarray(C_fa, dtype=float).T), _nine(C_da), zero, zero, one, zero,
                                zero, 0.0)[0])

    def torque(self, C_fa, C_da, omega_f, xi) -> np.ndarray:
        """torque(C_fa, C_da, omega_f, xi) -> tau_f (3,) = K_p e - K_d omega_f + K_i xi (N m, in F_f)."""
        return self.torque_and_rate(C_fa, C_da, omega_f, xi)[0]

    def integral_rate(self, C_fa, C_da, omega_f) -> np.ndarray:
        """integral_rate(C_fa, C_da, omega_f) -> d xi/dt (3,) = e - k omega_f (rad/s)."""
        return self.torque_and_rate(C_fa, C_da, omega_f, np.zeros(3))[1]


def dcm_pid_for_poles(inertia_kg_m2: float, stiffness_N_m: float, damping_N_m_s: float, omega_rad_s: float,
                      zeta: float, integral_ratio: float, k_s: float) -> tuple[float, float, float]:
    """dcm_pid_for_poles(I, M_att, M_rate, omega, zeta, r, k) -> (k_p, k_d, k_i) of :func:`pid_law` on one axis.

    The linearised axis I phi'' = M_att phi + M_rate phi' + tau (M_att, M_rate the aerodynamic derivatives, negative
    when restoring/damping). For a small error phi about one axis the DCM law is e = -2 phi, so tau = -(K_P phi +
    K_D phi' + K_I int phi) with K_P = 2 k_p + k k_i, K_D = k_d, K_I = 2 k_i. The closed loop is
    I s^3 + (K_D - M_rate) s^2 + (K_P - M_att) s + K_I. Its poles are placed at s^2 + 2 zeta omega s + omega^2 and
    s = -p:

        p = r omega:  K_D = I (2 zeta omega + p) + M_rate,  K_P = I (omega^2 + 2 zeta p omega) + M_att,  K_I = I p omega^2

    unless that K_D is negative (the aerodynamic damping alone exceeds what the poles need: a strongly damped
    axis); then K_D = 0 and the third pole is where the damping puts it, p = -M_rate / I - 2 zeta omega.
    """
    I, w = inertia_kg_m2, omega_rad_s
    p = integral_ratio * w
    KD = I * (2 * zeta * w + p) + damping_N_m_s
    if KD < 0.0:
        KD = 0.0
        p = -damping_N_m_s / I - 2 * zeta * w
    KP = I * (w * w + 2 * zeta * w * p) + stiffness_N_m
    KI = I * w * w * p
    ki = KI / 2.0
    return (KP - k_s * ki) / 2.0, KD, ki


def attitude_loop(inertia_kg_m2, stiffness_N_m, damping_N_m_s, kp, kd, ki, k_s, servo_time_constant_s, delay_s,
                  omega_rad_s):
    """The open loop L(i omega) of one linearised axis (:func:`dcm_pid_for_poles`) with the actuator: the servo's
    first-order lag 1 / (T s + 1) and a pure delay (the control step), L = C A G with
    C = (2 k_p + k k_i) + k_d s + 2 k_i / s, A = e^(-s delay) / (T s + 1), G = 1 / (I s^2 - M_rate s - M_att)."""
    s = 1j * np.asarray(omega_rad_s, dtype=float)
    C = (2 * kp + k_s * ki) + kd * s + 2 * ki / s
    A = np.exp(-s * delay_s) / (servo_time_constant_s * s + 1.0)
    G = 1.0 / (inertia_kg_m2 * s * s - damping_N_m_s * s - stiffness_N_m)
    return C * A * G


def loop_margins(L, omega_rad_s) -> dict:
    """loop_margins(L(i omega), omega) -> {"phase_margin_deg", "crossover_rad_s", "gain_margin_dB",
    "phase_crossover_rad_s"} from a frequency sweep (first crossings, linear interpolation in log omega); the gain
    margin is inf when the phase never reaches -180 deg."""
    w = np.asarray(omega_rad_s, dtype=float)
    mag = np.abs(L)
    ph = np.degrees(np.unwrap(np.angle(L)))
    out = {"phase_margin_deg": float("inf"), "crossover_rad_s": float("nan"), "gain_margin_dB": float("inf"),
           "phase_crossover_rad_s": float("nan")}
    i = np.flatnonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))
    if i.size:
        k = i[-1]
        a = (0.0 - np.log(mag[k])) / (np.log(mag[k + 1]) - np.log(mag[k]))
        out["crossover_rad_s"] = float(np.exp(np.log(w[k]) + a * (np.log(w[k + 1]) - np.log(w[k]))))
        pm = 180.0 + ph[k] + a * (ph[k + 1] - ph[k])
        out["phase_margin_deg"] = float((pm + 180.0) % 360.0 - 180.0)     # the distance to -180 deg (mod 360)
    ph = ph - 360.0 * np.floor((ph[0] + 180.0) / 360.0)      # the low-frequency phase in (-180, 180]
    j = np.flatnonzero((ph[:-1] > -180.0) & (ph[1:] <= -180.0))
    if j.size:
        k = j[0]
        a = (-180.0 - ph[k]) / (ph[k + 1] - ph[k])
        out["phase_crossover_rad_s"] = float(np.exp(np.log(w[k]) + a * (np.log(w[k + 1]) - np.log(w[k]))))
        out["gain_margin_dB"] = float(-20 * np.log10(np.exp(np.log(mag[k]) + a * (np.log(mag[k + 1]) - np.log(mag[k])))))
    return out
