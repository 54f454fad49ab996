"""Plain-float hot path of :class:`kite_exudyn.assembly.FlightLoads` (issue 3 speed target).

Entry points: :class:`FastFlight` (``FastFlight(flight_loads)``, ``kernel.compute(t, q, qt, x) -> dict``,
the same dict as ``FlightLoads.compute``), and the single laws it is built from, each checked against
the readable pure-law modules in ``tests/test_fastkernel.py`` (to 1e-12 relative):
:func:`aero_point` (= one row of :meth:`kite_exudyn.aero.AeroSurfaces.evaluate`),
:class:`FastWind` (= :meth:`kite_exudyn.wind.Wind.velocity`), :class:`FastPid`
(= :meth:`kite_exudyn.control.DcmPid.torque_and_rate` with ``desired_dcm(theta)``),
:func:`tether_law` (= :func:`kite_exudyn.tether.force_on_kite`), :func:`ep_kinematics`
(= ``assembly._ep_kinematics``).

Why: the numpy version spends ~500 us per state in ~150 small-array operations (numpy's per-call
overhead, ~1 us each), for ~300 flops of real work. Here the per-point law is scalar Python on
floats (``math`` functions), the modal sums are two small matmuls per wing, and numpy arrays are
built only once, for the returned dict. The pure modules stay the source of truth: nothing here is
used outside the solver's hot path.
"""

from __future__ import annotations

import math

import numpy as np

from .aero import JONES_A, JONES_C, AeroResult

__all__ = ["FastFlight", "FastWind", "FastPid", "aero_point", "tether_law", "ep_kinematics"]

_sqrt, _atan2, _asin, _sin, _cos = math.sqrt, math.atan2, math.asin, math.sin, math.cos
_CJ0, _CJ1 = float(JONES_C[0]), float(JONES_C[1])
_A00, _A01 = float(JONES_A[0, 0]), float(JONES_A[0, 1])


def ep_kinematics(e0, e1, e2, e3, d0, d1, d2, d3):
    """Rotation matrix rows (9 floats, row-major, body -> ground) and local angular velocity (3 floats)
    from Euler parameters ``e`` and their rates ``d`` (Exudyn's formulas, not normalised)."""
    A = (e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3, 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2),
         2 * (e1 * e2 + e0 * e3), e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3, 2 * (e2 * e3 - e0 * e1),
         2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3)
    w = (2.0 * (-e1 * d0 + e0 * d1 + e3 * d2 - e2 * d3),
         2.0 * (-e2 * d0 - e3 * d1 + e0 * d2 + e1 * d3),
         2.0 * (-e3 * d0 + e2 * d1 - e1 * d2 + e0 * d3))
    return A, w


def aero_point(vq0, vq1, vq2, vm0, vm1, vm2, s0, s1, s2, c0, c1, c2, x0, x1, x2,
               area, C2, bC1, drag_a, drag_b, side, inv_b, half_rho, omega_f, u_min):
    """One load point of the strip law (see :meth:`AeroSurfaces.evaluate` for the equations).

    Returns (f0, f1, f2, r0, r1, r2, alpha_qc, C_L, l0, l1, l2, d0, d1, d2, C_D, speed):
    force, state rates, angle of attack, lift coefficient, lift, drag, drag coefficient, airspeed.
    ``side`` = side area x sideslip coefficient (0 except the fuselage).
    """
    n0 = s1 * c2 - s2 * c1
    n1 = s2 * c0 - s0 * c2
    n2 = s0 * c1 - s1 * c0
    uc = c0 * vq0 + c1 * vq1 + c2 * vq2
    un = n0 * vq0 + n1 * vq1 + n2 * vq2
    mc = c0 * vm0 + c1 * vm1 + c2 * vm2
    mn = n0 * vm0 + n1 * vm1 + n2 * vm2
    alpha = _atan2(-un, uc)
    aq = _asin(_sin(alpha * 2.0)) * 0.5
    am = _asin(_sin(_atan2(-mn, mc) * 2.0)) * 0.5
    speed = _sqrt(vq0 * vq0 + vq1 * vq1 + vq2 * vq2)
    U = speed if speed > u_min else u_min
    alpha_rate = omega_f * (am - x2)
    C_L = C2 * (x0 * _CJ0 + x1 * _CJ1 + 0.5 * aq) + bC1 * alpha_rate / U
    C_D = drag_a + drag_b * C_L * C_L
    qd = half_rho * area * speed
    k = qd * C_L
    l0 = (uc * n0 - un * c0) * k
    l1 = (uc * n1 - un * c1) * k
    l2 = (uc * n2 - un * c2) * k
    kd = -qd * C_D
    d0, d1, d2 = vq0 * kd, vq1 * kd, vq2 * kd
    if side != 0.0:
        us = s0 * vq0 + s1 * vq1 + s2 * vq2
        ks = half_rho * side * abs(us) * us
        d0 -= ks * s0
        d1 -= ks * s1
        d2 -= ks * s2
    rs = U * inv_b
    return (l0 + d0, l1 + d1, l2 + d2, rs * (x0 * _A00 + x1 * _A01 + aq), rs * x0, alpha_rate,
            alpha, C_L, l0, l1, l2, d0, d1, d2, C_D, speed)


def tether_law(r0, r1, r2, v0, v1, v2, s, st, k, c):
    """(f, e, edot, d): tension max(0, k e + c edot), stretch |r| - s, its rate, and |r| (SPEC §5)."""
    d = _sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    e = d - s
    edot = (r0 * v0 + r1 * v1 + r2 * v2) / d - st
    f = k * e + c * edot
    return (f if f > 0.0 else 0.0), e, edot, d


class FastWind:
    """Plain-float :meth:`Wind.velocity` of a :class:`kite_exudyn.wind.Wind` (shear + spline gusts).

    ``gust(t) -> (g0, g1, g2)``; ``air(t, z, g) -> (w0, w1, w2)`` for a height z and that gust.
    A wind given as a function (``Wind.from_function``) is not handled here: ``supported`` is False.
    """

    def __init__(self, wind):
        self.wind = wind
        self.supported = wind.function is None
        self.shear = wind.shear
        self.coef = wind._coef_speed
        self.p = wind.exponent
        self.U = wind.reference_speed_m_s
        self.gusts = wind.gusts
        if self.gusts:
            self.t0, self.h, self.n_int = wind._t0, wind._h, wind._n_int
            self.c = [tuple(row) for row in np.asarray(wind._c).reshape(wind._n_int, 12).tolist()]

    def gust(self, t):
        if not self.gusts:
            return 0.0, 0.0, 0.0
        u = (t - self.t0) / self.h
        if not (0.0 <= u <= self.n_int):
            self.wind._locate(t)          # raises the pure module's ValueError
        i = min(int(u), self.n_int - 1)
        dt = t - (self.t0 + i * self.h)
        c = self.c[i]
        return (((c[0] * dt + c[3]) * dt + c[6]) * dt + c[9],
                ((c[1] * dt + c[4]) * dt + c[7]) * dt + c[10],
                ((c[2] * dt + c[5]) * dt + c[8]) * dt + c[11])

    def shear_speed(self, z):
        if not self.shear:
            return self.U
        if not z > 0.0:
            self.wind.shear_speed(np.array([z]))   # raises the pure module's ValueError
        return self.coef * z ** self.p


class FastPid:
    """Plain-float DCM PID (:class:`kite_exudyn.control.DcmPid`) with C_da = desired_dcm(theta) = C_1(theta)."""

    def __init__(self, pid):
        def three(v):
            a = np.broadcast_to(np.asarray(v, dtype=float), (3,))
            return tuple(float(e) for e in a)
        self.kp, self.kd, self.ki = three(pid.kp_N_m), three(pid.kd_N_m_s), three(pid.ki_N_m_s)
        self.k = float(pid.k_s)

    def torque_and_rate(self, A, w, xi, theta):
        """A: rotation rows of C_af (body -> ground, 9 floats); w: omega_f; xi: integral; theta: desired pitch.

        C_fa = A^T, C_da = C_1(theta) = [[1,0,0],[0,c,s],[0,-s,c]], C_fd = C_fa C_da^T,
        e = (C_fd - C_fd^T)^v; returns (tau_f, dxi/dt) as 3-tuples.
        """
        c, s = _cos(theta), _sin(theta)
        # C_fa[i][j] = A[3 j + i]; C_da^T columns: col0 = (1,0,0), col1 = (0,c,s), col2 = (0,-s,c)
        # C_fd[i][k] = sum_j C_fa[i][j] C_da[k][j]
        # C_fd[2][1] = C_fa[2].(0,c,s); C_fd[1][2] = C_fa[1].(0,-s,c); ...
        f10 = A[1] * 1.0 + A[4] * 0.0 + A[7] * 0.0
        f01 = A[0] * 0.0 + A[3] * c + A[6] * s
        f21 = A[2] * 0.0 + A[5] * c + A[8] * s
        f12 = A[1] * 0.0 + A[4] * (-s) + A[7] * c
        f02 = A[0] * 0.0 + A[3] * (-s) + A[6] * c
        f20 = A[2] * 1.0 + A[5] * 0.0 + A[8] * 0.0
        e0, e1, e2 = f21 - f12, f02 - f20, f10 - f01
        kp, kd, ki, k = self.kp, self.kd, self.ki, self.k
        return ((kp[0] * e0 - kd[0] * w[0] + ki[0] * xi[0], kp[1] * e1 - kd[1] * w[1] + ki[1] * xi[1],
                 kp[2] * e2 - kd[2] * w[2] + ki[2] * xi[2]),
                (e0 - k * w[0], e1 - k * w[1], e2 - k * w[2]))


class FastFlight:
    """The whole :meth:`FlightLoads.compute` in plain floats, built from a bound FlightLoads' tables."""

    def __init__(self, fl):
        self.fl = fl
        ks, o = fl.ks, fl.ks.options
        self.aero = bool(fl.n_aero)
        self.control = bool(o.control)
        self.twist = bool(fl.twist)
        self.wind = FastWind(o.wind) if self.aero else None
        self.pid = FastPid(fl.pid)
        sf = fl.surfaces
        self.consts = [tuple(float(v) for v in row) for row in
                       zip(sf.area_m2, sf.C2, sf._bC1, sf.drag_a, sf.drag_b, sf._side, sf._inv_b)]
        self.u_min = float(sf.u_min_m_s)
        self.half_rho = 0.5 * fl.rho
        self.omega_filter = float(fl.omega_filter)
        self.wt = {}
        for side, (X0, Phi, Phx, Phy, sgn) in fl.wing_tables.items():
            M = np.ascontiguousarray(np.vstack([Phi, Phx[:3], Phy[:3]]))      # (12, N): w, slope, twist
            self.wt[side] = (X0[:, :2].tolist(), M, np.ascontiguousarray(Phi), float(sgn))
        self.body = (fl.body_qc.tolist(), fl.body_mc.tolist(), fl.body_es.tolist(), fl.body_ec.tolist())
        tp = ks.model.tether
        self.k_t, self.c_t = float(tp.stiffness_N_m), float(tp.damping_N_s_m)
        self.rc = [float(v) for v in ks.r_com_f]
        self.ref_f = np.asarray(fl.ref_f, dtype=float).tolist()
        self.i_w = {s: (int(j), np.asarray(r, dtype=float).tolist()) for s, (j, r) in fl.i_w.items()}

    def compute(self, t, q, qt, x) -> dict:
        fl = self.fl
        t = float(t)
        ql = q.tolist()
        qtl = qt.tolist()
        i, ref = fl.i_f, self.ref_f
        rf = (ref[0] + ql[i], ref[1] + ql[i + 1], ref[2] + ql[i + 2])
        vf = (qtl[i], qtl[i + 1], qtl[i + 2])
        A, w = ep_kinematics(ref[3] + ql[i + 3], ref[4] + ql[i + 4], ref[5] + ql[i + 5], ref[6] + ql[i + 6],
                             qtl[i + 3], qtl[i + 4], qtl[i + 5], qtl[i + 6])
        a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
        w0, w1, w2 = w
        out = {"r_f": np.array(rf), "A_f": np.array(A).reshape(3, 3), "v_f": np.array(vf), "omega_f": np.array(w)}
        tq0 = tq1 = tq2 = 0.0
        if self.aero:
            xl = x.tolist()
            P, VQ, VM, ES, EC = [], [], [], [], []
            for side in ("right", "left"):
                j, refw = self.i_w[side]
                B, ww = ep_kinematics(refw[3] + ql[j + 3], refw[4] + ql[j + 4], refw[5] + ql[j + 5],
                                      refw[6] + ql[j + 6], qtl[j + 3], qtl[j + 4], qtl[j + 5], qtl[j + 6])
                b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
                o0, o1, o2 = ww
                rw0, rw1, rw2 = refw[0] + ql[j], refw[1] + ql[j + 1], refw[2] + ql[j + 2]
                vw0, vw1, vw2 = qtl[j], qtl[j + 1], qtl[j + 2]
                k = fl.i_q[side]
                XY, M, Phi, sgn = self.wt[side]
                qe = q[k:k + fl.N]
                zz = (M @ qe).tolist()
                zt = (Phi @ qt[k:k + fl.N]).tolist()
                for n in range(6):
                    ux, uy = XY[n]
                    uz = zz[n]
                    # omega x u (+ elastic rate along the wing-frame z)
                    dx = o1 * uz - o2 * uy
                    dy = o2 * ux - o0 * uz
                    dz = o0 * uy - o1 * ux + zt[n]
                    v = (vw0 + b0 * dx + b1 * dy + b2 * dz, vw1 + b3 * dx + b4 * dy + b5 * dz,
                         vw2 + b6 * dx + b7 * dy + b8 * dz)
                    if n < 3:
                        P.append((rw0 + b0 * ux + b1 * uy + b2 * uz, rw1 + b3 * ux + b4 * uy + b5 * uz,
                                  rw2 + b6 * ux + b7 * uy + b8 * uz))
                        VQ.append(v)
                        sl = zz[6 + n]
                        inv = 1.0 / _sqrt(1.0 + sl * sl)
                        es = (inv, 0.0, sl * inv)
                        if self.twist:
                            ec = (0.0, 1.0, zz[9 + n])
                            dd = ec[0] * es[0] + ec[1] * es[1] + ec[2] * es[2]
                            ec = (ec[0] - dd * es[0], ec[1] - dd * es[1], ec[2] - dd * es[2])
                            nn = _sqrt(ec[0] * ec[0] + ec[1] * ec[1] + ec[2] * ec[2])
                            ec = (ec[0] / nn, ec[1] / nn, ec[2] / nn)
                        else:
                            ec = (0.0, 1.0, 0.0)
                        ES.append((sgn * (b0 * es[0] + b1 * es[1] + b2 * es[2]), sgn * (b3 * es[0] + b4 * es[1] + b5 * es[2]),
                                   sgn * (b6 * es[0] + b7 * es[1] + b8 * es[2])))
                        EC.append((sgn * (b0 * ec[0] + b1 * ec[1] + b2 * ec[2]), sgn * (b3 * ec[0] + b4 * ec[1] + b5 * ec[2]),
                                   sgn * (b6 * ec[0] + b7 * ec[1] + b8 * ec[2])))
                    else:
                        VM.append(v)
            bqc, bmc, bes, bec = self.body
            for n in range(4):
                px, py, pz = bqc[n]
                P.append((rf[0] + a0 * px + a1 * py + a2 * pz, rf[1] + a3 * px + a4 * py + a5 * pz,
                          rf[2] + a6 * px + a7 * py + a8 * pz))
                for src, dst in ((bqc[n], VQ), (bmc[n], VM)):
                    px, py, pz = src
                    dx, dy, dz = w1 * pz - w2 * py, w2 * px - w0 * pz, w0 * py - w1 * px
                    dst.append((vf[0] + a0 * dx + a1 * dy + a2 * dz, vf[1] + a3 * dx + a4 * dy + a5 * dz,
                                vf[2] + a6 * dx + a7 * dy + a8 * dz))
                for src, dst in ((bes[n], ES), (bec[n], EC)):
                    px, py, pz = src
                    dst.append((a0 * px + a1 * py + a2 * pz, a3 * px + a4 * py + a5 * pz, a6 * px + a7 * py + a8 * pz))
            fw = self.wind
            if fw.supported:
                g0, g1, g2 = fw.gust(t)
                W = [(g0, g1 - fw.shear_speed(p[2]), g2) for p in P]
            else:
                W = [tuple(r) for r in o_wind_velocity(fl.ks.options.wind, t, P)]
            R = []
            hr, om, um = self.half_rho, self.omega_filter, self.u_min
            for n in range(10):
                vq, vm, es, ec, wn = VQ[n], VM[n], ES[n], EC[n], W[n]
                area, C2, bC1, da, db, side, inv_b = self.consts[n]
                R.append(aero_point(vq[0] - wn[0], vq[1] - wn[1], vq[2] - wn[2], vm[0] - wn[0], vm[1] - wn[1],
                                    vm[2] - wn[2], es[0], es[1], es[2], ec[0], ec[1], ec[2],
                                    xl[3 * n], xl[3 * n + 1], xl[3 * n + 2],
                                    area, C2, bC1, da, db, side, inv_b, hr, om, um))
            Ra = np.array(R)
            F = Ra[:, 0:3]
            res = AeroResult(F, Ra[:, 3:6], Ra[:, 6], Ra[:, 7], Ra[:, 8:11], Ra[:, 11:14], Ra[:, 14], Ra[:, 15])
            bf0 = bf1 = bf2 = 0.0
            for n in range(6, 10):
                f = R[n]
                p = P[n]
                ar0, ar1, ar2 = p[0] - rf[0], p[1] - rf[1], p[2] - rf[2]
                bf0 += f[0]; bf1 += f[1]; bf2 += f[2]
                tq0 += ar1 * f[2] - ar2 * f[1]
                tq1 += ar2 * f[0] - ar0 * f[2]
                tq2 += ar0 * f[1] - ar1 * f[0]
            out.update(points=np.array(P), aero=res, wind_points=np.array(W), point_forces=F,
                       point_velocities=np.array(VQ), body_force=np.array((bf0, bf1, bf2)),
                       aero_torque=np.array((tq0, tq1, tq2)))
        if self.control:
            theta_d = float(fl.pitch(t))
            xi = x[fl.n_aero:fl.n_aero + 3].tolist()
            tau, xi_t = self.pid.torque_and_rate(A, w, xi, theta_d)
            out.update(tau_f=np.array(tau), xi_t=np.array(xi_t), theta_d=theta_d)
            tq0 += a0 * tau[0] + a1 * tau[1] + a2 * tau[2]
            tq1 += a3 * tau[0] + a4 * tau[1] + a5 * tau[2]
            tq2 += a6 * tau[0] + a7 * tau[1] + a8 * tau[2]
        out["torque"] = np.array((tq0, tq1, tq2))
        if fl.i_drum is not None:
            c0, c1, c2 = self.rc
            r = (rf[0] + a0 * c0 + a1 * c1 + a2 * c2, rf[1] + a3 * c0 + a4 * c1 + a5 * c2,
                 rf[2] + a6 * c0 + a7 * c1 + a8 * c2)
            dx, dy, dz = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0
            vv = (vf[0] + a0 * dx + a1 * dy + a2 * dz, vf[1] + a3 * dx + a4 * dy + a5 * dz,
                  vf[2] + a6 * dx + a7 * dy + a8 * dz)
            s, st = ql[fl.i_drum], qtl[fl.i_drum]
            f, e, edot, d = tether_law(r[0], r[1], r[2], vv[0], vv[1], vv[2], s, st, self.k_t, self.c_t)
            Tw = float(fl.winch(t))
            kf = -f / d
            out.update(tension=f, tether_force=np.array((kf * r[0], kf * r[1], kf * r[2])), drum_force=f - Tw,
                       winch_force=Tw, stretch=e, stretch_rate=edot, s=s, s_t=st, r_com=np.array(r),
                       v_com=np.array(vv))
        return out


def o_wind_velocity(wind, t, P):
    """The pure module's wind for a wind given as a function (not on the fast path)."""
    return np.asarray(wind.velocity(t, np.array(P))).tolist()
