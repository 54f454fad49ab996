"""Closed-loop DCM attitude control on the rigid kiteplane in Exudyn (SPEC §6).

The wings are frozen (:func:`kite_exudyn.flight.system_state.freeze_wings`: the 18 elastic coordinates held at zero),
no aerodynamics, no tether, no gravity: the fuselage torque tau_c is the only load, so the closed loop is
the rigid kite's inertia against the PID law. Reference: the linearised loop about one axis with inertia J,

    e = (C_fd - C_fd^T)^v ~ -2 phi,  J phi'' = -2 k_p phi - k_d phi' + k_i xi,  xi' = -2 phi - k phi'
    characteristic polynomial  J s^3 + k_d s^2 + (2 k_p + k_i k) s + 2 k_i,

with J computed here from the model (fuselage cylinder + the wings' Gauss mass nodes, about the kite's
centre of mass). Pitch (about f1): J = 0.4455 kg m^2 -> poles -224 +- 360 i (omega_n = 424 rad/s = 67 Hz,
zeta = k_d / (2 sqrt(2 k_p J)) = 0.53) and a slow integral pole at -0.0998 1/s (10 s). The fast pair has
decayed by e^-11 after 0.05 s, so from then on only the slow mode is left: a residual 3.9e-4 rad for a 10 deg
step that decays to zero at 0.0998 1/s (no steady error). Asserted: |error| < 1e-3 rad from 0.05 s on, the
residual equals the linear prediction, and it shrinks at the slow pole's rate.
"""

import numpy as np
import pytest
import scipy.signal as sg

from kite_exudyn import load_model
from kite_exudyn.flight.assembly import BuildOptions, build, fuselage_inertia
from kite_exudyn.flight.system_state import freeze_wings
from kite_exudyn.engine import exudyn_quiet
from kite_exudyn.control import desired_dcm
from kite_exudyn.frames import C1, dcm_from_euler, euler_from_dcm
from kite_exudyn.schedule import Schedule

STEP_S = 2.5e-4          # 17 steps per period of the 67 Hz pitch mode (the model's 2 ms gives 7)
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def model():
    return load_model()


def rigid_inertia(ks) -> np.ndarray:
    """Inertia (kg m^2, F_f axes) of the undeformed kite about its centre of mass, from the model's masses."""
    m = ks.model
    rc = ks.r_com_f
    J = fuselage_inertia(m.fuselage_mass_kg, m.fuselage.radius_m, m.fuselage.length_m)
    J = J + m.fuselage_mass_kg * (rc @ rc * np.eye(3) - np.outer(rc, rc))
    for wb in ks.wings.values():
        for node, mk in zip(wb.mass_nodes, wb.node_masses):
            p = wb.C_fw @ np.r_[wb.mesh_xy[node], 0.0] + wb.r_fw_f - rc
            J += mk * (p @ p * np.eye(3) - np.outer(p, p))
    return J


def fly(model, theta_d, t_end, *, roll=0.0, pitch=0.0, yaw=0.0, step_s=STEP_S):
    """Rigid kite (frozen wings), control only; returns (t, C_fa, omega_f, ks) sampled every step."""
    m = model.replace(initial__roll_rad=float(roll), initial__pitch_rad=float(pitch), initial__yaw_rad=float(yaw))
    ks = build(m, BuildOptions(aero=False, control=True, tether=False, gravity=False, step_s=step_s,
                               schedule=Schedule.constant(theta_d, 0.0)))
    freeze_wings(ks)
    rec = []

    sd = ks.mbs.systemData

    def post(mbs, t):
        if rec and t <= rec[-1][0]:
            return True
        _, C_af, _, w = ks.fuselage_state()
        rec.append((t, C_af.T.copy(), w.copy(), np.array(sd.GetODE1Coordinates())))
        return True

    ks.mbs.SetPostStepUserFunction(post)
    post(ks.mbs, 0.0)
    with exudyn_quiet():
        assert ks.solve(t_end)
    t = np.array([r[0] for r in rec])
    ks.xi_history = np.array([r[3] for r in rec])        # the controller's integral states, per step (test record)
    return t, np.array([r[1] for r in rec]), np.array([r[2] for r in rec]), ks


def closed_form_inertia(model) -> np.ndarray:
    """Inertia (kg m^2, F_f axes) of the undeformed kite about its centre of mass, by hand: the fuselage a thin-walled
    cylinder along f2 (m (R^2/2 + L^2/12), m R^2, same), each wing a thin uniform c x l plate (m c^2/12, m l^2/12,
    m (c^2 + l^2)/12 about its centroid) centred at (+-(R + l/2), y_LE - c/2, 0), moved to the c.o.m. (parallel axes)."""
    mf, R, L = model.fuselage_mass_kg, model.fuselage.radius_m, model.fuselage.length_m
    w = model.wing
    y_w = w.leading_edge_position_m - w.chord_m / 2
    rc = np.array([0.0, 2 * w.mass_kg * y_w / (mf + 2 * w.mass_kg), 0.0])

    def moved(mass, d):
        return mass * (d @ d * np.eye(3) - np.outer(d, d))

    J = np.diag([mf * (R ** 2 / 2 + L ** 2 / 12), mf * R ** 2, mf * (R ** 2 / 2 + L ** 2 / 12)]) + moved(mf, -rc)
    for side in (1.0, -1.0):
        J += w.mass_kg / 12 * np.diag([w.chord_m ** 2, w.span_m ** 2, w.chord_m ** 2 + w.span_m ** 2])
        J += moved(w.mass_kg, np.array([side * (R + w.span_m / 2), y_w, 0.0]) - rc)
    return J


def linear_poles(J, pid):
    return np.roots([J, pid.kd_N_m_s, 2 * pid.kp_N_m + pid.ki_N_m_per_s * pid.k_s, 2 * pid.ki_N_m_per_s])


def test_rigid_inertia_and_closed_loop_poles(model):
    ks = build(model, BuildOptions(aero=False, control=True, tether=False, gravity=False))
    J = rigid_inertia(ks)
    # the model's mass nodes (Gauss points: exact for the plate's second moments) against the closed form: sums of
    # ~40 products of O(1) numbers, ~1e2 eps of the largest entry (measured 3e-16 relative); 1e-12
    np.testing.assert_allclose(J, closed_form_inertia(model), rtol=0, atol=1e-12 * np.abs(J).max())
    pid = ks.flight.pid
    p = linear_poles(J[0, 0], pid)
    fast = p[np.abs(p.imag) > 0]
    wn = float(np.abs(fast[0]))
    zeta = float(-fast[0].real / wn)
    print(f"\nrigid kite inertia about the c.o.m. (kg m^2): diag {np.diag(J).round(4)}")
    for axis, Jx in zip(("pitch", "roll", "yaw"), np.diag(J)):
        pp = linear_poles(Jx, pid)
        f = pp[np.abs(pp.imag) > 0][0]
        print(f"  {axis}: omega_n = {abs(f):.1f} rad/s ({abs(f) / 2 / np.pi:.1f} Hz), zeta = {-f.real / abs(f):.3f}, "
              f"slow pole {pp[np.abs(pp.imag) == 0][0].real:.4f} 1/s")
    # the fast pair of J s^3 + k_d s^2 + (2 k_p + k_i k) s + 2 k_i against the PD oscillator's J s^2 + k_d s + 2 k_p:
    # they differ by the k_i k term (2.5e-3 of 2 k_p, 1.3e-3 in omega_n) and the slow pole's coupling (|slow / fast|
    # = 2e-4): 0.01 bounds both
    assert wn == pytest.approx(np.sqrt(2 * pid.kp_N_m / J[0, 0]), rel=0.01)
    assert zeta == pytest.approx(pid.kd_N_m_s / (2 * np.sqrt(2 * pid.kp_N_m * J[0, 0])), rel=0.01)
    # the slow pole, to first order in s (the J s^3 and k_d s^2 terms are k_d |s| / (2 k_p + k_i k) = 2.5e-4 of the
    # linear one): s = -2 k_i / (2 k_p + k_i k) = -0.0998 /s; 1e-3 relative
    slow = p[np.abs(p.imag) == 0].real
    assert slow == pytest.approx(-2 * pid.ki_N_m_per_s / (2 * pid.kp_N_m + pid.ki_N_m_per_s * pid.k_s), rel=1e-3)


def test_pitch_step_settles_without_steady_error(model):
    theta = np.radians(10.0)
    t, C, w, ks = fly(model, theta, 0.6)
    pitch = np.array([euler_from_dcm(c)[1] for c in C])
    err = pitch - theta
    # linear reference step response
    J = rigid_inertia(ks)[0, 0]
    pid = ks.flight.pid
    kp, kd, ki, k = pid.kp_N_m, pid.kd_N_m_s, pid.ki_N_m_per_s, pid.k_s
    sys = sg.TransferFunction([2 * kp, 2 * ki], [J, kd, 2 * kp + ki * k, 2 * ki])
    tu = np.linspace(0.0, t[-1], len(t))
    assert np.allclose(t, tu, rtol=0, atol=4 * len(t) * EPS * t[-1])     # Exudyn's time: a sum of N equal steps
    _, y = sg.step(sys, T=tu)
    err_lin = theta * (y - 1)
    overshoot = (pitch.max() - theta) / theta
    late = t >= 0.05
    settle = t[np.nonzero(np.abs(err) > 1e-3)[0][-1] + 1]
    print(f"\n10 deg pitch step: overshoot {100 * overshoot:.1f} % (linear {100 * (y.max() - 1):.1f} %), "
          f"settled to 1e-3 rad at {1000 * settle:.1f} ms, residual at 0.05 s {err[late][0]:.2e} rad "
          f"(linear {err_lin[late][0]:.2e}), at {t[-1]:.2f} s {err[-1]:.2e} rad")
    assert np.all(np.abs(err[late]) < 1e-3)                   # the linear residual at 0.05 s: 3.9e-4 rad
    assert settle < 0.05
    assert 0.05 < overshoot < 0.25                              # zeta 0.53: 14 % linear
    # what is left is the slow integral mode of the linear loop, decaying to zero (no steady error). The law's error
    # measure sin(2 phi) differs from the linear 2 phi by (2 phi)^2 / 6 = 2 % during the 10 deg transient, and the
    # step's discretisation adds < 1 % (measured 0.6 % in all): 0.1
    assert err[late][0] == pytest.approx(err_lin[late][0], rel=0.1)
    slow = linear_poles(J, pid)
    slow = float(slow[np.abs(slow.imag) == 0].real[0])
    i0, i1 = np.searchsorted(t, 0.1), len(t) - 1
    # from 0.1 s on only the slow mode is left (the fast pair has decayed by e^-22): the ratio is e^(s dt) = 0.951 up
    # to Newton's tolerance on a residual of ~1e-4 rad (measured 6e-8); asserted 1e-4
    assert err[i1] / err[i0] == pytest.approx(np.exp(slow * (t[i1] - t[i0])), abs=1e-4)
    # roll and yaw stay zero (a pure pitch problem), up to Newton's stopping test: 1e-7 of each step's residual,
    # which carries control torques of k_p x 0.35 rad = 1.4e4 N m, leaves ~1e-3 N m on the other axes (measured
    # 3.3e-6 rad). 1e-4 rad is 30x that and 1e-3 of the 0.17 rad a torque on the wrong axis would give
    roll_yaw = np.array([euler_from_dcm(c)[::2] for c in C])
    assert np.abs(roll_yaw).max() < 1e-4


@pytest.mark.parametrize("roll_deg, pitch_deg", [(179.0, 0.0), (0.0, 90.0)])
def test_large_initial_attitudes_converge(model, roll_deg, pitch_deg):
    """From 179 deg roll (nearly the law's unstable equilibrium at 180 deg) and 90 deg pitch to theta_d = 0.

    Physically settled after 0.6 s: at rest, and the attitude error is what the integral state holds,
    K_p e + K_i xi = 0 (the 10 s slow integral mode, which then decays to zero; not waited for). The
    integral collects the large error of the transient, so this residual is a few mrad here."""
    t, C, w, ks = fly(model, 0.0, 0.6, roll=np.radians(roll_deg), pitch=np.radians(pitch_deg))
    C_da = desired_dcm(0.0)
    dist = np.linalg.norm(C - C_da, axis=(1, 2))
    angle = np.degrees(np.arccos(np.clip((np.einsum("nij,ij->n", C, C_da) - 1) / 2, -1, 1)))
    i10 = np.nonzero(angle > 1.0)[0][-1] + 1
    print(f"\nroll {roll_deg} / pitch {pitch_deg} deg: within 1 deg at {t[i10]:.3f} s, "
          f"||C_fa - C_da|| = {dist[-1]:.2e} and |omega| = {np.linalg.norm(w[-1]):.1e} rad/s at {t[-1]:.1f} s")
    pid = ks.flight.pid
    e = pid.attitude_error(C[-1], C_da)
    xi = ks.xi_history[-1]
    balance = np.linalg.norm(pid.kp_N_m * e + pid.ki_N_m_per_s * xi)
    print(f"   residual |e| = {np.linalg.norm(e):.2e} rad held by the integral: |K_p e + K_i xi| = {balance:.2f} N m "
          f"(K_p |e| = {pid.kp_N_m * np.linalg.norm(e):.0f} N m)")
    assert dist[0] > 1.4
    # physical settling, not rounding: the integral holds a few mrad (measured ||C - C_d|| <= 9e-3, |omega| 4e-3)
    assert dist[-1] < 2e-2 and np.linalg.norm(w[-1]) < 1e-2
    # at rest K_p e + K_i xi balances but for what the slow mode still moves (k_d omega + J omega'): measured 2.5e-4
    assert balance < 0.02 * pid.kp_N_m * np.linalg.norm(e)
    assert t[i10] < 0.4


def test_law_is_invariant_under_a_rotation_of_the_ground_frame(model):
    """Problem A: desired F_d = F_a, initial C_fd0. Problem B: the ground frame rotated by R = C_1(beta):
    desired C_da = C_1(beta), initial C_fa0 = C_fd0 R. The relative attitude C_fd(t) and omega_f(t) agree."""
    C_fd0 = dcm_from_euler(np.radians(40.0), np.radians(-30.0), np.radians(60.0))
    beta = np.radians(70.0)
    R = C1(beta)
    # Newton to 1e-7 of each step's residual (the flights' default is 1e-5): the comparison below is at its level
    model = model.replace(simulation__newton_relative_tolerance=1e-7)
    tA, CA, wA, _ = fly(model, 0.0, 0.3, **dict(zip(("roll", "pitch", "yaw"), euler_from_dcm(C_fd0))))
    tB, CB, wB, _ = fly(model, beta, 0.3, **dict(zip(("roll", "pitch", "yaw"), euler_from_dcm(C_fd0 @ R))))
    assert np.array_equal(tA, tB)
    C_fdA = CA
    C_fdB = CB @ R.T
    dC = np.abs(C_fdA - C_fdB).max()
    dw = np.abs(wA - wB).max()
    print(f"\nground-frame rotation 70 deg about a1: max |C_fd^A - C_fd^B| = {dC:.1e}, max |omega^A - omega^B| = "
          f"{dw:.1e} rad/s (peak |omega| {np.abs(wA).max():.1f} rad/s)")
    # the initial attitude through Euler angles and back: three rotations, an arcsin and two atan2: ~10 eps
    assert np.linalg.norm(C_fdA[0] - C_fd0) < 1e-12
    # both runs solve the same equations, each to Newton's tolerance (1e-7 of the step's residual, which carries
    # torques of up to k_p x 1.3 rad = 5e4 N m): they agree at that level, not to rounding (measured dC 1.4e-8,
    # dw 4e-7 of the peak rate). 1e-6 / 1e-5 leave ~70x and ~25x; a frame error would show at O(1)
    assert dC < 1e-6 and dw < 1e-5 * np.abs(wA).max()
    # and the motion is not trivial: a 75 deg rotation to within the integral's slow-mode residual
    assert np.linalg.norm(C_fdA[-1] - np.eye(3)) < 1e-2
