"""Tests of kite_exudyn.control: DCM PID on an independent rigid-body simulation (SPEC §6)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from kite_exudyn.control import DcmPid, attitude_power, desired_dcm
from kite_exudyn.frames import C1, C2, dcm_from_euler, skew
from kite_exudyn.params import load_model

MODEL = load_model()
PID = DcmPid.from_model(MODEL)
INERTIA = np.diag([2.7, 0.46, 3.0])        # kg m^2, in F_f
EPS = np.finfo(float).eps


def rotation_angle(C):
    """Angle (rad) of the rotation C, from its trace (independent of the law's error measure)."""
    return float(np.arccos(np.clip((np.trace(C) - 1) / 2, -1.0, 1.0)))


def simulate(C0, C_da, t_end, disturbance=np.zeros(3), t_eval=None):
    """Rigid body I w' = tau - w x I w, C_fa' = -w^x C_fa (+ orthonormality stabilisation), xi' = law."""
    Iinv = np.linalg.inv(INERTIA)

    def rhs(t, y):
        C = y[:9].reshape(3, 3)
        w, xi = y[9:12], y[12:15]
        tau = PID.torque(C, C_da, w, xi) + disturbance
        wdot = Iinv @ (tau - np.cross(w, INERTIA @ w))
        Cdot = -skew(w) @ C + 0.5 * 10.0 * (np.eye(3) - C @ C.T) @ C     # re-orthonormalisation
        return np.concatenate([Cdot.ravel(), wdot, PID.integral_rate(C, C_da, w)])

    y0 = np.concatenate([np.asarray(C0, float).ravel(), np.zeros(6)])
    sol = solve_ivp(rhs, (0, t_end), y0, method="LSODA", rtol=1e-7, atol=1e-10, t_eval=t_eval)
    assert sol.success
    return sol


def test_error_closed_form_and_desired_dcm():
    th = 0.3
    # entries are cos/sin of one angle (through products with identity rotations): <= 2 eps each; 1e-15 = 4.5 eps
    assert np.allclose(desired_dcm(th), C1(th), rtol=0, atol=1e-15)
    e = PID.attitude_error(C1(th), np.eye(3))            # F_f pitched up by th relative to F_d
    assert np.allclose(e, [-2 * np.sin(th), 0, 0], rtol=0, atol=1e-15)    # a difference of two such entries
    tau = PID.torque(C1(th), np.eye(3), [0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    c = MODEL.control
    w, xi = np.array([0.1, 0.2, 0.3]), np.array([1.0, 2.0, 3.0])
    expect = c.kp_N_m * e - c.kd_N_m_s * w + c.ki_N_m_per_s * xi
    # three products and two sums per axis, in another order: <= 4 eps of the sum of the terms' sizes
    terms = c.kp_N_m * np.abs(e) + c.kd_N_m_s * np.abs(w) + c.ki_N_m_per_s * np.abs(xi)
    assert np.allclose(tau, expect, rtol=0, atol=4 * EPS * terms.max())
    assert np.allclose(PID.integral_rate(C1(th), np.eye(3), w), e - c.k_s * w, rtol=0, atol=4 * EPS)
    assert attitude_power([1.0, 2.0, 3.0], [0.5, -1.0, 2.0]) == -4.5      # small integers and halves: exact


def test_invariant_under_rotation_of_ground_frame():
    rng = np.random.default_rng(0)
    for _ in range(20):
        C_fa, C_da, R = Rotation.random(3, random_state=rng).as_matrix()
        w, xi = rng.normal(size=3), rng.normal(size=3)
        # C_fd = (C_fa R)(C_da R)^T against C_fa C_da^T: three more 3x3 products of unit-bounded entries, ~10 eps per
        # entry of C_fd, ~20 eps in e = (C_fd - C_fd^T)^v, times k_p = 4e4 in the torque: 64 eps k_p = 5.7e-10 N m
        assert np.allclose(PID.torque(C_fa @ R, C_da @ R, w, xi), PID.torque(C_fa, C_da, w, xi),
                           rtol=0, atol=64 * EPS * MODEL.control.kp_N_m)
        assert np.allclose(PID.integral_rate(C_fa @ R, C_da @ R, w), PID.integral_rate(C_fa, C_da, w),
                           rtol=0, atol=64 * EPS)


def test_pitch_step_settles_without_steady_error():
    """10 deg pitch step under a constant 100 N m disturbance: fast settling, zero steady error."""
    C_da = desired_dcm(np.deg2rad(10.0))
    d = np.array([100.0, -50.0, 30.0])
    t = np.array([0.5, 1.0, 60.0])
    sol = simulate(np.eye(3), C_da, 60.0, disturbance=d, t_eval=t)
    err = [rotation_angle(sol.y[:9, i].reshape(3, 3) @ C_da.T) for i in range(len(t))]
    pd_error = np.linalg.norm(d) / (2 * MODEL.control.kp_N_m)     # error a PD law would keep
    # at 0.5 s and 1 s the fast poles (omega_n = sqrt(2 k_p / J) >= 160 rad/s, zeta >= 0.18) are gone; what is left
    # is the slow integral mode, of the size of the step's and the disturbance's transient (measured 1.1e-3 rad)
    assert err[0] < 2e-3 and err[1] < 2e-3                          # fast (~50 Hz loop)
    # at 60 s the slow pole (-0.1 /s) has shrunk it by e^-6 = 2.5e-3: below 1e-2 of the PD error (measured 2e-3)
    assert err[2] < 1e-2 * pd_error                                 # integral action: no steady error
    assert np.linalg.norm(sol.y[9:12, -1]) < 1e-6                  # at rest: 0.1 x 1e-3 rad x 2.5e-3 / s ~ 3e-7


@pytest.mark.parametrize("roll, pitch, yaw", [(179.0, 0.0, 0.0), (0.0, 90.0, 0.0), (120.0, 60.0, -150.0),
                                              (-179.0, 0.0, 0.0)])
def test_converges_from_large_initial_attitudes(roll, pitch, yaw):
    """Fast capture (< 2e-2 rad at 3 s), then the integral wind-up of the large transient decays on
    the slow integral pole s ~ -2 k_i / (2 k_p + k_i k) = -0.1 /s of the paper's gains."""
    C0 = dcm_from_euler(*np.deg2rad([roll, pitch, yaw]))
    C_da = desired_dcm(np.deg2rad(5.0))
    sol = simulate(C0, C_da, 30.0, t_eval=[3.0, 30.0])
    C_end = sol.y[:9, -1].reshape(3, 3)
    # the re-orthonormalisation term pulls C C^T to 1 at 10 /s against LSODA's rtol 1e-7 errors: ~1e-8 (measured 8e-10)
    assert np.allclose(C_end @ C_end.T, np.eye(3), rtol=0, atol=1e-8)
    e3 = rotation_angle(sol.y[:9, 0].reshape(3, 3) @ C_da.T)
    e30 = rotation_angle(C_end @ C_da.T)
    assert e3 < 2e-2
    assert e30 < 1e-3 and e30 < 0.15 * e3            # e^(-0.1 x 27) = 0.067


def test_roll_axis_c2_desired():
    """A desired roll (C_da = C_2(phi)) is tracked as well: the law is not pitch-specific."""
    C_da = desired_dcm(0.1, roll_rad=0.4)
    assert np.allclose(C_da, C2(0.4) @ C1(0.1), rtol=0, atol=8 * EPS)     # one 3x3 product of unit entries
    sol = simulate(np.eye(3), C_da, 10.0, t_eval=[10.0])
    assert rotation_angle(sol.y[:9, -1].reshape(3, 3) @ C_da.T) < 1e-3
