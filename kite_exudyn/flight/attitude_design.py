"""The surfaces-mode attitude gains from the linearised kite: inertia, aerodynamic stiffness and damping per body
axis, the surfaces' authority, pole placement and the loop margins with the servo and the control step.

Entry points: :func:`linearise_attitude` (a built system at a steady state -> :class:`AttitudeLinearisation`),
:func:`design_surface_gains` (model -> :class:`GainDesign`, the gains and margins per axis), :func:`format_design`.

Method (the state method): the kite is held at the full-model trim (:func:`kite_exudyn.flight.trim.trim_full_model`,
the state of a trim-hold flight; dynamic pressure about 125 Pa). About its centre of mass c and each body axis a
(f1 pitch, f2 roll, f3 yaw):

- the inertia I_a = 2 KE / |omega|^2 of the rigid rotation omega = a about c (Exudyn's kinetic energies of the
  fuselage and both flexible wings);
- the aerodynamic stiffness M_att = dM_a/dphi and damping M_rate = dM_a/dphi' by central differences of the load
  pass's aerodynamic moment about c, the kite turned rigidly about c (every rigid node's position and Euler
  parameters), the Jones and filter states reset to their steady values at the new angles of attack (the
  quasi-steady derivatives: the design frequencies, < 15 rad/s, are below k = 0.15 at the tail);
- the authority M_max,a = sum_j |B_aj| delta_max,j (every surface at its travel on axis a alone) from B of the pass.

Per axis the DCM PID's gains place the poles at omega (zeta = 0.8, integral pole 0.25 omega;
:func:`kite_exudyn.control.dcm_pid_for_poles`); omega is the largest of a scan for which the loop with the servo
lag 1/(T s + 1) and the control step's delay (half a step of the held command plus the step's ramp: T_c) keeps a
phase margin >= 35 deg and a gain margin >= 10 dB (pitch is statically unstable at the design point, M_att > 0:
its phase margin peaks near 43 deg), and for which a 5 deg error asks for no more than half the
authority ((2 k_p + k k_i) 5 deg <= M_max / 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..aero import AeroSurfaces
from ..control import attitude_loop, dcm_pid_for_poles, loop_margins
from .trim import build_at_trim, trim_full_model
from ..engine import load_exudyn

__all__ = ["AttitudeLinearisation", "GainDesign", "linearise_attitude", "design_surface_gains", "format_design"]

AXIS_NAMES = ("f1 pitch", "f2 roll", "f3 yaw")


@dataclass(frozen=True)
class AttitudeLinearisation:
    """Per body axis (f1, f2, f3): ``inertia_kg_m2``, ``stiffness_N_m`` (dM/dphi per rad), ``damping_N_m_s``
    (dM/dphi' per rad/s); ``B`` (3, 5) the control effectiveness; ``dynamic_pressure_Pa`` at the fuselage."""

    inertia_kg_m2: np.ndarray
    stiffness_N_m: np.ndarray
    damping_N_m_s: np.ndarray
    B: np.ndarray
    dynamic_pressure_Pa: float


def _rodrigues(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def linearise_attitude(ks, t: float = 0.0) -> AttitudeLinearisation:
    """linearise_attitude(ks) -> AttitudeLinearisation at the system's current (steady, at rest) state (module
    docstring). ``ks`` a built surfaces-mode :class:`kite_exudyn.flight.assembly.KiteSystem`."""
    exu = load_exudyn()
    from exudyn.rigidBodyUtilities import (AngularVelocity2EulerParameters_t, EulerParameters2RotationMatrix,
                                           RotationMatrix2EulerParameters)
    mbs, fl = ks.mbs, ks.flight
    sd = mbs.systemData
    q0 = np.array(sd.GetODE2Coordinates())
    qt0 = np.zeros_like(q0)
    x0 = np.array(sd.GetODE1Coordinates())
    surf = AeroSurfaces.from_model(ks.model)
    nodes = [ks.node_fuselage, ks.wings["right"].node_ref, ks.wings["left"].node_ref]
    idx = [mbs.GetNodeODE2Index(n) for n in nodes]
    refs = [np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), float) for n in nodes]
    base = fl.evaluate(t, q0, qt0, x0)
    c = base.r_f + base.A_f @ np.asarray(ks.r_com_f)
    i1 = fl.i_ode1

    def steady(q, qt):
        x = x0.copy()
        for _ in range(3):                   # angles of attack -> steady Jones/filter states -> pass
            lp = fl.evaluate(t, q, qt, x)
            x[i1:i1 + 30] = surf.initial_state(lp.aero.alpha_qc_rad).ravel()
        return fl.evaluate(t, q, qt, x)

    def moment(lp):
        return base.A_f.T @ np.cross(lp.points - c, lp.point_forces).sum(axis=0)

    def turned(axis_a, angle):
        R = _rodrigues(axis_a, angle)
        q = q0.copy()
        for i, ref in zip(idx, refs):
            p, e = ref[:3] + q0[i:i + 3], ref[3:] + q0[i + 3:i + 7]
            A = np.asarray(EulerParameters2RotationMatrix(e))
            e2 = np.asarray(RotationMatrix2EulerParameters(R @ A))
            e2 = e2 if e2 @ e >= 0 else -e2
            q[i:i + 3] = c + R @ (p - c) - ref[:3]
            q[i + 3:i + 7] = e2 - ref[3:]
        return q

    def spinning(axis_a, rate):
        qt = qt0.copy()
        w = np.asarray(axis_a, float) * rate
        for i, ref in zip(idx, refs):
            p, e = ref[:3] + q0[i:i + 3], ref[3:] + q0[i + 3:i + 7]
            qt[i:i + 3] = np.cross(w, p - c)
            qt[i + 3:i + 7] = AngularVelocity2EulerParameters_t(w, e)
        return qt

    O = exu.OutputVariableType
    bodies = [ks.body_fuselage] + [wb.obj for wb in ks.wings.values()]
    h_a, h_r = 1e-4, 1e-3
    I, K, D = np.zeros(3), np.zeros(3), np.zeros(3)
    qt_saved = np.array(sd.GetODE2Coordinates_t())
    for a in range(3):
        axis = base.A_f[:, a]
        K[a] = (moment(steady(turned(axis, h_a), qt0))[a] - moment(steady(turned(axis, -h_a), qt0))[a]) / (2 * h_a)
        D[a] = (moment(steady(q0, spinning(axis, h_r)))[a] - moment(steady(q0, spinning(axis, -h_r)))[a]) / (2 * h_r)
        sd.SetODE2Coordinates_t(list(spinning(axis, 1.0)))
        I[a] = 2.0 * sum(mbs.GetObjectOutputBody(b, O.KineticEnergy, localPosition=[0.0, 0.0, 0.0]) for b in bodies)
    sd.SetODE2Coordinates_t(list(qt_saved))
    rho = ks.model.environment.air_density_kg_m3
    v_rel = base.v_f - base.wind_points[9]
    return AttitudeLinearisation(I, K, D, base.effectiveness.copy(), 0.5 * rho * float(v_rel @ v_rel))


@dataclass(frozen=True)
class GainDesign:
    """The surfaces-mode gains per axis (f1, f2, f3) and what they rest on: ``lin`` the linearisation, ``omega_rad_s``
    the chosen pole, ``authority_N_m`` M_max, ``kp``/``kd``/``ki`` the DCM PID gains, ``margins`` per axis
    (:func:`kite_exudyn.control.loop_margins`), ``limit`` per axis: what bounded omega (margins | authority | scan)."""

    lin: AttitudeLinearisation
    omega_rad_s: np.ndarray
    authority_N_m: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    margins: list
    limit: list

    @property
    def pitch_rate_bound_rad_s(self) -> float:
        """The planner's pitch-rate bound: half the pitch authority over the pitch damping (at this rate the
        aerodynamic damping moment takes half of what the surfaces can give)."""
        return float(0.5 * self.authority_N_m[0] / abs(self.lin.damping_N_m_s[0]))


ZETA, INTEGRAL_RATIO, PM_MIN_DEG, GM_MIN_DB, ERROR_REF_RAD = 0.8, 0.25, 35.0, 10.0, math.radians(5.0)


def design_surface_gains(model, lin: AttitudeLinearisation | None = None) -> GainDesign:
    """design_surface_gains(model) -> GainDesign (module docstring): linearise at the full-model trim (or use
    ``lin``), then scan omega per axis."""
    if lin is None:
        m = model.replace(control__actuation="surfaces")
        ks = build_at_trim(m, trim_full_model(m), duration_s=1.0)
        lin = linearise_attitude(ks)
    cs = model.control_surfaces
    lo, hi = (np.array(v) for v in cs.limits())
    dmax = np.minimum(-lo, hi)
    authority = np.abs(lin.B) @ dmax
    T, delay = cs.servo_time_constant_s, cs.control_step_s
    k = model.control.k_s
    w_grid = np.logspace(-2, 3, 4000)
    omegas, gains, margins, limits = [], [], [], []
    for a in range(3):
        best = None
        why = "scan"
        for w in np.linspace(0.25, 30.0, 120):          # the largest omega meeting all three conditions
            kp, kd, ki = dcm_pid_for_poles(lin.inertia_kg_m2[a], lin.stiffness_N_m[a], lin.damping_N_m_s[a], w,
                                           ZETA, INTEGRAL_RATIO, k)
            if min(kp, kd, ki) < 0:
                continue
            mg = loop_margins(attitude_loop(lin.inertia_kg_m2[a], lin.stiffness_N_m[a], lin.damping_N_m_s[a], kp, kd,
                                            ki, k, T, delay, w_grid), w_grid)
            if (2 * kp + k * ki) * ERROR_REF_RAD > 0.5 * authority[a]:
                why = "authority"
                continue
            if mg["phase_margin_deg"] < PM_MIN_DEG or mg["gain_margin_dB"] < GM_MIN_DB:
                why = "margins"
                continue
            best = (w, (kp, kd, ki), mg)
            why = "scan"
        if best is None:
            raise RuntimeError(f"design_surface_gains: no pole on axis {AXIS_NAMES[a]} meets the margins")
        omegas.append(best[0])
        gains.append(best[1])
        margins.append(best[2])
        limits.append(why)
    g = np.array(gains)
    return GainDesign(lin, np.array(omegas), authority, g[:, 0], g[:, 1], g[:, 2], margins, limits)


def format_design(d: GainDesign) -> str:
    """The design as a Markdown table (one row per axis)."""
    rows = ["| axis | I (kg m^2) | M_att (N m/rad) | M_rate (N m s/rad) | authority (N m) | omega (rad/s) | bound | "
            "k_p (N m) | k_d (N m s) | k_i (N m/s) | phase margin (deg) | gain margin (dB) | crossover (rad/s) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    L = d.lin
    for a in range(3):
        m = d.margins[a]
        rows.append(f"| {AXIS_NAMES[a]} | {L.inertia_kg_m2[a]:.3f} | {L.stiffness_N_m[a]:.1f} | {L.damping_N_m_s[a]:.2f} | "
                    f"{d.authority_N_m[a]:.0f} | {d.omega_rad_s[a]:.2f} | {d.limit[a]} | {d.kp[a]:.1f} | {d.kd[a]:.2f} | "
                    f"{d.ki[a]:.1f} | {m['phase_margin_deg']:.1f} | {m['gain_margin_dB']:.1f} | {m['crossover_rad_s']:.2f} |")
    return "\n".join(rows) + (f"\n\ndynamic pressure at the design point: {L.dynamic_pressure_Pa:.0f} Pa; planner "
                               f"pitch-rate bound {d.pitch_rate_bound_rad_s:.3f} rad/s")
